/* GGNavigator in the native FMU layer (ggfmu.h): the navigator core (ggnav_core.h) and
 * what only it knows: its parameter ranges, building it at exitInitializationMode, its
 * step, its outputs, and its FMU state (docs/fmu_state.md, "Native GGNavigator": the
 * navigator's fields of ggfmu_navigator.h) with its validation. It mirrors the Python slave
 * (ggins/fmi/slave.py, fmu_src/ggnavigator_slave.py) where FMI allows.
 */
#include "ggfmu.h"
#include "ggfmu_navigator.h"
#include "ggnav_build.h"
#include "ggnav_core.h"
#include "ggnav_variables.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

GG_CHECK_INTERFACE(GGNAV);
/* The generated interface and the core agree on the sizes. */
typedef char gg_inputs_are_the_readings[GGNAV_NINPUTS == GGNAV_NREADINGS ? 1 : -1];
typedef char gg_parameters_are_the_core_s[GGNAV_NPARAMETERS == 18 ? 1 : -1];
typedef char gg_no_booleans[GGNAV_NSCALARS == GGNAV_FIRST_OUTPUT + GGNAV_NOUTPUTS ? 1 : -1];

/* Parameter `name` of a parameter block (the core's argument order is the table's). */
#define PAR(par, name) (&(par)[GGNAV_VR_##name])

/* The model's part of an instance, and of an FMU state: the navigator (zeros before
 * initialization). */
typedef struct {
    int out_stale;              /* initialization mode: outputs to recompute */
    ggnav_state nav;            /* valid from the end of initialization on */
} core;
#define CORE(g) ((core *)(g)->core)
#define NAV_OF(s) ((ggnav_state *)(s)->core)

/* ------------------------------------------------------------- parameters */

/* The ranges outside which no step can be finite (native/README.md, docs/fmu_state.md;
 * the same as ggins.fmi.navslave.PARAMETER_RANGES): each a scalar or the norm of a
 * vector, [lo, hi]. Inside them every product the step forms (omega_e r0, |v0|^2, ...)
 * stays far from overflow. */
static const gg_range RANGES[] = {
    {"L", GGNAV_VR_L, 1, 1e-6, 1e3, "m"},
    {"omega_e", GGNAV_VR_omega_e, 1, 0.0, 1e-3, "rad/s"},
    {"r0", GGNAV_VR_r0_x, 3, 6.0e6, 5e7, "m"},
    {"v0", GGNAV_VR_v0_x, 3, 0.0, 1e5, "m/s"},
    {"g0", GGNAV_VR_g0_x, 3, 0.0, 1e3, "m/s2"},
    {"w0", GGNAV_VR_w0_x, 3, 0.0, 1e3, "rad/s"},
};

static int parameter_problem(const double par[], char *why, size_t n)
{
    return gg_range_problem(RANGES, sizeof RANGES / sizeof RANGES[0], par, why, n);
}

/* The navigator from the parameters (Navigator.__init__): 0, or nonzero and why.
 * Non-finite parameters are named as the FMU names them (r0_x, not the core's r0_e). */
static int build(const double par[], ggnav_state *nav, char *why, size_t n)
{
    if (gg_nonfinite_parameters(par, why, n))
        return 1;
    if (ggnav_init(nav, *PAR(par, L), *PAR(par, omega_e), PAR(par, r0_x), PAR(par, v0_x),
                   PAR(par, g0_x), PAR(par, w0_x), PAR(par, q0_w), why, n) != 0)
        return 1;
    return parameter_problem(par, why, n);
}

/* Outputs of a navigator; 0 if any is not finite (then `why` names them). */
static int outputs_of(const ggnav_state *nav, double out[GGNAV_NOUTPUTS], char *why, size_t n)
{
    ggnav_outputs(nav, out);
    return gg_finite_outputs(out, why, n);
}

/* -------------------------------------------------------------- lifecycle */

static void defaults(gg_instance *g)
{
    memset(&CORE(g)->nav, 0, sizeof CORE(g)->nav);
    CORE(g)->out_stale = 1;
}

static void changed(gg_instance *g, int parameters)
{
    if (parameters)
        CORE(g)->out_stale = 1;
}

static int initialise(gg_instance *g, char *why, size_t n)
{
    ggnav_state nav;
    double out[GGNAV_NOUTPUTS];
    if (build(g->par, &nav, why, n) != 0 || !outputs_of(&nav, out, why, n))
        return 1;
    CORE(g)->nav = nav;
    memcpy(g->out, out, sizeof out);
    CORE(g)->out_stale = 0;
    return 0;
}

static double elapsed(const gg_instance *g)
{
    return ggnav_time(&((const core *)g->core)->nav);
}

static gg_status step(gg_instance *g, const char *fn, double t, double h)
{
    char why[GG_MESSAGE_SIZE / 2], a[32];
    ggnav_state saved, *nav = &CORE(g)->nav;
    double out[GGNAV_NOUTPUTS];
    if (!gg_navigator_may_step(g, fn, t, &h, nav->h))
        return GG_DISCARD;
    saved = *nav;
    if (ggnav_step(nav, g->in, h, why, sizeof why) != 0
        || !outputs_of(nav, out, why, sizeof why)) {
        *nav = saved;
        gg_format_double(t, a, sizeof a);
        gg_log(g, GG_DISCARD, "%s(t=%s s): %s; step refused, state unchanged", fn, a, why);
        return GG_DISCARD;
    }
    memcpy(g->out, out, sizeof out);
    return GG_OK;
}

/* In initialization mode, outputs follow the parameters set so far. */
static gg_status outputs(gg_instance *g, const char *fn)
{
    char why[GG_MESSAGE_SIZE / 2];
    ggnav_state nav;
    int i;
    if (g->mode != GG_INITIALISING || !CORE(g)->out_stale)
        return GG_OK;
    CORE(g)->out_stale = 0;
    if (build(g->par, &nav, why, sizeof why) == 0 && outputs_of(&nav, g->out, why, sizeof why))
        return GG_OK;
    for (i = 0; i < GGNAV_NOUTPUTS; i++)
        g->out[i] = NAN;
    gg_log(g, GG_WARNING, "%s: the outputs are undefined (NaN) while the parameters are "
           "invalid: %s", fn, why);
    return GG_WARNING;
}

/* --------------------------------------------------------------- FMU state */

/* The fields, in order (docs/fmu_state.md, "Native GGNavigator"): the common ones, the
 * navigator's. */
static const ggfmu_field FIELDS[GG_NNAV_FIELDS] = {GG_COMMON_FIELDS, GG_NAVIGATOR_FIELDS};

static void save(const gg_instance *g, gg_snapshot *s)
{
    *NAV_OF(s) = ((const core *)g->core)->nav;
}

static gg_status restore(gg_instance *g, const char *fn, const gg_snapshot *s)
{
    (void)fn;
    CORE(g)->nav = *NAV_OF(s);
    CORE(g)->out_stale = 1;
    if (s->mode & GG_RUNNING) {
        ggnav_outputs(&CORE(g)->nav, g->out);   /* finite: checked when the state was made */
        CORE(g)->out_stale = 0;
    }
    return GG_OK;
}

static void write_fields(ggfmu_writer *w, const gg_snapshot *s)
{
    gg_navigator_write(w, NAV_OF(s));
}

static int read_fields(gg_instance *g, ggfmu_reader *r, gg_snapshot *s, const uint32_t count[],
                       const unsigned char *const data[])
{
    ggnav_state *nav = NAV_OF(s);
    char why[256];
    long long k;
    uint32_t i;
    const int running = (s->mode & GG_RUNNING) != 0;
    (void)g;
    if (!gg_navigator_read_k(r, count, data, running, &k))
        return 0;
    memset(nav, 0, sizeof *nav);
    if (running) {
        if (ggnav_init(nav, *PAR(s->par, L), *PAR(s->par, omega_e), PAR(s->par, r0_x),
                       PAR(s->par, v0_x), PAR(s->par, g0_x), PAR(s->par, w0_x),
                       PAR(s->par, q0_w), why, sizeof why) != 0)
            return ggfmu_fail(r, "its parameters are invalid: %s", why);
        if (parameter_problem(s->par, why, sizeof why) != 0)
            return ggfmu_fail(r, "its parameters are invalid: %s", why);
    }
    nav->k = k;
    if (!gg_navigator_read(r, count, data, nav))
        return 0;
    if (running) {
        double out[GGNAV_NOUTPUTS];
        if (!gg_navigator_check_running(r, nav, s->t0))
            return 0;
        ggnav_outputs(nav, out);
        for (i = 0; i < GGNAV_NOUTPUTS; i++)
            if (!isfinite(out[i]))
                return ggfmu_fail(r, "its outputs are not finite (%s)",
                                  ggnav_scalar_name[GGNAV_FIRST_OUTPUT + i]);
    } else {
        if (!gg_navigator_check_none(r, nav))
            return 0;
        memset(nav, 0, sizeof *nav);
    }
    return 1;
}

/* ------------------------------------------------------------------ model */

const gg_model ggfmu_this_model = {
    GGNAV_MODEL_IDENTIFIER, GGNAV_TOKEN, GGNAV_BUILD_ID, "navigator",
    GGNAV_NPARAMETERS, GGNAV_NINPUTS, GGNAV_NOUTPUTS, 0, GGNAV3_NVARIABLES,
    ggnav_scalar_name, ggnav_start, NULL, ggnav3_first, ggnav3_size, ggnav_log_category,
    sizeof(core), sizeof(ggnav_state), FIELDS, GG_NNAV_FIELDS,
    defaults, changed, initialise, elapsed, step, outputs,
    NULL, NULL, NULL, NULL,
    save, restore, write_fields, read_fields,
};
