"""Build the FMUs: the pythonfmu ones (SLAVES), the native GGNavigators, the example vehicle.

``build_fmus`` (used by ``build_fmu.py``, ``ggins build`` and the tests) builds the
Python FMUs described below, the native FMI 2.0 and 3.0 navigators (ggins.build.native,
when a C compiler is present), the example vehicle RigidBodyVehicle.fmu (examples/vehicle,
installed as ggins.vehicle_example: the shipped ``vehicle`` scenario drives GGSensor with
it), the reference files beside every navigator FMU and the documentation/ inside every
ggins FMU (ggins.build.docs). ``ensure_fmus`` rebuilds what is missing or stale, and
removes a native FMU of other sources that it cannot rebuild, so that
``ggins.fmi.artifacts.navigator_fmu`` (the navigator a run uses) never picks it;
``stale_reason`` says why an FMU is not current (``ggins validate`` reports it, and
builds nothing).

The Python FMUs (their shared runtime is ggins.fmi.slave)
    Each is a pythonfmu FMI 2.0 co-simulation FMU whose ``resources/`` hold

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
"""
from __future__ import annotations

import json
import shutil
import sys
import tempfile
import warnings
import zipfile
from pathlib import Path

from ggins.fmi.artifacts import (DEFAULT_OUT, SKIP_DIRS, SLAVES, SYSTEM_FILES, build_info_name,
                                 fmu_build_id, package_dir, resource_dir, slave_script,
                                 source_build_id)
from ggins.master.scenario import DEFAULT_SCENARIO, shipped_dir

#: The example vehicle (examples/vehicle, installed as ggins.vehicle_example): the FMU
#: the shipped scenario ``vehicle`` drives GGSensor with, built beside the others.
VEHICLE_FMU = "RigidBodyVehicle.fmu"
_VEHICLE_SOURCES = ("vehicle_slave.py", "rigidbody.py")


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
    from ggins.master.scenario import load

    sc = load(scenario)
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
        if SKIP_DIRS.intersection(rel.parts[:-1]):
            continue
        (target / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(p, target / rel)
    sdir = target / "scenarios"
    sdir.mkdir(parents=True, exist_ok=True)
    (sdir / "__init__.py").write_text('"""Shipped scenario files (bundled copy)."""\n')
    for p in sorted(shipped_dir().glob("*.toml")):
        shutil.copy2(p, sdir / p.name)


def _build_one(model: str, out_dir: Path, info: dict, documentation=None) -> Path:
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
                documentation_folder=documentation,
                canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                canHandleVariableCommunicationStepSize=False)
        finally:
            # pythonfmu leaves the staging folder on sys.path and the slave module
            # imported; drop both so a later build loads the fresh script.
            sys.path[:] = saved_path
            sys.modules.pop(module, None)
    return Path(fmu)


def vehicle_sources() -> list[Path]:
    """The example vehicle's slave script and model (installed package or checkout)."""
    folder = resource_dir("ggins.vehicle_example", "examples/vehicle")
    return [folder / name for name in _VEHICLE_SOURCES]


def build_vehicle(out_dir: str | Path) -> Path:
    """Build the example vehicle (it needs pythonfmu and nothing of ggins) into out_dir."""
    from pythonfmu.builder import FmuBuilder

    script, *project = vehicle_sources()
    saved_path = list(sys.path)
    try:
        fmu = FmuBuilder.build_FMU(script, dest=out_dir, project_files=project)
    finally:
        sys.path[:] = saved_path          # pythonfmu leaves its staging folder on sys.path
        sys.modules.pop(script.stem, None)
    return Path(fmu)


def _navigator_reference_files(defaults, run, folder, fmi):
    from ggins.build import docs as fmudocs
    return fmudocs.write_reference_files(run, folder, fmi)


def _aided_reference_files(defaults, run, folder, fmi):
    from ggins.build import aided_reference
    return aided_reference.write_reference_files(defaults, run, folder, fmi)


#: Native model -> writer of the cross-check reference files beside its FMU:
#: f(navigator defaults, reference run, the FMU's folder, FMI version).
REFERENCE_FILES = {"GGNavigator": _navigator_reference_files,
                   "GGAidedNavigator": _aided_reference_files}


def build_fmus(out_dir: str | Path = DEFAULT_OUT, models=None, note=None,
               platforms=None) -> dict[str, Path]:
    """Build the FMUs into out_dir; return {name: path of the .fmu}.

    ``models``: names among SLAVES (the Python FMUs), "native" (the FMI 2.0 and 3.0 FMUs
    of every native model, ggins.build.native.NATIVE_MODELS) and "vehicle" (the example vehicle, VEHICLE_FMU);
    default all. Every navigator FMU gets its reference
    files beside it, every FMU its documentation/. The native FMUs need a C compiler:
    without one, or if it fails, ``note`` (default: a warning) gets one line saying
    why and the Python FMUs are built all the same. ``platforms``: the native binaries'
    platforms (names in ggins.build.cc.PLATFORMS; default this machine's); one whose
    toolchain is missing is one line to ``note`` and the others are built.
    """
    import ggins

    from ggins.build import docs as fmudocs
    from ggins.build import native as nativebuild

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    models = list(models or (*SLAVES, "native", "vehicle"))
    defaults = navigator_defaults()
    base = {"ggins_version": ggins.__version__}
    infos = {"GGNavigator": {**base, "defaults": defaults,
                             "defaults_from": f"{DEFAULT_SCENARIO} truth state at t = 0"},
             "GGTruth": dict(base), "GGSensor": dict(base)}
    infos["GGAidedNavigator"] = infos["GGNavigator"]
    run = fmudocs.reference_run(defaults)
    built = {}
    with tempfile.TemporaryDirectory(prefix="ggins_docs_") as tmp:
        def docs(name, kind, fmi=2):         # every FMU its own page and reference plot
            return fmudocs.write_documentation(Path(tmp) / f"{name}_{kind}_{fmi}", name, kind,
                                               defaults, fmi, run)

        for m in (m for m in SLAVES if m in models):
            built[m] = _build_one(m, out_dir, infos[m], docs(m, "python"))
        if "GGNavigator" in models:
            fmudocs.write_reference_files(run, out_dir, 2)
        if "native" in models:
            say = note or _warn
            try:
                have = nativebuild.targets(platforms, say)
            except nativebuild.NativeBuildError as exc:
                say(f"native {', '.join(nativebuild.NATIVE_MODELS)} FMUs not built: {exc}")
                have = []
            for m in nativebuild.NATIVE_MODELS.values() if have else ():
                try:
                    for fmi in m.c_files:
                        path = nativebuild.build_native_fmu(fmi, out_dir, defaults,
                                                            docs(m.identifier, "native", fmi),
                                                            platforms=have, model=m.identifier)
                        if m.identifier in REFERENCE_FILES:
                            REFERENCE_FILES[m.identifier](defaults, run, path.parent, fmi)
                        built[m.fmu(fmi).as_posix()] = path
                except nativebuild.NativeBuildError as exc:
                    say(f"native {m.identifier} FMUs not built: {exc}")
    if "vehicle" in models:
        built["vehicle"] = build_vehicle(out_dir)
    return built


def stale_reason(out_dir: str | Path, model: str, current: str | None = None) -> str | None:
    """Why ``model``'s FMU in out_dir is not the one these sources build (missing, not a
    readable FMU, built from other ggins sources by its build id, or older than its slave
    script or a shipped scenario, neither of which is hashed); None when it is current."""
    fmu = Path(out_dir) / f"{model}.fmu"
    if not fmu.is_file():
        return "missing"
    if not zipfile.is_zipfile(fmu):
        return "not a readable FMU (not a zip archive)"
    built = fmu_build_id(fmu)
    if built is None:
        return "not a readable FMU of this model (no build id in its resources)"
    if built != (current or source_build_id()):
        return f"stale: built from other ggins sources (build {built})"
    try:
        newest = max((p.stat().st_mtime for p in shipped_dir().glob("*.toml")), default=0.0)
        if fmu.stat().st_mtime < max(slave_script(model).stat().st_mtime, newest):
            return "stale: older than its slave script or a shipped scenario"
    except OSError:
        return "stale: cannot compare its age with its sources"
    return None


def stale_fmus(out_dir: str | Path = DEFAULT_OUT) -> list[str]:
    """Models whose FMU in out_dir is missing or stale (:func:`stale_reason`)."""
    current = source_build_id()
    return [m for m in SLAVES if stale_reason(out_dir, m, current) is not None]


def vehicle_stale(out_dir: str | Path) -> bool:
    """True when the example vehicle's FMU in out_dir is missing or older than its sources."""
    fmu = Path(out_dir) / VEHICLE_FMU
    try:
        return fmu.stat().st_mtime < max(p.stat().st_mtime for p in vehicle_sources())
    except (OSError, FileNotFoundError):
        return True


def ensure_fmus(out_dir: str | Path = DEFAULT_OUT, note=None) -> str | None:
    """Build the FMUs in out_dir that are missing or stale. Returns None, or why the
    native navigator FMUs are not there although they were to be: their rebuild failed
    (the compiler's message), or they were of other sources and there is no compiler.

    A native FMU not of the current sources is never left to run: when it cannot be
    rebuilt it is removed. System descriptions already in out_dir (OSP, SSP, container)
    hold or name the FMUs, so they are rewritten after a change rather than left stale.
    ``note``, if given, is called with a one-line message before building, and with
    the native build's failure (default: a warning).
    """
    from ggins.build import cc as cbuild
    from ggins.build import native as nativebuild

    out_dir = Path(out_dir)
    stale = stale_fmus(out_dir)
    has_cc = cbuild.find_cc() is not None
    native = {(m.identifier, fmi): out_dir / m.fmu(fmi)
              for m in nativebuild.NATIVE_MODELS.values() for fmi in m.c_files}
    # The native sources are looked at only when a native FMU can be built or is there.
    defaults = navigator_defaults() if has_cc or any(p.is_file() for p in native.values()) \
        else None
    if has_cc and nativebuild.stale_natives(out_dir, defaults):
        stale.append("native")
    if vehicle_stale(out_dir):
        stale.append("vehicle")
    problem = []

    def failed(message):                            # the native FMUs' failure, said once
        problem.append(message)
        (note or _warn)(message)

    had_systems = any((out_dir / f).exists() for f in SYSTEM_FILES)
    if stale:
        if note is not None:
            names = [f"{m}.fmu" if m in SLAVES else VEHICLE_FMU if m == "vehicle"
                     else "the native FMUs" for m in stale]
            note(f"building {', '.join(names)} into {out_dir} "
                 "(missing or built from other sources)")
        build_fmus(out_dir, stale, note=failed)
    old = [native[key] for key in (nativebuild.stale_natives(out_dir, defaults) if defaults
                                   else ()) if native[key].is_file()]
    for path in old:                                # never run an older binary
        path.unlink()
    if old and not problem:
        failed(f"native {', '.join(sorted({p.stem for p in old}))} FMUs of other sources "
               "removed: no C compiler (cc) on PATH to rebuild them")
    if had_systems and (stale or old):
        from ggins.build.systems import write_systems
        write_systems(out_dir)
    return problem[0] if problem else None


def _warn(message):
    warnings.warn(message, stacklevel=3)
