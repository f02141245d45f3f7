"""The co-simulation master: a system of FMUs (or their in-process twins), fixed step.

A scenario becomes a :class:`RunPlan` (:func:`_plan`), the parts of one of the
systems of ``ggins.system``, in feedthrough order, the navigator last:

* a built-in trajectory: GGTruth ──readings──▶ navigator;
* a recorded trajectory (``ggins.external.Recorded``) or a vehicle FMU
  (``ggins.vehicle.VehicleFMU``): source ──kinematics──▶ GGSensor ──readings──▶
  navigator, the recorded one played back by the master row by row.

``mode="fmu"`` drives the FMUs through ``ggins.fmiclient`` (FMI 2.0, or 3.0 for a
navigator that is), one getReal and at most one setReal per FMU and step on buffers
allocated once, inputs read in place from their source's output buffer.
``mode="in-process"`` runs ``ggins.truth.TruthStream`` and ``ggins.navigator.Navigator``
with no FMI in between: for tests and benchmarks, and to show the FMUs lose nothing.

Each step (:func:`_loop`): at t_k every part, in feedthrough order, has its inputs set
from outputs already read at t_k, then its outputs read; then all step from t_k to
t_k + h. So the navigator gets the reading at t_k for its step from t_k (eq. 6 of Tsai
1998 at t_k, the standard semantics) whether GGTruth or GGSensor makes it: no step of
lag. For GGTruth → navigator this is the Jacobi order of any FMI master. The
navigator's initial-state parameters are the true state after initialisation plus
the scenario's injected errors (:func:`initial_nav_parameters`).

Every step's true and navigation state goes to a :class:`ggins.results.ResultsWriter`:
peaks and finals over every step, rows written every ``record_every`` steps, streamed
in batches (memory flat in duration). Ctrl-C stops cleanly between steps and leaves a
marked partial file (status ``"interrupted"``). The sidecar ``results.json`` records
the scenario, the settings, the versions, the statistics and the ``[expect]`` verdict
(:meth:`RunResult.verdict`).
"""

from __future__ import annotations

import dataclasses
import math
import platform
import shutil
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Callable

import numpy as np

from ggins import INPUT_NAMES, OUTPUT_NAMES, __version__, timegrid
from ggins.channels import EXPECT_CHANNEL
from ggins.results import STARTUP_REPORTS, ResultsWriter, Summary, write_sidecar
from ggins.fmiclient import FMIError, Slave
from ggins.fmubuild import navigator_fmu
from ggins.rotation import quat_multiply
from ggins.scenario import InitialErrors, Scenario
from ggins.sensor import GRAVITY_NAMES, KINEMATIC_NAMES
from ggins.sensor import parameters_of as sensor_parameters_of
from ggins.system import NAV, RECORDED, SENSOR, TRUTH, VEHICLE, sensor_system, truth_system
from ggins.variables import NAV_INIT_NAMES  # initial-state parameters, OUTPUT_NAMES order


class CosimError(RuntimeError):
    """A run that could not go on (an FMU refused a call, a navigator error...)."""


@dataclasses.dataclass
class Violation:
    """An ``[expect]`` bound exceeded by a peak error (the peak of ggins.results)."""

    name: str          # position, velocity, gravity, attitude, rate
    channel: str       # err_r, ...
    bound: float
    peak: float
    t_peak: float

    def __str__(self) -> str:
        return (f"peak {self.name} error {self.peak:.3e} at t = {self.t_peak:.2f} s "
                f"exceeds the bound {self.bound:.3e} ({self.channel})")


@dataclasses.dataclass
class Verdict:
    """What a scenario's ``[expect]`` bounds say about a run.

    state: "met", "failed", "not applied" (the run overrides the duration or step
    the bounds were written for), "not checked" (the run stopped, or ended within
    the start-up) or "none" (the scenario has no bounds).
    """

    state: str
    reason: str = ""
    violations: list[Violation] = dataclasses.field(default_factory=list)

    @property
    def failed(self) -> bool:
        return self.state == "failed"


@dataclasses.dataclass
class RunResult:
    """A finished (or stopped) run: where the results are and what they say."""

    scenario: Scenario
    mode: str
    results_path: Path            # the complete file, or the .partial one
    summary: Summary
    wall_time: float              # [s]
    navigator: str = "in-process"  # or the navigator FMU's path in the FMU folder

    @property
    def status(self) -> str:
        return self.summary.status

    @property
    def complete(self) -> bool:
        return self.summary.complete

    def violations(self) -> list[Violation]:
        """[expect] bounds exceeded by the peaks (a NaN error always exceeds)."""
        out = []
        for name, bound in self.scenario.expect.bounds().items():
            ch = EXPECT_CHANNEL[name]
            s = self.summary.stats[ch]
            if not s.peak <= bound:
                out.append(Violation(name, ch, bound, s.peak, s.t_peak))
        return out

    def verdict(self) -> Verdict:
        """The ``[expect]`` verdict of this run (see :class:`Verdict`)."""
        sc = self.scenario
        if not sc.expect.bounds():
            return Verdict("none", "the scenario has no [expect] bounds")
        if not self.complete:
            return Verdict("not checked", f"the run did not complete ({self.status})")
        if not sc.bounds_hold:
            w = sc.written
            changed = ", ".join(f"--{k} {timegrid.text(v)}" for k, v in sc.overrides.items()
                                if k in ("duration", "step"))
            return Verdict("not applied",
                           f"the [expect] bounds hold for {timegrid.text(w.duration)} s at "
                           f"h = {timegrid.text(w.step)} s; this run has {changed}")
        if not self.summary.has_peaks:
            return Verdict("not checked", f"the run ended within the start-up (the first "
                           f"{STARTUP_REPORTS} reports), before any peak")
        violations = self.violations()
        if violations:
            return Verdict("failed", "; ".join(map(str, violations)), violations)
        return Verdict("met", f"all {len(sc.expect.bounds())} bounds met")

    def write_sidecar(self, started: float, fmu_dir: Path | None = None) -> Path:
        """Write results.json for this run (see ggins.results); started [s since the epoch]."""
        sc, verdict, stats = self.scenario, self.verdict(), self.summary.stats

        def bound(name, value):
            s = stats[EXPECT_CHANNEL[name]]
            return {"channel": EXPECT_CHANNEL[name], "bound": value,
                    "peak": None if math.isnan(s.peak) else s.peak, "met": bool(s.peak <= value)}

        return write_sidecar(
            self.results_path, self.summary,
            scenario={"name": sc.name, "description": sc.description, "source": sc.source,
                      "text": sc.text},
            settings={"mode": self.mode, "navigator": self.navigator,
                      "duration": sc.duration, "step": sc.step,
                      "record_interval": sc.record_interval, "record_every": sc.record_every,
                      "steps": sc.n_steps, "overrides": sc.overrides,
                      "written": dataclasses.asdict(sc.written),
                      "fmu_dir": None if fmu_dir is None else str(Path(fmu_dir).resolve())},
            versions=_versions(self.mode, fmu_dir),
            started=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
            wall_time=self.wall_time,
            expect={"verdict": verdict.state, "reason": verdict.reason,
                    "bounds": {n: bound(n, v) for n, v in sc.expect.bounds().items()}})


# --------------------------------------------------------------------------- #
# Initial state of the navigator.
# --------------------------------------------------------------------------- #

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


# --------------------------------------------------------------------------- #
# The parts of a run: one per component of the system, an FMU or in process.
# Each has ``out`` (its outputs at the current step, refilled in place),
# ``exchange()`` (set its inputs from the part it is connected to, then read its
# outputs: the order a feedthrough component needs), ``step(t, h)`` and ``close()``.
# --------------------------------------------------------------------------- #

class _FMUPart:
    """A component that is an FMU (``ggins.fmiclient.Slave``): one setReal of its
    inputs and one getReal of its outputs per exchange."""

    def __init__(self, slave, outputs, inputs=(), cleanup=None):
        self.slave, self.name, self.outputs = slave, slave.name, tuple(outputs)
        self._out = slave.outputs(outputs)
        self.out = self._out.values
        self._in = slave.inputs(inputs) if inputs else None
        self._from = None
        self._cleanup = cleanup

    def connect(self, source, offset: int = 0) -> None:
        if isinstance(source, _FMUPart):          # shared memory: no copy
            self._in.connect(source._out, offset)
        else:
            self._from = source.out[offset:offset + self._in.n]

    def exchange(self) -> None:
        if self._in is not None:
            self._in.write(self._from)
        self._out.read()

    def step(self, t: float, h: float) -> None:
        self.slave.step(t, h)

    def close(self) -> None:
        self.slave.close()
        if self._cleanup is not None:
            self._cleanup()


class _InProcessTruth:
    """GGTruth without FMI: ``out`` is the 18 readings, then the 19 true states."""

    name, outputs = TRUTH, INPUT_NAMES + OUTPUT_NAMES

    def __init__(self, scenario: Scenario, h: float, chunk: int = 1000):
        from ggins.truth import TruthStream
        # A recording has its rows and no more: its last chunk stops there.
        rows = scenario.n_steps + 1 if scenario.motion_kind == "recorded" else None
        self._stream = TruthStream(scenario.truth(h), 0.0, h, chunk, rows)
        self._k = 0
        self.out = np.empty(len(INPUT_NAMES) + len(OUTPUT_NAMES))

    def read(self):
        """(readings (18,), state (19,)) at the current step."""
        return self._stream.at(self._k)

    def exchange(self) -> None:
        y, x = self.read()
        self.out[:len(INPUT_NAMES)], self.out[len(INPUT_NAMES):] = y, x

    def step(self, t: float, h: float) -> None:
        self._k += 1

    def close(self) -> None:
        pass


class _Playback:
    """A recorded trajectory played back as a source: ``out`` is its kinematic state
    at the current step (sensor.KINEMATIC_NAMES order), taken ``chunk`` rows at a time."""

    outputs = KINEMATIC_NAMES

    def __init__(self, name: str, trajectory, omega_e: float, h: float, n: int,
                 chunk: int = 1000):
        self.name, self._trajectory, self._omega_e = name, trajectory, omega_e
        self._h, self._n, self._chunk = h, n, chunk
        self._k, self._start, self._rows = 0, None, None
        self.out = np.empty(len(KINEMATIC_NAMES))

    def exchange(self) -> None:
        k = self._k
        if self._start is None or not self._start <= k < self._start + self._chunk:
            self._start = k - k % self._chunk
            stop = min(self._start + self._chunk, self._n)
            t = timegrid.times(np.arange(self._start, stop), self._h)
            kin = self._trajectory.kinematics(t, self._omega_e)
            self._rows = np.column_stack([kin.r_e, kin.v_e, kin.acc_e, kin.q_eb, kin.w_b,
                                          kin.dw_b])
        self.out[:] = self._rows[k - self._start]

    def step(self, t: float, h: float) -> None:
        self._k += 1

    def close(self) -> None:
        pass


class _InProcessNav:
    """The navigator without FMI (``ggins.navigator.Navigator``)."""

    name, outputs = NAV, OUTPUT_NAMES

    def __init__(self, L: float, omega_e: float, init: dict[str, float]):
        from ggins.navigator import Navigator
        v = [init[n] for n in NAV_INIT_NAMES]
        self._nav = Navigator(L=L, omega_e=omega_e, r0_e=v[0:3], v0_e=v[3:6], g0_e=v[6:9],
                              w0_b=v[9:12], q0_eb=v[12:16])
        self._u = None
        self.out = np.empty(len(OUTPUT_NAMES))

    def connect(self, source, offset: int = 0) -> None:
        self._u = source.out[offset:offset + len(INPUT_NAMES)]

    def exchange(self) -> None:
        self.out[:] = self._nav.outputs()

    def step(self, t: float, h: float) -> None:
        try:
            self._nav.step(self._u, h)
        except ValueError as exc:
            raise CosimError(f"navigator refused the step at t = {t:.6g} s: {exc}") from None

    def close(self) -> None:
        pass


def _sensor_truth(source, sensor):
    """The true state (19, OUTPUT_NAMES order) of a source → GGSensor system: the
    source's kinematic state and GGSensor's gravity at O, computed as GGTruth does."""
    from ggins.earth import ecef_to_geodetic
    x = np.empty(len(OUTPUT_NAMES))
    g = len(INPUT_NAMES)

    def state():
        u = source.out
        q = u[9:13][None, :]
        x[0:6] = u[0:6]                                  # r_e, v_e
        x[6:9] = sensor.out[g:g + 3]                     # g_e, eq. 3
        x[9:12] = u[13:16]                               # w_b
        x[12:16] = (q / np.linalg.norm(q, axis=-1, keepdims=True))[0]
        x[16:19] = np.concatenate(ecef_to_geodetic(u[None, 0:3]))
        return x
    return state


# --------------------------------------------------------------------------- #
# The plan of a run, and the loop that carries it out.
# --------------------------------------------------------------------------- #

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


def _connect(connections, parts: dict) -> None:
    """Wire each part's inputs to its source's outputs (one contiguous block each)."""
    for c in connections:
        src, dst = parts[c.source], parts[c.target]
        names = src.outputs
        offset = names.index(c.variables[0])
        if tuple(names[offset:offset + len(c.variables)]) != tuple(c.variables):
            raise CosimError(f"{c.source} -> {c.target}: the connected outputs are not "
                             "one block")
        dst.connect(src, offset)


def _plan(scenario: Scenario, mode: str, fmu_dir: Path | None, navigator: str | None,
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
    nav_fmu = navigator_fmu(fmu_dir, navigator) if fmu else None

    def slave(path, name, outputs, inputs=(), parameters=None):
        part = _FMUPart(Slave(path, name), outputs, inputs)
        opened.append(part)
        part.slave.initialise(parameters or {})
        return part

    if kind == "builtin":                                # GGTruth -> navigator
        system = truth_system(fmu_dir / "GGTruth.fmu" if fmu else None, nav_fmu, step=h)
        if fmu:
            truth = _fmu_truth(fmu_dir / "GGTruth.fmu", scenario, h, opened)
        else:
            truth = _InProcessTruth(scenario, h, truth_chunk)
            opened.append(truth)
        sources = [truth]
        n = len(INPUT_NAMES)
        truth_state = lambda: truth.out[n:]  # noqa: E731 - a view, refilled in place
    else:                                                # source -> GGSensor -> navigator
        source_fmu = _vehicle_fmu(scenario, fmu_dir) if kind == "vehicle" else None
        system = sensor_system(source_fmu, fmu_dir / "GGSensor.fmu", nav_fmu, step=h,
                               source=VEHICLE if kind == "vehicle" else RECORDED)
        if kind == "vehicle":
            source = slave(source_fmu, VEHICLE, KINEMATIC_NAMES,
                           parameters=dict(scenario.trajectory.parameters))
        else:
            source = _Playback(RECORDED, scenario.trajectory, scenario.omega_e, h,
                               scenario.n_steps + 1, truth_chunk)
            opened.append(source)
        reals, earth, seed = sensor_parameters_of(scenario.field, scenario.gradiometer, h)
        sensor = slave(fmu_dir / "GGSensor.fmu", SENSOR, (*INPUT_NAMES, *GRAVITY_NAMES),
                       KINEMATIC_NAMES, dict(reals, earth=earth, seed=seed))
        sources = [source, sensor]
        truth_state = _sensor_truth(source, sensor)
    parts = {p.name: p for p in sources}
    _connect([c for c in system.connections if c.target != NAV], parts)
    for p in sources:                                    # the system at t0
        p.exchange()
        if not np.all(np.isfinite(p.out)):
            raise CosimError(f"{p.name}: its outputs at t = 0 are not finite"
                             + (p.slave.log_tail(3) if isinstance(p, _FMUPart) else ""))
    init = initial_nav_parameters(truth_state(), scenario.initial_errors)
    L, omega_e = scenario.gradiometer.L, scenario.omega_e
    if fmu:
        nav = slave(nav_fmu, NAV, OUTPUT_NAMES, INPUT_NAMES,
                    dict(init, L=L, omega_e=omega_e))
        nav_used = nav_fmu.relative_to(fmu_dir).as_posix()
    else:
        try:
            nav = _InProcessNav(L, omega_e, init)
        except ValueError as exc:
            raise CosimError(f"navigator refused its initial state: {exc}") from None
        opened.append(nav)
        nav_used = "in-process"
    parts[NAV] = nav
    _connect(system.inputs_of(NAV), parts)
    return RunPlan([parts[n] for n in system.order()], truth_state, h,
                   scenario.n_steps), nav_used


def _fmu_truth(fmu_path: Path, scenario: Scenario, h: float, opened: list) -> _FMUPart:
    """GGTruth.fmu, initialised on the exact scenario text (a file of its own, removed
    when the part closes)."""
    tmp = tempfile.mkdtemp(prefix="ggins-scenario-")
    try:
        path = Path(tmp) / f"{scenario.name}.toml"
        path.write_text(scenario.text, encoding="utf-8")
        slave = Slave(fmu_path, TRUTH)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    part = _FMUPart(slave, INPUT_NAMES + OUTPUT_NAMES,
                    cleanup=lambda: shutil.rmtree(tmp, ignore_errors=True))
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


def _vehicle_fmu(scenario: Scenario, fmu_dir: Path) -> Path:
    """The vehicle FMU of a scenario: an absolute path, or a path relative to the
    scenario file's folder, else to the FMU folder."""
    from ggins.vehicle import resolve
    try:
        return resolve(scenario.trajectory, scenario.source, fmu_dir)
    except FileNotFoundError as exc:
        raise CosimError(str(exc)) from None


# --------------------------------------------------------------------------- #
# The loop.
# --------------------------------------------------------------------------- #

class _StopFlag:
    """SIGINT → stop between steps (a second Ctrl-C interrupts at once)."""

    def __init__(self):
        self.stop = False
        self._old = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._old = signal.getsignal(signal.SIGINT)
            signal.signal(signal.SIGINT, self._handler)
        return self

    def _handler(self, signum, frame):
        if self.stop:
            raise KeyboardInterrupt
        self.stop = True

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
        return False


def _loop(plan: RunPlan, writer: ResultsWriter, stop: _StopFlag,
          callback: Callable[[int, float], None] | None, bar) -> int:
    """Run the plan's steps; returns the number taken. Records k = 0..taken.

    At t_k each part, in feedthrough order, has its inputs set from the outputs
    already read at t_k and then its outputs read, so a feedthrough component
    (GGSensor) hands on its outputs of t_k within the step; then every part steps
    from t_k. The navigator gets the reading at t_k for its step from t_k (the
    standard semantics), whatever lies between it and the motion.
    """
    add, h, n_steps = writer.add, plan.h, plan.n_steps
    exchanges = [p.exchange for p in plan.parts]
    steps = [p.step for p in plan.parts]
    truth_state, nav_out = plan.truth_state, plan.nav.out
    every = 1000
    k = 0
    while k < n_steps:
        t = k * h                           # no accumulated round-off
        for exchange in exchanges:
            exchange()
        add(k, truth_state(), nav_out)      # true and navigated state at t_k
        for step in steps:
            step(t, h)
        k += 1
        if callback is not None:
            callback(k, k * h)
        if stop.stop:
            break
        if bar is not None and k % every == 0:
            bar.update(every)
    for exchange in exchanges:
        exchange()
    add(k, truth_state(), nav_out)          # the state after the last step
    if bar is not None:
        bar.update(k % every)
    return k


def run(scenario: Scenario, out: str | Path | None = None, *, mode: str = "fmu",
        fmu_dir: str | Path | None = None, navigator: str | None = None,
        results_name: str = "results.csv", progress: bool | None = None,
        callback: Callable[[int, float], None] | None = None,
        chunk: int = 2048, truth_chunk: int = 1000) -> RunResult:
    """Co-simulate a scenario and stream its results into ``out/results_name``.

    mode : "fmu" or "in-process". With "fmu", the FMUs come from ``fmu_dir``: GGTruth
        for a built-in trajectory; GGSensor, fed by the recorded trajectory or the
        vehicle FMU of the scenario, otherwise; and the navigator.
    navigator : with mode="fmu", "native" (native/fmi2/GGNavigator.fmu), "python"
        (the pythonfmu GGNavigator.fmu) or None: the native one when it is built.
    out : results folder (a temporary one when None).
    progress : tqdm bar on stderr; None = only on a terminal and for long runs.
    chunk : rows buffered by the results writer; truth_chunk : samples the
        in-process truth (or a recorded trajectory) computes ahead (both bound the
        memory in use).
    callback : called as callback(k, t) after every step (tests use it to
        interrupt: raising KeyboardInterrupt or sending SIGINT stops the run
        like Ctrl-C).
    Returns a RunResult, whose results.json sidecar is written. status
    "interrupted" means Ctrl-C: the results file keeps its ``.partial`` name.
    Other failures raise CosimError after the partial file is closed and marked.
    """
    if mode not in ("fmu", "in-process"):
        raise ValueError(f"mode must be 'fmu' or 'in-process', got {mode!r}")
    if mode == "fmu":
        if fmu_dir is None:
            raise ValueError("mode='fmu' needs fmu_dir (the folder holding the FMUs)")
        fmu_dir = Path(fmu_dir)
    n_steps = scenario.n_steps
    out = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="ggins-run-"))
    started = time.time()

    opened: list = []
    writer = None
    nav_used = mode
    try:
        try:
            plan, nav_used = _plan(scenario, mode, fmu_dir, navigator, truth_chunk, opened)
        except FMIError as exc:
            raise CosimError(str(exc)) from None
        writer = ResultsWriter(out / results_name, plan.h, scenario.record_every, chunk)
        if progress is None:
            progress = sys.stderr.isatty() and n_steps >= 20000
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=n_steps, unit="step", desc=scenario.name, mininterval=0.5,
                       file=sys.stderr, dynamic_ncols=True)
        try:
            with _StopFlag() as stop:
                try:
                    taken = _loop(plan, writer, stop, callback, bar)
                except KeyboardInterrupt:
                    stop.stop = True
                    taken = -1
                except FMIError as exc:
                    raise CosimError(str(exc)) from None
        finally:
            if bar is not None:
                bar.close()
        if stop.stop:
            where = f"after {taken} of {n_steps} steps" if taken >= 0 else "during a step"
            summary = writer.abort("interrupted", f"stopped by the user (Ctrl-C) {where}")
            result = RunResult(scenario, mode, writer.partial_path, summary,
                               time.time() - started, nav_used)
        else:
            summary = writer.finish()
            result = RunResult(scenario, mode, writer.path, summary, time.time() - started,
                               nav_used)
        result.write_sidecar(started=started, fmu_dir=fmu_dir)
        return result
    except BaseException as exc:
        if writer is not None and not writer.closed:
            summary = writer.abort("failed", str(exc) if isinstance(exc, CosimError)
                                   else f"{type(exc).__name__}: {exc}")
            RunResult(scenario, mode, writer.partial_path, summary, time.time() - started,
                      nav_used).write_sidecar(started=started, fmu_dir=fmu_dir)
        raise
    finally:
        for part in reversed(opened):
            part.close()


def _versions(mode: str, fmu_dir: Path | None) -> dict[str, str | None]:
    """Versions of what made the numbers: ggins, Python, numpy, fmpy, pythonfmu and,
    through the FMUs, their build ids."""
    from importlib import metadata

    out: dict[str, str | None] = {"ggins": __version__, "python": platform.python_version(),
                                  "platform": platform.platform()}
    for dist in ("numpy", "fmpy", "pythonfmu"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    if mode == "fmu" and fmu_dir is not None:
        from ggins.fmubuild import SLAVES, fmu_build_id
        for model in SLAVES:
            out[f"{model}.fmu build id"] = fmu_build_id(Path(fmu_dir) / f"{model}.fmu")
    return out


def write_scenario_copy(scenario: Scenario, out: str | Path) -> Path:
    """Keep the exact scenario text next to the results (reproducibility); a recording's
    path, which the text may give relative to the scenario's folder, is said first."""
    path = Path(out) / "scenario.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    head = (f"# recording: {Path(scenario.trajectory.file).resolve()}\n"
            if scenario.motion_kind == "recorded" else "")
    path.write_text(head + scenario.text, encoding="utf-8")
    return path


__all__ = ["run", "RunResult", "Verdict", "Violation", "CosimError", "initial_nav_parameters",
           "truth_parameters", "write_scenario_copy", "NAV_INIT_NAMES"]
