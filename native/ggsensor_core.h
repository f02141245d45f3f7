/* The native GGSensor's core: a gradiometer in a gravity field, measuring one
 * kinematic state at a time, in portable C99 with only libc and libm, no globals, no
 * allocation and no I/O. It is the C mirror of ggins/physics/sensor.py and the layers
 * it stands on (rotation, trajectory.motion_from_kinematics, gravity, gradiometer,
 * instrument), function for function under the same names and in the same order of
 * operations, compiled with -ffp-contract=off.
 *
 * The readings are Tsai (1998) eq. 6 at every accelerometer's own point, with the
 * whole instrument model of ggins/physics/instrument.py: scale factor, nonlinearity,
 * misalignment, positions, baseline error, sampling "instant" or "mean" (3-point
 * Gauss-Legendre over the sample interval), bias, white noise, flicker (a sum of
 * Gauss-Markov processes), random walk and quantisation. The noise is a pure function
 * of (seed, term, accelerometer, block), drawn as numpy draws it (ggsensor_random.h).
 */
#ifndef GGSENSOR_CORE_H
#define GGSENSOR_CORE_H

#include <stddef.h>
#include <stdint.h>

#include "ggsensor_random.h"

#define GGS_NREADINGS 18
#define GGS_NKINEMATIC 19          /* r v acc (ECEF), q (w x y z), w dw (body) */
#define GGS_NGRAVITY 3
#define GGS_MAX_ANOMALIES 8
#define GGS_NOISE_BLOCK 4096
#define GGS_MAX_FLICKER 64         /* Gauss-Markov components: tau2/tau1 <= ~1e29 */
#define GGS_MAX_STREAMS (GGS_MAX_FLICKER + 1)
#define GGS_MEAN_NODES 3
#define GGS_SPEC_TAG 0x53504543u   /* "SPEC" */
#define GGS_NOISE_TAG 0x4e4f4953u  /* "NOIS" */

/* The Real parameters, in the order of ggins.physics.sensor.PARAMETERS (the test
 * checks ggs_parameter_name against it). */
enum {
    GGS_DT, GGS_L, GGS_NOISE_PSD, GGS_RESOLUTION,
    GGS_BIAS = 4,                                   /* 18: bias1_x ... bias6_z */
    GGS_OMEGA_E = GGS_BIAS + 18, GGS_MU, GGS_A, GGS_J2, GGS_J3, GGS_J4, GGS_RADIUS,
    GGS_MIN_HEIGHT,
    GGS_ANOMALY = GGS_MIN_HEIGHT + 1,               /* 8 x (lat_deg, lon_deg, depth, mass) */
    GGS_SCALE_FACTOR = GGS_ANOMALY + 4 * GGS_MAX_ANOMALIES,   /* 18 */
    GGS_NONLINEARITY = GGS_SCALE_FACTOR + 18,                 /* 18 */
    GGS_MISALIGNMENT = GGS_NONLINEARITY + 18,                 /* 18 x 2 */
    GGS_POSITION = GGS_MISALIGNMENT + 36,                     /* 18 x 3 */
    GGS_SPEC = GGS_POSITION + 54,                   /* 5: bias scale nonlin misal position */
    GGS_BIAS_INSTABILITY = GGS_SPEC + 5, GGS_FLICKER_TAU1, GGS_FLICKER_TAU2, GGS_RANDOM_WALK,
    GGS_BASELINE_ERROR,
    GGS_NPARAMETERS
};
enum { GGS_POINT_MASS = 0, GGS_ZONAL_EARTH = 1 };   /* the parameter earth */
enum { GGS_INSTANT = 0, GGS_MEAN = 1 };             /* sampling */

/* The gravity field: ggins.physics.gravity.GravityField. */
typedef struct {
    int zonal;                      /* GGS_ZONAL_EARTH or GGS_POINT_MASS */
    double mu, a, J2, J3, J4, radius, omega_e;
    int nanomalies;
    double anomaly_gm[GGS_MAX_ANOMALIES];          /* G·mass [m3/s2] */
    double anomaly_centre[GGS_MAX_ANOMALIES][3];   /* ECEF [m] */
} ggs_field;

/* A random stream being read sample by sample: its generator and where it is. */
typedef struct {
    ggs_pcg64 rng;
    double x;                       /* the coloured stream's value at the cursor */
} ggs_stream;

typedef struct {
    ggs_field field;
    double dt, min_height, L, baseline_error;
    uint64_t seed;
    int sampling;
    /* the deterministic terms in effect (given + drawn), accelerometer a = 3·i + j */
    double bias[18], scale_factor[18], nonlinearity[18], position[18][3];
    double axis[18][3];             /* unit sensitive axes */
    int misaligned, nonlinear, offset;   /* any misalignment, K2, position != 0 */
    /* noise */
    double noise_psd, resolution;
    int nstreams;                   /* coloured streams: flicker components, then the walk */
    int stream_id[GGS_MAX_STREAMS];
    double phi[GGS_MAX_STREAMS], q[GGS_MAX_STREAMS], s0[GGS_MAX_STREAMS];
    /* the white noise cursor: block, normals drawn of it, its generator */
    int64_t white_block, white_drawn;
    ggs_pcg64 white_rng;
    /* the coloured noise cursor: the sample its values are of (-1: none yet) */
    int64_t coloured_at;
    ggs_stream streams[GGS_MAX_STREAMS][18];
} ggs_sensor;

/* The name of Real parameter i (ggins.physics.sensor.PARAMETERS), written into buf when
 * it is not a constant; NULL if there is none. */
#define GGS_NAME_SIZE 32
const char *ggs_parameter_name(int i, char buf[GGS_NAME_SIZE]);
/* Default value of Real parameter i. */
double ggs_parameter_default(int i);

/* sensor.build: a sensor from the parameter values, the Earth model and the random seed.
 * Returns 0, or nonzero with a message naming the parameter in why[0..n). */
int ggs_build(ggs_sensor *s, const double par[GGS_NPARAMETERS], int earth, uint64_t seed,
              int sampling, char *why, size_t n);

/* Sensor.problem: 0 if the kinematic state u can be measured, else nonzero and a
 * message naming the input. */
int ggs_problem(const ggs_sensor *s, const double u[GGS_NKINEMATIC], char *why, size_t n);

/* Sensor.sample / measure: readings (18) [m/s2] and gravity g_e (3) [m/s2] at time t [s]
 * of the kinematic state u (sampling "instant"), or, for sampling "mean", of u at t and
 * nodes[3] the states at t + offset·dt of the quadrature nodes. Returns 0, or nonzero
 * with the message (ggs_problem's, or a non-finite result) and nothing written. */
int ggs_sample(ggs_sensor *s, double t, const double u[GGS_NKINEMATIC],
               const double nodes[][GGS_NKINEMATIC], double readings[GGS_NREADINGS],
               double g[GGS_NGRAVITY], char *why, size_t n);

/* The shortest decimal that reads back as v, written as Python's repr writes a float:
 * positional for decimal exponents -4 ... 15 (with ".0" if whole), else 1.5e-05. */
void ggs_format_double(double v, char *buf, size_t n);

/* sizeof(ggs_sensor), for a caller that allocates it without this header (ctypes). */
size_t ggs_sizeof_sensor(void);

/* The pieces, for the tests: gravitation g' and gravity g (eq. 3) at r_e. */
void ggs_gravitation(const ggs_field *f, const double r[3], double g[3]);
void ggs_gravity(const ggs_field *f, const double r[3], double g[3]);
/* The noise (18) at sample index k >= 0: white + coloured. */
void ggs_noise(ggs_sensor *s, int64_t k, double out[18]);
/* The Gauss-Legendre nodes of sampling "mean": offsets [dt] and weights. */
extern const double GGS_MEAN_OFFSET[GGS_MEAN_NODES], GGS_MEAN_WEIGHT[GGS_MEAN_NODES];

#endif
