/* The GGSensor FMU's lifecycle and values around the sensor core, shared by the FMI
 * 2.0 and FMI 3.0 wrappers (see ggsensor_fmu.h). It mirrors fmu_src/ggsensor_slave.py
 * and the lifecycle of ggins/fmi/slave.py where FMI allows, and does what pythonfmu
 * cannot: invalid parameters make exitInitializationMode return an error.
 *
 * Feedthrough: the outputs are a pure function of the inputs set now, the parameters
 * and the current sample k (t = t0 + k dt), computed when read. Unusable inputs (a
 * non-finite value, a quaternion not unit to 1e-6, a position below min_height) give
 * NaN outputs with an error-level log line naming the input, and the next doStep is
 * discarded with the same message, the sensor's time unchanged.
 */
#include "ggsensor_fmu.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The generated interface and the core agree on the sizes and the order. */
typedef char gs_parameters_are_the_core_s[GGSENSOR_NPARAMETERS == GGS_NPARAMETERS ? 1 : -1];
typedef char gs_inputs_are_the_kinematics[GGSENSOR_NINPUTS == GGS_NKINEMATIC ? 1 : -1];
typedef char gs_outputs_are_readings_and_g[GGSENSOR_NOUTPUTS == GGS_NREADINGS + GGS_NGRAVITY
                                           ? 1 : -1];
typedef char gs_dt_is_first[(int)GGSENSOR_VR_dt == (int)GGS_DT ? 1 : -1];
typedef char gs_baseline_error_is_last[(int)GGSENSOR_VR_baseline_error == (int)GGS_BASELINE_ERROR
                                       ? 1 : -1];

#define MESSAGE_SIZE 1024
static const char *const EARTHS[] = {"PointMass", "ZonalEarth"};   /* GGS_POINT_MASS, ... */

/* ------------------------------------------------------------------ helpers */

const char *gs_mode_name(int mode)
{
    switch (mode) {
    case GS_INSTANTIATED: return "instantiated";
    case GS_INITIALISING: return "initialising";
    case GS_STEPPING: return "initialised";
    case GS_TERMINATED: return "terminated";
    case GS_FAILED: return "failed";
    default: return "unknown";
    }
}

static int category_of(gs_status status)
{
    switch (status) {
    case GS_WARNING: return GGSENSOR_LOG_STATUSWARNING;
    case GS_DISCARD: return GGSENSOR_LOG_STATUSDISCARD;
    case GS_ERROR:
    case GS_FATAL: return GGSENSOR_LOG_STATUSERROR;
    default: return GGSENSOR_LOG_ALL;
    }
}

void gs_log(const gs_instance *g, gs_status status, const char *format, ...)
{
    char message[MESSAGE_SIZE];
    int prefix, category = category_of(status);
    va_list args;
    if (!g || !g->host.log)
        return;
    if (!(g->log_mask & (1u << category)) && !(g->log_mask & (1u << GGSENSOR_LOG_ALL)))
        return;
    prefix = snprintf(message, sizeof message, "%s: ", GGSENSOR_MODEL_IDENTIFIER);
    va_start(args, format);
    vsnprintf(message + prefix, sizeof message - (size_t)prefix, format, args);
    va_end(args);
    g->host.log(g, status, ggsensor_log_category[category], message);
}

int gs_allowed(gs_instance *g, const char *fn, int mask)
{
    if (!g)
        return 0;
    if (g->v.mode & mask)
        return 1;
    gs_log(g, GS_ERROR, "%s: not allowed in state %s", fn, gs_mode_name(g->v.mode));
    return 0;
}

gs_status gs_unsupported(gs_instance *g, const char *fn, const char *why)
{
    gs_log(g, GS_ERROR, "%s: %s", fn, why);
    return GS_ERROR;
}

gs_status gs_no_such_type(gs_instance *g, const char *fn, const char *type, size_t nvr)
{
    if (nvr == 0)
        return GS_OK;
    gs_log(g, GS_ERROR, "%s: this FMU has no %s variables (%lu value references given)", fn,
           type, (unsigned long)nvr);
    return GS_ERROR;
}

/* sensor.build of the values: the earth name stripped of spaces, as the slave does. */
int gs_build(const gs_values *v, ggs_sensor *s, char *why, size_t n)
{
    char earth[GS_EARTH_SIZE];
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
    return ggs_build(s, v->par, e, (uint64_t)v->seed, GGS_INSTANT, why, n);
}

static void defaults(gs_instance *g)
{
    memcpy(g->v.par, ggsensor_start + GGSENSOR_FIRST_PARAMETER, sizeof g->v.par);
    memcpy(g->v.in, ggsensor_start + GGSENSOR_FIRST_INPUT, sizeof g->v.in);
    g->v.seed = 0;
    snprintf(g->v.earth, sizeof g->v.earth, "%s", EARTHS[GGS_ZONAL_EARTH]);
    g->v.t0 = 0.0;
    g->v.k = 0;
    g->v.mode = GS_INSTANTIATED;
    g->built = 0;
    g->dirty = 1;
    g->bad[0] = '\0';
}

/* --------------------------------------------------------------- lifecycle */

gs_instance *gs_new(const char *name, const gs_host *host, int logging_on)
{
    gs_instance *g;
    size_t len = strlen(name);
    if (!host->alloc || !host->release)
        return NULL;
    g = host->alloc(1, sizeof *g);
    if (!g)
        return NULL;
    g->name = host->alloc(len + 1, 1);
    if (!g->name) {
        host->release(g);
        return NULL;
    }
    memcpy(g->name, name, len + 1);
    g->tag = GS_INSTANCE_TAG;
    g->host = *host;
    g->log_mask = (1u << GGSENSOR_LOG_STATUSWARNING) | (1u << GGSENSOR_LOG_STATUSDISCARD)
                  | (1u << GGSENSOR_LOG_STATUSERROR) | (logging_on ? 1u << GGSENSOR_LOG_ALL : 0u);
    defaults(g);
    return g;
}

gs_instance *gs_instance_of(void *handle)
{
    gs_instance *g = handle;
    return g && g->tag == GS_INSTANCE_TAG ? g : NULL;
}

void gs_free(gs_instance *g)
{
    void (*release)(void *);
    if (!g)
        return;
    release = g->host.release;
    gs_free_states(g);
    g->tag = 0;
    release(g->name);
    release(g);
}

gs_status gs_set_logging(gs_instance *g, const char *fn, int on, size_t n,
                         const char *const categories[])
{
    unsigned mask = 0;
    size_t i;
    int c;
    if (!g)
        return GS_ERROR;
    if (n == 0) {
        mask = (1u << GGSENSOR_NLOG_CATEGORIES) - 1;
    } else {
        if (!categories)
            return gs_unsupported(g, fn, "categories is NULL");
        for (i = 0; i < n; i++) {
            for (c = 0; c < GGSENSOR_NLOG_CATEGORIES; c++)
                if (categories[i] && strcmp(categories[i], ggsensor_log_category[c]) == 0)
                    break;
            if (c == GGSENSOR_NLOG_CATEGORIES) {
                gs_log(g, GS_ERROR, "%s: unknown log category \"%s\"", fn,
                       categories[i] ? categories[i] : "(null)");
                return GS_ERROR;
            }
            mask |= 1u << c;
        }
    }
    g->log_mask = on ? g->log_mask | mask : g->log_mask & ~mask;
    return GS_OK;
}

gs_status gs_setup(gs_instance *g, const char *fn, double start_time)
{
    char t[32];
    if (!gs_allowed(g, fn, GS_INSTANTIATED))
        return GS_ERROR;
    if (!isfinite(start_time)) {
        ggs_format_double(start_time, t, sizeof t);
        gs_log(g, GS_ERROR, "%s: the start time %s s is not finite", fn, t);
        return GS_ERROR;
    }
    g->v.t0 = start_time;
    return GS_OK;
}

gs_status gs_enter_initialisation(gs_instance *g, const char *fn)
{
    if (!gs_allowed(g, fn, GS_INSTANTIATED))
        return GS_ERROR;
    g->v.mode = GS_INITIALISING;
    g->dirty = 1;
    return GS_OK;
}

gs_status gs_exit_initialisation(gs_instance *g, const char *fn)
{
    char why[MESSAGE_SIZE / 2];
    if (!gs_allowed(g, fn, GS_INITIALISING))
        return GS_ERROR;
    if (gs_build(&g->v, &g->sensor, why, sizeof why) != 0) {
        gs_log(g, GS_ERROR, "%s: invalid parameters: %s; reset the instance, set valid "
               "parameters and initialise again", fn, why);
        g->v.mode = GS_FAILED;
        g->built = 0;
        return GS_ERROR;
    }
    g->built = 1;
    g->v.k = 0;
    g->v.mode = GS_STEPPING;
    g->dirty = 1;
    return GS_OK;
}

double gs_time(const gs_instance *g)
{
    return g->built ? g->v.t0 + (double)g->v.k * g->sensor.dt : g->v.t0;
}

/* Outputs <- the readings of the inputs set now at the current sample, or g->bad <-
 * why they are unusable (GGSensor._evaluate). In initialization mode, of a sensor
 * built from the parameters set so far. */
static void evaluate(gs_instance *g)
{
    char why[400];
    double r[GGS_NREADINGS], gr[GGS_NGRAVITY];
    ggs_sensor *s = &g->sensor;
    g->dirty = 0;
    if (!g->built) {
        if (gs_build(&g->v, s, why, sizeof why) != 0) {
            snprintf(g->bad, sizeof g->bad, "invalid parameters: %s", why);
            return;
        }
        g->built = g->v.mode != GS_INITIALISING;   /* not kept: parameters may change */
    }
    if (ggs_sample(s, g->v.t0 + (double)g->v.k * s->dt, g->v.in, NULL, r, gr, why,
                   sizeof why) != 0) {
        snprintf(g->bad, sizeof g->bad, "%s", why);
        return;
    }
    g->bad[0] = '\0';
    memcpy(g->out, r, sizeof r);
    memcpy(g->out + GGS_NREADINGS, gr, sizeof gr);
}

gs_status gs_do_step(gs_instance *g, const char *fn, double t, double h)
{
    char a[32], b[32], c[32];
    double dt, expected;
    if (!gs_allowed(g, fn, GS_STEPPING))
        return GS_ERROR;
    dt = g->sensor.dt;
    ggs_format_double(t, a, sizeof a);
    if (!(fabs(h - dt) <= 1e-9 * dt)) {
        ggs_format_double(h, b, sizeof b);
        ggs_format_double(dt, c, sizeof c);
        gs_log(g, GS_DISCARD, "%s(t=%s s): communication step %s s differs from the "
               "instrument sample interval dt = %s s (set parameter dt); step refused, "
               "state unchanged", fn, a, b, c);
        return GS_DISCARD;
    }
    expected = gs_time(g);
    if (!(fabs(t - expected) <= 0.25 * dt)) {
        ggs_format_double(expected, b, sizeof b);
        gs_log(g, GS_DISCARD, "%s(t=%s s): the sensor is at t = %s s; a step was skipped or "
               "repeated without restoring the FMU state; step refused, state unchanged",
               fn, a, b);
        return GS_DISCARD;
    }
    if (g->dirty)
        evaluate(g);
    if (g->bad[0]) {
        gs_log(g, GS_DISCARD, "%s(t=%s s): %s; step refused, state unchanged", fn, a, g->bad);
        return GS_DISCARD;
    }
    if (!((double)(g->v.k + 1) < 9007199254740992.0))
        return gs_unsupported(g, fn, "the sample index would pass 2**53");
    g->v.k++;
    g->dirty = 1;    /* the next read gives the next sample, of the inputs set then */
    return GS_OK;
}

gs_status gs_terminate(gs_instance *g, const char *fn)
{
    if (!gs_allowed(g, fn, GS_STEPPING | GS_FAILED))
        return GS_ERROR;
    g->v.mode = GS_TERMINATED;
    return GS_OK;
}

gs_status gs_reset(gs_instance *g, const char *fn)
{
    if (!gs_allowed(g, fn, GS_ANY_STATE))
        return GS_ERROR;
    defaults(g);
    return GS_OK;
}

/* ------------------------------------------------------------------ values */

/* Scalars [*first, *first + *count) of Real value reference vr; 0 if there is none.
 * FMI 3.0's time (vr 0) is the scalar -1. */
static int scalars_of(int fmi, unsigned vr, int *first, int *count)
{
    if (fmi == 2) {
        if (vr >= GGSENSOR_NSCALARS)
            return 0;
        *first = (int)vr;
        *count = 1;
        return 1;
    }
    if (vr >= GGSENSOR3_NVARIABLES)
        return 0;
    *first = ggsensor3_first[vr];
    *count = ggsensor3_size[vr];
    return 1;
}

static int check_references(gs_instance *g, const char *fn, int fmi, const unsigned vr[],
                            size_t nvr, const void *values, size_t nvalues)
{
    size_t i, total = 0;
    int first, count;
    if (nvr > 0 && (!vr || !values)) {
        gs_log(g, GS_ERROR, "%s: a NULL array for %lu value references", fn, (unsigned long)nvr);
        return 0;
    }
    for (i = 0; i < nvr; i++) {
        if (!scalars_of(fmi, vr[i], &first, &count)) {
            gs_log(g, GS_ERROR, "%s: no Real variable with value reference %u", fn, vr[i]);
            return 0;
        }
        total += (size_t)count;
    }
    if (total != nvalues) {
        gs_log(g, GS_ERROR, "%s: the value references hold %lu values, %lu given", fn,
               (unsigned long)total, (unsigned long)nvalues);
        return 0;
    }
    return 1;
}

gs_status gs_get_reals(gs_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       double values[], size_t nvalues)
{
    gs_status status = GS_OK;
    size_t i, k = 0;
    int first = 0, count = 0, j, s, logged = 0;
    if (!gs_allowed(g, fn, GS_INITIALISING | GS_STEPPING | GS_TERMINATED | GS_FAILED))
        return GS_ERROR;
    if (!check_references(g, fn, fmi, vr, nvr, values, nvalues))
        return GS_ERROR;
    for (i = 0; i < nvr; i++) {
        scalars_of(fmi, vr[i], &first, &count);
        for (j = 0; j < count; j++) {
            s = first + j;
            if (s < 0)
                values[k++] = gs_time(g);
            else if (s < GGSENSOR_FIRST_INPUT)
                values[k++] = g->v.par[s - GGSENSOR_FIRST_PARAMETER];
            else if (s < GGSENSOR_FIRST_OUTPUT)
                values[k++] = g->v.in[s - GGSENSOR_FIRST_INPUT];
            else {
                if (g->dirty && g->v.mode != GS_FAILED)
                    evaluate(g);
                if (g->bad[0] || g->v.mode == GS_FAILED) {
                    /* NaN, not the last good readings: a consumer that checks its inputs
                     * refuses its own step too (Warning: a master may set good inputs
                     * and read again). */
                    status = g->v.mode == GS_FAILED ? GS_ERROR : GS_WARNING;
                    if (!logged) {
                        char t[32];
                        ggs_format_double(gs_time(g), t, sizeof t);
                        gs_log(g, status, "%s(t=%s s): %s; the outputs read are NaN and the "
                               "next doStep is discarded", fn, t,
                               g->bad[0] ? g->bad : "the instance failed");
                        logged = 1;
                    }
                    values[k++] = NAN;
                } else {
                    values[k++] = g->out[s - GGSENSOR_FIRST_OUTPUT];
                }
            }
        }
    }
    return status;
}

gs_status gs_set_reals(gs_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       const double values[], size_t nvalues)
{
    size_t i, k = 0;
    int first = 0, count = 0, j, s;
    if (!gs_allowed(g, fn, GS_INSTANTIATED | GS_INITIALISING | GS_STEPPING))
        return GS_ERROR;
    if (!check_references(g, fn, fmi, vr, nvr, values, nvalues))
        return GS_ERROR;
    for (i = 0; i < nvr; i++) {     /* every reference is checked before any is written */
        scalars_of(fmi, vr[i], &first, &count);
        s = first < 0 ? -1 : first;
        if (s >= GGSENSOR_FIRST_INPUT && s < GGSENSOR_FIRST_OUTPUT)
            continue;                                   /* inputs: always */
        if (s >= 0 && s < GGSENSOR_FIRST_INPUT && g->v.mode != GS_STEPPING)
            continue;                                   /* parameters: until initialised */
        gs_log(g, GS_ERROR, "%s: %s %s cannot be set %s (nothing was set)", fn,
               s < 0 ? "the independent variable" : s < GGSENSOR_FIRST_INPUT ? "parameter"
               : "output", s < 0 ? "time" : ggsensor_scalar_name[s],
               s >= 0 && s < GGSENSOR_FIRST_INPUT ? "after initialization" : "by the host");
        return GS_ERROR;
    }
    for (i = 0; i < nvr; i++) {
        scalars_of(fmi, vr[i], &first, &count);
        for (j = 0; j < count; j++, k++) {
            s = first + j;
            if (s < GGSENSOR_FIRST_INPUT)
                g->v.par[s - GGSENSOR_FIRST_PARAMETER] = values[k];
            else
                g->v.in[s - GGSENSOR_FIRST_INPUT] = values[k];
        }
    }
    g->dirty = 1;
    return GS_OK;
}

/* The non-Real parameters: value reference `want` of FMI version fmi, nvr of them. */
static int check_parameter(gs_instance *g, const char *fn, int fmi, const unsigned vr[],
                           size_t nvr, const void *values, int seed, int setting)
{
    size_t i;
    unsigned want = seed ? (fmi == 2 ? GS_VR_SEED : GS3_VR_SEED)
                         : (fmi == 2 ? GS_VR_EARTH : GS3_VR_EARTH);
    if (nvr > 0 && (!vr || !values)) {
        gs_log(g, GS_ERROR, "%s: a NULL array for %lu value references", fn, (unsigned long)nvr);
        return 0;
    }
    for (i = 0; i < nvr; i++)
        if (vr[i] != want) {
            gs_log(g, GS_ERROR, "%s: no %s variable with value reference %u", fn,
                   seed ? (fmi == 2 ? "Integer" : "Int64") : "String", vr[i]);
            return 0;
        }
    if (setting && nvr > 0 && !(g->v.mode & (GS_INSTANTIATED | GS_INITIALISING))) {
        gs_log(g, GS_ERROR, "%s: parameter %s cannot be set in mode %s (nothing was set)", fn,
               seed ? "seed" : "earth", gs_mode_name(g->v.mode));
        return 0;
    }
    return 1;
}

gs_status gs_get_seed(gs_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                      int64_t values[])
{
    size_t i;
    if (!gs_allowed(g, fn, GS_ANY_STATE & ~GS_INSTANTIATED)
        || !check_parameter(g, fn, fmi, vr, nvr, values, 1, 0))
        return GS_ERROR;
    for (i = 0; i < nvr; i++)
        values[i] = g->v.seed;
    return GS_OK;
}

gs_status gs_set_seed(gs_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                      const int64_t values[])
{
    size_t i;
    if (!gs_allowed(g, fn, GS_INSTANTIATED | GS_INITIALISING | GS_STEPPING)
        || !check_parameter(g, fn, fmi, vr, nvr, values, 1, 1))
        return GS_ERROR;
    for (i = 0; i < nvr; i++)
        g->v.seed = values[i];
    g->dirty = 1;
    return GS_OK;
}

gs_status gs_get_earth(gs_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       const char *values[])
{
    size_t i;
    if (!gs_allowed(g, fn, GS_ANY_STATE & ~GS_INSTANTIATED)
        || !check_parameter(g, fn, fmi, vr, nvr, values, 0, 0))
        return GS_ERROR;
    for (i = 0; i < nvr; i++)
        values[i] = g->v.earth;       /* valid until the next call, as FMI allows */
    return GS_OK;
}

gs_status gs_set_earth(gs_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       const char *const values[])
{
    size_t i;
    if (!gs_allowed(g, fn, GS_INSTANTIATED | GS_INITIALISING | GS_STEPPING)
        || !check_parameter(g, fn, fmi, vr, nvr, values, 0, 1))
        return GS_ERROR;
    for (i = 0; i < nvr; i++)
        if (!values[i] || strlen(values[i]) >= GS_EARTH_SIZE) {
            gs_log(g, GS_ERROR, "%s: parameter earth: %s (nothing was set)", fn,
                   values[i] ? "longer than 64 bytes" : "a NULL string");
            return GS_ERROR;
        }
    for (i = 0; i < nvr; i++)
        snprintf(g->v.earth, sizeof g->v.earth, "%s", values[i]);
    g->dirty = 1;
    return GS_OK;
}
