/* FMU states of every native FMU (see ggfmu.h): snapshots of an instance, their
 * serialization and its strict reader.
 *
 * The bytes follow the layout of docs/fmu_state.md (format version 2, ggfmu_blob.c):
 * magic "GGINSFMU", version, byte-order mark, model, build, then the fields in the
 * model's fixed order (mode, t0, parameters, inputs, then the model's own), each with
 * its name, type and count, then the SHA-256 of everything before it. They are
 * untrusted input: the reader checks the digest first (accidental corruption), then
 * every byte against the schema, the mode, and the model's own checks (a forged blob),
 * before it builds a snapshot; it never touches the instance, so a refused blob leaves
 * everything as it was.
 *
 * Every snapshot is linked into its instance's list, so gg_free frees the ones the
 * host did not.
 */
#include "ggfmu.h"

#include <string.h>

#define M (&ggfmu_this_model)
#define SNAPSHOT_TAG 0x47474e53u       /* marks a live snapshot of this library */
static const int SERIALIZABLE = GG_INSTANTIATED | GG_INITIALISING | GG_STEPPING | GG_TERMINATED;

/* --------------------------------------------------------------- snapshots */

static int valid_snapshot(gg_instance *g, const char *fn, const gg_snapshot *s)
{
    if (s && s->tag == SNAPSHOT_TAG)
        return 1;
    gg_log(g, GG_ERROR, "%s: not an FMU state of this FMU (NULL or freed)", fn);
    return 0;
}

/* A snapshot and its arrays in one block (zeros), not yet in any list; NULL when out
 * of memory. */
#define ALIGNED(n) (((n) + 15u) & ~(size_t)15u)

static gg_snapshot *allocate(gg_instance *g)
{
    const size_t at_reals = ALIGNED(sizeof(gg_snapshot)),
                 at_flags = at_reals + (size_t)(M->nparameters + M->ninputs) * sizeof(double),
                 at_core = ALIGNED(at_flags + (size_t)M->nbooleans * sizeof(int));
    char *block = g->host.alloc(1, at_core + M->snapshot_size);
    gg_snapshot *s = (gg_snapshot *)block;
    if (!block)
        return NULL;
    s->owner = g;
    s->par = (double *)(block + at_reals);
    s->in = s->par + M->nparameters;
    s->flags = (int *)(block + at_flags);
    s->core = block + at_core;
    return s;
}

/* Link a snapshot into g's list. */
static void link_snapshot(gg_instance *g, gg_snapshot *s)
{
    s->tag = SNAPSHOT_TAG;
    s->next = g->states;
    if (s->next)
        s->next->link = &s->next;
    s->link = &g->states;
    g->states = s;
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

/* Copy the contents (not the list links) of snapshot `from` into `to`. */
static void copy_contents(gg_snapshot *to, const gg_snapshot *from)
{
    to->mode = from->mode;
    to->t0 = from->t0;
    memcpy(to->par, from->par, (size_t)M->nparameters * sizeof to->par[0]);
    memcpy(to->in, from->in, (size_t)M->ninputs * sizeof to->in[0]);
    memcpy(to->flags, from->flags, (size_t)M->nbooleans * sizeof to->flags[0]);
    memcpy(to->core, from->core, M->snapshot_size);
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

/* ------------------------------------------------------------ get, set, free */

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
        s = allocate(g);
        if (!s)
            return gg_unsupported(g, fn, "out of memory");
        link_snapshot(g, s);
    }
    s->mode = g->mode;
    s->t0 = g->t0;
    memcpy(s->par, g->par, (size_t)M->nparameters * sizeof s->par[0]);
    memcpy(s->in, g->in, (size_t)M->ninputs * sizeof s->in[0]);
    memcpy(s->flags, g->flags, (size_t)M->nbooleans * sizeof s->flags[0]);
    M->save(g, s);
    *state = s;
    return GG_OK;
}

gg_status gg_set_state(gg_instance *g, const char *fn, const gg_snapshot *s)
{
    gg_status status;
    if (!gg_allowed(g, fn, GG_ANY_STATE) || !valid_snapshot(g, fn, s))
        return GG_ERROR;
    status = M->restore(g, fn, s);
    if (status != GG_OK)
        return status;
    g->mode = s->mode;
    g->t0 = s->t0;
    memcpy(g->par, s->par, (size_t)M->nparameters * sizeof g->par[0]);
    memcpy(g->in, s->in, (size_t)M->ninputs * sizeof g->in[0]);
    memcpy(g->flags, s->flags, (size_t)M->nbooleans * sizeof g->flags[0]);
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
    const char *mode = gg_mode_name(s->mode);
    ggfmu_put_header(w, M->identifier, M->build, M->nfields);
    ggfmu_put_field(w, GG_F_MODE, (uint32_t)strlen(mode), mode);
    ggfmu_put_field(w, GG_F_T0, 1, &s->t0);
    ggfmu_put_field(w, GG_F_PARAMETERS, (uint32_t)M->nparameters, s->par);
    ggfmu_put_field(w, GG_F_INPUTS, (uint32_t)M->ninputs, s->in);
    M->write(w, s);
    ggfmu_put_digest(w);                      /* of every byte before it */
}

gg_status gg_serialized_size(gg_instance *g, const char *fn, const gg_snapshot *state,
                             size_t *size)
{
    ggfmu_writer w = {NULL, 0, NULL};
    w.fields = M->fields;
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
    ggfmu_writer w = {NULL, 0, NULL};
    w.fields = M->fields;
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

int gg_get_int(ggfmu_reader *r, int field, uint32_t count, const unsigned char *data,
               long long *v)
{
    if (count != 1)
        return ggfmu_fail(r, "the field \"%s\" must hold one value", r->fields[field].name);
    memcpy(v, data, 8);
    return 1;
}

/* The digest, the schema, the common fields, then the model's. */
static int read_state(gg_instance *g, ggfmu_reader *r, gg_snapshot *s)
{
    static const int MODES[] = {GG_INSTANTIATED, GG_INITIALISING, GG_STEPPING, GG_TERMINATED};
    uint32_t count[64];
    const unsigned char *data[64];
    int m;
    if (M->nfields > 64)
        return ggfmu_fail(r, "%s", "the model's schema has too many fields");
    if (!ggfmu_read(r, M->nfields, count, data))      /* the digest, the header, the schema */
        return 0;
    s->mode = 0;
    for (m = 0; m < 4; m++) {
        const char *name = gg_mode_name(MODES[m]);
        if (count[GG_F_MODE] == strlen(name)
            && memcmp(data[GG_F_MODE], name, count[GG_F_MODE]) == 0)
            s->mode = MODES[m];
    }
    if (!s->mode)
        return ggfmu_fail(r, "%s", "unknown mode");
    if (!ggfmu_get_doubles(r, GG_F_T0, count[GG_F_T0], data[GG_F_T0], &s->t0, 1, 1)
        || !ggfmu_get_doubles(r, GG_F_PARAMETERS, count[GG_F_PARAMETERS],
                              data[GG_F_PARAMETERS], s->par, (uint32_t)M->nparameters,
                              (s->mode & GG_RUNNING) != 0)
        || !ggfmu_get_doubles(r, GG_F_INPUTS, count[GG_F_INPUTS], data[GG_F_INPUTS], s->in,
                              (uint32_t)M->ninputs, 0))
        return 0;
    return M->read(g, r, s, count, data);
}

gg_status gg_deserialize(gg_instance *g, const char *fn, const unsigned char *bytes, size_t size,
                         gg_snapshot **state)
{
    ggfmu_reader r;
    gg_snapshot *s;
    if (!gg_allowed(g, fn, GG_ANY_STATE))
        return GG_ERROR;
    if (!state || (size > 0 && !bytes))
        return gg_unsupported(g, fn, "a NULL pointer for the state or its bytes");
    if (*state && !own_snapshot(g, fn, *state))
        return GG_ERROR;
    memset(&r, 0, sizeof r);
    r.p = bytes;
    r.size = size;
    r.fields = M->fields;
    r.model = M->identifier;
    r.build = M->build;
    s = allocate(g);                          /* read into scratch: *state is untouched */
    if (!s)
        return gg_unsupported(g, fn, "out of memory");
    if (!read_state(g, &r, s)) {
        g->host.release(s);
        gg_log(g, GG_ERROR, "%s: the serialized FMU state is refused (%lu bytes): %s; nothing "
               "was changed", fn, (unsigned long)size, r.why);
        return GG_ERROR;
    }
    if (!*state) {
        link_snapshot(g, s);
        *state = s;
    } else {
        copy_contents(*state, s);
        g->host.release(s);
    }
    return GG_OK;
}
