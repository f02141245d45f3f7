"""What an FMU around a ``ggins.navigator.Navigator`` declares and saves: its
parameters (baseline, Earth rate, initial state), the Navigator from them, and its
NavigatorState as FMU-state fields (docs/fmu_state.md). GGAidedNavigator uses these;
GGNavigator's slave writes the same things out and can take them from here.
"""
from __future__ import annotations

from pythonfmu import Fmi2Causality, Fmi2Variability

from .fmuslave import RealSpec
from .fmustate import Field, counts
from .navigator import DECODED_SIZE, ORDER, STATE_SIZE, Navigator, NavigatorState

_P, _FIXED = Fmi2Causality.parameter, Fmi2Variability.fixed


def parameter_specs(defaults: dict) -> list:
    """RealSpecs of ``L``, ``omega_e``, ``r0_*``, ``v0_*``, ``g0_*``, ``w0_*``, ``q0_*``
    with the build's defaults (ggins.fmubuild.navigator_defaults)."""
    specs = [RealSpec("L", _P, _FIXED, defaults.get("L", 0.1), "m",
                      "gradiometer baseline: distance between the two triads of a pair [m], > 0"),
             RealSpec("omega_e", _P, _FIXED, defaults.get("omega_e", 7.292115e-5), "rad/s",
                      "Earth rotation rate about ECEF z [rad/s]")]
    groups = (("r0", "m", "initial position of O, ECEF {a} [m]"),
              ("v0", "m/s", "initial velocity of O relative to the Earth, ECEF {a} [m/s]"),
              ("g0", "m/s2", "initial gravity (incl. centrifugal) at O, ECEF {a} [m/s2]"),
              ("w0", "rad/s", "initial absolute angular rate, body {a} [rad/s]"))
    for p, unit, text in groups:
        specs += [RealSpec(f"{p}_{a}", _P, _FIXED, defaults[f"{p}_{a}"], unit, text.format(a=a))
                  for a in "xyz"]
    return specs + [RealSpec(f"q0_{a}", _P, _FIXED, defaults[f"q0_{a}"], "1",
                             f"initial attitude quaternion body->ECEF, component {a} (scalar "
                             "first; must be unit to 1e-6)") for a in "wxyz"]


def navigator(p: dict) -> Navigator:
    """The Navigator of the parameters {name: value}."""
    vec = lambda k: tuple(p[f"{k}_{a}"] for a in "xyz")  # noqa: E731
    return Navigator(p["L"], p["omega_e"], vec("r0"), vec("v0"), vec("g0"), vec("w0"),
                     tuple(p[f"q0_{a}"] for a in "wxyz"))


#: The NavigatorState as FMU-state fields, all empty when there is no navigator.
STATE_FIELDS = [
    Field("k", "i", counts(0, 1)),
    Field("h", "f", counts(0, 1)),
    Field("x", "f", counts(0, STATE_SIZE)),
    Field("lo", "f", counts(0, STATE_SIZE)),
    Field("hist", "f", counts(0, ORDER * STATE_SIZE)),
    Field("start", "f", range(0, ORDER * DECODED_SIZE, DECODED_SIZE)),
    Field("report", "f", counts(0, STATE_SIZE)),
    Field("u", "f", counts(0, DECODED_SIZE)),
]


def snapshot(state: NavigatorState | None) -> list:
    """[(name, kind, value)] of STATE_FIELDS for a NavigatorState (None: all empty)."""
    if state is None:
        return [(f.name, f.kind, ()) for f in STATE_FIELDS]
    k, h, x, lo, hist, start, report, u = state
    flat = lambda rows: [c for r in rows or () for c in r]  # noqa: E731
    return [("k", "i", [k]), ("h", "f", [] if h is None else [h]), ("x", "f", x or ()),
            ("lo", "f", lo or ()), ("hist", "f", flat(hist)), ("start", "f", flat(start)),
            ("report", "f", report), ("u", "f", u or ())]


def state(f: dict) -> NavigatorState | None:
    """The checked NavigatorState of decoded fields (None when k is empty), or
    ValueError saying what is wrong."""
    if not f["k"]:
        if any(f[name] for name in ("h", "x", "lo", "hist", "start", "report", "u")):
            raise ValueError("navigator fields without a sample count k")
        return None
    rows = lambda v, n: tuple(v[i:i + n] for i in range(0, len(v), n)) or None  # noqa: E731
    return NavigatorState(f["k"][0], f["h"][0] if f["h"] else None, f["x"] or None,
                          f["lo"] or None, rows(f["hist"], STATE_SIZE),
                          rows(f["start"], DECODED_SIZE) or (), f["report"],
                          f["u"] or None).check()
