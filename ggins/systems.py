"""System descriptions of the default ggins system for other FMI importers.

The default system is the truth FMU feeding the navigator FMU: the 18
accelerometer readings ``a1_x … a6_z`` (m/s², body axes) are connected one to
one, at a fixed communication step of 0.01 s (100 Hz).  The navigator is the
native FMI 2.0 FMU (``native/fmi2/GGNavigator.fmu``) when it is built, else the
Python one: the two have the same variables, so the descriptions differ only in
the navigator's file, and with the native navigator only the truth needs Python.  The navigator's
initial-state parameter defaults equal the initial state of the truth's default
scenario, so the two FMUs with default parameters form a consistent system and
no parameter needs to be set.

Three descriptions are written next to the two FMUs, for three importers:

``OspSystemStructure.xml``
    Open Simulation Platform (libcosim / libcosimpy, ``cosim run``).  FMU paths
    are relative to the file's folder.
``GGSystem.ssp``
    SSP 1.0 archive: ``SystemStructure.ssd`` plus both FMUs under
    ``resources/``, with the 18 connections (libcosim's ``from_ssp_file`` and
    other SSP tools).  fmpy 0.3.32's ``simulate_ssp`` reads it but is not a
    correct master for this system: its connectors start at 0 and the truth's
    outputs at t0 are never read, so the navigator's first step gets zero
    readings (and its rows pair post-step values with the pre-step time).
``GGSystem.fmu``
    One FMI 2.0 co-simulation FMU built with fmpy's container generator.  It
    holds both FMUs and exposes the navigator's outputs as ``nav.<name>``, the
    truth's outputs as ``truth.<name>`` (e.g. ``nav.r_x``, ``truth.r_x``) and
    both FMUs' parameters under the same prefixes.

The container (like any FMI 2.0 master may) reads the truth's outputs in
Initialization Mode to propagate the connections before the first doStep, so
the FMUs must give valid outputs there, not only after initialisation.

Every one of these importers steps Jacobi-style (all outputs read at t_k, all
inputs set, then every FMU steps from t_k), which is the navigator's standard
semantics: the reading set before ``doStep(t_k, h)`` is the reading at t_k.
So all of them give the project master's (``ggins.cosim``) answer.

Entry point::

    write_systems(out_dir, truth_fmu="GGTruth.fmu", nav_fmu=None,
                  step=0.01, stop_time=60.0) -> dict[str, pathlib.Path]

``nav_fmu`` None: the native FMI 2.0 navigator when built (ggins.fmubuild.navigator_fmu).
"""

from __future__ import annotations

import shutil
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from ggins import INPUT_NAMES, __version__

#: Instance names inside every system description (and prefixes in GGSystem.fmu).
TRUTH = "truth"
NAV = "nav"
#: Communication step of the default system [s] (100 Hz).
DEFAULT_STEP = 0.01
#: Stop time written as the default experiment [s].
DEFAULT_STOP = 60.0
#: The connections, (truth output, navigator input): the 18 readings one to one.
CONNECTIONS = tuple((name, name) for name in INPUT_NAMES)

_OSP_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
_SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
_SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"


def _model_description(fmu: Path):
    from fmpy import read_model_description

    if not fmu.is_file():
        raise FileNotFoundError(f"FMU not found: {fmu} "
                                "(build it first: python build_fmu.py --out DIR)")
    return read_model_description(str(fmu))


def _nav_file(out_dir, nav_fmu: str | None) -> str:
    """The navigator FMU's path relative to out_dir: ``nav_fmu``, or by default the
    native FMI 2.0 navigator when it is built, else the Python one."""
    if nav_fmu is not None:
        return nav_fmu
    from .fmubuild import navigator_fmu
    return navigator_fmu(out_dir).relative_to(out_dir).as_posix()


def _load_pair(out_dir, truth_fmu: str, nav_fmu: str | None):
    """(truth path, nav path, truth model description, nav model description) of the
    two FMUs in out_dir, refused when a connected variable is missing (naming the FMU
    and the variable)."""
    out_dir = Path(out_dir)
    tf, nf = out_dir / truth_fmu, out_dir / _nav_file(out_dir, nav_fmu)
    tmd, nmd = _model_description(tf), _model_description(nf)
    t_out = {v.name for v in tmd.modelVariables if v.causality == "output"}
    n_in = {v.name for v in nmd.modelVariables if v.causality == "input"}
    for src, dst in CONNECTIONS:
        if src not in t_out:
            raise ValueError(f"{tf.name}: no output named {src!r} to connect")
        if dst not in n_in:
            raise ValueError(f"{nf.name}: no input named {dst!r} to connect")
    return tf, nf, tmd, nmd


def _fmt(x: float) -> str:
    return repr(float(x))


# --------------------------------------------------------------------------- OSP
def write_osp(out_dir, truth_fmu: str = "GGTruth.fmu", nav_fmu: str | None = None,
              step: float = DEFAULT_STEP) -> Path:
    """Write ``OspSystemStructure.xml`` into ``out_dir`` (FMU paths relative to it).

    ``truth_fmu`` / ``nav_fmu`` are paths relative to ``out_dir``.  Algorithm
    fixedStep with base step ``step`` [s], start time 0.  No initial values:
    the default parameters are a consistent system.
    """
    out_dir = Path(out_dir)
    nav_fmu = _nav_file(out_dir, nav_fmu)
    _load_pair(out_dir, truth_fmu, nav_fmu)          # the FMUs exist and connect

    ET.register_namespace("", _OSP_NS)
    q = lambda tag: f"{{{_OSP_NS}}}{tag}"  # noqa: E731 - namespaced tag
    root = ET.Element(q("OspSystemStructure"), version="0.1")
    ET.SubElement(root, q("StartTime")).text = "0.0"
    ET.SubElement(root, q("BaseStepSize")).text = _fmt(step)
    ET.SubElement(root, q("Algorithm")).text = "fixedStep"
    sims = ET.SubElement(root, q("Simulators"))
    for name, fmu in ((TRUTH, truth_fmu), (NAV, nav_fmu)):
        ET.SubElement(sims, q("Simulator"), name=name, source=Path(fmu).as_posix(),
                      stepSize=_fmt(step))
    conns = ET.SubElement(root, q("Connections"))
    for src, dst in CONNECTIONS:
        c = ET.SubElement(conns, q("VariableConnection"))
        ET.SubElement(c, q("Variable"), simulator=TRUTH, name=src)
        ET.SubElement(c, q("Variable"), simulator=NAV, name=dst)
    ET.indent(root)
    path = out_dir / "OspSystemStructure.xml"
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
    return path


# --------------------------------------------------------------------------- SSP
def _ssd_units(mds) -> list:
    """Union of the FMUs' unit definitions, by name (first definition wins)."""
    units = {}
    for md in mds:
        for u in md.unitDefinitions:
            units.setdefault(u.name, u)
    return list(units.values())


def write_ssp(out_dir, truth_fmu: str = "GGTruth.fmu", nav_fmu: str | None = None,
              step: float = DEFAULT_STEP, stop_time: float = DEFAULT_STOP) -> Path:
    """Write ``GGSystem.ssp`` (SSP 1.0) into ``out_dir``.

    The archive holds ``SystemStructure.ssd`` and both FMUs under
    ``resources/``.  Connectors are declared for the truth's outputs and the
    navigator's inputs and outputs (Real, with units); parameters are not
    declared, so importers keep the FMUs' own defaults (fmpy's
    ``simulate_ssp`` would otherwise start every declared connector at 0).
    SSP 1.0 has no step size: importers take it as an option (libcosim:
    ``from_ssp_file(path, step_ns)``); ``step`` is stated in the system's
    description.
    """
    out_dir = Path(out_dir)
    tf, nf, tmd, nmd = _load_pair(out_dir, truth_fmu, nav_fmu)

    ET.register_namespace("ssd", _SSD_NS)
    ET.register_namespace("ssc", _SSC_NS)
    d = lambda tag: f"{{{_SSD_NS}}}{tag}"  # noqa: E731
    c = lambda tag: f"{{{_SSC_NS}}}{tag}"  # noqa: E731
    root = ET.Element(d("SystemStructureDescription"), version="1.0", name="GGSystem",
                      generationTool=f"ggins {__version__}")
    system = ET.SubElement(root, d("System"), name="GGSystem",
                           description="ggins default system: truth readings -> navigator, "
                                       f"{len(CONNECTIONS)} connections, fixed step {step} s")
    elements = ET.SubElement(system, d("Elements"))
    for name, fmu, md, kinds in ((TRUTH, tf, tmd, ("output",)),
                                 (NAV, nf, nmd, ("input", "output"))):
        comp = ET.SubElement(elements, d("Component"), name=name,
                             type="application/x-fmu-sharedlibrary",
                             source=f"resources/{fmu.name}")
        conns = ET.SubElement(comp, d("Connectors"))
        for v in md.modelVariables:
            if v.causality in kinds and v.type == "Real":
                con = ET.SubElement(conns, d("Connector"), name=v.name, kind=v.causality)
                ET.SubElement(con, c("Real"), **({"unit": v.unit} if v.unit else {}))
    connections = ET.SubElement(system, d("Connections"))
    for src, dst in CONNECTIONS:
        ET.SubElement(connections, d("Connection"), startElement=TRUTH, startConnector=src,
                      endElement=NAV, endConnector=dst)
    units = _ssd_units((tmd, nmd))
    if units:
        ue = ET.SubElement(root, d("Units"))
        for u in units:
            ux = ET.SubElement(ue, c("Unit"), name=u.name)
            bu = u.baseUnit
            attrs = {}
            if bu is not None:
                for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
                    if getattr(bu, k, 0):
                        attrs[k] = str(int(getattr(bu, k)))
                if getattr(bu, "factor", 1.0) not in (None, 1.0):
                    attrs["factor"] = _fmt(bu.factor)
                if getattr(bu, "offset", 0.0) not in (None, 0.0):
                    attrs["offset"] = _fmt(bu.offset)
            ET.SubElement(ux, c("BaseUnit"), **attrs)
    ET.SubElement(root, d("DefaultExperiment"), startTime="0.0", stopTime=_fmt(stop_time))
    ET.indent(root)

    path = out_dir / "GGSystem.ssp"
    tmp = path.with_suffix(".ssp.part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd",
                   ET.tostring(root, encoding="utf-8", xml_declaration=True))
        z.write(tf, f"resources/{tf.name}")
        z.write(nf, f"resources/{nf.name}")
    tmp.replace(path)  # never leave a half-written archive under the final name
    return path


# --------------------------------------------------------------------- container
def write_container(out_dir, truth_fmu: str = "GGTruth.fmu", nav_fmu: str | None = None,
                    step: float = DEFAULT_STEP, stop_time: float = DEFAULT_STOP) -> Path:
    """Write ``GGSystem.fmu``, an fmpy container FMU holding both FMUs.

    Exposed variables: every output of the navigator as ``nav.<name>`` and of
    the truth as ``truth.<name>``; every Real, Integer and String parameter
    of either as ``nav.<name>`` / ``truth.<name>`` with the component's start
    value (e.g. ``truth.scenario``, ``truth.dt``, ``nav.r0_x``).  Another
    truth scenario needs the navigator's initial state set to match.  The
    container steps its components Jacobi-style with fixed step ``step``.

    Three workarounds for fmpy 0.3.32's generator: (1) the connection
    variables are passed with type ``Float64`` (the container's loader
    rejects ``Real``); (2) the container's ``<Outputs>`` and
    ``<InitialUnknowns>`` are filled in (the generator leaves them empty;
    the outputs have no direct feedthrough, they change only inside doStep,
    hence ``dependencies=""``); (3) the independent variable ``time`` is
    declared first, see below.  Two fixes of its archive: the generator zips its
    work folder into a file inside that folder, leaving a stray, truncated
    ``Container.zip`` in the FMU, which is dropped; ``needsExecutionTool`` is
    declared true (the truth inside needs a Python with numpy, and so does a
    Python navigator), with ``documentation/`` saying which FMU needs what.
    """
    import attrs
    from fmpy.container_fmu import Configuration
    from fmpy.container_fmu.cli import create_container_fmu
    from fmpy.container_fmu.config import Component, Connection
    from fmpy.model_description import (CoSimulation, DefaultExperiment, ModelDescription,
                                        ModelVariable, Unknown)

    out_dir = Path(out_dir)
    tf, nf, tmd, nmd = _load_pair(out_dir, truth_fmu, nav_fmu)

    truth_c = Component(name=TRUTH, filename=tf, modelDescription=tmd)
    nav_c = Component(name=NAV, filename=nf, modelDescription=nmd)

    native_nav = not nmd.coSimulation.needsExecutionTool
    md = ModelDescription(
        fmiVersion="2.0",
        modelName="GGSystem",
        instantiationToken="{" + str(uuid.uuid4()) + "}",
        description=("ggins default system: GGTruth's 18 readings feed GGNavigator "
                     f"(fixed step {step} s, Jacobi); {_container_needs(native_nav)}"),
        generationTool=f"ggins {__version__} (fmpy container_fmu)",
        coSimulation=CoSimulation(modelIdentifier="container_fmu",
                                  fixedInternalStepSize=step, needsExecutionTool=True),
        defaultExperiment=DefaultExperiment(startTime="0.0", stopTime=_fmt(stop_time),
                                            stepSize=_fmt(step)),
        unitDefinitions=_ssd_units((tmd, nmd)),
    )
    # Workaround 3: the container binary answers value reference 0 with the
    # time and maps value reference k to the (k-1)-th mapped variable, while
    # the generator numbers the variables from 0.  Declaring the independent
    # variable ``time`` first (unmapped) makes the two agree.
    md.modelVariables.append(ModelVariable(name="time", type="Real", causality="independent",
                                           variability="continuous",
                                           description="simulation time", unit=None))
    mappings = {}
    outputs = []
    for comp in (nav_c, truth_c):
        for v in comp.modelDescription.modelVariables:
            if v.type not in ("Real", "Integer", "String"):
                continue
            if v.causality == "output" and v.type == "Real":
                cv = ModelVariable(name=f"{comp.name}.{v.name}", type="Real",
                                   causality="output", variability="continuous",
                                   description=f"{comp.name}: {v.description or v.name}",
                                   unit=v.unit)
                outputs.append(cv)
            elif v.causality == "parameter":
                cv = ModelVariable(name=f"{comp.name}.{v.name}", type=v.type,
                                   causality="parameter", variability=v.variability or "fixed",
                                   initial="exact", start=v.start,
                                   description=f"{comp.name}: {v.description or v.name}",
                                   unit=v.unit)
            else:
                continue
            md.modelVariables.append(cv)
            mappings[cv] = [(comp, v)]
    # Workaround 2: the generator does not fill the model structure.
    md.outputs = [Unknown(variable=v, dependencies=[]) for v in outputs]
    md.initialUnknowns = [Unknown(variable=v, dependencies=[]) for v in outputs]

    # Workaround 1: connection variables typed Float64 (copies; the components'
    # own model descriptions stay untouched).
    t_vars = {v.name: v for v in tmd.modelVariables}
    n_vars = {v.name: v for v in nmd.modelVariables}
    connections = [
        Connection(startElement=truth_c,
                   startConnectors=[attrs.evolve(t_vars[s], type="Float64")
                                    for s, _ in CONNECTIONS],
                   endElement=nav_c,
                   endConnectors=[attrs.evolve(n_vars[e], type="Float64")
                                  for _, e in CONNECTIONS])
    ]
    config = Configuration(parallelDoStep=False, modelDescription=md,
                           components=[truth_c, nav_c], connections=connections,
                           variableMappings=mappings)
    path = out_dir / "GGSystem.fmu"
    # The generator deletes its work folder and renames the archive into place:
    # keep both on the output folder's file system.
    work = Path(tempfile.mkdtemp(prefix=".ggsystem_", dir=out_dir))
    part = out_dir / "GGSystem.fmu.part"
    try:
        create_container_fmu(config, work, part)
        _finish_container(part, native_nav)
        part.replace(path)
    finally:
        shutil.rmtree(work, ignore_errors=True)
        part.unlink(missing_ok=True)
    return path


def _container_needs(native_nav: bool) -> str:
    """What a host needs for the container, in one sentence."""
    if native_nav:
        return ("needs a Python 3.11 with numpy for GGTruth (a pythonfmu FMU); the "
                "navigator inside is the native one and needs no Python")
    return "needs a Python 3.11 with numpy for both FMUs inside (pythonfmu FMUs)"


def _finish_container(fmu: Path, native_nav: bool) -> None:
    """Rewrite the generated archive in place: without the generator's stray
    ``Container.zip``, with ``documentation/`` (index.html, externalDependencies.txt)."""
    from .fmudocs import EXTERNAL_DEPENDENCIES

    needs = _container_needs(native_nav)
    docs = {
        "documentation/index.html": (
            "<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>GGSystem</title></head>"
            "<body><h1>GGSystem: the ggins default system as one FMU</h1>"
            "<p>An fmpy container FMU: GGTruth's 18 readings feed GGNavigator, fixed step, "
            "Jacobi. Outputs <code>nav.&lt;name&gt;</code> and <code>truth.&lt;name&gt;</code>, "
            "parameters likewise. It " + needs + ". Each FMU inside carries its own "
            "documentation under <code>resources/GGTruth/documentation/</code> and "
            "<code>resources/GGNavigator/documentation/</code>.</p></body></html>\n"),
        "documentation/externalDependencies.txt": (
            f"GGSystem.fmu {needs}.\n\nFor GGTruth inside:\n\n"
            + EXTERNAL_DEPENDENCIES.format(model="GGTruth")),
    }
    tmp = fmu.with_name(fmu.name + ".rewrite")
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if item.filename != "Container.zip":
                zout.writestr(item, zin.read(item.filename))
        for name, text in docs.items():
            zout.writestr(name, text)
    tmp.replace(fmu)


def write_systems(out_dir, truth_fmu: str = "GGTruth.fmu", nav_fmu: str | None = None,
                  step: float = DEFAULT_STEP, stop_time: float = DEFAULT_STOP) -> dict[str, Path]:
    """Write OspSystemStructure.xml, GGSystem.ssp and GGSystem.fmu into ``out_dir``.

    ``out_dir`` must already hold the two FMUs (paths ``truth_fmu`` and ``nav_fmu``
    relative to it; ``nav_fmu`` None: the native FMI 2.0 navigator when built).
    Returns {"osp": path, "ssp": path, "container": path}.
    """
    nav_fmu = _nav_file(out_dir, nav_fmu)
    return {
        "osp": write_osp(out_dir, truth_fmu, nav_fmu, step),
        "ssp": write_ssp(out_dir, truth_fmu, nav_fmu, step, stop_time),
        "container": write_container(out_dir, truth_fmu, nav_fmu, step, stop_time),
    }
