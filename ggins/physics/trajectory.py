"""Truth trajectories with exact derivatives.

Each trajectory describes geodetic latitude, longitude, height and the attitude
angles (yaw, pitch, roll) as closed-form functions of time. They are evaluated on
Taylor jets (``ggins.physics.jet``), so the position, Earth-relative velocity, absolute
acceleration of O, attitude, absolute angular rate and angular acceleration all
come out exactly, vectorised over the sample times:

    kin = trajectory.kinematics(t, omega_e)   # t (n,) [s]: a vehicle's kinematic state
    motion = trajectory.motion(t, omega_e)    # = motion_from_kinematics(kin, omega_e)

``motion_from_kinematics`` is the one conversion from a kinematic state (what any
vehicle gives: Earth-relative acceleration, attitude quaternion) to the Motion the
gradiometer needs (absolute acceleration, attitude matrix); the truth and GGSensor
both go through it, so the same kinematics give the same readings bit for bit.

Attitude convention: the local frame n is ENU (east, north, up);
C_nb = Rz(yaw) · Ry(pitch) · Rx(roll), so with all angles zero the body axes are
x east, y north, z up (the paper's equatorial case: x along track, z up, y = z × x).
C_eb = C_en(lat, lon) · C_nb.
"""
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ggins.physics import jet
from ggins.physics.earth import WGS84_A, WGS84_E2
from ggins.physics.rotation import cross, quat_multiply, quat_to_dcm

_ORDER = 3  # ω̇ needs the angles' second derivative; the flight's angles come from velocity


class Motion(NamedTuple):
    """True kinematics at n times (all arrays, leading axis n)."""
    t: np.ndarray        # (n,) [s]
    r_e: np.ndarray      # (n, 3) position of O [m]
    v_e: np.ndarray      # (n, 3) velocity relative to the Earth [m/s]
    a_e: np.ndarray      # (n, 3) absolute (inertial) acceleration of O on E axes [m/s²]
    C_eb: np.ndarray     # (n, 3, 3) body → E
    q_eb: np.ndarray     # (n, 4) the same attitude as a quaternion, continuous in time
    w_b: np.ndarray      # (n, 3) absolute angular rate on body axes [rad/s]
    wdot_b: np.ndarray   # (n, 3) absolute angular acceleration on body axes [rad/s²]


class Kinematics(NamedTuple):
    """A vehicle's kinematic state of O at n times (GGSensor's inputs; leading axis n)."""
    t: np.ndarray        # (n,) [s]
    r_e: np.ndarray      # (n, 3) position of O, ECEF [m]
    v_e: np.ndarray      # (n, 3) velocity relative to the Earth, ECEF axes [m/s]
    acc_e: np.ndarray    # (n, 3) acceleration relative to the Earth, d²r_e/dt² seen in E [m/s²]
    q_eb: np.ndarray     # (n, 4) attitude body → E, unit quaternion, scalar first
    w_b: np.ndarray      # (n, 3) absolute angular rate on body axes [rad/s]
    dw_b: np.ndarray     # (n, 3) absolute angular acceleration on body axes [rad/s²]


def motion_from_kinematics(kin, omega_e):
    """Motion of a Kinematics for an Earth rotating at omega_e [rad/s] about z_E.

    q is normalised (a vehicle's quaternion is unit only to its integration error;
    an unnormalised q would scale C_eb by |q|²) and C_eb is computed from it, so
    the attitude the readings see is the attitude reported.
    """
    q = kin.q_eb / np.linalg.norm(kin.q_eb, axis=-1, keepdims=True)
    we = np.array([0.0, 0.0, omega_e])
    # Absolute acceleration from the Earth-relative one (Coriolis and centripetal terms).
    a_e = kin.acc_e + 2.0 * cross(we, kin.v_e) + cross(we, cross(we, kin.r_e))
    return Motion(kin.t, kin.r_e, kin.v_e, a_e, quat_to_dcm(q), q, kin.w_b, kin.dw_b)


def _rot(axis, angle):
    """Jet of the rotation matrix about a coordinate axis (0, 1, 2) by angle (jet)."""
    s, c = jet.sin_cos(angle)
    one, zero = c * 0.0 + 1.0, c * 0.0
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m = [[zero, zero, zero] for _ in range(3)]
    m[axis][axis] = one
    m[i][i], m[i][j], m[j][i], m[j][j] = c, -s, s, c
    return jet.stack([jet.stack(row) for row in m], axis=-2)


_Q_ENU0 = np.array([0.5, 0.5, 0.5, 0.5])  # ENU at lat = lon = 0 → E: x→y, y→z, z→x


def _quaternion(lat, lon, yaw, pitch, roll):
    """q_eb = q_z(lon) ⊗ q_y(−lat) ⊗ q_enu0 ⊗ q_z(yaw) ⊗ q_y(pitch) ⊗ q_x(roll).

    Built from half-angles of continuous angles, so q never jumps sign (a matrix →
    quaternion conversion would, every time q_w crosses zero on a tumbling body).
    """
    def axis_quat(angle, axis):
        half = 0.5 * angle.c[0]
        q = np.zeros(half.shape + (4,))
        q[..., 0], q[..., 1 + axis] = np.cos(half), np.sin(half)
        return q

    q = quat_multiply(axis_quat(lon, 2), axis_quat(-lat, 1))
    q = quat_multiply(q, _Q_ENU0)
    for angle, axis in ((yaw, 2), (pitch, 1), (roll, 0)):
        q = quat_multiply(q, axis_quat(angle, axis))
    return q


def _geodetic(lat, lon, h, a, e2):
    """Jets of r_e from geodetic jets, and of C_en (ENU → E)."""
    sl, cl = jet.sin_cos(lat)
    so, co = jet.sin_cos(lon)
    n = a / jet.sqrt(1.0 - e2 * sl * sl)
    r = jet.stack([(n + h) * cl * co, (n + h) * cl * so, (n * (1.0 - e2) + h) * sl])
    zero = cl * 0.0
    east = [-so, co, zero]
    north = [-sl * co, -sl * so, cl]
    up = [cl * co, cl * so, sl]
    C_en = jet.stack([jet.stack([east[k], north[k], up[k]]) for k in range(3)], axis=-2)
    return r, C_en


class Trajectory:
    """Base: subclasses give `path(t) -> (lat, lon, h, yaw, pitch, roll)` as jets
    (radians and metres) and may set the reference ellipsoid (a, e2)."""

    ellipsoid = (WGS84_A, WGS84_E2)

    def path(self, t):
        raise NotImplementedError

    def kinematics(self, t, omega_e):
        """Exact Kinematics at times t (n,) [s] for an Earth rotating at omega_e [rad/s]
        (ω_b is absolute, so it depends on omega_e)."""
        t = np.atleast_1d(np.asarray(t, float))
        lat, lon, h, yaw, pitch, roll = self.path(jet.Jet.time(t, _ORDER))
        r, C_en = _geodetic(lat, lon, h, *self.ellipsoid)
        C = jet.matmul(C_en, jet.matmul(_rot(2, yaw), jet.matmul(_rot(1, pitch), _rot(0, roll))))
        we = np.array([0.0, 0.0, omega_e])
        # Ω_rel = C_ebᵀ Ċ_eb (rate relative to E); absolute ω_b = ω_rel + C_ebᵀ ω_e.
        Crel = jet.matmul(jet.transpose(jet.Jet(C.c[:-1])), C.diff())
        w = jet.stack([Crel[..., 2, 1], Crel[..., 0, 2], Crel[..., 1, 0]])
        w = w + jet.Jet(np.einsum("k...ji,j->k...i", C.c[:-1], we))
        return Kinematics(t, r.c[0], r.derivative(1), r.derivative(2),
                          _quaternion(lat, lon, yaw, pitch, roll), w.c[0], w.derivative(1))

    def motion(self, t, omega_e):
        """Exact Motion at times t (n,) [s] for an Earth rotating at omega_e [rad/s]."""
        return motion_from_kinematics(self.kinematics(t, omega_e), omega_e)


def _zero(t):
    return t * 0.0


@dataclass(frozen=True)
class EquatorialCruise(Trajectory):
    """The paper's case: constant speed [m/s] eastward along the equator of a sphere
    of the given radius [m] at zero height; body x along track, z up, y = z × x.
    On a non-rotating Earth ω_b = [0, speed/radius, 0]."""
    speed: float = 100.0
    radius: float = 6371e3

    @property
    def ellipsoid(self):
        return (self.radius, 0.0)

    def path(self, t):
        z = _zero(t)
        return z, t * (self.speed / self.radius), z, z, z, z


@dataclass(frozen=True)
class Stationary(Trajectory):
    """At rest on the rotating Earth at a geodetic position and fixed attitude."""
    lat_deg: float = 45.0
    lon_deg: float = 10.0
    h: float = 100.0
    yaw_deg: float = 30.0
    pitch_deg: float = 2.0
    roll_deg: float = -1.0

    def path(self, t):
        z = _zero(t)
        return tuple(z + v for v in (math.radians(self.lat_deg), math.radians(self.lon_deg), self.h,
                                      math.radians(self.yaw_deg), math.radians(self.pitch_deg),
                                      math.radians(self.roll_deg)))


def _local_to_geodetic(tr, east, north):
    """(lat, lon) [rad] of the local east, north [m] (jets) of a trajectory ``tr`` about
    its lat0_deg/lon0_deg at its height h0, through the meridian and prime-vertical radii
    at lat0 (the local linearisation Flight and Loiter fly in)."""
    a, e2 = tr.ellipsoid
    lat0 = math.radians(tr.lat0_deg)
    m = a * (1 - e2) / (1 - e2 * math.sin(lat0) ** 2) ** 1.5     # meridian radius
    n = a / math.sqrt(1 - e2 * math.sin(lat0) ** 2)               # prime-vertical radius
    lat = north / (m + tr.h0) + lat0
    lon = east / ((n + tr.h0) * math.cos(lat0)) + math.radians(tr.lon0_deg)
    return lat, lon


def _along_velocity(tr, t, east, north, h):
    """(yaw, pitch, roll): flying along the velocity (in the local ENU linearisation) plus
    the wobble of ``tr`` (wobble_deg on all three axes, period wobble_period)."""
    ve, vn, vu = east.diff(), north.diff(), h.diff()
    wob = math.radians(tr.wobble_deg)
    k = 2 * math.pi / tr.wobble_period
    # The angles from velocities are one order short; the missing top coefficient
    # only reaches derivatives of ω above the first, which Motion does not report.
    pad = lambda x: jet.Jet(np.concatenate([x.c, np.zeros_like(x.c[:1])]))  # noqa: E731
    yaw = pad(jet.atan2(vn, ve)) + jet.sin(t * k) * wob
    pitch = pad(-jet.atan2(vu, jet.sqrt(ve * ve + vn * vn))) + jet.sin(t * (1.3 * k) + 0.7) * wob
    roll = jet.sin(t * (0.8 * k) + 1.9) * wob
    return yaw, pitch, roll


@dataclass(frozen=True)
class Flight(Trajectory):
    """A manoeuvring flight: cruise at about `speed` [m/s] on heading `course_deg`
    (from east, counter-clockwise), with S-turns of amplitude `weave` [m] and
    period `weave_period` [s], altitude changes of ±`climb` [m] over
    `climb_period` [s], and an attitude wobble of `wobble_deg` on all three axes
    on top of flying along the velocity vector."""
    lat0_deg: float = 45.0
    lon0_deg: float = 10.0
    h0: float = 3000.0
    speed: float = 250.0
    course_deg: float = 30.0
    weave: float = 4000.0
    weave_period: float = 240.0
    climb: float = 500.0
    climb_period: float = 300.0
    wobble_deg: float = 3.0
    wobble_period: float = 7.0

    def path(self, t):
        c = math.radians(self.course_deg)
        along = t * self.speed
        across = jet.sin(t * (2 * math.pi / self.weave_period)) * self.weave
        east = along * math.cos(c) - across * math.sin(c)
        north = along * math.sin(c) + across * math.cos(c)
        lat, lon = _local_to_geodetic(self, east, north)
        h = (1.0 - jet.cos(t * (2 * math.pi / self.climb_period))) * self.climb + self.h0
        return (lat, lon, h, *_along_velocity(self, t, east, north, h))


@dataclass(frozen=True)
class Loiter(Trajectory):
    """A survey circuit that stays over one region: circles of `radius` [m] flown at
    about `speed` [m/s] counter-clockwise, whose centre itself circles lat0/lon0 [deg]
    at `drift` [m] once per `drift_period` [s] (so that hours of flight cover an
    annulus, not one line), at height h0 [m] ± `climb` [m] over `climb_period` [s],
    along the velocity with the wobble of ``Flight``."""
    lat0_deg: float = 45.0
    lon0_deg: float = 10.0
    h0: float = 1000.0
    speed: float = 200.0
    radius: float = 8000.0
    drift: float = 6000.0
    drift_period: float = 3600.0
    climb: float = 25.0
    climb_period: float = 300.0
    wobble_deg: float = 3.0
    wobble_period: float = 7.0

    def path(self, t):
        turn = t * (self.speed / self.radius)
        drift = t * (2 * math.pi / self.drift_period)
        east = jet.cos(turn) * self.radius + jet.cos(drift) * self.drift
        north = jet.sin(turn) * self.radius + jet.sin(drift) * self.drift
        lat, lon = _local_to_geodetic(self, east, north)
        h = (1.0 - jet.cos(t * (2 * math.pi / self.climb_period))) * self.climb + self.h0
        return (lat, lon, h, *_along_velocity(self, t, east, north, h))


@dataclass(frozen=True)
class Tumbling(Trajectory):
    """A body tumbling at |ω| ~ `rate` [rad/s] with angular accelerations of a few
    rad/s², drifting east at `speed` [m/s] from a geodetic position."""
    lat_deg: float = 30.0
    lon_deg: float = -20.0
    h: float = 1000.0
    speed: float = 20.0
    rate: float = 1.0

    def path(self, t):
        a, e2 = self.ellipsoid
        lat0 = math.radians(self.lat_deg)
        n = a / math.sqrt(1 - e2 * math.sin(lat0) ** 2)
        z = _zero(t)
        w = self.rate
        lon = t * (self.speed / ((n + self.h) * math.cos(lat0))) + math.radians(self.lon_deg)
        yaw = t * (0.5 * w) + jet.sin(t * (1.3 * w)) * 0.5
        pitch = jet.sin(t * (0.9 * w) + 0.3) * 0.5
        roll = t * (0.4 * w) + jet.sin(t * (1.7 * w) + 1.0) * 0.5
        return z + lat0, lon, z + self.h, yaw, pitch, roll
