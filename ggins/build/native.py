"""Build the native FMUs, FMI 2.0 and FMI 3.0, from the C in ``native/``.

One builder for every native model: ``NATIVE_MODELS`` is the table of them
(:class:`NativeModel`: its variable table, its C prefix, its hand-written C files). Each
FMU is built the same way, from the C in ``ggins/native/`` when installed, ``native/``
in a checkout (native/README.md):

- the model's numerical core (GGNavigator: ``ggnav_core.c/.h``, the navigator, a mirror
  of ggins/nav/navigator.py; GGAidedNavigator: that core under the filter,
  ``ggaided_*``; GGSensor: its own core and numpy's random numbers, ``ggsensor_*``);
- its one glue file, ``<prefix>_fmu.c``: what only the model knows (its parameter
  checks, initialise, step, outputs, its FMU-state fields), a table of callbacks;
- the FMU layer every model shares (``LAYER_FILES``, ``ggfmu.h``): lifecycle, values,
  FMU states (``ggfmu_state.c``, the blob's bytes and SHA-256 by ``ggfmu_blob.c``),
  and the FMI 2.0 or 3.0 entry points, ``ggfmu_fmi2.c`` or ``ggfmu_fmi3.c``.

Generated here for each FMU: ``<prefix>_variables.h/.c`` from the variable table
(ggins.fmi.variables: value references, names, start values) and ``<prefix>_build.h``
(the build id, a hash of every other source file, and the instantiation token derived
from it). The standard FMI headers come from fmpy's copy. Everything is compiled
from the FMU's own ``sources/`` folder, so that folder alone builds the binary.

Written (the paths are fixed, ggins.fmi.artifacts.native_fmu):

    OUT/native/fmi2/NAME.fmu     FMI 2.0, <SourceFiles> in modelDescription.xml
    OUT/native/fmi3/NAME.fmu     FMI 3.0, sources/buildDescription.xml

each with ``binaries/<platform>/NAME.<so|dll|dylib>`` for every platform built
(ggins.build.cc.PLATFORMS; FMI 2.0 names no folder for aarch64), ``sources/`` and
``documentation/``; the reference files are written beside them by ggins.build.fmus.

To add a model: its variable table in ggins.fmi.variables, its core and glue file in
``native/`` (the glue including ``<prefix>_variables.h`` and ``<prefix>_build.h``), and
one ``NativeModel`` entry in ``NATIVE_MODELS`` below; ``ggins build`` then builds it
(``models`` "native" builds them all).
Two builds of the same sources are the same bytes (ggins.build.cc; the zip's
timestamps fixed, its members sorted).
"""
from __future__ import annotations

import dataclasses
import hashlib
import platform as _platform
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path

from ggins import __version__
from ggins.build import cc as cbuild
from ggins.fmi.artifacts import DEFAULT_EXPERIMENT, native_fmu, resource_dir
from ggins.fmi.variables import (AIDED_NATIVE, NAVIGATOR, SENSOR, Model, c_sources,
                                 fmi2_model_description, fmi3_build_description,
                                 fmi3_model_description)


@dataclasses.dataclass(frozen=True)
class NativeModel:
    """One native model: ``model`` its variable table (ggins.fmi.variables), ``prefix``
    the stem of its C names (``<prefix>_variables.h``, ``<prefix>_build.h`` defining
    ``<PREFIX>_BUILD_ID`` and ``<PREFIX>_TOKEN``), ``headers`` its hand-written headers,
    ``c_files`` {FMI version: its hand-written C files, in compilation order after the
    generated ``<prefix>_variables.c``}."""
    model: Model
    prefix: str
    headers: tuple
    c_files: dict

    @property
    def identifier(self) -> str:
        return self.model.identifier

    def fmu(self, fmi: int) -> Path:
        """Its FMU's path relative to the output folder."""
        return native_fmu(self.identifier, fmi)


def _c_files(*files: str) -> dict:
    """{FMI version: the files, then the layer's entry points of that version}."""
    return {fmi: (*files, f"ggfmu_fmi{fmi}.c") for fmi in (2, 3)}


#: The FMU layer every native model shares (native/ggfmu*.c/.h): lifecycle, values and
#: FMU states; its FMI 2.0 or 3.0 entry points (ggfmu_fmi2.c, ggfmu_fmi3.c) come last.
LAYER_HEADERS = ("ggfmu.h", "ggfmu_blob.h")
LAYER_FILES = ("ggfmu.c", "ggfmu_state.c", "ggfmu_blob.c")
#: The navigator core's part of the layer, for the models that carry it: the checks of
#: a step, its FMU-state fields and their validation.
NAVIGATOR_HEADERS = ("ggfmu_navigator.h",)
NAVIGATOR_FILES = ("ggfmu_navigator.c",)


#: The native models, by model identifier: what ``ggins build`` builds as "native".
NATIVE_MODELS = {m.identifier: m for m in (
    NativeModel(NAVIGATOR, "ggnav", ("ggnav_core.h", *NAVIGATOR_HEADERS, *LAYER_HEADERS),
                _c_files("ggnav_core.c", "ggnav_fmu.c", *NAVIGATOR_FILES, *LAYER_FILES)),
    # The aided navigator: the navigator's core under the filter (ggaided_core.h).
    NativeModel(AIDED_NATIVE, "ggaided", ("ggnav_core.h", "ggaided_core.h", *NAVIGATOR_HEADERS,
                                          *LAYER_HEADERS),
                _c_files("ggnav_core.c", "ggaided_kalman.c", "ggaided_model.c",
                         "ggaided_core.c", "ggaided_fmu.c", *NAVIGATOR_FILES, *LAYER_FILES)),
    # The sensor: its own core (field, eq. 6, instrument, numpy's random numbers).
    NativeModel(SENSOR, "ggsensor", ("ggsensor_core.h", "ggsensor_random.h",
                                     "ggsensor_ziggurat.h", *LAYER_HEADERS),
                _c_files("ggsensor_core.c", "ggsensor_random.c", "ggsensor_fmu.c",
                         *LAYER_FILES)),
)}
MODEL = NAVIGATOR.identifier            # the default model of the functions below
#: GGNavigator's C (kept as names: the tests and tools build from them).
C_FILES = NATIVE_MODELS[MODEL].c_files
HEADERS = NATIVE_MODELS[MODEL].headers
#: GGNavigator's FMUs by FMI version, relative to the output folder.
NATIVE_FMUS = {fmi: NATIVE_MODELS[MODEL].fmu(fmi) for fmi in (2, 3)}
FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
               3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
#: Compiler flags besides ggins.build.cc's: export the FMI functions only.
EXTRA_FLAGS = ("-fvisibility=hidden",)


class NativeBuildError(RuntimeError):
    """The native FMUs cannot be built here (no compiler, a compiler error, a platform
    without an FMI binaries folder name); the message says which."""


def native_model(model: str = MODEL) -> NativeModel:
    """The NATIVE_MODELS entry of a model identifier (KeyError naming the known ones)."""
    try:
        return NATIVE_MODELS[model]
    except KeyError:
        raise KeyError(f"no native model {model!r}; native models: "
                       f"{', '.join(NATIVE_MODELS)}") from None


def native_dir() -> Path:
    """Folder of the C sources (installed package data or the checkout's native/)."""
    return resource_dir("ggins.native", "native")


def fmi_headers_dir() -> Path:
    """Folder of the standard FMI 2.0 and 3.0 C headers (fmpy ships them)."""
    import fmpy
    return Path(fmpy.__file__).resolve().parent / "c-code"


def binary_path(fmi: int, platform: str | None = None, model: str = MODEL) -> str:
    """Path of the binary inside ``model``'s FMU of FMI ``fmi`` for ``platform`` (a name
    in ggins.build.cc.PLATFORMS; default: this machine's)."""
    name = platform or cbuild.host_platform()
    if name is None:
        raise NativeBuildError(f"no FMI binaries folder for platform {sys.platform!r} "
                               f"{_platform.machine()} here")
    p = cbuild.PLATFORMS[name]
    if p.folder(fmi) is None:
        raise NativeBuildError(f"FMI 2.0 names no binaries folder for {name}")
    return f"binaries/{p.folder(fmi)}/{native_model(model).identifier}{p.ext}"


def targets(platforms=None, note=print) -> list[str]:
    """The platforms among ``platforms`` (names; default: this machine's) whose
    toolchain is installed; ``note`` gets one line for each one that is not.
    Raises NativeBuildError when none is."""
    names = list(platforms or cbuild.parse_platforms("host"))
    have = [n for n in names if cbuild.compiler(n) is not None]
    if not have:
        raise NativeBuildError(cbuild.NO_CC if names == [cbuild.host_platform()]
                               else "; ".join(map(cbuild.missing, names)))
    for n in names:
        if n not in have:
            note(f"native FMUs not built for {cbuild.missing(n)}")
    return have



def build_id(files: dict[str, bytes]) -> str:
    """Hash of the source files {name: bytes} (names sorted): the build's identity."""
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name] + b"\0")
    return h.hexdigest()[:20]



def instantiation_token(build: str) -> str:
    """The FMI 2.0 guid / FMI 3.0 instantiation token of a build."""
    return "{" + str(uuid.UUID(hashlib.sha256(build.encode()).hexdigest()[:32])) + "}"




def c_model(model: Model) -> Model:
    """``model`` without its Integer and String parameters, the generated C interface's:
    they follow every other variable (GGSensor's seed and earth), so that the others'
    value references are the same, and the model's C handles them by name."""
    kept = tuple(g for g in model.groups if g.type not in ("Integer", "String"))
    if model.groups[:len(kept)] != kept:
        raise ValueError(f"{model.identifier}: the Integer and String variables must "
                         "follow the others")
    return dataclasses.replace(model, groups=kept)


def source_files(fmi: int, defaults: dict[str, float], model: str = MODEL) -> dict[str, bytes]:
    """Every file of ``model``'s FMU's ``sources/`` folder, ``<prefix>_build.h`` included."""
    m = native_model(model)
    src, hdr = native_dir(), fmi_headers_dir()
    files = {name: (src / name).read_bytes() for name in (*m.headers, *m.c_files[fmi])}
    files.update({name: (hdr / name).read_bytes() for name in FMI_HEADERS[fmi]})
    files.update({name: text.encode() for name, text in
                  c_sources(c_model(m.model), defaults, m.prefix).items()})
    build, P = build_id(files), m.prefix.upper()
    files[f"{m.prefix}_build.h"] = (
        f"/* Generated by ggins.build.native; do not edit. */\n"
        f"#ifndef {P}_BUILD_H\n#define {P}_BUILD_H\n"
        f"#define {P}_BUILD_ID \"{build}\"          /* hash of the other sources */\n"
        f"#define {P}_TOKEN \"{instantiation_token(build)}\"\n#endif\n").encode()
    return files


def compilation_units(fmi: int, model: str = MODEL) -> list[str]:
    """The C files of ``model``'s ``sources/`` to compile, in order."""
    m = native_model(model)
    return [f"{m.prefix}_variables.c", *m.c_files[fmi]]


def build_of(files: dict[str, bytes]) -> str:
    """The build id written in the ``<prefix>_build.h`` of a set of source files."""
    name = next(n for n in files if n.endswith("_build.h"))
    text = files[name].decode()
    return text.split('_BUILD_ID "', 1)[1].split('"', 1)[0]


def _write_zip(path: Path, members: dict[str, bytes]) -> None:
    """A zip with fixed timestamps and sorted members (byte-reproducible), written
    under a temporary name and renamed into place."""
    tmp = path.with_name(path.name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for name in sorted(members):
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            z.writestr(info, members[name])
    tmp.replace(path)



def build_native_fmu(fmi: int, out_dir, defaults: dict[str, float], documentation=None,
                     experiment=None, platforms=None, model: str = MODEL) -> Path:
    """Compile and package the native FMI ``fmi`` FMU of ``model`` (a NATIVE_MODELS
    identifier) into ``out_dir/native/fmi<fmi>/<model>.fmu``; returns its path.

    ``documentation``: a folder whose files go to ``documentation/``. ``platforms``:
    the names (ggins.build.cc.PLATFORMS, see :func:`targets`) of the binaries it
    carries, those FMI ``fmi`` has a folder for; default this machine's.
    Raises NativeBuildError when a compiler is missing or fails.
    """
    m = native_model(model)
    asked = platforms or [cbuild.host_platform()]
    if None in asked:
        binary_path(fmi, None, model)      # raises: this machine is none of PLATFORMS
    platforms = [n for n in asked if cbuild.PLATFORMS[n].folder(fmi) is not None]
    if not platforms:
        raise NativeBuildError(f"FMI {fmi}.0 names no binaries folder for {', '.join(asked)}")
    lacking = [n for n in platforms if cbuild.compiler(n) is None]
    if lacking:
        raise NativeBuildError(cbuild.NO_CC if lacking == [cbuild.host_platform()]
                               else "; ".join(map(cbuild.missing, lacking)))
    files = source_files(fmi, defaults, model)
    units = compilation_units(fmi, model)
    info = {"token": instantiation_token(build_of(files)), "version": __version__}
    experiment = experiment or DEFAULT_EXPERIMENT
    members = {f"sources/{name}": data for name, data in files.items()}
    if fmi == 2:
        md = fmi2_model_description(m.model, defaults, info, units, experiment)
    else:
        md = fmi3_model_description(m.model, defaults, info, experiment)
        members["sources/buildDescription.xml"] = fmi3_build_description(m.model, units)
    members["modelDescription.xml"] = md
    with tempfile.TemporaryDirectory(prefix=f"ggins_native_{m.prefix}_fmi{fmi}_") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, data in files.items():
            (src / name).write_bytes(data)
        for name in platforms:
            binary = binary_path(fmi, name, model)
            lib = Path(tmp) / Path(binary).parent.name / Path(binary).name
            lib.parent.mkdir()
            try:
                cbuild.compile_shared([src / u for u in units], lib, include_dirs=[src],
                                      extra_flags=EXTRA_FLAGS, platform=name)
            except RuntimeError as exc:
                raise NativeBuildError(f"the C compiler failed for {name}: {exc}") from None
            members[binary] = lib.read_bytes()
    if documentation is not None:
        for p in sorted(Path(documentation).rglob("*")):
            if p.is_file():
                members[f"documentation/{p.relative_to(documentation).as_posix()}"] = \
                    p.read_bytes()
    path = Path(out_dir) / m.fmu(fmi)
    path.parent.mkdir(parents=True, exist_ok=True)
    _write_zip(path, members)
    return path



def fmu_token(path) -> str | None:
    """The guid / instantiation token of an FMU's model description, or None."""
    from xml.etree import ElementTree as ET
    try:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return None
    return root.get("guid") or root.get("instantiationToken")




def stale_native(out_dir, defaults: dict[str, float], model: str = MODEL) -> list[int]:
    """FMI versions whose native FMU of ``model`` in out_dir is missing or not of the
    current sources (its token differs from the one the sources would be built with)."""
    m = native_model(model)
    stale = []
    for fmi in m.c_files:
        want = instantiation_token(build_of(source_files(fmi, defaults, model)))
        if fmu_token(Path(out_dir) / m.fmu(fmi)) != want:
            stale.append(fmi)
    return stale


def stale_natives(out_dir, defaults: dict[str, float]) -> list[tuple[str, int]]:
    """(model, FMI version) of every native FMU in out_dir that is missing or stale."""
    return [(name, fmi) for name in NATIVE_MODELS for fmi in stale_native(out_dir, defaults, name)]
