/* tests/bare_host.c's model: the native GGSensor, with every noise term on, a
 * misaligned and offset accelerometer and seed 7, driven by a synthetic tumbling
 * motion 1 km above the equator (INPUTS "-"). Feedthrough: the readings of sample k
 * are read before the step from it. Its Integer seed and String earth follow the Reals. */
#include "ggsensor_variables.h"

#define MODEL GGSENSOR_MODEL_IDENTIFIER
#define NIN GGSENSOR_NINPUTS
#define NOUT GGSENSOR_NOUTPUTS
#define FIRST_INPUT GGSENSOR_FIRST_INPUT
#define FIRST_OUTPUT GGSENSOR_FIRST_OUTPUT
#define NSCALARS GGSENSOR_NSCALARS
#define VR_L GGSENSOR_VR_L
#define VR_DT GGSENSOR_VR_dt
#define VR_SEED GGSENSOR_NSCALARS
#define VR_EARTH (GGSENSOR_NSCALARS + 1)
#define SENSOR 1

/* The parameters set between enter- and exitInitializationMode (FMI 2.0 value
 * references), and the seed. */
#define PARAMETER_VR {GGSENSOR_VR_L, GGSENSOR_VR_noise_psd, GGSENSOR_VR_bias_instability, \
    GGSENSOR_VR_random_walk, GGSENSOR_VR_resolution, GGSENSOR_VR_misalignment2_y_z,      \
    GGSENSOR_VR_position3_z_x, GGSENSOR_VR_spec_bias}
#define PARAMETER_VALUE {0.1, 1e-6, 1e-7, 1e-8, 1e-12, 1e-4, 2e-5, 1e-6}
#define SEED 7

/* FMI 3.0: the input variables r, v, acc, q, w, dw; the outputs a, g. */
#define VR3_L GGSENSOR3_VR_L
#define FIRST_INPUT3 GGSENSOR3_VR_r
#define FIRST_OUTPUT3 GGSENSOR3_VR_a
#define END_OUTPUT3 GGSENSOR3_NVARIABLES

/* The synthetic motion at sample k (time k H): O 1 km above the equator, tumbling. */
static void motion(long k, double h, double u[NIN])
{
    double t = k * h, a = 0.3 * t, n;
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
