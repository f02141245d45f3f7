/* The GGSensor FMU without FMI types: the instance, its lifecycle, its values and its
 * FMU state, shared by the FMI 2.0 and FMI 3.0 wrappers (ggsensor_fmi2.c,
 * ggsensor_fmi3.c), which only translate types and names; as ggnav_fmu.h is for the
 * navigator.
 *
 * - ggsensor_fmu.c: the lifecycle (a state machine guarded by masks: a call in the
 *   wrong state returns GS_ERROR and logs why, never crashes), the values by value
 *   reference (Reals; the Integer seed; the String earth), the step around the core
 *   (ggsensor_core.h): outputs computed from the inputs set now when they are read.
 * - ggsensor_fmustate.c: FMU states and their serialization (ggfmu_blob.h).
 *
 * No globals: every instance owns its memory, allocated through the host's functions
 * and freed in gs_free (with every FMU state it still holds).
 */
#ifndef GGSENSOR_FMU_H
#define GGSENSOR_FMU_H

#include <stddef.h>
#include <stdint.h>

#include "ggsensor_core.h"
#include "ggsensor_variables.h"

/* Statuses, numbered as fmi2Status and fmi3Status. */
typedef enum { GS_OK, GS_WARNING, GS_DISCARD, GS_ERROR, GS_FATAL } gs_status;

/* Lifecycle states, one bit each, so that a call is checked against a mask. */
enum {
    GS_INSTANTIATED = 1 << 0,
    GS_INITIALISING = 1 << 1,
    GS_STEPPING = 1 << 2,          /* initialised: step mode */
    GS_TERMINATED = 1 << 3,
    GS_FAILED = 1 << 4             /* a call returned GS_ERROR: reset, set a state or free */
};
#define GS_ANY_STATE (GS_INSTANTIATED | GS_INITIALISING | GS_STEPPING | GS_TERMINATED | GS_FAILED)

/* The non-Real parameters, after the Real variables (ggins.fmi.variables.SENSOR ends
 * with them): FMI 2.0 value references after the scalars, FMI 3.0 after the variables. */
#define GS_VR_SEED GGSENSOR_NSCALARS
#define GS_VR_EARTH (GGSENSOR_NSCALARS + 1)
#define GS3_VR_SEED GGSENSOR3_NVARIABLES
#define GS3_VR_EARTH (GGSENSOR3_NVARIABLES + 1)
#define GS_EARTH_SIZE 65           /* the earth parameter: up to 64 bytes */

typedef struct gs_instance gs_instance;
typedef struct gs_snapshot gs_snapshot;

typedef struct {
    void *(*alloc)(size_t count, size_t size);   /* calloc-like */
    void (*release)(void *p);
    void (*log)(const gs_instance *g, gs_status status, const char *category,
                const char *message);
    const void *host;           /* the wrapper's data (FMI 2.0: its callbacks), for log */
    void (*function)(void);     /* the wrapper's function (FMI 3.0: the logger), for log */
    void *environment;
} gs_host;

#define GS_INSTANCE_TAG 0x4753454eu  /* marks a live instance */

/* What an FMU state holds and restores (besides the sensor, rebuilt from it). */
typedef struct {
    int mode;
    double t0;
    double par[GGSENSOR_NPARAMETERS];
    double in[GGSENSOR_NINPUTS];
    int64_t seed;
    char earth[GS_EARTH_SIZE];
    int64_t k;                  /* the current sample */
} gs_values;

struct gs_instance {
    unsigned tag;
    gs_host host;
    char *name;
    unsigned log_mask;
    gs_values v;
    double out[GGSENSOR_NOUTPUTS];
    int dirty;                  /* inputs, parameters or time changed since out */
    char bad[512];              /* why the inputs set now are unusable; "" if they are not */
    int built;                  /* sensor is valid (from the end of initialization on) */
    ggs_sensor sensor;
    gs_snapshot *states;        /* every FMU state it holds, freed with it */
};

/* ggsensor_fmu.c */
gs_instance *gs_new(const char *name, const gs_host *host, int logging_on);
void gs_free(gs_instance *g);
gs_instance *gs_instance_of(void *handle);
void gs_log(const gs_instance *g, gs_status status, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
const char *gs_mode_name(int mode);
int gs_allowed(gs_instance *g, const char *fn, int mask);
gs_status gs_set_logging(gs_instance *g, const char *fn, int on, size_t n,
                         const char *const categories[]);
gs_status gs_setup(gs_instance *g, const char *fn, double start_time);
gs_status gs_enter_initialisation(gs_instance *g, const char *fn);
gs_status gs_exit_initialisation(gs_instance *g, const char *fn);
gs_status gs_do_step(gs_instance *g, const char *fn, double t, double h);
gs_status gs_terminate(gs_instance *g, const char *fn);
gs_status gs_reset(gs_instance *g, const char *fn);
double gs_time(const gs_instance *g);
gs_status gs_get_reals(gs_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       double values[], size_t nvalues);
gs_status gs_set_reals(gs_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       const double values[], size_t nvalues);
/* The Integer seed (FMI 2.0: fmi2Integer; FMI 3.0: Int64) and the String earth. */
gs_status gs_get_seed(gs_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                      int64_t values[]);
gs_status gs_set_seed(gs_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                      const int64_t values[]);
gs_status gs_get_earth(gs_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       const char *values[]);
gs_status gs_set_earth(gs_instance *g, const char *fn, int fmi, const unsigned vr[], size_t nvr,
                       const char *const values[]);
gs_status gs_no_such_type(gs_instance *g, const char *fn, const char *type, size_t nvr);
gs_status gs_unsupported(gs_instance *g, const char *fn, const char *why);
/* The sensor of values v (parameters, seed, earth): 0, or nonzero and why. */
int gs_build(const gs_values *v, ggs_sensor *s, char *why, size_t n);

/* ggsensor_fmustate.c */
void gs_free_states(gs_instance *g);
gs_status gs_get_state(gs_instance *g, const char *fn, gs_snapshot **state);
gs_status gs_set_state(gs_instance *g, const char *fn, const gs_snapshot *state);
gs_status gs_free_state(gs_instance *g, const char *fn, gs_snapshot **state);
gs_status gs_serialized_size(gs_instance *g, const char *fn, const gs_snapshot *state,
                             size_t *size);
gs_status gs_serialize(gs_instance *g, const char *fn, const gs_snapshot *state,
                       unsigned char *bytes, size_t size);
gs_status gs_deserialize(gs_instance *g, const char *fn, const unsigned char *bytes, size_t size,
                         gs_snapshot **state);

#endif
