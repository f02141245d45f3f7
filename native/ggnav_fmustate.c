/* FMU states of the GGNavigator FMU: snapshots of an instance, their
 * serialization and its strict reader.
 *
 * The bytes follow the layout of docs/fmu_state.md (format version 2): magic
 * "GGINSFMU", version, byte-order mark, model, build, then the fields of the
 * native navigator in a fixed order, each with its name, type and count, then the
 * SHA-256 of everything before it. They are untrusted input: the reader checks the
 * digest first (accidental corruption), then every byte against the schema below,
 * the parameter ranges and the consistency rules (a forged blob), before it builds
 * a snapshot; it never touches the instance, so a refused blob leaves everything as
 * it was.
 *
 * Every snapshot is linked into its instance's list, so gg_free frees the ones the
 * host did not.
 */
#include "ggnav_fmu.h"
#include "ggnav_build.h"
#include "ggfmu_blob.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define SNAPSHOT_TAG 0x47474e53u       /* marks a live snapshot of this library */
#define NS GGNAV_STATE_SIZE
#define ND GGNAV_DECODED_SIZE
#define ORDER GGNAV_ORDER

struct gg_snapshot {
    unsigned tag;
    gg_instance *owner;                /* the instance whose list holds it */
    gg_snapshot *next, **link;         /* the list: next, and the pointer to this one */
    int mode;
    double t0;
    double par[GGNAV_NPARAMETERS];
    double in[GGNAV_NINPUTS];
    ggnav_state nav;                   /* zeros before initialization */
};

/* The fields, in order (docs/fmu_state.md, "Native GGNavigator"). */
enum { F_MODE, F_T0, F_PARAMETERS, F_INPUTS, F_K, F_H, F_X, F_LO, F_HIST, F_START, F_REPORT,
       F_U, NFIELDS };
static const ggfmu_field FIELDS[NFIELDS] = {
    {"mode", 's'}, {"t0", 'f'}, {"parameters", 'f'}, {"inputs", 'f'}, {"k", 'i'}, {"h", 'f'},
    {"x", 'f'}, {"lo", 'f'}, {"hist", 'f'}, {"start", 'f'}, {"report", 'f'}, {"u", 'f'}};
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
    g->nav = s->nav;
    g->out_stale = 1;
    if (g->mode & (GG_STEPPING | GG_TERMINATED)) {
        ggnav_outputs(&g->nav, g->out);       /* finite: checked when the state was made */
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
    const ggnav_state *nav = &s->nav;
    const long long k = nav->k;
    const char *mode = gg_mode_name(s->mode);
    const int multistep = k >= ORDER;
    ggfmu_put_header(w, GGNAV_MODEL_IDENTIFIER, GGNAV_BUILD_ID, NFIELDS);
    ggfmu_put_field(w, F_MODE, (uint32_t)strlen(mode), mode);
    ggfmu_put_field(w, F_T0, 1, &s->t0);
    ggfmu_put_field(w, F_PARAMETERS, GGNAV_NPARAMETERS, s->par);
    ggfmu_put_field(w, F_INPUTS, GGNAV_NINPUTS, s->in);
    ggfmu_put_field(w, F_K, 1, &k);
    ggfmu_put_field(w, F_H, k >= 1, &nav->h);
    ggfmu_put_field(w, F_X, multistep ? NS : 0, nav->x);
    ggfmu_put_field(w, F_LO, multistep ? NS : 0, nav->lo);
    ggfmu_put_field(w, F_HIST, multistep ? ORDER * NS : 0, nav->hist);
    ggfmu_put_field(w, F_START, multistep ? 0 : (uint32_t)(k * ND), nav->start);
    ggfmu_put_field(w, F_REPORT, NS, nav->report);
    ggfmu_put_field(w, F_U, k >= 1 ? ND : 0, nav->u);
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

static int read_state(ggfmu_reader *r, gg_snapshot *s)
{
    static const int MODES[] = {GG_INSTANTIATED, GG_INITIALISING, GG_STEPPING, GG_TERMINATED};
    uint32_t count[NFIELDS], i;
    const unsigned char *data[NFIELDS];
    ggnav_state *nav = &s->nav;
    char why[256];
    long long k;
    int m, running, multistep;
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
                        GGNAV_NPARAMETERS, running)
        || !ggfmu_get_doubles(r, F_INPUTS, count[F_INPUTS], data[F_INPUTS], s->in, GGNAV_NINPUTS, 0))
        return 0;
    if (count[F_K] != 1)
        return ggfmu_fail(r, "%s", "the field \"k\" must hold one value");
    memcpy(&k, data[F_K], 8);
    if (k < 0 || (!running && k != 0) || k > (1LL << 53))
        return ggfmu_fail(r, "%s", "the sample count k is out of range for the mode");
    multistep = k >= ORDER;
    memset(nav, 0, sizeof *nav);
    if (running) {
        if (ggnav_init(nav, s->par[GGNAV_VR_L - GGNAV_FIRST_PARAMETER],
                       s->par[GGNAV_VR_omega_e - GGNAV_FIRST_PARAMETER],
                       &s->par[GGNAV_VR_r0_x - GGNAV_FIRST_PARAMETER],
                       &s->par[GGNAV_VR_v0_x - GGNAV_FIRST_PARAMETER],
                       &s->par[GGNAV_VR_g0_x - GGNAV_FIRST_PARAMETER],
                       &s->par[GGNAV_VR_w0_x - GGNAV_FIRST_PARAMETER],
                       &s->par[GGNAV_VR_q0_w - GGNAV_FIRST_PARAMETER], why, sizeof why) != 0)
            return ggfmu_fail(r, "its parameters are invalid: %s", why);
        if (gg_parameter_problem(s->par, why, sizeof why) != 0)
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
    if (running) {
        double out[GGNAV_NOUTPUTS];
        if (!ggnav_consistent(nav))
            return ggfmu_fail(r, "%s", "its report is not what its own samples, committed state "
                        "and history give");
        if (!isfinite(s->t0 + ggnav_time(nav)))
            return ggfmu_fail(r, "%s", "its time is not finite");
        ggnav_outputs(nav, out);
        for (i = 0; i < GGNAV_NOUTPUTS; i++)
            if (!isfinite(out[i]))
                return ggfmu_fail(r, "its outputs are not finite (%s)",
                            ggnav_scalar_name[GGNAV_FIRST_OUTPUT + i]);
    } else {
        for (i = 0; i < NS; i++)              /* before initialization there is no navigator */
            if (nav->report[i] != 0.0)
                return ggfmu_fail(r, "%s", "a navigator report in a state before initialization");
        memset(nav, 0, sizeof *nav);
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
    r.model = GGNAV_MODEL_IDENTIFIER;
    r.build = GGNAV_BUILD_ID;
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
