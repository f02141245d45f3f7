"""Build the two FMUs (GGNavigator, GGTruth), and the FMI plumbing their slaves share.

Building (``build_fmus``; used by ``build_fmu.py``, ``ggins build`` and the tests)
    Each FMU is a pythonfmu FMI 2.0 co-simulation FMU whose ``resources/`` hold

    - the slave script (``ggnavigator_slave.py`` / ``ggtruth_slave.py``: unique
      module names, so both FMUs load in one process);
    - a copy of the ``ggins`` package with the shipped scenarios as
      ``ggins/scenarios/*.toml`` (the installed layout), so a host needs only a
      Python with numpy;
    - ``<slave>_build.json``: the build id (:func:`source_build_id`, a hash of the
      ``ggins`` sources) and, for the navigator, its initial-state parameter
      defaults, computed here from the truth model of the default scenario
      (``flight``) so that the two FMUs with default parameters form a
      consistent system.

    Two FMUs share one ``sys.modules``: the second imports whatever ``ggins`` the
    first (or the host) imported.  Each slave therefore compares the build id of
    the ``ggins`` it imported with its own and refuses to run, with a logged
    error, when they differ.

Slave plumbing (``SlaveRuntime``, ``finish_model_description``)
    All Real variables of a slave live in one list indexed by value reference,
    so ``setReal``/``getReal`` cost one list operation per value.  Every
    callback catches its exceptions and logs them: in pythonfmu 0.7.0 an
    exception escaping a callback becomes fmi2Fatal with the message lost, and
    the wrapper frees the Python instance, so later calls can crash the host.
"""
from __future__ import annotations

import argparse
import hashlib
import importlib.resources
import io
import json
import math
import pickle
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

#: modelIdentifier -> slave script file name (in the ggins.fmu_src package).
SLAVES = {"GGNavigator": "ggnavigator_slave.py", "GGTruth": "ggtruth_slave.py"}
#: Default output folder of build_fmu.py / ggins build (git-ignored).
DEFAULT_OUT = Path("build") / "fmu"
#: Scenario whose truth initial state gives the navigator's parameter defaults.
DEFAULT_SCENARIO = "flight"
#: Default experiment written into both model descriptions.
DEFAULT_EXPERIMENT = {"start_time": 0.0, "stop_time": 60.0, "step_size": 0.01}

#: Units used by the slaves: name -> SI base-unit exponents (FMI 2.0 BaseUnit).
UNITS = {
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "1": {},
    # root PSD of acceleration noise, m/s²/√Hz = m·s^-1.5: not integer exponents,
    # so no BaseUnit is given.
    "m/s2/Hz0.5": None,
}

_SKIP_DIRS = {"__pycache__", "scenarios", "fmu_src"}


# --------------------------------------------------------------------------- #
# Where things are (installed package or source checkout).
# --------------------------------------------------------------------------- #

def package_dir() -> Path:
    """Folder of the imported ``ggins`` package."""
    import ggins
    return Path(ggins.__file__).resolve().parent


def _resource_dir(package: str, fallback: str) -> Path:
    """Folder of an installed data package, or its top-level folder in a checkout."""
    try:
        p = Path(str(importlib.resources.files(package)))
        if p.is_dir():
            return p
    except (ModuleNotFoundError, TypeError):
        pass
    p = package_dir().parent / fallback
    if p.is_dir():
        return p
    raise FileNotFoundError(f"cannot find the {package} data (looked for the installed "
                            f"package and for {p})")


def scenario_dir() -> Path:
    """Folder holding the shipped ``*.toml`` scenarios."""
    return _resource_dir("ggins.scenarios", "scenarios")


def slave_script(model: str) -> Path:
    """Path of the slave script of ``model`` ('GGNavigator' or 'GGTruth')."""
    return _resource_dir("ggins.fmu_src", "fmu_src") / SLAVES[model]


def build_info_name(model: str) -> str:
    """File name of the build-info JSON inside ``resources/`` of ``model``'s FMU."""
    return SLAVES[model].replace("_slave.py", "_build.json")


def source_build_id(pkg_dir: str | Path | None = None) -> str:
    """Hash of the ``ggins`` sources (every ``*.py`` under the package folder).

    The same function identifies the copy bundled in an FMU and the package a
    host imported, so a slave can tell whether the ``ggins`` it runs on is the
    one it was built with. Data subpackages (scenarios, fmu_src) are left out:
    they sit inside the package only when installed.
    """
    root = Path(pkg_dir) if pkg_dir is not None else package_dir()
    h = hashlib.sha256()
    files = sorted(p for p in root.rglob("*.py")
                   if not _SKIP_DIRS.intersection(p.relative_to(root).parts[:-1]))
    for p in files:
        h.update(p.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:20]


_IMPORTED_ID: dict[str, str] = {}


def imported_build_id() -> str:
    """Build id of the ggins imported in this process, hashed once per process.

    Once hashed it is not recomputed: the code in memory is what was imported,
    whatever happens to the files later.
    """
    key = str(package_dir())
    if key not in _IMPORTED_ID:
        _IMPORTED_ID[key] = source_build_id(key)
    return _IMPORTED_ID[key]


# --------------------------------------------------------------------------- #
# Build.
# --------------------------------------------------------------------------- #

def navigator_defaults(scenario: str = DEFAULT_SCENARIO) -> dict[str, float]:
    """Initial-state parameter defaults of GGNavigator: the truth state at t = 0.

    Keys r0_x … q0_z; values [m, m/s, m/s², rad/s, -] taken from the truth model
    of the shipped ``scenario`` (no injected errors), plus ``L`` and ``omega_e``.
    """
    import numpy as np

    from ggins import OUTPUT_NAMES
    from ggins.scenario import loads

    path = scenario_dir() / f"{scenario}.toml"
    sc = loads(path.read_text(encoding="utf-8"), source=path.name, name=scenario)
    _, state = sc.truth(sc.step).sample(np.array([0.0]))
    s = dict(zip(OUTPUT_NAMES, (float(x) for x in state[0])))
    out = {"L": float(sc.gradiometer.L), "omega_e": float(sc.omega_e)}
    for src, dst in (("r", "r0"), ("v", "v0"), ("g", "g0"), ("w", "w0")):
        for ax in "xyz":
            out[f"{dst}_{ax}"] = s[f"{src}_{ax}"]
    for ax in "wxyz":
        out[f"q0_{ax}"] = s[f"q_{ax}"]
    return out


def _stage_ggins(dest: Path) -> None:
    """Copy ggins (sources only) and the shipped scenarios into dest/ggins."""
    src = package_dir()
    target = dest / "ggins"
    for p in sorted(src.rglob("*.py")):
        rel = p.relative_to(src)
        if _SKIP_DIRS.intersection(rel.parts[:-1]):
            continue
        (target / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(p, target / rel)
    sdir = target / "scenarios"
    sdir.mkdir(parents=True, exist_ok=True)
    (sdir / "__init__.py").write_text('"""Shipped scenario files (bundled copy)."""\n')
    for p in sorted(scenario_dir().glob("*.toml")):
        shutil.copy2(p, sdir / p.name)


def _build_one(model: str, out_dir: Path, info: dict) -> Path:
    from pythonfmu.builder import FmuBuilder

    script = slave_script(model)
    with tempfile.TemporaryDirectory(prefix=f"ggins_{model}_") as tmp:
        stage = Path(tmp)
        shutil.copy2(script, stage / script.name)
        _stage_ggins(stage)
        info = {**info, "build_id": source_build_id(stage / "ggins")}   # what is shipped
        info_file = stage / build_info_name(model)
        info_file.write_text(json.dumps(info, indent=1, sort_keys=True))
        module = script.stem
        saved_path = list(sys.path)
        try:
            fmu = FmuBuilder.build_FMU(
                stage / script.name, dest=out_dir, project_files=[stage / "ggins", info_file],
                canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                canHandleVariableCommunicationStepSize=False)
        finally:
            # pythonfmu leaves the staging folder on sys.path and the slave module
            # imported; drop both so a later build loads the fresh script.
            sys.path[:] = saved_path
            sys.modules.pop(module, None)
    return Path(fmu)


def build_fmus(out_dir: str | Path = DEFAULT_OUT, models=None) -> dict[str, Path]:
    """Build the FMUs into out_dir; return {modelIdentifier: path of the .fmu}."""
    import ggins

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    base = {"ggins_version": ggins.__version__}
    infos = {"GGNavigator": {**base, "defaults": navigator_defaults(),
                             "defaults_from": f"{DEFAULT_SCENARIO} truth state at t = 0"},
             "GGTruth": dict(base)}
    return {m: _build_one(m, out_dir, infos[m]) for m in (models or SLAVES)}


def fmu_build_id(fmu: str | Path) -> str | None:
    """Build id recorded in a built FMU, or None if unreadable."""
    fmu = Path(fmu)
    for model in SLAVES:
        if fmu.stem == model:
            break
    else:
        return None
    try:
        with zipfile.ZipFile(fmu) as z:
            return json.loads(z.read(f"resources/{build_info_name(model)}"))["build_id"]
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None


def stale_fmus(out_dir: str | Path = DEFAULT_OUT) -> list[str]:
    """Models whose FMU in out_dir is missing or built from other ggins sources."""
    current = source_build_id()
    return [m for m in SLAVES if fmu_build_id(Path(out_dir) / f"{m}.fmu") != current]


def ensure_fmus(out_dir: str | Path = DEFAULT_OUT) -> dict[str, Path]:
    """Build the FMUs in out_dir that are missing or stale; return all paths."""
    stale = stale_fmus(out_dir)
    if stale:
        build_fmus(out_dir, stale)
    return {m: Path(out_dir) / f"{m}.fmu" for m in SLAVES}


def main(argv=None) -> int:
    """``python build_fmu.py [--out DIR] [--no-systems]``."""
    ap = argparse.ArgumentParser(prog="build_fmu.py", description=(
        "Build GGNavigator.fmu and GGTruth.fmu (and the default system's OSP, SSP "
        "and container descriptions) into DIR."))
    ap.add_argument("--out", default=str(DEFAULT_OUT), metavar="DIR",
                    help=f"output folder (default: {DEFAULT_OUT})")
    ap.add_argument("--no-systems", action="store_true",
                    help="build the two FMUs only (no OSP/SSP/container files)")
    args = ap.parse_args(argv)
    try:
        paths = build_fmus(args.out)
        for p in paths.values():
            print(f"built {p}")
        if not args.no_systems:
            try:
                from ggins.systems import write_systems
            except ImportError:
                write_systems = None
            if write_systems is not None:
                for p in write_systems(args.out).values():
                    print(f"wrote {p}")
    except (OSError, ValueError, RuntimeError) as exc:
        print(f"build_fmu: error: {exc}", file=sys.stderr)
        return 1
    return 0


# --------------------------------------------------------------------------- #
# Slave plumbing (runs inside the FMUs).
# --------------------------------------------------------------------------- #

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
