"""The plan of a run: a scenario's system as parts in feedthrough order, opened and
initialised, the navigator started from the true state plus the injected errors."""

from __future__ import annotations

import dataclasses
import math
import shutil
import tempfile
from pathlib import Path
from typing import Callable

import numpy as np

from ggins import INPUT_NAMES, OUTPUT_NAMES
from ggins.fmi.artifacts import navigator_fmu
from ggins.fmi.fmiclient import Slave
from ggins.fmi.system import NAV, RECORDED, SENSOR, TRUTH, VEHICLE, sensor_system, truth_system
from ggins.fmi.variables import NAV_INIT_NAMES  # initial-state parameters, OUTPUT_NAMES order
from ggins.fmi.variables import SIGMA_NAMES
from ggins.master.parts import (FMUPart, InProcessAidedNav, InProcessNav, InProcessTruth,
                                Playback, sensor_truth, truth_outputs)
from ggins.nav.aiding import AIDING_FLAGS, AIDING_REALS
from ggins.master.result import CosimError
from ggins.master.scenario import InitialErrors, Scenario
from ggins.physics.rotation import quat_multiply
from ggins.physics.sensor import GRAVITY_NAMES, KINEMATIC_NAMES
from ggins.physics.sensor import parameters_of as sensor_parameters_of


def initial_nav_parameters(state, errors: InitialErrors) -> dict[str, float]:
    """Navigator initial-state parameters from a true state (19, OUTPUT_NAMES order).

    r0, v0, g0 (ECEF) get dr_e, dv_e, dg_e added; w0 (body) gets dw_b; the
    attitude is rotated by the small body-axes rotation vector φ = ``attitude``:
    q0 = q_true ⊗ [cos(|φ|/2), sin(|φ|/2) φ/|φ|].
    """
    s = np.asarray(state, float)
    rvgw = s[:12] + np.concatenate([errors.dr_e, errors.dv_e, errors.dg_e, errors.dw_b])
    q = s[12:16]
    phi = np.asarray(errors.attitude, float)
    ang = float(np.linalg.norm(phi))
    if ang > 0:
        q = quat_multiply(q, np.concatenate([[math.cos(ang / 2)], math.sin(ang / 2) / ang * phi]))
    values = np.concatenate([rvgw, q / np.linalg.norm(q)])
    return dict(zip(NAV_INIT_NAMES, map(float, values)))


@dataclasses.dataclass
class RunPlan:
    """What the loop needs: the parts in feedthrough order (the navigator last), the
    function giving the true state at the current step, the step and the count."""

    parts: list
    truth_state: Callable[[], np.ndarray]
    h: float
    n_steps: int

    @property
    def nav(self):
        return self.parts[-1]


def connect(connections, parts: dict) -> None:
    """Wire each part's inputs to its source's outputs (one contiguous block each)."""
    for c in connections:
        src, dst = parts[c.source], parts[c.target]
        names = src.outputs
        offset = names.index(c.variables[0])
        if tuple(names[offset:offset + len(c.variables)]) != tuple(c.variables):
            raise CosimError(f"{c.source} -> {c.target}: the connected outputs are not "
                             "one block")
        dst.connect(src, offset)


def make_plan(scenario: Scenario, mode: str, fmu_dir: Path | None, navigator: str | None,
          truth_chunk: int, opened: list):
    """The run plan of a scenario, its parts opened (into ``opened``, to be closed by the
    caller) and initialised; returns (plan, the navigator used)."""
    h = float(scenario.step)
    fmu = mode == "fmu"
    kind = scenario.motion_kind
    if kind == "recorded" and not fmu:
        kind = "builtin"                    # in process, the truth samples the recording
    if kind == "vehicle" and not fmu:
        raise CosimError(f"{scenario.name}: the motion is a vehicle FMU; run it through "
                         "the FMUs (without --in-process)")
    if navigator is None and scenario.aiding is not None and kind == "builtin":
        navigator = "aided"                 # a scenario with [aiding] runs aided by default
    # A native choice on a scenario with [aiding] is the native aided navigator (FMUs).
    native_aided = fmu and navigator in NATIVE_AIDED and scenario.aiding is not None \
        and kind == "builtin"
    if native_aided:
        problem = native_aided_problem(scenario)
        if problem is not None:
            raise CosimError(problem)
    nav_fmu = navigator_fmu(fmu_dir, navigator, aided=native_aided) if fmu else None

    def slave(path, name, outputs, inputs=(), parameters=None):
        part = FMUPart(Slave(path, name), outputs, inputs)
        opened.append(part)
        part.slave.initialise(parameters or {})
        return part

    aided = navigator == "aided" or native_aided
    if aided and (kind != "builtin" or scenario.aiding is None):
        raise CosimError(f"{scenario.name}: the aided navigator needs a scenario with "
                         "[aiding] and a built-in trajectory (GGTruth makes the aiding)")
    if kind == "builtin":                                # GGTruth -> navigator
        system = truth_system(fmu_dir / "GGTruth.fmu" if fmu else None, nav_fmu, step=h,
                              aided=aided)
        if fmu:
            truth = fmu_truth(fmu_dir / "GGTruth.fmu", scenario, h, opened, aided)
        else:
            truth = InProcessTruth(scenario, h, truth_chunk, aided)
            opened.append(truth)
        sources = [truth]
        n = len(truth.outputs) - len(OUTPUT_NAMES)
        truth_state = lambda: truth.out[n:]  # noqa: E731 - a view, refilled in place
    else:                                                # source -> GGSensor -> navigator
        source_fmu = vehicle_fmu(scenario, fmu_dir) if kind == "vehicle" else None
        system = sensor_system(source_fmu, fmu_dir / "GGSensor.fmu", nav_fmu, step=h,
                               source=VEHICLE if kind == "vehicle" else RECORDED)
        if kind == "vehicle":
            source = slave(source_fmu, VEHICLE, KINEMATIC_NAMES,
                           parameters=dict(scenario.trajectory.parameters))
        else:
            source = Playback(RECORDED, scenario.trajectory, scenario.omega_e, h,
                               scenario.n_steps + 1, truth_chunk)
            opened.append(source)
        reals, earth, seed = sensor_parameters_of(scenario.field, scenario.gradiometer, h)
        sensor = slave(fmu_dir / "GGSensor.fmu", SENSOR, (*INPUT_NAMES, *GRAVITY_NAMES),
                       KINEMATIC_NAMES, dict(reals, earth=earth, seed=seed))
        sources = [source, sensor]
        truth_state = sensor_truth(source, sensor)
    parts = {p.name: p for p in sources}
    connect([c for c in system.connections if c.target != NAV], parts)
    for p in sources:                                    # the system at t0
        p.exchange()
        if not np.all(np.isfinite(p.out)):
            raise CosimError(f"{p.name}: its outputs at t = 0 are not finite"
                             + (p.slave.log_tail(3) if isinstance(p, FMUPart) else ""))
    init = initial_nav_parameters(truth_state(), scenario.initial_errors)
    L, omega_e = scenario.gradiometer.L, scenario.omega_e
    parameters = dict(init, L=L, omega_e=omega_e)
    if aided:
        parameters.update(aided_parameters(scenario))
    if fmu:
        if aided:
            nav = FMUPart(Slave(nav_fmu, NAV), OUTPUT_NAMES + SIGMA_NAMES,
                          INPUT_NAMES + AIDING_REALS, flag_inputs=AIDING_FLAGS)
            opened.append(nav)
            nav.slave.initialise(parameters)
        else:
            nav = slave(nav_fmu, NAV, OUTPUT_NAMES, INPUT_NAMES, parameters)
        nav_used = nav_fmu.relative_to(fmu_dir).as_posix()
    else:
        try:
            nav = InProcessAidedNav(parameters) if aided else InProcessNav(L, omega_e, init)
        except ValueError as exc:
            raise CosimError(f"navigator refused its initial state: {exc}") from None
        opened.append(nav)
        nav_used = "in-process aided" if aided else "in-process"
    parts[NAV] = nav
    connect(system.inputs_of(NAV), parts)
    return RunPlan([parts[n] for n in system.order()], truth_state, h,
                   scenario.n_steps), nav_used


#: The navigator choices that, on a scenario with [aiding], are the native aided one.
NATIVE_AIDED = ("native", "native-fmi3")


def native_aided_problem(scenario: Scenario) -> str | None:
    """Why the native GGAidedNavigator (native/ggaided_*.c) cannot run ``scenario``'s
    aiding as the Python would, naming the feature it does not mirror; None when it can.
    The FMU's parameters hold the filter settings and each sensor's white noise
    (aided_parameters): a gradient map, the filter states of a sensor bias (baro or GNSS
    Gauss-Markov) and calibration states are not in the C."""
    a = scenario.aiding
    if a is None:
        return f"{scenario.name}: no [aiding] section"
    where = f"{scenario.name}: the native aided navigator does not mirror"
    if a.gradient_map is not None:
        return f"{where} the gradient-map measurement ([aiding.gradient_map]); use the " \
            "Python aided navigator"
    for name in ("baro", "gnss"):
        sensor = getattr(a, name)
        if sensor is not None and (sensor.bias_sigma or sensor.bias_tau):
            return f"{where} a {name} bias ([aiding.{name}] bias_sigma, bias_tau); use the " \
                "Python aided navigator"
    extra = [f.name for f in dataclasses.fields(a.filter) if f.name not in _MIRRORED_FILTER
             and getattr(a.filter, f.name) not in (None, 0, 0.0, False, ())]
    if extra:
        return f"{where} the filter settings {', '.join(extra)} ([aiding.filter]); use the " \
            "Python aided navigator"
    return None


#: The FilterSettings the native aided navigator's parameters carry.
_MIRRORED_FILTER = ("interval", "sigma_r", "sigma_v", "sigma_g", "sigma_att", "sigma_w",
                    "bias_sigma", "noise_psd", "resolution")


def aided_parameters(scenario: Scenario) -> dict[str, float]:
    """GGAidedNavigator's filter and measurement parameters from a scenario's [aiding]
    (its filter settings; the instrument's noise and resolution unless the filter sets
    its own; each sensor's σ, 0 for a sensor the scenario does not have)."""
    a, errors = scenario.aiding, scenario.gradiometer.errors
    f = a.filter
    return {"filter_interval": f.interval, "sig0_r": f.sigma_r, "sig0_v": f.sigma_v,
            "sig0_g": f.sigma_g, "sig0_att": f.sigma_att, "sig0_w": f.sigma_w,
            "bias_sigma": f.bias_sigma,
            "noise_psd": errors.noise_psd if f.noise_psd is None else f.noise_psd,
            "resolution": errors.resolution if f.resolution is None else f.resolution,
            "baro_sigma": a.baro.sigma if a.baro else 0.0,
            "gnss_sigma_r": a.gnss.sigma_r if a.gnss else 0.0,
            "gnss_sigma_v": a.gnss.sigma_v if a.gnss else 0.0,
            "st_sigma": a.star_tracker.sigma if a.star_tracker else 0.0}


def fmu_truth(fmu_path: Path, scenario: Scenario, h: float, opened: list,
              aided: bool = False) -> FMUPart:
    """GGTruth.fmu, initialised on the exact scenario text (a file of its own, removed
    when the part closes); with ``aided``, its aiding outputs too (truth_outputs)."""
    tmp = tempfile.mkdtemp(prefix="ggins-scenario-")
    try:
        path = Path(tmp) / f"{scenario.name}.toml"
        path.write_text(scenario.text, encoding="utf-8")
        slave = Slave(fmu_path, TRUTH)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    part = FMUPart(slave, truth_outputs(aided),
                   cleanup=lambda: shutil.rmtree(tmp, ignore_errors=True),
                   flag_outputs=AIDING_FLAGS if aided else ())
    opened.append(part)
    slave.initialise(truth_parameters(slave.variables, path, h, fmu_path))
    return part


def truth_parameters(variables: dict, scenario_file: str | Path, h: float,
                     fmu_path: Path | str = "GGTruth.fmu") -> dict[str, object]:
    """GGTruth's parameters for a scenario: the path of a file holding its exact TOML
    text (so the FMU parses the same scenario, whatever copy it ships) and the
    sample interval dt = h [s]. Everything else comes from the scenario."""
    missing = [n for n in ("scenario", "dt") if n not in variables
               or variables[n].causality != "parameter"]
    if missing:
        raise CosimError(f"{Path(fmu_path).name}: no parameter {', '.join(missing)}; "
                         "is it a GGTruth FMU of this ggins version? (rebuild: ggins build)")
    return {"scenario": str(Path(scenario_file).resolve()), "dt": float(h)}


def vehicle_fmu(scenario: Scenario, fmu_dir: Path) -> Path:
    """The vehicle FMU of a scenario: an absolute path, or a path relative to the
    scenario file's folder, else to the FMU folder."""
    from ggins.master.vehicle import resolve
    try:
        return resolve(scenario.trajectory, scenario.source, fmu_dir)
    except FileNotFoundError as exc:
        raise CosimError(str(exc)) from None
