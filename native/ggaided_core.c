/* The aided navigator: the C mirror of ggins/nav/measurements.py (baro, GNSS position
 * and velocity, star tracker) and ggins/nav/aided.py (AidedNavigator), function for
 * function under the Python's names (see ggaided_core.h). */
#include "ggaided_core.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NS GGNAV_STATE_SIZE
#define NR GGNAV_NREADINGS
#define NF GGA_NF
#define N GGA_N
#define NN GGA_N_NAV
#define NB GGA_NB
#define BH 27                  /* the baro bias among the filter's states */
#define UNIT_TOLERANCE 1e-6    /* measurements.UNIT_TOLERANCE */
#define MESSAGE 512
#define PI 0x1.921fb54442d18p+1   /* math.pi */

const char *const gga_measurement_name[GGA_NMEAS] = {"baro", "gnss_r", "gnss_v", "star_tracker"};
static const int SIZE[GGA_NMEAS] = {1, 3, 3, 3};     /* residual sizes */

/* ---------------------------------------------------------------- helpers */

static void format(char *buf, size_t n, double v)    /* repr-like: round-trip digits */
{
    int p;
    for (p = 1; p <= 17; p++) {
        snprintf(buf, n, "%.*g", p, v);
        if (p == 17 || strtod(buf, NULL) == v)
            break;
    }
}

static void say(gga_log log, void *context, const char *message)
{
    if (log)
        log(context, message);
}

/* ---------------------------------------------------------- measurements */

/* Measurement.check (and StarTracker.check): 0 when z can be used, else why not. */
static int check(int m, const double *z, char *why, size_t n)
{
    const int size = m == GGA_BARO ? 1 : m == GGA_STAR ? 4 : 3;
    double norm = 0.0;
    char num[40];
    size_t pos;
    int i, finite = 1;
    for (i = 0; i < size; i++)
        finite = finite && isfinite(z[i]);
    if (!finite) {
        pos = (size_t)snprintf(why, n, "not finite: [");
        for (i = 0; i < size && pos < n; i++) {
            format(num, sizeof num, z[i]);
            pos += (size_t)snprintf(why + pos, n - pos, "%s%s", i ? ", " : "", num);
        }
        if (pos < n)
            snprintf(why + pos, n - pos, "]");
        return 1;
    }
    if (m == GGA_STAR) {
        for (i = 0; i < 4; i++)
            norm = norm + z[i] * z[i];
        norm = sqrt(norm);
        if (!(fabs(norm - 1.0) <= UNIT_TOLERANCE)) {
            format(num, sizeof num, norm);
            snprintf(why, n, "not a unit quaternion: |q| = %s", num);
            return 1;
        }
    }
    return 0;
}

/* residual: y = h(x) - z and H (size x NF) at the navigated state x. */
static void residual(const gga_state *s, int m, const double *z, double *y, double *H)
{
    const double *x = s->d.nav.report;
    int i;
    memset(H, 0, sizeof(double) * (size_t)SIZE[m] * NF);
    if (m == GGA_BARO) {                                         /* BaroAltitude */
        double out[GGNAV_NOUTPUTS];
        ggnav_outputs(&s->d.nav, out);                           /* lat, lon, h of x */
        H[0] = cos(out[16]) * cos(out[17]);
        H[1] = cos(out[16]) * sin(out[17]);
        H[2] = sin(out[16]);
        H[BH] = -1.0;
        y[0] = out[18] - z[0];
    } else if (m == GGA_GNSS_R || m == GGA_GNSS_V) {             /* _Direct */
        const int coord = m == GGA_GNSS_R ? 7 : 10, state = m == GGA_GNSS_R ? 0 : 3;
        for (i = 0; i < 3; i++) {
            H[i * NF + state + i] = 1.0;
            y[i] = x[coord + i] - z[i];
        }
    } else {                                                     /* StarTracker */
        const double norm = sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6]);
        const double pw = x[3] / norm, px = x[4] / norm, py = x[5] / norm, pz = x[6] / norm;
        const double qw = z[0] * 1.0, qx = z[1] * -1.0, qy = z[2] * -1.0, qz = z[3] * -1.0;
        const double d[4] = {pw*qw - px*qx - py*qy - pz*qz, pw*qx + px*qw + py*qz - pz*qy,
                             pw*qy - px*qz + py*qw + pz*qx, pw*qz + px*qy - py*qx + pz*qw};
        /* 2 vec for a small rotation, the sign of q fixed by d_w */
        const double sign = d[0] >= 0 ? 1.0 : -1.0;
        for (i = 0; i < 3; i++) {
            H[i * NF + 9 + i] = 1.0;
            y[i] = 2.0 * d[1 + i] * sign;
        }
    }
}

/* ------------------------------------------------------------- the filter */

static double sq(double v) { return pow(v, 2.0); }    /* Python's v**2 */

/* AidedNavigator._reading_psd */
static double reading_psd(const gga_state *s, double h)
{
    return sqrt(sq(s->psd) + sq(s->resolution) * h / 12.0);
}

/* Before the step under way first changes P, F or B: save them for its undoing. */
static void keep_large(gga_state *s)
{
    if (!s->kept_large) {
        memcpy((char *)&s->kept + GGA_LARGE, (const char *)&s->d + GGA_LARGE,
               sizeof s->d - GGA_LARGE);
        s->kept_large = 1;
    }
}

/* AidedNavigator._propagate: P and the estimate from step k_P to k. */
static void propagate(gga_state *s, long long k, double h)
{
    const long long n = k - s->d.k_P;
    if (n <= 0)
        return;
    if (s->cache_n != n) {
        double DDt[NB * NB], Qu[NB][NB], a, q;
        const double psd = reading_psd(s, h);
        int i, j;
        gga_matmul(NB, NR, NB, &s->D[0][0], 0, &s->D[0][0], 1, DDt);   /* noise_intensity */
        for (i = 0; i < NB; i++)
            for (j = 0; j < NB; j++)
                Qu[i][j] = psd * psd * DDt[i * NB + j];
        memset(s->Phi, 0, sizeof s->Phi);
        memset(s->Qd, 0, sizeof s->Qd);
        gga_discretise((const double (*)[N])s->d.F, (const double (*)[NB])s->d.B,
                       (const double (*)[NB])Qu, (double)n * h, &s->Phi[0][0], &s->Qd[0][0], NF,
                       s->work);
        gga_gauss_markov(0.0, 0.0, (double)n * h, &a, &q);   /* the baro bias: a constant */
        s->Phi[BH][BH] = a;
        s->Qd[BH][BH] = q;
        s->cache_n = n;
    }
    keep_large(s);
    gga_predict(s->d.e, s->d.P, (const double (*)[NF])s->Phi, (const double (*)[NF])s->Qd);
    s->d.k_P = k;
}

/* AidedNavigator._refuse */
static void refuse(gga_state *s, int m, long long k, double h, const char *why, gga_log log,
                   void *context)
{
    char message[MESSAGE], t[40];
    s->d.counts[m][1] += 1;
    format(t, sizeof t, (double)k * h);
    snprintf(message, sizeof message, "aided navigator: t = %s s: %s measurement refused: %s; "
             "state unchanged", t, gga_measurement_name[m], why);
    say(log, context, message);
}

/* AidedNavigator._feed_back: the estimated navigation errors into the navigator,
 * the decoded-sample biases out of the readings; their estimate back to zero. */
static int feed_back(gga_state *s)
{
    double T[NS][NN], Tinv[NN][NS], Te[NS], dx[NS];
    int i, any = 0, any_b = 0;
    for (i = 0; i < N; i++)
        any = any || s->d.e[i] != 0.0;
    if (!any)
        return 0;
    gga_coordinates(s->d.nav.report + 3, T, Tinv);
    gga_matmul(NS, NN, 1, &T[0][0], 0, s->d.e, 0, Te);
    for (i = 0; i < NS; i++)
        dx[i] = -Te[i];
    if (gga_correct(&s->d.nav, dx) != 0)
        return 1;
    for (i = NN; i < N; i++)
        any_b = any_b || s->d.e[i] != 0.0;
    if (any_b) {
        double off[NR];
        for (i = 0; i < NB; i++)
            s->d.bias[i] = s->d.bias[i] + s->d.e[NN + i];
        gga_matmul(NR, NB, 1, &s->Dplus[0][0], 0, s->d.bias, 0, off);
        for (i = 0; i < NR; i++)
            s->d.offset[i] = -off[i];
        s->d.has_offset = 1;
    }
    for (i = 0; i < N; i++)
        s->d.e[i] = 0.0;
    return 0;
}

/* AidedNavigator._update: every found measurement through the gated Joseph update,
 * then the feedback. 0, or nonzero for a step that cannot go on (why). */
static int update(gga_state *s, const int *found, const double (*z)[4], int nfound, long long k,
                  double h, gga_log log, void *context, char *err, size_t n)
{
    double y[3], H[3 * NF], R[9], nis;
    char why[MESSAGE / 2], a[16], b[16];
    int f, i, m, size, r;
    for (f = 0; f < nfound; f++) {
        m = found[f];
        size = SIZE[m];
        residual(s, m, z[f], y, H);
        memset(R, 0, sizeof R);
        for (i = 0; i < size; i++)
            R[i * size + i] = s->R[m];
        keep_large(s);
        r = gga_update(size, s->d.e, s->d.P, y, H, R, &nis);
        if (r < 0) {
            snprintf(err, n, "aided navigator: the %s innovation covariance is singular",
                     gga_measurement_name[m]);
            return 1;
        }
        if (r == 0) {
            snprintf(a, sizeof a, "%.4g", nis);
            snprintf(b, sizeof b, "%.4g", gga_gate_threshold(size));
            snprintf(why, sizeof why, "NIS %s above the chi-square gate %s (P = 0.9999)", a, b);
            refuse(s, m, k, h, why, log, context);
            continue;
        }
        s->d.counts[m][0] += 1;
    }
    if (feed_back(s) != 0) {
        snprintf(err, n, "aided navigator: a non-finite correction at t = %.17g s", (double)k * h);
        return 1;
    }
    return 0;
}

/* AidedNavigator._linearise */
static void linearise(gga_state *s, const double *a, long long k)
{
    double u[GGNAV_DECODED_SIZE];
    gga_matmul(NB, NR, 1, &s->D[0][0], 0, a, 0, u);
    keep_large(s);
    gga_system(s->d.nav.omega_e, s->d.nav.report, u, s->d.F, s->d.B);
    s->d.has_lin = 1;
    s->d.k_lin = k;
    s->cache_n = 0;
}

/* Every output finite (the navigator's, the sigmas, the biases, P): the FMU's check
 * (fmu_src/ggaided_slave.py _advance), made here so a failed step is undone at once. P
 * only if this step changed it (it was finite before: every state set is checked). */
static int finite_outputs(const gga_state *s, double out[GGA_NOUTPUTS])
{
    int i, j;
    gga_outputs(s, out);
    for (i = 0; i < GGA_NOUTPUTS; i++)
        if (!isfinite(out[i]))
            return 0;
    if (!s->kept_large)
        return 1;
    for (i = 0; i < NF; i++)
        for (j = 0; j < NF; j++)
            if (!isfinite(s->d.P[i][j]))
                return 0;
    return 1;
}

/* AidedNavigator.step */
int gga_step(gga_state *s, const double readings[NR], double h, const gga_sample *z,
             gga_log log, void *context, char *err, size_t n)
{
    double a[NR], out[GGA_NOUTPUTS], values[GGA_NMEAS][4], why_z[GGA_NMEAS][4];
    char why[MESSAGE / 2];
    int found[GGA_NMEAS], nfound = 0, due, i, m;
    long long k;
    if (err && n)
        err[0] = '\0';
    memcpy(&s->kept, &s->d, GGA_LARGE);       /* the rest by keep_large, if changed */
    s->kept_large = 0;
    k = s->d.nav.k;
    if (s->d.every == 0) {
        const double every = nearbyint(s->set.interval / h);   /* round(): half to even */
        s->d.every = every >= 1.0 && isfinite(every) ? (every < 1e15 ? (long long)every : 1000000000000000LL) : 1;
    }
    due = s->d.has_lin && k - s->d.k_lin >= s->d.every;
    if (z) {                                                    /* _measurements */
        const int valid[GGA_NMEAS] = {z->baro_valid, z->gnss_valid, z->gnss_valid, z->st_valid};
        memset(values, 0, sizeof values);
        values[GGA_BARO][0] = z->baro_h;
        memcpy(values[GGA_GNSS_R], z->gnss_r, sizeof z->gnss_r);
        memcpy(values[GGA_GNSS_V], z->gnss_v, sizeof z->gnss_v);
        memcpy(values[GGA_STAR], z->st_q, sizeof z->st_q);
        for (m = 0; m < GGA_NMEAS; m++) {
            int problem;
            if (!valid[m] || !s->used[m])
                continue;                      /* no sample, or a sensor not modelled */
            problem = check(m, values[m], why, sizeof why);
            if (!problem && s->d.nav.k < GGNAV_ORDER)
                continue;                      /* the start-up cannot take a correction */
            if (problem) {
                refuse(s, m, k, h, why, log, context);
            } else {
                found[nfound] = m;
                memcpy(why_z[nfound], values[m], sizeof values[m]);
                nfound++;
            }
        }
    }
    if (due || nfound)
        propagate(s, k, h);
    if (nfound && update(s, found, (const double (*)[4])why_z, nfound, k, h, log, context, err, n) != 0)
        goto fail;
    for (i = 0; i < NR; i++)
        a[i] = s->d.has_offset ? readings[i] + s->d.offset[i] : readings[i];
    if (!s->d.has_lin || due)
        linearise(s, a, k);
    if (ggnav_step(&s->d.nav, a, h, err, n) != 0)
        goto fail;
    if (k + 1 - s->d.k_lin >= s->d.every)
        propagate(s, k + 1, h);                /* P at the reported time at each interval's end */
    if (!finite_outputs(s, out)) {
        snprintf(err, n, "aided navigator: the step gives non-finite outputs at t = %.17g s "
                 "(readings out of any physical range?)", (double)k * h);
        goto fail;
    }
    memcpy(s->out, out, sizeof out);           /* only a step that succeeded sets them */
    return 0;
fail:
    memcpy(&s->d, &s->kept, s->kept_large ? sizeof s->kept : GGA_LARGE);
    s->cache_n = 0;
    return 1;
}

/* ------------------------------------------------------------ set-up */

static int bad_setting(char *err, size_t n, const char *name, double v, const char *rule)
{
    char num[40];
    format(num, sizeof num, v);
    if (err && n)
        snprintf(err, n, "%s = %s: %s", name, num, rule);
    return 1;
}

int gga_init(gga_state *s, const double nav_par[18], const gga_settings *set, char *err,
             size_t n)
{
    const double sig0[5] = {set->sig0_r, set->sig0_v, set->sig0_g, set->sig0_att, set->sig0_w};
    static const char *const sig0_name[5] = {"sig0_r", "sig0_v", "sig0_g", "sig0_att", "sig0_w"};
    const double sigma[GGA_NMEAS] = {set->baro_sigma, set->gnss_sigma_r, set->gnss_sigma_v,
                                     set->st_sigma};
    double DDt[NB * NB], arcsec;
    int i, j, b;
    if (!(isfinite(set->interval) && set->interval > 0))        /* FilterSettings */
        return bad_setting(err, n, "filter_interval", set->interval, "must be positive [s]");
    for (b = 0; b < 5; b++)
        if (!(sig0[b] > 0))
            return bad_setting(err, n, sig0_name[b], sig0[b], "must be positive");
    if (!(set->bias_sigma >= 0))
        return bad_setting(err, n, "bias_sigma", set->bias_sigma, "must be >= 0");
    if (!(set->noise_psd >= 0))
        return bad_setting(err, n, "noise_psd", set->noise_psd, "must be >= 0");
    if (!(set->resolution >= 0))
        return bad_setting(err, n, "resolution", set->resolution, "must be >= 0");
    if (ggnav_init(&s->d.nav, nav_par[0], nav_par[1], nav_par + 2, nav_par + 5, nav_par + 8,
                   nav_par + 11, nav_par + 14, err, n) != 0)
        return 1;
    s->set = *set;
    /* aided_navigator: a sigma of 0 (or below) leaves that measurement out. */
    s->used[GGA_BARO] = set->baro_sigma > 0;
    s->used[GGA_GNSS_R] = s->used[GGA_GNSS_V] = set->gnss_sigma_r > 0 && set->gnss_sigma_v > 0;
    s->used[GGA_STAR] = set->st_sigma > 0;
    arcsec = PI / (180.0 * 3600.0);                         /* measurements.ARCSEC */
    for (i = 0; i < GGA_NMEAS; i++) {
        /* the star tracker's sigma goes through arcseconds and back, as in the Python */
        const double sg = i == GGA_STAR ? set->st_sigma / arcsec * arcsec : sigma[i];
        if (s->used[i] && !(isfinite(sg) && sg > 0))
            return bad_setting(err, n, gga_measurement_name[i], sg, "sigma must be a positive number");
        s->R[i] = s->used[i] ? sq(sg) : 0.0;
    }
    s->psd = set->noise_psd;
    s->resolution = set->resolution;
    gga_decoding_matrix(nav_par[0], s->D);
    if (gga_bias_to_readings((const double (*)[NR])s->D, s->Dplus) != 0)
        return bad_setting(err, n, "L", nav_par[0], "the decoding cannot be inverted");
    memset(s->P0, 0, sizeof s->P0);                             /* initial_covariance */
    for (b = 0; b < 5; b++)
        for (i = 0; i < 3; i++)
            s->P0[3 * b + i][3 * b + i] = 1.0 * sq(sig0[b]);
    gga_matmul(NB, NR, NB, &s->D[0][0], 0, &s->D[0][0], 1, DDt);
    for (i = 0; i < NB; i++)
        for (j = 0; j < NB; j++)
            s->P0[NN + i][NN + j] = sq(set->bias_sigma) * DDt[i * NB + j];
    /* The baro bias: a random constant of sigma 0 (Baro.bias_sigma). */
    gga_reset(s);
    return 0;
}

void gga_reset(gga_state *s)
{
    ggnav_reset(&s->d.nav);
    memcpy(s->d.P, s->P0, sizeof s->d.P);
    memset(s->d.e, 0, sizeof s->d.e);
    memset(s->d.bias, 0, sizeof s->d.bias);
    s->d.has_offset = 0;
    memset(s->d.offset, 0, sizeof s->d.offset);
    s->d.has_lin = 0;
    memset(s->d.F, 0, sizeof s->d.F);
    memset(s->d.B, 0, sizeof s->d.B);
    s->d.k_lin = s->d.k_P = s->d.every = 0;
    memset(s->d.counts, 0, sizeof s->d.counts);
    s->cache_n = 0;
}

/* ---------------------------------------------------------------- outputs */

void gga_outputs(const gga_state *s, double out[GGA_NOUTPUTS])
{
    double *sig = out + GGNAV_NOUTPUTS, *est = sig + 9, *sd = est + NB;
    double lat, lon, sl, cl, so, co, Cen[3][3], Pb[9], CtP[9], CtPC[9];
    int b, i, j;
    ggnav_outputs(&s->d.nav, out);
    lat = out[16];
    lon = out[17];
    sl = sin(lat); cl = cos(lat); so = sin(lon); co = cos(lon);
    /* C_en: columns north, east, down on E axes */
    Cen[0][0] = -sl * co; Cen[1][0] = -sl * so; Cen[2][0] = cl;
    Cen[0][1] = -so;      Cen[1][1] = co;       Cen[2][1] = 0.0;
    Cen[0][2] = -cl * co; Cen[1][2] = -cl * so; Cen[2][2] = -sl;
    for (b = 0; b < 3; b++) {                   /* AidedNavigator.sigma: DR, DV, PHI */
        const int at = b == 2 ? 9 : 3 * b;
        for (i = 0; i < 3; i++)
            for (j = 0; j < 3; j++)
                Pb[i * 3 + j] = s->d.P[at + i][at + j];
        gga_matmul(3, 3, 3, &Cen[0][0], 1, Pb, 0, CtP);
        gga_matmul(3, 3, 3, CtP, 0, &Cen[0][0], 0, CtPC);
        for (i = 0; i < 3; i++)
            sig[3 * b + i] = sqrt(fmax(CtPC[i * 3 + i], 0.0));
    }
    for (i = 0; i < NB; i++) {                  /* instrument_errors */
        est[i] = s->d.bias[i] + s->d.e[NN + i];
        sd[i] = sqrt(fmax(s->d.P[NN + i][NN + i], 0.0));
    }
}

void gga_covariance(const gga_state *s, double P[NF * NF])
{
    memcpy(P, &s->d.P[0][0], sizeof s->d.P);
}

void gga_counts(const gga_state *s, long long counts[2 * GGA_NMEAS])
{
    memcpy(counts, &s->d.counts[0][0], sizeof s->d.counts);
}

size_t gga_state_size(void)
{
    return sizeof(gga_state);
}
