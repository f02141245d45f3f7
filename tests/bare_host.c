/* A bare FMI 2.0 host for every native FMU: dlopen, the fmi2 calls, nothing else (no
 * Python, no FMI library). The tests compile and run it; README "From other FMI tools"
 * shows how to use it as an example.
 *
 *   cc -std=c99 -O2 -I FMU/sources tests/bare_host.c -o bare_host -ldl -lpthread
 *   ./bare_host FMU INPUTS MODE [ARG]
 *
 * FMU is an extracted native/fmi2/<model>.fmu; its sources/ give the FMI types and the
 * generated value references. The model is GGNavigator's unless another descriptor is
 * named, -DBARE_HOST_MODEL='"bare_host_ggaided.h"' or '"bare_host_ggsensor.h"'
 * (tests/bare_host_<prefix>.h: the sizes and names of its variables, and what it needs
 * beyond them). It loads binaries/linux64/<model>.so; another platform's binary is
 * named with -DGGNAV_BINARY='"win64/GGNavigator.dll"' (for Windows:
 * x86_64-w64-mingw32-gcc -static -pthread; tests/test_platforms.py runs it under wine).
 *
 * INPUTS is a READINGS.csv in the format of GGNavigator_in.csv: a header "time",
 * "a1_x", ..., "a6_z" (and the other inputs' names), then one row per communication
 * point: the time and every input (the Booleans as 0 or 1); a row's inputs drive the
 * step from its time. Or "-": the model's own synthetic inputs (GGSensor's motion), for
 * ARG steps (default 500) in run, threads and exercise. MODE:
 *
 *   run       two instances side by side over every row, their outputs compared bit
 *             for bit at every step; ARG (with a READINGS.csv) gets the outputs (time
 *             and every output per row, float64, machine byte order). Prints the cost
 *             per step.
 *   threads   four instances on four threads (two on inputs scaled by 1 + 1e-6), then
 *             the same four one after the other; each threaded run must equal its
 *             sequential twin bit for bit (run it under ThreadSanitizer).
 *   exercise  the failure paths: an invalid parameter, calls out of order, a NaN
 *             input, a rollback by get/set and by serialize/deserialize (also into
 *             another instance), refused blobs, a reset; every outcome is checked
 *             against an instance that just runs (GGSensor: NaN and non-unit inputs
 *             give NaN readings and a Warning, then a discarded step).
 *   blobs     ARG is a file of serialized states, each a 4-byte length (machine byte
 *             order) then its bytes: each is deserialized into an instance that has
 *             stepped; a refused one must leave its outputs unchanged, an accepted
 *             one is set and stepped. Prints how many were accepted.
 *   hostile   the call sequences that crash pythonfmu's wrapper (docs/fmu_state.md):
 *             a state freed twice, serialize buffers of the wrong size, NULL pointers
 *             in every state function and in get/set; each must return the documented
 *             status. Then states left unfreed: freeInstance must free them (run it
 *             under LeakSanitizer or valgrind).
 *   fuzz      ARG is a count N: N mutations (bit flips, bytes set, inserted, deleted,
 *             the blob cut) of a state after 8 steps, each deserialized; prints how
 *             many were accepted (the checksum must refuse every one).
 *   sequences ARG is a count N: N random API sequences of 60 calls each (lifecycle
 *             calls in any order, random and hostile values: NaN, huge, zero steps,
 *             wrong times, states of the sequence, serialized and corrupted); every
 *             call must return a status (no crash, no sanitizer report) and an instance
 *             must always be freed cleanly.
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
#include "fmi2Functions.h"

#ifdef BARE_HOST_MODEL
#include BARE_HOST_MODEL
#else
#include "bare_host_ggnav.h"
#endif

#ifndef GGNAV_BINARY               /* the library in binaries/: the platform's */
#define GGNAV_BINARY "linux64/" MODEL ".so"
#endif
#ifndef NBOOL                      /* Boolean inputs after the Reals (the aided navigator) */
#define NBOOL 0
#endif
#ifndef SENSOR                     /* feedthrough, synthetic inputs, seed and earth */
#define SENSOR 0
#endif
#define NCOL (NIN + NBOOL)         /* numbers per row of READINGS.csv after the time */
#define H 0.01                     /* the step [s], checked against READINGS.csv */
#define NTHREADS 4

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

static int said(const env_t *e, const char *text) { return strstr(e->last, text) != NULL; }

static int same(const double *a, const double *b, int n) { return !memcmp(a, b, n * sizeof *a); }

/* ------------------------------------------------------------------- inputs */

/* The inputs: READINGS.csv's rows (a: n rows of NCOL), or the model's own for n steps. */
static struct { long n; double *t, *a; int synthetic; } R;

static int read_readings(const char *path)
{
    FILE *f = fopen(path, "r");
    char line[1 << 16], want[32];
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
    for (i = 0; i < 18 && !SENSOR; i++) {      /* the 18 readings' names, in order */
        snprintf(want, sizeof want, ",\"a%d_%c\"", i / 3 + 1, "xyz"[i % 3]);
        if (!strstr(line, want)) {
            fprintf(stderr, "bare_host: %s: no column %s in the header\n", path, want + 1);
            fclose(f);
            return 0;
        }
    }
    R.n = 0;
    R.t = malloc(cap * sizeof *R.t);
    R.a = malloc(cap * NCOL * sizeof *R.a);
    while (R.t && R.a && fgets(line, sizeof line, f)) {
        char *end;
        if (R.n == cap) {
            cap *= 2;
            R.t = realloc(R.t, cap * sizeof *R.t);
            R.a = realloc(R.a, cap * NCOL * sizeof *R.a);
            if (!R.t || !R.a)
                break;
        }
        R.t[R.n] = strtod(line, &end);
        for (i = 0; i < NCOL; i++) {
            if (*end != ',') {
                fprintf(stderr, "bare_host: %s: row %ld has fewer than %d inputs\n", path,
                        R.n + 1, NCOL);
                fclose(f);
                return 0;
            }
            R.a[R.n * NCOL + i] = strtod(end + 1, &end);
        }
        R.n++;
    }
    fclose(f);
    if (!R.t || !R.a || R.n < 2) {
        fprintf(stderr, "bare_host: %s: no readings (or out of memory)\n", path);
        return 0;
    }
    return 1;
}

/* The number of steps the inputs drive. */
static long steps(void) { return R.synthetic ? R.n : R.n - 1; }

/* The time of step k. */
static double time_of(long k) { return R.synthetic ? k * H : R.t[k]; }

/* The inputs of step k, scaled (the Reals of a READINGS.csv; the sensor's position). */
static void inputs(long k, double scale, double u[NIN], fmi2Boolean b[])
{
    int i;
#if SENSOR
    (void)b;
    motion(k, H, u);
    u[0] *= scale;
#else
    for (i = 0; i < NIN; i++)
        u[i] = R.a[k * NCOL + i] * scale;
#endif
    for (i = 0; i < NBOOL; i++)
        b[i] = R.a[k * NCOL + NIN + i] != 0.0;
}

/* ----------------------------------------------------------------- instances */

static char guid[128], resources[4200];
static fmi2ValueReference vr_in[NIN], vr_out[NOUT], vr_bool[NBOOL + 1];

static fmi2Component instantiate(const char *name, env_t *env)
{
    memset(env, 0, sizeof *env);
    env->cb.logger = logger;
    env->cb.allocateMemory = calloc;
    env->cb.freeMemory = free;
    env->cb.stepFinished = NULL;
    env->cb.componentEnvironment = env;
    return F.instantiate(name, fmi2CoSimulation, guid, resources, &env->cb, fmi2False,
                         fmi2False);
}

/* Setup and enter initialization mode, then set the model's own parameters (the
 * sensor's noise terms and seed). */
static int enter(fmi2Component c)
{
    if (F.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK || F.enter_init(c) != fmi2OK)
        return 0;
#if SENSOR
    {
        static const fmi2ValueReference vr[] = PARAMETER_VR;
        static const double value[] = PARAMETER_VALUE;
        const fmi2ValueReference vr_seed = VR_SEED;
        const fmi2Integer seed = SEED;
        return F.set_real(c, vr, sizeof vr / sizeof vr[0], value) == fmi2OK
               && F.set_integer(c, &vr_seed, 1, &seed) == fmi2OK;
    }
#else
    return 1;
#endif
}

static int initialise(fmi2Component c)
{
    return enter(c) && F.exit_init(c) == fmi2OK;
}

/* One step k with its inputs (scaled, or `override`'s Reals) and the outputs: those
 * after it, or (the sensor: feedthrough) the readings of sample k before it. */
static fmi2Status step(fmi2Component c, long k, double scale, const double *override,
                       double out[NOUT])
{
    double u[NIN];
    fmi2Boolean b[NBOOL + 1];
    fmi2Status s;
    inputs(k, scale, u, b);
    if (override)
        memcpy(u, override, sizeof u);
    if (F.set_real(c, vr_in, NIN, u) != fmi2OK)
        return fmi2Error;
    if (NBOOL && F.set_boolean(c, vr_bool, NBOOL, b) != fmi2OK)
        return fmi2Error;
    if (SENSOR) {
        s = F.get_real(c, vr_out, NOUT, out);
        return s != fmi2OK ? s : F.do_step(c, time_of(k), H, fmi2True);
    }
    s = F.do_step(c, time_of(k), H, fmi2True);
    if (F.get_real(c, vr_out, NOUT, out) != fmi2OK)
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

static int mode_run(const char *out_path)
{
    env_t ea, eb;
    fmi2Component a = instantiate("a", &ea), b = instantiate("b", &eb);
    const long n = steps();
    double *out = malloc((size_t)(n + 1) * (NOUT + 1) * sizeof *out), ob[NOUT], t0, c0, wall, cpu;
    long k;
    FILE *f;
    CHECK(a && b && out, "instantiation failed");
    if (!a || !b || !out)
        return 1;
    CHECK(initialise(a) && initialise(b), "initialisation failed");
    out[0] = time_of(0);           /* the sensor's outputs follow inputs not set yet */
    CHECK(SENSOR || F.get_real(a, vr_out, NOUT, out + 1) == fmi2OK, "getReal at t0 failed");
    t0 = now(CLOCK_MONOTONIC);
    c0 = now(CLOCK_PROCESS_CPUTIME_ID);
    for (k = 0; k < n; k++) {
        double *oa = out + (k + 1) * (NOUT + 1);
        oa[0] = time_of(k + 1);
        CHECK(step(a, k, 1.0, NULL, oa + 1) == fmi2OK, "a: step %ld refused", k);
        CHECK(step(b, k, 1.0, NULL, ob) == fmi2OK, "b: step %ld refused", k);
        if (!same(oa + 1, ob, NOUT)) {
            CHECK(0, "the two instances differ after step %ld", k);
            break;
        }
    }
    wall = now(CLOCK_MONOTONIC) - t0;
    cpu = now(CLOCK_PROCESS_CPUTIME_ID) - c0;
    printf("bare_host: %ld steps of 2 instances in %.6f s wall, %.6f s CPU: %.3f us CPU per "
           "step per instance (setReal, doStep, getReal)\n", n, wall, cpu,
           1e6 * cpu / (2.0 * (double)n));
    finish(a);
    finish(b);
    if (out_path) {
        f = fopen(out_path, "wb");
        CHECK(f && fwrite(out, sizeof *out, (size_t)(n + 1) * (NOUT + 1), f)
                       == (size_t)(n + 1) * (NOUT + 1), "cannot write %s", out_path);
        if (f)
            fclose(f);
    }
    free(out);
    return 0;
}

/* ----------------------------------------------------------------- threads */

typedef struct {
    double scale;
    unsigned long long digest;     /* FNV-1a of every output of every step */
    double last[NOUT];
    int ok;
} job_t;

static void *run_job(void *arg)
{
    job_t *j = arg;
    env_t env;
    fmi2Component c = instantiate(j->scale == 1.0 ? "job" : "scaled job", &env);
    double o[NOUT];
    const unsigned char *p = (const unsigned char *)o;
    size_t i;
    long k;
    j->digest = 1469598103934665603ull;
    j->ok = c && initialise(c);
    for (k = 0; j->ok && k < steps(); k++) {
        j->ok = step(c, k, j->scale, NULL, o) == fmi2OK;
        for (i = 0; i < sizeof o; i++)
            j->digest = (j->digest ^ p[i]) * 1099511628211ull;
    }
    memcpy(j->last, o, sizeof o);
    if (c) {
        j->ok = j->ok && F.terminate(c) == fmi2OK;
        F.free_instance(c);
    }
    return NULL;
}

static int mode_threads(void)
{
    job_t jobs[2 * NTHREADS];
    pthread_t th[NTHREADS];
    int i;
    for (i = 0; i < 2 * NTHREADS; i++)
        jobs[i].scale = i % 2 ? 1.000001 : 1.0;
    for (i = 0; i < NTHREADS; i++)     /* four instances at once, on four threads */
        CHECK(pthread_create(&th[i], NULL, run_job, &jobs[i]) == 0, "pthread_create");
    for (i = 0; i < NTHREADS; i++)
        pthread_join(th[i], NULL);
    for (i = NTHREADS; i < 2 * NTHREADS; i++)   /* then the same four, one after the other */
        run_job(&jobs[i]);
    for (i = 0; i < NTHREADS; i++) {
        CHECK(jobs[i].ok && jobs[NTHREADS + i].ok, "job %d failed", i);
        CHECK(jobs[i].digest == jobs[NTHREADS + i].digest
              && same(jobs[i].last, jobs[NTHREADS + i].last, NOUT),
              "thread %d differs from its twin", i);
    }
    CHECK(jobs[0].digest != jobs[1].digest, "the scaled inputs changed nothing");
    printf("bare_host: threads: %d instances, %ld steps each, bit-identical to the "
           "sequential runs: %s\n", NTHREADS, steps(), failures ? "no" : "yes");
    return 0;
}

/* ---------------------------------------------------------------- exercise */

#if SENSOR
/* GGSensor's: a rollback to the middle by set and by serialize/deserialize into the
 * other instance must repeat the readings; NaN and non-unit inputs give NaN readings
 * (Warning) and a discarded step, good inputs then continue exactly; steps at the
 * wrong time or of the wrong size, calls out of order; an invalid parameter is refused
 * at exitInitializationMode, named. */
static int mode_exercise(void)
{
    env_t e1, e2;
    fmi2Component a = instantiate("a", &e1), b = instantiate("b", &e2);
    fmi2FMUstate s = NULL, t = NULL;
    fmi2Byte *blob;
    double oa[NOUT], ob[NOUT], again[NOUT], u[NIN];
    const long n = steps(), at = n / 2;
    size_t size = 0;
    long k;
    CHECK(a && b, "instantiation");
    if (!a || !b)
        return 1;
    CHECK(initialise(a) && initialise(b), "initialisation");
    for (k = 0; k < n; k++) {
        if (k == at)
            CHECK(F.get_state(a, &s) == fmi2OK, "getFMUstate");
        CHECK(step(a, k, 1.0, NULL, oa) == fmi2OK && step(b, k, 1.0, NULL, ob) == fmi2OK,
              "step %ld", k);
        CHECK(same(oa, ob, NOUT), "the two instances differ at step %ld", k);
        CHECK(isfinite(oa[0]) && fabs(oa[NOUT - 3]) > 9.0, "readings at step %ld", k);
    }
    CHECK(F.set_state(a, s) == fmi2OK, "setFMUstate");
    CHECK(F.state_size(a, s, &size) == fmi2OK, "size");
    blob = malloc(size);
    CHECK(blob && F.serialize(a, s, blob, size) == fmi2OK, "serialize");
    CHECK(F.deserialize(b, blob, size, &t) == fmi2OK && F.set_state(b, t) == fmi2OK,
          "deserialize into the other instance");
    for (k = at; k < at + 5; k++) {
        CHECK(step(a, k, 1.0, NULL, oa) == fmi2OK && step(b, k, 1.0, NULL, ob) == fmi2OK,
              "replay %ld", k);
        CHECK(same(oa, ob, NOUT), "the replays differ at step %ld", k);
    }
    e1.quiet = 1;
    motion(at + 5, H, u);
    u[4] = NAN;
    CHECK(step(a, at + 5, 1.0, u, oa) == fmi2Warning && isnan(oa[0]) && isnan(oa[NOUT - 1]),
          "NaN input: NaN readings and a Warning");
    CHECK(said(&e1, "v_y = nan"), "the message names the input: %s", e1.last);
    CHECK(F.do_step(a, (at + 5) * H, H, fmi2True) == fmi2Discard, "the step after it");
    motion(at + 5, H, u);
    u[9] = 2.0;
    CHECK(F.set_real(a, vr_in, NIN, u) == fmi2OK && F.get_real(a, vr_out, NOUT, oa) == fmi2Warning
          && said(&e1, "not unit"), "a quaternion that is not unit: %s", e1.last);
    CHECK(step(a, at + 5, 1.0, NULL, oa) == fmi2OK && step(b, at + 5, 1.0, NULL, ob) == fmi2OK
          && same(oa, ob, NOUT), "good inputs continue exactly");
    CHECK(F.do_step(a, 0.5 * H, H, fmi2True) == fmi2Discard && said(&e1, "the sensor is at"),
          "a step at the wrong time");
    CHECK(F.do_step(a, (at + 6) * H, 2 * H, fmi2True) == fmi2Discard && said(&e1, "dt ="),
          "a step of the wrong size");
    CHECK(F.enter_init(a) == fmi2Error && said(&e1, "not allowed"), "enterInitializationMode");
    CHECK(F.exit_init(a) == fmi2Error, "exitInitializationMode twice");
    {
        const fmi2ValueReference vr_L = VR_L, vr_seed = VR_SEED;
        const double L = 0.25;
        const fmi2Integer seed = 3;
        CHECK(F.set_real(a, &vr_L, 1, &L) == fmi2Error, "a parameter after initialisation");
        CHECK(F.set_integer(a, &vr_seed, 1, &seed) == fmi2Error,
              "the random seed after initialisation");
        CHECK(F.set_real(a, &vr_out[0], 1, &L) == fmi2Error, "an output");
    }
    CHECK(step(a, at + 6, 1.0, NULL, oa) == fmi2OK && step(b, at + 6, 1.0, NULL, ob) == fmi2OK
          && same(oa, ob, NOUT), "the instance is unharmed");
    CHECK(F.set_state(a, s) == fmi2OK && step(a, at, 1.0, NULL, again) == fmi2OK,
          "rollback again");
    free(blob);
    F.free_state(a, &s);
    F.free_state(b, &t);
    finish(a);
    finish(b);
    a = instantiate("bad", &e1);
    e1.quiet = 1;
    {
        const fmi2ValueReference vr_L = VR_L;
        const double zero = 0.0;
        CHECK(enter(a) && F.set_real(a, &vr_L, 1, &zero) == fmi2OK
              && F.exit_init(a) == fmi2Error && said(&e1, "parameter L = 0"),
              "L = 0: %s", e1.last);
    }
    CHECK(F.do_step(a, 0.0, H, fmi2True) == fmi2Error, "a step after a refused initialisation");
    finish(a);
    printf("bare_host: exercise: %ld steps, two instances bit for bit: %d failure(s)\n", n,
           failures);
    return 0;
}
#else
/* The navigators': every outcome checked against an instance that just runs. */
static int mode_exercise(void)
{
    const long n = steps() < 300 ? steps() : 300;
    env_t eref, et, eo;
    fmi2Component ref = instantiate("reference", &eref), t = instantiate("test", &et),
                  other = instantiate("other", &eo);
    double *want = malloc((size_t)n * NOUT * sizeof *want), o[NOUT], before[NOUT], nan_in[NIN];
    const fmi2ValueReference vr_L = VR_L, bad_vr = NSCALARS + 7;
    fmi2Real bad_L = -1.0, good_L = 0.1;
    fmi2FMUstate s = NULL, s2 = NULL;
    fmi2Byte *blob;
    fmi2Boolean b[NBOOL + 1];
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
        CHECK(step(ref, k, 1.0, NULL, want + k * NOUT) == fmi2OK, "reference: step %ld", k);

    /* Calls out of order and bad references: errors, never a crash. */
    CHECK(F.do_step(t, 0.0, H, fmi2True) == fmi2Error, "doStep before initialisation");
    CHECK(said(&et, "not allowed"), "no message: %s", et.last);
    CHECK(F.get_real(t, &bad_vr, 1, o) == fmi2Error, "getReal of an unknown reference");
    CHECK(F.exit_init(t) == fmi2Error, "exitInitializationMode before entering it");
    CHECK(F.get_real(NULL, vr_out, NOUT, o) == fmi2Error, "a NULL instance");

    /* An invalid parameter: exitInitializationMode says Error, with a message. */
    CHECK(F.setup(t, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK, "setup");
    CHECK(F.set_real(t, &vr_L, 1, &bad_L) == fmi2OK, "set L");
    CHECK(F.enter_init(t) == fmi2OK, "enter");
    CHECK(F.exit_init(t) == fmi2Error, "an invalid L must make exitInitializationMode fail");
    CHECK(said(&et, "baseline L must be positive"), "no message: %s", et.last);
    CHECK(F.do_step(t, 0.0, H, fmi2True) == fmi2Error, "doStep after a failed initialisation");
    CHECK(F.reset(t) == fmi2OK, "reset after the failure");
    CHECK(F.set_real(t, &vr_L, 1, &good_L) == fmi2OK, "set L again");
    CHECK(initialise(t), "initialisation after the reset");
    CHECK(F.set_real(t, &vr_L, 1, &good_L) == fmi2Error, "a parameter set after initialisation");

    for (k = 0; k < n; k++) {
        if (k == 20) {             /* a NaN input: Discard, the state unchanged */
            CHECK(F.get_real(t, vr_out, NOUT, before) == fmi2OK, "get before the NaN");
            inputs(k, 1.0, nan_in, b);
            nan_in[7] = NAN;
            CHECK(F.set_real(t, vr_in, NIN, nan_in) == fmi2OK, "set the NaN");
            CHECK(F.do_step(t, time_of(k), H, fmi2True) == fmi2Discard,
                  "a NaN must be discarded");
            CHECK(said(&et, "a3_y=nan") && said(&et, "t=0.2 s"),
                  "the message must name the input and the time: %s", et.last);
            CHECK(F.get_real(t, vr_out, NOUT, o) == fmi2OK && same(o, before, NOUT),
                  "the outputs changed after a discarded step");
        }
        if (k == 100) {            /* rollback by get/set */
            CHECK(F.get_state(t, &s) == fmi2OK, "getFMUstate");
            for (i = 0; i < 30; i++)
                step(t, k + i, 1.000001, NULL, o);
            CHECK(F.set_state(t, s) == fmi2OK, "setFMUstate");
        }
        if (k == 150) {            /* rollback by serialize/deserialize, into another instance */
            CHECK(F.get_state(t, &s) == fmi2OK, "getFMUstate over a state");
            CHECK(F.state_size(t, s, &size) == fmi2OK && size > 0, "serialized size");
            blob = malloc(size);
            CHECK(blob && F.serialize(t, s, blob, size) == fmi2OK, "serialize");
            CHECK(F.deserialize(t, blob, size - 1, &s2) == fmi2Error, "a truncated blob");
            CHECK(said(&et, "refused"), "no message: %s", et.last);
            blob[size / 2] ^= 0x55;
            CHECK(F.deserialize(other, blob, size, &s2) == fmi2Error || s2 != NULL,
                  "a flipped byte: refused or a valid state");
            blob[size / 2] ^= 0x55;
            if (s2)
                F.free_state(other, &s2);
            CHECK(F.deserialize(other, blob, size, &s2) == fmi2OK, "deserialize");
            CHECK(F.set_state(other, s2) == fmi2OK, "setFMUstate into another instance");
            for (i = 0; i < 40; i++)
                step(t, k + i, 1.000001, NULL, o);           /* spoil the original */
            CHECK(F.deserialize(t, blob, size, &s2) == fmi2Error,
                  "a state of another instance overwritten");
            CHECK(said(&et, "belongs to another instance"), "no message: %s", et.last);
            CHECK(F.free_state(other, &s2) == fmi2OK && s2 == NULL, "freeFMUstate");
            CHECK(F.deserialize(t, blob, size, &s) == fmi2OK, "deserialize over a state");
            CHECK(F.set_state(t, s) == fmi2OK, "setFMUstate of the deserialized state");
            free(blob);
        }
        CHECK(step(t, k, 1.0, NULL, o) == fmi2OK, "test: step %ld", k);
        CHECK(same(o, want + k * NOUT, NOUT), "test differs from the reference after step %ld",
              k);
        if (k >= 150) {
            CHECK(step(other, k, 1.0, NULL, o) == fmi2OK, "other: step %ld", k);
            CHECK(same(o, want + k * NOUT, NOUT), "the restored instance differs after step "
                  "%ld", k);
        }
    }
    CHECK(F.reset(t) == fmi2OK && initialise(t), "reset and initialise again");
    for (k = 0; k < 20; k++) {     /* after a reset: the same run again */
        CHECK(step(t, k, 1.0, NULL, o) == fmi2OK, "after the reset: step %ld", k);
        CHECK(same(o, want + k * NOUT, NOUT), "after the reset, step %ld", k);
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
#endif

/* ------------------------------------------------------------------- blobs */

/* An instance after 8 steps (quiet: the calls that follow expect errors). */
static fmi2Component stepped(const char *name, env_t *env)
{
    fmi2Component c = instantiate(name, env);
    double o[NOUT];
    long k;
    CHECK(c != NULL, "instantiation");
    if (!c)
        return NULL;
    env->quiet = 1;
    CHECK(initialise(c), "initialisation");
    for (k = 0; k < 8 && k < steps(); k++)
        step(c, k, 1.0, NULL, o);
    return c;
}

static int mode_blobs(const char *path)
{
    env_t env;
    fmi2Component c = stepped("blobs", &env);
    FILE *f = fopen(path, "rb");
    double before[NOUT], o[NOUT];
    unsigned int len;
    long accepted = 0, refused = 0;
    fmi2FMUstate start = NULL;
    CHECK(c && f, "instantiation or %s failed", path);
    if (!c || !f)
        return 1;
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
        CHECK(F.get_real(c, vr_out, NOUT, before) == fmi2OK, "getReal");
        status = F.deserialize(c, blob, len, &s);
        if (status == fmi2OK) {
            fmi2Real t = 0.0;
            accepted++;
            CHECK(F.set_state(c, s) == fmi2OK, "an accepted state must set");
            F.real_status(c, fmi2LastSuccessfulTime, &t);      /* Error before initialised */
            status = F.do_step(c, t, H, fmi2True);
            CHECK(status == fmi2OK || status == fmi2Discard || status == fmi2Error,
                  "doStep status %d", (int)status);
            CHECK(F.free_state(c, &s) == fmi2OK, "freeFMUstate");
        } else {
            refused++;
            CHECK(status == fmi2Error && s == NULL, "a refused blob: status %d", (int)status);
            CHECK(F.get_real(c, vr_out, NOUT, o) == fmi2OK && same(o, before, NOUT),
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

static int mode_hostile(void)
{
    env_t env;
    fmi2Component c = stepped("hostile", &env);
    const fmi2ValueReference vr_L = VR_L;
    fmi2FMUstate s = NULL, s2 = NULL, kept[3] = {NULL, NULL, NULL};
    fmi2Byte *blob, small[16];
    fmi2Real v = 0.0;
    size_t size = 0, bad_size;
    double o[NOUT];
    if (!c)
        return 1;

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
    CHECK(said(&env, "the state needs"), "no message: %s", env.last);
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
    CHECK(said(&env, "NULL"), "no message: %s", env.last);
    CHECK(F.get_real(NULL, &vr_L, 1, &v) == fmi2Error, "getReal(NULL, ...)");
    CHECK(F.get_real(c, NULL, 1, &v) == fmi2Error, "getReal(c, NULL, 1, v)");
    CHECK(F.get_real(c, &vr_L, 1, NULL) == fmi2Error, "getReal(c, vr, 1, NULL)");
    CHECK(F.set_real(c, vr_in, NIN, NULL) == fmi2Error, "setReal(c, vr, n, NULL)");
    CHECK(F.set_real(c, NULL, 1, &v) == fmi2Error, "setReal(c, NULL, 1, v)");
#if SENSOR
    {
        const fmi2ValueReference vr_earth = VR_EARTH;
        fmi2String earth = NULL;
        CHECK(F.get_integer(c, NULL, 1, NULL) == fmi2Error, "getInteger(c, NULL, 1, NULL)");
        CHECK(F.get_string(c, &vr_earth, 1, NULL) == fmi2Error, "getString(c, vr, 1, NULL)");
        CHECK(F.get_string(c, &vr_earth, 1, &earth) == fmi2OK && earth
              && strcmp(earth, "ZonalEarth") == 0, "getString(earth)");
        CHECK(F.set_string(NULL, &vr_earth, 1, &earth) == fmi2Error, "setString(NULL, ...)");
    }
#endif
    CHECK(F.get_state(NULL, &s2) == fmi2Error && s2 == NULL, "GetFMUstate(NULL, &s)");
    CHECK(F.set_state(NULL, s) == fmi2Error, "SetFMUstate(NULL, s)");
    CHECK(F.free_state(NULL, &s) == fmi2Error && s != NULL, "FreeFMUstate(NULL, &s)");
    CHECK(F.state_size(NULL, s, &size) == fmi2Error, "SerializedFMUstateSize(NULL, ...)");
    CHECK(F.deserialize(NULL, blob, size, &s2) == fmi2Error, "DeSerializeFMUstate(NULL, ...)");
    CHECK(F.do_step(NULL, 0.0, H, fmi2True) == fmi2Error, "doStep(NULL, ...)");
    /* ... and the instance still works. */
    CHECK(F.set_state(c, s) == fmi2OK, "setFMUstate after the hostile calls");
    CHECK(step(c, 8, 1.0, NULL, o) == fmi2OK, "a step after the hostile calls");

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

static int mode_fuzz(long n)
{
    env_t env;
    fmi2Component c = stepped("fuzz", &env);
    fmi2FMUstate s = NULL, got = NULL;
    fmi2Byte *good, *blob;
    size_t size = 0, len, at, i;
    double before[NOUT], o[NOUT];
    long k, accepted = 0, no_op = 0;
    if (!c)
        return 1;
    CHECK(F.get_real(c, vr_out, NOUT, before) == fmi2OK, "outputs");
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
            no_op++;                       /* a no-op mutation: not counted */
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
    printf("bare_host: fuzz: %ld mutations, %ld accepted\n", n - no_op, accepted);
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

/* A parameter value that keeps the model buildable (most of the time). */
static double good_value(fmi2ValueReference vr)
{
#ifdef VR_DT
    if (vr == VR_DT)
        return H;
#endif
    return vr == VR_L ? 0.2 : 1e-6;
}

static int mode_sequences(long n)
{
    static const fmi2Status VALID[] = {fmi2OK, fmi2Warning, fmi2Discard, fmi2Error};
    long seq, call, bad = 0, taken = 0, restored = 0;
    for (seq = 0; seq < n; seq++) {
        env_t env;
        fmi2Component c = instantiate("seq", &env);
        fmi2FMUstate s[2] = {NULL, NULL};
        fmi2Byte *blob = NULL;
        size_t size = 0;
        double u[NIN], o[NOUT], t = 0.0;
        fmi2Boolean b[NBOOL + 1];
        long k = 0;
        if (!c)
            return 1;
        env.quiet = 1;
        if (next_random() & 3)                /* most sequences start initialised */
            CHECK(initialise(c), "initialisation");
        for (call = 0; call < 60; call++) {
            unsigned long long x = next_random();
            fmi2Status st = fmi2OK;
            fmi2ValueReference vr = (fmi2ValueReference)((x >> 16) % (NSCALARS + 4));
            double v = hostile_value(x >> 20);
            int i;
            switch (x % 16) {
            case 0: st = F.setup(c, fmi2False, 0.0, (x >> 8) & 1 ? 0.0 : v, fmi2False, 0.0); break;
            case 1: st = F.enter_init(c); break;
            case 2: st = F.exit_init(c); break;
            case 3:                           /* a parameter: hostile one time in four */
                if ((x >> 8) & 3)
                    v = good_value(vr);
                st = F.set_real(c, &vr, 1, &v);
                break;
            case 4:
                inputs(k < steps() ? k : steps() - 1, 1.0, u, b);
                if ((x >> 8) & 1)
                    u[(x >> 9) % NIN] = v;
                st = F.set_real(c, vr_in, NIN, u);
                break;
            case 5: st = F.get_real(c, vr_out, NOUT, o); break;
            case 6: st = F.do_step(c, t, (x >> 8) & 3 ? H : v, fmi2True);
                if (st == fmi2OK) {
                    t += H;
                    k++;
                    taken++;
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
                if (st == fmi2OK && (blob = malloc(size)) != NULL) {
                    st = F.serialize(c, s[(x >> 8) & 1], blob, size);
                    if (st == fmi2OK && (x >> 9) & 1)
                        blob[(x >> 10) % size] ^= (fmi2Byte)(1 + (x >> 30) % 255);
                    if (st == fmi2OK)
                        st = F.deserialize(c, blob, size, &s[(x >> 40) & 1]);
                    free(blob);
                }
                break;
            case 12: st = F.reset(c); t = 0.0; k = 0; break;
            case 13: st = F.terminate(c); break;
            case 14: {                        /* the model's other variables */
#if SENSOR
                const fmi2ValueReference vs = VR_SEED, ve = VR_EARTH;
                const fmi2Integer seed = (fmi2Integer)(x >> 33) - (1 << 29);
                const char *earth = (x >> 8) & 1 ? "PointMass" : "Moon";
                st = (x >> 9) & 1 ? F.set_integer(c, &vs, 1, &seed)
                                  : F.set_string(c, &ve, 1, &earth);
#elif NBOOL
                const fmi2ValueReference vb = (fmi2ValueReference)(FIRST_BOOLEAN + (x >> 9) % NBOOL);
                const fmi2Boolean flag = (fmi2Boolean)((x >> 8) & 1);
                st = F.set_boolean(c, &vb, 1, &flag);
#else
                st = F.set_real(c, vr_in, NIN, NULL);
#endif
                break;
            }
            default:
                for (i = 0; i < NIN; i++)
                    u[i] = hostile_value(next_random());
                st = F.set_real(c, vr_in, NIN, u);
                break;
            }
            for (i = 0; i < 4 && st != VALID[i]; i++)
                ;
            if (i == 4) {
                bad++;
                CHECK(0, "sequence %ld call %ld (kind %llu): status %d", seq, call, x % 16,
                      (int)st);
            }
        }
        F.free_instance(c);                   /* with whatever states it still holds */
    }
    printf("bare_host: sequences: %ld of 60 calls, %ld steps taken, %ld states set, "
           "%ld bad statuses\n", n, taken, restored, bad);
    return 0;
}

/* -------------------------------------------------------------------- main */

static int load(const char *fmu, host_lib *lib)
{
    static char md[1 << 18];
    char path[4200];
    const char *p;
    size_t len;
    FILE *f;
    int i;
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
    *(void **)(&F.field) = host_sym(*lib, name);                           \
    if (!F.field) {                                                        \
        fprintf(stderr, "bare_host: the FMU has no %s\n", name);           \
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
    FIND(real_status, "fmi2GetRealStatus")
    for (i = 0; i < NIN; i++)
        vr_in[i] = (fmi2ValueReference)(FIRST_INPUT + i);
    for (i = 0; i < NOUT; i++)
        vr_out[i] = (fmi2ValueReference)(FIRST_OUTPUT + i);
#if NBOOL
    for (i = 0; i < NBOOL; i++)
        vr_bool[i] = (fmi2ValueReference)(FIRST_BOOLEAN + i);
#endif
    return 1;
}

int main(int argc, char **argv)
{
    static const char *const MODES[] = {"run", "threads", "exercise", "blobs", "hostile",
                                        "fuzz", "sequences"};
    host_lib lib = NULL;
    const char *mode = argc > 3 ? argv[3] : "";
    const char *arg = argc > 4 ? argv[4] : NULL;
    size_t m;
    for (m = 0; m < sizeof MODES / sizeof MODES[0] && strcmp(mode, MODES[m]); m++)
        ;
    if (argc < 4 || m == sizeof MODES / sizeof MODES[0]
        || (!arg && (!strcmp(mode, "blobs") || !strcmp(mode, "fuzz")
                     || !strcmp(mode, "sequences")))
        || (SENSOR != !strcmp(argv[2], "-"))) {
        fprintf(stderr, "usage: %s FMU_DIR READINGS.csv|- "
                "run|threads|exercise|blobs|hostile|fuzz|sequences [ARG]\n"
                "(INPUTS \"-\" for %s, a READINGS.csv for the navigators)\n", argv[0],
                SENSOR ? MODEL : "the sensor");
        return 2;
    }
    R.synthetic = SENSOR;
    if (R.synthetic)               /* ARG: the steps of run, threads and exercise */
        R.n = arg && (!strcmp(mode, "run") || !strcmp(mode, "threads")
                      || !strcmp(mode, "exercise")) ? strtol(arg, NULL, 10) : 500;
    if (!load(argv[1], &lib) || (!R.synthetic && !read_readings(argv[2]))) {
        if (lib)
            host_close(lib);
        free(R.t);
        free(R.a);
        return 2;
    }
    if (!R.synthetic)
        CHECK(fabs(R.t[1] - R.t[0] - H) < 1e-12, "the readings are not at %g s", H);
    if (!strcmp(mode, "run"))
        mode_run(R.synthetic ? NULL : arg);
    else if (!strcmp(mode, "threads"))
        mode_threads();
    else if (!strcmp(mode, "blobs"))
        mode_blobs(arg);
    else if (!strcmp(mode, "hostile"))
        mode_hostile();
    else if (!strcmp(mode, "fuzz"))
        mode_fuzz(strtol(arg, NULL, 10));
    else if (!strcmp(mode, "sequences"))
        mode_sequences(strtol(arg, NULL, 10));
    else
        mode_exercise();
    free(R.t);
    free(R.a);
    CHECK(host_close(lib) == 0, "closing the library: %s", host_error());
    printf("bare_host: %s\n", failures ? "FAILED" : "ok");
    return failures ? 1 : 0;
}
