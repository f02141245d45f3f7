/* The navigator's linearisation and the error model: the C mirror of
 * Navigator.jacobians and Navigator.correct (ggins/nav/navigator.py) and of
 * ggins/nav/error_model.py (see ggaided_core.h).
 *
 * The Jacobians are the Python's complex step: Navigator._deriv evaluated on complex
 * numbers. C99's complex type leaves the algorithms of * and / to the compiler, so
 * the complex numbers here are a struct whose operations are CPython's own
 * (Objects/complexobject.c: _Py_c_sum, _Py_c_diff, _Py_c_prod, _Py_c_quot; a float
 * operand is first made the complex (x, 0.0), as CPython does), and the Jacobians come
 * out bit for bit the Python's.
 */
#include "ggaided_core.h"

#include <math.h>
#include <string.h>

#define NS GGNAV_STATE_SIZE
#define ND GGNAV_DECODED_SIZE
#define NN GGA_N_NAV
#define N GGA_N
#define NB GGA_NB
#define STEP 1e-30             /* the complex step (Navigator.jacobians) */

/* ------------------------------------------------- CPython's complex numbers */

typedef struct { double re, im; } cx;

static cx C(double re) { cx z; z.re = re; z.im = 0.0; return z; }
static cx add(cx a, cx b) { cx z; z.re = a.re + b.re; z.im = a.im + b.im; return z; }
static cx sub(cx a, cx b) { cx z; z.re = a.re - b.re; z.im = a.im - b.im; return z; }
static cx mul(cx a, cx b)
{
    cx z;
    z.re = a.re * b.re - a.im * b.im;
    z.im = a.re * b.im + a.im * b.re;
    return z;
}
static cx quot(cx a, cx b)     /* _Py_c_quot: Smith's method, CPython's branches */
{
    const double abs_re = b.re < 0 ? -b.re : b.re, abs_im = b.im < 0 ? -b.im : b.im;
    cx z;
    if (abs_re >= abs_im) {
        if (abs_re == 0.0) {
            z.re = z.im = 0.0;  /* CPython raises ZeroDivisionError: never met here */
        } else {
            const double ratio = b.im / b.re, denom = b.re + b.im * ratio;
            z.re = (a.re + a.im * ratio) / denom;
            z.im = (a.im - a.re * ratio) / denom;
        }
    } else if (abs_im >= abs_re) {
        const double ratio = b.re / b.im, denom = b.re * ratio + b.im;
        z.re = (a.re * ratio + a.im) / denom;
        z.im = (a.im * ratio - a.re) / denom;
    } else {
        z.re = z.im = NAN;
    }
    return z;
}
static cx rmul(double r, cx b) { return mul(C(r), b); }   /* float * complex */

/* Navigator._deriv on complex numbers, operation for operation (ggnav_deriv is the
 * same on doubles; omega_e stays a float, as in the Python). */
static void deriv_cx(double we, const cx x[NS], const cx u[ND], cx dx[NS])
{
    const cx wx = x[0], wy = x[1], wz = x[2], qw = x[3], qx = x[4], qy = x[5], qz = x[6];
    const cx vx = x[10], vy = x[11], vz = x[12], gx = x[13], gy = x[14], gz = x[15];
    const cx fx = u[0], fy = u[1], fz = u[2], s11 = u[3], s22 = u[4], s33 = u[5];
    const cx s12 = u[6], s13 = u[7], s23 = u[8], ax = u[9], ay = u[10], az = u[11];
    const cx qq = add(add(add(mul(qw, qw), mul(qx, qx)), mul(qy, qy)), mul(qz, qz));
    const cx n = quot(C(1.0), qq);
    const cx t = rmul(2.0, n);
    const cx c00 = mul(sub(sub(add(mul(qw, qw), mul(qx, qx)), mul(qy, qy)), mul(qz, qz)), n);
    const cx c01 = mul(sub(mul(qx, qy), mul(qw, qz)), t);
    const cx c02 = mul(add(mul(qx, qz), mul(qw, qy)), t);
    const cx c10 = mul(add(mul(qx, qy), mul(qw, qz)), t);
    const cx c11 = mul(sub(add(sub(mul(qw, qw), mul(qx, qx)), mul(qy, qy)), mul(qz, qz)), n);
    const cx c12 = mul(sub(mul(qy, qz), mul(qw, qx)), t);
    const cx c20 = mul(sub(mul(qx, qz), mul(qw, qy)), t);
    const cx c21 = mul(add(mul(qy, qz), mul(qw, qx)), t);
    const cx c22 = mul(add(sub(sub(mul(qw, qw), mul(qx, qx)), mul(qy, qy)), mul(qz, qz)), n);
    const cx ox = sub(wx, rmul(we, c20)), oy = sub(wy, rmul(we, c21)), oz = sub(wz, rmul(we, c22));
    const double we2x = 2.0 * we, we2 = we * we;
    const cx dvx = add(add(add(add(mul(c00, fx), mul(c01, fy)), mul(c02, fz)), gx), rmul(we2x, vy));
    const cx dvy = sub(add(add(add(mul(c10, fx), mul(c11, fy)), mul(c12, fz)), gy), rmul(we2x, vx));
    const cx dvz = add(add(add(mul(c20, fx), mul(c21, fy)), mul(c22, fz)), gz);
    const cx bx = add(add(mul(c00, vx), mul(c10, vy)), mul(c20, vz));
    const cx by = add(add(mul(c01, vx), mul(c11, vy)), mul(c21, vz));
    const cx bz = add(add(mul(c02, vx), mul(c12, vy)), mul(c22, vz));
    const cx wb = add(add(mul(wx, bx), mul(wy, by)), mul(wz, bz));
    const cx ww = add(add(mul(wx, wx), mul(wy, wy)), mul(wz, wz));
    const cx yx = sub(add(add(add(mul(s11, bx), mul(s12, by)), mul(s13, bz)), mul(wx, wb)), mul(ww, bx));
    const cx yy = sub(add(add(add(mul(s12, bx), mul(s22, by)), mul(s23, bz)), mul(wy, wb)), mul(ww, by));
    const cx yz = sub(add(add(add(mul(s13, bx), mul(s23, by)), mul(s33, bz)), mul(wz, wb)), mul(ww, bz));
    dx[0] = ax; dx[1] = ay; dx[2] = az;                                  /* eq. 12 */
    dx[3] = rmul(-0.5, add(add(mul(qx, ox), mul(qy, oy)), mul(qz, oz)));
    dx[4] = rmul(0.5, sub(add(mul(qw, ox), mul(qy, oz)), mul(qz, oy)));
    dx[5] = rmul(0.5, add(sub(mul(qw, oy), mul(qx, oz)), mul(qz, ox)));
    dx[6] = rmul(0.5, sub(add(mul(qw, oz), mul(qx, oy)), mul(qy, ox)));
    dx[7] = vx; dx[8] = vy; dx[9] = vz;                                  /* eq. 4 */
    dx[10] = dvx; dx[11] = dvy; dx[12] = dvz;                            /* eq. 3 */
    dx[13] = add(add(add(mul(c00, yx), mul(c01, yy)), mul(c02, yz)), rmul(we2, vx));
    dx[14] = add(add(add(mul(c10, yx), mul(c11, yy)), mul(c12, yz)), rmul(we2, vy));
    dx[15] = add(add(mul(c20, yx), mul(c21, yy)), mul(c22, yz));
}

/* ------------------------------------------------------------- navigator */

/* Navigator.jacobians: J_x[:, j] and J_u[:, j] are the imaginary parts of _deriv at
 * a step of 1e-30 i in coordinate j, over the step. */
void gga_jacobians(double omega_e, const double x[NS], const double u[ND], double jx[NS][NS],
                   double ju[NS][ND])
{
    cx xc[NS], uc[ND], xj[NS], uj[ND], d[NS];
    const cx istep = mul((cx){0.0, 1.0}, C(STEP));           /* 1j * step */
    int i, j;
    for (i = 0; i < NS; i++)
        xc[i] = C(x[i]);
    for (i = 0; i < ND; i++)
        uc[i] = C(u[i]);
    for (j = 0; j < NS; j++) {
        memcpy(xj, xc, sizeof xj);
        xj[j] = add(xj[j], istep);
        deriv_cx(omega_e, xj, uc, d);
        for (i = 0; i < NS; i++)
            jx[i][j] = d[i].im / STEP;
    }
    for (j = 0; j < ND; j++) {
        memcpy(uj, uc, sizeof uj);
        uj[j] = add(uj[j], istep);
        deriv_cx(omega_e, xc, uj, d);
        for (i = 0; i < NS; i++)
            ju[i][j] = d[i].im / STEP;
    }
}

/* Navigator.correct: add dx to the state at the current time, the multistep history
 * moved by J dx and the committed state by dx - h J dx. */
int gga_correct(ggnav_state *nav, const double dx[NS])
{
    double jx[NS][NS], ju[NS][ND], jdx[NS];
    int i, r;
    for (i = 0; i < NS; i++)
        if (!isfinite(dx[i]))
            return 1;
    if (nav->k < GGNAV_ORDER)
        return 1;
    gga_jacobians(nav->omega_e, nav->x, nav->u, jx, ju);
    gga_matmul(NS, NS, 1, &jx[0][0], 0, dx, 0, jdx);
    for (i = 0; i < NS; i++)
        nav->x[i] = nav->x[i] + (dx[i] - nav->h * jdx[i]);
    for (r = 0; r < GGNAV_ORDER; r++)
        for (i = 0; i < NS; i++)
            nav->hist[r][i] = nav->hist[r][i] + jdx[i];
    for (i = 0; i < NS; i++)
        nav->report[i] = nav->report[i] + dx[i];
    return 0;
}

/* ----------------------------------------------------------- error model */

/* q / np.linalg.norm(q) */
static void normalised(const double q[4], double out[4])
{
    const double norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    int i;
    for (i = 0; i < 4; i++)
        out[i] = q[i] / norm;
}

/* error_model._quat_right: the matrix of . (x) q */
static void quat_right(const double q[4], double M[4][4])
{
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    const double m[4][4] = {{w, -x, -y, -z}, {x, w, z, -y}, {y, -z, w, x}, {z, y, -x, w}};
    memcpy(M, m, sizeof m);
}

/* error_model.coordinates: delta x (16) = T delta e (15), and its left inverse. */
void gga_coordinates(const double q_eb[4], double T[NS][NN], double Tinv[NN][NS])
{
    /* The navigator's coordinates w(0) q(3) r(7) v(10) g(13) against the error
     * state's dr(0) dv(3) dg(6) phi(9) dw(12). */
    static const int coord[4] = {0, 7, 10, 13}, state[4] = {12, 0, 3, 6};
    double q[4], conj[4], R[4][4], Rc[4][4];
    int b, i, j;
    normalised(q_eb, q);
    conj[0] = q[0] * 1.0; conj[1] = q[1] * -1.0; conj[2] = q[2] * -1.0; conj[3] = q[3] * -1.0;
    memset(T, 0, sizeof(double) * NS * NN);
    memset(Tinv, 0, sizeof(double) * NN * NS);
    for (b = 0; b < 4; b++)
        for (i = 0; i < 3; i++) {
            T[coord[b] + i][state[b] + i] = 1.0;
            Tinv[state[b] + i][coord[b] + i] = 1.0;
        }
    quat_right(q, R);
    quat_right(conj, Rc);
    for (i = 0; i < 4; i++)
        for (j = 0; j < 3; j++) {
            T[3 + i][9 + j] = 0.5 * R[i][1 + j];
            Tinv[9 + j][3 + i] = 2.0 * Rc[1 + j][i];
        }
}

/* error_model.dcm: C_eb of q / |q|. */
static void dcm(const double q_eb[4], double C[3][3])
{
    double q[4];
    double qw, qx, qy, qz;
    normalised(q_eb, q);
    qw = q[0]; qx = q[1]; qy = q[2]; qz = q[3];
    C[0][0] = qw*qw + qx*qx - qy*qy - qz*qz; C[0][1] = 2*(qx*qy - qw*qz); C[0][2] = 2*(qx*qz + qw*qy);
    C[1][0] = 2*(qx*qy + qw*qz); C[1][1] = qw*qw - qx*qx + qy*qy - qz*qz; C[1][2] = 2*(qy*qz - qw*qx);
    C[2][0] = 2*(qx*qz - qw*qy); C[2][1] = 2*(qy*qz + qw*qx); C[2][2] = qw*qw - qx*qx - qy*qy + qz*qz;
}

/* error_model.system: F, B of the error state at the navigator state x, sample u. */
void gga_system(double omega_e, const double x[NS], const double u[ND], double F[N][N],
                double B[N][NB])
{
    double jx[NS][NS], ju[NS][ND], T[NS][NN], Tinv[NN][NS], A[NN * NS], Fnn[NN * NN];
    double Cm[3][3], we[3] = {0.0, 0.0, 0.0}, cw[3], w_rel[3], c[3], Bn[NN * NB];
    int i, j;
    gga_jacobians(omega_e, x, u, jx, ju);
    gga_coordinates(x + 3, T, Tinv);
    memset(F, 0, sizeof(double) * N * N);
    gga_matmul(NN, NS, NS, &Tinv[0][0], 0, &jx[0][0], 0, A);      /* (T+ J_x) T */
    gga_matmul(NN, NS, NN, A, 0, &T[0][0], 0, Fnn);
    for (i = 0; i < NN; i++)
        for (j = 0; j < NN; j++)
            F[i][j] = Fnn[i * NN + j];
    /* phi is defined through the moving q: + 1/2 (C_eb w_rel) x phi */
    dcm(x + 3, Cm);
    we[2] = omega_e;
    gga_matmul(3, 3, 1, &Cm[0][0], 1, we, 0, cw);
    for (i = 0; i < 3; i++)
        w_rel[i] = x[i] - cw[i];
    gga_matmul(3, 3, 1, &Cm[0][0], 0, w_rel, 0, c);
    F[9][9] = F[9][9] + 0.5 * 0.0;   F[9][10] = F[9][10] + 0.5 * -c[2]; F[9][11] = F[9][11] + 0.5 * c[1];
    F[10][9] = F[10][9] + 0.5 * c[2]; F[10][10] = F[10][10] + 0.5 * 0.0; F[10][11] = F[10][11] + 0.5 * -c[0];
    F[11][9] = F[11][9] + 0.5 * -c[1]; F[11][10] = F[11][10] + 0.5 * c[0]; F[11][11] = F[11][11] + 0.5 * 0.0;
    memset(B, 0, sizeof(double) * N * NB);
    gga_matmul(NN, NS, NB, &Tinv[0][0], 0, &ju[0][0], 0, Bn);
    for (i = 0; i < NN; i++)
        for (j = 0; j < NB; j++)
            B[i][j] = F[i][NN + j] = Bn[i * NB + j];   /* a constant bias enters like its noise */
}

/* error_model.decoding_matrix: column i is the decoding of reading i alone. */
void gga_decoding_matrix(double L, double D[NB][GGNAV_NREADINGS])
{
    double a[GGNAV_NREADINGS], u[ND];
    int i, j;
    for (i = 0; i < GGNAV_NREADINGS; i++) {
        memset(a, 0, sizeof a);
        a[i] = 1.0;
        ggnav_decode(L, a, u);
        for (j = 0; j < NB; j++)
            D[j][i] = u[j];
    }
}

/* error_model.bias_to_readings: D+ = (solve(D D^T, D))^T. */
int gga_bias_to_readings(const double D[NB][GGNAV_NREADINGS], double Dplus[GGNAV_NREADINGS][NB])
{
    double DDt[NB * NB], rhs[NB * GGNAV_NREADINGS], X[NB * GGNAV_NREADINGS];
    int i, j;
    gga_matmul(NB, GGNAV_NREADINGS, NB, &D[0][0], 0, &D[0][0], 1, DDt);
    memcpy(rhs, &D[0][0], sizeof rhs);
    if (gga_solve(NB, GGNAV_NREADINGS, DDt, rhs, X) != 0)
        return 1;
    for (i = 0; i < GGNAV_NREADINGS; i++)
        for (j = 0; j < NB; j++)
            Dplus[i][j] = X[j * GGNAV_NREADINGS + i];
    return 0;
}

/* error_model._halvings: s with size / 2^s <= 1/2, ceil(log2 size) + 1 when size >
 * 1/2 (linalg.ceil_log2: exact, from frexp, no libm log2), else 0. */
static int halvings(double size)
{
    int e, s;
    double f;
    if (!(size > 0.5))
        return 0;
    f = frexp(size, &e);
    s = (f == 0.5 ? e - 1 : e) + 1;
    return s < 0 ? 0 : s;
}

/* error_model.expm: scaling and squaring of the Taylor series to order 12. */
void gga_expm(int n, const double *A, double *E, double *work)
{
    double *term = work, *next = work + n * n, *scaled = work + 2 * n * n, norm = 0.0, div;
    int s = 0, i, j, k;
    for (i = 0; i < n; i++) {                 /* linalg.row_sums, then their largest */
        double r = 0.0;
        for (j = 0; j < n; j++)
            r = r + fabs(A[i * n + j]);
        if (r > norm)
            norm = r;
    }
    s = halvings(norm);
    div = pow(2.0, s);
    for (i = 0; i < n * n; i++) {
        scaled[i] = A[i] / div;
        term[i] = E[i] = 0.0;
    }
    for (i = 0; i < n; i++)
        term[i * n + i] = E[i * n + i] = 1.0;
    for (k = 1; k <= 12; k++) {
        gga_product(n, n, n, term, 0, scaled, next);
        for (i = 0; i < n * n; i++) {
            term[i] = next[i] / k;
            E[i] = E[i] + term[i];
        }
    }
    for (k = 0; k < s; k++) {                 /* E <- E E */
        gga_product(n, n, n, E, 0, E, next);
        memcpy(E, next, sizeof(double) * (size_t)n * (size_t)n);
    }
}

/* error_model._remainder_below: a series whose terms shrink at least by ratio < 1 from
 * term (n x n) on: is the rest, <= n max|term| ratio / (1 - ratio), at most 2^-53 scale? */
static int remainder_below(int n, const double *term, double ratio, double scale)
{
    double big = 0.0;
    int i;
    if (!(ratio < 1.0))
        return 0;
    for (i = 0; i < n * n; i++)
        big = fabs(term[i]) > big ? fabs(term[i]) : big;
    return n * big * ratio / (1.0 - ratio) <= GGA_UNIT_ROUNDOFF * scale;
}

/* error_model.hold_constants(F, B, Q_u, dt, 15), i.e. discretise(F, B, Q_u, dt,
 * constants=12): the decoded-sample biases are random constants (zero rows of F and B).
 * Phi = exp(F dt) = [[Phi11, Phi12], [0, I]], Qd = [[Q, 0], [0, 0]] by scaling, the
 * series over h = dt / 2^s, stopped where their remainders are below 2^-53, and s
 * doublings, in the Python's order (its docstring). */
void gga_discretise(const double F[N][N], const double B[N][NB], const double Qu[NB][NB], double dt,
                    double *Phi, double *Qd, int ld, double work[GGA_DISCRETISE_WORK])
{
    enum { S2 = NN * NN, S12 = NN * NB };
    double *X11 = work, *term = X11 + S2, *P11 = term + S2, *Psi = P11 + S2, *D = Psi + S2,
           *Y = D + S2, *Q = Y + S2, *T2 = Q + S2;                         /* NN x NN */
    double *X12 = T2 + S2, *P12 = X12 + S12, *T12 = P12 + S12;             /* NN x NB */
    double BQ[NN * NB], G[NN * NN], size = 0.0, h, nu_h;
    int s = 0, i, j, k;
    for (i = 0; i < NN; i++) {                /* the largest row and column sums of |F11 dt| */
        double r = 0.0, c = 0.0;
        for (j = 0; j < NN; j++) {
            r = r + fabs(F[i][j] * dt);
            c = c + fabs(F[j][i] * dt);
        }
        size = r > size ? r : size;
        size = c > size ? c : size;
    }
    s = halvings(size * (0.5 / GGA_SERIES_NORM));
    h = dt / pow(2.0, s);
    nu_h = size / pow(2.0, s);
    for (i = 0; i < NN; i++) {
        for (j = 0; j < NN; j++) {
            X11[i * NN + j] = F[i][j] * h;
            term[i * NN + j] = P11[i * NN + j] = Psi[i * NN + j] = i == j ? 1.0 : 0.0;
        }
        for (j = 0; j < NB; j++)
            X12[i * NB + j] = F[i][NN + j] * h;
    }
    gga_matmul(NN, NB, NB, &B[0][0], 0, &Qu[0][0], 0, BQ);     /* G = (B1 Q_u) B1^T */
    gga_matmul(NN, NB, NN, BQ, 0, &B[0][0], 1, G);
    for (i = 0; i < NN; i++)
        for (j = 0; j < NN; j++)
            Q[i * NN + j] = D[i * NN + j] = 0.5 * (G[i * NN + j] + G[j * NN + i]) * h;
    for (k = 1; k <= GGA_SERIES_TERMS; k++) {
        const double rk = 1.0 / k, rk1 = 1.0 / (k + 1);
        double qmax = 0.0;
        gga_product(NN, NN, NN, term, 0, X11, T2);
        for (i = 0; i < S2; i++) {
            term[i] = T2[i] * rk;
            P11[i] = P11[i] + term[i];
            Psi[i] = Psi[i] + term[i] * rk1;
        }
        gga_product(NN, NN, NN, X11, 0, D, Y);
        for (i = 0; i < NN; i++)
            for (j = 0; j < NN; j++)
                D[i * NN + j] = (Y[i * NN + j] + Y[j * NN + i]) * rk1;
        for (i = 0; i < S2; i++) {
            Q[i] = Q[i] + D[i];
            qmax = fabs(Q[i]) > qmax ? fabs(Q[i]) : qmax;
        }
        if (remainder_below(NN, term, nu_h / (k + 1), 1.0)
            && remainder_below(NN, D, 2.0 * nu_h / (k + 2), qmax))
            break;
    }
    gga_product(NN, NN, NB, Psi, 0, X12, P12);
    for (k = 0; k < s; k++) {                 /* doubling: Q and Phi12 with the old Phi11 */
        gga_product(NN, NN, NN, P11, 0, Q, Y);
        gga_matmul(NN, NN, NN, Y, 0, P11, 1, T2);
        for (i = 0; i < S2; i++)
            Q[i] = T2[i] + Q[i];
        gga_product(NN, NN, NB, P11, 0, P12, T12);
        for (i = 0; i < S12; i++)
            P12[i] = T12[i] + P12[i];
        gga_product(NN, NN, NN, P11, 0, P11, T2);
        memcpy(P11, T2, sizeof(double) * S2);
    }
    for (i = 0; i < N; i++)
        for (j = 0; j < N; j++) {
            Phi[i * ld + j] = i >= NN ? (i == j ? 1.0 : 0.0)
                              : j < NN ? P11[i * NN + j] : P12[i * NB + j - NN];
            Qd[i * ld + j] = i < NN && j < NN ? 0.5 * (Q[i * NN + j] + Q[j * NN + i]) : 0.0;
        }
}
