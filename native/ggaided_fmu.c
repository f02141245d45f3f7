/* The GGAidedNavigator FMU's lifecycle and values around the aided core, shared by
 * the FMI 2.0 and FMI 3.0 wrappers (see ggaided_fmu.h): GGNavigator's (ggnav_fmu.c)
 * with the aiding inputs, their Boolean flags and the filter. It mirrors the lifecycle
 * of the Python slave (ggins/fmi/slave.py, fmu_src/ggaided_slave.py) where FMI allows,
 * and does what pythonfmu cannot: invalid parameters make exitInitializationMode
 * return an error naming the parameter.
 */
#include "ggaided_fmu.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The generated interface and the core agree on the sizes. */
typedef char gg_inputs_are_readings_and_aiding[GGAIDED_NINPUTS == GGNAV_NREADINGS + 11 ? 1 : -1];
typedef char gg_parameters_are_the_core_s[GGAIDED_NPARAMETERS == 18 + GGA_NSETTINGS ? 1 : -1];
typedef char gg_outputs_are_the_core_s[GGAIDED_NOUTPUTS == GGA_NOUTPUTS + GGA_NF * GGA_NF ? 1 : -1];
typedef char gg_booleans_are_the_flags[GGAIDED_NBOOLEANS == 3 ? 1 : -1];
typedef char gg_settings_are_the_parameters[GGAIDED_VR_st_sigma - GGAIDED_VR_filter_interval
                                            == GGA_NSETTINGS - 1 ? 1 : -1];

#define MESSAGE_SIZE 1024

/* Parameter i of the block, by name (the core's argument order is the table's). */
#define PAR(g, name) (&(g)->par[GGAIDED_VR_##name - GGAIDED_FIRST_PARAMETER])

/* ------------------------------------------------------------------ helpers */

void gg_format_double(double v, char *buf, size_t n)
{
    int digits;
    if (n == 0)
        return;
    if (isnan(v) || isinf(v)) {
        snprintf(buf, n, "%s", isnan(v) ? "nan" : v > 0 ? "inf" : "-inf");
        return;
    }
    for (digits = 1; digits <= 17; digits++) {   /* shortest round trip, as Python's repr */
        snprintf(buf, n, "%.*g", digits, v);
        if (strtod(buf, NULL) == v)
            break;
    }
}

const char *gg_mode_name(int mode)
{
    switch (mode) {
    case GG_INSTANTIATED: return "instantiated";
    case GG_INITIALISING: return "initialising";
    case GG_STEPPING: return "initialised";
    case GG_TERMINATED: return "terminated";
    case GG_FAILED: return "failed";
    default: return "unknown";
    }
}

static int category_of(gg_status status)
{
    switch (status) {
    case GG_WARNING: return GGAIDED_LOG_STATUSWARNING;
    case GG_DISCARD: return GGAIDED_LOG_STATUSDISCARD;
    case GG_ERROR:
    case GG_FATAL: return GGAIDED_LOG_STATUSERROR;
    default: return GGAIDED_LOG_ALL;
    }
}

void gg_log(const gg_instance *g, gg_status status, const char *format, ...)
{
    char message[MESSAGE_SIZE];
    int prefix, category = category_of(status);
    va_list args;
    if (!g || !g->host.log)
        return;
    if (!(g->log_mask & (1u << category)) && !(g->log_mask & (1u << GGAIDED_LOG_ALL)))
        return;
    prefix = snprintf(message, sizeof message, "%s: ", GGAIDED_MODEL_IDENTIFIER);
    va_start(args, format);
    vsnprintf(message + prefix, sizeof message - (size_t)prefix, format, args);
    va_end(args);
    g->host.log(g, status, ggaided_log_category[category], message);
}

int gg_allowed(gg_instance *g, const char *fn, int mask)
{
    if (!g)
        return 0;
    if (g->mode & mask)
        return 1;
    gg_log(g, GG_ERROR, "%s: not allowed in state %s", fn, gg_mode_name(g->mode));
    return 0;
}

void gg_settings(const double par[GGAIDED_NPARAMETERS], gga_settings *set)
{
    const double *p = &par[GGAIDED_VR_filter_interval - GGAIDED_FIRST_PARAMETER];
    set->interval = p[0]; set->sig0_r = p[1]; set->sig0_v = p[2]; set->sig0_g = p[3];
    set->sig0_att = p[4]; set->sig0_w = p[5]; set->noise_psd = p[6]; set->resolution = p[7];
    set->bias_sigma = p[8]; set->baro_sigma = p[9]; set->gnss_sigma_r = p[10];
    set->gnss_sigma_v = p[11]; set->st_sigma = p[12];
}

/* The aided navigator from the parameters (aidingslave.aided_navigator): 0, or
 * nonzero and why. Non-finite parameters are named as the FMU names them. */
static int build(const gg_instance *g, gga_state *nav, char *why, size_t n)
{
    char v[32];
    gga_settings set;
    size_t pos = 0;
    int i;
    for (i = 0; i < GGAIDED_NPARAMETERS; i++) {
        if (!isfinite(g->par[i]) && pos < n) {
            gg_format_double(g->par[i], v, sizeof v);
            pos += (size_t)snprintf(why + pos, n - pos, "%s%s = %s", pos ? ", "
                                    : "parameters not finite: ",
                                    ggaided_scalar_name[GGAIDED_FIRST_PARAMETER + i], v);
        }
    }
    if (pos)
        return 1;
    if (gg_parameter_problem(g->par, why, n) != 0)
        return 1;
    gg_settings(g->par, &set);
    return gga_init(nav, g->par, &set, why, n);
}

/* The ranges outside which no step can be finite (native/README.md, docs/fmu_state.md;
 * the same as ggins.fmi.navslave.PARAMETER_RANGES): each a scalar or the norm of a
 * vector, [lo, hi]. Inside them every product the step forms (omega_e r0, |v0|^2, ...)
 * stays far from overflow. */
static const struct { const char *name; int vr, size; double lo, hi; const char *unit; }
RANGES[] = {
    {"L", GGAIDED_VR_L, 1, 1e-6, 1e3, "m"},
    {"omega_e", GGAIDED_VR_omega_e, 1, 0.0, 1e-3, "rad/s"},
    {"r0", GGAIDED_VR_r0_x, 3, 6.0e6, 5e7, "m"},
    {"v0", GGAIDED_VR_v0_x, 3, 0.0, 1e5, "m/s"},
    {"g0", GGAIDED_VR_g0_x, 3, 0.0, 1e3, "m/s2"},
    {"w0", GGAIDED_VR_w0_x, 3, 0.0, 1e3, "rad/s"},
    /* The filter's: its initial sigmas inside the bounds of a reachable covariance
     * (ggaided_fmustate.c, fmu_src/ggaided_slave.py _SIGMA_BOUNDS), the instrument's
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

int gg_parameter_problem(const double par[GGAIDED_NPARAMETERS], char *why, size_t n)
{
    char v[32], lo[32], hi[32];
    size_t r;
    int i;
    for (r = 0; r < sizeof RANGES / sizeof RANGES[0]; r++) {
        const double *x = &par[RANGES[r].vr - GGAIDED_FIRST_PARAMETER];
        double m = 0.0;
        for (i = 0; i < RANGES[r].size; i++)
            m = RANGES[r].size == 1 ? fabs(x[0]) : hypot(m, x[i]);
        if (m >= RANGES[r].lo && m <= RANGES[r].hi)
            continue;
        gg_format_double(m, v, sizeof v);
        gg_format_double(RANGES[r].lo, lo, sizeof lo);
        gg_format_double(RANGES[r].hi, hi, sizeof hi);
        snprintf(why, n, "parameter %s%s%s = %s %s is outside [%s, %s] %s: no step could be "
                 "finite", RANGES[r].size == 1 ? "" : "|", RANGES[r].name,
                 RANGES[r].size == 1 ? "" : "|", v, RANGES[r].unit, lo, hi, RANGES[r].unit);
        return 1;
    }
    for (r = 0; r < sizeof SIGMAS / sizeof SIGMAS[0]; r++) {
        const double x = par[SIGMAS[r].vr - GGAIDED_FIRST_PARAMETER];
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

int gg_outputs_of(const gga_state *nav, double out[GGAIDED_NOUTPUTS], char *why, size_t n)
{
    size_t pos = 0;
    int i, ok = 1;
    gga_outputs(nav, out);
    gga_covariance(nav, out + GGA_NOUTPUTS);
    for (i = 0; i < GGAIDED_NOUTPUTS; i++) {
        if (!isfinite(out[i])) {
            if (ok && n)
                pos += (size_t)snprintf(why, n, "non-finite outputs");
            if (pos < n)
                pos += (size_t)snprintf(why + pos, n - pos, " %s",
                                        ggaided_scalar_name[GGAIDED_FIRST_OUTPUT + i]);
            ok = 0;
        }
    }
    return ok;
}

static void defaults(gg_instance *g)
{
    int i;
    memcpy(g->par, ggaided_start + GGAIDED_FIRST_PARAMETER, sizeof g->par);
    memcpy(g->in, ggaided_start + GGAIDED_FIRST_INPUT, sizeof g->in);
    memset(&g->nav, 0, sizeof g->nav);
    for (i = 0; i < GGAIDED_NBOOLEANS; i++)
        g->flags[i] = ggaided_boolean_start[i];
    g->t0 = 0.0;
    g->out_stale = 1;
    g->mode = GG_INSTANTIATED;
}

/* --------------------------------------------------------------- lifecycle */

gg_instance *gg_new(const char *name, const gg_host *host, int logging_on)
{
    gg_instance *g;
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
    g->tag = GG_INSTANCE_TAG;
    g->host = *host;
    /* Warnings, discards and errors are always logged; information on request. */
    g->log_mask = (1u << GGAIDED_LOG_STATUSWARNING) | (1u << GGAIDED_LOG_STATUSDISCARD)
                  | (1u << GGAIDED_LOG_STATUSERROR) | (logging_on ? 1u << GGAIDED_LOG_ALL : 0u);
    defaults(g);
    return g;
}

gg_instance *gg_instance_of(void *handle)
{
    gg_instance *g = handle;
    return g && g->tag == GG_INSTANCE_TAG ? g : NULL;
}

void gg_free(gg_instance *g)
{
    void (*release)(void *);
    if (!g)
        return;
    release = g->host.release;
    gg_free_states(g);
    g->tag = 0;
    release(g->name);
    release(g);
}

gg_status gg_set_logging(gg_instance *g, const char *fn, int on, size_t n,
                         const char *const categories[])
{
    unsigned mask = 0;
    size_t i;
    int c;
    if (!g)
        return GG_ERROR;
    if (n == 0) {
        mask = (1u << GGAIDED_NLOG_CATEGORIES) - 1;
    } else {
        if (!categories)
            return gg_unsupported(g, fn, "categories is NULL");
        for (i = 0; i < n; i++) {
            for (c = 0; c < GGAIDED_NLOG_CATEGORIES; c++)
                if (categories[i] && strcmp(categories[i], ggaided_log_category[c]) == 0)
                    break;
            if (c == GGAIDED_NLOG_CATEGORIES) {
                gg_log(g, GG_ERROR, "%s: unknown log category \"%s\"", fn,
                       categories[i] ? categories[i] : "(null)");
                return GG_ERROR;
            }
            mask |= 1u << c;
        }
    }
    g->log_mask = on ? g->log_mask | mask : g->log_mask & ~mask;
    return GG_OK;
}

gg_status gg_setup(gg_instance *g, const char *fn, double start_time)
{
    char t[32];
    if (!gg_allowed(g, fn, GG_INSTANTIATED))
        return GG_ERROR;
    if (!isfinite(start_time)) {
        gg_format_double(start_time, t, sizeof t);
        gg_log(g, GG_ERROR, "%s: the start time %s s is not finite", fn, t);
        return GG_ERROR;
    }
    g->t0 = start_time;
    return GG_OK;
}

gg_status gg_enter_initialisation(gg_instance *g, const char *fn)
{
    if (!gg_allowed(g, fn, GG_INSTANTIATED))
        return GG_ERROR;
    g->mode = GG_INITIALISING;
    return GG_OK;
}

gg_status gg_exit_initialisation(gg_instance *g, const char *fn)
{
    char why[MESSAGE_SIZE / 2];
    if (!gg_allowed(g, fn, GG_INITIALISING))
        return GG_ERROR;
    if (build(g, &g->nav, why, sizeof why) != 0
        || !gg_outputs_of(&g->nav, g->out, why, sizeof why)) {
        gg_log(g, GG_ERROR, "%s: invalid parameters: %s; reset the instance, set valid "
               "parameters and initialise again", fn, why);
        memset(&g->nav, 0, sizeof g->nav);
        g->mode = GG_FAILED;
        return GG_ERROR;
    }
    g->out_stale = 0;
    g->mode = GG_STEPPING;
    return GG_OK;
}

double gg_time(const gg_instance *g)
{
    return g->t0 + ggnav_time(&g->nav.d.nav);
}

/* A refused measurement: a warning; the step goes on (AidedNavigator._refuse). */
static void refused(void *context, const char *message)
{
    gg_log(context, GG_WARNING, "%s", message);
}

gg_status gg_do_step(gg_instance *g, const char *fn, double t, double h)
{
    char why[MESSAGE_SIZE / 2], a[32], b[32];
    gga_sample z;
    double expected, fixed;
    const double *aid = g->in + GGNAV_NREADINGS;   /* baro_h, gnss_r, gnss_v, st_q */
    if (!gg_allowed(g, fn, GG_STEPPING))
        return GG_ERROR;
    if (!(h > 0.0 && isfinite(h))) {
        gg_format_double(t, a, sizeof a);
        gg_format_double(h, b, sizeof b);
        gg_log(g, GG_DISCARD, "%s(t=%s s): step size %s s must be positive and finite; "
               "step refused, state unchanged", fn, a, b);
        return GG_DISCARD;
    }
    fixed = g->nav.d.nav.h;
    if (fixed != 0.0 && h != fixed && fabs(h - fixed) <= 1e-9 * fixed)
        h = fixed;          /* rounding in the host's step arithmetic: the fixed step */
    expected = gg_time(g);
    if (!(fabs(t - expected) <= 0.25 * h)) {
        gg_format_double(t, a, sizeof a);
        gg_format_double(expected, b, sizeof b);
        gg_log(g, GG_DISCARD, "%s(t=%s s): the navigator is at t = %s s; a step was skipped "
               "or repeated without restoring the FMU state; step refused, state unchanged",
               fn, a, b);
        return GG_DISCARD;
    }
    z.baro_valid = g->flags[0];
    z.gnss_valid = g->flags[1];
    z.st_valid = g->flags[2];
    z.baro_h = aid[0];
    memcpy(z.gnss_r, aid + 1, sizeof z.gnss_r);
    memcpy(z.gnss_v, aid + 4, sizeof z.gnss_v);
    memcpy(z.st_q, aid + 7, sizeof z.st_q);
    if (gga_step(&g->nav, g->in, h, &z, refused, g, why, sizeof why) != 0) {
        gg_format_double(t, a, sizeof a);    /* the core undid the step (its outputs too) */
        gg_log(g, GG_DISCARD, "%s(t=%s s): %s; step refused, state unchanged", fn, a, why);
        return GG_DISCARD;
    }
    gg_outputs_of(&g->nav, g->out, NULL, 0);      /* finite: checked by the core */
    return GG_OK;
}

gg_status gg_terminate(gg_instance *g, const char *fn)
{
    if (!gg_allowed(g, fn, GG_STEPPING | GG_FAILED))
        return GG_ERROR;
    g->mode = GG_TERMINATED;
    return GG_OK;
}

gg_status gg_reset(gg_instance *g, const char *fn)
{
    if (!gg_allowed(g, fn, GG_ANY_STATE))
        return GG_ERROR;
    defaults(g);
    return GG_OK;
}

gg_status gg_unsupported(gg_instance *g, const char *fn, const char *why)
{
    gg_log(g, GG_ERROR, "%s: %s", fn, why);
    return GG_ERROR;
}

gg_status gg_no_such_type(gg_instance *g, const char *fn, const char *type, size_t nvr)
{
    if (nvr == 0)
        return GG_OK;
    gg_log(g, GG_ERROR, "%s: this FMU has no %s variables (%lu value references given)", fn,
           type, (unsigned long)nvr);
    return GG_ERROR;
}

/* ------------------------------------------------------------------ values */

/* Scalars [*first, *first + *count) of value reference vr; 0 if there is none.
 * FMI 3.0's time (vr 0) is the scalar -1. */
static int scalars_of(int fmi, unsigned vr, int *first, int *count)
{
    if (fmi == 2) {
        if (vr >= GGAIDED_FIRST_BOOLEAN)
            return 0;
        *first = (int)vr;
        *count = 1;
        return 1;
    }
    if (vr >= GGAIDED3_NVARIABLES || (vr > 0 && ggaided3_first[vr] >= GGAIDED_FIRST_BOOLEAN))
        return 0;
    *first = ggaided3_first[vr];
    *count = ggaided3_size[vr];
    return 1;
}

/* Check value references and the number of values; 0 (logged) if they do not fit. */
static int check_references(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                            size_t nvr, const void *values, size_t nvalues)
{
    size_t i, total = 0;
    int first, count;
    if (nvr > 0 && (!vr || !values)) {
        gg_log(g, GG_ERROR, "%s: a NULL array for %lu value references", fn, (unsigned long)nvr);
        return 0;
    }
    for (i = 0; i < nvr; i++) {
        if (!scalars_of(fmi, vr[i], &first, &count)) {
            gg_log(g, GG_ERROR, "%s: no Real variable with value reference %u", fn, vr[i]);
            return 0;
        }
        total += (size_t)count;
    }
    if (total != nvalues) {
        gg_log(g, GG_ERROR, "%s: the value references hold %lu values, %lu given", fn,
               (unsigned long)total, (unsigned long)nvalues);
        return 0;
    }
    return 1;
}

/* In initialization mode, outputs follow the parameters set so far. */
static gg_status refresh_outputs(gg_instance *g, const char *fn)
{
    char why[MESSAGE_SIZE / 2];
    int i;
    if (g->mode != GG_INITIALISING || !g->out_stale)
        return GG_OK;
    g->out_stale = 0;
    if (build(g, &g->nav, why, sizeof why) == 0 && gg_outputs_of(&g->nav, g->out, why, sizeof why))
        return GG_OK;
    for (i = 0; i < GGAIDED_NOUTPUTS; i++)
        g->out[i] = NAN;
    gg_log(g, GG_WARNING, "%s: the outputs are undefined (NaN) while the parameters are "
           "invalid: %s", fn, why);
    return GG_WARNING;
}

gg_status gg_get_reals(gg_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       double values[], size_t nvalues)
{
    gg_status status = GG_OK;
    size_t i, k = 0;
    int first = 0, count = 0, j, s;
    if (!gg_allowed(g, fn, GG_INITIALISING | GG_STEPPING | GG_TERMINATED | GG_FAILED))
        return GG_ERROR;
    if (!check_references(g, fn, fmi, vr, nvr, values, nvalues))
        return GG_ERROR;
    for (i = 0; i < nvr; i++) {
        scalars_of(fmi, vr[i], &first, &count);
        for (j = 0; j < count; j++) {
            s = first + j;
            if (s < 0)
                values[k++] = gg_time(g);
            else if (s < GGAIDED_FIRST_INPUT)
                values[k++] = g->par[s - GGAIDED_FIRST_PARAMETER];
            else if (s < GGAIDED_FIRST_OUTPUT)
                values[k++] = g->in[s - GGAIDED_FIRST_INPUT];
            else {
                if (refresh_outputs(g, fn) != GG_OK)
                    status = GG_WARNING;
                values[k++] = g->out[s - GGAIDED_FIRST_OUTPUT];
            }
        }
    }
    return status;
}

gg_status gg_set_reals(gg_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       const double values[], size_t nvalues)
{
    size_t i, k = 0;
    int first = 0, count = 0, j, s;
    if (!gg_allowed(g, fn, GG_INSTANTIATED | GG_INITIALISING | GG_STEPPING))
        return GG_ERROR;
    if (!check_references(g, fn, fmi, vr, nvr, values, nvalues))
        return GG_ERROR;
    for (i = 0; i < nvr; i++) {     /* every reference is checked before any is written */
        scalars_of(fmi, vr[i], &first, &count);
        s = first < 0 ? -1 : first;
        if (s >= GGAIDED_FIRST_INPUT && s < GGAIDED_FIRST_OUTPUT)
            continue;                                   /* inputs: always */
        if (s >= 0 && s < GGAIDED_FIRST_INPUT && g->mode != GG_STEPPING)
            continue;                                   /* parameters: until initialised */
        gg_log(g, GG_ERROR, "%s: %s %s cannot be set %s (nothing was set)", fn,
               s < 0 ? "the independent variable" : s < GGAIDED_FIRST_INPUT ? "parameter"
               : "output", s < 0 ? "time" : ggaided_scalar_name[s],
               s >= 0 && s < GGAIDED_FIRST_INPUT ? "after initialization" : "by the host");
        return GG_ERROR;
    }
    for (i = 0; i < nvr; i++) {
        scalars_of(fmi, vr[i], &first, &count);
        for (j = 0; j < count; j++, k++) {
            s = first + j;
            if (s < GGAIDED_FIRST_INPUT) {
                g->par[s - GGAIDED_FIRST_PARAMETER] = values[k];
                g->out_stale = 1;
            } else {
                g->in[s - GGAIDED_FIRST_INPUT] = values[k];
            }
        }
    }
    return GG_OK;
}

/* ---------------------------------------------------------------- Booleans */

/* The flag of a Boolean value reference, or -1. */
static int flag_of(int fmi, unsigned vr)
{
    int s;
    if (fmi == 2)
        s = vr >= GGAIDED_FIRST_BOOLEAN && vr < GGAIDED_NSCALARS ? (int)vr : -1;
    else
        s = vr > 0 && vr < GGAIDED3_NVARIABLES ? ggaided3_first[vr] : -1;
    return s >= GGAIDED_FIRST_BOOLEAN ? s - GGAIDED_FIRST_BOOLEAN : -1;
}

static int check_flags(gg_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       const void *values)
{
    size_t i;
    if (nvr > 0 && (!vr || !values)) {
        gg_log(g, GG_ERROR, "%s: a NULL array for %lu value references", fn, (unsigned long)nvr);
        return 0;
    }
    for (i = 0; i < nvr; i++)
        if (flag_of(fmi, vr[i]) < 0) {
            gg_log(g, GG_ERROR, "%s: no Boolean variable with value reference %u", fn, vr[i]);
            return 0;
        }
    return 1;
}

gg_status gg_get_booleans(gg_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                          int values[])
{
    size_t i;
    if (!gg_allowed(g, fn, GG_INITIALISING | GG_STEPPING | GG_TERMINATED | GG_FAILED))
        return GG_ERROR;
    if (!check_flags(g, fn, fmi, vr, nvr, values))
        return GG_ERROR;
    for (i = 0; i < nvr; i++)
        values[i] = g->flags[flag_of(fmi, vr[i])];
    return GG_OK;
}

gg_status gg_set_booleans(gg_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                          const int values[])
{
    size_t i;
    if (!gg_allowed(g, fn, GG_INSTANTIATED | GG_INITIALISING | GG_STEPPING))
        return GG_ERROR;
    if (!check_flags(g, fn, fmi, vr, nvr, values))
        return GG_ERROR;
    for (i = 0; i < nvr; i++)                 /* inputs: any nonzero value is true */
        g->flags[flag_of(fmi, vr[i])] = values[i] != 0;
    return GG_OK;
}
