/* The native GGSensor's core (ggsensor_core.h): the C mirror of ggins/physics/sensor.py
 * and the layers below it. Each function names the Python function it mirrors; the
 * order of every sum and product is the Python's (numpy's where numpy chooses it:
 * add.reduce of a few values is sequential, np.sum pairwise, an einsum whose summed
 * axis is contiguous in every operand adds the products of axes 0 and 2 first). */
#include "ggsensor_core.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ggins.physics.earth (WGS-84, NIMA TR8350.2 table 3.1 and 3.2, EGM96) */
#define WGS84_A 6378137.0
#define WGS84_F (1.0 / 298.257223563)
#define WGS84_GM 3.986004418e14
#define WGS84_J2 1.082629821313e-3
#define WGS84_J3 (-2.532656e-6)
#define WGS84_J4 (-1.619622e-6)
#define OMEGA_E 7.292115e-5
#define WGS84_B (WGS84_A * (1.0 - WGS84_F))
#define WGS84_E2 (WGS84_F * (2.0 - WGS84_F))
#define WGS84_EP2 (WGS84_E2 / (1.0 - WGS84_E2))
#define G_NEWTON 6.67430e-11            /* m3/(kg s2), CODATA 2018 */
#define PI 3.141592653589793238462643383279502884
#define GM_PEAK 1.89                    /* a Gauss-Markov Allan deviation peaks at ~1.89 Tc
                                         * (ggins.physics.instrument._GM_PEAK) */
#define QUATERNION_TOLERANCE 1e-6
#define MIN_HEIGHT (-11000.0)           /* below the deepest ocean (~10.9 km) */
#define POINT_MASS_RADIUS 6371e3

/* ggins.physics.instrument.MEAN_NODES: 3-point Gauss-Legendre on (t - dt, t], node
 * offsets [dt] and weights, the doubles numpy.polynomial.legendre.leggauss(3) gives
 * (the test checks them against the Python's). */
const double GGS_MEAN_OFFSET[GGS_MEAN_NODES] = {-0.8872983346207417, -0.5, -0.1127016653792583};
const double GGS_MEAN_WEIGHT[GGS_MEAN_NODES] = {0.27777777777777785, 0.4444444444444444,
                                                0.27777777777777785};

/* ------------------------------------------------------------------ messages */

void ggs_format_double(double v, char *buf, size_t n)
{
    char e[32];
    int digits, exponent;
    if (isnan(v)) { snprintf(buf, n, "nan"); return; }
    if (isinf(v)) { snprintf(buf, n, v > 0 ? "inf" : "-inf"); return; }
    for (digits = 1; digits < 17; digits++) {
        snprintf(e, sizeof e, "%.*e", digits - 1, v);
        if (strtod(e, NULL) == v)
            break;
    }
    snprintf(e, sizeof e, "%.*e", digits - 1, v);
    exponent = atoi(strchr(e, 'e') + 1);
    if (exponent < -4 || exponent >= 16) {
        snprintf(buf, n, "%s", e);
        return;
    }
    snprintf(buf, n, "%.*f", digits - 1 - exponent > 0 ? digits - 1 - exponent : 0, v);
    if (strchr(buf, '.') == NULL && strlen(buf) + 3 <= n)
        strcat(buf, ".0");
}

static int fail(char *why, size_t n, const char *format, const char *a, const char *b)
{
    if (why != NULL && n > 0)
        snprintf(why, n, format, a, b);
    return 1;
}

static int fail_value(char *why, size_t n, const char *format, const char *name, double v)
{
    char text[32];
    ggs_format_double(v, text, sizeof text);
    return fail(why, n, format, name, text);
}

/* ------------------------------------------------------------------ the parameters */

static const char AXES[] = "xyz";

const char *ggs_parameter_name(int i, char buf[GGS_NAME_SIZE])
{
    static const char *const FIXED[] = {"dt", "L", "noise_psd", "resolution"};
    static const char *const EARTH[] = {"omega_e", "mu", "a", "J2", "J3", "J4", "radius",
                                        "min_height"};
    static const char *const ANOMALY[] = {"lat_deg", "lon_deg", "depth", "mass"};
    static const char *const SPEC[] = {"spec_bias", "spec_scale_factor", "spec_nonlinearity",
                                       "spec_misalignment", "spec_position"};
    static const char *const TAIL[] = {"bias_instability", "flicker_tau1", "flicker_tau2",
                                       "random_walk", "baseline_error"};
    int a, tri, ax;
    if (i < 0 || i >= GGS_NPARAMETERS)
        return NULL;
    if (i < GGS_BIAS) return FIXED[i];
    if (i >= GGS_OMEGA_E && i < GGS_ANOMALY) return EARTH[i - GGS_OMEGA_E];
    if (i >= GGS_SPEC && i < GGS_BIAS_INSTABILITY) return SPEC[i - GGS_SPEC];
    if (i >= GGS_BIAS_INSTABILITY) return TAIL[i - GGS_BIAS_INSTABILITY];
    if (i >= GGS_ANOMALY && i < GGS_SCALE_FACTOR) {
        a = i - GGS_ANOMALY;
        snprintf(buf, GGS_NAME_SIZE, "anomaly%d_%s", a / 4 + 1, ANOMALY[a % 4]);
        return buf;
    }
    /* the per-accelerometer terms: accelerometer a = 3 (triad - 1) + axis */
    if (i < GGS_OMEGA_E)
        a = i - GGS_BIAS;
    else if (i < GGS_NONLINEARITY)
        a = i - GGS_SCALE_FACTOR;
    else if (i < GGS_MISALIGNMENT)
        a = i - GGS_NONLINEARITY;
    else if (i < GGS_POSITION)
        a = (i - GGS_MISALIGNMENT) / 2;
    else
        a = (i - GGS_POSITION) / 3;
    tri = a / 3 + 1, ax = a % 3;
    if (i < GGS_OMEGA_E)
        snprintf(buf, GGS_NAME_SIZE, "bias%d_%c", tri, AXES[ax]);
    else if (i < GGS_NONLINEARITY)
        snprintf(buf, GGS_NAME_SIZE, "scale_factor%d_%c", tri, AXES[ax]);
    else if (i < GGS_MISALIGNMENT)
        snprintf(buf, GGS_NAME_SIZE, "nonlinearity%d_%c", tri, AXES[ax]);
    else if (i < GGS_POSITION)
        snprintf(buf, GGS_NAME_SIZE, "misalignment%d_%c_%c", tri, AXES[ax],
                 AXES[(ax + 1 + (i - GGS_MISALIGNMENT) % 2) % 3]);
    else
        snprintf(buf, GGS_NAME_SIZE, "position%d_%c_%c", tri, AXES[ax],
                 AXES[(i - GGS_POSITION) % 3]);
    return buf;
}

double ggs_parameter_default(int i)
{
    switch (i) {
    case GGS_DT: return 0.01;
    case GGS_L: return 0.1;
    case GGS_OMEGA_E: return OMEGA_E;
    case GGS_MU: return WGS84_GM;
    case GGS_A: return WGS84_A;
    case GGS_J2: return WGS84_J2;
    case GGS_J3: return WGS84_J3;
    case GGS_J4: return WGS84_J4;
    case GGS_RADIUS: return POINT_MASS_RADIUS;
    case GGS_MIN_HEIGHT: return MIN_HEIGHT;
    case GGS_FLICKER_TAU1: return 1.0;
    case GGS_FLICKER_TAU2: return 1000.0;
    default:
        if (i >= GGS_ANOMALY && i < GGS_SCALE_FACTOR && (i - GGS_ANOMALY) % 4 == 2)
            return 1000.0;                          /* anomaly depth */
        return 0.0;
    }
}

/* ------------------------------------------------------------------ small algebra */

/* ggins.physics.rotation.cross */
static void cross(const double a[3], const double b[3], double out[3])
{
    double o0 = a[1] * b[2] - a[2] * b[1], o1 = a[2] * b[0] - a[0] * b[2],
           o2 = a[0] * b[1] - a[1] * b[0];
    out[0] = o0, out[1] = o1, out[2] = o2;
}

/* np.linalg.norm of 3 (add.reduce: sequential) */
static double norm3(const double v[3]) { return sqrt((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2]); }

/* An einsum product over a contiguous axis of 3: numpy adds the products 0 and 2 first. */
static double dot3c(const double a[3], const double b[3])
{
    return (a[0] * b[0] + a[2] * b[2]) + a[1] * b[1];
}

/* ggins.physics.rotation.quat_to_dcm */
static void quat_to_dcm(const double q[4], double C[3][3])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    C[0][0] = w * w + x * x - y * y - z * z;
    C[0][1] = 2 * (x * y - w * z);
    C[0][2] = 2 * (x * z + w * y);
    C[1][0] = 2 * (x * y + w * z);
    C[1][1] = w * w - x * x + y * y - z * z;
    C[1][2] = 2 * (y * z - w * x);
    C[2][0] = 2 * (x * z - w * y);
    C[2][1] = 2 * (y * z + w * x);
    C[2][2] = w * w - x * x - y * y + z * z;
}

/* ggins.physics.trajectory.Motion of one state */
typedef struct { double r[3], a[3], C[3][3], w[3], dw[3]; } motion;

/* ggins.physics.trajectory.motion_from_kinematics */
static void motion_from_kinematics(const double u[GGS_NKINEMATIC], double omega_e, motion *m)
{
    double q[4], we[3] = {0.0, 0.0, omega_e}, c1[3], c2[3], c3[3];
    double qn = sqrt(((u[9] * u[9] + u[10] * u[10]) + u[11] * u[11]) + u[12] * u[12]);
    int i;
    for (i = 0; i < 4; i++)
        q[i] = u[9 + i] / qn;
    cross(we, u + 3, c1);                       /* Coriolis and centripetal terms */
    cross(we, u, c2);
    cross(we, c2, c3);
    for (i = 0; i < 3; i++) {
        m->r[i] = u[i];
        m->a[i] = (u[6 + i] + 2.0 * c1[i]) + c3[i];
        m->w[i] = u[13 + i];
        m->dw[i] = u[16 + i];
    }
    quat_to_dcm(q, m->C);
}

/* ------------------------------------------------------------------ gravity */

/* ggins.physics.gravity._point_mass, without the gradient: g' = -gm d/|d|^3 */
static void point_mass(const double r[3], const double p[3], double gm, double g[3])
{
    double d[3] = {r[0] - p[0], r[1] - p[1], r[2] - p[2]};
    double dn3 = pow(norm3(d), 3.0);
    int i;
    for (i = 0; i < 3; i++)
        g[i] = -gm * d[i] / dn3;
}

/* ZonalEarth._harmonics(r, gradient=False): the J_n terms, sum over n first */
static void harmonics(const ggs_field *f, const double r_e[3], double g[3])
{
    const double jn[3] = {f->J2, f->J3, f->J4};
    double r = norm3(r_e), e[3], w[3], s, a_r = 0.0, a_s = 0.0;
    int n, i;
    for (i = 0; i < 3; i++)
        e[i] = r_e[i] / r;
    s = e[2];
    for (i = 0; i < 3; i++)
        w[i] = -s * e[i];
    w[2] += 1.0;
    for (n = 2; n <= 4; n++) {
        double k, p, dp;
        if (jn[n - 2] == 0.0)
            continue;
        k = -f->mu * jn[n - 2] * pow(f->a, (double)n);
        if (n == 2) {                            /* P_n(s) and P_n'(s), _LEGENDRE */
            p = (3 * (s * s) - 1) / 2;
            dp = 3 * s;
        } else if (n == 3) {
            p = (5 * pow(s, 3.0) - 3 * s) / 2;
            dp = (15 * (s * s) - 3) / 2;
        } else {
            p = (35 * pow(s, 4.0) - 30 * (s * s) + 3) / 8;
            dp = (140 * pow(s, 3.0) - 60 * s) / 8;
        }
        a_r += k * -(n + 1) * pow(r, -(n + 2.0)) * p;
        a_s += k * pow(r, -(n + 2.0)) * dp;
    }
    for (i = 0; i < 3; i++)
        g[i] = a_r * e[i] + a_s * w[i];
}

/* GravityField.gravitation(r, gradient=False) */
void ggs_gravitation(const ggs_field *f, const double r[3], double g[3])
{
    static const double O[3] = {0.0, 0.0, 0.0};
    double gm[3];
    int k, i;
    point_mass(r, O, f->mu, g);
    if (f->zonal) {
        harmonics(f, r, gm);
        for (i = 0; i < 3; i++)
            g[i] = g[i] + gm[i];
    }
    for (k = 0; k < f->nanomalies; k++) {
        point_mass(r, f->anomaly_centre[k], f->anomaly_gm[k], gm);
        for (i = 0; i < 3; i++)
            g[i] = g[i] + gm[i];
    }
}

/* GravityField.gravity(r, gradient=False): g = g' - w_e x (w_e x r), eq. 3 */
void ggs_gravity(const ggs_field *f, const double r[3], double g[3])
{
    double w2 = f->omega_e * f->omega_e;
    ggs_gravitation(f, r, g);
    g[0] = g[0] + w2 * r[0];
    g[1] = g[1] + w2 * r[1];
    g[2] = g[2] + w2 * 0.0;
}

/* gravity._central_difference: g'(r + d) - g'(r) of the central mass, accurate to
 * the rounding of the difference */
static void central_difference(const double r[3], const double d[3], double gm, double out[3])
{
    double r2 = dot3c(r, r), rd[3], s, m;
    int i;
    s = (2.0 * dot3c(r, d) + dot3c(d, d)) / r2;
    m = expm1(-1.5 * log1p(s));
    for (i = 0; i < 3; i++)
        rd[i] = r[i] + d[i];
    for (i = 0; i < 3; i++)
        out[i] = (-gm / pow(r2, 1.5)) * (d[i] + rd[i] * m);
}

/* GravityField.offset_differences for one offset d: g'(r + d) - g'(r) */
static void offset_difference(const ggs_field *f, const double r[3], const double d[3],
                              double out[3])
{
    double shifted[3], a[3], b[3];
    int k, i;
    for (i = 0; i < 3; i++)
        shifted[i] = r[i] + d[i];
    central_difference(r, d, f->mu, out);
    if (f->zonal) {                    /* ZonalEarth.offset_differences */
        harmonics(f, shifted, a);
        harmonics(f, r, b);
        for (i = 0; i < 3; i++)
            out[i] = out[i] + a[i] - b[i];
    }
    for (k = 0; k < f->nanomalies; k++) {
        point_mass(shifted, f->anomaly_centre[k], f->anomaly_gm[k], a);
        point_mass(r, f->anomaly_centre[k], f->anomaly_gm[k], b);
        for (i = 0; i < 3; i++)
            out[i] = out[i] + (a[i] - b[i]);
    }
}

/* ------------------------------------------------------------------ the gradiometer */

/* Unit direction of each triad on body axes, triads 1..6 (TRIAD_DIRECTIONS). */
static const double TRIAD_DIRECTIONS[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0},
                                              {0, 0, -1}, {0, 0, 1}};

/* Gradiometer.specific_force: f(rho) = a0 + W^2 rho + W' rho - g'(r + rho) (eq. 6) at
 * npts points rho [m, body], g'(r + rho) split as g'(r) + [g'(r + rho) - g'(r)]. */
static void specific_force(const ggs_field *field, const motion *m, const double rho[][3],
                           int npts, double f[][3])
{
    double gp[3], v[3], common[3];
    int p, i, j;
    ggs_gravitation(field, m->r, gp);
    for (j = 0; j < 3; j++)
        v[j] = m->a[j] - gp[j];
    for (i = 0; i < 3; i++)                      /* C^T (a0 - g'(r)): einsum nji,nj */
        common[i] = (m->C[0][i] * v[0] + m->C[1][i] * v[1]) + m->C[2][i] * v[2];
    for (p = 0; p < npts; p++) {
        double d[3], dg[3], c1[3], c2[3], c3[3];
        for (i = 0; i < 3; i++)                  /* C rho: einsum nij,sj */
            d[i] = dot3c(m->C[i], rho[p]);
        offset_difference(field, m->r, d, dg);
        cross(m->w, rho[p], c1);
        cross(m->w, c1, c2);
        cross(m->dw, rho[p], c3);
        for (i = 0; i < 3; i++) {
            double back = (m->C[0][i] * dg[0] + m->C[1][i] * dg[1]) + m->C[2][i] * dg[2];
            f[p][i] = common[i] + ((c2[i] + c3[i]) - back);     /* eq. 6 */
        }
    }
}

/* Gradiometer.outputs and InstrumentErrors.output: (1 + k) s + K2 s^2, s = u . f, f at
 * each accelerometer's own point (eq. 6). */
static void outputs(const ggs_sensor *s, const motion *m, double out[18])
{
    double half = 0.5 * (s->L + s->baseline_error), rho[18][3], f[18][3], sv[18];
    int i, j, c;
    if (s->offset) {                     /* 18 points: accelerometer (i, j) at rho_i + position */
        for (i = 0; i < 6; i++)
            for (j = 0; j < 3; j++)
                for (c = 0; c < 3; c++)
                    rho[3 * i + j][c] = TRIAD_DIRECTIONS[i][c] * half + s->position[3 * i + j][c];
        specific_force(&s->field, m, (const double (*)[3])rho, 18, f);
    } else {                             /* 6 points: the three of a triad share it */
        double f6[6][3];
        for (i = 0; i < 6; i++)
            for (c = 0; c < 3; c++)
                rho[i][c] = TRIAD_DIRECTIONS[i][c] * half;
        specific_force(&s->field, m, (const double (*)[3])rho, 6, f6);
        for (i = 0; i < 6; i++)
            for (j = 0; j < 3; j++)
                for (c = 0; c < 3; c++)
                    f[3 * i + j][c] = f6[i][c];
    }
    for (i = 0; i < 18; i++)
        sv[i] = s->misaligned ? dot3c(s->axis[i], f[i]) : f[i][i % 3];
    for (i = 0; i < 18; i++) {
        out[i] = sv[i] * (1.0 + s->scale_factor[i]);
        if (s->nonlinear)
            out[i] = out[i] + s->nonlinearity[i] * (sv[i] * sv[i]);
    }
}

/* ------------------------------------------------------------------ the noise */

/* The white noise's standard normal of accelerometer a at sample index k: row k mod
 * 4096 of PCG64([seed, k // 4096]).standard_normal((4096, 18)), read in order. */
static double white_normal(ggs_sensor *s, int64_t k, int a)
{
    int64_t block = k / GGS_NOISE_BLOCK, want = (k % GGS_NOISE_BLOCK) * 18 + a;
    double z = 0.0;
    if (block != s->white_block || want < s->white_drawn) {
        uint64_t words[2];
        words[0] = s->seed, words[1] = (uint64_t)block;
        ggs_pcg64_seed(&s->white_rng, words, 2);
        s->white_block = block, s->white_drawn = 0;
    }
    while (s->white_drawn <= want) {
        z = ggs_standard_normal(&s->white_rng);
        s->white_drawn++;
    }
    return z;
}

/* _ColouredNoise: each stream x_k = phi x_(k-1) + q w_k, x_0 = s0 w_0, w_k entry k mod
 * 4096 of PCG64([seed, NOISE_TAG, id, a, k // 4096]).standard_normal(4096). Advances
 * every stream to sample k (from 0 again if k is before the cursor). */
static void coloured_to(ggs_sensor *s, int64_t k)
{
    int st, a;
    if (k < s->coloured_at)
        s->coloured_at = -1;
    while (s->coloured_at < k) {
        int64_t c = ++s->coloured_at;
        for (st = 0; st < s->nstreams; st++)
            for (a = 0; a < 18; a++) {
                ggs_stream *x = &s->streams[st][a];
                double w;
                if (c % GGS_NOISE_BLOCK == 0) {
                    uint64_t words[5];
                    words[0] = s->seed, words[1] = GGS_NOISE_TAG;
                    words[2] = (uint64_t)s->stream_id[st], words[3] = (uint64_t)a;
                    words[4] = (uint64_t)(c / GGS_NOISE_BLOCK);
                    ggs_pcg64_seed(&x->rng, words, 5);
                }
                w = ggs_standard_normal(&x->rng);
                x->x = c == 0 ? s->phi[st] * 0.0 + w * s->s0[st]
                              : s->phi[st] * x->x + w * s->q[st];
            }
    }
}

/* InstrumentErrors.noise: white + ((flicker_0 + ... + flicker_(C-1)) + random_walk) */
void ggs_noise(ggs_sensor *s, int64_t k, double out[18])
{
    double sigma = s->noise_psd / sqrt(s->dt);
    int a, st;
    for (a = 0; a < 18; a++)
        out[a] = s->noise_psd == 0.0 ? 0.0 : white_normal(s, k, a) * sigma;
    if (s->nstreams == 0)
        return;
    coloured_to(s, k);
    for (a = 0; a < 18; a++) {
        double total = s->streams[0][a].x;
        for (st = 1; st < s->nstreams; st++)
            total = total + s->streams[st][a].x;
        out[a] = out[a] + total;
    }
}

/* numpy's pairwise sum of n <= 128 values (np.sum) */
static double pairwise_sum(const double *v, int n)
{
    double r[8], res = 0.0;
    int i, j;
    if (n < 8) {
        for (i = 0; i < n; i++)
            res += v[i];
        return res;
    }
    for (j = 0; j < 8; j++)
        r[j] = v[j];
    for (i = 8; i < n - n % 8; i += 8)
        for (j = 0; j < 8; j++)
            r[j] += v[i + j];
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; i++)
        res += v[i];
    return res;
}

/* instrument.flicker_components: time constants 2 per decade from tau1/(1.89·10) to
 * tau2·10/1.89 (np.logspace), one sigma each, the sum's Allan deviation `level` at
 * the band's geometric centre. Returns the count, or -1 if above GGS_MAX_FLICKER. */
static int flicker_components(double level, double t1, double t2, double tc[], double *sigma)
{
    double lo = log10(t1 / GM_PEAK) - 1.0, hi = log10(t2 / GM_PEAK) + 1.0, step, centre;
    double avar[GGS_MAX_FLICKER];
    double count = ceil(2.0 * (hi - lo)) + 1;
    int num, i;
    if (!(count <= GGS_MAX_FLICKER))
        return -1;
    num = (int)count;
    step = (hi - lo) / (num - 1);                 /* np.linspace, then 10**y */
    for (i = 0; i < num; i++)
        tc[i] = pow(10.0, i == num - 1 ? hi : (double)i * step + lo);
    centre = sqrt(t1 * t2);
    for (i = 0; i < num; i++) {                   /* gauss_markov_avar(1, tc, centre) */
        double x = centre / tc[i];
        avar[i] = 1.0 * (2.0 * x - 3.0 + 4.0 * exp(-x) - exp(-2.0 * x)) / (x * x);
    }
    *sigma = level / sqrt(pairwise_sum(avar, num));
    return num;
}

/* ------------------------------------------------------------------ building */

/* ggins.physics.earth.geodetic_to_ecef of a buried mass's centre */
static void surface_point(int zonal, double radius, double lat_deg, double lon_deg, double h,
                          double out[3])
{
    double a = zonal ? WGS84_A : radius, e2 = zonal ? WGS84_E2 : 0.0;
    double lat = lat_deg * (PI / 180.0), lon = lon_deg * (PI / 180.0);
    double sl = sin(lat), cl = cos(lat), n = a / sqrt(1.0 - e2 * sl * sl);
    out[0] = (n + h) * cl * cos(lon);
    out[1] = (n + h) * cl * sin(lon);
    out[2] = (n * (1.0 - e2) + h) * sl;
}

/* The spec draws: PCG64([seed, SPEC_TAG, term]).standard_normal(shape) times sigma,
 * added to the given values (InstrumentSpec.draw, InstrumentErrors._actual). */
static void add_spec(uint64_t seed, int term, double sigma, double *values, int count)
{
    ggs_pcg64 g;
    uint64_t words[3];
    int i;
    if (!(sigma > 0))
        return;
    words[0] = seed, words[1] = GGS_SPEC_TAG, words[2] = (uint64_t)term;
    ggs_pcg64_seed(&g, words, 3);
    for (i = 0; i < count; i++)
        values[i] = values[i] + sigma * ggs_standard_normal(&g);
}

/* The native FMU's parameter ranges (native/README.md): outside them no sample can be
 * finite (or the field model does not hold), so they are refused at the end of
 * initialisation, named, instead of every doStep blaming the inputs. Each on |value|,
 * every element of a block checked; `lo` is 0 where 0 is allowed. The bounds are
 * chosen here (assumptions, not instrument data): decades beyond any Earth model
 * (WGS-84 GM 3.986e14 m3/s2, a 6378137 m, J2 1.08e-3, NIMA TR8350.2) and any
 * instrument error of docs/instrument.md, yet far from the overflow of the products a
 * sample forms. */
static const struct { int first, count; double lo, hi; const char *unit; } RANGES[] = {
    {GGS_DT, 1, 1e-6, 1e3, "s"},
    {GGS_L, 1, 1e-6, 1e3, "m"},
    {GGS_NOISE_PSD, 1, 0.0, 1e3, "m/s2/Hz0.5"},
    {GGS_RESOLUTION, 1, 0.0, 1e3, "m/s2"},
    {GGS_BIAS, 18, 0.0, 1e3, "m/s2"},
    {GGS_OMEGA_E, 1, 0.0, 1e-3, "rad/s"},
    {GGS_MU, 1, 1e10, 1e16, "m3/s2"},
    {GGS_A, 1, 1e6, 1e8, "m"},
    {GGS_J2, 3, 0.0, 1.0, "1"},
    {GGS_RADIUS, 1, 1e6, 1e8, "m"},
    {GGS_MIN_HEIGHT, 1, 0.0, 1e6, "m"},
    {GGS_SCALE_FACTOR, 18, 0.0, 1.0, "1"},
    {GGS_NONLINEARITY, 18, 0.0, 1.0, "s2/m"},
    {GGS_MISALIGNMENT, 36, 0.0, 1.0, "rad"},
    {GGS_POSITION, 54, 0.0, 1e3, "m"},
    {GGS_SPEC, 1, 0.0, 1e3, "m/s2"},
    {GGS_SPEC + 1, 1, 0.0, 1.0, "1"},
    {GGS_SPEC + 2, 1, 0.0, 1.0, "s2/m"},
    {GGS_SPEC + 3, 1, 0.0, 1.0, "rad"},
    {GGS_SPEC + 4, 1, 0.0, 1e3, "m"},
    {GGS_BIAS_INSTABILITY, 1, 0.0, 1e3, "m/s2"},
    {GGS_FLICKER_TAU1, 2, 1e-6, 1e12, "s"},
    {GGS_RANDOM_WALK, 1, 0.0, 1e3, "m/s2/s0.5"},
    {GGS_BASELINE_ERROR, 1, 0.0, 1e3, "m"},
};

/* 0 if every parameter is inside RANGES and every anomaly's mass and depth in theirs,
 * else nonzero and a message naming the parameter. */
static int parameter_problem(const double p[GGS_NPARAMETERS], char *why, size_t n)
{
    char v[32], lo[32], hi[32], text[256], name[GGS_NAME_SIZE];
    size_t r;
    int i;
    for (r = 0; r < sizeof RANGES / sizeof RANGES[0]; r++)
        for (i = RANGES[r].first; i < RANGES[r].first + RANGES[r].count; i++) {
            double x = fabs(p[i]);
            if (x >= RANGES[r].lo && x <= RANGES[r].hi)
                continue;
            ggs_format_double(p[i], v, sizeof v);
            ggs_format_double(RANGES[r].lo, lo, sizeof lo);
            ggs_format_double(RANGES[r].hi, hi, sizeof hi);
            snprintf(text, sizeof text, "%s %s: |%s| must be in [%s, %s] %s", v, RANGES[r].unit,
                     ggs_parameter_name(i, name), lo, hi, RANGES[r].unit);
            return fail(why, n, "parameter %s = %s (the native FMU's range: no sample could be "
                        "finite outside it)", ggs_parameter_name(i, name), text);
        }
    for (i = 0; i < GGS_MAX_ANOMALIES; i++) {
        const double *m = p + GGS_ANOMALY + 4 * i;
        if (m[3] != 0.0 && !(fabs(m[3]) <= 1e22))
            return fail_value(why, n, "parameter %s = %s kg: |mass| must be <= 1e22 kg (the "
                              "native FMU's range)", ggs_parameter_name(GGS_ANOMALY + 4 * i + 3, name),
                              m[3]);
        if (m[3] != 0.0 && !(m[2] <= 1e6))
            return fail_value(why, n, "parameter %s = %s m: the depth must be <= 1e6 m (the "
                              "native FMU's range)", ggs_parameter_name(GGS_ANOMALY + 4 * i + 2, name),
                              m[2]);
    }
    return 0;
}

int ggs_build(ggs_sensor *s, const double par[GGS_NPARAMETERS], int earth, uint64_t seed,
              int sampling, char *why, size_t n)
{
    const double *p = par;
    double mis[18][2], tc[GGS_MAX_FLICKER], sigma;
    char name[GGS_NAME_SIZE];
    int i, j, c, nc;
    static const char *const NOISE[] = {"noise_psd", "bias_instability", "random_walk",
                                        "resolution"};
    const int noise_index[] = {GGS_NOISE_PSD, GGS_BIAS_INSTABILITY, GGS_RANDOM_WALK,
                               GGS_RESOLUTION};
    static const char *const POSITIVE[] = {"dt", "L", "mu", "a", "radius"};
    const int positive_index[] = {GGS_DT, GGS_L, GGS_MU, GGS_A, GGS_RADIUS};
    memset(s, 0, sizeof *s);
    for (i = 0; i < GGS_NPARAMETERS; i++)
        if (!isfinite(p[i]))
            return fail_value(why, n, "parameters not finite: %s = %s", ggs_parameter_name(i, name),
                              p[i]);
    if (earth != GGS_ZONAL_EARTH && earth != GGS_POINT_MASS)
        return fail(why, n, "parameter earth%s%s: expected one of ZonalEarth, PointMass", "", "");
    if (seed >= (uint64_t)1 << 63)
        return fail(why, n, "parameter seed%s%s: expected an integer >= 0 below 2**63", "", "");
    for (i = 0; i < 5; i++)
        if (!(p[positive_index[i]] > 0))
            return fail_value(why, n, "parameter %s = %s: must be > 0", POSITIVE[i],
                              p[positive_index[i]]);
    s->field.zonal = earth == GGS_ZONAL_EARTH;
    s->field.mu = p[GGS_MU], s->field.omega_e = p[GGS_OMEGA_E];
    s->field.a = p[GGS_A], s->field.radius = p[GGS_RADIUS];
    s->field.J2 = p[GGS_J2], s->field.J3 = p[GGS_J3], s->field.J4 = p[GGS_J4];
    for (i = 0; i < GGS_MAX_ANOMALIES; i++) {
        const double *m = p + GGS_ANOMALY + 4 * i;
        int k = s->field.nanomalies;
        if (m[3] == 0.0)
            continue;
        if (!(fabs(m[0]) <= 90.0)) {
            snprintf(name, sizeof name, "anomaly%d_lat_deg", i + 1);
            return fail_value(why, n, "parameter %s = %s: must be in [-90, 90]", name, m[0]);
        }
        if (!(m[2] > 0)) {
            snprintf(name, sizeof name, "anomaly%d_depth", i + 1);
            return fail_value(why, n, "parameter %s = %s m: a buried mass needs a depth > 0",
                              name, m[2]);
        }
        s->field.anomaly_gm[k] = G_NEWTON * m[3];
        surface_point(s->field.zonal, p[GGS_RADIUS], m[0], m[1], -m[2],
                      s->field.anomaly_centre[k]);
        s->field.nanomalies = k + 1;
    }
    /* instrument.InstrumentErrors */
    for (i = 0; i < 5; i++)
        if (!(p[GGS_SPEC + i] >= 0))
            return fail_value(why, n, "parameter %s = %s: a 1 sigma must be a finite "
                              "number >= 0", ggs_parameter_name(GGS_SPEC + i, name), p[GGS_SPEC + i]);
    for (i = 0; i < 4; i++)
        if (!(p[noise_index[i]] >= 0))
            return fail_value(why, n, "parameter %s = %s: must be >= 0 (0: off)", NOISE[i],
                              p[noise_index[i]]);
    if (!(0 < p[GGS_FLICKER_TAU1] && p[GGS_FLICKER_TAU1] < p[GGS_FLICKER_TAU2]))
        return fail_value(why, n, "parameter %s = %s s: expected 0 < flicker_tau1 < "
                          "flicker_tau2", "flicker_tau1", p[GGS_FLICKER_TAU1]);
    if (!(p[GGS_L] + p[GGS_BASELINE_ERROR] > 0))
        return fail_value(why, n, "parameter %s = %s m: L + baseline_error must be positive",
                          "baseline_error", p[GGS_BASELINE_ERROR]);
    if (parameter_problem(p, why, n))
        return 1;
    s->dt = p[GGS_DT], s->L = p[GGS_L], s->baseline_error = p[GGS_BASELINE_ERROR];
    s->min_height = p[GGS_MIN_HEIGHT], s->seed = seed, s->sampling = sampling;
    s->noise_psd = p[GGS_NOISE_PSD], s->resolution = p[GGS_RESOLUTION];
    for (i = 0; i < 18; i++) {
        s->bias[i] = p[GGS_BIAS + i];
        s->scale_factor[i] = p[GGS_SCALE_FACTOR + i];
        s->nonlinearity[i] = p[GGS_NONLINEARITY + i];
        for (c = 0; c < 2; c++)
            mis[i][c] = p[GGS_MISALIGNMENT + 2 * i + c];
        for (c = 0; c < 3; c++)
            s->position[i][c] = p[GGS_POSITION + 3 * i + c];
    }
    add_spec(seed, 0, p[GGS_SPEC + 0], s->bias, 18);          /* TERMS order */
    add_spec(seed, 1, p[GGS_SPEC + 1], s->scale_factor, 18);
    add_spec(seed, 2, p[GGS_SPEC + 2], s->nonlinearity, 18);
    add_spec(seed, 3, p[GGS_SPEC + 3], &mis[0][0], 36);
    add_spec(seed, 4, p[GGS_SPEC + 4], &s->position[0][0], 54);
    for (i = 0; i < 18; i++) {
        s->nonlinear |= s->nonlinearity[i] != 0.0;
        s->misaligned |= mis[i][0] != 0.0 || mis[i][1] != 0.0;
        for (c = 0; c < 3; c++)
            s->offset |= s->position[i][c] != 0.0;
    }
    for (i = 0; i < 18; i++) {           /* InstrumentErrors.sensitive_axes */
        double u[3], norm;
        j = i % 3;
        u[j] = 1.0, u[(j + 1) % 3] = mis[i][0], u[(j + 2) % 3] = mis[i][1];
        norm = norm3(u);
        for (c = 0; c < 3; c++)
            s->axis[i][c] = u[c] / norm;
    }
    /* instrument._coloured: the Gauss-Markov components, then the random walk */
    if (p[GGS_BIAS_INSTABILITY] > 0) {
        nc = flicker_components(p[GGS_BIAS_INSTABILITY], p[GGS_FLICKER_TAU1],
                                p[GGS_FLICKER_TAU2], tc, &sigma);
        if (nc < 0)
            return fail_value(why, n, "parameter %s = %s s: the flicker band needs more than "
                              "64 Gauss-Markov components (flicker_tau2/flicker_tau1 <= 1e29)",
                              "flicker_tau2", p[GGS_FLICKER_TAU2]);
        for (c = 0; c < nc; c++) {
            s->phi[c] = exp(-s->dt / tc[c]);
            s->q[c] = sigma * sqrt(-expm1(-2.0 * s->dt / tc[c]));
            s->s0[c] = sigma;
            s->stream_id[c] = 2 + c;
        }
        s->nstreams = nc;
    }
    if (p[GGS_RANDOM_WALK] > 0) {
        c = s->nstreams++;
        s->phi[c] = 1.0;
        s->q[c] = s->s0[c] = p[GGS_RANDOM_WALK] * sqrt(s->dt);
        s->stream_id[c] = 1;
    }
    s->white_block = -1;
    s->coloured_at = -1;
    return 0;
}

/* ------------------------------------------------------------------ measuring */

/* earth.ecef_to_geodetic_scalar's height: Heikkinen's closed form (Zhu 1993) */
static double ellipsoid_height(double x, double y, double z)
{
    const double a = WGS84_A, b = WGS84_B, e2 = WGS84_E2;
    double p = sqrt(x * x + y * y);
    double f54 = 54.0 * b * b * z * z;
    double g = p * p + (1.0 - e2) * z * z - e2 * (a * a - b * b);
    double c = e2 * e2 * f54 * p * p / (g * g * g);
    double s = pow(1.0 + c + sqrt(c * c + 2.0 * c), 1.0 / 3.0);
    double k = s + 1.0 + 1.0 / s;
    double pp = f54 / (3.0 * k * k * g * g);
    double q = sqrt(1.0 + 2.0 * e2 * e2 * pp);
    double r0 = (-pp * e2 * p / (1.0 + q)
                 + sqrt(0.5 * a * a * (1.0 + 1.0 / q) - pp * (1.0 - e2) * z * z / (q * (1.0 + q))
                        - 0.5 * pp * p * p));
    double d = p - e2 * r0;
    double u = sqrt(d * d + z * z);
    double v = sqrt(d * d + (1.0 - e2) * z * z);
    return u * (1.0 - b * b / (a * v));
}

static const char *const KINEMATIC_NAMES[GGS_NKINEMATIC] = {
    "r_x", "r_y", "r_z", "v_x", "v_y", "v_z", "acc_x", "acc_y", "acc_z", "q_w", "q_x", "q_y",
    "q_z", "w_x", "w_y", "w_z", "dw_x", "dw_y", "dw_z"};

int ggs_problem(const ggs_sensor *s, const double u[GGS_NKINEMATIC], char *why, size_t n)
{
    char t[4][32], text[160];
    double qn, h;
    int i;
    for (i = 0; i < GGS_NKINEMATIC; i++)
        if (!isfinite(u[i]))
            return fail_value(why, n, "input not finite: %s = %s", KINEMATIC_NAMES[i], u[i]);
    qn = sqrt(u[9] * u[9] + u[10] * u[10] + u[11] * u[11] + u[12] * u[12]);
    if (!(fabs(qn - 1.0) <= QUATERNION_TOLERANCE)) {
        for (i = 0; i < 4; i++)
            ggs_format_double(u[9 + i], t[i], sizeof t[i]);
        snprintf(text, sizeof text, "%s %s %s %s", t[0], t[1], t[2], t[3]);
        return fail_value(why, n, "input quaternion q_w q_x q_y q_z = %s is not unit "
                          "(|q| = %s; tolerance 1e-06)", text, qn);
    }
    h = s->field.zonal ? ellipsoid_height(u[0], u[1], u[2])
                       : sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) - s->field.radius;
    for (i = 0; i < 3; i++)
        ggs_format_double(u[i], t[i], sizeof t[i]);
    snprintf(text, sizeof text, "%s %s %s", t[0], t[1], t[2]);
    if (isnan(h))
        return fail(why, n, "input position r_x r_y r_z = %s m has no height above the "
                    "reference surface (out of any physical range)%s", text, "");
    if (!(h >= s->min_height)) {
        char hs[32], ms[32], tail[160];
        ggs_format_double(h, hs, sizeof hs);
        ggs_format_double(s->min_height, ms, sizeof ms);
        snprintf(tail, sizeof tail, "%s m above the reference surface, below min_height = %s m",
                 hs, ms);
        return fail(why, n, "input position r_x r_y r_z = %s m is inside the Earth: %s", text,
                    tail);
    }
    return 0;
}

int ggs_sample(ggs_sensor *s, double t, const double u[GGS_NKINEMATIC],
               const double nodes[][GGS_NKINEMATIC], double readings[GGS_NREADINGS],
               double g[GGS_NGRAVITY], char *why, size_t n)
{
    motion m;
    double out[18], noise[18], r[18], ge[3];
    double kd = nearbyint(t / s->dt);            /* the sample index k = round(t/dt) */
    int i, j;
    if (ggs_problem(s, u, why, n))
        return 1;
    if (!(kd >= 0 && kd < 9007199254740992.0))
        return fail_value(why, n, "sample index %s = %s out of range (t/dt must be in "
                          "[0, 2**53))", "k", kd);
    if (s->sampling == GGS_MEAN) {               /* Gradiometer.readings, "mean" */
        for (i = 0; i < 18; i++)
            out[i] = 0.0;
        for (j = 0; j < GGS_MEAN_NODES; j++) {
            double o[18];
            if (ggs_problem(s, nodes[j], why, n))
                return 1;
            motion_from_kinematics(nodes[j], s->field.omega_e, &m);
            outputs(s, &m, o);
            for (i = 0; i < 18; i++)
                out[i] = out[i] + GGS_MEAN_WEIGHT[j] * o[i];
        }
    } else {
        motion_from_kinematics(u, s->field.omega_e, &m);
        outputs(s, &m, out);
    }
    ggs_noise(s, (int64_t)kd, noise);            /* InstrumentErrors.finish */
    for (i = 0; i < 18; i++) {
        r[i] = out[i] + s->bias[i] + noise[i];
        if (s->resolution > 0)
            r[i] = nearbyint(r[i] / s->resolution) * s->resolution;
    }
    ggs_gravity(&s->field, u, ge);               /* eq. 3 at O */
    for (i = 0; i < 18; i++)
        if (!isfinite(r[i]))
            return fail(why, n, "the readings are not finite (inputs out of any physical "
                        "range?)%s%s", "", "");
    for (i = 0; i < 3; i++)
        if (!isfinite(ge[i]))
            return fail(why, n, "the readings are not finite (inputs out of any physical "
                        "range?)%s%s", "", "");
    memcpy(readings, r, sizeof r);
    memcpy(g, ge, sizeof ge);
    return 0;
}

size_t ggs_sizeof_sensor(void) { return sizeof(ggs_sensor); }
