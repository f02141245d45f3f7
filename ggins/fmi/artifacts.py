"""The built FMUs as files: their names, where they are built, which build made them.

What the master, the slaves and the builders share about the FMUs without building
anything: the model identifiers and their slave scripts (``SLAVES``), the output folder,
the default experiment, the paths of the native FMUs, the navigator a run uses
(:func:`navigator_fmu`) and the build id, a hash of the ``ggins`` sources, that every
FMU records and every Python slave checks (:func:`source_build_id`).
"""
from __future__ import annotations

import hashlib
import importlib.resources
import json
import zipfile
from pathlib import Path

from ggins.fmi.variables import NAVIGATOR


#: modelIdentifier -> slave script file name (in the ggins.fmu_src package).
SLAVES = {"GGNavigator": "ggnavigator_slave.py", "GGTruth": "ggtruth_slave.py",
          "GGSensor": "ggsensor_slave.py",
          "GGAidedNavigator": "ggaided_slave.py"}   # the aided navigator (ggins.nav.aided)
#: System descriptions written beside the FMUs by ``ggins build`` (ggins.build.systems).
SYSTEM_FILES = ("OspSystemStructure.xml", "GGSystem.ssp", "GGSystem.fmu")
#: Default output folder of build_fmu.py / ggins build (git-ignored).
DEFAULT_OUT = Path("build") / "fmu"
#: Default experiment written into every model description: the reference run (10 s at
#: 100 Hz, ggins.build.docs), so that a plain ``fmpy simulate GGNavigator.fmu --input-file
#: GGNavigator_in.csv`` reproduces GGNavigator_ref.csv.
DEFAULT_EXPERIMENT = {"start_time": 0.0, "stop_time": 10.0, "step_size": 0.01}

#: Data folders of the installed package: not ggins code, neither hashed nor bundled.
SKIP_DIRS = {"__pycache__", "scenarios", "fmu_src", "native", "vehicle_example"}


def native_fmu(model: str, fmi: int) -> Path:
    """Where the native FMI ``fmi`` FMU of ``model`` (a model identifier) goes, relative
    to the output folder: native/fmi<fmi>/<model>.fmu."""
    return Path("native") / f"fmi{fmi}" / f"{model}.fmu"


AIDED_MODEL = "GGAidedNavigator"
#: Where each native GGNavigator FMU goes, relative to the output folder, by FMI version.
NATIVE_FMUS = {fmi: native_fmu(NAVIGATOR.identifier, fmi) for fmi in (2, 3)}


# --------------------------------------------------------------------------- #
# Where things are (installed package or source checkout).
# --------------------------------------------------------------------------- #

def package_dir() -> Path:
    """Folder of the imported ``ggins`` package."""
    import ggins
    return Path(ggins.__file__).resolve().parent


def resource_dir(package: str, fallback: str) -> Path:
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


def slave_script(model: str) -> Path:
    """Path of the slave script of ``model`` ('GGNavigator' or 'GGTruth')."""
    return resource_dir("ggins.fmu_src", "fmu_src") / SLAVES[model]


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
                   if not SKIP_DIRS.intersection(p.relative_to(root).parts[:-1]))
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


#: The navigators a run can use: the free-inertial native FMI 2.0 or FMI 3.0 FMU or the
#: pythonfmu one, or the aided one (GGAidedNavigator, pythonfmu).
NAVIGATORS = ("native", "native-fmi3", "python", "aided")


def navigator_fmu(fmu_dir: str | Path, navigator: str | None = None,
                  aided: bool = False) -> Path:
    """The navigator FMU in fmu_dir: ``navigator`` "native" (native/fmi2/GGNavigator.fmu),
    "native-fmi3" (native/fmi3/GGNavigator.fmu), "python" (GGNavigator.fmu), "aided"
    (GGAidedNavigator.fmu) or None: the native FMI 2.0 one when it is built, else Python.
    ``aided``: the aided navigator, native ("native", "native-fmi3":
    native/fmi{2,3}/GGAidedNavigator.fmu) or Python (any other choice)."""
    if navigator is None:
        navigator = "native" if (Path(fmu_dir) / NATIVE_FMUS[2]).is_file() else "python"
    if navigator not in NAVIGATORS:
        raise ValueError(f"navigator must be one of {', '.join(NAVIGATORS)}, got {navigator!r}")
    fmi = 3 if navigator == "native-fmi3" else 2
    if aided:
        return Path(fmu_dir) / (native_fmu(AIDED_MODEL, fmi) if navigator.startswith("native")
                                else f"{AIDED_MODEL}.fmu")
    if navigator == "python":
        return Path(fmu_dir) / "GGNavigator.fmu"
    if navigator == "aided":
        return Path(fmu_dir) / f"{AIDED_MODEL}.fmu"
    return Path(fmu_dir) / NATIVE_FMUS[fmi]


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
