/* The GGAidedNavigator FMU without FMI types: the instance, its lifecycle, its values
 * and its FMU state, shared by the FMI 2.0 and FMI 3.0 wrappers (ggaided_fmi2.c,
 * ggaided_fmi3.c), which only translate types and names. It is GGNavigator's FMU layer
 * (ggnav_fmu.h, the same functions under the same names, in another library) around
 * the aided core (ggaided_core.h), with Boolean inputs (the aiding flags) and the
 * filter's state in the FMU state.
 *
 * - ggaided_fmu.c: the lifecycle (a state machine guarded by masks: a call in the
 *   wrong state returns GG_ERROR and logs why, never crashes), the values by
 *   value reference, the step around the core.
 * - ggaided_fmustate.c: FMU states, their serialization and its strict reader.
 *
 * No globals: every instance owns its memory, allocated through the host's
 * functions and freed in gg_free, so distinct instances are safe on distinct
 * threads and a host may dlclose the library after freeing its instances.
 */
#ifndef GGAIDED_FMU_H
#define GGAIDED_FMU_H

#include <stddef.h>

#include "ggaided_core.h"
#include "ggaided_variables.h"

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

#define GG_INSTANCE_TAG 0x4747494eu  /* marks a live instance */

struct gg_instance {
    unsigned tag;               /* GG_INSTANCE_TAG while the instance lives */
    gg_host host;
    char *name;
    unsigned log_mask;          /* bit GGAIDED_LOG_* set: that category is logged */
    int mode;                   /* one of the lifecycle bits */
    double t0;                  /* start time [s] */
    double par[GGAIDED_NPARAMETERS];
    double in[GGAIDED_NINPUTS];
    double out[GGAIDED_NOUTPUTS];
    int out_stale;              /* initialization mode: outputs to recompute */
    int flags[GGAIDED_NBOOLEANS];   /* the Boolean inputs: baro, gnss, st valid */
    gga_state nav;              /* the aided navigator, valid from the end of initialization on */
    gg_snapshot *states;        /* every FMU state it holds, freed with it (gg_free) */
};

/* ggaided_fmu.c */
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
gg_status gg_get_booleans(gg_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                          int values[]);
gg_status gg_set_booleans(gg_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                          const int values[]);
/* The outputs of an aided navigator (GGAIDED_NOUTPUTS: gga_outputs, then P); 0 if any is
 * not finite (then why names it). */
int gg_outputs_of(const gga_state *nav, double out[GGAIDED_NOUTPUTS], char *why, size_t n);
/* The core's settings from the parameter block. */
void gg_settings(const double par[GGAIDED_NPARAMETERS], gga_settings *set);
/* Values of a type this FMU has none of: OK for none, else an error naming them. */
gg_status gg_no_such_type(gg_instance *g, const char *fn, const char *type, size_t nvr);
gg_status gg_unsupported(gg_instance *g, const char *fn, const char *why);

/* ggaided_fmustate.c */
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

/* Shared by the two files: the shortest decimal that reads back as v. */
void gg_format_double(double v, char *buf, size_t n);
const char *gg_mode_name(int mode);
/* 0 if the parameters can give a finite step (the ranges of native/README.md,
 * GGNavigator's and the filter's), else nonzero and a message naming the parameter in
 * why[0..n). */
int gg_parameter_problem(const double par[GGAIDED_NPARAMETERS], char *why, size_t n);

#endif
