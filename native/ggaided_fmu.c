/* GGAidedNavigator in the native FMU layer (ggfmu.h): the aided core (ggaided_core.h,
 * GGNavigator's core under the filter) and what only it knows: its parameter ranges
 * (GGNavigator's and the filter's), building it at exitInitializationMode, its step
 * with the aiding inputs and their Boolean flags, its outputs (the covariance P
 * included), and its fields of the FMU state (docs/fmu_state.md, "Native
 * GGAidedNavigator": GGNavigator's, then the filter's and the flags) with their
 * validation. It mirrors the Python slave (ggins/fmi/slave.py, fmu_src/ggaided_slave.py)
 * where FMI allows.
 */
#include "ggfmu.h"
#include "ggfmu_navigator.h"
#include "ggaided_build.h"
#include "ggaided_core.h"
#include "ggaided_variables.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

GG_CHECK_INTERFACE(GGAIDED);
/* The generated interface and the core agree on the sizes. */
typedef char gg_inputs_are_readings_and_aiding[GGAIDED_NINPUTS == GGNAV_NREADINGS + 11 ? 1 : -1];
typedef char gg_parameters_are_the_core_s[GGAIDED_NPARAMETERS == 18 + GGA_NSETTINGS ? 1 : -1];
typedef char gg_outputs_are_the_core_s[GGAIDED_NOUTPUTS == GGA_NOUTPUTS + GGA_NF * GGA_NF ? 1 : -1];
typedef char gg_booleans_are_the_flags[GGAIDED_NBOOLEANS == 3 ? 1 : -1];
typedef char gg_booleans_follow_the_reals[GGAIDED_FIRST_BOOLEAN
                                          == GGAIDED_FIRST_OUTPUT + GGAIDED_NOUTPUTS ? 1 : -1];
typedef char gg_settings_are_the_parameters[GGAIDED_VR_st_sigma - GGAIDED_VR_filter_interval
                                            == GGA_NSETTINGS - 1 ? 1 : -1];

#define NF GGA_NF
#define N GGA_N
#define NN GGA_N_NAV
#define NB GGA_NB

/* The model's part of an instance; an FMU state's is the aided navigator (zeros
 * before initialization). */
typedef struct {
    int out_stale;              /* initialization mode: outputs to recompute */
    int out_due;                /* stepped: outputs not yet taken from the navigator */
    gga_state nav;              /* the aided navigator, valid from the end of initialization on */
} core;
#define CORE(g) ((core *)(g)->core)
#define NAV_OF(s) ((gga_state *)(s)->core)

/* ------------------------------------------------------------- parameters */

/* The core's settings from the parameter block. */
static void settings(const double par[GGAIDED_NPARAMETERS], gga_settings *set)
{
    const double *p = &par[GGAIDED_VR_filter_interval - GGAIDED_FIRST_PARAMETER];
    set->interval = p[0]; set->sig0_r = p[1]; set->sig0_v = p[2]; set->sig0_g = p[3];
    set->sig0_att = p[4]; set->sig0_w = p[5]; set->noise_psd = p[6]; set->resolution = p[7];
    set->bias_sigma = p[8]; set->baro_sigma = p[9]; set->gnss_sigma_r = p[10];
    set->gnss_sigma_v = p[11]; set->st_sigma = p[12];
}

/* The ranges outside which no step can be finite (native/README.md, docs/fmu_state.md;
 * the same as ggins.fmi.navslave.PARAMETER_RANGES): each a scalar or the norm of a
 * vector, [lo, hi]. Inside them every product the step forms (omega_e r0, |v0|^2, ...)
 * stays far from overflow. */
static const gg_range RANGES[] = {
    {"L", GGAIDED_VR_L, 1, 1e-6, 1e3, "m"},
    {"omega_e", GGAIDED_VR_omega_e, 1, 0.0, 1e-3, "rad/s"},
    {"r0", GGAIDED_VR_r0_x, 3, 6.0e6, 5e7, "m"},
    {"v0", GGAIDED_VR_v0_x, 3, 0.0, 1e5, "m/s"},
    {"g0", GGAIDED_VR_g0_x, 3, 0.0, 1e3, "m/s2"},
    {"w0", GGAIDED_VR_w0_x, 3, 0.0, 1e3, "rad/s"},
    /* The filter's: its initial sigmas inside the bounds of a reachable covariance
     * (read_filter below, fmu_src/ggaided_slave.py _SIGMA_BOUNDS), the instrument's
     * noise far below a g. */
    {"filter_interval", GGAIDED_VR_filter_interval, 1, 1e-6, 1e4, "s"},
    {"sig0_r", GGAIDED_VR_sig0_r, 1, 1e-30, 5e7, "m"},
    {"sig0_v", GGAIDED_VR_sig0_v, 1, 1e-30, 1e5, "m/s"},
    {"sig0_g", GGAIDED_VR_sig0_g, 1, 1e-30, 1e3, "m/s2"},
    {"sig0_att", GGAIDED_VR_sig0_att, 1, 1e-30, 10.0, "rad"},
    {"sig0_w", GGAIDED_VR_sig0_w, 1, 1e-30, 1e3, "rad/s"},
    {"noise_psd", GGAIDED_VR_noise_psd, 1, 0.0, 1.0, "m/s2/Hz0.5"},
    {"resolution", GGAIDED_VR_resolution, 1, 0.0, 1.0, "m/s2"},
    {"bias_sigma", GGAIDED_VR_bias_sigma, 1, 0.0, 1.0, "m/s2"},
};

/* A measurement's sigma: 0 (not used) or in [lo, hi]. */
static const struct { const char *name; int vr; double lo, hi; const char *unit; }
SIGMAS[] = {
    {"baro_sigma", GGAIDED_VR_baro_sigma, 1e-6, 1e4, "m"},
    {"gnss_sigma_r", GGAIDED_VR_gnss_sigma_r, 1e-6, 5e7, "m"},
    {"gnss_sigma_v", GGAIDED_VR_gnss_sigma_v, 1e-9, 1e5, "m/s"},
    {"st_sigma", GGAIDED_VR_st_sigma, 1e-12, 10.0, "rad"},
};

/* 0 if the parameters can give a finite step (the ranges of native/README.md,
 * GGNavigator's and the filter's), else nonzero and a message naming the parameter in
 * why[0..n). */
static int parameter_problem(const double par[GGAIDED_NPARAMETERS], char *why, size_t n)
{
    char v[32], lo[32], hi[32];
    size_t r;
    if (gg_range_problem(RANGES, sizeof RANGES / sizeof RANGES[0], par, why, n) != 0)
        return 1;
    for (r = 0; r < sizeof SIGMAS / sizeof SIGMAS[0]; r++) {
        const double x = par[SIGMAS[r].vr];
        if (x == 0.0 || (x >= SIGMAS[r].lo && x <= SIGMAS[r].hi))
            continue;
        gg_format_double(x, v, sizeof v);
        gg_format_double(SIGMAS[r].lo, lo, sizeof lo);
        gg_format_double(SIGMAS[r].hi, hi, sizeof hi);
        snprintf(why, n, "parameter %s = %s %s is neither 0 (not used) nor inside [%s, %s] %s",
                 SIGMAS[r].name, v, SIGMAS[r].unit, lo, hi, SIGMAS[r].unit);
        return 1;
    }
    return 0;
}

/* The aided navigator from the parameters (aidingslave.aided_navigator): 0, or
 * nonzero and why. Non-finite parameters are named as the FMU names them. */
static int build(const double par[], gga_state *nav, char *why, size_t n)
{
    gga_settings set;
    if (gg_nonfinite_parameters(par, why, n))
        return 1;
    if (parameter_problem(par, why, n) != 0)
        return 1;
    settings(par, &set);
    return gga_init(nav, par, &set, why, n);
}

/* The outputs of an aided navigator (GGAIDED_NOUTPUTS: gga_outputs, then P); 0 if any is
 * not finite (then why names it). */
static int outputs_of(const gga_state *nav, double out[GGAIDED_NOUTPUTS], char *why, size_t n)
{
    gga_outputs(nav, out);
    gga_covariance(nav, out + GGA_NOUTPUTS);
    return gg_finite_outputs(out, why, n);
}


/* -------------------------------------------------------------- lifecycle */

static void defaults(gg_instance *g)
{
    memset(&CORE(g)->nav, 0, sizeof CORE(g)->nav);
    CORE(g)->out_stale = 1;
    CORE(g)->out_due = 0;
}

static void changed(gg_instance *g, int parameters)
{
    if (parameters)
        CORE(g)->out_stale = 1;
}

static int initialise(gg_instance *g, char *why, size_t n)
{
    core *c = CORE(g);
    if (build(g->par, &c->nav, why, n) != 0 || !outputs_of(&c->nav, g->out, why, n)) {
        memset(&c->nav, 0, sizeof c->nav);
        return 1;
    }
    c->out_stale = 0;
    return 0;
}

static double elapsed(const gg_instance *g)
{
    return ggnav_time(&((const core *)g->core)->nav.d.nav);
}

/* A refused measurement: a warning; the step goes on (AidedNavigator._refuse). */
static void refused(void *context, const char *message)
{
    gg_log(context, GG_WARNING, "%s", message);
}

static gg_status step(gg_instance *g, const char *fn, double t, double h)
{
    char why[GG_MESSAGE_SIZE / 2], a[32];
    gga_sample z;
    gga_state *nav = &CORE(g)->nav;
    const double *aid = g->in + GGNAV_NREADINGS;   /* baro_h, gnss_r, gnss_v, st_q */
    if (!gg_navigator_may_step(g, fn, t, &h, nav->d.nav.h))
        return GG_DISCARD;
    z.baro_valid = g->flags[0];
    z.gnss_valid = g->flags[1];
    z.st_valid = g->flags[2];
    z.baro_h = aid[0];
    memcpy(z.gnss_r, aid + 1, sizeof z.gnss_r);
    memcpy(z.gnss_v, aid + 4, sizeof z.gnss_v);
    memcpy(z.st_q, aid + 7, sizeof z.st_q);
    if (gga_step(nav, g->in, h, &z, refused, g, why, sizeof why) != 0) {
        gg_format_double(t, a, sizeof a);    /* the core undid the step (its outputs too) */
        gg_log(g, GG_DISCARD, "%s(t=%s s): %s; step refused, state unchanged", fn, a, why);
        return GG_DISCARD;
    }
    CORE(g)->out_due = 1;     /* the outputs (P's 784 among them) when first read */
    return GG_OK;
}

/* The outputs of now: after a step, the navigator's, computed when first read (a host
 * that does not read them every step does not pay for them); in initialization mode,
 * those of the parameters set so far. */
static gg_status outputs(gg_instance *g, const char *fn)
{
    char why[GG_MESSAGE_SIZE / 2];
    core *c = CORE(g);
    int i;
    if (c->out_due) {                       /* after a step: computed and checked by the core */
        memcpy(g->out, c->nav.out, sizeof c->nav.out);
        gga_covariance(&c->nav, g->out + GGA_NOUTPUTS);
        c->out_due = 0;
    }
    if (g->mode != GG_INITIALISING || !c->out_stale)
        return GG_OK;
    c->out_stale = 0;
    if (build(g->par, &c->nav, why, sizeof why) == 0
        && outputs_of(&c->nav, g->out, why, sizeof why))
        return GG_OK;
    for (i = 0; i < GGAIDED_NOUTPUTS; i++)
        g->out[i] = NAN;
    gg_log(g, GG_WARNING, "%s: the outputs are undefined (NaN) while the parameters are "
           "invalid: %s", fn, why);
    return GG_WARNING;
}

/* --------------------------------------------------------------- FMU state */

/* The fields, in order (docs/fmu_state.md, "Native GGAidedNavigator"): GGNavigator's,
 * then the filter's (AidedState) and the Boolean inputs. */
enum { F_P = GG_NNAV_FIELDS, F_E, F_BIAS, F_F, F_B, F_STEPS, F_COUNTS, F_FLAGS, NFIELDS };
static const ggfmu_field FIELDS[NFIELDS] = {
    GG_COMMON_FIELDS, GG_NAVIGATOR_FIELDS, {"P", 'f'}, {"e", 'f'}, {"bias", 'f'}, {"F", 'f'},
    {"B", 'f'}, {"steps", 'i'}, {"counts", 'i'}, {"flags", 'i'}};

static void save(const gg_instance *g, gg_snapshot *s)
{
    *NAV_OF(s) = ((const core *)g->core)->nav;
}

static gg_status restore(gg_instance *g, const char *fn, const gg_snapshot *s)
{
    core *c = CORE(g);
    (void)fn;
    c->nav = *NAV_OF(s);
    c->out_stale = 1;
    c->out_due = 0;
    if (s->mode & GG_RUNNING) {
        outputs_of(&c->nav, g->out, NULL, 0);   /* finite: checked when the state was made */
        c->out_stale = 0;
    }
    return GG_OK;
}

static void write_fields(ggfmu_writer *w, const gg_snapshot *s)
{
    const ggnav_state *nav = &NAV_OF(s)->d.nav;
    const gga_dynamic *d = &NAV_OF(s)->d;
    const long long k = nav->k, steps[3] = {d->k_lin, d->k_P, d->every};
    const long long flags[GGAIDED_NBOOLEANS] = {s->flags[0], s->flags[1], s->flags[2]};
    const int running = (s->mode & GG_RUNNING) != 0;
    gg_navigator_write(w, nav);
    ggfmu_put_field(w, F_P, running ? NF * NF : 0, d->P);
    ggfmu_put_field(w, F_E, running ? NF : 0, d->e);
    ggfmu_put_field(w, F_BIAS, running ? NB : 0, d->bias);
    ggfmu_put_field(w, F_F, k >= 1 ? N * N : 0, d->F);
    ggfmu_put_field(w, F_B, k >= 1 ? N * NB : 0, d->B);
    ggfmu_put_field(w, F_STEPS, running ? 3 : 0, steps);
    ggfmu_put_field(w, F_COUNTS, running ? 2 * GGA_NMEAS : 0, d->counts);
    ggfmu_put_field(w, F_FLAGS, GGAIDED_NBOOLEANS, flags);
}

/* The Boolean inputs: three of 0 or 1. */
static int read_flags(ggfmu_reader *r, uint32_t count, const unsigned char *data, int flags[])
{
    long long v[GGAIDED_NBOOLEANS];
    int i;
    if (count != GGAIDED_NBOOLEANS)
        return ggfmu_fail(r, "%s", "the field \"flags\" must hold the 3 Boolean inputs");
    memcpy(v, data, sizeof v);
    for (i = 0; i < GGAIDED_NBOOLEANS; i++) {
        if (v[i] != 0 && v[i] != 1)
            return ggfmu_fail(r, "%s", "a Boolean input other than 0 and 1");
        flags[i] = (int)v[i];
    }
    return 1;
}

/* 1 if P is positive semi-definite to rounding: the Cholesky factorisation of
 * P + 1e-9 max(diag P) I has positive pivots (the Python's test is the same margin on
 * the smallest eigenvalue, fmu_src/ggaided_slave.py check_filter). */
static int semidefinite(const double P[NF][NF])
{
    double L[NF][NF], scale = 1e-300;
    int i, j, k;
    for (i = 0; i < NF; i++)
        if (P[i][i] > scale)
            scale = P[i][i];
    for (j = 0; j < NF; j++) {
        double d = P[j][j] + 1e-9 * scale;
        for (k = 0; k < j; k++)
            d -= L[j][k] * L[j][k];
        if (!(d > 0.0))
            return 0;
        L[j][j] = sqrt(d);
        for (i = j + 1; i < NF; i++) {
            double v = P[i][j];
            for (k = 0; k < j; k++)
                v -= L[i][k] * L[j][k];
            L[i][j] = v / L[j][j];
        }
    }
    return 1;
}

/* The filter's part of a running state (AidedState), checked against everything a
 * run can reach (fmu_src/ggaided_slave.py check_filter, and more): the covariance
 * symmetric, positive semi-definite, its variances bounded and positive where the
 * initial one's are; the estimate fed back; the biases inside any accelerometer's; the
 * linearisation of the navigator's structure and bounded; the step counters those of
 * the step and the filter interval; the counts those of the sensors used. */
static int read_filter(ggfmu_reader *r, gga_state *a, const uint32_t count[],
                       const unsigned char *const data[])
{
    /* Bounds on the 1-sigma per block (dr, dv, dg, phi, dw, bf, then bs and ba as a
     * reading bias over the baseline, bh), as the Python's _SIGMA_BOUNDS. */
    static const double BOUND[6] = {5e7, 1e5, 1e3, 10.0, 1e3, 10.0};
    const double L = a->d.nav.L, reading_bias = 10.0;
    gga_dynamic *d = &a->d;
    const long long k = d->nav.k;
    long long steps[3], counts[2 * GGA_NMEAS], every = 0;
    int i, j, m;
    if (!ggfmu_get_doubles(r, F_P, count[F_P], data[F_P], &d->P[0][0], NF * NF, 1)
        || !ggfmu_get_doubles(r, F_E, count[F_E], data[F_E], d->e, NF, 1)
        || !ggfmu_get_doubles(r, F_BIAS, count[F_BIAS], data[F_BIAS], d->bias, NB, 1)
        || !ggfmu_get_doubles(r, F_F, count[F_F], data[F_F], &d->F[0][0], k >= 1 ? N * N : 0, 1)
        || !ggfmu_get_doubles(r, F_B, count[F_B], data[F_B], &d->B[0][0], k >= 1 ? N * NB : 0, 1))
        return 0;
    for (i = 0; i < NF; i++) {
        const double bound = i < 18 ? BOUND[i / 3] : i < N ? reading_bias / L : 1e4;
        for (j = 0; j < i; j++)
            if (d->P[i][j] != d->P[j][i])
                return ggfmu_fail(r, "%s", "the covariance P is not symmetric");
        if (!(d->P[i][i] <= bound * bound))
            return ggfmu_fail(r, "%s", "a variance of P above its bound (docs/fmu_state.md)");
        if (a->P0[i][i] > 0.0 && !(d->P[i][i] > 0.0))
            return ggfmu_fail(r, "%s", "a variance of P is zero (or negative) where the initial P "
                        "is not");
    }
    if (!semidefinite((const double (*)[NF])d->P))
        return ggfmu_fail(r, "%s", "the covariance P is not positive semi-definite");
    for (i = 0; i < N; i++)
        if (d->e[i] != 0.0)
            return ggfmu_fail(r, "%s", "a filter estimate that the closed loop has not fed back");
    if (!(fabs(d->e[N]) <= 1e4))
        return ggfmu_fail(r, "%s", "a baro bias estimate above 1e4 m");
    for (i = 0; i < NB; i++)
        if (!(fabs(d->bias[i]) <= (i < 3 ? reading_bias : reading_bias / L)))
            return ggfmu_fail(r, "%s", "a decoded-sample bias beyond any accelerometer's");
    if (k >= 1) {
        for (i = 0; i < N; i++)
            for (j = 0; j < N; j++) {
                const double want = i >= NN ? 0.0 : j >= NN ? d->B[i][j - NN] : d->F[i][j];
                if (!(fabs(d->F[i][j]) <= 1e7) || d->F[i][j] != want)
                    return ggfmu_fail(r, "%s", "a linearisation F that is not of the navigator's "
                                "error model (its bias rows and columns) or out of bounds");
            }
        for (i = 0; i < N; i++)
            for (j = 0; j < NB; j++)
                if (!(fabs(d->B[i][j]) <= 1e7) || (i >= NN && d->B[i][j] != 0.0))
                    return ggfmu_fail(r, "%s", "a noise matrix B that is not of the navigator's "
                                "error model or out of bounds");
    }
    if (count[F_STEPS] != 3 || count[F_COUNTS] != 2 * GGA_NMEAS)
        return ggfmu_fail(r, "%s", "the filter's step counters or measurement counts are missing");
    memcpy(steps, data[F_STEPS], sizeof steps);
    memcpy(counts, data[F_COUNTS], sizeof counts);
    if (k >= 1) {                      /* gga_step's filter interval in steps */
        const double e = nearbyint(a->set.interval / d->nav.h);
        every = e >= 1.0 ? (e < 1e15 ? (long long)e : 1000000000000000LL) : 1;
    }
    if (k == 0 ? (steps[0] || steps[1] || steps[2])
               : !(steps[2] == every && steps[0] >= 0 && steps[0] <= k - 1
                   && k - steps[0] <= every && steps[1] >= steps[0] && steps[1] <= k))
        return ggfmu_fail(r, "%s", "the filter's step counters are not those of its step and "
                    "filter interval");
    for (m = 0; m < GGA_NMEAS; m++)
        for (i = 0; i < 2; i++)
            if (counts[2 * m + i] < 0 || counts[2 * m + i] > k || (!a->used[m] && counts[2 * m + i]))
                return ggfmu_fail(r, "%s", "measurement counts out of range, or of a sensor not used");
    d->k_lin = steps[0];
    d->k_P = steps[1];
    d->every = steps[2];
    memcpy(d->counts, counts, sizeof counts);
    d->has_lin = k >= 1;
    d->has_offset = 0;                 /* the reading offset follows from the bias */
    for (i = 0; i < NB; i++)
        d->has_offset = d->has_offset || d->bias[i] != 0.0;
    if (d->has_offset) {
        double off[GGNAV_NREADINGS];
        gga_matmul(GGNAV_NREADINGS, NB, 1, &a->Dplus[0][0], 0, d->bias, 0, off);
        for (i = 0; i < GGNAV_NREADINGS; i++)
            d->offset[i] = -off[i];
    }
    a->cache_n = 0;
    return 1;
}

static int read_fields(gg_instance *g, ggfmu_reader *r, gg_snapshot *s, const uint32_t count[],
                       const unsigned char *const data[])
{
    gga_state *a = NAV_OF(s);
    ggnav_state *nav = &a->d.nav;
    char why[256];
    long long k;
    int f;
    const int running = (s->mode & GG_RUNNING) != 0;
    (void)g;
    if (!gg_navigator_read_k(r, count, data, running, &k))
        return 0;
    memset(a, 0, sizeof *a);
    if (running) {
        gga_settings set;
        if (parameter_problem(s->par, why, sizeof why) != 0)
            return ggfmu_fail(r, "its parameters are invalid: %s", why);
        settings(s->par, &set);
        if (gga_init(a, s->par, &set, why, sizeof why) != 0)
            return ggfmu_fail(r, "its parameters are invalid: %s", why);
    }
    nav->k = k;
    if (!gg_navigator_read(r, count, data, nav))
        return 0;
    if (!read_flags(r, count[F_FLAGS], data[F_FLAGS], s->flags))
        return 0;
    if (running) {
        double out[GGAIDED_NOUTPUTS];
        if (!gg_navigator_check_running(r, nav, s->t0))
            return 0;
        if (!read_filter(r, a, count, data))
            return 0;
        if (!outputs_of(a, out, why, sizeof why))
            return ggfmu_fail(r, "its outputs are not finite (%s)", why);
    } else {
        if (!gg_navigator_check_none(r, nav))
            return 0;
        for (f = F_P; f <= F_COUNTS; f++)
            if (count[f] != 0)
                return ggfmu_fail(r, "a filter field (\"%s\") in a state before initialization",
                                  FIELDS[f].name);
        memset(a, 0, sizeof *a);
    }
    return 1;
}

/* ------------------------------------------------------------------ model */

const gg_model ggfmu_this_model = {
    GGAIDED_MODEL_IDENTIFIER, GGAIDED_TOKEN, GGAIDED_BUILD_ID, "navigator",
    GGAIDED_NPARAMETERS, GGAIDED_NINPUTS, GGAIDED_NOUTPUTS, GGAIDED_NBOOLEANS,
    GGAIDED3_NVARIABLES, ggaided_scalar_name, ggaided_start, ggaided_boolean_start,
    ggaided3_first, ggaided3_size, ggaided_log_category,
    sizeof(core), sizeof(gga_state), FIELDS, NFIELDS,
    defaults, changed, initialise, elapsed, step, outputs,
    NULL, NULL, NULL, NULL,
    save, restore, write_fields, read_fields,
};
