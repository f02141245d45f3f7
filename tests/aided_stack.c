/* The native aided core's stack: steps of the C core (native/ggaided_*.c, no FMU layer)
 * on a thread whose stack is only STACK_KB kB (tests/test_native_aided.py). A step
 * that needs more overflows it and the process dies of SIGSEGV. It prints the CPU time
 * per step (gga_step, which leaves its outputs in s.out), the core's cost (benchmarks/native_aided.py).
 *
 *   aided_stack INPUT STACK_KB
 *
 * INPUT (binary, native doubles): the step count n and h, the 31 GGAidedNavigator
 * parameters, then n rows of the 18 readings, the 3 flags and the 11 aiding reals. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "ggaided_core.h"

#define ROW 32

static struct {
    long n;
    double h, par[31], *rows;
    int failed;
    double cpu;                /* CPU seconds of the steps */
} in;

static void *run(void *unused)
{
    static gga_state s;        /* the state is the caller's memory, not the stack */
    gga_settings set;
    char err[512];
    long k;
    int i;
    clock_t c0;
    (void)unused;
    for (i = 0; i < GGA_NSETTINGS; i++)
        (&set.interval)[i] = in.par[18 + i];
    if (gga_init(&s, in.par, &set, err, sizeof err) != 0) {
        fprintf(stderr, "aided_stack: %s\n", err);
        in.failed = 1;
        return NULL;
    }
    c0 = clock();
    for (k = 0; k < in.n; k++) {
        const double *r = in.rows + ROW * k;
        gga_sample z = {(int)r[18], (int)r[19], (int)r[20], r[21], {r[22], r[23], r[24]},
                        {r[25], r[26], r[27]}, {r[28], r[29], r[30], r[31]}};
        if (gga_step(&s, r, in.h, &z, NULL, NULL, err, sizeof err) != 0) {
            fprintf(stderr, "aided_stack: step %ld: %s\n", k, err);
            in.failed = 1;
            return NULL;
        }                                      /* the step's outputs are in s.out */
    }
    in.cpu = (double)(clock() - c0) / CLOCKS_PER_SEC;
    return NULL;
}

int main(int argc, char **argv)
{
    FILE *f;
    double head[2];
    pthread_attr_t attr;
    pthread_t t;
    if (argc != 3 || !(f = fopen(argv[1], "rb")) || fread(head, sizeof(double), 2, f) != 2) {
        fprintf(stderr, "usage: aided_stack INPUT STACK_KB\n");
        return 2;
    }
    in.n = (long)head[0];
    in.h = head[1];
    in.rows = malloc(sizeof(double) * ROW * (size_t)in.n);
    if (!in.rows || fread(in.par, sizeof(double), 31, f) != 31 ||
        fread(in.rows, sizeof(double), ROW * (size_t)in.n, f) != ROW * (size_t)in.n) {
        fprintf(stderr, "aided_stack: %s: too short\n", argv[1]);
        return 2;
    }
    fclose(f);
    pthread_attr_init(&attr);
    if (pthread_attr_setstacksize(&attr, (size_t)atol(argv[2]) * 1024) != 0 ||
        pthread_create(&t, &attr, run, NULL) != 0 || pthread_join(t, NULL) != 0) {
        fprintf(stderr, "aided_stack: no thread of %s kB\n", argv[2]);
        return 2;
    }
    free(in.rows);
    printf("aided_stack: %ld steps on a %s kB stack, %.3f us CPU per step\n", in.n, argv[2],
           in.n ? 1e6 * in.cpu / (double)in.n : 0.0);
    return in.failed;
}
