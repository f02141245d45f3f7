/* Test driver of the native GGSensor's core (tests/test_native_sensor.py builds it for
 * every platform it can run here): a sensor with every instrument term on, driven by a
 * synthetic tumbling motion 1 km above the equator for N samples (across the noise's
 * first block at 4096 when N > 4096); writes the 18 readings and 3 gravity values of
 * every sample to OUT, float64 in host order, so that platforms can be compared bit
 * for bit.
 *
 *   native_sensor_run N OUT
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ggsensor_core.h"

int main(int argc, char **argv)
{
    static ggs_sensor s;                 /* ~50 kB: not on the stack */
    double par[GGS_NPARAMETERS], u[GGS_NKINEMATIC], r[GGS_NREADINGS], g[GGS_NGRAVITY];
    char why[512];
    long n, k;
    int i;
    FILE *out;
    if (argc != 3) {
        fprintf(stderr, "usage: %s N OUT\n", argv[0]);
        return 2;
    }
    n = strtol(argv[1], NULL, 10);
    for (i = 0; i < GGS_NPARAMETERS; i++)
        par[i] = ggs_parameter_default(i);
    par[GGS_NOISE_PSD] = 1e-6, par[GGS_BIAS_INSTABILITY] = 1e-7, par[GGS_RANDOM_WALK] = 1e-8;
    par[GGS_BASELINE_ERROR] = 1e-6;        /* no quantisation: it would hide last bits */
    for (i = 0; i < 5; i++)
        par[GGS_SPEC + i] = 1e-6;
    par[GGS_MISALIGNMENT + 7] = 1e-4, par[GGS_POSITION + 20] = 2e-5;
    par[GGS_ANOMALY + 0] = 0.01, par[GGS_ANOMALY + 1] = 0.5, par[GGS_ANOMALY + 2] = 5000.0;
    par[GGS_ANOMALY + 3] = 5e14;
    if (ggs_build(&s, par, GGS_ZONAL_EARTH, 7, GGS_INSTANT, why, sizeof why) != 0) {
        fprintf(stderr, "native_sensor_run: %s\n", why);
        return 1;
    }
    out = fopen(argv[2], "wb");
    if (!out)
        return 1;
    for (k = 0; k < n; k++) {
        double t = k * 0.01, a = 0.3 * t, q;
        memset(u, 0, sizeof u);
        u[0] = 6378137.0 + 1000.0 + 10.0 * sin(t);
        u[1] = 50.0 * t, u[3] = 10.0 * cos(t), u[4] = 50.0, u[6] = -10.0 * sin(t);
        u[9] = cos(a / 2), u[10] = 0.6 * sin(a / 2), u[11] = 0.8 * sin(a / 2);
        q = sqrt(u[9] * u[9] + u[10] * u[10] + u[11] * u[11]);
        u[9] /= q, u[10] /= q, u[11] /= q;
        u[13] = 0.18, u[14] = 0.24, u[15] = 7.292115e-5 + 0.01 * sin(t), u[18] = 0.01 * cos(t);
        if (ggs_sample(&s, t, u, NULL, r, g, why, sizeof why) != 0) {
            fprintf(stderr, "native_sensor_run: sample %ld: %s\n", k, why);
            return 1;
        }
        fwrite(r, sizeof r, 1, out);
        fwrite(g, sizeof g, 1, out);
    }
    fclose(out);
    return 0;
}
