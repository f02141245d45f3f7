/* A bare FMI 3.0 host for the native GGSensor FMU: issue 22's crash sequences 1-3
 * through the fmi3 calls (tests/test_native_sensor.py runs it under ASan, UBSan and
 * LeakSanitizer): a state freed twice, serialize buffers of the wrong size, NULL
 * pointers in every state function and in get/set, then states left unfreed for
 * fmi3FreeInstance; and a short run through the arrays (r, v, acc, q, w, dw in; a, g
 * out).
 *
 *   cc -std=c99 -O2 -I FMU/sources -I tests tests/bare_host3_sensor.c -o bare_host3_sensor -ldl
 *   ./bare_host3_sensor FMU
 *
 * Exit status 0 when every check passed, 1 otherwise (each failure printed).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "ggsensor_variables.h"
#include "host_dl.h"

#define H 0.01

static int failures = 0;
#define CHECK(cond, what)                                                           \
    do {                                                                            \
        if (!(cond)) {                                                              \
            fprintf(stderr, "bare_host3_sensor: FAILED line %d: %s\n", __LINE__, what); \
            failures++;                                                             \
        }                                                                           \
    } while (0)

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    (void)env; (void)status; (void)category; (void)message;      /* expected errors */
}

int main(int argc, char **argv)
{
    static const fmi3ValueReference in_vr[] = {GGSENSOR3_VR_r, GGSENSOR3_VR_v, GGSENSOR3_VR_acc,
                                               GGSENSOR3_VR_q, GGSENSOR3_VR_w, GGSENSOR3_VR_dw};
    static const fmi3ValueReference out_vr[] = {GGSENSOR3_VR_a, GGSENSOR3_VR_g};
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
    char path[4200], md[1 << 18], token[128], *p;
    fmi3Boolean event, stop, early;
    fmi3Float64 last, u[19], out[21], v = 0.0;
    fmi3FMUState s = NULL, s2 = NULL, kept[3] = {NULL, NULL, NULL};
    fmi3Byte *blob, small[16];
    fmi3Instance c;
    const fmi3ValueReference vr_L = GGSENSOR3_VR_L;
    size_t len, size = 0;
    host_lib lib;
    long k;
    FILE *f;
    if (argc != 2) {
        fprintf(stderr, "usage: %s FMU\n", argv[0]);
        return 2;
    }
    snprintf(path, sizeof path, "%s/modelDescription.xml", argv[1]);
    if (!(f = fopen(path, "rb")))
        return 1;
    len = fread(md, 1, sizeof md - 1, f);
    md[len] = '\0';
    fclose(f);
    if (!(p = strstr(md, "instantiationToken=\"")) || sscanf(p + 20, "%127[^\"]", token) != 1)
        return 1;
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/GGSensor.so", argv[1]);
    if (!(lib = host_open(path))) {
        fprintf(stderr, "bare_host3_sensor: cannot load %s: %s\n", path, host_error());
        return 1;
    }
#define FIND(var, name)                                         \
    if (!(*(void **)(&var) = host_sym(lib, name)))              \
        return 1;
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

    c = instantiate("s3", token, NULL, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                    NULL, logger, NULL);
    CHECK(c != NULL, "instantiation");
    if (!c)
        return 1;
    CHECK(enter_init(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) == fmi3OK && exit_init(c) == fmi3OK,
          "initialisation");
    for (k = 0; k < 10; k++) {                 /* at rest on the equator, as the starts */
        memset(u, 0, sizeof u);
        u[0] = 6378137.0, u[9] = 1.0, u[15] = 7.292115e-5;
        CHECK(set(c, in_vr, 6, u, 19) == fmi3OK, "set the input arrays");
        CHECK(get(c, out_vr, 2, out, 21) == fmi3OK && isfinite(out[0]) && fabs(out[18]) > 9.7,
              "get the readings and gravity");
        CHECK(do_step(c, k * H, H, fmi3True, &event, &stop, &early, &last) == fmi3OK, "doStep");
    }
    CHECK(get(c, out_vr, 2, out, 20) == fmi3Error, "a wrong number of values");
    /* 1. Free twice. */
    CHECK(get_state(c, &s) == fmi3OK && s != NULL, "getFMUState");
    CHECK(free_state(c, &s) == fmi3OK && s == NULL, "freeFMUState must set it to NULL");
    CHECK(free_state(c, &s) == fmi3OK && s == NULL, "a second freeFMUState");
    /* 2. Serialize buffers of the wrong size. */
    CHECK(get_state(c, &s) == fmi3OK && state_size(c, s, &size) == fmi3OK && size > 16, "size");
    blob = calloc(size + 4096, 1);
    if (!blob)
        return 1;
    memset(small, 0x5a, sizeof small);
    CHECK(serialize(c, s, blob, size + 4096) == fmi3Error, "a buffer 4096 bytes too large");
    CHECK(serialize(c, s, small, (size_t)256 << 20) == fmi3Error, "a size of 256 MiB");
    CHECK(serialize(c, s, small, sizeof small) == fmi3Error, "a size of 16");
    CHECK(small[0] == 0x5a && small[15] == 0x5a, "a refused serialize wrote bytes");
    CHECK(serialize(c, s, blob, size) == fmi3OK, "serialize at the right size");
    /* 3. NULL pointers. */
    CHECK(get_state(c, NULL) == fmi3Error, "GetFMUState(c, NULL)");
    CHECK(free_state(c, NULL) == fmi3Error, "FreeFMUState(c, NULL)");
    CHECK(state_size(c, s, NULL) == fmi3Error, "SerializedFMUStateSize(c, s, NULL)");
    CHECK(state_size(c, NULL, &size) == fmi3Error, "SerializedFMUStateSize(c, NULL, &n)");
    CHECK(serialize(c, NULL, blob, size) == fmi3Error, "SerializeFMUState(c, NULL, ...)");
    CHECK(serialize(c, s, NULL, size) == fmi3Error, "SerializeFMUState(c, s, NULL, n)");
    CHECK(deserialize(c, blob, size, NULL) == fmi3Error, "DeserializeFMUState(..., NULL)");
    CHECK(deserialize(c, NULL, size, &s2) == fmi3Error && s2 == NULL,
          "DeserializeFMUState(c, NULL, n, &s)");
    CHECK(set_state(c, NULL) == fmi3Error, "SetFMUState(c, NULL)");
    CHECK(get(NULL, &vr_L, 1, &v, 1) == fmi3Error, "getFloat64(NULL, ...)");
    CHECK(get(c, NULL, 1, &v, 1) == fmi3Error, "getFloat64(c, NULL, ...)");
    CHECK(get(c, &vr_L, 1, NULL, 1) == fmi3Error, "getFloat64(c, vr, 1, NULL, 1)");
    CHECK(set(c, in_vr, 6, NULL, 19) == fmi3Error, "setFloat64(c, vr, 6, NULL, 19)");
    CHECK(get_state(NULL, &s2) == fmi3Error && s2 == NULL, "GetFMUState(NULL, &s)");
    CHECK(set_state(NULL, s) == fmi3Error, "SetFMUState(NULL, s)");
    CHECK(free_state(NULL, &s) == fmi3Error && s != NULL, "FreeFMUState(NULL, &s)");
    CHECK(do_step(NULL, 0.0, H, fmi3True, &event, &stop, &early, &last) == fmi3Error,
          "doStep(NULL, ...)");
    /* ... the instance still works, and states left unfreed are freed with it. */
    CHECK(set_state(c, s) == fmi3OK && do_step(c, 10 * H, H, fmi3True, NULL, NULL, NULL, NULL)
          == fmi3OK, "a step after the hostile calls");
    CHECK(get_state(c, &kept[0]) == fmi3OK && get_state(c, &kept[1]) == fmi3OK, "getFMUState");
    CHECK(deserialize(c, blob, size, &kept[2]) == fmi3OK, "deserialize");
    free(blob);
    CHECK(terminate(c) == fmi3OK, "terminate");
    free_instance(c);
    host_close(lib);
    if (failures)
        fprintf(stderr, "bare_host3_sensor: %d checks failed\n", failures);
    else
        printf("bare_host3_sensor: ok\n");
    return failures ? 1 : 0;
}
