/* FMU states of the GGSensor FMU: snapshots of an instance, their serialization and its
 * strict reader (docs/fmu_state.md, "The native GGSensor FMUs"; the bytes, the SHA-256
 * trailer and the header in ggfmu_blob.c, shared with the navigator).
 *
 * The sensor's readings are a pure function of the inputs, the parameters and the
 * sample index, so a state holds those (and the lifecycle mode and start time), never
 * the outputs: they are recomputed from the restored inputs when next read. A blob is
 * untrusted: the digest first, then every field, then that its parameters, seed and
 * earth build a sensor in the modes that have one, before anything is applied.
 *
 * Every snapshot is linked into its instance's list, so gs_free frees the ones the host
 * did not.
 */
#include "ggsensor_fmu.h"
#include "ggsensor_build.h"
#include "ggfmu_blob.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define SNAPSHOT_TAG 0x47535354u       /* marks a live snapshot of this library */

struct gs_snapshot {
    unsigned tag;
    gs_instance *owner;
    gs_snapshot *next, **link;
    gs_values v;
};

enum { F_MODE, F_T0, F_PARAMETERS, F_INPUTS, F_SEED, F_EARTH, F_K, NFIELDS };
static const ggfmu_field FIELDS[NFIELDS] = {
    {"mode", 's'}, {"t0", 'f'}, {"parameters", 'f'}, {"inputs", 'f'}, {"seed", 'i'},
    {"earth", 's'}, {"k", 'i'}};
static const int SERIALIZABLE = GS_INSTANTIATED | GS_INITIALISING | GS_STEPPING | GS_TERMINATED;
#define RUNNING (GS_STEPPING | GS_TERMINATED)

/* --------------------------------------------------------------- snapshots */

static int valid_snapshot(gs_instance *g, const char *fn, const gs_snapshot *s)
{
    if (s && s->tag == SNAPSHOT_TAG)
        return 1;
    gs_log(g, GS_ERROR, "%s: not an FMU state of this FMU (NULL or freed)", fn);
    return 0;
}

static gs_snapshot *new_snapshot(gs_instance *g)
{
    gs_snapshot *s = g->host.alloc(1, sizeof *s);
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

static void release_snapshot(gs_snapshot *s)
{
    void (*release)(void *) = s->owner->host.release;
    *s->link = s->next;
    if (s->next)
        s->next->link = s->link;
    s->tag = 0;
    release(s);
}

static int own_snapshot(gs_instance *g, const char *fn, const gs_snapshot *s)
{
    if (!valid_snapshot(g, fn, s))
        return 0;
    if (s->owner == g)
        return 1;
    gs_log(g, GS_ERROR, "%s: the FMU state belongs to another instance", fn);
    return 0;
}

void gs_free_states(gs_instance *g)
{
    while (g->states)
        release_snapshot(g->states);
}

gs_status gs_get_state(gs_instance *g, const char *fn, gs_snapshot **state)
{
    gs_snapshot *s;
    if (!gs_allowed(g, fn, SERIALIZABLE))
        return GS_ERROR;
    if (!state)
        return gs_unsupported(g, fn, "the FMU state pointer is NULL");
    s = *state;
    if (s && !own_snapshot(g, fn, s))         /* a state to overwrite must be ours */
        return GS_ERROR;
    if (!s) {
        s = new_snapshot(g);
        if (!s)
            return gs_unsupported(g, fn, "out of memory");
    }
    s->v = g->v;
    *state = s;
    return GS_OK;
}

/* The same sensor: the rollback keeps the instance's (and its noise cursor). */
static int same_sensor(const gs_values *a, const gs_values *b)
{
    return memcmp(a->par, b->par, sizeof a->par) == 0 && a->seed == b->seed
           && strcmp(a->earth, b->earth) == 0;
}

gs_status gs_set_state(gs_instance *g, const char *fn, const gs_snapshot *s)
{
    char why[512];
    if (!gs_allowed(g, fn, GS_ANY_STATE) || !valid_snapshot(g, fn, s))
        return GS_ERROR;
    if ((s->v.mode & RUNNING) && !(g->built && same_sensor(&g->v, &s->v))) {
        if (gs_build(&s->v, &g->sensor, why, sizeof why) != 0) {   /* checked when made */
            gs_log(g, GS_ERROR, "%s: the FMU state does not build a sensor: %s", fn, why);
            g->built = 0;                      /* the sensor was overwritten */
            g->v.mode = GS_FAILED;
            return GS_ERROR;
        }
    }
    g->built = (s->v.mode & RUNNING) != 0;
    g->v = s->v;
    g->dirty = 1;
    g->bad[0] = '\0';
    return GS_OK;
}

gs_status gs_free_state(gs_instance *g, const char *fn, gs_snapshot **state)
{
    if (!gs_allowed(g, fn, GS_ANY_STATE))
        return GS_ERROR;
    if (!state)
        return gs_unsupported(g, fn, "the FMU state pointer is NULL");
    if (!*state)
        return GS_OK;
    if (!own_snapshot(g, fn, *state))
        return GS_ERROR;
    release_snapshot(*state);
    *state = NULL;                            /* as the standard says: a second free is a no-op */
    return GS_OK;
}

/* ------------------------------------------------------------------ writer */

static void write_state(ggfmu_writer *w, const gs_snapshot *s)
{
    const char *mode = gs_mode_name(s->v.mode);
    const long long seed = s->v.seed, k = s->v.k;
    ggfmu_put_header(w, GGSENSOR_MODEL_IDENTIFIER, GGSENSOR_BUILD_ID, NFIELDS);
    ggfmu_put_field(w, F_MODE, (uint32_t)strlen(mode), mode);
    ggfmu_put_field(w, F_T0, 1, &s->v.t0);
    ggfmu_put_field(w, F_PARAMETERS, GGSENSOR_NPARAMETERS, s->v.par);
    ggfmu_put_field(w, F_INPUTS, GGSENSOR_NINPUTS, s->v.in);
    ggfmu_put_field(w, F_SEED, 1, &seed);
    ggfmu_put_field(w, F_EARTH, (uint32_t)strlen(s->v.earth), s->v.earth);
    ggfmu_put_field(w, F_K, 1, &k);
    ggfmu_put_digest(w);                      /* of every byte before it */
}

gs_status gs_serialized_size(gs_instance *g, const char *fn, const gs_snapshot *state,
                             size_t *size)
{
    ggfmu_writer w = {NULL, 0, FIELDS};
    if (!gs_allowed(g, fn, GS_ANY_STATE) || !valid_snapshot(g, fn, state))
        return GS_ERROR;
    if (!size)
        return gs_unsupported(g, fn, "the size pointer is NULL");
    write_state(&w, state);
    *size = w.pos;
    return GS_OK;
}

gs_status gs_serialize(gs_instance *g, const char *fn, const gs_snapshot *state,
                       unsigned char *bytes, size_t size)
{
    ggfmu_writer w = {NULL, 0, FIELDS};
    if (!gs_allowed(g, fn, GS_ANY_STATE) || !valid_snapshot(g, fn, state))
        return GS_ERROR;
    write_state(&w, state);
    if (!bytes || size != w.pos) {
        gs_log(g, GS_ERROR, "%s: the buffer holds %lu bytes, the state needs %lu (ask "
               "SerializedFMUstateSize)", fn, bytes ? (unsigned long)size : 0ul,
               (unsigned long)w.pos);
        return GS_ERROR;
    }
    w.p = bytes;
    w.pos = 0;
    write_state(&w, state);
    return GS_OK;
}

/* ------------------------------------------------------------------ reader */

/* One int64 of a field that must hold exactly one. */
static int get_int(ggfmu_reader *r, int field, uint32_t count, const unsigned char *data,
                   long long *v)
{
    if (count != 1)
        return ggfmu_fail(r, "the field \"%s\" must hold one value", FIELDS[field].name);
    memcpy(v, data, 8);
    return 1;
}

static int read_state(ggfmu_reader *r, gs_values *v, const gs_host *host)
{
    static const int MODES[] = {GS_INSTANTIATED, GS_INITIALISING, GS_STEPPING, GS_TERMINATED};
    uint32_t count[NFIELDS];
    const unsigned char *data[NFIELDS];
    char why[400];
    long long seed = 0, k = 0;
    int m, running;
    if (!ggfmu_read(r, NFIELDS, count, data))      /* the digest, the header, the schema */
        return 0;
    v->mode = 0;
    for (m = 0; m < 4; m++) {
        const char *name = gs_mode_name(MODES[m]);
        if (count[F_MODE] == strlen(name) && memcmp(data[F_MODE], name, count[F_MODE]) == 0)
            v->mode = MODES[m];
    }
    if (!v->mode)
        return ggfmu_fail(r, "%s", "unknown mode");
    running = (v->mode & RUNNING) != 0;
    if (!ggfmu_get_doubles(r, F_T0, count[F_T0], data[F_T0], &v->t0, 1, 1)
        || !ggfmu_get_doubles(r, F_PARAMETERS, count[F_PARAMETERS], data[F_PARAMETERS], v->par,
                              GGSENSOR_NPARAMETERS, running)
        || !ggfmu_get_doubles(r, F_INPUTS, count[F_INPUTS], data[F_INPUTS], v->in,
                              GGSENSOR_NINPUTS, 0)
        || !get_int(r, F_SEED, count[F_SEED], data[F_SEED], &seed)
        || !get_int(r, F_K, count[F_K], data[F_K], &k))
        return 0;
    if (seed < 0)
        return ggfmu_fail(r, "%s", "the random seed is negative");
    v->seed = seed;
    if (count[F_EARTH] >= GS_EARTH_SIZE || memchr(data[F_EARTH], 0, count[F_EARTH]) != NULL)
        return ggfmu_fail(r, "%s", "the earth parameter is longer than 64 bytes or holds a "
                          "NUL byte");
    memcpy(v->earth, data[F_EARTH], count[F_EARTH]);
    v->earth[count[F_EARTH]] = '\0';
    if (k < 0 || (!running && k != 0) || k >= (1LL << 53))
        return ggfmu_fail(r, "%s", "the sample index k is out of range for the mode");
    v->k = k;
    if (running) {                   /* the sensor it must build, in scratch memory */
        ggs_sensor *scratch = host->alloc(1, sizeof *scratch);
        int built;
        double dt;
        if (!scratch)
            return ggfmu_fail(r, "%s", "out of memory");
        built = gs_build(v, scratch, why, sizeof why) == 0;
        dt = scratch->dt;
        host->release(scratch);
        if (!built)
            return ggfmu_fail(r, "its parameters do not build a sensor (%s)", why);
        if (!isfinite(v->t0 + (double)k * dt))
            return ggfmu_fail(r, "%s", "its time is not finite");
    }
    return 1;
}

gs_status gs_deserialize(gs_instance *g, const char *fn, const unsigned char *bytes, size_t size,
                         gs_snapshot **state)
{
    ggfmu_reader r;
    gs_values v;
    if (!gs_allowed(g, fn, GS_ANY_STATE))
        return GS_ERROR;
    if (!state || (size > 0 && !bytes))
        return gs_unsupported(g, fn, "a NULL pointer for the state or its bytes");
    if (*state && !own_snapshot(g, fn, *state))
        return GS_ERROR;
    memset(&r, 0, sizeof r);
    r.p = bytes;
    r.size = size;
    r.fields = FIELDS;
    r.model = GGSENSOR_MODEL_IDENTIFIER;
    r.build = GGSENSOR_BUILD_ID;
    memset(&v, 0, sizeof v);
    if (!read_state(&r, &v, &g->host)) {
        gs_log(g, GS_ERROR, "%s: the serialized FMU state is refused (%lu bytes): %s; nothing "
               "was changed", fn, (unsigned long)size, r.why);
        return GS_ERROR;
    }
    if (!*state) {
        *state = new_snapshot(g);
        if (!*state)
            return gs_unsupported(g, fn, "out of memory");
    }
    (*state)->v = v;
    return GS_OK;
}
