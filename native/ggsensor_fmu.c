/* GGSensor in the native FMU layer (ggfmu.h): the sensor core (ggsensor_core.h) and
 * what only it knows. It mirrors fmu_src/ggsensor_slave.py and the lifecycle of
 * ggins/fmi/slave.py where FMI allows.
 *
 * Feedthrough: the outputs are a pure function of the inputs set now, the parameters
 * and the current sample k (t = t0 + k dt), computed when read. Unusable inputs (a
 * non-finite value, a quaternion not unit to 1e-6, a position below min_height) give
 * NaN outputs with a log line naming the input, and the next doStep is discarded with
 * the same message, the sensor's time unchanged.
 *
 * Its non-Real parameters, the Integer (FMI 3.0: Int64) `seed` and the String `earth`,
 * follow the Real variables (ggins.fmi.variables.SENSOR ends with them): FMI 2.0 value
 * references after the scalars, FMI 3.0 after the variables.
 *
 * Its FMU state (docs/fmu_state.md, "The native GGSensor FMUs") holds, besides the
 * common fields, seed, earth and the sample index k, never the outputs: they are
 * recomputed from the restored inputs when next read. A blob's parameters, seed and
 * earth must build a sensor in the modes that have one.
 */
#include "ggfmu.h"
#include "ggsensor_build.h"
#include "ggsensor_core.h"
#include "ggsensor_variables.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

GG_CHECK_INTERFACE(GGSENSOR);
/* The generated interface and the core agree on the sizes and the order. */
typedef char gs_parameters_are_the_core_s[GGSENSOR_NPARAMETERS == GGS_NPARAMETERS ? 1 : -1];
typedef char gs_inputs_are_the_kinematics[GGSENSOR_NINPUTS == GGS_NKINEMATIC ? 1 : -1];
typedef char gs_outputs_are_readings_and_g[GGSENSOR_NOUTPUTS == GGS_NREADINGS + GGS_NGRAVITY
                                           ? 1 : -1];
typedef char gs_dt_is_first[(int)GGSENSOR_VR_dt == (int)GGS_DT ? 1 : -1];
typedef char gs_baseline_error_is_last[(int)GGSENSOR_VR_baseline_error == (int)GGS_BASELINE_ERROR
                                       ? 1 : -1];
typedef char gs_no_booleans[GGSENSOR_NSCALARS == GGSENSOR_FIRST_OUTPUT + GGSENSOR_NOUTPUTS
                            ? 1 : -1];

#define VR_SEED GGSENSOR_NSCALARS
#define VR_EARTH (GGSENSOR_NSCALARS + 1)
#define VR3_SEED GGSENSOR3_NVARIABLES
#define VR3_EARTH (GGSENSOR3_NVARIABLES + 1)
#define EARTH_SIZE 65              /* the earth parameter: up to 64 bytes */
static const char *const EARTHS[] = {"PointMass", "ZonalEarth"};   /* GGS_POINT_MASS, ... */

/* What an FMU state holds besides the common fields (the sensor is rebuilt from it). */
typedef struct {
    int64_t seed;
    char earth[EARTH_SIZE];
    int64_t k;                  /* the current sample */
} values;

/* The model's part of an instance. */
typedef struct {
    values v;
    int dirty;                  /* inputs, parameters or time changed since out */
    char bad[512];              /* why the inputs set now are unusable; "" if they are not */
    int built;                  /* sensor is valid (from the end of initialization on) */
    ggs_sensor sensor;
} core;
#define CORE(g) ((core *)(g)->core)
#define VALUES_OF(s) ((values *)(s)->core)

/* sensor.build of parameters par and values v: the earth name stripped of spaces, as
 * the slave does. 0, or nonzero and why. */
static int build(const double par[], const values *v, ggs_sensor *s, char *why, size_t n)
{
    char earth[EARTH_SIZE];
    size_t a = 0, b = strlen(v->earth);
    int e;
    while (a < b && (v->earth[a] == ' ' || v->earth[a] == '\t' || v->earth[a] == '\n'))
        a++;
    while (b > a && (v->earth[b - 1] == ' ' || v->earth[b - 1] == '\t' || v->earth[b - 1] == '\n'))
        b--;
    memcpy(earth, v->earth + a, b - a);
    earth[b - a] = '\0';
    for (e = 0; e < 2; e++)
        if (strcmp(earth, EARTHS[e]) == 0)
            break;
    if (e == 2) {
        snprintf(why, n, "parameter earth = '%.64s': expected one of ZonalEarth, PointMass",
                 v->earth);
        return 1;
    }
    if (v->seed < 0) {
        snprintf(why, n, "parameter seed = %lld: expected an integer >= 0", (long long)v->seed);
        return 1;
    }
    return ggs_build(s, par, e, (uint64_t)v->seed, GGS_INSTANT, why, n);
}

/* -------------------------------------------------------------- lifecycle */

static void defaults(gg_instance *g)
{
    core *c = CORE(g);
    c->v.seed = 0;
    snprintf(c->v.earth, sizeof c->v.earth, "%s", EARTHS[GGS_ZONAL_EARTH]);
    c->v.k = 0;
    c->built = 0;
    c->dirty = 1;
    c->bad[0] = '\0';
}

static void changed(gg_instance *g, int parameters)
{
    (void)parameters;
    CORE(g)->dirty = 1;
}

static int initialise(gg_instance *g, char *why, size_t n)
{
    core *c = CORE(g);
    if (build(g->par, &c->v, &c->sensor, why, n) != 0) {
        c->built = 0;
        return 1;
    }
    c->built = 1;
    c->v.k = 0;
    c->dirty = 1;
    return 0;
}

static double elapsed(const gg_instance *g)
{
    const core *c = g->core;
    return c->built ? (double)c->v.k * c->sensor.dt : 0.0;
}

/* Outputs <- the readings of the inputs set now at the current sample, or bad <- why
 * they are unusable (GGSensor._evaluate). In initialization mode, of a sensor built
 * from the parameters set so far. */
static void evaluate(gg_instance *g)
{
    char why[400];
    double r[GGS_NREADINGS], gr[GGS_NGRAVITY];
    core *c = CORE(g);
    ggs_sensor *s = &c->sensor;
    c->dirty = 0;
    if (!c->built) {
        if (build(g->par, &c->v, s, why, sizeof why) != 0) {
            snprintf(c->bad, sizeof c->bad, "invalid parameters: %s", why);
            return;
        }
        c->built = g->mode != GG_INITIALISING;   /* not kept: parameters may change */
    }
    if (ggs_sample(s, g->t0 + (double)c->v.k * s->dt, g->in, NULL, r, gr, why,
                   sizeof why) != 0) {
        snprintf(c->bad, sizeof c->bad, "%s", why);
        return;
    }
    c->bad[0] = '\0';
    memcpy(g->out, r, sizeof r);
    memcpy(g->out + GGS_NREADINGS, gr, sizeof gr);
}

static gg_status step(gg_instance *g, const char *fn, double t, double h)
{
    char a[32], b[32], d[32];
    core *c = CORE(g);
    const double dt = c->sensor.dt;
    double expected;
    ggs_format_double(t, a, sizeof a);
    if (!(fabs(h - dt) <= 1e-9 * dt)) {
        ggs_format_double(h, b, sizeof b);
        ggs_format_double(dt, d, sizeof d);
        gg_log(g, GG_DISCARD, "%s(t=%s s): communication step %s s differs from the "
               "instrument sample interval dt = %s s (set parameter dt); step refused, "
               "state unchanged", fn, a, b, d);
        return GG_DISCARD;
    }
    expected = gg_time(g);
    if (!(fabs(t - expected) <= 0.25 * dt)) {
        ggs_format_double(expected, b, sizeof b);
        gg_log(g, GG_DISCARD, "%s(t=%s s): the sensor is at t = %s s; a step was skipped or "
               "repeated without restoring the FMU state; step refused, state unchanged",
               fn, a, b);
        return GG_DISCARD;
    }
    if (c->dirty)
        evaluate(g);
    if (c->bad[0]) {
        gg_log(g, GG_DISCARD, "%s(t=%s s): %s; step refused, state unchanged", fn, a, c->bad);
        return GG_DISCARD;
    }
    if (!((double)(c->v.k + 1) < 9007199254740992.0))
        return gg_unsupported(g, fn, "the sample index would pass 2**53");
    c->v.k++;
    c->dirty = 1;    /* the next read gives the next sample, of the inputs set then */
    return GG_OK;
}

/* NaN, not the last good readings, when the inputs are unusable: a consumer that
 * checks its inputs refuses its own step too (Warning: a master may set good inputs
 * and read again). */
static gg_status outputs(gg_instance *g, const char *fn)
{
    char t[32];
    core *c = CORE(g);
    gg_status status;
    int i;
    if (c->dirty && g->mode != GG_FAILED)
        evaluate(g);
    if (!c->bad[0] && g->mode != GG_FAILED)
        return GG_OK;
    status = g->mode == GG_FAILED ? GG_ERROR : GG_WARNING;
    ggs_format_double(gg_time(g), t, sizeof t);
    gg_log(g, status, "%s(t=%s s): %s; the outputs read are NaN and the next doStep is "
           "discarded", fn, t, c->bad[0] ? c->bad : "the instance failed");
    for (i = 0; i < GGSENSOR_NOUTPUTS; i++)
        g->out[i] = NAN;
    return status;
}

/* ----------------------------------------------------- seed and earth */

/* The non-Real parameters: value reference `want` of FMI version fmi, nvr of them. */
static int check_parameter(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                           size_t nvr, const void *values, int seed, int setting)
{
    size_t i;
    unsigned want = seed ? (fmi == 2 ? VR_SEED : VR3_SEED) : (fmi == 2 ? VR_EARTH : VR3_EARTH);
    if (nvr > 0 && (!vr || !values)) {
        gg_log(g, GG_ERROR, "%s: a NULL array for %lu value references", fn, (unsigned long)nvr);
        return 0;
    }
    for (i = 0; i < nvr; i++)
        if (vr[i] != want) {
            gg_log(g, GG_ERROR, "%s: no %s variable with value reference %u", fn,
                   seed ? (fmi == 2 ? "Integer" : "Int64") : "String", vr[i]);
            return 0;
        }
    if (setting && nvr > 0 && !(g->mode & (GG_INSTANTIATED | GG_INITIALISING))) {
        gg_log(g, GG_ERROR, "%s: parameter %s cannot be set in mode %s (nothing was set)", fn,
               seed ? "seed" : "earth", gg_mode_name(g->mode));
        return 0;
    }
    return 1;
}

/* The random seed parameter `seed`, by way of int64 (the model's type; FMI 2.0's fmi2Integer is an int). */
static gg_status get_seed(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                          size_t nvr, int64_t values[])
{
    size_t i;
    if (!gg_allowed(g, fn, GG_ANY_STATE & ~GG_INSTANTIATED)
        || !check_parameter(g, fn, fmi, vr, nvr, values, 1, 0))
        return GG_ERROR;
    for (i = 0; i < nvr; i++)
        values[i] = CORE(g)->v.seed;
    return GG_OK;
}

static gg_status set_seed(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                          size_t nvr, const int64_t values[])
{
    size_t i;
    if (!gg_allowed(g, fn, GG_INSTANTIATED | GG_INITIALISING | GG_STEPPING)
        || !check_parameter(g, fn, fmi, vr, nvr, values, 1, 1))
        return GG_ERROR;
    for (i = 0; i < nvr; i++)
        CORE(g)->v.seed = values[i];
    CORE(g)->dirty = 1;
    return GG_OK;
}

#define ONE_SEED "this FMU has one Integer variable, seed"
#define SCALAR_SEED "the random seed is a scalar: one value per value reference"
#define SCALAR_EARTH "earth is a scalar: one value per value reference"

static gg_status get_integers(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                              size_t nvr, void *values, size_t nvalues)
{
    int64_t v[1];
    gg_status status;
    if (fmi == 3)
        return nvalues != nvr ? gg_unsupported(g, fn, SCALAR_SEED)
                              : get_seed(g, fn, 3, vr, nvr, values);
    if (nvr > 1)
        return gg_unsupported(g, fn, ONE_SEED);
    status = get_seed(g, fn, 2, vr, nvr, v);
    if (status == GG_OK && nvr == 1) {
        if (!values)
            return gg_unsupported(g, fn, "value is NULL");
        *(int *)values = (int)v[0];
    }
    return status;
}

static gg_status set_integers(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                              size_t nvr, const void *values, size_t nvalues)
{
    int64_t v[1];
    if (fmi == 3)
        return nvalues != nvr ? gg_unsupported(g, fn, SCALAR_SEED)
                              : set_seed(g, fn, 3, vr, nvr, values);
    if (nvr > 1 || (nvr == 1 && !values))
        return gg_unsupported(g, fn, nvr > 1 ? ONE_SEED : "value is NULL");
    if (nvr == 1)
        v[0] = *(const int *)values;
    return set_seed(g, fn, 2, vr, nvr, v);
}

static gg_status get_strings(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                             size_t nvr, const char *values[], size_t nvalues)
{
    size_t i;
    if (fmi == 3 && nvalues != nvr)
        return gg_unsupported(g, fn, SCALAR_EARTH);
    if (!gg_allowed(g, fn, GG_ANY_STATE & ~GG_INSTANTIATED)
        || !check_parameter(g, fn, fmi, vr, nvr, values, 0, 0))
        return GG_ERROR;
    for (i = 0; i < nvr; i++)
        values[i] = CORE(g)->v.earth;       /* valid until the next call, as FMI allows */
    return GG_OK;
}

static gg_status set_strings(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                             size_t nvr, const char *const values[], size_t nvalues)
{
    size_t i;
    if (fmi == 3 && nvalues != nvr)
        return gg_unsupported(g, fn, SCALAR_EARTH);
    if (!gg_allowed(g, fn, GG_INSTANTIATED | GG_INITIALISING | GG_STEPPING)
        || !check_parameter(g, fn, fmi, vr, nvr, values, 0, 1))
        return GG_ERROR;
    for (i = 0; i < nvr; i++)
        if (!values[i] || strlen(values[i]) >= EARTH_SIZE) {
            gg_log(g, GG_ERROR, "%s: parameter earth: %s (nothing was set)", fn,
                   values[i] ? "longer than 64 bytes" : "a NULL string");
            return GG_ERROR;
        }
    for (i = 0; i < nvr; i++)
        snprintf(CORE(g)->v.earth, sizeof CORE(g)->v.earth, "%s", values[i]);
    CORE(g)->dirty = 1;
    return GG_OK;
}

/* --------------------------------------------------------------- FMU state */

enum { F_SEED = GG_NCOMMON_FIELDS, F_EARTH, F_K, NFIELDS };
static const ggfmu_field FIELDS[NFIELDS] = {
    GG_COMMON_FIELDS, {"seed", 'i'}, {"earth", 's'}, {"k", 'i'}};

static void save(const gg_instance *g, gg_snapshot *s)
{
    *VALUES_OF(s) = ((const core *)g->core)->v;
}

/* The same sensor: the rollback keeps the instance's (and its noise cursor). */
static int same_sensor(const gg_instance *g, const gg_snapshot *s)
{
    const values *a = &((const core *)g->core)->v, *b = VALUES_OF(s);
    return memcmp(g->par, s->par, GGSENSOR_NPARAMETERS * sizeof g->par[0]) == 0
           && a->seed == b->seed && strcmp(a->earth, b->earth) == 0;
}

static gg_status restore(gg_instance *g, const char *fn, const gg_snapshot *s)
{
    char why[512];
    core *c = CORE(g);
    if ((s->mode & GG_RUNNING) && !(c->built && same_sensor(g, s))) {
        if (build(s->par, VALUES_OF(s), &c->sensor, why, sizeof why) != 0) {  /* checked when made */
            gg_log(g, GG_ERROR, "%s: the FMU state does not build a sensor: %s", fn, why);
            c->built = 0;                      /* the sensor was overwritten */
            g->mode = GG_FAILED;
            return GG_ERROR;
        }
    }
    c->built = (s->mode & GG_RUNNING) != 0;
    c->v = *VALUES_OF(s);
    c->dirty = 1;
    c->bad[0] = '\0';
    return GG_OK;
}

static void write_fields(ggfmu_writer *w, const gg_snapshot *s)
{
    const values *v = VALUES_OF(s);
    const long long seed = v->seed, k = v->k;
    ggfmu_put_field(w, F_SEED, 1, &seed);
    ggfmu_put_field(w, F_EARTH, (uint32_t)strlen(v->earth), v->earth);
    ggfmu_put_field(w, F_K, 1, &k);
}

static int read_fields(gg_instance *g, ggfmu_reader *r, gg_snapshot *s, const uint32_t count[],
                       const unsigned char *const data[])
{
    char why[400];
    values *v = VALUES_OF(s);
    long long seed = 0, k = 0;
    const int running = (s->mode & GG_RUNNING) != 0;
    if (!gg_get_int(r, F_SEED, count[F_SEED], data[F_SEED], &seed)
        || !gg_get_int(r, F_K, count[F_K], data[F_K], &k))
        return 0;
    if (seed < 0)
        return ggfmu_fail(r, "%s", "the random seed is negative");
    v->seed = seed;
    if (count[F_EARTH] >= EARTH_SIZE || memchr(data[F_EARTH], 0, count[F_EARTH]) != NULL)
        return ggfmu_fail(r, "%s", "the earth parameter is longer than 64 bytes or holds a "
                          "NUL byte");
    memcpy(v->earth, data[F_EARTH], count[F_EARTH]);
    v->earth[count[F_EARTH]] = '\0';
    if (k < 0 || (!running && k != 0) || k >= (1LL << 53))
        return ggfmu_fail(r, "%s", "the sample index k is out of range for the mode");
    v->k = k;
    if (running) {                   /* the sensor it must build, in scratch memory */
        ggs_sensor *scratch = g->host.alloc(1, sizeof *scratch);
        int built;
        double dt;
        if (!scratch)
            return ggfmu_fail(r, "%s", "out of memory");
        built = build(s->par, v, scratch, why, sizeof why) == 0;
        dt = scratch->dt;
        g->host.release(scratch);
        if (!built)
            return ggfmu_fail(r, "its parameters do not build a sensor (%s)", why);
        if (!isfinite(s->t0 + (double)k * dt))
            return ggfmu_fail(r, "%s", "its time is not finite");
    }
    return 1;
}

/* ------------------------------------------------------------------ model */

const gg_model ggfmu_this_model = {
    GGSENSOR_MODEL_IDENTIFIER, GGSENSOR_TOKEN, GGSENSOR_BUILD_ID, "sensor",
    GGSENSOR_NPARAMETERS, GGSENSOR_NINPUTS, GGSENSOR_NOUTPUTS, 0, GGSENSOR3_NVARIABLES,
    ggsensor_scalar_name, ggsensor_start, NULL, ggsensor3_first, ggsensor3_size,
    ggsensor_log_category,
    sizeof(core), sizeof(values), FIELDS, NFIELDS,
    defaults, changed, initialise, elapsed, step, outputs,
    get_integers, set_integers, get_strings, set_strings,
    save, restore, write_fields, read_fields,
};
