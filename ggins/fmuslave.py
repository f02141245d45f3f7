"""The FMI plumbing both pythonfmu slaves share (runs inside the FMUs).

- ``SlaveRuntime``: all Real variables of a slave in one list indexed by value
  reference, so ``setReal``/``getReal`` cost one list operation per value, plus
  logging. Every callback of the slaves catches its exceptions and logs them: in
  pythonfmu 0.7.0 an exception escaping a callback becomes fmi2Fatal with the
  message lost, and the wrapper frees the Python instance, so later calls can
  crash the host.
- ``finish_model_description``: units, exact start values and InitialUnknowns
  that pythonfmu does not write (needed for ``fmpy validate``).
- ``check_build``: refuses a ``ggins`` imported by another FMU of another build.
- ``state_to_bytes`` / ``state_from_bytes``: FMU state serialisation.

Physics stays in the other ggins modules; the slaves only move values.
"""
from __future__ import annotations

import io
import json
import math
import pickle
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

from .fmubuild import UNITS, imported_build_id

def finish_model_description(root: Element, units: dict[str, str],
                             starts: dict[str, float]) -> Element:
    """Complete pythonfmu's model description in place and return it.

    Adds <UnitDefinitions> (after <CoSimulation>, before <LogCategories>),
    ``unit=`` on every Real, start values written with repr() so they round-trip
    exactly (pythonfmu writes 16 digits), ``dependencies=""`` on Outputs (outputs
    change only inside doStep: no direct feedthrough) and <InitialUnknowns>
    listing every output (they depend on the parameters, so no dependency list
    is given: "depends on all knowns").
    """
    used = []
    index_of = {}
    for i, sv in enumerate(root.find("ModelVariables"), start=1):
        name = sv.get("name")
        index_of[name] = i
        real = sv.find("Real")
        if real is None:
            continue
        unit = units[name]
        real.set("unit", unit)
        if unit not in used:
            used.append(unit)
        if name in starts and real.get("start") is not None:
            real.set("start", repr(float(starts[name])))
    ud = Element("UnitDefinitions")
    for u in used:
        ue = SubElement(ud, "Unit", name=u)
        if UNITS[u]:
            SubElement(ue, "BaseUnit", {k: str(v) for k, v in UNITS[u].items()})
    children = list(root)
    pos = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
    root.insert(pos, ud)

    ms = root.find("ModelStructure")
    outputs = ms.find("Outputs")
    if outputs is not None:
        for u in outputs:
            u.set("dependencies", "")
        iu = SubElement(ms, "InitialUnknowns")
        for u in outputs:
            SubElement(iu, "Unknown", index=u.get("index"))
    return root


class _StateUnpickler(pickle.Unpickler):
    """Unpickler for FMU state blobs: builtin containers, numpy arrays, ggins classes.

    Nothing else may be named in a blob, and from ggins only classes (the
    dataclasses of the truth model), so a blob cannot call arbitrary functions.
    """

    _ALLOWED = {
        "builtins": {"list", "dict", "tuple", "set", "frozenset", "float", "int", "complex",
                     "bool", "str", "bytes", "bytearray", "slice", "range"},
        "collections": {"OrderedDict"},
        "numpy": {"ndarray", "dtype"},
        "numpy.core.multiarray": {"_reconstruct", "scalar"},
        "numpy._core.multiarray": {"_reconstruct", "scalar"},
    }

    def find_class(self, module, name):
        if name in self._ALLOWED.get(module, ()):
            return super().find_class(module, name)
        if module == "ggins" or module.startswith("ggins."):
            obj = super().find_class(module, name)
            if isinstance(obj, type):
                return obj
        raise pickle.UnpicklingError(f"FMU state may not contain {module}.{name}")


_STATE_MAGIC = b"GGINS-FMUSTATE-1\n"


def state_to_bytes(state) -> bytes:
    """Serialise an FMU state (a picklable object) behind a magic header."""
    return _STATE_MAGIC + pickle.dumps(state, protocol=4)


def state_from_bytes(blob: bytes):
    """Inverse of state_to_bytes; raises ValueError if the bytes are not one."""
    blob = bytes(blob)
    if not blob.startswith(_STATE_MAGIC):
        raise ValueError("not a serialised ggins FMU state")
    try:
        return _StateUnpickler(io.BytesIO(blob[len(_STATE_MAGIC):])).load()
    except Exception as exc:
        raise ValueError(f"corrupt serialised FMU state: {exc}") from None


def all_finite(values) -> bool:
    """True if every value is finite (fast path: one sum)."""
    s = sum(values)
    if s - s == 0.0:
        return True
    return all(math.isfinite(x) for x in values)


#: Unit and description of every state output (shared by both FMUs), OUTPUT_NAMES order.
STATE_OUTPUTS = {
    **{f"r_{a}": ("m", f"position of the gradiometer centre O, ECEF {a} [m]") for a in "xyz"},
    **{f"v_{a}": ("m/s", f"velocity of O relative to the Earth, ECEF {a} [m/s]") for a in "xyz"},
    **{f"g_{a}": ("m/s2", f"gravity (gravitation + centrifugal) at O, ECEF {a} [m/s2]")
       for a in "xyz"},
    **{f"w_{a}": ("rad/s", f"absolute angular rate of the body, body {a} [rad/s]")
       for a in "xyz"},
    **{f"q_{a}": ("1", f"attitude quaternion body->ECEF, component {a} (scalar first, unit)")
       for a in "wxyz"},
    "lat": ("rad", "geodetic latitude of O, WGS-84 [rad]"),
    "lon": ("rad", "longitude of O, WGS-84 [rad]"),
    "h": ("m", "height of O above the WGS-84 ellipsoid [m]"),
}

_TRIAD_AT = {1: "-L/2 x", 2: "+L/2 x", 3: "-L/2 y", 4: "+L/2 y", 5: "-L/2 z", 6: "+L/2 z"}


def reading_description(name: str) -> str:
    """Description of accelerometer channel ``a<i>_<axis>``."""
    i, ax = int(name[1]), name[3]
    return (f"specific force measured by triad {i} (at {_TRIAD_AT[i]} on body axes), "
            f"body {ax} component [m/s2]")


def check_build(resources, info_name: str):
    """(build info dict or None, problem message or None) for a slave instance.

    Reads the build info the FMU carries in ``resources`` and compares its build
    id with that of the ``ggins`` imported in this process.
    """
    import ggins
    try:
        info = json.loads((Path(str(resources)) / info_name).read_text(encoding="utf-8"))
        want = info["build_id"]
    except Exception as exc:
        return None, f"cannot read {info_name} from the FMU resources ({exc})"
    try:
        have = imported_build_id()
    except Exception as exc:
        have = f"unknown ({type(exc).__name__}: {exc})"
    if have != want:
        return info, (f"ggins version clash: the ggins imported in this process (build "
                      f"{have}, {Path(ggins.__file__).parent}) is not the one this FMU was "
                      f"built with (build {want}). Another FMU or the host imported a "
                      f"different ggins first; rebuild all FMUs from one ggins version.")
    return info, None


class RealSpec:
    """One Real variable of a slave: name, causality, variability, start, unit, description."""

    __slots__ = ("name", "causality", "variability", "start", "unit", "description")

    def __init__(self, name, causality, variability, start, unit, description):
        self.name, self.causality, self.variability = name, causality, variability
        self.start, self.unit, self.description = float(start), unit, description


class SlaveRuntime:
    """Values table, fast getReal/setReal, and logging for one slave instance.

    ``v`` holds every Real in value-reference order (the slave registers its
    Reals first, so the value reference is the index).  Parameters are
    writable until the end of initialisation, inputs always, outputs never;
    a refused write is logged and ignored (it cannot change the call's status
    in pythonfmu).
    """

    def __init__(self, slave, model: str, specs: list):
        from pythonfmu import Real

        self.slave, self.model = slave, model
        self.v = [s.start for s in specs]
        self.n = len(specs)
        self.names = [s.name for s in specs]
        self.units = {s.name: s.unit for s in specs}
        self.causality = [s.causality.name for s in specs]
        self.writable = [c in ("parameter", "input") for c in self.causality]
        self.index = {s.name: i for i, s in enumerate(specs)}
        v = self.v
        for i, s in enumerate(specs):
            var = Real(s.name, causality=s.causality, variability=s.variability,
                       description=s.description,
                       getter=(lambda i=i: v[i]), setter=(lambda x, i=i: self.set_real([i], [x])))
            slave.register_variable(var)
            if var.value_reference != i:
                raise RuntimeError(f"{model}: Reals must be registered first")

    # -- logging ---------------------------------------------------------------
    def log(self, msg: str, status: str = "ok") -> None:
        from pythonfmu.enums import Fmi2Status
        self.slave.log(f"{self.model}: {msg}", getattr(Fmi2Status, status))

    def log_exception(self, where: str, exc: BaseException, status: str = "error") -> None:
        self.log(f"{where}: {type(exc).__name__}: {exc}", status)

    # -- values ----------------------------------------------------------------
    def end_initialisation(self) -> None:
        """Parameters become read-only."""
        self.writable = [c == "input" for c in self.causality]

    def get_real(self, vrs) -> list:
        v = self.v
        try:
            return [v[vr] for vr in vrs] if min(vrs, default=0) >= 0 else self._bad_get(vrs)
        except (IndexError, TypeError):
            return self._bad_get(vrs)

    def _bad_get(self, vrs) -> list:
        out = []
        for vr in vrs:
            if isinstance(vr, int) and 0 <= vr < self.n:
                out.append(self.v[vr])
            else:
                self.log(f"getReal: no Real variable with value reference {vr}", "error")
                out.append(math.nan)
        return out

    def set_real(self, vrs, values) -> None:
        v, w, n = self.v, self.writable, self.n
        for vr, x in zip(vrs, values):
            if 0 <= vr < n and w[vr]:
                v[vr] = float(x)
            elif 0 <= vr < n:
                self.log(f"setReal: {self.causality[vr]} {self.names[vr]} cannot be set now "
                         f"(value {x!r} ignored)", "warning")
            else:
                self.log(f"setReal: no Real variable with value reference {vr}", "error")
