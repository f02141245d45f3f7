/* Test driver of the C navigator core (tests/test_native_core.py builds it, also with
 * sanitizers): runs a readings file through ggnav_step and writes every output row,
 * then exercises each refusal, checking that a refused step leaves the state as it
 * was, also with truncating message buffers.
 *
 *   native_core_run READINGS N OUTPUTS h L omega_e r0(3) v0(3) g0(3) w0(3) q0(4)
 *
 * READINGS: N x 18 float64 in host order; OUTPUTS receives (N + 1) x 19 float64, the
 * outputs at t = 0, h, ..., N h. Numbers are read with strtod, so float.hex strings
 * pass exactly. Prints the CPU time per step; exit status 0 when all went as expected.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ggnav_core.h"

static int fail(const char *what)
{
    fprintf(stderr, "native_core_run: %s\n", what);
    return 1;
}

/* A step that must be refused: nonzero, state unchanged, a message (when asked). */
static int refused(ggnav_state *s, const double *a, double h, char *err, size_t n)
{
    ggnav_state before = *s;
    if (ggnav_step(s, a, h, err, n) == 0)
        return 0;
    if (memcmp(&before, s, sizeof before) != 0)
        return 0;
    return n == 0 || strlen(err) < n;
}

int main(int argc, char **argv)
{
    double p[19], out[GGNAV_NOUTPUTS], *a, bad[GGNAV_NREADINGS];
    char err[256], tiny[8];
    ggnav_state s, s2;
    long i, n;
    clock_t t0;
    FILE *f;
    if (argc != 4 + 19)
        return fail("usage: READINGS N OUTPUTS h L omega_e r0(3) v0(3) g0(3) w0(3) q0(4)");
    n = strtol(argv[2], NULL, 10);
    for (i = 0; i < 19; i++)
        p[i] = strtod(argv[4 + i], NULL);
    a = malloc(sizeof(double) * GGNAV_NREADINGS * (size_t)n);
    if (!a || !(f = fopen(argv[1], "rb")))
        return fail("cannot read the readings");
    if (fread(a, sizeof(double) * GGNAV_NREADINGS, (size_t)n, f) != (size_t)n)
        return fail("short readings file");
    fclose(f);
    if (ggnav_init(&s, p[1], p[2], p + 3, p + 6, p + 9, p + 12, p + 15, err, sizeof err))
        return fail(err);
    if (!(f = fopen(argv[3], "wb")))
        return fail("cannot write the outputs");
    ggnav_outputs(&s, out);
    fwrite(out, sizeof out, 1, f);
    t0 = clock();
    for (i = 0; i < n; i++) {
        if (ggnav_step(&s, a + GGNAV_NREADINGS * i, p[0], err, sizeof err))
            return fail(err);
        ggnav_outputs(&s, out);
        fwrite(out, sizeof out, 1, f);
    }
    printf("%.3f us per step (step and outputs, CPU time over %ld steps)\n",
           (double)(clock() - t0) / CLOCKS_PER_SEC / (double)n * 1e6, n);
    fclose(f);

    /* Refusals, each leaving the state unchanged. */
    memcpy(bad, a, sizeof bad);
    bad[4] = NAN;
    if (!refused(&s, bad, p[0], err, sizeof err) || !strstr(err, "a2_y=nan"))
        return fail("a NaN reading was not refused as expected");
    if (!refused(&s, bad, p[0], tiny, sizeof tiny) || !refused(&s, bad, p[0], NULL, 0))
        return fail("a NaN reading with a short message buffer was not refused as expected");
    if (!refused(&s, a, 2.0 * p[0], err, sizeof err) || !strstr(err, "must stay"))
        return fail("a changed step was not refused");
    for (i = 0; i < GGNAV_NREADINGS; i++)
        bad[i] = 1e300 * (double)(i % 5 - 2);
    s2 = s;
    for (i = 0; i < 20 && ggnav_step(&s2, bad, p[0], err, sizeof err) == 0; i++)
        ;
    if (i == 20 || !refused(&s2, bad, p[0], tiny, sizeof tiny))
        return fail("readings of 1e300 did not end in a refused non-finite result");
    p[16] = 2.0;                                   /* q0 no longer a unit quaternion */
    s2 = s;
    if (!ggnav_init(&s2, p[1], p[2], p + 3, p + 6, p + 9, p + 12, p + 15, tiny, sizeof tiny)
        || memcmp(&s2, &s, sizeof s) != 0)
        return fail("an invalid parameter was accepted or changed the state");
    ggnav_reset(&s);
    if (ggnav_time(&s) != 0.0 || ggnav_step(&s, a, p[0], err, sizeof err))
        return fail("reset");
    free(a);
    return 0;
}
