/* The aided filter's linear algebra and Kalman operations: the C mirror of
 * ggins/nav/linalg.py and ggins/nav/kalman.py (see ggaided_core.h). */
#include "ggaided_core.h"

#include <math.h>
#include <string.h>

#define NF GGA_NF

/* ggins.nav.kalman.GATE_THRESHOLDS: chi2_quantile(GATE_PROBABILITY = 0.9999, m) for
 * m = 1 ... 6, computed by the Python and written here bit for bit (hexadecimal
 * floats; tests/test_native_aided.py compares them with the Python's). */
static const double GATE_THRESHOLDS[6] = {
    0x1.e45fe3a3b1000p+3,      /* 15.136705226621416 */
    0x1.26bb1bbb55800p+4,      /* 18.420680743955018 */
    0x1.51b8600a50a00p+4,      /* 21.107513466160526 */
    0x1.7834316c08800p+4,      /* 23.512742444996547 */
    0x1.9bead4ea93200p+4,      /* 25.74483195906396 */
    0x1.bdb392de2ec00p+4,      /* 27.856341236019944 */
};

double gga_gate_threshold(int dof)
{
    return dof >= 1 && dof <= 6 ? GATE_THRESHOLDS[dof - 1] : NAN;
}

/* ggins.nav.linalg.matmul's order: C (n x m) = A B, A row-major n x k (transa: its
 * transpose stored, k x n), B row-major k x m, element (i, j) summed over l ascending
 * from +0.0, one multiply and one add per term (compiled with -ffp-contract=off). A
 * term with a_il = 0 is skipped and row l of B is read over its nonzero span only:
 * adding +-0 to a sum started at +0.0 (never -0.0) changes nothing, so the sums are
 * linalg.matmul's exactly (for finite operands), and the structural zeros of the
 * filter's matrices (the sparse rows of F, the zero rows of the biases, I - K H)
 * cost nothing. Vectorising over j keeps every element's order. k <= GGA_KMAX. */
/* c[j] <- c[j] + a b[j], j < len: one term of len sums (two at a time, so that -O2
 * compilers vectorise it; each sum keeps its order). */
static void axpy(int len, double a, const double *restrict b, double *restrict c)
{
    int j = 0;
    for (; j + 2 <= len; j += 2) {
        c[j] = c[j] + a * b[j];
        c[j + 1] = c[j + 1] + a * b[j + 1];
    }
    for (; j < len; j++)
        c[j] = c[j] + a * b[j];
}

void gga_product(int n, int k, int m, const double *A, int transa, const double *B, double *C)
{
    int lo[GGA_KMAX], hi[GGA_KMAX], i, j, l;
    for (l = 0; l < k; l++) {                 /* row l of B is nonzero in [lo, hi) */
        const double *b = B + (size_t)l * m;
        for (lo[l] = 0; lo[l] < m && b[lo[l]] == 0.0; lo[l]++)
            ;
        for (hi[l] = m; hi[l] > lo[l] && b[hi[l] - 1] == 0.0; hi[l]--)
            ;
    }
    for (i = 0; i < n; i++) {
        double *c = C + (size_t)i * m;
        for (j = 0; j < m; j++)
            c[j] = 0.0;
        for (l = 0; l < k; l++) {
            const double a = transa ? A[(size_t)l * n + i] : A[(size_t)i * k + l];
            if (a != 0.0)
                axpy(hi[l] - lo[l], a, B + (size_t)l * m + lo[l], c + lo[l]);
        }
    }
}

/* gga_product, with B^T too (transb: B stored m x k, read in place, in the same
 * order), for the filter's sizes: n, k, m <= GGA_NF (larger sizes give NaN). */
void gga_matmul(int n, int k, int m, const double *A, int transa, const double *B, int transb,
                double *C)
{
    int i, j, l;
    if (n > GGA_NF || k > GGA_NF || m > GGA_NF) {
        for (i = 0; i < n * m; i++)
            C[i] = NAN;
        return;
    }
    if (!transb) {
        gga_product(n, k, m, A, transa, B, C);
        return;
    }
    for (i = 0; i < n; i++) {
        double *c = C + (size_t)i * m;
        for (j = 0; j < m; j++)
            c[j] = 0.0;
        for (l = 0; l < k; l++) {
            const double a = transa ? A[(size_t)l * n + i] : A[(size_t)i * k + l];
            if (a != 0.0)
                for (j = 0; j < m; j++)
                    c[j] = c[j] + a * B[(size_t)j * k + l];
        }
    }
}

/* ggins.nav.linalg.solve: Gaussian elimination with partial pivoting (the first row
 * of largest |pivot|), then back substitution, in the Python's order. */
int gga_solve(int n, int m, double *A, double *B, double *x)
{
    int c, r, j, i, p;
    for (c = 0; c < n; c++) {
        double d;
        p = c;
        for (r = c + 1; r < n; r++)
            if (fabs(A[r * n + c]) > fabs(A[p * n + c]))
                p = r;
        if (!(fabs(A[p * n + c]) > 0.0) || !isfinite(A[p * n + c]))
            return 1;
        if (p != c) {
            for (j = 0; j < n; j++) {
                const double t = A[c * n + j];
                A[c * n + j] = A[p * n + j];
                A[p * n + j] = t;
            }
            for (j = 0; j < m; j++) {
                const double t = B[c * m + j];
                B[c * m + j] = B[p * m + j];
                B[p * m + j] = t;
            }
        }
        d = A[c * n + c];
        for (r = c + 1; r < n; r++) {
            const double f = A[r * n + c] / d;
            for (j = c + 1; j < n; j++)
                A[r * n + j] = A[r * n + j] - f * A[c * n + j];
            for (j = 0; j < m; j++)
                B[r * m + j] = B[r * m + j] - f * B[c * m + j];
        }
    }
    for (r = n - 1; r >= 0; r--) {
        for (j = 0; j < m; j++) {
            double s = B[r * m + j];
            for (i = r + 1; i < n; i++)
                s = s - A[r * n + i] * x[i * m + j];
            x[r * m + j] = s / A[r * n + r];
        }
    }
    return 0;
}

/* 0.5 (P + P^T), as numpy forms it element by element. */
static void symmetrise(int n, const double *P, double *out)
{
    int i, j;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++)
            out[i * n + j] = 0.5 * (P[i * n + j] + P[j * n + i]);
}

/* kalman.predict */
void gga_predict(double x[NF], double P[NF][NF], const double Phi[NF][NF],
                 const double Qd[NF][NF])
{
    double PhiP[NF * NF], PhiPt[NF * NF], Q[NF * NF], xn[NF];
    int i, j;
    gga_product(NF, NF, NF, &Phi[0][0], 0, &P[0][0], PhiP);
    /* Phi P Phi^T as Phi (Phi P)^T, the transpose of the Python's (Phi P) Phi^T element
     * for element (the same terms in the same order); symmetrised below, it is the
     * same: Phi's sparse rows on the left */
    for (i = 0; i < NF; i++)
        for (j = 0; j < NF; j++)
            PhiPt[j * NF + i] = PhiP[i * NF + j];
    gga_product(NF, NF, NF, &Phi[0][0], 0, PhiPt, Q);
    for (i = 0; i < NF * NF; i++)
        Q[i] = Q[i] + (&Qd[0][0])[i];
    gga_matmul(NF, NF, 1, &Phi[0][0], 0, x, 0, xn);
    memcpy(x, xn, sizeof xn);
    symmetrise(NF, Q, &P[0][0]);
}

/* kalman.update (Joseph form) */
int gga_update(int m, double x[NF], double P[NF][NF], const double *y, const double *H,
               const double *R, double *nis)
{
    double Hx[6], r[6], HP[6 * NF], S[36], Sc[36], rc[6], w[6], K[NF * 6], Kt[6 * NF];
    double IKHt[NF * NF], A[NF * NF], Pn[NF * NF], KR[NF * 6], xn[NF];
    int i, j;
    gga_matmul(m, NF, 1, H, 0, x, 0, Hx);
    for (i = 0; i < m; i++)
        r[i] = y[i] - Hx[i];
    gga_matmul(m, NF, NF, H, 0, &P[0][0], 0, HP);
    gga_matmul(m, NF, m, HP, 0, H, 1, S);
    for (i = 0; i < m * m; i++)
        S[i] = S[i] + R[i];
    memcpy(Sc, S, sizeof S);
    memcpy(rc, r, sizeof r);
    if (gga_solve(m, 1, Sc, rc, w) != 0)
        return -1;
    gga_matmul(1, m, 1, r, 0, w, 0, nis);
    if (!(*nis <= gga_gate_threshold(m)))     /* NaN fails too */
        return 0;
    memcpy(Sc, S, sizeof S);
    if (gga_solve(m, NF, Sc, HP, Kt) != 0)    /* (S^-1 H P)^T = P H^T S^-1 */
        return -1;
    for (i = 0; i < NF; i++)
        for (j = 0; j < m; j++)
            K[i * m + j] = Kt[j * NF + i];
    gga_matmul(NF, m, 1, K, 0, r, 0, xn);
    for (i = 0; i < NF; i++)
        x[i] = x[i] + xn[i];
    gga_matmul(NF, m, NF, K, 0, H, 0, Pn);    /* K H, in Pn's place */
    for (i = 0; i < NF; i++)                  /* (I - K H)^T: both products read it unmoved */
        for (j = 0; j < NF; j++)
            IKHt[j * NF + i] = (i == j ? 1.0 : 0.0) - Pn[i * NF + j];
    gga_product(NF, NF, NF, IKHt, 1, &P[0][0], A);
    gga_product(NF, NF, NF, A, 0, IKHt, Pn);
    gga_matmul(NF, m, m, K, 0, R, 0, KR);
    gga_matmul(NF, m, NF, KR, 0, K, 1, A);     /* K R K^T, in (I - K H) P's place */
    for (i = 0; i < NF * NF; i++)
        Pn[i] = Pn[i] + A[i];
    symmetrise(NF, Pn, &P[0][0]);
    return 1;
}

/* kalman.gauss_markov */
void gga_gauss_markov(double sigma, double tau, double dt, double *a, double *q)
{
    if (tau == 0.0) {
        *a = 1.0;
        *q = 0.0;
        return;
    }
    *a = exp(-dt / tau);
    *q = sigma * sigma * (1.0 - *a * *a);
}
