/* A bare FMI 2.0 host for the native GGSensor FMU: dlopen, the fmi2 calls, nothing else
 * (no Python, no FMI library). tests/test_native_sensor.py compiles and runs it, plain
 * and under ASan+UBSan (with LeakSanitizer).
 *
 *   cc -std=c99 -O2 -I FMU/sources tests/bare_host_sensor.c -o bare_host_sensor -ldl -lpthread
 *   ./bare_host_sensor FMU MODE [N]
 *
 * FMU is an extracted native/fmi2/GGSensor.fmu (its sources/ give the FMI types and the
 * generated value references). Every instance has every noise term on and is driven by
 * a synthetic tumbling motion 1 km above the equator. MODE:
 *
 *   run       two instances side by side for N steps (default 500, across the noise's
 *             first block at 4096 when N > 4096), bit for bit; a rollback by get/set
 *             and by serialize/deserialize must repeat the readings exactly; NaN and
 *             non-unit inputs give NaN readings (Warning) and a discarded step, good
 *             inputs then continue; an invalid parameter is refused at
 *             exitInitializationMode naming it.
 *   hostile   the call sequences that crash pythonfmu's wrapper (issue 22, 1-3): a
 *             state freed twice, serialize buffers of the wrong size, NULL pointers in
 *             every state function and in get/set; each returns the documented status.
 *             Then states left unfreed: freeInstance frees them.
 *   fuzz      N mutations of a state after 8 steps, each deserialized; prints how many
 *             were accepted (the checksum refuses every one).
 *   threads   four instances on four threads for N steps (default 500), each equal bit
 *             for bit to one run alone before (run it under ThreadSanitizer).
 *   sequences N random API sequences of 60 calls each (lifecycle calls in any order,
 *             random and hostile values: NaN, huge, zero steps, wrong times, states of
 *             the sequence, serialized and corrupted); every call must return a
 *             status (no crash, no sanitizer report) and an instance must always be
 *             freed cleanly.
 *
 * Exit status 0 when every check passed, 1 otherwise (each failure printed), 2 on a
 * usage error.
 */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_dl.h"
#include "fmi2Functions.h"
#include "ggsensor_variables.h"

#define NIN GGSENSOR_NINPUTS
#define NOUT GGSENSOR_NOUTPUTS
#define H 0.01

static struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2SetIntegerTYPE *set_integer;
    fmi2GetStringTYPE *get_string;
    fmi2SetStringTYPE *set_string;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
} F;

static int failures = 0;
#define CHECK(cond, ...)                                                          \
    do {                                                                          \
        if (!(cond)) {                                                            \
            fprintf(stderr, "bare_host_sensor: FAILED %s:%d: ", __FILE__, __LINE__); \
            fprintf(stderr, __VA_ARGS__);                                         \
            fputc('\n', stderr);                                                  \
            failures++;                                                           \
        }                                                                         \
    } while (0)

typedef struct {
    fmi2CallbackFunctions cb;
    char last[2048];
    int quiet;
} env_t;

static void logger(fmi2ComponentEnvironment e, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    env_t *env = e;
    va_list args;
    va_start(args, message);
    vsnprintf(env->last, sizeof env->last, message, args);
    va_end(args);
    if (!env->quiet)
        fprintf(stderr, "[%s] status %d %s: %s\n", instance, (int)status, category, env->last);
}

static int said(const env_t *e, const char *text) { return strstr(e->last, text) != NULL; }

static char guid[128];
static fmi2ValueReference vr_in[NIN], vr_out[NOUT];

static fmi2Component instantiate(const char *name, env_t *env)
{
    memset(env, 0, sizeof *env);
    env->cb.logger = logger;
    env->cb.allocateMemory = calloc;
    env->cb.freeMemory = free;
    env->cb.componentEnvironment = env;
    return F.instantiate(name, fmi2CoSimulation, guid, "", &env->cb, fmi2False, fmi2False);
}

/* Every noise term on, a misaligned and offset accelerometer, seed 7. */
static fmi2Status initialise(fmi2Component c, double L)
{
    static const fmi2ValueReference vr[] = {GGSENSOR_VR_L, GGSENSOR_VR_noise_psd,
        GGSENSOR_VR_bias_instability, GGSENSOR_VR_random_walk, GGSENSOR_VR_resolution,
        GGSENSOR_VR_misalignment2_y_z, GGSENSOR_VR_position3_z_x, GGSENSOR_VR_spec_bias};
    const double v[] = {L, 1e-6, 1e-7, 1e-8, 1e-12, 1e-4, 2e-5, 1e-6};
    const fmi2ValueReference vr_seed = GGSENSOR_NSCALARS;
    const fmi2Integer seed = 7;
    fmi2Status s;
    if (F.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK
        || F.enter_init(c) != fmi2OK
        || F.set_real(c, vr, sizeof vr / sizeof vr[0], v) != fmi2OK
        || F.set_integer(c, &vr_seed, 1, &seed) != fmi2OK)
        return fmi2Error;
    s = F.exit_init(c);
    return s;
}

/* The synthetic motion at sample k: O 1 km above the equator, tumbling. */
static void motion(long k, double u[NIN])
{
    double t = k * H, a = 0.3 * t, n;
    memset(u, 0, NIN * sizeof u[0]);
    u[0] = 6378137.0 + 1000.0 + 10.0 * sin(t);
    u[1] = 50.0 * t;
    u[3] = 10.0 * cos(t);
    u[4] = 50.0;
    u[6] = -10.0 * sin(t);
    u[9] = cos(a / 2), u[10] = sin(a / 2) * 0.6, u[11] = sin(a / 2) * 0.8, u[12] = 0.0;
    n = sqrt(u[9] * u[9] + u[10] * u[10] + u[11] * u[11]);
    u[9] /= n, u[10] /= n, u[11] /= n;
    u[13] = 0.18, u[14] = 0.24, u[15] = 7.292115e-5 + 0.01 * sin(t);
    u[18] = 0.01 * cos(t);
}

/* Set the inputs of sample k, read the outputs, step. */
static fmi2Status step(fmi2Component c, long k, const double *override, double out[NOUT])
{
    double u[NIN];
    fmi2Status s;
    motion(k, u);
    if (override)
        memcpy(u, override, sizeof u);
    if (F.set_real(c, vr_in, NIN, u) != fmi2OK)
        return fmi2Error;
    s = F.get_real(c, vr_out, NOUT, out);
    if (s != fmi2OK)
        return s;
    return F.do_step(c, k * H, H, fmi2True);
}

static void finish(fmi2Component c)
{
    F.terminate(c);
    F.free_instance(c);
}

static int same(const double *a, const double *b, int n) { return memcmp(a, b, n * sizeof *a) == 0; }

/* --------------------------------------------------------------------- run */

static int mode_run(long n)
{
    env_t e1, e2;
    fmi2Component a = instantiate("a", &e1), b = instantiate("b", &e2);
    fmi2FMUstate s = NULL, t = NULL;
    fmi2Byte *blob;
    double oa[NOUT], ob[NOUT], again[NOUT], u[NIN];
    size_t size = 0;
    long k, at = n / 2;
    CHECK(a && b, "instantiation");
    if (!a || !b)
        return 1;
    CHECK(initialise(a, 0.1) == fmi2OK && initialise(b, 0.1) == fmi2OK, "initialisation");
    for (k = 0; k < n; k++) {
        if (k == at)
            CHECK(F.get_state(a, &s) == fmi2OK, "getFMUstate");
        CHECK(step(a, k, NULL, oa) == fmi2OK && step(b, k, NULL, ob) == fmi2OK, "step %ld", k);
        CHECK(same(oa, ob, NOUT), "the two instances differ at step %ld", k);
        CHECK(isfinite(oa[0]) && fabs(oa[NOUT - 3]) > 9.0, "readings at step %ld", k);
    }
    /* Rollback to `at`, by set and by serialize/deserialize into the other instance. */
    CHECK(F.set_state(a, s) == fmi2OK, "setFMUstate");
    CHECK(F.state_size(a, s, &size) == fmi2OK, "size");
    blob = malloc(size);
    CHECK(blob && F.serialize(a, s, blob, size) == fmi2OK, "serialize");
    CHECK(F.deserialize(b, blob, size, &t) == fmi2OK && F.set_state(b, t) == fmi2OK,
          "deserialize into the other instance");
    for (k = at; k < at + 5; k++) {
        CHECK(step(a, k, NULL, oa) == fmi2OK && step(b, k, NULL, ob) == fmi2OK, "replay %ld", k);
        CHECK(same(oa, ob, NOUT), "the replays differ at step %ld", k);
    }
    /* Bad inputs: NaN readings (Warning), a discarded step, then good inputs go on. */
    e1.quiet = 1;
    motion(at + 5, u);
    u[4] = NAN;
    CHECK(step(a, at + 5, u, oa) == fmi2Warning && isnan(oa[0]) && isnan(oa[NOUT - 1]),
          "NaN input: NaN readings and a Warning");
    CHECK(said(&e1, "v_y = nan"), "the message names the input: %s", e1.last);
    CHECK(F.do_step(a, (at + 5) * H, H, fmi2True) == fmi2Discard, "the step after it");
    motion(at + 5, u);
    u[9] = 2.0;
    CHECK(F.set_real(a, vr_in, NIN, u) == fmi2OK && F.get_real(a, vr_out, NOUT, oa) == fmi2Warning
          && said(&e1, "not unit"), "a quaternion that is not unit: %s", e1.last);
    CHECK(step(a, at + 5, NULL, oa) == fmi2OK && step(b, at + 5, NULL, ob) == fmi2OK
          && same(oa, ob, NOUT), "good inputs continue exactly");
    CHECK(F.do_step(a, 0.5 * H, H, fmi2True) == fmi2Discard && said(&e1, "the sensor is at"),
          "a step at the wrong time");
    CHECK(F.do_step(a, (at + 6) * H, 2 * H, fmi2True) == fmi2Discard && said(&e1, "dt ="),
          "a step of the wrong size");
    /* Calls out of order: Error with a message, the instance unharmed. */
    CHECK(F.enter_init(a) == fmi2Error && said(&e1, "not allowed"), "enterInitializationMode");
    CHECK(F.exit_init(a) == fmi2Error, "exitInitializationMode twice");
    {
        const fmi2ValueReference vr_L = GGSENSOR_VR_L, vr_seed = GGSENSOR_NSCALARS;
        const double L = 0.25;
        const fmi2Integer seed = 3;
        CHECK(F.set_real(a, &vr_L, 1, &L) == fmi2Error, "a parameter after initialisation");
        CHECK(F.set_integer(a, &vr_seed, 1, &seed) == fmi2Error, "the random seed after initialisation");
        CHECK(F.set_real(a, &vr_out[0], 1, &L) == fmi2Error, "an output");
    }
    CHECK(step(a, at + 6, NULL, oa) == fmi2OK && step(b, at + 6, NULL, ob) == fmi2OK
          && same(oa, ob, NOUT), "the instance is unharmed");
    CHECK(F.set_state(a, s) == fmi2OK && step(a, at, NULL, again) == fmi2OK, "rollback again");
    free(blob);
    F.free_state(a, &s);
    F.free_state(b, &t);
    finish(a);
    finish(b);
    /* An invalid parameter: refused at exitInitializationMode, named. */
    a = instantiate("bad", &e1);
    e1.quiet = 1;
    CHECK(initialise(a, 0.0) == fmi2Error && said(&e1, "parameter L = 0"), "L = 0: %s", e1.last);
    CHECK(F.do_step(a, 0.0, H, fmi2True) == fmi2Error, "a step after a refused initialisation");
    finish(a);
    printf("bare_host_sensor: run: %ld steps, two instances bit for bit\n", n);
    return 0;
}

/* ----------------------------------------------------------------- hostile */

static int mode_hostile(void)
{
    env_t env;
    fmi2Component c = instantiate("hostile", &env);
    const fmi2ValueReference vr_L = GGSENSOR_VR_L, vr_earth = GGSENSOR_NSCALARS + 1;
    fmi2FMUstate s = NULL, s2 = NULL, kept[3] = {NULL, NULL, NULL};
    fmi2Byte *blob, small[16];
    fmi2Real v = 0.0;
    fmi2String earth = NULL;
    size_t size = 0;
    double o[NOUT];
    long k;
    CHECK(c != NULL, "instantiation");
    if (!c)
        return 1;
    env.quiet = 1;
    CHECK(initialise(c, 0.1) == fmi2OK, "initialisation");
    for (k = 0; k < 8; k++)
        step(c, k, NULL, o);
    /* 1. Free twice: the first sets the pointer to NULL, the second is a no-op. */
    CHECK(F.get_state(c, &s) == fmi2OK && s != NULL, "getFMUstate");
    CHECK(F.free_state(c, &s) == fmi2OK && s == NULL, "freeFMUstate must set it to NULL");
    CHECK(F.free_state(c, &s) == fmi2OK && s == NULL, "a second freeFMUstate");
    /* 2. Serialize buffers of the wrong size: Error with a message, nothing written. */
    CHECK(F.get_state(c, &s) == fmi2OK, "getFMUstate");
    CHECK(F.state_size(c, s, &size) == fmi2OK && size > 16, "serialized size");
    blob = calloc(size + 4096, 1);
    if (!blob)
        return 1;
    CHECK(F.serialize(c, s, blob, size + 4096) == fmi2Error && said(&env, "the state needs"),
          "a buffer 4096 bytes too large");
    memset(small, 0x5a, sizeof small);
    CHECK(F.serialize(c, s, small, (size_t)256 << 20) == fmi2Error, "a size of 256 MiB");
    CHECK(F.serialize(c, s, small, sizeof small) == fmi2Error, "a size of 16");
    CHECK(small[0] == 0x5a && small[15] == 0x5a, "a refused serialize wrote bytes");
    CHECK(F.serialize(c, s, blob, size) == fmi2OK, "serialize at the right size");
    /* 3. NULL pointers: Error (never Fatal, never a crash). */
    CHECK(F.get_state(c, NULL) == fmi2Error, "GetFMUstate(c, NULL)");
    CHECK(F.free_state(c, NULL) == fmi2Error, "FreeFMUstate(c, NULL)");
    CHECK(F.state_size(c, s, NULL) == fmi2Error, "SerializedFMUstateSize(c, s, NULL)");
    CHECK(F.state_size(c, NULL, &size) == fmi2Error, "SerializedFMUstateSize(c, NULL, &n)");
    CHECK(F.serialize(c, NULL, blob, size) == fmi2Error, "SerializeFMUstate(c, NULL, ...)");
    CHECK(F.serialize(c, s, NULL, size) == fmi2Error, "SerializeFMUstate(c, s, NULL, n)");
    CHECK(F.deserialize(c, blob, size, NULL) == fmi2Error, "DeSerializeFMUstate(..., NULL)");
    CHECK(F.deserialize(c, NULL, size, &s2) == fmi2Error && s2 == NULL,
          "DeSerializeFMUstate(c, NULL, n, &s)");
    CHECK(F.set_state(c, NULL) == fmi2Error, "SetFMUstate(c, NULL)");
    CHECK(F.get_real(NULL, &vr_L, 1, &v) == fmi2Error, "getReal(NULL, ...)");
    CHECK(F.get_real(c, NULL, 1, &v) == fmi2Error, "getReal(c, NULL, 1, v)");
    CHECK(F.get_real(c, &vr_L, 1, NULL) == fmi2Error, "getReal(c, vr, 1, NULL)");
    CHECK(F.set_real(c, vr_in, NIN, NULL) == fmi2Error, "setReal(c, vr, n, NULL)");
    CHECK(F.set_real(c, NULL, 1, &v) == fmi2Error, "setReal(c, NULL, 1, v)");
    CHECK(F.get_integer(c, NULL, 1, NULL) == fmi2Error, "getInteger(c, NULL, 1, NULL)");
    CHECK(F.get_string(c, &vr_earth, 1, NULL) == fmi2Error, "getString(c, vr, 1, NULL)");
    CHECK(F.get_string(c, &vr_earth, 1, &earth) == fmi2OK && earth
          && strcmp(earth, "ZonalEarth") == 0, "getString(earth)");
    CHECK(F.set_string(NULL, &vr_earth, 1, &earth) == fmi2Error, "setString(NULL, ...)");
    CHECK(F.get_state(NULL, &s2) == fmi2Error && s2 == NULL, "GetFMUstate(NULL, &s)");
    CHECK(F.set_state(NULL, s) == fmi2Error, "SetFMUstate(NULL, s)");
    CHECK(F.free_state(NULL, &s) == fmi2Error && s != NULL, "FreeFMUstate(NULL, &s)");
    CHECK(F.state_size(NULL, s, &size) == fmi2Error, "SerializedFMUstateSize(NULL, ...)");
    CHECK(F.deserialize(NULL, blob, size, &s2) == fmi2Error, "DeSerializeFMUstate(NULL, ...)");
    CHECK(F.do_step(NULL, 0.0, H, fmi2True) == fmi2Error, "doStep(NULL, ...)");
    /* ... and the instance still works. */
    CHECK(F.set_state(c, s) == fmi2OK, "setFMUstate after the hostile calls");
    CHECK(step(c, 8, NULL, o) == fmi2OK, "a step after the hostile calls");
    /* States the host never frees: freeInstance frees them. */
    CHECK(F.get_state(c, &kept[0]) == fmi2OK && F.get_state(c, &kept[1]) == fmi2OK,
          "getFMUstate");
    CHECK(F.deserialize(c, blob, size, &kept[2]) == fmi2OK, "deserialize");
    free(blob);
    finish(c);
    printf("bare_host_sensor: hostile calls done\n");
    return 0;
}

/* -------------------------------------------------------------------- fuzz */

static unsigned long long rng_state = 0x9e3779b97f4a7c15ull;

static unsigned long long next_random(void)      /* xorshift64* */
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 2685821657736338717ull;
}

static int mode_fuzz(long n)
{
    env_t env;
    fmi2Component c = instantiate("fuzz", &env);
    fmi2FMUstate s = NULL, got = NULL;
    fmi2Byte *good, *blob;
    size_t size = 0, len, at, i;
    double o[NOUT], before[NOUT];
    long k, accepted = 0, same_blob = 0;
    if (!c)
        return 1;
    env.quiet = 1;
    CHECK(initialise(c, 0.1) == fmi2OK, "initialisation");
    for (k = 0; k < 8; k++)
        step(c, k, NULL, o);
    CHECK(F.get_real(c, vr_out, NOUT, before) == fmi2OK, "outputs");
    CHECK(F.get_state(c, &s) == fmi2OK && F.state_size(c, s, &size) == fmi2OK, "state");
    good = malloc(size);
    blob = malloc(size + 16);
    if (!good || !blob || F.serialize(c, s, good, size) != fmi2OK)
        return 1;
    CHECK(F.deserialize(c, good, size, &got) == fmi2OK, "the unmutated blob must be accepted");
    CHECK(F.free_state(c, &got) == fmi2OK, "freeFMUstate");
    for (k = 0; k < n; k++) {
        unsigned long long x = next_random();
        memcpy(blob, good, size);
        len = size;
        at = (size_t)(x >> 8) % size;
        switch (x % 6) {
        case 0: blob[at] ^= (fmi2Byte)(1u << ((x >> 40) % 8)); break;
        case 1: blob[at] ^= (fmi2Byte)(1 + (x >> 40) % 255); break;
        case 2:
            for (i = 0; i < 8 && at + i < size; i++)
                blob[at + i] = (fmi2Byte)(next_random() >> 24);
            break;
        case 3: len = at; break;
        case 4:
            memmove(blob + at + 1, blob + at, size - at);
            blob[at] = (fmi2Byte)(x >> 48);
            len = size + 1;
            break;
        default:
            memmove(blob + at, blob + at + 1, size - at - 1);
            len = size - 1;
            break;
        }
        if (len == size && memcmp(blob, good, size) == 0) {
            same_blob++;
            continue;
        }
        if (F.deserialize(c, blob, len, &got) == fmi2OK) {
            accepted++;
            F.free_state(c, &got);
        }
        CHECK(got == NULL, "a refused blob left a state");
    }
    CHECK(F.get_real(c, vr_out, NOUT, o) == fmi2OK && same(o, before, NOUT),
          "the refused blobs changed the outputs");
    free(good);
    free(blob);
    F.free_state(c, &s);
    finish(c);
    printf("bare_host_sensor: fuzz: %ld mutations, %ld accepted\n", n - same_blob, accepted);
    return 0;
}

/* ----------------------------------------------------------------- threads */

#define NTHREADS 4

typedef struct { long n; double last[NOUT]; int ok; } job_t;

static void *run_job(void *arg)
{
    job_t *job = arg;
    env_t env;
    fmi2Component c = instantiate("thread", &env);
    long k;
    job->ok = c != NULL && initialise(c, 0.1) == fmi2OK;
    for (k = 0; job->ok && k < job->n; k++)
        job->ok = step(c, k, NULL, job->last) == fmi2OK;
    if (c)
        finish(c);
    return NULL;
}

static int mode_threads(long n)
{
    job_t alone, jobs[NTHREADS];
    pthread_t th[NTHREADS];
    int i;
    alone.n = n;
    run_job(&alone);
    CHECK(alone.ok, "the run alone");
    for (i = 0; i < NTHREADS; i++) {
        jobs[i].n = n;
        CHECK(pthread_create(&th[i], NULL, run_job, &jobs[i]) == 0, "pthread_create");
    }
    for (i = 0; i < NTHREADS; i++) {
        pthread_join(th[i], NULL);
        CHECK(jobs[i].ok && same(jobs[i].last, alone.last, NOUT),
              "thread %d differs from the run alone", i);
    }
    printf("bare_host_sensor: threads: %d instances, %ld steps each, bit for bit\n", NTHREADS, n);
    return 0;
}

/* --------------------------------------------------------------- sequences */

static double hostile_value(unsigned long long x)
{
    static const double V[] = {0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, -1e300, 0.01, 0.1,
                               6378137.0, 7e6, 1e-6, 1e3};
    switch (x % 4) {
    case 0: return NAN;
    case 1: return (x >> 8) & 1 ? INFINITY : -INFINITY;
    case 2: return V[(x >> 8) % (sizeof V / sizeof V[0])];
    default: return ((double)(x >> 11) / 9007199254740992.0 - 0.5) * 2e7;
    }
}

static int mode_sequences(long n)
{
    static const fmi2Status VALID[] = {fmi2OK, fmi2Warning, fmi2Discard, fmi2Error};
    long seq, call, bad = 0, steps = 0, restored = 0;
    for (seq = 0; seq < n; seq++) {
        env_t env;
        fmi2Component c = instantiate("seq", &env);
        fmi2FMUstate s[2] = {NULL, NULL};
        fmi2Byte blob[4096];
        size_t size = 0;
        double u[NIN], o[NOUT], t = 0.0;
        long k = 0;
        if (!c)
            return 1;
        env.quiet = 1;
        if (next_random() & 3)                /* most sequences start initialised */
            CHECK(initialise(c, 0.1) == fmi2OK, "initialisation");
        for (call = 0; call < 60; call++) {
            unsigned long long x = next_random();
            fmi2Status st = fmi2OK;
            fmi2ValueReference vr = (fmi2ValueReference)((x >> 16) % (GGSENSOR_NSCALARS + 4));
            double v = hostile_value(x >> 20);
            int i;
            size_t j;
            switch (x % 16) {
            case 0: st = F.setup(c, fmi2False, 0.0, (x >> 8) & 1 ? 0.0 : v, fmi2False, 0.0); break;
            case 1: st = F.enter_init(c); break;
            case 2: st = F.exit_init(c); break;
            case 3:                           /* a parameter: hostile one time in four */
                if ((x >> 8) & 3)
                    v = vr == GGSENSOR_VR_dt ? H : vr == GGSENSOR_VR_L ? 0.2 : 1e-6;
                st = F.set_real(c, &vr, 1, &v);
                break;
            case 4:
                motion(k, u);
                if ((x >> 8) & 1)
                    u[(x >> 9) % NIN] = v;
                st = F.set_real(c, vr_in, NIN, u);
                break;
            case 5: st = F.get_real(c, vr_out, NOUT, o); break;
            case 6: st = F.do_step(c, t, (x >> 8) & 3 ? H : v, fmi2True);
                if (st == fmi2OK) {
                    t += H;
                    k++;
                    steps++;
                }
                break;
            case 7: st = F.do_step(c, v, H, fmi2True); break;
            case 8: st = F.get_state(c, &s[(x >> 8) & 1]); break;
            case 9:
                st = F.set_state(c, s[(x >> 8) & 1]);
                restored += st == fmi2OK;
                break;
            case 10: st = F.free_state(c, &s[(x >> 8) & 1]); break;
            case 11:
                st = F.state_size(c, s[(x >> 8) & 1], &size);
                if (st == fmi2OK && size <= sizeof blob) {
                    st = F.serialize(c, s[(x >> 8) & 1], blob, size);
                    if (st == fmi2OK && (x >> 9) & 1)
                        blob[(x >> 10) % size] ^= (fmi2Byte)(1 + (x >> 30) % 255);
                    if (st == fmi2OK)
                        st = F.deserialize(c, blob, size, &s[(x >> 40) & 1]);
                }
                break;
            case 12: st = F.reset(c); t = 0.0; k = 0; break;
            case 13: st = F.terminate(c); break;
            case 14: {
                const fmi2ValueReference vs = GGSENSOR_NSCALARS, ve = GGSENSOR_NSCALARS + 1;
                const fmi2Integer seed = (fmi2Integer)(x >> 33) - (1 << 29);
                const char *earth = (x >> 8) & 1 ? "PointMass" : "Moon";
                st = (x >> 9) & 1 ? F.set_integer(c, &vs, 1, &seed) : F.set_string(c, &ve, 1, &earth);
                break;
            }
            default:
                for (i = 0, j = 0; i < NIN; i++)
                    u[i] = hostile_value(next_random());
                (void)j;
                st = F.set_real(c, vr_in, NIN, u);
                break;
            }
            for (i = 0; i < 4 && st != VALID[i]; i++)
                ;
            if (i == 4) {
                bad++;
                CHECK(0, "sequence %ld call %ld (kind %llu): status %d", seq, call, x % 16, (int)st);
            }
        }
        F.free_instance(c);                   /* with whatever states it still holds */
    }
    printf("bare_host_sensor: sequences: %ld of 60 calls, %ld steps taken, %ld states set, "
           "%ld bad statuses\n", n, steps, restored, bad);
    return 0;
}

/* -------------------------------------------------------------------- main */

static int load(const char *fmu, host_lib *lib)
{
    char path[4200], md[262144];
    const char *p;
    size_t len;
    int i;
    FILE *f;
    snprintf(path, sizeof path, "%s/modelDescription.xml", fmu);
    f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "bare_host_sensor: cannot open %s\n", path);
        return 0;
    }
    len = fread(md, 1, sizeof md - 1, f);
    md[len] = '\0';
    fclose(f);
    p = strstr(md, "guid=\"");
    if (!p || sscanf(p + 6, "%127[^\"]", guid) != 1)
        return 0;
    snprintf(path, sizeof path, "%s/binaries/linux64/" GGSENSOR_MODEL_IDENTIFIER ".so", fmu);
    *lib = host_open(path);
    if (!*lib) {
        fprintf(stderr, "bare_host_sensor: cannot load %s: %s\n", path, host_error());
        return 0;
    }
#define FIND(field, name)                                                  \
    *(void **)(&F.field) = host_sym(*lib, name);                           \
    if (!F.field) {                                                        \
        fprintf(stderr, "bare_host_sensor: the FMU has no %s\n", name);    \
        return 0;                                                          \
    }
    FIND(instantiate, "fmi2Instantiate")
    FIND(free_instance, "fmi2FreeInstance")
    FIND(setup, "fmi2SetupExperiment")
    FIND(enter_init, "fmi2EnterInitializationMode")
    FIND(exit_init, "fmi2ExitInitializationMode")
    FIND(terminate, "fmi2Terminate")
    FIND(reset, "fmi2Reset")
    FIND(get_real, "fmi2GetReal")
    FIND(set_real, "fmi2SetReal")
    FIND(get_integer, "fmi2GetInteger")
    FIND(set_integer, "fmi2SetInteger")
    FIND(get_string, "fmi2GetString")
    FIND(set_string, "fmi2SetString")
    FIND(do_step, "fmi2DoStep")
    FIND(get_state, "fmi2GetFMUstate")
    FIND(set_state, "fmi2SetFMUstate")
    FIND(free_state, "fmi2FreeFMUstate")
    FIND(state_size, "fmi2SerializedFMUstateSize")
    FIND(serialize, "fmi2SerializeFMUstate")
    FIND(deserialize, "fmi2DeSerializeFMUstate")
    for (i = 0; i < NIN; i++)
        vr_in[i] = (fmi2ValueReference)(GGSENSOR_FIRST_INPUT + i);
    for (i = 0; i < NOUT; i++)
        vr_out[i] = (fmi2ValueReference)(GGSENSOR_FIRST_OUTPUT + i);
    return 1;
}

int main(int argc, char **argv)
{
    host_lib lib;
    long n = argc > 3 ? strtol(argv[3], NULL, 10) : 500;
    if (argc < 3 || (strcmp(argv[2], "run") && strcmp(argv[2], "hostile")
                     && strcmp(argv[2], "fuzz") && strcmp(argv[2], "threads")
                     && strcmp(argv[2], "sequences"))) {
        fprintf(stderr, "usage: %s FMU run|hostile|fuzz|threads|sequences [N]\n", argv[0]);
        return 2;
    }
    if (!load(argv[1], &lib))
        return 1;
    if (!strcmp(argv[2], "run"))
        mode_run(n);
    else if (!strcmp(argv[2], "hostile"))
        mode_hostile();
    else if (!strcmp(argv[2], "threads"))
        mode_threads(n);
    else if (!strcmp(argv[2], "sequences"))
        mode_sequences(n);
    else
        mode_fuzz(n);
    host_close(lib);
    if (failures)
        fprintf(stderr, "bare_host_sensor: %d checks failed\n", failures);
    else
        printf("bare_host_sensor: ok\n");
    return failures ? 1 : 0;
}
