/* A bare FMI 2.0 host for the native GGNavigator FMU: dlopen, the fmi2 calls, nothing
 * else (no Python, no FMI library). The tests compile and run it; README "From other
 * FMI tools" shows how to use it as an example.
 *
 *   cc -std=c99 -O2 -I FMU/sources tests/bare_host.c -o bare_host -ldl -lpthread
 *   ./bare_host FMU READINGS.csv MODE [OUT]
 *
 * FMU is an extracted native/fmi2/GGNavigator.fmu; its sources/ give the FMI types
 * and the generated value references (ggnav_variables.h). It loads
 * binaries/linux64/GGNavigator.so; another platform's binary is named with
 * -DGGNAV_BINARY='"win64/GGNavigator.dll"' (for Windows: x86_64-w64-mingw32-gcc
 * -static -pthread; tests/test_platforms.py runs it under wine). READINGS.csv is in
 * the format of GGNavigator_in.csv: a header "time","a1_x",...,"a6_z", then one row
 * of 19 numbers per communication point; the reading of a row drives the step from
 * its time. MODE:
 *
 *   run       two instances side by side over every row, their outputs compared bit
 *             for bit at every step; OUT gets the outputs (time and the 19 outputs per
 *             row, float64, machine byte order). Prints the cost per step.
 *   threads   two instances on two threads (the second on readings scaled by
 *             1 + 1e-6), then two more one after the other; each threaded run must
 *             equal its sequential twin bit for bit.
 *   exercise  the failure paths: an invalid parameter, calls out of order, a NaN
 *             input, a rollback by get/set and by serialize/deserialize (also into
 *             another instance), refused blobs, a reset; every outcome is checked
 *             against an instance that just runs.
 *   blobs     OUT is a file of serialized states, each a 4-byte length (machine byte
 *             order) then its bytes: each is deserialized into an instance that has
 *             stepped; a refused one must leave its outputs unchanged, an accepted
 *             one is set and stepped. Prints how many were accepted.
 *   hostile   the call sequences that crash pythonfmu's wrapper (docs/fmu_state.md):
 *             a state freed twice, serialize buffers of the wrong size, NULL pointers
 *             in every state function and in get/set; each must return the documented
 *             status. Then states left unfreed: freeInstance must free them (run it
 *             under LeakSanitizer or valgrind).
 *   fuzz      OUT is a count N: N mutations (bit flips, bytes set, inserted, deleted,
 *             the blob cut) of a state after 8 steps, each deserialized; prints how
 *             many were accepted (the checksum must refuse every one).
 *
 * The native GGAidedNavigator runs in the same host, compiled against a header
 * "ggnav_variables.h" that names its variables (tests/test_native_aided.py): its
 * READINGS.csv rows hold all its Real inputs (the readings, then the aiding), then its
 * GGNAV_NBOOLEANS Boolean inputs (the aiding flags, 0 or 1), set before each step.
 *
 * Every instance is terminated and freed, the library closed; exit status 0 when
 * every check passed, 1 otherwise (each failure is printed), 2 on a usage error.
 */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "host_dl.h"

#ifndef GGNAV_BINARY               /* the library in binaries/: the platform's */
#define GGNAV_BINARY "linux64/" GGNAV_MODEL_IDENTIFIER ".so"
#endif

#include "fmi2Functions.h"
#include "ggnav_variables.h"

#define NIN GGNAV_NINPUTS
#define NOUT GGNAV_NOUTPUTS
#ifdef GGNAV_NBOOLEANS             /* Boolean inputs after the Reals (the aided navigator) */
#define NBOOL GGNAV_NBOOLEANS
#else
#define NBOOL 0
#endif
#define NCOL (NIN + NBOOL)         /* numbers per row of READINGS.csv after the time */
#define H 0.01                     /* the readings' step [s], checked against the file */

static struct {                    /* the FMU's functions, found by dlsym */
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2GetRealStatusTYPE *real_status;
} F;

static int failures = 0;
#define CHECK(cond, ...)                                               \
    do {                                                               \
        if (!(cond)) {                                                 \
            fprintf(stderr, "bare_host: FAILED %s:%d: ", __FILE__, __LINE__); \
            fprintf(stderr, __VA_ARGS__);                              \
            fputc('\n', stderr);                                       \
            failures++;                                                \
        }                                                              \
    } while (0)

/* ------------------------------------------------------------------ logging */

typedef struct {                   /* one instance's environment, living as long as it */
    fmi2CallbackFunctions cb;      /* the FMU keeps a pointer to these */
    char last[2048];               /* the last message */
    int quiet;                     /* expected errors: keep, do not print */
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

/* ------------------------------------------------------------------ readings */

typedef struct { long n; double *t, *a; } readings_t;     /* a: n rows of NCOL */

static int read_readings(const char *path, readings_t *r)
{
    FILE *f = fopen(path, "r");
    char line[8192], want[32];
    long cap = 1024;
    int i;
    if (!f) {
        fprintf(stderr, "bare_host: cannot open %s\n", path);
        return 0;
    }
    if (!fgets(line, sizeof line, f) || strncmp(line, "\"time\"", 6) != 0) {
        fprintf(stderr, "bare_host: %s: the header must start with \"time\"\n", path);
        fclose(f);
        return 0;
    }
    for (i = 0; i < 18; i++) {     /* the 18 readings' names, in order */
        snprintf(want, sizeof want, ",\"a%d_%c\"", i / 3 + 1, "xyz"[i % 3]);
        if (!strstr(line, want)) {
            fprintf(stderr, "bare_host: %s: no column %s in the header\n", path, want + 1);
            fclose(f);
            return 0;
        }
    }
    r->n = 0;
    r->t = malloc(cap * sizeof *r->t);
    r->a = malloc(cap * NCOL * sizeof *r->a);
    while (r->t && r->a && fgets(line, sizeof line, f)) {
        char *p = line, *end;
        if (r->n == cap) {
            cap *= 2;
            r->t = realloc(r->t, cap * sizeof *r->t);
            r->a = realloc(r->a, cap * NCOL * sizeof *r->a);
            if (!r->t || !r->a)
                break;
        }
        r->t[r->n] = strtod(p, &end);
        for (i = 0; i < NCOL; i++) {
            if (*end != ',') {
                fprintf(stderr, "bare_host: %s: row %ld has fewer than %d readings\n", path,
                        r->n + 1, NCOL);
                fclose(f);
                return 0;
            }
            r->a[r->n * NCOL + i] = strtod(end + 1, &end);
        }
        r->n++;
    }
    fclose(f);
    if (!r->t || !r->a || r->n < 2) {
        fprintf(stderr, "bare_host: %s: no readings (or out of memory)\n", path);
        return 0;
    }
    return 1;
}

/* ----------------------------------------------------------------- instances */

static char guid[128], resources[4200];
static const fmi2ValueReference *in_vr, *out_vr;
static fmi2ValueReference vr_in[NIN], vr_out[NOUT];

static fmi2Component instantiate(const char *name, env_t *env)
{
    env->last[0] = '\0';
    env->quiet = 0;
    env->cb.logger = logger;
    env->cb.allocateMemory = calloc;
    env->cb.freeMemory = free;
    env->cb.stepFinished = NULL;
    env->cb.componentEnvironment = env;
    return F.instantiate(name, fmi2CoSimulation, guid, resources, &env->cb, fmi2False,
                         fmi2False);
}

static int initialise(fmi2Component c)
{
    return F.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK
           && F.enter_init(c) == fmi2OK && F.exit_init(c) == fmi2OK;
}

/* One step from row k (its readings, scaled) and the outputs after it. */
static fmi2Status step(fmi2Component c, const readings_t *r, long k, double scale,
                       double out[NOUT])
{
    double a[NIN];
    fmi2Status s;
    int i;
    for (i = 0; i < NIN; i++)
        a[i] = r->a[k * NCOL + i] * scale;
    if (F.set_real(c, in_vr, NIN, a) != fmi2OK)
        return fmi2Error;
#if NBOOL
    {
        fmi2ValueReference vb[NBOOL];
        fmi2Boolean b[NBOOL];
        for (i = 0; i < NBOOL; i++) {
            vb[i] = (fmi2ValueReference)(GGNAV_FIRST_BOOLEAN + i);
            b[i] = r->a[k * NCOL + NIN + i] != 0.0;
        }
        if (F.set_boolean(c, vb, NBOOL, b) != fmi2OK)
            return fmi2Error;
    }
#endif
    s = F.do_step(c, r->t[k], H, fmi2True);
    if (F.get_real(c, out_vr, NOUT, out) != fmi2OK)
        return fmi2Error;
    return s;
}

static double now(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static void finish(fmi2Component c)
{
    CHECK(F.terminate(c) == fmi2OK, "fmi2Terminate failed");
    F.free_instance(c);
}

/* --------------------------------------------------------------------- run */

static int mode_run(const readings_t *r, const char *out_path)
{
    env_t ea, eb;
    fmi2Component a = instantiate("a", &ea), b = instantiate("b", &eb);
    double *out = malloc((size_t)r->n * (NOUT + 1) * sizeof *out), ob[NOUT], t0, c0, wall, cpu;
    long k;
    FILE *f;
    CHECK(a && b && out, "instantiation failed");
    if (!a || !b || !out)
        return 1;
    CHECK(initialise(a) && initialise(b), "initialisation failed");
    out[0] = r->t[0];
    CHECK(F.get_real(a, out_vr, NOUT, out + 1) == fmi2OK, "getReal at t0 failed");
    t0 = now(CLOCK_MONOTONIC);
    c0 = now(CLOCK_PROCESS_CPUTIME_ID);
    for (k = 0; k + 1 < r->n; k++) {
        double *oa = out + (k + 1) * (NOUT + 1);
        oa[0] = r->t[k + 1];
        CHECK(step(a, r, k, 1.0, oa + 1) == fmi2OK, "a: step %ld refused", k);
        CHECK(step(b, r, k, 1.0, ob) == fmi2OK, "b: step %ld refused", k);
        if (memcmp(oa + 1, ob, sizeof ob) != 0) {
            CHECK(0, "the two instances differ after step %ld", k);
            break;
        }
    }
    wall = now(CLOCK_MONOTONIC) - t0;
    cpu = now(CLOCK_PROCESS_CPUTIME_ID) - c0;
    printf("bare_host: %ld steps of 2 instances in %.6f s wall, %.6f s CPU: %.3f us CPU per "
           "step per instance (setReal, doStep, getReal)\n", r->n - 1, wall, cpu,
           1e6 * cpu / (2.0 * (double)(r->n - 1)));
    finish(a);
    finish(b);
    if (out_path) {
        f = fopen(out_path, "wb");
        CHECK(f && fwrite(out, sizeof *out, (size_t)r->n * (NOUT + 1), f)
                       == (size_t)r->n * (NOUT + 1), "cannot write %s", out_path);
        if (f)
            fclose(f);
    }
    free(out);
    return 0;
}

/* ----------------------------------------------------------------- threads */

typedef struct {
    const readings_t *r;
    double scale;
    double *out;                   /* r->n - 1 rows of NOUT */
    int ok;
} job_t;

static void *run_job(void *arg)
{
    job_t *j = arg;
    env_t env;
    fmi2Component c = instantiate(j->scale == 1.0 ? "job" : "scaled job", &env);
    long k;
    j->ok = c && initialise(c);
    for (k = 0; j->ok && k + 1 < j->r->n; k++)
        j->ok = step(c, j->r, k, j->scale, j->out + k * NOUT) == fmi2OK;
    if (c) {
        j->ok = j->ok && F.terminate(c) == fmi2OK;
        F.free_instance(c);
    }
    return NULL;
}

static int mode_threads(const readings_t *r)
{
    job_t jobs[4];
    pthread_t th[2];
    size_t bytes = (size_t)(r->n - 1) * NOUT * sizeof(double);
    int i;
    for (i = 0; i < 4; i++) {
        jobs[i].r = r;
        jobs[i].scale = i % 2 ? 1.000001 : 1.0;
        jobs[i].out = malloc(bytes);
        jobs[i].ok = 0;
    }
    for (i = 0; i < 2; i++)        /* two instances at once, on two threads */
        CHECK(pthread_create(&th[i], NULL, run_job, &jobs[i]) == 0, "pthread_create");
    for (i = 0; i < 2; i++)
        pthread_join(th[i], NULL);
    run_job(&jobs[2]);             /* then the same two, one after the other */
    run_job(&jobs[3]);
    for (i = 0; i < 4; i++)
        CHECK(jobs[i].ok, "job %d failed", i);
    CHECK(memcmp(jobs[0].out, jobs[2].out, bytes) == 0, "thread 1 differs from its twin");
    CHECK(memcmp(jobs[1].out, jobs[3].out, bytes) == 0, "thread 2 differs from its twin");
    CHECK(memcmp(jobs[0].out, jobs[1].out, bytes) != 0, "the scaled readings changed nothing");
    printf("bare_host: 2 threads x %ld steps, bit-identical to the sequential runs: %s\n",
           r->n - 1, failures ? "no" : "yes");
    for (i = 0; i < 4; i++)
        free(jobs[i].out);
    return 0;
}

/* ---------------------------------------------------------------- exercise */

static int expect_message(const env_t *e, const char *text)
{
    return strstr(e->last, text) != NULL;
}

static int mode_exercise(const readings_t *r)
{
    const long n = r->n - 1 < 300 ? r->n - 1 : 300;
    env_t eref, et, eo;
    fmi2Component ref = instantiate("reference", &eref), t = instantiate("test", &et),
                  other = instantiate("other", &eo);
    double *want = malloc((size_t)n * NOUT * sizeof *want), o[NOUT], before[NOUT], nan_in[NIN];
    const fmi2ValueReference vr_L = GGNAV_VR_L, bad_vr = GGNAV_NSCALARS + 7;
    fmi2Real bad_L = -1.0, good_L = 0.1;
    fmi2FMUstate s = NULL, s2 = NULL;
    fmi2Byte *blob;
    size_t size = 0;
    long k;
    int i;
    if (!ref || !t || !other || !want) {
        CHECK(0, "instantiation failed");
        return 1;
    }
    et.quiet = eo.quiet = 1;
    CHECK(initialise(ref), "reference: initialisation failed");
    for (k = 0; k < n; k++)
        CHECK(step(ref, r, k, 1.0, want + k * NOUT) == fmi2OK, "reference: step %ld", k);

    /* Calls out of order and bad references: errors, never a crash. */
    CHECK(F.do_step(t, 0.0, H, fmi2True) == fmi2Error, "doStep before initialisation");
    CHECK(expect_message(&et, "not allowed"), "no message: %s", et.last);
    CHECK(F.get_real(t, &bad_vr, 1, o) == fmi2Error, "getReal of an unknown reference");
    CHECK(F.exit_init(t) == fmi2Error, "exitInitializationMode before entering it");
    CHECK(F.get_real(NULL, out_vr, NOUT, o) == fmi2Error, "a NULL instance");

    /* An invalid parameter: exitInitializationMode says Error, with a message. */
    CHECK(F.setup(t, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK, "setup");
    CHECK(F.set_real(t, &vr_L, 1, &bad_L) == fmi2OK, "set L");
    CHECK(F.enter_init(t) == fmi2OK, "enter");
    CHECK(F.exit_init(t) == fmi2Error, "an invalid L must make exitInitializationMode fail");
    CHECK(expect_message(&et, "baseline L must be positive"), "no message: %s", et.last);
    CHECK(F.do_step(t, 0.0, H, fmi2True) == fmi2Error, "doStep after a failed initialisation");
    CHECK(F.reset(t) == fmi2OK, "reset after the failure");
    CHECK(F.set_real(t, &vr_L, 1, &good_L) == fmi2OK, "set L again");
    CHECK(initialise(t), "initialisation after the reset");
    CHECK(F.set_real(t, &vr_L, 1, &good_L) == fmi2Error, "a parameter set after initialisation");

    for (k = 0; k < n; k++) {
        if (k == 20) {             /* a NaN input: Discard, the state unchanged */
            CHECK(F.get_real(t, out_vr, NOUT, before) == fmi2OK, "get before the NaN");
            memcpy(nan_in, r->a + k * NIN, sizeof nan_in);
            nan_in[7] = NAN;
            CHECK(F.set_real(t, in_vr, NIN, nan_in) == fmi2OK, "set the NaN");
            CHECK(F.do_step(t, r->t[k], H, fmi2True) == fmi2Discard, "a NaN must be discarded");
            CHECK(expect_message(&et, "a3_y=nan") && expect_message(&et, "t=0.2 s"),
                  "the message must name the input and the time: %s", et.last);
            CHECK(F.get_real(t, out_vr, NOUT, o) == fmi2OK && memcmp(o, before, sizeof o) == 0,
                  "the outputs changed after a discarded step");
        }
        if (k == 100) {            /* rollback by get/set */
            CHECK(F.get_state(t, &s) == fmi2OK, "getFMUstate");
            for (i = 0; i < 30; i++)
                step(t, r, k + i, 1.000001, o);
            CHECK(F.set_state(t, s) == fmi2OK, "setFMUstate");
        }
        if (k == 150) {            /* rollback by serialize/deserialize, into another instance */
            CHECK(F.get_state(t, &s) == fmi2OK, "getFMUstate over a state");
            CHECK(F.state_size(t, s, &size) == fmi2OK && size > 0, "serialized size");
            blob = malloc(size);
            CHECK(blob && F.serialize(t, s, blob, size) == fmi2OK, "serialize");
            CHECK(F.deserialize(t, blob, size - 1, &s2) == fmi2Error, "a truncated blob");
            CHECK(expect_message(&et, "refused"), "no message: %s", et.last);
            blob[size / 2] ^= 0x55;
            CHECK(F.deserialize(other, blob, size, &s2) == fmi2Error || s2 != NULL,
                  "a flipped byte: refused or a valid state");
            blob[size / 2] ^= 0x55;
            if (s2)
                F.free_state(other, &s2);
            CHECK(F.deserialize(other, blob, size, &s2) == fmi2OK, "deserialize");
            CHECK(F.set_state(other, s2) == fmi2OK, "setFMUstate into another instance");
            for (i = 0; i < 40; i++)
                step(t, r, k + i, 1.000001, o);              /* spoil the original */
            CHECK(F.deserialize(t, blob, size, &s2) == fmi2Error,
                  "a state of another instance overwritten");
            CHECK(expect_message(&et, "belongs to another instance"), "no message: %s", et.last);
            CHECK(F.free_state(other, &s2) == fmi2OK && s2 == NULL, "freeFMUstate");
            CHECK(F.deserialize(t, blob, size, &s) == fmi2OK, "deserialize over a state");
            CHECK(F.set_state(t, s) == fmi2OK, "setFMUstate of the deserialized state");
            free(blob);
        }
        CHECK(step(t, r, k, 1.0, o) == fmi2OK, "test: step %ld", k);
        CHECK(memcmp(o, want + k * NOUT, sizeof o) == 0, "test differs from the reference "
              "after step %ld", k);
        if (k >= 150) {
            CHECK(step(other, r, k, 1.0, o) == fmi2OK, "other: step %ld", k);
            CHECK(memcmp(o, want + k * NOUT, sizeof o) == 0, "the restored instance differs "
                  "after step %ld", k);
        }
    }
    CHECK(F.reset(t) == fmi2OK && initialise(t), "reset and initialise again");
    for (k = 0; k < 20; k++) {     /* after a reset: the same run again */
        CHECK(step(t, r, k, 1.0, o) == fmi2OK, "after the reset: step %ld", k);
        CHECK(memcmp(o, want + k * NOUT, sizeof o) == 0, "after the reset, step %ld", k);
    }
    CHECK(F.free_state(t, &s) == fmi2OK && s == NULL, "freeFMUstate");
    CHECK(F.free_state(other, &s2) == fmi2OK && s2 == NULL, "freeFMUstate");
    finish(ref);
    finish(t);
    finish(other);
    printf("bare_host: exercise over %ld steps: %d failure(s)\n", n, failures);
    free(want);
    return 0;
}

/* ------------------------------------------------------------------- blobs */

static int mode_blobs(const readings_t *r, const char *path)
{
    env_t env;
    fmi2Component c = instantiate("blobs", &env);
    FILE *f = fopen(path, "rb");
    double before[NOUT], o[NOUT];
    unsigned int len;
    long k, accepted = 0, refused = 0;
    fmi2FMUstate start = NULL;
    CHECK(c && f, "instantiation or %s failed", path);
    if (!c || !f)
        return 1;
    env.quiet = 1;
    CHECK(initialise(c), "initialisation");
    for (k = 0; k < 8 && k + 1 < r->n; k++)
        step(c, r, k, 1.0, o);
    CHECK(F.get_state(c, &start) == fmi2OK, "getFMUstate");
    while (fread(&len, sizeof len, 1, f) == 1) {
        fmi2Byte *blob = malloc(len ? len : 1);
        fmi2FMUstate s = NULL;
        fmi2Status status;
        if (!blob || fread(blob, 1, len, f) != len) {
            CHECK(0, "a short blob file");
            free(blob);
            break;
        }
        CHECK(F.set_state(c, start) == fmi2OK, "back to the start");
        CHECK(F.get_real(c, out_vr, NOUT, before) == fmi2OK, "getReal");
        status = F.deserialize(c, blob, len, &s);
        if (status == fmi2OK) {
            accepted++;
            fmi2Real t = 0.0;
            CHECK(F.set_state(c, s) == fmi2OK, "an accepted state must set");
            F.real_status(c, fmi2LastSuccessfulTime, &t);      /* Error before initialised */
            status = F.do_step(c, t, H, fmi2True);
            CHECK(status == fmi2OK || status == fmi2Discard || status == fmi2Error,
                  "doStep status %d", (int)status);
            CHECK(F.free_state(c, &s) == fmi2OK, "freeFMUstate");
        } else {
            refused++;
            CHECK(status == fmi2Error && s == NULL, "a refused blob: status %d", (int)status);
            CHECK(F.get_real(c, out_vr, NOUT, o) == fmi2OK && !memcmp(o, before, sizeof o),
                  "a refused blob changed the instance");
        }
        free(blob);
    }
    fclose(f);
    CHECK(F.free_state(c, &start) == fmi2OK, "freeFMUstate");
    finish(c);
    printf("bare_host: blobs: %ld accepted, %ld refused\n", accepted, refused);
    return 0;
}

/* ----------------------------------------------------------------- hostile */

static int mode_hostile(const readings_t *r)
{
    env_t env;
    fmi2Component c = instantiate("hostile", &env);
    const fmi2ValueReference vr_L = GGNAV_VR_L;
    fmi2FMUstate s = NULL, s2 = NULL, kept[3] = {NULL, NULL, NULL};
    fmi2Byte *blob, small[16];
    fmi2Real v = 0.0;
    size_t size = 0, bad_size;
    double o[NOUT];
    long k;
    CHECK(c != NULL, "instantiation");
    if (!c)
        return 1;
    env.quiet = 1;
    CHECK(initialise(c), "initialisation");
    for (k = 0; k < 8 && k + 1 < r->n; k++)
        step(c, r, k, 1.0, o);

    /* 1. Free twice: the first sets the pointer to NULL, the second is a no-op. */
    CHECK(F.get_state(c, &s) == fmi2OK && s != NULL, "getFMUstate");
    CHECK(F.free_state(c, &s) == fmi2OK && s == NULL, "freeFMUstate must set it to NULL");
    CHECK(F.free_state(c, &s) == fmi2OK && s == NULL, "a second freeFMUstate");

    /* 2. Serialize buffers of the wrong size: Error with a message, nothing written. */
    CHECK(F.get_state(c, &s) == fmi2OK, "getFMUstate");
    CHECK(F.state_size(c, s, &size) == fmi2OK && size > 16, "serialized size");
    blob = calloc(size + 4096, 1);
    CHECK(blob != NULL, "out of memory");
    if (!blob)
        return 1;
    CHECK(F.serialize(c, s, blob, size + 4096) == fmi2Error, "a buffer 4096 bytes too large");
    CHECK(expect_message(&env, "the state needs"), "no message: %s", env.last);
    bad_size = (size_t)256 << 20;          /* 256 MiB claimed, 16 bytes given */
    memset(small, 0x5a, sizeof small);
    CHECK(F.serialize(c, s, small, bad_size) == fmi2Error, "a size of 256 MiB");
    CHECK(F.serialize(c, s, small, sizeof small) == fmi2Error, "a size of 16");
    CHECK(small[0] == 0x5a && small[15] == 0x5a, "a refused serialize wrote bytes");
    CHECK(F.serialize(c, s, blob, size) == fmi2OK, "serialize at the right size");

    /* 3. NULL pointers: Error (never Fatal, never a crash), with a message. */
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
    CHECK(expect_message(&env, "NULL"), "no message: %s", env.last);
    CHECK(F.get_real(NULL, &vr_L, 1, &v) == fmi2Error, "getReal(NULL, ...)");
    CHECK(F.get_real(c, NULL, 1, &v) == fmi2Error, "getReal(c, NULL, 1, v)");
    CHECK(F.get_real(c, &vr_L, 1, NULL) == fmi2Error, "getReal(c, vr, 1, NULL)");
    CHECK(F.set_real(c, in_vr, NIN, NULL) == fmi2Error, "setReal(c, vr, n, NULL)");
    CHECK(F.get_state(NULL, &s2) == fmi2Error && s2 == NULL, "GetFMUstate(NULL, &s)");
    CHECK(F.set_state(NULL, s) == fmi2Error, "SetFMUstate(NULL, s)");
    CHECK(F.free_state(NULL, &s) == fmi2Error && s != NULL, "FreeFMUstate(NULL, &s)");
    CHECK(F.state_size(NULL, s, &size) == fmi2Error, "SerializedFMUstateSize(NULL, ...)");
    CHECK(F.deserialize(NULL, blob, size, &s2) == fmi2Error, "DeSerializeFMUstate(NULL, ...)");
    /* ... and the instance still works. */
    CHECK(F.set_state(c, s) == fmi2OK, "setFMUstate after the hostile calls");
    CHECK(step(c, r, 8, 1.0, o) == fmi2OK, "a step after the hostile calls");

    /* States the host never frees: freeInstance frees them. */
    CHECK(F.get_state(c, &kept[0]) == fmi2OK && F.get_state(c, &kept[1]) == fmi2OK,
          "getFMUstate");
    CHECK(F.deserialize(c, blob, size, &kept[2]) == fmi2OK, "deserialize");
    free(blob);
    finish(c);                             /* s and kept[] are freed by freeInstance */
    printf("bare_host: hostile calls done\n");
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

static int mode_fuzz(const readings_t *r, long n)
{
    env_t env;
    fmi2Component c = instantiate("fuzz", &env);
    fmi2FMUstate s = NULL, got = NULL;
    fmi2Byte *good, *blob;
    size_t size = 0, len, at, i;
    double o[NOUT];
    long k, accepted = 0, same = 0;
    CHECK(c != NULL, "instantiation");
    if (!c)
        return 1;
    env.quiet = 1;
    CHECK(initialise(c), "initialisation");
    for (k = 0; k < 8 && k + 1 < r->n; k++)
        step(c, r, k, 1.0, o);
    CHECK(F.get_state(c, &s) == fmi2OK && F.state_size(c, s, &size) == fmi2OK, "state");
    good = malloc(size);
    blob = malloc(size + 16);
    if (!good || !blob || F.serialize(c, s, good, size) != fmi2OK) {
        CHECK(0, "serialize");
        return 1;
    }
    CHECK(F.deserialize(c, good, size, &got) == fmi2OK, "the unmutated blob must be accepted");
    CHECK(F.free_state(c, &got) == fmi2OK, "freeFMUstate");
    for (k = 0; k < n; k++) {
        unsigned long long x = next_random();
        memcpy(blob, good, size);
        len = size;
        at = (size_t)(x >> 8) % size;
        switch (x % 6) {
        case 0: blob[at] ^= (fmi2Byte)(1u << ((x >> 40) % 8)); break;          /* one bit */
        case 1: blob[at] ^= (fmi2Byte)(1 + (x >> 40) % 255); break;            /* one byte */
        case 2:                                                                 /* a run */
            for (i = 0; i < 8 && at + i < size; i++)
                blob[at + i] = (fmi2Byte)(next_random() >> 24);
            break;
        case 3: len = at; break;                                                /* cut */
        case 4:                                                                 /* insert */
            memmove(blob + at + 1, blob + at, size - at);
            blob[at] = (fmi2Byte)(x >> 48);
            len = size + 1;
            break;
        default:                                                                /* delete */
            memmove(blob + at, blob + at + 1, size - at - 1);
            len = size - 1;
            break;
        }
        if (len == size && memcmp(blob, good, size) == 0) {
            same++;                        /* a no-op mutation: not counted */
            continue;
        }
        if (F.deserialize(c, blob, len, &got) == fmi2OK) {
            accepted++;
            F.free_state(c, &got);
        }
        CHECK(got == NULL, "a refused blob left a state");
    }
    free(good);
    free(blob);
    F.free_state(c, &s);
    finish(c);
    printf("bare_host: fuzz: %ld mutations, %ld accepted\n", n - same, accepted);
    return 0;
}

/* -------------------------------------------------------------------- main */

static int load(const char *fmu, host_lib *lib)
{
    char path[4200], md[65536];
    const char *p;
    size_t len;
    FILE *f;
    snprintf(path, sizeof path, "%s/modelDescription.xml", fmu);
    f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "bare_host: cannot open %s\n", path);
        return 0;
    }
    len = fread(md, 1, sizeof md - 1, f);
    md[len] = '\0';
    fclose(f);
    p = strstr(md, "guid=\"");
    if (!p || sscanf(p + 6, "%127[^\"]", guid) != 1) {
        fprintf(stderr, "bare_host: no guid in %s\n", path);
        return 0;
    }
    snprintf(resources, sizeof resources, "file://%s/resources", fmu);
    snprintf(path, sizeof path, "%s/binaries/" GGNAV_BINARY, fmu);
    *lib = host_open(path);
    if (!*lib) {
        fprintf(stderr, "bare_host: cannot load %s: %s\n", path, host_error());
        return 0;
    }
#define FIND(field, name)                                                  \
    *(void **)(&F.field) = host_sym(*lib, name);                             \
    if (!F.field) {                                                        \
        fprintf(stderr, "bare_host: the FMU has no %s\n", name);          \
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
    FIND(set_boolean, "fmi2SetBoolean")
    FIND(do_step, "fmi2DoStep")
    FIND(get_state, "fmi2GetFMUstate")
    FIND(set_state, "fmi2SetFMUstate")
    FIND(free_state, "fmi2FreeFMUstate")
    FIND(state_size, "fmi2SerializedFMUstateSize")
    FIND(serialize, "fmi2SerializeFMUstate")
    FIND(deserialize, "fmi2DeSerializeFMUstate")
    FIND(real_status, "fmi2GetRealStatus")
    return 1;
}

int main(int argc, char **argv)
{
    readings_t r = {0, NULL, NULL};
    host_lib lib = NULL;
    int i;
    if (argc < 4 || (strcmp(argv[3], "run") && strcmp(argv[3], "threads")
                     && strcmp(argv[3], "exercise") && strcmp(argv[3], "blobs")
                     && strcmp(argv[3], "hostile") && strcmp(argv[3], "fuzz"))
        || ((!strcmp(argv[3], "blobs") || !strcmp(argv[3], "fuzz")) && argc < 5)) {
        fprintf(stderr, "usage: %s FMU_DIR READINGS.csv "
                "run|threads|exercise|blobs|hostile|fuzz [OUT]\n", argv[0]);
        return 2;
    }
    for (i = 0; i < NIN; i++)
        vr_in[i] = GGNAV_FIRST_INPUT + i;
    for (i = 0; i < NOUT; i++)
        vr_out[i] = GGNAV_FIRST_OUTPUT + i;
    in_vr = vr_in;
    out_vr = vr_out;
    if (!load(argv[1], &lib) || !read_readings(argv[2], &r)) {
        if (lib)
            host_close(lib);
        free(r.t);
        free(r.a);
        return 2;
    }
    CHECK(fabs(r.t[1] - r.t[0] - H) < 1e-12, "the readings are not at %g s", H);
    if (!strcmp(argv[3], "run"))
        mode_run(&r, argc > 4 ? argv[4] : NULL);
    else if (!strcmp(argv[3], "threads"))
        mode_threads(&r);
    else if (!strcmp(argv[3], "blobs"))
        mode_blobs(&r, argv[4]);
    else if (!strcmp(argv[3], "hostile"))
        mode_hostile(&r);
    else if (!strcmp(argv[3], "fuzz"))
        mode_fuzz(&r, strtol(argv[4], NULL, 10));
    else
        mode_exercise(&r);
    free(r.t);
    free(r.a);
    CHECK(host_close(lib) == 0, "closing the library: %s", host_error());
    printf("bare_host: %s\n", failures ? "FAILED" : "ok");
    return failures ? 1 : 0;
}
