/* The native FMU layer, written once for every model: the instance and its lifecycle
 * (a state machine guarded by masks: a call in the wrong state returns GG_ERROR and
 * logs why, never crashes), status and logging, the values by the generated variable
 * tables, the FMU states (get, set, free, serialize, deserialize: the blob of
 * ggfmu_blob.h, the list of held states freed with the instance) and the FMI 2.0 and
 * FMI 3.0 entry points (ggfmu_fmi2.c, ggfmu_fmi3.c, which only translate types and
 * names). This is how modelica/Reference-FMUs serves one model through both FMI
 * versions.
 *
 * A model is its numerical core and one glue file (<prefix>_fmu.c) that defines
 * `ggfmu_this_model`, a gg_model: its generated variable tables, the sizes of its own
 * part of an instance and of an FMU state, and callbacks for what only it knows
 * (building its core from the parameters, a step, its outputs, its blob fields and
 * their validation). Each FMU is its own library with one model in it.
 *
 *   ggfmu.c        lifecycle, logging, values
 *   ggfmu_state.c  FMU states
 *   ggfmu_fmi2.c   FMI 2.0 entry points
 *   ggfmu_fmi3.c   FMI 3.0 entry points
 *
 * No globals but the model's constant table: every instance owns its memory,
 * allocated through the host's functions and freed in gg_free, so distinct instances
 * are safe on distinct threads and a host may dlclose the library after freeing its
 * instances.
 */
#ifndef GGFMU_H
#define GGFMU_H

#include <stddef.h>
#include <stdint.h>

#include "ggfmu_blob.h"

/* Statuses, numbered as fmi2Status and fmi3Status. */
typedef enum { GG_OK, GG_WARNING, GG_DISCARD, GG_ERROR, GG_FATAL } gg_status;

/* Lifecycle states, one bit each, so that a call is checked against a mask. */
enum {
    GG_INSTANTIATED = 1 << 0,
    GG_INITIALISING = 1 << 1,   /* initialization mode */
    GG_STEPPING = 1 << 2,       /* initialised: step mode */
    GG_TERMINATED = 1 << 3,
    GG_FAILED = 1 << 4          /* a call returned GG_ERROR: reset, set a state or free */
};
#define GG_ANY_STATE (GG_INSTANTIATED | GG_INITIALISING | GG_STEPPING | GG_TERMINATED | GG_FAILED)
#define GG_RUNNING (GG_STEPPING | GG_TERMINATED)   /* a model's core is built */

/* The log categories, in the order of ggins.fmi.variables.LOG_CATEGORIES (every
 * model's generated <PREFIX>_LOG_*; the glue files check that they agree). */
enum { GG_LOG_STATUSWARNING, GG_LOG_STATUSDISCARD, GG_LOG_STATUSERROR, GG_LOG_ALL,
       GG_NLOG_CATEGORIES };

#define GG_MESSAGE_SIZE 1024

typedef struct gg_instance gg_instance;
typedef struct gg_snapshot gg_snapshot;

/* What a wrapper hands to gg_new: how to allocate and how to log. */
typedef struct {
    void *(*alloc)(size_t count, size_t size);   /* calloc-like */
    void (*release)(void *p);
    /* Deliver one finished message to the host (the wrapper adds its types). */
    void (*log)(const gg_instance *g, gg_status status, const char *category,
                const char *message);
    const void *host;           /* the wrapper's data (FMI 2.0: its callbacks), for log */
    void (*function)(void);     /* the wrapper's function (FMI 3.0: the logger), for log */
    void *environment;          /* the host's component/instance environment */
} gg_host;

/* One model: its generated interface (<prefix>_variables.h/.c, <prefix>_build.h), the
 * sizes of its own data, and what only it knows. The Reals are parameters (from FMI 2.0
 * value reference 0), inputs, outputs, in that order; Boolean inputs follow them. */
typedef struct {
    const char *identifier;     /* the model identifier */
    const char *token;          /* the FMI 2.0 GUID / FMI 3.0 instantiation token */
    const char *build;          /* the build id, in every FMU state */
    const char *what;           /* "navigator", "sensor": in messages */
    int nparameters, ninputs, noutputs, nbooleans;
    int nvariables3;            /* FMI 3.0 variables, time (0) included */
    const char *const *scalar_name;    /* by FMI 2.0 value reference */
    const double *start;        /* the parameters' and inputs' start values */
    const int *boolean_start;   /* the Boolean inputs' */
    const int *first3, *size3;  /* an FMI 3.0 variable's first scalar (-1: time), size */
    const char *const *log_category;

    size_t core_size;           /* the model's part of an instance (g->core) */
    size_t snapshot_size;       /* its part of an FMU state (s->core) */
    const ggfmu_field *fields;  /* its blob's schema: mode, t0, parameters, inputs, then its own */
    uint32_t nfields;

    /* g->core to its state before initialization (instantiate, reset). */
    void (*defaults)(gg_instance *g);
    /* Something was set: parameters (1) or only inputs and flags (0). */
    void (*changed)(gg_instance *g, int parameters);
    /* exitInitializationMode: build the core and its outputs from the parameters; 0,
     * or nonzero with why[0..n) (the core as before initialization). */
    int (*initialise)(gg_instance *g, char *why, size_t n);
    /* The time since t0 [s]. */
    double (*elapsed)(const gg_instance *g);
    /* doStep in step mode: advance the core by h from t, or log why not and return
     * GG_DISCARD with the core unchanged. */
    gg_status (*step)(gg_instance *g, const char *fn, double t, double h);
    /* Before outputs are read: make g->out those of now (NaN if undefined, logged);
     * the status of the read. */
    gg_status (*outputs)(gg_instance *g, const char *fn);
    /* The Integer (FMI 2.0: int; FMI 3.0: Int64) and String variables the generated
     * tables do not hold; NULL: the model has none. */
    gg_status (*get_integers)(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                              size_t nvr, void *values, size_t nvalues);
    gg_status (*set_integers)(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                              size_t nvr, const void *values, size_t nvalues);
    gg_status (*get_strings)(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                             size_t nvr, const char *values[], size_t nvalues);
    gg_status (*set_strings)(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                             size_t nvr, const char *const values[], size_t nvalues);
    /* FMU states. save: g->core into s->core. restore: g->core from s->core, called
     * before the layer sets g's mode, t0, parameters, inputs and flags from s (so it
     * still sees g's own); an error it logs and returns. write: the model's blob
     * fields, after the common ones. read: those fields into s, whose common fields
     * are read already; every value validated, 0 (with ggfmu_fail) if refused. */
    void (*save)(const gg_instance *g, gg_snapshot *s);
    gg_status (*restore)(gg_instance *g, const char *fn, const gg_snapshot *s);
    void (*write)(ggfmu_writer *w, const gg_snapshot *s);
    int (*read)(gg_instance *g, ggfmu_reader *r, gg_snapshot *s, const uint32_t count[],
                const unsigned char *const data[]);
} gg_model;

/* In a glue file: its generated interface <PREFIX>_variables.h is what this layer
 * assumes (the Reals as parameters from 0, inputs, outputs; the log categories). */
#define GG_CHECK_INTERFACE(P)                                                              \
    typedef char P##_reals_are_parameters_inputs_outputs[                                 \
        (int)P##_FIRST_PARAMETER == 0 && (int)P##_FIRST_INPUT == (int)P##_NPARAMETERS      \
        && (int)P##_FIRST_OUTPUT == (int)P##_FIRST_INPUT + (int)P##_NINPUTS ? 1 : -1];     \
    typedef char P##_log_categories_are_the_layer_s[                                       \
        (int)P##_LOG_STATUSWARNING == (int)GG_LOG_STATUSWARNING                            \
        && (int)P##_LOG_STATUSDISCARD == (int)GG_LOG_STATUSDISCARD                         \
        && (int)P##_LOG_STATUSERROR == (int)GG_LOG_STATUSERROR                             \
        && (int)P##_LOG_ALL == (int)GG_LOG_ALL                                             \
        && (int)P##_NLOG_CATEGORIES == (int)GG_NLOG_CATEGORIES ? 1 : -1]

/* The one model of this library (its glue file). */
extern const gg_model ggfmu_this_model;

#define GG_INSTANCE_TAG 0x4747494eu  /* marks a live instance */

struct gg_instance {
    unsigned tag;               /* GG_INSTANCE_TAG while the instance lives */
    const gg_model *model;
    gg_host host;
    char *name;
    unsigned log_mask;          /* bit GG_LOG_* set: that category is logged */
    int mode;                   /* one of the lifecycle bits */
    double t0;                  /* start time [s] */
    double *par, *in, *out;     /* the Real parameters, inputs, outputs */
    int *flags;                 /* the Boolean inputs, 0 or 1 */
    void *core;                 /* the model's own: core_size bytes */
    gg_snapshot *states;        /* every FMU state it holds, freed with it (gg_free) */
};

/* An FMU state: the common fields and the model's (core). */
struct gg_snapshot {
    unsigned tag;
    gg_instance *owner;                /* the instance whose list holds it */
    gg_snapshot *next, **link;         /* the list: next, and the pointer to this one */
    int mode;
    double t0;
    double *par, *in;
    int *flags;
    void *core;                        /* snapshot_size bytes */
};

/* The blob's common fields, in every model's schema first. */
enum { GG_F_MODE, GG_F_T0, GG_F_PARAMETERS, GG_F_INPUTS, GG_NCOMMON_FIELDS };
#define GG_COMMON_FIELDS {"mode", 's'}, {"t0", 'f'}, {"parameters", 'f'}, {"inputs", 'f'}

/* ggfmu.c */
gg_instance *gg_new(const char *name, const gg_host *host, int logging_on);
void gg_free(gg_instance *g);
/* The instance behind a host's handle, or NULL if it is not a live one. */
gg_instance *gg_instance_of(void *handle);
void gg_log(const gg_instance *g, gg_status status, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
int gg_allowed(gg_instance *g, const char *fn, int mask);
gg_status gg_set_logging(gg_instance *g, const char *fn, int on, size_t n,
                         const char *const categories[]);
gg_status gg_setup(gg_instance *g, const char *fn, double start_time);
gg_status gg_enter_initialisation(gg_instance *g, const char *fn);
gg_status gg_exit_initialisation(gg_instance *g, const char *fn);
gg_status gg_do_step(gg_instance *g, const char *fn, double t, double h);
gg_status gg_terminate(gg_instance *g, const char *fn);
gg_status gg_reset(gg_instance *g, const char *fn);
double gg_time(const gg_instance *g);
/* Values by value reference: fmi = 2 (one reference per scalar) or 3 (one per
 * variable, arrays whole, 0 = time). nvalues is the number of doubles in values. */
gg_status gg_get_reals(gg_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       double values[], size_t nvalues);
gg_status gg_set_reals(gg_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       const double values[], size_t nvalues);
/* The Boolean inputs by value reference (FMI 2.0 and 3.0: one per variable); values
 * as 0/1 ints (the wrappers translate fmi2Boolean / fmi3Boolean). */
gg_status gg_get_booleans(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                          size_t nvr, int values[]);
gg_status gg_set_booleans(gg_instance *g, const char *fn, int fmi, const unsigned vr[],
                          size_t nvr, const int values[]);
/* Values of a type this FMU has none of: OK for none, else an error naming them. */
gg_status gg_no_such_type(gg_instance *g, const char *fn, const char *type, size_t nvr);
gg_status gg_unsupported(gg_instance *g, const char *fn, const char *why);
/* The shortest decimal that reads back as v. */
void gg_format_double(double v, char *buf, size_t n);
const char *gg_mode_name(int mode);
/* "parameters not finite: name = value, ..." of every non-finite parameter into
 * why[0..n); 0 if there is none. */
int gg_nonfinite_parameters(const double par[], char *why, size_t n);
/* 1 if every output is finite, else 0 and "non-finite outputs NAME ..." in why[0..n)
 * (n may be 0). */
int gg_finite_outputs(const double out[], char *why, size_t n);
/* One range of a model's parameter checks: a scalar (size 1) or the norm of a vector
 * of `size` parameters from value reference vr, inside [lo, hi] `unit`. */
typedef struct { const char *name; int vr, size; double lo, hi; const char *unit; } gg_range;
/* 0 if every range holds, else nonzero and "parameter NAME = v is outside [lo, hi]
 * UNIT: no step could be finite" in why[0..n). */
int gg_range_problem(const gg_range ranges[], size_t nranges, const double par[], char *why,
                     size_t n);
/* The time check of a step: 1 if t is the instance's time to a quarter of h, else the
 * Discard logged ("the WHAT is at t = ...") and 0. */
int gg_on_time(gg_instance *g, const char *fn, double t, double h);

/* ggfmu_state.c */
/* Free every FMU state g still holds (gg_free calls it). */
void gg_free_states(gg_instance *g);
gg_status gg_get_state(gg_instance *g, const char *fn, gg_snapshot **state);
gg_status gg_set_state(gg_instance *g, const char *fn, const gg_snapshot *state);
gg_status gg_free_state(gg_instance *g, const char *fn, gg_snapshot **state);
gg_status gg_serialized_size(gg_instance *g, const char *fn, const gg_snapshot *state,
                             size_t *size);
gg_status gg_serialize(gg_instance *g, const char *fn, const gg_snapshot *state,
                       unsigned char *bytes, size_t size);
gg_status gg_deserialize(gg_instance *g, const char *fn, const unsigned char *bytes, size_t size,
                         gg_snapshot **state);
/* One int64 of a blob field that must hold exactly one ("the field \"NAME\" must hold
 * one value"). */
int gg_get_int(ggfmu_reader *r, int field, uint32_t count, const unsigned char *data,
               long long *v);

#endif
