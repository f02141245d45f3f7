"""A 6-DoF rigid-body vehicle over a rotating J2 Earth, integrated by fixed-step RK4.

This is a user's vehicle model, written without ggins: its own constants, gravity,
rotations and integrator, plain Python floats. It outputs exactly what GGSensor
takes in (``OUTPUT_NAMES``): the kinematic state of the vehicle's reference point O.

State (13): r (ECEF position [m]), v (velocity relative to the Earth, ECEF axes
[m/s]), q (attitude body → ECEF, unit quaternion, scalar first), w (absolute angular
rate, body axes [rad/s]). Equations, with Ω = (0, 0, ω_e):

    ṙ = v
    v̇ = g'(r) + C_eb F_b / m − 2 Ω×v − Ω×(Ω×r)      rotating-frame Newton
    q̇ = ½ q ⊗ (0, w − C_be Ω)                         attitude relative to the Earth
    J ẇ = τ − w × J w                                  Euler's equations, absolute rate

Commanded force and torque (a scripted manoeuvre): the autopilot asks, through
its own gravity model, for the force that gives the acceleration a_cmd(t) (turns
and climbs as sinusoids on the local east, north, up axes at O); the torque is a
sum of sinusoids on the body axes plus damping of the rate relative to the Earth.

The outputs ``acc`` and ``dw`` are v̇ and ẇ of the equations above at the state
and time of the output: exact derivatives of the continuous model at the numerical
state. How well they are the derivatives of the output sequence ``v``, ``w`` is
the integrator's accuracy: RK4's error, O(h⁴) in the sub-step h.
"""
import math

# WGS-84 (NIMA TR8350.2, 2000): semi-major axis, flattening, GM, J2 (from C̄20), Earth rate.
A = 6378137.0                    # [m], table 3.1
F = 1.0 / 298.257223563          # table 3.1
GM = 3.986004418e14              # [m³/s²], table 3.1
J2 = 1.082629821313e-3           # -sqrt(5)·C̄20, C̄20 = -0.484166774985e-3, table 3.2
OMEGA = 7.292115e-5              # [rad/s], table 3.1
E2 = F * (2.0 - F)

#: The vehicle's outputs, in order: GGSensor's inputs.
OUTPUT_NAMES = ("r_x", "r_y", "r_z", "v_x", "v_y", "v_z", "acc_x", "acc_y", "acc_z",
                "q_w", "q_x", "q_y", "q_z", "w_x", "w_y", "w_z", "dw_x", "dw_y", "dw_z")


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def rotate(q, x):
    """q ⊗ (0, x) ⊗ q* for a unit q: body → ECEF."""
    w, qv = q[0], q[1:]
    t = cross(qv, x)
    t = (2 * t[0], 2 * t[1], 2 * t[2])
    u = cross(qv, t)
    return (x[0] + w * t[0] + u[0], x[1] + w * t[1] + u[1], x[2] + w * t[2] + u[2])


def rotate_back(q, x):
    """ECEF → body: the rotation by the conjugate of q."""
    return rotate((q[0], -q[1], -q[2], -q[3]), x)


def gravitation(r):
    """J2 attraction [m/s²] at r (ECEF [m]): the gradient of μ/r [1 − J2 (a/r)² P2(z/r)]."""
    x, y, z = r
    r2 = x * x + y * y + z * z
    rn = math.sqrt(r2)
    k = 1.5 * J2 * A * A / r2
    s2 = z * z / r2
    c = -GM / (r2 * rn)
    cxy = c * (1.0 + k * (1.0 - 5.0 * s2))
    return (cxy * x, cxy * y, c * (1.0 + k * (3.0 - 5.0 * s2)) * z)


def geodetic_to_ecef(lat, lon, h):
    n = A / math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
    return ((n + h) * math.cos(lat) * math.cos(lon), (n + h) * math.cos(lat) * math.sin(lon),
            (n * (1.0 - E2) + h) * math.sin(lat))


def local_axes(r):
    """Geocentric east, north, up unit vectors at r (ECEF)."""
    rn = math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2)
    up = (r[0] / rn, r[1] / rn, r[2] / rn)
    p = math.hypot(r[0], r[1])
    east = (-r[1] / p, r[0] / p, 0.0)
    return east, cross(up, east), up


def matrix_to_quaternion(m):
    """Rotation matrix (rows) → unit quaternion, scalar first (Shepperd)."""
    tr = m[0][0] + m[1][1] + m[2][2]
    d = max((tr, 0), (m[0][0], 1), (m[1][1], 2), (m[2][2], 3))[1]
    if d == 0:
        q = (1 + tr, m[2][1] - m[1][2], m[0][2] - m[2][0], m[1][0] - m[0][1])
    elif d == 1:
        q = (m[2][1] - m[1][2], 1 + 2 * m[0][0] - tr, m[0][1] + m[1][0], m[0][2] + m[2][0])
    elif d == 2:
        q = (m[0][2] - m[2][0], m[0][1] + m[1][0], 1 + 2 * m[1][1] - tr, m[1][2] + m[2][1])
    else:
        q = (m[1][0] - m[0][1], m[0][2] + m[2][0], m[1][2] + m[2][1], 1 + 2 * m[2][2] - tr)
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)


class RigidBody:
    """The vehicle: parameters, state, derivatives and the RK4 integrator.

    lat0_deg, lon0_deg [deg], h0 [m]: start (geodetic, WGS-84); speed [m/s] and
    heading_deg (from east, counter-clockwise) of the start velocity, level; body
    axes x forward, y left, z up at the start. mass [kg], inertia (Jx, Jy, Jz)
    [kg m²] (principal axes along the body axes), damping [N m s]. agility scales
    the manoeuvre (0: straight, unforced flight at rest in attitude).
    """

    def __init__(self, lat0_deg=45.0, lon0_deg=10.0, h0=3000.0, speed=200.0, heading_deg=30.0,
                 mass=500.0, inertia=(400.0, 700.0, 900.0), damping=150.0, agility=1.0):
        self.mass, self.J, self.damping, self.agility = mass, tuple(inertia), damping, agility
        lat, lon, yaw = math.radians(lat0_deg), math.radians(lon0_deg), math.radians(heading_deg)
        r = geodetic_to_ecef(lat, lon, h0)
        # geodetic east, north, up at the start; body x along the heading, z up
        e = (-math.sin(lon), math.cos(lon), 0.0)
        n = (-math.sin(lat) * math.cos(lon), -math.sin(lat) * math.sin(lon), math.cos(lat))
        u = cross(e, n)
        fwd = tuple(math.cos(yaw) * a + math.sin(yaw) * b for a, b in zip(e, n))
        left = cross(u, fwd)
        q = matrix_to_quaternion([[fwd[i], left[i], u[i]] for i in range(3)])   # columns: body axes
        v = tuple(speed * c for c in fwd)
        w = rotate_back(q, (0.0, 0.0, OMEGA))      # at rest relative to the Earth
        self.t, self.x = 0.0, (*r, *v, *q, *w)

    # -- the model ---------------------------------------------------------------
    def command(self, t, r, q, w):
        """(force on body axes [N], torque on body axes [N m]) at time t [s]."""
        s = self.agility
        east, north, up = local_axes(r)
        a_cmd = [s * (1.5 * math.sin(0.157 * t) * e + 1.0 * math.sin(0.114 * t + 1.0) * nn
                      + 0.3 * math.sin(0.09 * t + 2.0) * uu) for e, nn, uu in zip(east, north, up)]
        g = gravitation(r)
        cen = cross((0.0, 0.0, OMEGA), cross((0.0, 0.0, OMEGA), r))
        f_e = [self.mass * (a - gi + ci) for a, gi, ci in zip(a_cmd, g, cen)]
        w_rel = [wi - oi for wi, oi in zip(w, rotate_back(q, (0.0, 0.0, OMEGA)))]
        tau = (s * 120.0 * math.sin(1.3 * t) - self.damping * w_rel[0],
               s * 200.0 * math.sin(0.9 * t + 0.5) - self.damping * w_rel[1],
               s * 160.0 * math.sin(0.7 * t + 1.2) + s * 80.0 * math.sin(2.1 * t) - self.damping * w_rel[2])
        return rotate_back(q, f_e), tau

    def derivatives(self, t, x):
        """ẋ (13) at time t [s] and state x: (ṙ, v̇, q̇, ẇ)."""
        r, v, q, w = x[0:3], x[3:6], x[6:10], x[10:13]
        f_b, tau = self.command(t, r, q, w)
        g = gravitation(r)
        om = (0.0, 0.0, OMEGA)
        cor, cen = cross(om, v), cross(om, cross(om, r))
        f_e = rotate(q, f_b)
        acc = tuple(g[i] + f_e[i] / self.mass - 2.0 * cor[i] - cen[i] for i in range(3))
        Jw = tuple(j * wi for j, wi in zip(self.J, w))
        gyro = cross(w, Jw)
        dw = tuple((tau[i] - gyro[i]) / self.J[i] for i in range(3))
        wr = [wi - oi for wi, oi in zip(w, rotate_back(q, om))]
        qw, qx, qy, qz = q
        dq = (0.5 * (-qx * wr[0] - qy * wr[1] - qz * wr[2]),
              0.5 * (qw * wr[0] + qy * wr[2] - qz * wr[1]),
              0.5 * (qw * wr[1] - qx * wr[2] + qz * wr[0]),
              0.5 * (qw * wr[2] + qx * wr[1] - qy * wr[0]))
        return (*v, *acc, *dq, *dw)

    def outputs(self):
        """The 19 outputs (OUTPUT_NAMES) at the current time."""
        d = self.derivatives(self.t, self.x)
        x = self.x
        return (*x[0:6], *d[3:6], *x[6:10], *x[10:13], *d[10:13])

    def advance(self, t0, h, substeps):
        """Integrate from t0 over h [s] by `substeps` classical RK4 steps; q is renormalised
        after each (a unit quaternion is part of the model, not of RK4)."""
        dt = h / substeps
        x = self.x
        for i in range(substeps):
            t = t0 + i * dt
            k1 = self.derivatives(t, x)
            k2 = self.derivatives(t + 0.5 * dt, [a + 0.5 * dt * b for a, b in zip(x, k1)])
            k3 = self.derivatives(t + 0.5 * dt, [a + 0.5 * dt * b for a, b in zip(x, k2)])
            k4 = self.derivatives(t + dt, [a + dt * b for a, b in zip(x, k3)])
            x = [a + dt / 6.0 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]
            n = math.sqrt(x[6] ** 2 + x[7] ** 2 + x[8] ** 2 + x[9] ** 2)
            x[6:10] = [c / n for c in x[6:10]]
        self.t, self.x = t0 + h, tuple(x)
