/* FMU states of the GGAidedNavigator FMU: snapshots of an instance, their
 * serialization and its strict reader; GGNavigator's (ggnav_fmustate.c) with the
 * filter's state after the navigator's.
 *
 * The bytes follow the layout of docs/fmu_state.md (format version 2): magic
 * "GGINSFMU", version, byte-order mark, model, build, then the fields of the
 * native aided navigator in a fixed order, each with its name, type and count, then
 * the SHA-256 of everything before it. They are untrusted input: the reader checks the
 * digest first (accidental corruption), then every byte against the schema below,
 * the parameter ranges and the consistency rules (a forged blob), before it builds
 * a snapshot; it never touches the instance, so a refused blob leaves everything as
 * it was.
 *
 * Every snapshot is linked into its instance's list, so gg_free frees the ones the
 * host did not.
 */
#include "ggaided_fmu.h"
#include "ggaided_build.h"
#include "ggfmu_blob.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define SNAPSHOT_TAG 0x47474e53u       /* marks a live snapshot of this library */
#define NS GGNAV_STATE_SIZE
#define ND GGNAV_DECODED_SIZE
#define ORDER GGNAV_ORDER
#define NF GGA_NF
#define N GGA_N
#define NN GGA_N_NAV
#define NB GGA_NB

struct gg_snapshot {
    unsigned tag;
    gg_instance *owner;                /* the instance whose list holds it */
    gg_snapshot *next, **link;         /* the list: next, and the pointer to this one */
    int mode;
    double t0;
    double par[GGAIDED_NPARAMETERS];
    double in[GGAIDED_NINPUTS];
    int flags[GGAIDED_NBOOLEANS];
    gga_state nav;                     /* zeros before initialization */
};

/* The fields, in order (docs/fmu_state.md, "Native GGAidedNavigator"): GGNavigator's,
 * then the filter's (AidedState) and the Boolean inputs. */
enum { F_MODE, F_T0, F_PARAMETERS, F_INPUTS, F_K, F_H, F_X, F_LO, F_HIST, F_START, F_REPORT,
       F_U, F_P, F_E, F_BIAS, F_F, F_B, F_STEPS, F_COUNTS, F_FLAGS, NFIELDS };
static const ggfmu_field FIELDS[NFIELDS] = {
    {"mode", 's'}, {"t0", 'f'}, {"parameters", 'f'}, {"inputs", 'f'}, {"k", 'i'}, {"h", 'f'},
    {"x", 'f'}, {"lo", 'f'}, {"hist", 'f'}, {"start", 'f'}, {"report", 'f'}, {"u", 'f'},
    {"P", 'f'}, {"e", 'f'}, {"bias", 'f'}, {"F", 'f'}, {"B", 'f'}, {"steps", 'i'},
    {"counts", 'i'}, {"flags", 'i'}};
static const int SERIALIZABLE = GG_INSTANTIATED | GG_INITIALISING | GG_STEPPING | GG_TERMINATED;

/* --------------------------------------------------------------- snapshots */

static int valid_snapshot(gg_instance *g, const char *fn, const gg_snapshot *s)
{
    if (s && s->tag == SNAPSHOT_TAG)
        return 1;
    gg_log(g, GG_ERROR, "%s: not an FMU state of this FMU (NULL or freed)", fn);
    return 0;
}

/* ------------------------------------------------------------ get, set, free */

/* A new snapshot, linked into g's list (NULL when out of memory). */
static gg_snapshot *new_snapshot(gg_instance *g)
{
    gg_snapshot *s = g->host.alloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->tag = SNAPSHOT_TAG;
    s->owner = g;
    s->next = g->states;
    if (s->next)
        s->next->link = &s->next;
    s->link = &g->states;
    g->states = s;
    return s;
}

static void release_snapshot(gg_snapshot *s)
{
    void (*release)(void *) = s->owner->host.release;
    *s->link = s->next;
    if (s->next)
        s->next->link = s->link;
    s->tag = 0;
    release(s);
}

/* A snapshot the host hands back to be overwritten or freed must be g's own. */
static int own_snapshot(gg_instance *g, const char *fn, const gg_snapshot *s)
{
    if (!valid_snapshot(g, fn, s))
        return 0;
    if (s->owner == g)
        return 1;
    gg_log(g, GG_ERROR, "%s: the FMU state belongs to another instance", fn);
    return 0;
}

void gg_free_states(gg_instance *g)
{
    while (g->states)
        release_snapshot(g->states);
}

gg_status gg_get_state(gg_instance *g, const char *fn, gg_snapshot **state)
{
    gg_snapshot *s;
    if (!gg_allowed(g, fn, SERIALIZABLE))
        return GG_ERROR;
    if (!state)
        return gg_unsupported(g, fn, "the FMU state pointer is NULL");
    s = *state;
    if (s && !own_snapshot(g, fn, s))         /* a state to overwrite must be ours */
        return GG_ERROR;
    if (!s) {
        s = new_snapshot(g);
        if (!s)
            return gg_unsupported(g, fn, "out of memory");
    }
    s->mode = g->mode;
    s->t0 = g->t0;
    memcpy(s->par, g->par, sizeof s->par);
    memcpy(s->in, g->in, sizeof s->in);
    memcpy(s->flags, g->flags, sizeof s->flags);
    s->nav = g->nav;
    *state = s;
    return GG_OK;
}

gg_status gg_set_state(gg_instance *g, const char *fn, const gg_snapshot *s)
{
    if (!gg_allowed(g, fn, GG_ANY_STATE) || !valid_snapshot(g, fn, s))
        return GG_ERROR;
    g->mode = s->mode;
    g->t0 = s->t0;
    memcpy(g->par, s->par, sizeof g->par);
    memcpy(g->in, s->in, sizeof g->in);
    memcpy(g->flags, s->flags, sizeof g->flags);
    g->nav = s->nav;
    g->out_stale = 1;
    if (g->mode & (GG_STEPPING | GG_TERMINATED)) {
        gg_outputs_of(&g->nav, g->out, NULL, 0);   /* finite: checked when the state was made */
        g->out_stale = 0;
    }
    return GG_OK;
}

gg_status gg_free_state(gg_instance *g, const char *fn, gg_snapshot **state)
{
    if (!gg_allowed(g, fn, GG_ANY_STATE))
        return GG_ERROR;
    if (!state)
        return gg_unsupported(g, fn, "the FMU state pointer is NULL");
    if (!*state)
        return GG_OK;                         /* nothing to free */
    if (!own_snapshot(g, fn, *state))
        return GG_ERROR;
    release_snapshot(*state);
    *state = NULL;                            /* as the standard says: a second free is a no-op */
    return GG_OK;
}

/* ------------------------------------------------------------------ writer */

static void write_state(ggfmu_writer *w, const gg_snapshot *s)
{
    const ggnav_state *nav = &s->nav.d.nav;
    const gga_dynamic *d = &s->nav.d;
    const long long k = nav->k, steps[3] = {d->k_lin, d->k_P, d->every};
    const long long flags[GGAIDED_NBOOLEANS] = {s->flags[0], s->flags[1], s->flags[2]};
    const char *mode = gg_mode_name(s->mode);
    const int multistep = k >= ORDER, running = (s->mode & (GG_STEPPING | GG_TERMINATED)) != 0;
    ggfmu_put_header(w, GGAIDED_MODEL_IDENTIFIER, GGAIDED_BUILD_ID, NFIELDS);
    ggfmu_put_field(w, F_MODE, (uint32_t)strlen(mode), mode);
    ggfmu_put_field(w, F_T0, 1, &s->t0);
    ggfmu_put_field(w, F_PARAMETERS, GGAIDED_NPARAMETERS, s->par);
    ggfmu_put_field(w, F_INPUTS, GGAIDED_NINPUTS, s->in);
    ggfmu_put_field(w, F_K, 1, &k);
    ggfmu_put_field(w, F_H, k >= 1, &nav->h);
    ggfmu_put_field(w, F_X, multistep ? NS : 0, nav->x);
    ggfmu_put_field(w, F_LO, multistep ? NS : 0, nav->lo);
    ggfmu_put_field(w, F_HIST, multistep ? ORDER * NS : 0, nav->hist);
    ggfmu_put_field(w, F_START, multistep ? 0 : (uint32_t)(k * ND), nav->start);
    ggfmu_put_field(w, F_REPORT, NS, nav->report);
    ggfmu_put_field(w, F_U, k >= 1 ? ND : 0, nav->u);
    ggfmu_put_field(w, F_P, running ? NF * NF : 0, d->P);
    ggfmu_put_field(w, F_E, running ? NF : 0, d->e);
    ggfmu_put_field(w, F_BIAS, running ? NB : 0, d->bias);
    ggfmu_put_field(w, F_F, k >= 1 ? N * N : 0, d->F);
    ggfmu_put_field(w, F_B, k >= 1 ? N * NB : 0, d->B);
    ggfmu_put_field(w, F_STEPS, running ? 3 : 0, steps);
    ggfmu_put_field(w, F_COUNTS, running ? 2 * GGA_NMEAS : 0, d->counts);
    ggfmu_put_field(w, F_FLAGS, GGAIDED_NBOOLEANS, flags);
    ggfmu_put_digest(w);                      /* of every byte before it */
}

gg_status gg_serialized_size(gg_instance *g, const char *fn, const gg_snapshot *state,
                             size_t *size)
{
    ggfmu_writer w = {NULL, 0, FIELDS};
    if (!gg_allowed(g, fn, GG_ANY_STATE) || !valid_snapshot(g, fn, state))
        return GG_ERROR;
    if (!size)
        return gg_unsupported(g, fn, "the size pointer is NULL");
    write_state(&w, state);
    *size = w.pos;
    return GG_OK;
}

gg_status gg_serialize(gg_instance *g, const char *fn, const gg_snapshot *state,
                       unsigned char *bytes, size_t size)
{
    ggfmu_writer w = {NULL, 0, FIELDS};
    if (!gg_allowed(g, fn, GG_ANY_STATE) || !valid_snapshot(g, fn, state))
        return GG_ERROR;
    write_state(&w, state);
    if (!bytes || size != w.pos) {
        gg_log(g, GG_ERROR, "%s: the buffer holds %lu bytes, the state needs %lu (ask "
               "SerializedFMUstateSize)", fn, bytes ? (unsigned long)size : 0ul,
               (unsigned long)w.pos);
        return GG_ERROR;
    }
    w.p = bytes;
    w.pos = 0;
    write_state(&w, state);
    return GG_OK;
}

/* ------------------------------------------------------------------ reader */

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
static int read_filter(ggfmu_reader *r, gga_state *a, const uint32_t count[NFIELDS],
                       const unsigned char *const data[NFIELDS])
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

static int read_state(ggfmu_reader *r, gg_snapshot *s)
{
    static const int MODES[] = {GG_INSTANTIATED, GG_INITIALISING, GG_STEPPING, GG_TERMINATED};
    uint32_t count[NFIELDS], i;
    const unsigned char *data[NFIELDS];
    ggnav_state *nav = &s->nav.d.nav;
    char why[256];
    long long k;
    int f, m, running, multistep;
    if (!ggfmu_read(r, NFIELDS, count, data))      /* the digest, the header, the schema */
        return 0;

    s->mode = 0;
    for (m = 0; m < 4; m++) {
        const char *name = gg_mode_name(MODES[m]);
        if (count[F_MODE] == strlen(name) && memcmp(data[F_MODE], name, count[F_MODE]) == 0)
            s->mode = MODES[m];
    }
    if (!s->mode)
        return ggfmu_fail(r, "%s", "unknown mode");
    running = (s->mode & (GG_STEPPING | GG_TERMINATED)) != 0;
    if (!ggfmu_get_doubles(r, F_T0, count[F_T0], data[F_T0], &s->t0, 1, 1)
        || !ggfmu_get_doubles(r, F_PARAMETERS, count[F_PARAMETERS], data[F_PARAMETERS], s->par,
                        GGAIDED_NPARAMETERS, running)
        || !ggfmu_get_doubles(r, F_INPUTS, count[F_INPUTS], data[F_INPUTS], s->in, GGAIDED_NINPUTS, 0))
        return 0;
    if (count[F_K] != 1)
        return ggfmu_fail(r, "%s", "the field \"k\" must hold one value");
    memcpy(&k, data[F_K], 8);
    if (k < 0 || (!running && k != 0) || k > (1LL << 53))
        return ggfmu_fail(r, "%s", "the sample count k is out of range for the mode");
    multistep = k >= ORDER;
    memset(&s->nav, 0, sizeof s->nav);
    if (running) {
        gga_settings set;
        if (gg_parameter_problem(s->par, why, sizeof why) != 0)
            return ggfmu_fail(r, "its parameters are invalid: %s", why);
        gg_settings(s->par, &set);
        if (gga_init(&s->nav, s->par, &set, why, sizeof why) != 0)
            return ggfmu_fail(r, "its parameters are invalid: %s", why);
    }
    nav->k = k;
    if (!ggfmu_get_doubles(r, F_H, count[F_H], data[F_H], &nav->h, k >= 1, 1)
        || !ggfmu_get_doubles(r, F_X, count[F_X], data[F_X], nav->x, multistep ? NS : 0, 1)
        || !ggfmu_get_doubles(r, F_LO, count[F_LO], data[F_LO], nav->lo, multistep ? NS : 0, 1)
        || !ggfmu_get_doubles(r, F_HIST, count[F_HIST], data[F_HIST], nav->hist[0],
                        multistep ? ORDER * NS : 0, 1)
        || !ggfmu_get_doubles(r, F_START, count[F_START], data[F_START], nav->start[0],
                        multistep ? 0 : (uint32_t)(k * ND), 1)
        || !ggfmu_get_doubles(r, F_REPORT, count[F_REPORT], data[F_REPORT], nav->report, NS, 1)
        || !ggfmu_get_doubles(r, F_U, count[F_U], data[F_U], nav->u, k >= 1 ? ND : 0, 1))
        return 0;
    if (k >= 1 && !(nav->h > 0.0))
        return ggfmu_fail(r, "%s", "the step h must be positive");
    if (!read_flags(r, count[F_FLAGS], data[F_FLAGS], s->flags))
        return 0;
    if (running) {
        double out[GGAIDED_NOUTPUTS];
        if (!ggnav_consistent(nav))
            return ggfmu_fail(r, "%s", "its report is not what its own samples, committed state "
                        "and history give");
        if (!isfinite(s->t0 + ggnav_time(nav)))
            return ggfmu_fail(r, "%s", "its time is not finite");
        if (!read_filter(r, &s->nav, count, data))
            return 0;
        if (!gg_outputs_of(&s->nav, out, why, sizeof why))
            return ggfmu_fail(r, "its outputs are not finite (%s)", why);
    } else {
        for (i = 0; i < NS; i++)              /* before initialization there is no navigator */
            if (nav->report[i] != 0.0)
                return ggfmu_fail(r, "%s", "a navigator report in a state before initialization");
        for (f = F_P; f <= F_COUNTS; f++)
            if (count[f] != 0)
                return ggfmu_fail(r, "a filter field (\"%s\") in a state before initialization",
                            FIELDS[f].name);
        memset(&s->nav, 0, sizeof s->nav);
    }
    return 1;
}

gg_status gg_deserialize(gg_instance *g, const char *fn, const unsigned char *bytes, size_t size,
                         gg_snapshot **state)
{
    ggfmu_reader r;
    gg_snapshot s;
    if (!gg_allowed(g, fn, GG_ANY_STATE))
        return GG_ERROR;
    if (!state || (size > 0 && !bytes))
        return gg_unsupported(g, fn, "a NULL pointer for the state or its bytes");
    if (*state && !own_snapshot(g, fn, *state))
        return GG_ERROR;
    memset(&r, 0, sizeof r);
    r.p = bytes;
    r.size = size;
    r.fields = FIELDS;
    r.model = GGAIDED_MODEL_IDENTIFIER;
    r.build = GGAIDED_BUILD_ID;
    memset(&s, 0, sizeof s);
    if (!read_state(&r, &s)) {
        gg_log(g, GG_ERROR, "%s: the serialized FMU state is refused (%lu bytes): %s; nothing "
               "was changed", fn, (unsigned long)size, r.why);
        return GG_ERROR;
    }
    if (!*state) {
        *state = new_snapshot(g);
        if (!*state)
            return gg_unsupported(g, fn, "out of memory");
    }
    s.tag = SNAPSHOT_TAG;                     /* the list links stay those of *state */
    s.owner = g;
    s.next = (*state)->next;
    s.link = (*state)->link;
    **state = s;
    return GG_OK;
}
