/* A bare FMI 3.0 host for every native FMU: loads the binary, the fmi3 calls, nothing
 * else. The model is GGNavigator's unless another descriptor is named, as for
 * tests/bare_host.c: -DBARE_HOST_MODEL='"bare_host_ggaided.h"' or
 * '"bare_host_ggsensor.h"'.
 *
 *   cc -std=c99 -O2 -I FMU/sources tests/bare_host3.c -o bare_host3 -ldl
 *   ./bare_host3 FMU READINGS N OUT
 *   ./bare_host3 FMU hostile
 *
 * FMU is an extracted native/fmi3/<model>.fmu (its sources/ give the FMI types and the
 * value references; GGNAV_BINARY, the library in binaries/).
 *
 * run (READINGS N OUT): one co-simulation run. READINGS: N x NIN float64 in host
 * order, every Real input (GGNavigator: the 18 readings) of each step of H s from
 * t = 0; OUT receives (N + 1) x NOUT float64, the outputs at t = 0, H, ..., N H, in
 * the order of the FMI 2.0 scalars. The parameters keep their start values.
 * tests/test_platforms.py builds it for each platform and runs it there (natively,
 * under wine, under qemu) on that platform's binary, to compare the outputs bit for
 * bit.
 *
 * hostile: issue 22's crash sequences 1-3 through the fmi3 calls (run it under ASan,
 * UBSan and LeakSanitizer): a state freed twice, serialize buffers of the wrong size,
 * NULL pointers in every state function and in get/set, then states left unfreed for
 * fmi3FreeInstance; first a short run through the arrays (GGSensor on its synthetic
 * motion; the navigators on their start inputs, got and set back).
 *
 * Exit status 0 when every call returned what it must, 1 otherwise, 2 on a usage error.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_dl.h"
#include "fmi3Functions.h"

#ifdef BARE_HOST_MODEL
#include BARE_HOST_MODEL
#else
#include "bare_host_ggnav.h"
#endif

#ifndef GGNAV_BINARY
#define GGNAV_BINARY "x86_64-linux/" MODEL ".so"
#endif
#ifndef SENSOR
#define SENSOR 0
#endif
#define H 0.01
#define NIN3 (FIRST_OUTPUT3 - FIRST_INPUT3)     /* input variables */
#define NOUT3 (END_OUTPUT3 - FIRST_OUTPUT3)     /* output variables */

static struct {
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3EnterInitializationModeTYPE *enter_init;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3SetFloat64TYPE *set;
    fmi3GetFloat64TYPE *get;
    fmi3DoStepTYPE *do_step;
    fmi3TerminateTYPE *terminate;
    fmi3FreeInstanceTYPE *free_instance;
    fmi3GetFMUStateTYPE *get_state;
    fmi3SetFMUStateTYPE *set_state;
    fmi3FreeFMUStateTYPE *free_state;
    fmi3SerializedFMUStateSizeTYPE *state_size;
    fmi3SerializeFMUStateTYPE *serialize;
    fmi3DeserializeFMUStateTYPE *deserialize;
} F;

static fmi3ValueReference in_vr[NIN3], out_vr[NOUT3];
static int quiet = 0;                   /* expected errors: do not print them */

static int failures = 0;
#define CHECK(cond, what)                                                           \
    do {                                                                            \
        if (!(cond)) {                                                              \
            fprintf(stderr, "bare_host3: FAILED line %d: %s\n", __LINE__, what);     \
            failures++;                                                             \
        }                                                                           \
    } while (0)

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    (void)env;
    if (!quiet)
        fprintf(stderr, "bare_host3: [%d] %s: %s\n", (int)status, category, message);
}

static int fail(const char *what, const char *detail)
{
    fprintf(stderr, "bare_host3: %s%s\n", what, detail);
    return 1;
}

/* ---------------------------------------------------------------------- run */

static int mode_run(fmi3Instance c, const char *readings, long n, const char *out_path)
{
    fmi3Boolean event, terminate_now, early;
    fmi3Float64 last;
    double *a = malloc(sizeof *a * NIN * (size_t)n), *out = malloc(sizeof *out * NOUT * (size_t)(n + 1));
    FILE *f;
    long i;
    int ok;
    if (!a || !out || !(f = fopen(readings, "rb")))
        return fail("cannot read ", readings);
    if (fread(a, sizeof *a * NIN, (size_t)n, f) != (size_t)n)
        return fail("short readings file ", readings);
    fclose(f);
    ok = F.enter_init(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) == fmi3OK
         && F.exit_init(c) == fmi3OK && F.get(c, out_vr, NOUT3, out, NOUT) == fmi3OK;
    for (i = 0; ok && i < n; i++)
        ok = F.set(c, in_vr, NIN3, a + NIN * i, NIN) == fmi3OK
             && F.do_step(c, (double)i * H, H, fmi3True, &event, &terminate_now, &early,
                          &last) == fmi3OK
             && F.get(c, out_vr, NOUT3, out + NOUT * (i + 1), NOUT) == fmi3OK;
    if (!ok)
        fprintf(stderr, "bare_host3: a call failed at step %ld\n", i);
    if (!(f = fopen(out_path, "wb"))
        || fwrite(out, sizeof *out * NOUT, (size_t)(n + 1), f) != (size_t)(n + 1))
        return fail("cannot write ", out_path);
    fclose(f);
    free(a);
    free(out);
    printf("bare_host3: %ld steps: %s\n", n, ok ? "ok" : "FAILED");
    failures += !ok;
    return 0;
}

/* ------------------------------------------------------------------ hostile */

static int mode_hostile(fmi3Instance c)
{
    fmi3Boolean event, stop, early;
    fmi3Float64 last, u[NIN], out[NOUT], v = 0.0;
    fmi3FMUState s = NULL, s2 = NULL, kept[3] = {NULL, NULL, NULL};
    fmi3Byte *blob, small[16];
    const fmi3ValueReference vr_L = VR3_L;
    size_t size = 0;
    long k;
    quiet = 1;
    CHECK(F.enter_init(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) == fmi3OK
          && F.exit_init(c) == fmi3OK, "initialisation");
    for (k = 0; k < 10; k++) {        /* the sensor: feedthrough, the outputs of sample k */
#if SENSOR
        motion(k, H, u);
#else
        CHECK(F.get(c, in_vr, NIN3, u, NIN) == fmi3OK, "get the input arrays");
#endif
        CHECK(F.set(c, in_vr, NIN3, u, NIN) == fmi3OK, "set the input arrays");
        CHECK(F.get(c, out_vr, NOUT3, out, NOUT) == fmi3OK && isfinite(out[0]),
              "get the output arrays");
        CHECK(F.do_step(c, k * H, H, fmi3True, &event, &stop, &early, &last) == fmi3OK,
              "doStep");
    }
    CHECK(F.get(c, out_vr, NOUT3, out, NOUT - 1) == fmi3Error, "a wrong number of values");
    /* 1. Free twice. */
    CHECK(F.get_state(c, &s) == fmi3OK && s != NULL, "getFMUState");
    CHECK(F.free_state(c, &s) == fmi3OK && s == NULL, "freeFMUState must set it to NULL");
    CHECK(F.free_state(c, &s) == fmi3OK && s == NULL, "a second freeFMUState");
    /* 2. Serialize buffers of the wrong size. */
    CHECK(F.get_state(c, &s) == fmi3OK && F.state_size(c, s, &size) == fmi3OK && size > 16,
          "size");
    blob = calloc(size + 4096, 1);
    if (!blob)
        return 1;
    memset(small, 0x5a, sizeof small);
    CHECK(F.serialize(c, s, blob, size + 4096) == fmi3Error, "a buffer 4096 bytes too large");
    CHECK(F.serialize(c, s, small, (size_t)256 << 20) == fmi3Error, "a size of 256 MiB");
    CHECK(F.serialize(c, s, small, sizeof small) == fmi3Error, "a size of 16");
    CHECK(small[0] == 0x5a && small[15] == 0x5a, "a refused serialize wrote bytes");
    CHECK(F.serialize(c, s, blob, size) == fmi3OK, "serialize at the right size");
    /* 3. NULL pointers. */
    CHECK(F.get_state(c, NULL) == fmi3Error, "GetFMUState(c, NULL)");
    CHECK(F.free_state(c, NULL) == fmi3Error, "FreeFMUState(c, NULL)");
    CHECK(F.state_size(c, s, NULL) == fmi3Error, "SerializedFMUStateSize(c, s, NULL)");
    CHECK(F.state_size(c, NULL, &size) == fmi3Error, "SerializedFMUStateSize(c, NULL, &n)");
    CHECK(F.serialize(c, NULL, blob, size) == fmi3Error, "SerializeFMUState(c, NULL, ...)");
    CHECK(F.serialize(c, s, NULL, size) == fmi3Error, "SerializeFMUState(c, s, NULL, n)");
    CHECK(F.deserialize(c, blob, size, NULL) == fmi3Error, "DeserializeFMUState(..., NULL)");
    CHECK(F.deserialize(c, NULL, size, &s2) == fmi3Error && s2 == NULL,
          "DeserializeFMUState(c, NULL, n, &s)");
    CHECK(F.set_state(c, NULL) == fmi3Error, "SetFMUState(c, NULL)");
    CHECK(F.get(NULL, &vr_L, 1, &v, 1) == fmi3Error, "getFloat64(NULL, ...)");
    CHECK(F.get(c, NULL, 1, &v, 1) == fmi3Error, "getFloat64(c, NULL, ...)");
    CHECK(F.get(c, &vr_L, 1, NULL, 1) == fmi3Error, "getFloat64(c, vr, 1, NULL, 1)");
    CHECK(F.set(c, in_vr, NIN3, NULL, NIN) == fmi3Error, "setFloat64(c, vr, n, NULL, n)");
    CHECK(F.get_state(NULL, &s2) == fmi3Error && s2 == NULL, "GetFMUState(NULL, &s)");
    CHECK(F.set_state(NULL, s) == fmi3Error, "SetFMUState(NULL, s)");
    CHECK(F.free_state(NULL, &s) == fmi3Error && s != NULL, "FreeFMUState(NULL, &s)");
    CHECK(F.do_step(NULL, 0.0, H, fmi3True, &event, &stop, &early, &last) == fmi3Error,
          "doStep(NULL, ...)");
    /* ... the instance still works, and states left unfreed are freed with it. */
    CHECK(F.set_state(c, s) == fmi3OK
          && F.do_step(c, 10 * H, H, fmi3True, NULL, NULL, NULL, NULL) == fmi3OK,
          "a step after the hostile calls");
    CHECK(F.get_state(c, &kept[0]) == fmi3OK && F.get_state(c, &kept[1]) == fmi3OK,
          "getFMUState");
    CHECK(F.deserialize(c, blob, size, &kept[2]) == fmi3OK, "deserialize");
    free(blob);
    printf("bare_host3: hostile calls done\n");
    return 0;
}

/* --------------------------------------------------------------------- main */

int main(int argc, char **argv)
{
    static char md[1 << 18];
    char path[4200], token[128], *p;
    fmi3Instance c;
    host_lib lib;
    size_t len;
    FILE *f;
    int i, hostile = argc == 3 && !strcmp(argv[2], "hostile");
    if (argc != 5 && !hostile) {
        fprintf(stderr, "usage: %s FMU READINGS N OUT\n       %s FMU hostile\n", argv[0],
                argv[0]);
        return 2;
    }
    snprintf(path, sizeof path, "%s/modelDescription.xml", argv[1]);
    if (!(f = fopen(path, "rb")))
        return fail("cannot open ", path);
    len = fread(md, 1, sizeof md - 1, f);
    md[len] = '\0';
    fclose(f);
    if (!(p = strstr(md, "instantiationToken=\"")) || sscanf(p + 20, "%127[^\"]", token) != 1)
        return fail("no instantiationToken in ", path);

    snprintf(path, sizeof path, "%s/binaries/" GGNAV_BINARY, argv[1]);
    if (!(lib = host_open(path))) {
        fprintf(stderr, "bare_host3: cannot load %s: %s\n", path, host_error());
        return 1;
    }
#define FIND(field, name)                                         \
    if (!(*(void **)(&F.field) = host_sym(lib, name)))            \
        return fail("the FMU has no ", name);
    FIND(instantiate, "fmi3InstantiateCoSimulation")
    FIND(enter_init, "fmi3EnterInitializationMode")
    FIND(exit_init, "fmi3ExitInitializationMode")
    FIND(set, "fmi3SetFloat64")
    FIND(get, "fmi3GetFloat64")
    FIND(do_step, "fmi3DoStep")
    FIND(terminate, "fmi3Terminate")
    FIND(free_instance, "fmi3FreeInstance")
    FIND(get_state, "fmi3GetFMUState")
    FIND(set_state, "fmi3SetFMUState")
    FIND(free_state, "fmi3FreeFMUState")
    FIND(state_size, "fmi3SerializedFMUStateSize")
    FIND(serialize, "fmi3SerializeFMUState")
    FIND(deserialize, "fmi3DeserializeFMUState")
    for (i = 0; i < NIN3; i++)
        in_vr[i] = (fmi3ValueReference)(FIRST_INPUT3 + i);
    for (i = 0; i < NOUT3; i++)
        out_vr[i] = (fmi3ValueReference)(FIRST_OUTPUT3 + i);

    c = F.instantiate("bare_host3", token, NULL, fmi3False, fmi3False, fmi3False, fmi3False,
                      NULL, 0, NULL, logger, NULL);
    CHECK(c != NULL, "instantiation");
    if (!c)
        return 1;
    if (hostile)
        mode_hostile(c);
    else
        mode_run(c, argv[2], strtol(argv[3], NULL, 10), argv[4]);
    CHECK(F.terminate(c) == fmi3OK, "terminate");
    F.free_instance(c);
    CHECK(host_close(lib) == 0, "closing the library");
    printf("bare_host3: %s\n", failures ? "FAILED" : "ok");
    return failures ? 1 : 0;
}
