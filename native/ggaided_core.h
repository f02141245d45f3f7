/* The aided gyro-free navigator in portable C99: the navigator of Tsai (1998)
 * (ggnav_core.h) in closed loop with an error-state Kalman filter on baro, GNSS and
 * star-tracker aiding. It mirrors ggins/nav/aided.py and its layers function for
 * function, under the Python's names:
 *
 *   ggaided_kalman.c   ggins/nav/linalg.py (solve) and ggins/nav/kalman.py (predict,
 *                      the Joseph update, the chi-square gate, gauss_markov)
 *   ggaided_model.c    Navigator.jacobians and Navigator.correct (complex step, in
 *                      CPython's complex arithmetic), ggins/nav/error_model.py
 *                      (coordinates, dcm, system, the decoding, expm, discretise)
 *   ggaided_core.c     ggins/nav/measurements.py and ggins/nav/aided.py
 *
 * Every product is summed in ggins.nav.linalg.matmul's fixed order (each element over
 * k ascending from +0.0, one multiply and one add per term: compile with
 * -ffp-contract=off), so the filter is the Python's inside linalg.fixed_order() bit for
 * bit; the Python's default, numpy's products (BLAS), agrees with both to rounding
 * (tests/test_native_aided.py, tools/aided_agreement.py).
 *
 * Not mirrored: the gradient-map measurement and the baro bias's Gauss-Markov
 * parameters (the FMU has neither; a baro bias is a random constant of sigma 0).
 *
 * No globals, no allocation, no I/O: distinct states are safe on distinct threads.
 */
#ifndef GGAIDED_CORE_H
#define GGAIDED_CORE_H

#include <stddef.h>

#include "ggnav_core.h"

#ifdef __cplusplus
extern "C" {
#endif

#define GGA_N_NAV 15           /* navigation error states: dr, dv, dg, phi, dw */
#define GGA_N 27               /* ... and the decoded-sample biases f_O, S, dw */
#define GGA_NF 28              /* ... and the baro bias: the filter's state */
#define GGA_NB 12              /* decoded-sample biases */
/* Outputs, in GGAidedNavigator's order: OUTPUT_NAMES (19), sig_r/v/att NED (9), the
 * 12 estimated decoded-sample biases, their 12 sigmas. */
#define GGA_NOUTPUTS (GGNAV_NOUTPUTS + 9 + 2 * GGA_NB)

/* The measurements, in the order of AidedNavigator.measurements. */
enum { GGA_BARO, GGA_GNSS_R, GGA_GNSS_V, GGA_STAR, GGA_NMEAS };
extern const char *const gga_measurement_name[GGA_NMEAS];

/* GGAidedNavigator's filter and measurement parameters (fmu_src/ggaided_slave.py),
 * in its table's order; a measurement sigma of 0 leaves it out. */
typedef struct {
    double interval, sig0_r, sig0_v, sig0_g, sig0_att, sig0_w;
    double noise_psd, resolution, bias_sigma;
    double baro_sigma, gnss_sigma_r, gnss_sigma_v, st_sigma;
} gga_settings;
#define GGA_NSETTINGS 13

/* One aiding sample (ggins.nav.aiding.AidingSample). */
typedef struct {
    int baro_valid, gnss_valid, st_valid;
    double baro_h, gnss_r[3], gnss_v[3], st_q[4];
} gga_sample;

/* What a step changes (AidedState): saved before a step, restored if it fails. The
 * large matrices come last: a step saves them only if it changes them (one in ten). */
typedef struct {
    ggnav_state nav;
    double e[GGA_NF], bias[GGA_NB];
    int has_offset;            /* offset = -D+ bias is added to the readings */
    double offset[GGNAV_NREADINGS];
    int has_lin;               /* F, B held since step k_lin */
    long long k_lin, k_P, every;   /* every 0: before the first step */
    long long counts[GGA_NMEAS][2];  /* accepted, refused */
    double P[GGA_NF][GGA_NF];  /* the first of the large ones (GGA_LARGE) */
    double F[GGA_N][GGA_N], B[GGA_N][GGA_NB];
} gga_dynamic;
#define GGA_LARGE offsetof(gga_dynamic, P)

/* Doubles of gga_discretise's scratch: eight 15 x 15 and three 15 x 12 matrices. */
#define GGA_DISCRETISE_WORK (8 * GGA_N_NAV * GGA_N_NAV + 3 * GGA_N_NAV * GGA_NB)
/* error_model.SERIES_NORM, SERIES_TERMS, UNIT_ROUNDOFF: the discretisation's series. */
#define GGA_SERIES_NORM 4.0
#define GGA_SERIES_TERMS 40
#define GGA_UNIT_ROUNDOFF 0x1p-53

typedef struct {               /* plain data: copying the struct copies the whole state */
    gga_settings set;
    int used[GGA_NMEAS];       /* the measurements the filter models */
    double R[GGA_NMEAS];       /* their variance per component */
    double psd, resolution;    /* the readings' white noise and quantisation */
    double D[GGA_NB][GGNAV_NREADINGS], Dplus[GGNAV_NREADINGS][GGA_NB];
    double P0[GGA_NF][GGA_NF];
    gga_dynamic d;
    /* Phi, Qd of the held F over cache_n steps (0: none): a pure function of d, so
     * recomputed after a restore, never part of a saved state. */
    long long cache_n;
    double Phi[GGA_NF][GGA_NF], Qd[GGA_NF][GGA_NF];
    /* gga_outputs of d after the last step that succeeded (gga_step computes them for its
     * finite check; an FMU reads them here instead of computing them again). */
    double out[GGA_NOUTPUTS];
    /* Scratch, meaningless between calls (here, not on the stack, so that a step needs
     * well under 64 kB of stack): d before the step under way (its large matrices if
     * kept_large), and gga_discretise's. */
    gga_dynamic kept;
    int kept_large;
    double work[GGA_DISCRETISE_WORK];
} gga_state;

/* Called with the message of every refused measurement. */
typedef void (*gga_log)(void *context, const char *message);

/* AidedNavigator.__init__ from the navigator's 18 parameters (L, omega_e, r0, v0, g0,
 * w0, q0, the GGNavigator table's order) and the settings. 0, or nonzero and why. */
int gga_init(gga_state *s, const double nav_par[18], const gga_settings *set, char *err,
             size_t n);
/* Back to the start, exactly (AidedNavigator.reset). */
void gga_reset(gga_state *s);
/* AidedNavigator.step: use the aiding sample z (NULL: none) of the current time, then
 * the 18 readings, and advance by h. 0, or nonzero with *s unchanged and why (also for
 * a step whose outputs or covariance would not be finite, as the FMU refuses it). */
int gga_step(gga_state *s, const double readings[GGNAV_NREADINGS], double h,
             const gga_sample *z, gga_log log, void *context, char *err, size_t n);
/* The outputs (GGA_NOUTPUTS, see above): AidedNavigator.outputs, sigma,
 * instrument_errors. */
void gga_outputs(const gga_state *s, double out[GGA_NOUTPUTS]);

/* The filter's covariance P (GGA_NF x GGA_NF, row-major) and the measurement counts
 * (accepted, refused for each of GGA_NMEAS, in order). */
void gga_covariance(const gga_state *s, double P[GGA_NF * GGA_NF]);
void gga_counts(const gga_state *s, long long counts[2 * GGA_NMEAS]);
/* sizeof(gga_state), for hosts that allocate it without this header's types. */
size_t gga_state_size(void);

/* ggaided_kalman.c: ggins.nav.linalg.solve (A n x n and B n x m row-major, both
 * overwritten; X into x); 0, or nonzero for a zero or non-finite pivot. */
int gga_solve(int n, int m, double *A, double *B, double *x);
/* kalman.predict: x <- Phi x, P <- sym(Phi P Phi^T + Qd) (n = GGA_NF). */
void gga_predict(double x[GGA_NF], double P[GGA_NF][GGA_NF], const double Phi[GGA_NF][GGA_NF],
                 const double Qd[GGA_NF][GGA_NF]);
/* kalman.update of (x, P) by y (m) = H x + nu, nu ~ N(0, R), H m x GGA_NF, R m x m, m <= 6,
 * gated at gga_gate_threshold(m): 1 accepted (x, P updated), 0 refused (unchanged),
 * -1 a singular innovation covariance (unchanged); *nis its NIS. */
int gga_update(int m, double x[GGA_NF], double P[GGA_NF][GGA_NF], const double *y,
               const double *H, const double *R, double *nis);
/* kalman.gauss_markov: (a, q) of a first-order Gauss-Markov process over dt. */
void gga_gauss_markov(double sigma, double tau, double dt, double *a, double *q);
/* The chi-square gate thresholds of ggins.nav.kalman.GATE_THRESHOLDS, dof 1 ... 6. */
double gga_gate_threshold(int dof);

/* ggaided_model.c: Navigator.jacobians (J_x 16 x 16, J_u 16 x 12, row-major). */
void gga_jacobians(double omega_e, const double x[GGNAV_STATE_SIZE],
                   const double u[GGNAV_DECODED_SIZE], double jx[GGNAV_STATE_SIZE][GGNAV_STATE_SIZE],
                   double ju[GGNAV_STATE_SIZE][GGNAV_DECODED_SIZE]);
/* Navigator.correct: 0, or nonzero (nav unchanged) before sample ORDER or for a
 * non-finite dx. */
int gga_correct(ggnav_state *nav, const double dx[GGNAV_STATE_SIZE]);
/* error_model.system: F (27 x 27), B (27 x 12) at the navigator state x, sample u. */
void gga_system(double omega_e, const double x[GGNAV_STATE_SIZE],
                const double u[GGNAV_DECODED_SIZE], double F[GGA_N][GGA_N],
                double B[GGA_N][GGA_NB]);
/* error_model.coordinates' T (16 x 15) at the attitude q. */
void gga_coordinates(const double q[4], double T[GGNAV_STATE_SIZE][GGA_N_NAV],
                     double Tinv[GGA_N_NAV][GGNAV_STATE_SIZE]);
/* error_model.decoding_matrix (12 x 18) and bias_to_readings (18 x 12). */
void gga_decoding_matrix(double L, double D[GGA_NB][GGNAV_NREADINGS]);
int gga_bias_to_readings(const double D[GGA_NB][GGNAV_NREADINGS],
                         double Dplus[GGNAV_NREADINGS][GGA_NB]);
/* error_model.expm of an n x n row-major A into E (n <= GGA_KMAX); work: 3 n^2
 * doubles (A may be its last n^2, scaled there in place). */
void gga_expm(int n, const double *A, double *E, double *work);
/* error_model.discretise(F, B, Q_u, dt, constants=GGA_NB), i.e. hold_constants:
 * Phi, Qd (27 x 27, row stride ld >= 27) over dt with F, B held, Q_u (12 x 12), the
 * 12 biases random constants; work: scratch. */
void gga_discretise(const double F[GGA_N][GGA_N], const double B[GGA_N][GGA_NB],
                    const double Qu[GGA_NB][GGA_NB], double dt, double *Phi, double *Qd, int ld,
                    double work[GGA_DISCRETISE_WORK]);

/* linalg.matmul: C (n x m) = A (n x k) B (k x m) row-major, each element summed over
 * l = 0, 1, ... from +0.0; transa/transb: use A^T (k x n stored) or B^T (m x k stored);
 * n, k, m <= GGA_NF. gga_product: the same without transb, for k <= GGA_KMAX and any
 * n, m (the expm's products). */
#define GGA_KMAX (2 * GGA_N)
void gga_matmul(int n, int k, int m, const double *A, int transa, const double *B, int transb,
                double *C);
void gga_product(int n, int k, int m, const double *A, int transa, const double *B, double *C);

#ifdef __cplusplus
}
#endif

#endif
