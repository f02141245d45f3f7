"""System descriptions for other importers (issue 5): OSP / libcosim, SSP, container FMU.

The default system (GGTruth → GGNavigator, 18 connections, 100 Hz, default
parameters) is run for 60 s by libcosim from ``OspSystemStructure.xml`` (and 5 s from
``GGSystem.ssp``) and by ``fmpy.simulate_fmu`` as the container ``GGSystem.fmu``.
All of them step the same two FMUs Jacobi-style with the reading at t_k set before
doStep(t_k), as the project master (``ggins.cosim``) does, and its in-process mode runs
the same navigator and truth code: so each must reproduce the master's navigation
bit for bit, not to a tolerance.
"""
from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from ggins import INPUT_NAMES, OUTPUT_NAMES
from ggins import systems

STEP = 0.01            # [s] 100 Hz
DURATION = 60.0        # [s]
N = int(round(DURATION / STEP))
NAV_OK = 4e-7          # [m] the navigation itself is sound: measured 8.6e-8 m (the
                       # start-up's extrapolated reports; 4.1e-9 m after them)


@pytest.fixture(scope="module")
def system_dir(built_fmus, tmp_path_factory):
    """A folder with both FMUs and the three system descriptions written by write_systems."""
    d = tmp_path_factory.mktemp("system")
    for name in ("GGTruth.fmu", "GGNavigator.fmu"):
        shutil.copy(built_fmus / name, d / name)
    paths = systems.write_systems(d)
    assert set(paths) == {"osp", "ssp", "container"}
    return d


def _master_run(out, mode, fmu_dir=None, duration=DURATION):
    """The project master on the default scenario, 60 s (or duration), every step recorded.

    Returns (t (n+1,), nav position (n+1, 3), truth position (n+1, 3)) [s, m, m].
    """
    from ggins import cosim, scenario
    from ggins.results import read_results

    sc = scenario.load().with_run(duration=duration, step=STEP, record_interval=STEP)
    run = cosim.run(sc, out, mode=mode, fmu_dir=fmu_dir, progress=False)
    assert run.complete, run.summary
    res = read_results(run.results_path)
    nav = np.column_stack([res[f"nav_r_{a}"] for a in "xyz"])
    tru = np.column_stack([res[f"truth_r_{a}"] for a in "xyz"])
    assert len(res["t"]) == int(round(duration / STEP)) + 1
    return res["t"], nav, tru


@pytest.fixture(scope="module")
def master(system_dir, tmp_path_factory):
    """_master_run through the two FMUs."""
    t, nav, tru = _master_run(tmp_path_factory.mktemp("master"), "fmu", system_dir)
    assert np.linalg.norm(nav - tru, axis=1).max() <= NAV_OK
    return t, nav, tru


# --------------------------------------------------------------------------- files
def test_osp_file_is_relative_and_complete(system_dir):
    ns = {"o": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
    root = ET.parse(system_dir / "OspSystemStructure.xml").getroot()
    sims = {s.get("name"): s for s in root.findall("o:Simulators/o:Simulator", ns)}
    assert sims["truth"].get("source") == "GGTruth.fmu"      # relative to the folder
    assert sims["nav"].get("source") == "GGNavigator.fmu"
    assert float(root.find("o:BaseStepSize", ns).text) == STEP
    pairs = [tuple((v.get("simulator"), v.get("name")) for v in c.findall("o:Variable", ns))
             for c in root.findall("o:Connections/o:VariableConnection", ns)]
    assert pairs == [(("truth", n), ("nav", n)) for n in INPUT_NAMES]


def test_ssp_is_valid_ssp10_with_both_fmus(system_dir):
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(system_dir / "GGSystem.ssp"), validate=True)  # XSD of SSP 1.0
    assert ssd.version == "1.0"
    assert {c.name for c in ssd.system.elements} == {"truth", "nav"}
    conns = [(c.startElement, c.startConnector, c.endElement, c.endConnector)
             for c in ssd.system.connections]
    assert conns == [("truth", n, "nav", n) for n in INPUT_NAMES]
    with zipfile.ZipFile(system_dir / "GGSystem.ssp") as z:
        names = set(z.namelist())
    assert {"SystemStructure.ssd", "resources/GGTruth.fmu", "resources/GGNavigator.fmu"} <= names


def test_container_validates_and_exposes_prefixed_outputs(system_dir):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(system_dir / "GGSystem.fmu")) == []
    md = read_model_description(str(system_dir / "GGSystem.fmu"))
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    assert {f"nav.{n}" for n in OUTPUT_NAMES} <= outputs
    assert {f"truth.{n}" for n in INPUT_NAMES + OUTPUT_NAMES} <= outputs
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["nav.r_x"] == "m" and units["truth.a1_x"] == "m/s2"
    params = {v.name for v in md.modelVariables if v.causality == "parameter"}
    assert {"nav.L", "nav.r0_x", "nav.q0_w", "truth.scenario", "truth.dt"} <= params


def test_missing_fmu_is_refused_with_its_name(tmp_path):
    with pytest.raises(FileNotFoundError, match="GGTruth.fmu"):
        systems.write_systems(tmp_path)


# --------------------------------------------------------------------------- runs
def _libcosim_positions(execution, n_steps: int):
    """Step a libcosim execution and return nav and truth positions at steps 1..n [m]."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    ts = CosimObserver.create_time_series(buffer_size=n_steps + 10)
    execution.add_observer(ts)
    idx = {s: execution.slave_index_from_instance_name(s) for s in ("nav", "truth")}
    vr = {s: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
          for s, i in idx.items()}
    for s in idx:
        for a in "xyz":
            assert ts.start_time_series(idx[s], vr[s][f"r_{a}"], CosimVariableType.REAL)
    assert execution.step(n_steps), "libcosim stopped early (an FMU refused a step)"
    out = {}
    for s in idx:
        cols = []
        for a in "xyz":
            # from_step=1: libcosimpy 0.0.6 trims as many samples as there are zero
            # step numbers, so asking from step 0 loses the last sample.
            t_ns, steps, values = ts.time_series_real_samples(
                idx[s], vr[s][f"r_{a}"], from_step=1, sample_count=n_steps)
            assert list(steps) == list(range(1, n_steps + 1))
            cols.append(values)
        out[s] = np.column_stack(cols)
    return np.asarray(t_ns) * 1e-9, out["nav"], out["truth"]


def test_libcosim_osp_reproduces_master(system_dir, master):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    t_m, nav_m, tru_m = master
    ex = CosimExecution.from_osp_config_file(str(system_dir / "OspSystemStructure.xml"))
    t, nav, tru = _libcosim_positions(ex, N)
    del ex
    np.testing.assert_allclose(t, t_m[1:], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(tru, tru_m[1:])          # same truth, sample for sample
    np.testing.assert_array_equal(nav, nav_m[1:])          # same navigation, bit for bit


def test_libcosim_ssp_runs_the_same_system(system_dir, master):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    t_m, nav_m, _ = master
    n = 500                                                 # 5 s: the SSP loads and links
    ex = CosimExecution.from_ssp_file(str(system_dir / "GGSystem.ssp"),
                                      step_size=int(round(STEP * 1e9)))
    _, nav, _ = _libcosim_positions(ex, n)
    del ex
    np.testing.assert_array_equal(nav, nav_m[1:n + 1])


def test_container_fmu_reproduces_master(system_dir, master):
    from fmpy import simulate_fmu

    t_m, nav_m, tru_m = master
    names = [f"{p}.r_{a}" for p in ("nav", "truth") for a in "xyz"]
    r = simulate_fmu(str(system_dir / "GGSystem.fmu"), stop_time=DURATION, step_size=STEP,
                     output_interval=STEP, output=names)
    np.testing.assert_allclose(r["time"], t_m, rtol=0, atol=1e-9)
    nav = np.column_stack([r[f"nav.r_{a}"] for a in "xyz"])
    tru = np.column_stack([r[f"truth.r_{a}"] for a in "xyz"])
    np.testing.assert_array_equal(tru, tru_m)
    np.testing.assert_array_equal(nav, nav_m)


def test_master_in_process_reproduces_the_fmu_path(master, tmp_path):
    """The FMUs only move values: the master's in-process mode gives the same bits (10 s)."""
    t_m, nav_m, tru_m = master
    t, nav, tru = _master_run(tmp_path, "in-process", duration=10.0)
    n = len(t)
    np.testing.assert_array_equal(t, t_m[:n])
    np.testing.assert_array_equal(tru, tru_m[:n])
    np.testing.assert_array_equal(nav, nav_m[:n])


def test_container_forwards_parameters(system_dir):
    """A container parameter reaches the component: a 10 m initial offset on nav.r0_x."""
    from fmpy import read_model_description, simulate_fmu

    md = read_model_description(str(system_dir / "GGSystem.fmu"))
    r0x = float(next(v.start for v in md.modelVariables if v.name == "nav.r0_x"))
    r = simulate_fmu(str(system_dir / "GGSystem.fmu"), stop_time=2 * STEP, step_size=STEP,
                     output_interval=STEP, start_values={"nav.r0_x": r0x + 10.0},
                     output=["nav.r_x", "truth.r_x"])
    assert r["nav.r_x"][0] - r["truth.r_x"][0] == pytest.approx(10.0, abs=1e-6)


def test_container_forwards_the_truth_scenario(system_dir):
    """A String parameter reaches the truth: the stationary scenario does not move."""
    from fmpy import simulate_fmu

    r = simulate_fmu(str(system_dir / "GGSystem.fmu"), stop_time=5 * STEP, step_size=STEP,
                     output_interval=STEP, output=["truth.r_x", "truth.r_z"],
                     start_values={"truth.scenario": "stationary", "truth.dt": STEP})
    assert np.ptp(r["truth.r_x"]) == 0.0 and np.ptp(r["truth.r_z"]) == 0.0
    moving = simulate_fmu(str(system_dir / "GGSystem.fmu"), stop_time=5 * STEP,
                          step_size=STEP, output_interval=STEP, output=["truth.r_x"])
    assert np.ptp(moving["truth.r_x"]) > 1.0                   # the default flight does
