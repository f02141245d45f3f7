"""The gradiometer driven by a kinematic state: a vehicle's state of O → the 18 readings.

The one path from kinematics to readings, for the truth (``ggins.physics.truth``, every
sample of a trajectory) and for GGSensor (one sample of any vehicle at a time):

    kinematics ──motion_from_kinematics──▶ Motion ──Gradiometer.readings──▶ readings

``ggins.physics.trajectory.motion_from_kinematics`` turns the Earth-relative acceleration
into the absolute one and the quaternion into C_eb; ``Gradiometer.readings`` is
Tsai (1998) eq. 6 at each triad's own position, with the instrument errors and
noise that is a pure function of (seed, sample index k = round(t/dt)). The same
kinematics therefore give the same readings in both, bit for bit.

Also here, as data, GGSensor's interface: the input names and units, the
parameters with their defaults, units and descriptions, the builder of a Sensor
from flat parameter values (:func:`build`) and its inverse for a field and a
gradiometer (:func:`parameters_of`), so that the slave script only moves values
and a master can configure the FMU from a scenario.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ggins import INPUT_NAMES
from ggins.physics.earth import OMEGA_E, WGS84_A, WGS84_GM, WGS84_J2, WGS84_J3, WGS84_J4
from ggins.physics import instrument
from ggins.physics.gradiometer import Gradiometer
from ggins.physics.gravity import BuriedMass, GravityField, PointMass, ZonalEarth
from ggins.physics.trajectory import Kinematics, motion_from_kinematics

#: The kinematic inputs, in order: (name prefix, unit, what), each a vector on axes x y z
#: (the quaternion: w x y z).
KINEMATIC_GROUPS = (
    ("r", "m", "position of the gradiometer centre O, ECEF"),
    ("v", "m/s", "velocity of O relative to the Earth, ECEF axes"),
    ("acc", "m/s2", "acceleration of O relative to the Earth, d2r/dt2 seen in ECEF"),
    ("q", "1", "attitude quaternion body->ECEF, scalar first, unit"),
    ("w", "rad/s", "absolute angular rate of the body, body axes"),
    ("dw", "rad/s2", "absolute angular acceleration of the body, body axes"),
)
#: The 19 kinematic input names, in order (the layout of ``u`` below).
KINEMATIC_NAMES = tuple(f"{p}_{a}" for p, _, _ in KINEMATIC_GROUPS
                        for a in ("wxyz" if p == "q" else "xyz"))
#: Gravity output names (gravity incl. centrifugal at O, ECEF axes [m/s²]).
GRAVITY_NAMES = ("g_x", "g_y", "g_z")

QUATERNION_TOLERANCE = 1e-6   # |q| must be 1 to this (as GGNavigator's q0); q is then normalised
MIN_HEIGHT = -11000.0         # [m] default floor: below the deepest ocean (Challenger Deep ~10.9 km)
MAX_ANOMALIES = 8             # buried-mass anomalies a GGSensor can hold
EARTH_MODELS = {"ZonalEarth": ZonalEarth, "PointMass": PointMass}
DEFAULT_EARTH = "ZonalEarth"


class InputError(ValueError):
    """A kinematic state the sensor cannot measure (the message names the input)."""


class Parameter(NamedTuple):
    """One Real parameter of GGSensor: name, default, unit (ggins.fmi.variables.UNITS), description."""
    name: str
    default: float
    unit: str
    description: str


def _parameters():
    P = Parameter
    out = [
        P("dt", 0.01, "s", "instrument sample interval [s], > 0: sets the noise sigma = "
          "noise_psd/sqrt(dt) and the sample index k = round(t/dt) that seeds the noise; "
          "the communication step must equal it"),
        P("L", 0.1, "m", "gradiometer baseline: distance between the two triads of a pair [m], > 0"),
        P("noise_psd", 0.0, "m/s2/Hz0.5", "white noise of every accelerometer, root two-sided "
          "PSD [m/s2/sqrt(Hz)], >= 0; 0: off"),
        P("resolution", 0.0, "m/s2", "quantisation step of the readings [m/s2], >= 0; 0: off"),
        *(P("bias" + n[1:], 0.0, "m/s2", f"bias of channel {n} [m/s2]") for n in INPUT_NAMES),
        P("omega_e", OMEGA_E, "rad/s", "Earth rotation rate about ECEF z [rad/s]"),
        P("mu", WGS84_GM, "m3/s2", "GM of the Earth [m3/s2], > 0"),
        P("a", WGS84_A, "m", "reference radius of the zonal harmonics [m], > 0 (ZonalEarth)"),
        P("J2", WGS84_J2, "1", "zonal harmonic J2 (ZonalEarth)"),
        P("J3", WGS84_J3, "1", "zonal harmonic J3 (ZonalEarth)"),
        P("J4", WGS84_J4, "1", "zonal harmonic J4 (ZonalEarth)"),
        P("radius", PointMass.radius, "m", "radius of the spherical Earth [m], > 0 (PointMass)"),
        P("min_height", MIN_HEIGHT, "m", "lowest height of O above the reference surface "
          "(WGS-84 ellipsoid, or the sphere) [m]: lower is inside the Earth and refused"),
    ]
    for i in range(1, MAX_ANOMALIES + 1):
        out += [
            P(f"anomaly{i}_lat_deg", 0.0, "deg", f"buried mass {i}: geodetic latitude [deg]"),
            P(f"anomaly{i}_lon_deg", 0.0, "deg", f"buried mass {i}: longitude [deg]"),
            P(f"anomaly{i}_depth", 1000.0, "m", f"buried mass {i}: depth below the reference "
              "surface [m], > 0"),
            P(f"anomaly{i}_mass", 0.0, "kg", f"buried mass {i}: mass [kg]; 0: none"),
        ]
    # The rest of the instrument (ggins.physics.instrument), after every older parameter
    # so that their value references stay.
    defaults = instrument.to_flat(instrument.InstrumentErrors())
    for term in instrument.TERMS[1:]:
        out += [P(n, 0.0, term.unit, instrument.flat_description(term, n))
                for n in instrument.flat_names(term)]
    out += [P(n, defaults[n], unit, text) for n, unit, text in instrument.SCALARS
            if n not in ("noise_psd", "resolution")]
    return tuple(out)


#: GGSensor's Real parameters. Besides them: String ``earth`` (a key of EARTH_MODELS,
#: default DEFAULT_EARTH) and Integer ``seed`` (noise seed, >= 0, default 0).
PARAMETERS = _parameters()
DEFAULTS = {p.name: p.default for p in PARAMETERS}


def measure(kin, field, gradiometer, dt, nodes=()):
    """Readings (n, 18) [m/s²], Motion and gravity g_e (n, 3) [m/s², incl. centrifugal,
    ECEF] of a Kinematics of n samples; dt [s] is the sample interval (noise σ, and
    the sample index k = round(t/dt) that seeds the noise). nodes: for sampling "mean",
    the Kinematics at the quadrature nodes (ggins.physics.instrument.MEAN_NODES)."""
    m = motion_from_kinematics(kin, field.omega_e)
    k = np.rint(m.t / dt).astype(np.int64)
    node_motions = [motion_from_kinematics(n, field.omega_e) for n in nodes]
    readings = gradiometer.readings(m, field, dt, k, node_motions)   # eq. 6 at every point
    g_e, _ = field.gravity(m.r_e, gradient=False)             # eq. 3: g = g' − ω_e×(ω_e×r)
    return readings, m, g_e


class Sensor:
    """A gradiometer in a gravity field, measuring one kinematic state at a time.

    field: GravityField; gradiometer: Gradiometer; dt [s]: sample interval;
    min_height [m]: a position lower than this below the field's reference surface
    (``field.base.height``) is inside the Earth, where a field model of masses all
    below O does not hold, and is refused.
    """

    def __init__(self, field, gradiometer, dt, min_height=MIN_HEIGHT):
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"sample interval dt = {dt!r} s: must be > 0")
        if not math.isfinite(min_height):
            raise ValueError(f"min_height = {min_height!r} m: must be finite")
        self.field, self.gradiometer, self.dt = field, gradiometer, float(dt)
        self.min_height = float(min_height)

    def problem(self, u):
        """None, or a message naming what makes the kinematic state u (19 floats,
        KINEMATIC_NAMES order) unusable: a non-finite value, a quaternion that is
        not unit to QUATERNION_TOLERANCE, a position inside the Earth."""
        bad = [f"{n} = {x!r}" for n, x in zip(KINEMATIC_NAMES, u) if not math.isfinite(x)]
        if bad:
            return "input not finite: " + ", ".join(bad)
        qw, qx, qy, qz = u[9:13]
        norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if not abs(norm - 1.0) <= QUATERNION_TOLERANCE:
            return (f"input quaternion q_w q_x q_y q_z = {qw!r} {qx!r} {qy!r} {qz!r} is not unit "
                    f"(|q| = {norm!r}; tolerance {QUATERNION_TOLERANCE:g})")
        try:
            h = self.field.base.height(*u[0:3])
        except (ValueError, ArithmeticError):     # a math domain error far out of range
            h = math.nan
        if math.isnan(h):
            return (f"input position r_x r_y r_z = {u[0]!r} {u[1]!r} {u[2]!r} m has no height "
                    "above the reference surface (out of any physical range)")
        if not h >= self.min_height:
            return (f"input position r_x r_y r_z = {u[0]!r} {u[1]!r} {u[2]!r} m is inside the "
                    f"Earth: {h!r} m above the reference surface, below min_height = "
                    f"{self.min_height!r} m")
        return None

    def sample(self, t, u):
        """(readings (18,) [m/s²], g_e (3,) [m/s²]) at time t [s] of the kinematic state
        u (19 floats, KINEMATIC_NAMES order); InputError (naming the input) if u is
        unusable."""
        problem = self.problem(u)
        if problem is not None:
            raise InputError(problem)
        a = np.asarray(u, float)[None, :]
        kin = Kinematics(np.array([float(t)]), a[:, 0:3], a[:, 3:6], a[:, 6:9], a[:, 9:13],
                         a[:, 13:16], a[:, 16:19])
        readings, _, g_e = measure(kin, self.field, self.gradiometer, self.dt)
        return readings[0], g_e[0]


#: The ranges outside which no sample can be finite or the field model does not hold:
#: (parameter name or name prefix, lo, hi, unit), each on |value|, every parameter a
#: prefix names checked. The native GGSensor holds the same table (native/
#: ggsensor_core.c, RANGES; native/README.md lists it). The bounds are chosen, not
#: instrument data: decades beyond any Earth model (WGS-84: GM 3.986e14 m3/s2,
#: a 6378137 m, J2 1.08e-3; NIMA TR8350.2) and any instrument of docs/instrument.md, yet
#: far from the overflow of the products a sample forms.
PARAMETER_RANGES = (
    ("dt", 1e-6, 1e3, "s"), ("L", 1e-6, 1e3, "m"),
    ("noise_psd", 0.0, 1e3, "m/s2/Hz0.5"), ("resolution", 0.0, 1e3, "m/s2"),
    ("bias", 0.0, 1e3, "m/s2"), ("omega_e", 0.0, 1e-3, "rad/s"),
    ("mu", 1e10, 1e16, "m3/s2"), ("a", 1e6, 1e8, "m"),
    ("J2", 0.0, 1.0, "1"), ("J3", 0.0, 1.0, "1"), ("J4", 0.0, 1.0, "1"),
    ("radius", 1e6, 1e8, "m"), ("min_height", 0.0, 1e6, "m"),
    ("scale_factor", 0.0, 1.0, "1"), ("nonlinearity", 0.0, 1.0, "s2/m"),
    ("misalignment", 0.0, 1.0, "rad"), ("position", 0.0, 1e3, "m"),
    ("spec_bias", 0.0, 1e3, "m/s2"), ("spec_scale_factor", 0.0, 1.0, "1"),
    ("spec_nonlinearity", 0.0, 1.0, "s2/m"), ("spec_misalignment", 0.0, 1.0, "rad"),
    ("spec_position", 0.0, 1e3, "m"), ("bias_instability", 0.0, 1e3, "m/s2"),
    ("flicker_tau1", 1e-6, 1e12, "s"), ("flicker_tau2", 1e-6, 1e12, "s"),
    ("random_walk", 0.0, 1e3, "m/s2/s0.5"), ("baseline_error", 0.0, 1e3, "m"),
)
#: A buried mass (one of mass ≠ 0): |mass| ≤ 1e22 kg, depth ≤ 1e6 m.
ANOMALY_RANGES = (("mass", 1e22, "kg"), ("depth", 1e6, "m"))


def _range_row(name):
    """The PARAMETER_RANGES row of a parameter: its own name, else the longest prefix
    that names a per-accelerometer block (bias1_x, scale_factor1_x_…), else None."""
    rows = {r[0]: r for r in PARAMETER_RANGES}
    if name in rows:
        return rows[name]
    blocks = [r for r in PARAMETER_RANGES if name.startswith(r[0]) and name[len(r[0])].isdigit()]
    return max(blocks, key=lambda r: len(r[0]), default=None)


#: Each Real parameter's range row (None: checked elsewhere, e.g. a buried mass's place).
_RANGE_OF = {p.name: _range_row(p.name) for p in PARAMETERS}


def parameter_problem(p) -> str | None:
    """None if the finite parameters {name: value} (every one of PARAMETERS) are inside
    PARAMETER_RANGES and ANOMALY_RANGES, else a message naming the first that is not."""
    for name, x in p.items():
        row = _RANGE_OF.get(name)
        if row is not None and not row[1] <= abs(x) <= row[2]:
            _, lo, hi, unit = row
            return (f"parameter {name} = {x!r} {unit}: |{name}| must be in [{lo!r}, {hi!r}] "
                    f"{unit} (no sample could be finite outside it)")
    for i in range(1, MAX_ANOMALIES + 1):
        if p[f"anomaly{i}_mass"] == 0.0:
            continue
        for key, hi, unit in ANOMALY_RANGES:
            x = p[f"anomaly{i}_{key}"]
            if not abs(x) <= hi:
                return f"parameter anomaly{i}_{key} = {x!r} {unit}: must be <= {hi!r} {unit} in size"
    return None


def build(p, earth=DEFAULT_EARTH, seed=0):
    """Sensor from GGSensor's parameter values p {name: value} (PARAMETERS names; a
    missing name takes its default), the Earth model name and the noise seed.
    ValueError naming the parameter if any is invalid."""
    unknown = sorted(set(p) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"unknown parameters: {', '.join(unknown)}")
    p = {**DEFAULTS, **p}
    bad = [f"{k} = {x!r}" for k, x in p.items() if not math.isfinite(x)]
    if bad:
        raise ValueError("parameters not finite: " + ", ".join(bad))
    if earth not in EARTH_MODELS:
        raise ValueError(f"parameter earth = {earth!r}: expected one of "
                         f"{', '.join(EARTH_MODELS)}")
    if not (isinstance(seed, int) and 0 <= seed < 2**63):
        raise ValueError(f"parameter seed = {seed!r}: expected an integer >= 0")
    for name in ("dt", "L", "mu", "a", "radius"):
        if not p[name] > 0:
            raise ValueError(f"parameter {name} = {p[name]!r}: must be > 0")
    problem = parameter_problem(p)
    if problem is not None:
        raise ValueError(problem)
    base = (ZonalEarth(p["mu"], p["a"], p["J2"], p["J3"], p["J4"]) if earth == "ZonalEarth"
            else PointMass(p["mu"], p["radius"]))
    anomalies = []
    for i in range(1, MAX_ANOMALIES + 1):
        lat, lon, depth, mass = (p[f"anomaly{i}_{k}"] for k in ("lat_deg", "lon_deg", "depth", "mass"))
        if mass == 0.0:
            continue
        if not abs(lat) <= 90.0:
            raise ValueError(f"parameter anomaly{i}_lat_deg = {lat!r}: must be in [-90, 90]")
        if not depth > 0:
            raise ValueError(f"parameter anomaly{i}_depth = {depth!r} m: a buried mass needs "
                             "a depth > 0")
        anomalies.append(BuriedMass(lat, lon, depth, mass))
    try:
        errors = instrument.from_flat(p, seed=seed)
    except ValueError as exc:
        raise ValueError(f"parameter {exc}") from None
    field = GravityField(base, tuple(anomalies), p["omega_e"])
    return Sensor(field, Gradiometer(p["L"], errors), p["dt"], p["min_height"])


def parameters_of(field, gradiometer, dt, min_height=MIN_HEIGHT):
    """(Real parameter values {name: value}, earth, seed) of GGSensor for a GravityField,
    a Gradiometer and a sample interval dt [s]: the inverse of :func:`build`.
    ValueError if the sensor cannot represent them (another Earth model, more than
    MAX_ANOMALIES anomalies, sampling "mean")."""
    base, e = field.base, gradiometer.errors
    earth = next((k for k, cls in EARTH_MODELS.items() if type(base) is cls), None)
    if earth is None:
        raise ValueError(f"GGSensor has no Earth model {type(base).__name__}")
    if len(field.anomalies) > MAX_ANOMALIES:
        raise ValueError(f"{len(field.anomalies)} anomalies; GGSensor holds {MAX_ANOMALIES}")
    if field.prisms:
        raise ValueError(f"{len(field.prisms)} prisms; GGSensor holds buried masses only")
    if e.sampling != "instant":
        raise ValueError(f"GGSensor samples instantly (it has one kinematic state per "
                         f"sample, not the motion over the interval); sampling {e.sampling!r} "
                         "needs GGTruth")
    p = dict(DEFAULTS, dt=float(dt), L=gradiometer.L, omega_e=field.omega_e, mu=base.mu,
             min_height=min_height)
    p.update(instrument.to_flat(e))
    if earth == "ZonalEarth":
        p.update(a=base.a, J2=base.J2, J3=base.J3, J4=base.J4)
    else:
        p.update(radius=base.radius)
    for i, m in enumerate(field.anomalies, start=1):
        p.update({f"anomaly{i}_lat_deg": m.lat_deg, f"anomaly{i}_lon_deg": m.lon_deg,
                  f"anomaly{i}_depth": m.depth, f"anomaly{i}_mass": m.mass})
    return {k: float(v) for k, v in p.items()}, earth, int(e.seed)
