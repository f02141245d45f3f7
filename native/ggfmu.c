/* The lifecycle, logging and values of every native FMU (see ggfmu.h), around the
 * model of this library (ggfmu_this_model). It mirrors the lifecycle of the Python
 * slaves (ggins/fmi/slave.py) where FMI allows, and does what pythonfmu cannot:
 * invalid parameters make exitInitializationMode return an error naming them.
 */
#include "ggfmu.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define M (&ggfmu_this_model)
#define FIRST_INPUT (M->nparameters)
#define FIRST_OUTPUT (M->nparameters + M->ninputs)
#define FIRST_BOOLEAN (FIRST_OUTPUT + M->noutputs)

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
    case GG_WARNING: return GG_LOG_STATUSWARNING;
    case GG_DISCARD: return GG_LOG_STATUSDISCARD;
    case GG_ERROR:
    case GG_FATAL: return GG_LOG_STATUSERROR;
    default: return GG_LOG_ALL;
    }
}

void gg_log(const gg_instance *g, gg_status status, const char *format, ...)
{
    char message[GG_MESSAGE_SIZE];
    int prefix, category = category_of(status);
    va_list args;
    if (!g || !g->host.log)
        return;
    if (!(g->log_mask & (1u << category)) && !(g->log_mask & (1u << GG_LOG_ALL)))
        return;
    prefix = snprintf(message, sizeof message, "%s: ", M->identifier);
    va_start(args, format);
    vsnprintf(message + prefix, sizeof message - (size_t)prefix, format, args);
    va_end(args);
    g->host.log(g, status, M->log_category[category], message);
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

int gg_nonfinite_parameters(const double par[], char *why, size_t n)
{
    char v[32];
    size_t pos = 0;
    int i;
    for (i = 0; i < M->nparameters; i++) {
        if (!isfinite(par[i]) && pos < n) {
            gg_format_double(par[i], v, sizeof v);
            pos += (size_t)snprintf(why + pos, n - pos, "%s%s = %s", pos ? ", "
                                    : "parameters not finite: ", M->scalar_name[i], v);
        }
    }
    return pos != 0;
}

int gg_finite_outputs(const double out[], char *why, size_t n)
{
    size_t pos = 0;
    int i, ok = 1;
    for (i = 0; i < M->noutputs; i++) {
        if (!isfinite(out[i])) {
            if (ok && n)
                pos += (size_t)snprintf(why, n, "non-finite outputs");
            if (pos < n)
                pos += (size_t)snprintf(why + pos, n - pos, " %s",
                                        M->scalar_name[FIRST_OUTPUT + i]);
            ok = 0;
        }
    }
    return ok;
}

int gg_range_problem(const gg_range ranges[], size_t nranges, const double par[], char *why,
                     size_t n)
{
    char v[32], lo[32], hi[32];
    size_t r;
    int i;
    for (r = 0; r < nranges; r++) {
        const double *x = &par[ranges[r].vr];
        double m = 0.0;
        for (i = 0; i < ranges[r].size; i++)
            m = ranges[r].size == 1 ? fabs(x[0]) : hypot(m, x[i]);
        if (m >= ranges[r].lo && m <= ranges[r].hi)
            continue;
        gg_format_double(m, v, sizeof v);
        gg_format_double(ranges[r].lo, lo, sizeof lo);
        gg_format_double(ranges[r].hi, hi, sizeof hi);
        snprintf(why, n, "parameter %s%s%s = %s %s is outside [%s, %s] %s: no step could be "
                 "finite", ranges[r].size == 1 ? "" : "|", ranges[r].name,
                 ranges[r].size == 1 ? "" : "|", v, ranges[r].unit, lo, hi, ranges[r].unit);
        return 1;
    }
    return 0;
}

int gg_on_time(gg_instance *g, const char *fn, double t, double h)
{
    char a[32], b[32];
    const double expected = gg_time(g);
    if (fabs(t - expected) <= 0.25 * h)
        return 1;
    gg_format_double(t, a, sizeof a);
    gg_format_double(expected, b, sizeof b);
    gg_log(g, GG_DISCARD, "%s(t=%s s): the %s is at t = %s s; a step was skipped or repeated "
           "without restoring the FMU state; step refused, state unchanged", fn, a, M->what, b);
    return 0;
}

static void defaults(gg_instance *g)
{
    int i;
    memcpy(g->par, M->start, (size_t)M->nparameters * sizeof g->par[0]);
    memcpy(g->in, M->start + FIRST_INPUT, (size_t)M->ninputs * sizeof g->in[0]);
    for (i = 0; i < M->nbooleans; i++)
        g->flags[i] = M->boolean_start[i];
    g->t0 = 0.0;
    g->mode = GG_INSTANTIATED;
    M->defaults(g);
}

/* --------------------------------------------------------------- lifecycle */

/* The instance and its arrays in one block; the model's core aligned for any type. */
#define ALIGNED(n) (((n) + 15u) & ~(size_t)15u)

gg_instance *gg_new(const char *name, const gg_host *host, int logging_on)
{
    gg_instance *g;
    size_t len = strlen(name), reals = (size_t)(M->nparameters + M->ninputs + M->noutputs);
    const size_t at_reals = ALIGNED(sizeof *g), at_flags = at_reals + reals * sizeof(double),
                 at_core = ALIGNED(at_flags + (size_t)M->nbooleans * sizeof(int));
    char *block;
    if (!host->alloc || !host->release)
        return NULL;
    block = host->alloc(1, at_core + M->core_size);
    if (!block)
        return NULL;
    g = (gg_instance *)block;
    g->name = host->alloc(len + 1, 1);
    if (!g->name) {
        host->release(g);
        return NULL;
    }
    memcpy(g->name, name, len + 1);
    g->tag = GG_INSTANCE_TAG;
    g->model = M;
    g->host = *host;
    g->par = (double *)(block + at_reals);
    g->in = g->par + M->nparameters;
    g->out = g->in + M->ninputs;
    g->flags = (int *)(block + at_flags);
    g->core = block + at_core;
    /* Warnings, discards and errors are always logged; information on request. */
    g->log_mask = (1u << GG_LOG_STATUSWARNING) | (1u << GG_LOG_STATUSDISCARD)
                  | (1u << GG_LOG_STATUSERROR) | (logging_on ? 1u << GG_LOG_ALL : 0u);
    defaults(g);
    return g;
}

gg_instance *gg_instance_of(void *handle)
{
    gg_instance *g = handle;
    return g && g->tag == GG_INSTANCE_TAG && g->model == M ? g : NULL;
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
        mask = (1u << GG_NLOG_CATEGORIES) - 1;
    } else {
        if (!categories)
            return gg_unsupported(g, fn, "categories is NULL");
        for (i = 0; i < n; i++) {
            for (c = 0; c < GG_NLOG_CATEGORIES; c++)
                if (categories[i] && strcmp(categories[i], M->log_category[c]) == 0)
                    break;
            if (c == GG_NLOG_CATEGORIES) {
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
    M->changed(g, 1);
    return GG_OK;
}

gg_status gg_exit_initialisation(gg_instance *g, const char *fn)
{
    char why[GG_MESSAGE_SIZE / 2];
    if (!gg_allowed(g, fn, GG_INITIALISING))
        return GG_ERROR;
    if (M->initialise(g, why, sizeof why) != 0) {
        gg_log(g, GG_ERROR, "%s: invalid parameters: %s; reset the instance, set valid "
               "parameters and initialise again", fn, why);
        g->mode = GG_FAILED;
        return GG_ERROR;
    }
    g->mode = GG_STEPPING;
    return GG_OK;
}

double gg_time(const gg_instance *g)
{
    return g->t0 + M->elapsed(g);
}

gg_status gg_do_step(gg_instance *g, const char *fn, double t, double h)
{
    if (!gg_allowed(g, fn, GG_STEPPING))
        return GG_ERROR;
    return M->step(g, fn, t, h);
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

/* ------------------------------------------------------------------ values */

/* Scalars [*first, *first + *count) of Real value reference vr; 0 if there is none.
 * FMI 3.0's time (vr 0) is the scalar -1. */
static int scalars_of(int fmi, unsigned vr, int *first, int *count)
{
    if (fmi == 2) {
        if (vr >= (unsigned)FIRST_BOOLEAN)
            return 0;
        *first = (int)vr;
        *count = 1;
        return 1;
    }
    if (vr >= (unsigned)M->nvariables3 || (vr > 0 && M->first3[vr] >= FIRST_BOOLEAN))
        return 0;
    *first = M->first3[vr];
    *count = M->size3[vr];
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

gg_status gg_get_reals(gg_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       double values[], size_t nvalues)
{
    gg_status status = GG_OK;
    size_t i, k = 0;
    int first = 0, count = 0, j, s, read = 0;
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
            else if (s < FIRST_INPUT)
                values[k++] = g->par[s];
            else if (s < FIRST_OUTPUT)
                values[k++] = g->in[s - FIRST_INPUT];
            else {
                if (!read) {            /* the outputs of now, once per call */
                    status = M->outputs(g, fn);
                    read = 1;
                }
                values[k++] = g->out[s - FIRST_OUTPUT];
            }
        }
    }
    return status;
}

gg_status gg_set_reals(gg_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       const double values[], size_t nvalues)
{
    size_t i, k = 0;
    int first = 0, count = 0, j, s, parameters = 0;
    if (!gg_allowed(g, fn, GG_INSTANTIATED | GG_INITIALISING | GG_STEPPING))
        return GG_ERROR;
    if (!check_references(g, fn, fmi, vr, nvr, values, nvalues))
        return GG_ERROR;
    for (i = 0; i < nvr; i++) {     /* every reference is checked before any is written */
        scalars_of(fmi, vr[i], &first, &count);
        s = first < 0 ? -1 : first;
        if (s >= FIRST_INPUT && s < FIRST_OUTPUT)
            continue;                                   /* inputs: always */
        if (s >= 0 && s < FIRST_INPUT && g->mode != GG_STEPPING)
            continue;                                   /* parameters: until initialised */
        gg_log(g, GG_ERROR, "%s: %s %s cannot be set %s (nothing was set)", fn,
               s < 0 ? "the independent variable" : s < FIRST_INPUT ? "parameter"
               : "output", s < 0 ? "time" : M->scalar_name[s],
               s >= 0 && s < FIRST_INPUT ? "after initialization" : "by the host");
        return GG_ERROR;
    }
    for (i = 0; i < nvr; i++) {
        scalars_of(fmi, vr[i], &first, &count);
        for (j = 0; j < count; j++, k++) {
            s = first + j;
            if (s < FIRST_INPUT) {
                g->par[s] = values[k];
                parameters = 1;
            } else {
                g->in[s - FIRST_INPUT] = values[k];
            }
        }
    }
    M->changed(g, parameters);
    return GG_OK;
}

/* ---------------------------------------------------------------- Booleans */

/* The flag of a Boolean value reference, or -1. */
static int flag_of(int fmi, unsigned vr)
{
    int s;
    if (fmi == 2)
        s = vr >= (unsigned)FIRST_BOOLEAN && vr < (unsigned)(FIRST_BOOLEAN + M->nbooleans)
            ? (int)vr : -1;
    else
        s = vr > 0 && vr < (unsigned)M->nvariables3 ? M->first3[vr] : -1;
    return s >= FIRST_BOOLEAN ? s - FIRST_BOOLEAN : -1;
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

gg_status gg_get_booleans(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                          size_t nvr, int values[])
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

gg_status gg_set_booleans(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                          size_t nvr, const int values[])
{
    size_t i;
    if (!gg_allowed(g, fn, GG_INSTANTIATED | GG_INITIALISING | GG_STEPPING))
        return GG_ERROR;
    if (!check_flags(g, fn, fmi, vr, nvr, values))
        return GG_ERROR;
    for (i = 0; i < nvr; i++)                 /* inputs: any nonzero value is true */
        g->flags[flag_of(fmi, vr[i])] = values[i] != 0;
    M->changed(g, 0);
    return GG_OK;
}
