"""The FMU interfaces: one variable table per model, and what is generated from it.

The tables (:data:`MODELS`): GGNavigator (:data:`NAVIGATOR`), GGTruth (:data:`TRUTH`,
its aiding parameters and outputs included), GGSensor (:data:`SENSOR`) and
GGAidedNavigator (:data:`AIDED`), every variable of each FMU: tests/test_fmu_build.py
holds each Python FMU's modelDescription.xml to its table.

A model's table is a sequence of :class:`Group`. A group is one FMI 3.0 variable (a
scalar or an array) and, in the same order, the FMI 2.0 scalars it flattens to
(row-major). FMI 2.0 value references number the scalars from 0 in table order, the
order in which the slaves register them (Reals first; GGTruth's aiding after its older
variables); FMI 3.0 value references number the groups from 1 (0 is ``time``, the
independent variable FMI 3.0 requires).

Generated from the tables, so that nothing restates them:

- the pythonfmu slaves' variables (:func:`ggins.fmi.slave.table_specs`);
- the C header and data of the native GGNavigator (:func:`c_sources`): the value
  references of both FMI versions, the names, the start values, the log categories;
- the native model descriptions, FMI 2.0 and FMI 3.0 (:func:`fmi2_model_description`,
  :func:`fmi3_model_description`);
- the README's variable tables and each FMU's ``documentation/index.html``
  (:func:`markdown_table`, :func:`html_table`).

``python -m ggins.fmi.variables README.md`` rewrites the tables between the README's
``<!-- variables MODEL -->`` markers; a test checks that they are current.
"""
from __future__ import annotations

import dataclasses
import html
import math
import re
import sys
from pathlib import Path
from xml.etree import ElementTree as ET

from ggins import INPUT_NAMES, OUTPUT_NAMES
from ggins.nav.aiding import AIDING_FLAGS, AIDING_REALS

#: Units of the FMUs: name -> SI base-unit exponents (FMI BaseUnit); None: no BaseUnit.
UNITS = {
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "1/s2": {"s": -2},                  # the aided navigator's gradient (S) bias
    "deg": {"rad": 1, "factor": 0.017453292519943295},   # pi/180
    "kg": {"kg": 1},
    "m3/s2": {"m": 3, "s": -2},
    "1": {},
    # root PSD of acceleration noise, m/s²/√Hz = m·s^-1.5: not integer exponents,
    # so no BaseUnit is given.
    "m/s2/Hz0.5": None,
    "s2/m": {"m": -1, "s": 2},          # an accelerometer's quadratic nonlinearity K2
    # bias random walk, m/s²/√s = m·s^-2.5: not integer exponents either
    "m/s2/s0.5": None,
}

#: Log categories of the native FMUs, in the order of their bits in the C code.
LOG_CATEGORIES = {
    "logStatusWarning": "messages with status Warning",
    "logStatusDiscard": "messages with status Discard (a step refused, e.g. a non-finite input)",
    "logStatusError": "messages with status Error (invalid parameters, calls out of order, "
                      "a refused FMU state)",
    "logAll": "every message, including information",
}

#: Start values taken from the build (GGNavigator's initial state; ggins.build.fmus).
FROM_BUILD = "from the build"


@dataclasses.dataclass(frozen=True)
class Group:
    """One FMI 3.0 variable and the FMI 2.0 scalars it flattens to.

    ``elements``: the FMI 2.0 names, row-major; ``descriptions``: theirs, one each;
    ``description``: the FMI 3.0 variable's; ``shape``: its dimensions (() for a
    scalar); ``start``: one value for every element, a tuple of one value per element,
    None (no start: outputs), or FROM_BUILD (each element's start comes from the
    build's defaults, by FMI 2.0 name); ``summary``: the README's one-line meaning.
    """

    name: str
    type: str                # Real, Integer or String (Float64, Int64, String in FMI 3.0)
    causality: str           # parameter, input, output
    variability: str         # fixed, continuous
    unit: str | None
    elements: tuple
    descriptions: tuple
    description: str
    summary: str
    shape: tuple = ()
    start: object = None

    def starts(self, defaults=None) -> list:
        """Start value of every element (None where there is none)."""
        if self.start is FROM_BUILD:
            if defaults is None:
                raise ValueError(f"{self.name}: its start values come from the build "
                                 "(pass the defaults)")
            return [defaults[n] for n in self.elements]
        if isinstance(self.start, tuple):
            return list(self.start)
        return [self.start] * len(self.elements)


@dataclasses.dataclass(frozen=True)
class Scalar:
    """One FMI 2.0 scalar variable of a model (value reference ``vr``)."""

    name: str
    vr: int
    group: Group
    index: int               # within the group, row-major
    start: object

    def __getattr__(self, attr):          # type, causality, variability, unit
        return getattr(self.group, attr)

    @property
    def description(self) -> str:
        return self.group.descriptions[self.index]


@dataclasses.dataclass(frozen=True)
class Model:
    """The variable table of one model."""

    identifier: str
    description: str
    groups: tuple

    def group(self, name: str) -> Group:
        for g in self.groups:
            if g.name == name:
                return g
        raise KeyError(f"{self.identifier} has no variable {name!r}")

    def scalars(self, defaults=None) -> list[Scalar]:
        """The FMI 2.0 scalars in value-reference order."""
        out = []
        for g in self.groups:
            for i, (name, start) in enumerate(zip(g.elements, g.starts(defaults))):
                out.append(Scalar(name, len(out), g, i, start))
        return out

    def names(self, causality: str, type_: str = "Real") -> tuple:
        """FMI 2.0 names of the scalars of one causality and type, in order."""
        return tuple(n for g in self.groups if g.causality == causality and g.type == type_
                     for n in g.elements)


# --------------------------------------------------------------------------- #
# The tables.
# --------------------------------------------------------------------------- #

_AXES = {3: "xyz", 4: "wxyz"}
_TRIAD_AT = {1: "-L/2 x", 2: "+L/2 x", 3: "-L/2 y", 4: "+L/2 y", 5: "-L/2 z", 6: "+L/2 z"}


def _scalar(name, causality, variability, unit, text, summary, start=None, type_="Real"):
    return Group(name, type_, causality, variability, unit, (name,), (text,), text, summary,
                 (), start)


def _vector(name, n, causality, variability, unit, text, summary, start=None):
    """A vector; ``text`` holds ``{a}`` where its component goes (x / the list x, y, z)."""
    axes = _AXES[n]
    return Group(name, "Real", causality, variability, unit,
                 tuple(f"{name}_{a}" for a in axes), tuple(text.format(a=a) for a in axes),
                 text.format(a="(" + ", ".join(axes) + ")"), summary, (n,), start)


def _triads(name, elements, causality, variability, text, array_text, summary, start):
    """Six triads by three body axes (rows: triads 1-6, columns: x, y, z) in m/s²."""
    descriptions = tuple(text.format(i=int(e[-3]), at=_TRIAD_AT[int(e[-3])], a=e[-1])
                         for e in elements)
    return Group(name, "Real", causality, variability, "m/s2", tuple(elements), descriptions,
                 array_text, summary, (6, 3), start)


_READING = ("specific force measured by triad {i} (at {at} on body axes), body {a} "
            "component [m/s2]")
_READINGS = ("specific force measured by the six triads [m/s2]: row i is triad i (at "
             "-L/2 x, +L/2 x, -L/2 y, +L/2 y, -L/2 z, +L/2 z on body axes), the columns are "
             "the body x, y, z components")


def _state_outputs(word: str) -> tuple:
    """The state outputs (ggins.OUTPUT_NAMES), described as "<word> <quantity>"."""
    return (
        _vector("r", 3, "output", "continuous", "m",
                f"{word} position of the gradiometer centre O, ECEF {{a}} [m]",
                "position of O, ECEF"),
        _vector("v", 3, "output", "continuous", "m/s",
                f"{word} velocity of O relative to the Earth, ECEF {{a}} [m/s]",
                "velocity relative to the Earth, ECEF axes"),
        _vector("g", 3, "output", "continuous", "m/s2",
                f"{word} gravity (gravitation + centrifugal) at O, ECEF {{a}} [m/s2]",
                "gravity incl. centrifugal, ECEF axes"),
        _vector("w", 3, "output", "continuous", "rad/s",
                f"{word} absolute angular rate of the body, body {{a}} [rad/s]",
                "absolute angular rate, body axes"),
        _vector("q", 4, "output", "continuous", "1",
                f"{word} attitude quaternion body->ECEF, component {{a}} (scalar first, unit)",
                "attitude quaternion body → ECEF, scalar first"),
        _scalar("lat", "output", "continuous", "rad", f"{word} geodetic latitude of O, "
                "WGS-84 [rad]", "geodetic latitude, WGS-84"),
        _scalar("lon", "output", "continuous", "rad", f"{word} longitude of O, WGS-84 [rad]",
                "longitude, WGS-84"),
        _scalar("h", "output", "continuous", "m", f"{word} height of O above the WGS-84 "
                "ellipsoid [m]", "height above the WGS-84 ellipsoid"),
    )


_P, _FIX, _IN, _CONT, _OUT = "parameter", "fixed", "input", "continuous", "output"

#: The aiding measurements and flags (ggins.nav.aiding.AIDING_REALS, AIDING_FLAGS):
#: GGTruth's outputs and GGAidedNavigator's inputs under the same names.
_AIDING_REALS = (
    ("baro_h", "m", "barometric height above the WGS-84 ellipsoid [m]"),
    *((f"gnss_r_{a}", "m", f"GNSS position of O, ECEF {a} [m]") for a in "xyz"),
    *((f"gnss_v_{a}", "m/s", f"GNSS velocity of O relative to the Earth, ECEF {a} [m/s]")
      for a in "xyz"),
    *((f"st_q_{a}", "1", f"star-tracker attitude body->ECEF, quaternion component {a} "
       "(scalar first)") for a in "wxyz"))
_AIDING_FLAGS = (("baro_valid", "a new baro height at this step"),
                 ("gnss_valid", "a new GNSS position and velocity at this step"),
                 ("st_valid", "a new star-tracker attitude at this step"))
#: GGTruth's aiding sensor parameters: name, unit, what.
_AIDING_SIGMAS = (("baro_sigma", "m", "baro white noise [m]"),
                  ("gnss_sigma_r", "m", "GNSS position white noise per axis [m]"),
                  ("gnss_sigma_v", "m/s", "GNSS velocity white noise per axis [m/s]"),
                  ("st_sigma", "rad", "star-tracker white noise per axis [rad]"))


def _aiding_reals(causality, note: str) -> tuple:
    return tuple(_scalar(n, causality, _CONT, u, f"{what}; {note}", what.split(" [")[0])
                 for n, u, what in _AIDING_REALS)


def _aiding_flags(causality) -> tuple:
    return tuple(_scalar(n, causality, "discrete", None, what, what, False, "Boolean")
                 for n, what in _AIDING_FLAGS)

NAVIGATOR = Model(
    "GGNavigator",
    "Gyro-free strapdown INS on a canonical gravity gradiometer (Tsai 1998, eqs. 6-14): "
    "18 accelerometer readings in, position, velocity, gravity, rate, attitude out",
    (
        _scalar("L", _P, _FIX, "m", "gradiometer baseline: distance between the two triads "
                "of a pair [m], > 0", "baseline", FROM_BUILD),
        _scalar("omega_e", _P, _FIX, "rad/s", "Earth rotation rate about ECEF z [rad/s]",
                "Earth rate", FROM_BUILD),
        _vector("r0", 3, _P, _FIX, "m", "initial position of O, ECEF {a} [m]",
                "initial position, ECEF", FROM_BUILD),
        _vector("v0", 3, _P, _FIX, "m/s", "initial velocity of O relative to the Earth, "
                "ECEF {a} [m/s]", "initial velocity relative to the Earth, ECEF axes",
                FROM_BUILD),
        _vector("g0", 3, _P, _FIX, "m/s2", "initial gravity (incl. centrifugal) at O, "
                "ECEF {a} [m/s2]", "initial gravity incl. centrifugal, ECEF axes", FROM_BUILD),
        _vector("w0", 3, _P, _FIX, "rad/s", "initial absolute angular rate, body {a} [rad/s]",
                "initial absolute angular rate, body axes", FROM_BUILD),
        _vector("q0", 4, _P, _FIX, "1", "initial attitude quaternion body->ECEF, component "
                "{a} (scalar first; must be unit to 1e-6)",
                "initial attitude, unit quaternion body → ECEF, scalar first", FROM_BUILD),
        _triads("a", INPUT_NAMES, _IN, _CONT, _READING + "; the value at the start of the step",
                _READINGS + "; the value at the start of the step",
                "specific force of triad i on body axes; the value set before "
                "`doStep(t, h)` is the reading at t", 0.0),
        *_state_outputs("navigated"),
    ))

def _truth_instrument():
    """GGTruth's instrument parameters besides the table's dt, L, noise_psd, resolution and
    bias (ggins.physics.instrument): (name, start, unit, description). The slave
    registers them after every older variable, so that those keep their value references."""
    from ggins.physics import instrument as ins
    out = []
    for term in ins.TERMS[1:]:
        out += [(n, 0.0, term.unit, ins.flat_description(term, n)
                 + ", added to the scenario's") for n in ins.flat_names(term)]
    for name, unit, text in ins.SCALARS:
        if name in ("noise_psd", "resolution"):
            continue
        if name == "baseline_error":
            out.append((name, 0.0, unit, text + "; added to the scenario's"))
        else:
            out.append((name, -1.0, unit, text + "; negative: the scenario's"))
    out.append(("sampling", -1.0, "1", "sampling of the readings: 0 instant, 1 the mean over "
                "the sample interval (dv/dt); negative: the scenario's"))
    return tuple(out)


TRUTH = Model(
    "GGTruth",
    "Truth for the gyro-free gradiometer INS: trajectory, gravity field and the 18 "
    "accelerometer readings (Tsai 1998, eq. 6) of a scenario",
    (
        _scalar("dt", _P, _FIX, "s", "instrument sample interval [s]; must equal the "
                "communication step; negative: the scenario's step",
                "sample interval, = the communication step (negative: the scenario's)", -1.0),
        _scalar("L", _P, _FIX, "m", "gradiometer baseline [m]; negative: the scenario's",
                "baseline (negative: the scenario's)", -1.0),
        _scalar("noise_psd", _P, _FIX, "m/s2/Hz0.5", "white noise of every accelerometer, "
                "root two-sided PSD [m/s2/sqrt(Hz)]; negative: the scenario's; 0: off",
                "white noise, root PSD (negative: the scenario's; 0: off)", -1.0),
        _scalar("resolution", _P, _FIX, "m/s2", "quantisation step of the readings [m/s2]; "
                "negative: the scenario's; 0: off",
                "quantisation step (negative: the scenario's; 0: off)", -1.0),
        _triads("bias", tuple("bias" + n[1:] for n in INPUT_NAMES), _P, _FIX,
                "bias added to the scenario's bias of channel a{i}_{a} [m/s2]",
                "bias added to the scenario's bias of each channel [m/s2], triads by body "
                "axes as the readings", "added to the scenario's bias of channel a<i>_<axis>",
                0.0),
        _triads("a", INPUT_NAMES, "output", _CONT, _READING, _READINGS,
                "the readings at t (eq. 6)", None),
        *_state_outputs("true"),
        _scalar("seed", _P, _FIX, None, "noise seed; negative: the scenario's",
                "noise seed (negative: the scenario's)", -1, "Integer"),
        _scalar("scenario", _P, _FIX, None, "shipped scenario name (e.g. flight, tumbling) or "
                "path to a scenario TOML file", "a shipped scenario name or a TOML path",
                "flight", "String"),
        # The aiding (ggins.nav.aiding), after every older variable: those keep their
        # value references.
        *(_scalar(name, _P, _FIX, unit, f"{what}; negative: the scenario's; 0: the sensor off",
                  f"{what} (negative: the scenario's; 0: off)", -1.0)
          for name, unit, what in _AIDING_SIGMAS),
        *_aiding_reals(_OUT, "0 when its *_valid is false"),
        # The rest of the instrument (ggins.physics.instrument), after the aiding Reals:
        # the FMU numbers its Reals first, then its Booleans.
        *(_scalar(n, _P, _FIX, unit, text, text.split(";")[0], start)
          for n, start, unit, text in _truth_instrument()),
        *_aiding_flags(_OUT),
    ))

#: GGAidedNavigator's 1-σ outputs of the navigation errors: position [m], velocity
#: [m/s] and attitude [rad] on local-level north, east, down.
SIGMA_NAMES = tuple(f"sig_{q}_{a}" for q in ("r", "v", "att") for a in "ned")

#: GGAidedNavigator's filter parameters: name, default, unit, description.
_FILTER = (
    ("filter_interval", 0.1, "s", "the filter re-linearises and propagates its covariance "
     "this often [s] (a whole number of steps)"),
    ("sig0_r", 3.0, "m", "initial 1-sigma of the position error per axis [m]"),
    ("sig0_v", 0.05, "m/s", "initial 1-sigma of the velocity error per axis [m/s]"),
    ("sig0_g", 1e-5, "m/s2", "initial 1-sigma of the gravity error per axis [m/s2]"),
    ("sig0_att", 1e-4, "rad", "initial 1-sigma of the attitude error per axis [rad]"),
    ("sig0_w", 1e-7, "rad/s", "initial 1-sigma of the rate error per axis [rad/s]"),
    ("noise_psd", 0.0, "m/s2/Hz0.5", "white noise of every reading, root two-sided PSD "
     "[m/s2/sqrt(Hz)]"),
    ("resolution", 0.0, "m/s2", "quantisation step of the readings [m/s2]"),
    ("bias_sigma", 0.0, "m/s2", "prior 1-sigma of each reading's constant bias [m/s2]"),
    ("baro_sigma", 0.5, "m", "baro white noise [m]; 0: baro not used"),
    ("gnss_sigma_r", 1.5, "m", "GNSS position white noise per axis [m]; 0: GNSS not used"),
    ("gnss_sigma_v", 0.05, "m/s", "GNSS velocity white noise per axis [m/s]; 0: GNSS not used"),
    ("st_sigma", 5.0 * math.pi / 648000.0, "rad", "star-tracker white noise per axis [rad]; "
     "0: star tracker not used"),
)
#: The estimated instrument errors: name, unit, what (the decoded-sample order).
INSTRUMENT_ERRORS = (
    *((f"bf_{a}", "m/s2", f"bias of the decoded specific force f_O, body {a}") for a in "xyz"),
    *((f"bs_{c}", "1/s2", f"bias of S = sym(A), component {c}")
      for c in ("xx", "yy", "zz", "xy", "xz", "yz")),
    *((f"ba_{a}", "rad/s2", f"bias of the decoded angular acceleration, body {a}")
      for a in "xyz"))

AIDED = Model(
    "GGAidedNavigator",
    "Aided gyro-free strapdown INS on a canonical gravity gradiometer (Tsai 1998): 18 "
    "accelerometer readings and baro, GNSS and star-tracker aiding in, the closed-loop "
    "error-state filter's estimate and sigmas out",
    (
        *(g for g in NAVIGATOR.groups if g.causality == "parameter"),
        *(_scalar(n, _P, _FIX, u, text, text.split(" [")[0], d) for n, d, u, text in _FILTER),
        *(g for g in NAVIGATOR.groups if g.causality == "input"),
        *_aiding_reals(_IN, "at the start of the step, used when its *_valid input is true"),
        *(dataclasses.replace(g, descriptions=tuple(d.replace("navigated", "aided estimate:")
                                                    for d in g.descriptions))
          for g in NAVIGATOR.groups if g.causality == "output"),
        *(_scalar(f"sig_{q}_{a}", _OUT, _CONT, unit, f"1-sigma of the {what} error, local "
                  f"level {axis} [{unit}]", f"1-σ of the {what} error, {axis}")
          for q, unit, what in (("r", "m", "position"), ("v", "m/s", "velocity"),
                                ("att", "rad", "attitude"))
          for a, axis in zip("ned", ("north", "east", "down"))),
        *(_scalar(n, _OUT, _CONT, u, f"estimated {t} [{u}]", f"estimated {t}")
          for n, u, t in INSTRUMENT_ERRORS),
        *(_scalar("sig_" + n, _OUT, _CONT, u, f"1-sigma of the estimated {t} [{u}]",
                  f"1-σ of the estimated {t}") for n, u, t in INSTRUMENT_ERRORS),
        *_aiding_flags(_IN),
    ))


def _arrays(model: Model, arrays: dict, start=None) -> tuple:
    """``model``'s groups with runs of its scalars merged into FMI 3.0 arrays: ``arrays``
    {array name: (its FMI 2.0 scalar names, in order; its description[; its shape,
    default one dimension])}. The FMI 2.0 names, units, descriptions and starts stay
    the scalars'; ``start``: that of every element of an input whose scalars have none
    (FMI requires one)."""
    first = {spec[0][0]: (a, *spec) for a, spec in arrays.items()}
    members = {n for spec in arrays.values() for n in spec[0]}
    out = []
    for g in model.groups:
        if g.name in first:
            a, names, text, *shape = first[g.name]
            parts = [next(p for p in model.groups if p.elements == (n,)) for n in names]
            if len({(p.unit, p.causality, p.type) for p in parts}) != 1:
                raise ValueError(f"{model.identifier}: {a} joins scalars of different kinds")
            starts = tuple(p.start for p in parts)
            g = dataclasses.replace(g, name=a, elements=tuple(names),
                                    descriptions=tuple(p.description for p in parts),
                                    description=text, shape=tuple(shape[0] if shape
                                                                  else (len(names),)),
                                    start=starts[0] if len(set(starts)) == 1 else starts)
        elif g.name in members:
            continue
        if g.causality == "input" and g.start is None and start is not None:
            g = dataclasses.replace(g, start=start)
        out.append(g)
    return tuple(out)


def _aided_native() -> Model:
    """The native GGAidedNavigator's table: AIDED's variables (the same FMI 2.0 scalars
    and names), the aiding inputs, sigmas and instrument errors as FMI 3.0 arrays, and the
    filter's whole covariance P[28, 28] as an output (ggins.nav.error_model's state order)."""
    vec = lambda stem, axes: tuple(f"{stem}_{a}" for a in axes)  # noqa: E731
    arrays = {
        "gnss_r": (vec("gnss_r", "xyz"), "GNSS position of O, ECEF (x, y, z) [m]; used when "
                   "gnss_valid is true"),
        "gnss_v": (vec("gnss_v", "xyz"), "GNSS velocity of O relative to the Earth, ECEF "
                   "(x, y, z) [m/s]; used when gnss_valid is true"),
        "st_q": (vec("st_q", "wxyz"), "star-tracker attitude body->ECEF, quaternion (w, x, y, "
                 "z), scalar first; used when st_valid is true"),
        **{f"sig_{q}": (vec(f"sig_{q}", "ned"), f"1-sigma of the {what} error, local level "
                        f"(north, east, down) [{u}]")
           for q, u, what in (("r", "m", "position"), ("v", "m/s", "velocity"),
                              ("att", "rad", "attitude"))},
    }
    groups = {"bf": "xyz", "bs": ("xx", "yy", "zz", "xy", "xz", "yz"), "ba": "xyz"}
    for stem, comps in groups.items():
        what = next(t for n, _, t in INSTRUMENT_ERRORS if n.startswith(stem + "_"))
        what = what.rsplit(",", 1)[0] if "," in what else what
        arrays[stem] = (vec(stem, comps), f"estimated {what} ({', '.join(comps)})")
        arrays["sig_" + stem] = (vec("sig_" + stem, comps),
                                 f"1-sigma of the estimated {what} ({', '.join(comps)})")
    n = 28
    covariance = Group(
        "P", "Real", _OUT, _CONT, None,
        tuple(f"P_{i}_{j}" for i in range(n) for j in range(n)),
        tuple(f"filter covariance, row {i}, column {j} (error-state order of "
              "ggins.nav.error_model)" for i in range(n) for j in range(n)),
        "the filter's covariance P[28, 28] of its error state (dr, dv, dg [E axes], phi "
        "[E axes], dw [body], the decoded-sample biases f_O, S, dw, the baro bias; SI units), "
        "at the time of the sigma outputs", "the filter's covariance", (n, n))
    base = _arrays(AIDED, arrays, start=0.0)
    flags = tuple(g for g in base if g.type == "Boolean")
    reals = tuple(g for g in base if g.type != "Boolean")
    return Model(AIDED.identifier, AIDED.description + "; native (C), with its covariance",
                 (*reals, covariance, *flags))


def _sensor_scalars() -> Model:
    """GGSensor's table, every variable a scalar: ggins.physics.sensor's parameters,
    kinematic inputs, readings and gravity outputs; then the Integer seed and the String
    earth."""
    from ggins.physics import earth, sensor
    whats = {p: (unit, what) for p, unit, what in sensor.KINEMATIC_GROUPS}
    # Input starts: at rest on the equator at Greenwich, body axes along ECEF (so the
    # absolute rate is the Earth rate about z).
    at_rest = {"r_x": earth.WGS84_A, "q_w": 1.0, "w_z": earth.OMEGA_E}
    reading = TRUTH.group("a")
    return Model(
        "GGSensor",
        "Canonical gravity gradiometer for the gyro-free INS: a vehicle's kinematic state "
        "in, the 18 accelerometer readings (Tsai 1998, eq. 6) out",
        (
            *(_scalar(p.name, _P, _FIX, p.unit, p.description, p.description.split(" [")[0],
                      p.default) for p in sensor.PARAMETERS),
            *(_scalar(n, _IN, _CONT, whats[n.split("_")[0]][0],
                      f"{whats[n.split('_')[0]][1]}, component {n[-1]} "
                      f"[{whats[n.split('_')[0]][0]}]; the value at the current time",
                      f"{whats[n.split('_')[0]][1]}", at_rest.get(n, 0.0))
              for n in sensor.KINEMATIC_NAMES),
            dataclasses.replace(reading, descriptions=tuple(
                d + " of the inputs set now, at the current time"
                for d in reading.descriptions), summary="the readings of the inputs set now"),
            *(_scalar(n, _OUT, _CONT, "m/s2", "gravity (gravitation + centrifugal) at O by "
                      f"the sensor's field, ECEF {n[-1]} [m/s2]", "gravity at O, ECEF")
              for n in sensor.GRAVITY_NAMES),
            _scalar("seed", _P, _FIX, None, "noise seed, >= 0", "noise seed", 0, "Integer"),
            _scalar("earth", _P, _FIX, None, "Earth model: ZonalEarth (mu, a, J2-J4, WGS-84 "
                    "ellipsoid) or PointMass (mu, radius, sphere)", "the Earth model",
                    sensor.DEFAULT_EARTH, "String"),
        ))


def _sensor_model() -> Model:
    """GGSensor's table (:func:`_sensor_scalars`) with FMI 3.0 arrays: the kinematic
    inputs r[3] … dw[3], gravity g[3], each per-accelerometer term (rows: triads 1-6,
    columns: the axis x, y, z it measures; then the term's own axis). The readings are
    ``a`` there, so the zonal radius ``a`` is ``zonal_radius`` in FMI 3.0; the FMI 2.0
    scalars are :func:`_sensor_scalars`'s."""
    from ggins.physics import instrument, sensor
    scalars = _sensor_scalars()
    arrays = {}
    for term, what, tail in (("bias", "bias", ()),
                             *((t.name, t.what, t.tail) for t in instrument.TERMS[1:])):
        names = tuple(p.name for p in sensor.PARAMETERS
                      if p.name.startswith(term) and p.name[len(term):][:1].isdigit())
        unit = scalars.group(names[0]).unit
        axes = {"misalignment": "; then the angle towards the next axis and the one after",
                "position": "; then the offset's body x, y, z"}.get(term, "")
        arrays[term] = (names, f"{what} of each accelerometer [{unit}] (rows: triads 1-6, "
                        f"columns: the axis x, y, z it measures{axes})", (6, 3, *tail))
    for prefix, unit, what in sensor.KINEMATIC_GROUPS:
        names = tuple(n for n in sensor.KINEMATIC_NAMES if n.split("_")[0] == prefix)
        comps = ", ".join(n[-1] for n in names)
        arrays[prefix] = (names, f"{what}, component ({comps}) [{unit}]; the value at the "
                          "current time")
    arrays["g"] = (sensor.GRAVITY_NAMES, "gravity (gravitation + centrifugal) at O by the "
                   "sensor's field, ECEF (x, y, z) [m/s2]")
    groups = tuple(dataclasses.replace(g, name="zonal_radius") if g.elements == ("a",) else g
                   for g in _arrays(scalars, arrays))
    return dataclasses.replace(scalars, groups=groups)


SENSOR = _sensor_model()
#: The native GGAidedNavigator (native/ggaided_*): AIDED's variables, arrays in FMI 3.0,
#: and the covariance.
AIDED_NATIVE = _aided_native()

MODELS = {m.identifier: m for m in (NAVIGATOR, TRUTH, SENSOR, AIDED)}

#: The table of each model's FMI 3.0 FMU (they are native): its arrays.
FMI3_MODELS = {**MODELS, AIDED_NATIVE.identifier: AIDED_NATIVE}

#: The navigator's initial-state parameter names, in OUTPUT_NAMES order (r, v, g, w, q).
NAV_INIT_NAMES = tuple(n for g in ("r0", "v0", "g0", "w0", "q0")
                       for n in NAVIGATOR.group(g).elements)

# The tables restate nothing: their readings and states are the conventions' names.
assert NAVIGATOR.names("input") == INPUT_NAMES
assert NAVIGATOR.names("output") == OUTPUT_NAMES
assert TRUTH.names("output") == INPUT_NAMES + OUTPUT_NAMES + tuple(n for n, _, _ in _AIDING_REALS)
assert tuple(n for n, _, _ in _AIDING_REALS) == AIDING_REALS
assert tuple(n for n, _ in _AIDING_FLAGS) == AIDING_FLAGS
assert AIDED.names("output")[:len(OUTPUT_NAMES) + len(SIGMA_NAMES)] == OUTPUT_NAMES + SIGMA_NAMES


# --------------------------------------------------------------------------- #
# Model descriptions.
# --------------------------------------------------------------------------- #

def _num(x) -> str:
    """A start value as XML text: floats with repr (round-trips exactly), Booleans as
    true / false."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return repr(x)
    return str(x)


def unit_definitions(units) -> ET.Element:
    """<UnitDefinitions> of the named units (keys of UNITS), in order."""
    ud = ET.Element("UnitDefinitions")
    for u in units:
        ue = ET.SubElement(ud, "Unit", name=u)
        if UNITS[u]:
            ET.SubElement(ue, "BaseUnit", {k: str(v) for k, v in UNITS[u].items()})
    return ud


def _used_units(model) -> list:
    out = []
    for g in model.groups:
        if g.unit is not None and g.unit not in out:
            out.append(g.unit)
    return out


def _log_categories(parent) -> None:
    lc = ET.SubElement(parent, "LogCategories")
    for name, text in LOG_CATEGORIES.items():
        ET.SubElement(lc, "Category", name=name, description=text)


def _xml(root) -> bytes:
    ET.indent(root, "  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _header(fmi_version, model, info) -> ET.Element:
    attrs = {"fmiVersion": fmi_version, "modelName": model.identifier,
             ("guid" if fmi_version == "2.0" else "instantiationToken"): info["token"],
             "description": model.description, "author": "ggins", "version": info["version"],
             "generationTool": f"ggins {info['version']}"}
    if fmi_version == "2.0":
        attrs.update(variableNamingConvention="structured", numberOfEventIndicators="0")
    else:
        attrs["variableNamingConvention"] = "structured"
    return ET.Element("fmiModelDescription", attrs)


def _experiment(parent, experiment) -> None:
    ET.SubElement(parent, "DefaultExperiment", startTime=_num(experiment["start_time"]),
                  stopTime=_num(experiment["stop_time"]), stepSize=_num(experiment["step_size"]))


def fmi2_model_description(model: Model, defaults, info, sources, experiment) -> bytes:
    """modelDescription.xml of the native FMI 2.0 co-simulation FMU of ``model``.

    ``info``: {"token": the guid, "version": ggins version}; ``sources``: the C files
    of ``sources/`` (<SourceFiles>); ``experiment``: the DefaultExperiment
    (start_time, stop_time, step_size [s]).
    """
    root = _header("2.0", model, info)
    cs = ET.SubElement(root, "CoSimulation", modelIdentifier=model.identifier,
                       needsExecutionTool="false",
                       canHandleVariableCommunicationStepSize="false",
                       canInterpolateInputs="false", canBeInstantiatedOnlyOncePerProcess="false",
                       canNotUseMemoryManagementFunctions="false",
                       canGetAndSetFMUstate="true", canSerializeFMUstate="true",
                       providesDirectionalDerivative="false")
    files = ET.SubElement(cs, "SourceFiles")
    for name in sources:
        ET.SubElement(files, "File", name=name)
    root.append(unit_definitions(_used_units(model)))
    _log_categories(root)
    _experiment(root, experiment)
    mv = ET.SubElement(root, "ModelVariables")
    outputs = []
    for s in model.scalars(defaults):
        sv = ET.SubElement(mv, "ScalarVariable", name=s.name, valueReference=str(s.vr),
                           description=s.description, causality=s.causality,
                           variability=s.variability)
        if s.causality == "parameter":
            sv.set("initial", "exact")
        attrs = {} if s.start is None else {"start": _num(s.start)}
        if s.unit is not None:
            attrs["unit"] = s.unit
        ET.SubElement(sv, s.type, attrs)
        if s.causality == "output":
            outputs.append(s.vr + 1)                        # 1-based index
    ms = ET.SubElement(root, "ModelStructure")
    out = ET.SubElement(ms, "Outputs")
    for i in outputs:   # outputs change only inside doStep: no direct feedthrough
        ET.SubElement(out, "Unknown", index=str(i), dependencies="")
    iu = ET.SubElement(ms, "InitialUnknowns")
    for i in outputs:   # they depend on the parameters: "depends on all knowns"
        ET.SubElement(iu, "Unknown", index=str(i))
    return _xml(root)


_FMI3_TYPE = {"Real": "Float64", "Integer": "Int64", "String": "String", "Boolean": "Boolean"}


def fmi3_value_references(model: Model) -> dict[str, int]:
    """FMI 3.0 value reference of each group (0 is ``time``)."""
    return {g.name: i for i, g in enumerate(model.groups, start=1)}


def fmi3_model_description(model: Model, defaults, info, experiment) -> bytes:
    """modelDescription.xml of the native FMI 3.0 co-simulation FMU of ``model``:
    the same variables as arrays (the sources are listed in buildDescription.xml)."""
    root = _header("3.0", model, info)
    ET.SubElement(root, "CoSimulation", modelIdentifier=model.identifier,
                  needsExecutionTool="false", canBeInstantiatedOnlyOncePerProcess="false",
                  canGetAndSetFMUState="true", canSerializeFMUState="true",
                  canHandleVariableCommunicationStepSize="false", hasEventMode="false",
                  providesIntermediateUpdate="false", mightReturnEarlyFromDoStep="false",
                  canReturnEarlyAfterIntermediateUpdate="false")
    units = _used_units(model)
    root.append(unit_definitions(units + ([] if "s" in units else ["s"])))   # time
    _log_categories(root)
    _experiment(root, experiment)
    mv = ET.SubElement(root, "ModelVariables")
    ET.SubElement(mv, "Float64", name="time", valueReference="0", causality="independent",
                  variability="continuous", unit="s", description="simulation time [s]")
    vrs = fmi3_value_references(model)
    outputs = []
    for g in model.groups:
        attrs = {"name": g.name, "valueReference": str(vrs[g.name]), "causality": g.causality,
                 "variability": g.variability, "description": g.description}
        if g.causality == "parameter":
            attrs["initial"] = "exact"
        starts = g.starts(defaults)
        if starts[0] is not None and g.type != "String":
            attrs["start"] = " ".join(_num(x) for x in starts)
        if g.unit is not None:
            attrs["unit"] = g.unit
        v = ET.SubElement(mv, _FMI3_TYPE[g.type], attrs)
        if g.type == "String" and starts[0] is not None:
            ET.SubElement(v, "Start", value=starts[0])
        for d in g.shape:
            ET.SubElement(v, "Dimension", start=str(d))
        if g.causality == "output":
            outputs.append(vrs[g.name])
    ms = ET.SubElement(root, "ModelStructure")
    for vr in outputs:
        ET.SubElement(ms, "Output", valueReference=str(vr), dependencies="")
    for vr in outputs:
        ET.SubElement(ms, "InitialUnknown", valueReference=str(vr))
    return _xml(root)


def fmi3_build_description(model: Model, sources) -> bytes:
    """sources/buildDescription.xml of the FMI 3.0 FMU: one C99 source set."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    bc = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model.identifier)
    fs = ET.SubElement(bc, "SourceFileSet", language="C99")
    for name in sources:
        ET.SubElement(fs, "SourceFile", name=name)
    return _xml(root)


# --------------------------------------------------------------------------- #
# C sources.
# --------------------------------------------------------------------------- #

def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_double(x: float) -> str:
    text = repr(float(x))
    return text if any(c in text for c in ".en") else text + ".0"


def c_sources(model: Model, defaults, prefix: str = "ggnav") -> dict[str, str]:
    """``{file name: text}`` of the generated C interface of ``model`` (Reals, then
    Boolean inputs: ``<PREFIX>_FIRST_BOOLEAN``, ``<PREFIX>_NBOOLEANS``).

    ``<prefix>_variables.h``: the FMI 2.0 value-reference enum (one per scalar), the
    FMI 3.0 one (one per variable), the blocks of parameters, inputs and outputs,
    the log categories. ``<prefix>_variables.c``: the names, the start values and
    the FMI 3.0 variables' first scalar and size.
    """
    scalars = model.scalars(defaults)
    reals = [s for s in scalars if s.type == "Real"]
    booleans = scalars[len(reals):]
    if any(s.type != "Boolean" or s.causality != "input" for s in booleans):
        raise ValueError(f"{model.identifier}: the C interface holds Reals, then Boolean "
                         "inputs only")
    P = prefix.upper()
    blocks = {}
    for c in ("parameter", "input", "output"):
        vrs = [s.vr for s in reals if s.causality == c]
        if vrs != list(range(vrs[0], vrs[0] + len(vrs))):
            raise ValueError(f"{model.identifier}: the {c}s are not one block")
        blocks[c] = (vrs[0], len(vrs))
    if blocks["parameter"][0] != 0 or blocks["output"][0] != sum(blocks["input"]):
        raise ValueError(f"{model.identifier}: expected parameters, inputs, outputs in order")
    vr3 = fmi3_value_references(model)
    note = (f"/* Generated by ggins.fmi.variables from the {model.identifier} variable table; "
            "do not edit. */\n")
    h = [note, f"#ifndef {P}_VARIABLES_H", f"#define {P}_VARIABLES_H", "",
         f"#define {P}_MODEL_IDENTIFIER {_c_string(model.identifier)}", "",
         "/* FMI 2.0 value references: one per scalar, in table order. */", "enum {"]
    for s in scalars:
        item = f"    {P}_VR_{s.name} = {s.vr},"
        h.append(f"{item:<28}/* {s.causality} [{s.unit}] */")
    h += [f"    {P}_NSCALARS = {len(scalars)}", "};", ""]
    for c, key in (("parameter", "PARAMETERS"), ("input", "INPUTS"), ("output", "OUTPUTS")):
        first, n = blocks[c]
        h.append(f"#define {P}_FIRST_{key[:-1]} {first}")
        h.append(f"#define {P}_N{key} {n}")
    if booleans:          # Boolean inputs after every Real (FMI 2.0 value references)
        h.append(f"#define {P}_FIRST_BOOLEAN {booleans[0].vr}")
        h.append(f"#define {P}_NBOOLEANS {len(booleans)}")
    h += ["", "/* FMI 3.0 value references: one per variable (arrays whole); 0 is time. */",
          "enum {", f"    {P}3_VR_time = 0,"]
    for g in model.groups:
        h.append(f"    {P}3_VR_{g.name} = {vr3[g.name]},")
    h += [f"    {P}3_NVARIABLES = {len(model.groups) + 1}", "};", "",
          "/* Log categories: bit i of a mask is category i. */", "enum {"]
    for i, name in enumerate(LOG_CATEGORIES):
        h.append(f"    {P}_LOG_{name[3:].upper() if name != 'logAll' else 'ALL'} = {i},")
    h += [f"    {P}_NLOG_CATEGORIES = {len(LOG_CATEGORIES)}", "};", "",
          f"extern const char *const {prefix}_scalar_name[{P}_NSCALARS];",
          f"extern const double {prefix}_start[{P}_FIRST_OUTPUT];"
          "   /* parameters and inputs */",
          f"extern const int {prefix}3_first[{P}3_NVARIABLES];"
          "   /* first scalar of a variable; -1: time */",
          f"extern const int {prefix}3_size[{P}3_NVARIABLES];",
          f"extern const char *const {prefix}_log_category[{P}_NLOG_CATEGORIES];", "",
          *([f"extern const int {prefix}_boolean_start[{P}_NBOOLEANS];", ""] if booleans else []),
          "#endif", ""]
    c = [note, f'#include "{prefix}_variables.h"', "",
         f"const char *const {prefix}_scalar_name[{P}_NSCALARS] = {{"]
    c += [f"    {_c_string(s.name)}," for s in scalars]
    c += ["};", "", f"const double {prefix}_start[{P}_FIRST_OUTPUT] = {{"]
    c += [f"    {_c_double(s.start)},{' ' * max(1, 24 - len(_c_double(s.start)))}/* {s.name} */"
          for s in reals if s.causality != "output"]
    first = {g.name: next(s.vr for s in scalars if s.group is g) for g in model.groups}
    c += ["};", "", f"const int {prefix}3_first[{P}3_NVARIABLES] = {{-1, "
          + ", ".join(str(first[g.name]) for g in model.groups) + "};",
          f"const int {prefix}3_size[{P}3_NVARIABLES] = {{1, "
          + ", ".join(str(len(g.elements)) for g in model.groups) + "};", "",
          f"const char *const {prefix}_log_category[{P}_NLOG_CATEGORIES] = {{"
          + ", ".join(_c_string(n) for n in LOG_CATEGORIES) + "};", ""]
    if booleans:
        c += [f"const int {prefix}_boolean_start[{P}_NBOOLEANS] = {{"
              + ", ".join(str(int(bool(s.start))) for s in booleans) + "};", ""]
    return {f"{prefix}_variables.h": "\n".join(h), f"{prefix}_variables.c": "\n".join(c)}


# --------------------------------------------------------------------------- #
# Tables for people: the README and documentation/index.html.
# --------------------------------------------------------------------------- #

def _fmi3_name(g: Group) -> str:
    return g.name + ("[" + ", ".join(map(str, g.shape)) + "]" if g.shape else "")


def _fmi2_names(g: Group) -> str:
    if len(g.elements) <= 4:
        return " ".join(g.elements)
    return f"{g.elements[0]} … {g.elements[-1]}"


def markdown_table(model: Model, defaults=None, fmi3: bool = True) -> str:
    """The README's table of ``model``: one row per group."""
    head = ["FMI 2.0", "FMI 3.0"] if fmi3 else ["variable"]
    rows = ["| " + " | ".join(head + ["causality", "unit", "meaning"]) + " |",
            "|" + "---|" * (len(head) + 3)]
    for g in model.groups:
        names = [f"`{_fmi2_names(g)}`"] + ([f"`{_fmi3_name(g)}`"] if fmi3 else [])
        unit = g.unit if g.unit is not None else g.type
        rows.append("| " + " | ".join(names + [g.causality, unit, g.summary]) + " |")
    return "\n".join(rows)


def html_table(model: Model, defaults=None, fmi3: bool = False) -> str:
    """An HTML table of every variable of ``model`` (documentation/index.html): name,
    value reference, causality, type, unit, start, description; in FMI 3.0 the arrays
    with their elements and the independent variable ``time``."""
    e = html.escape
    head = ("FMI 3.0 variable (value reference)</th><th>element (FMI 2.0 name)</th>"
            "<th>FMI 2.0 value reference" if fmi3 else "variable</th><th>value reference")
    out = ["<table>", f"<tr><th>{head}</th><th>causality</th><th>type</th><th>unit</th>"
                      "<th>start</th><th>description</th></tr>"]
    if fmi3:
        out.append("<tr><td><code>time</code> (vr 0)</td><td></td><td></td><td>independent"
                   "</td><td>Float64</td><td>s</td><td></td><td>simulation time [s]</td></tr>")
    vr3 = fmi3_value_references(model)
    for s in model.scalars(defaults):
        g = s.group
        lead = ""
        if fmi3:
            lead = (f"<td rowspan='{len(g.elements)}'><code>{e(_fmi3_name(g))}</code> "
                    f"(vr {vr3[g.name]})</td>" if s.index == 0 else "")
        start = "" if s.start is None else e(_num(s.start))
        kind = _FMI3_TYPE[s.type] if fmi3 else s.type
        out.append(f"<tr>{lead}<td><code>{e(s.name)}</code></td><td>{s.vr}</td>"
                   f"<td>{s.causality}</td><td>{kind}</td><td>{e(s.unit or '')}</td>"
                   f"<td>{start}</td><td>{e(s.description)}</td></tr>")
    out.append("</table>")
    return "\n".join(out)


_MARK = re.compile(r"(<!-- variables (\w+) -->\n)(.*?)(\n<!-- end variables -->)", re.S)


def update_readme(text: str) -> str:
    """The README text with every ``<!-- variables MODEL -->`` table regenerated."""
    def table(m):
        model = MODELS[m.group(2)]
        return m.group(1) + markdown_table(model, fmi3=model is NAVIGATOR) + m.group(4)
    return _MARK.sub(table, text)


def main(argv=None) -> int:
    """``python -m ggins.fmi.variables README.md``: regenerate its variable tables."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m ggins.fmi.variables README.md", file=sys.stderr)
        return 2
    path = Path(argv[0])
    text = path.read_text(encoding="utf-8")
    new = update_readme(text)
    if new != text:
        path.write_text(new, encoding="utf-8")
        print(f"{path}: variable tables updated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
