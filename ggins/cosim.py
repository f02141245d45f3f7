"""The co-simulation master: the truth feeding the navigator, fixed step, Jacobi.

Two interchangeable pairs run through ONE loop (:func:`_loop`):

* ``mode="fmu"``: GGTruth.fmu and GGNavigator.fmu on fmpy's low-level API
  (``fmpy.fmi2.FMU2Slave``). Per step exactly one getReal per FMU and one
  setReal (navigator inputs), on preallocated value-reference and value
  buffers; the navigator's 18 inputs are read straight out of the truth's
  output buffer (no copy).
* ``mode="in-process"``: ``ggins.truth.TruthStream`` and
  ``ggins.navigator.Navigator`` with no FMI in between: for tests and
  benchmarks, and to show the FMU path loses no accuracy.

Jacobi semantics, standard FMI: at t_k every output is read (truth readings
and true state at t_k, navigator state at t_k), the readings are set as the
navigator's inputs (the reading at t_k, eq. 6 of Tsai 1998), then both FMUs step
from t_k to t_k + h. The navigator's initial-state parameters are the truth's state
after initialisation plus the scenario's injected errors
(:func:`initial_nav_parameters`).

Every step's truth and navigation state goes to a
:class:`ggins.results.ResultsWriter`: peaks and finals over every step, rows
written every ``record_every`` steps, streamed in batches (memory flat in
duration). Ctrl-C stops cleanly between steps and leaves a marked partial
file (status ``"interrupted"``). The sidecar ``results.json`` records the
scenario, the settings, the versions, the statistics and the ``[expect]``
verdict (:meth:`RunResult.verdict`).
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import math
import platform
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections import deque
from pathlib import Path
from typing import Callable

import numpy as np

from ggins import INPUT_NAMES, OUTPUT_NAMES, __version__, timegrid
from ggins.channels import EXPECT_CHANNEL
from ggins.results import STARTUP_REPORTS, ResultsWriter, Summary, write_sidecar
from ggins.rotation import quat_multiply
from ggins.scenario import InitialErrors, Scenario
from ggins.fmubuild import navigator_fmu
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
# The in-process pair.
# --------------------------------------------------------------------------- #

class _InProcessTruth:
    def __init__(self, scenario: Scenario, h: float, chunk: int = 1000):
        from ggins.truth import TruthStream
        self._stream = TruthStream(scenario.truth(h), 0.0, h, chunk)
        self._k = 0

    def read(self):
        """(readings (18,), state (19,)) at the current step."""
        return self._stream.at(self._k)

    def step(self, t: float, h: float) -> None:
        self._k += 1

    def close(self) -> None:
        pass


class _InProcessNav:
    def __init__(self, scenario: Scenario, init: dict[str, float]):
        from ggins.navigator import Navigator
        v = [init[n] for n in NAV_INIT_NAMES]
        self._nav = Navigator(L=scenario.gradiometer.L, omega_e=scenario.omega_e,
                              r0_e=v[0:3], v0_e=v[3:6], g0_e=v[6:9], w0_b=v[9:12],
                              q0_eb=v[12:16])
        self._u = None

    def read(self):
        return self._nav.outputs()

    def set_inputs(self, readings) -> None:
        self._u = readings

    def step(self, t: float, h: float) -> None:
        try:
            self._nav.step(self._u, h)
        except ValueError as exc:
            raise CosimError(f"navigator refused the step at t = {t:.6g} s: {exc}") from None

    def close(self) -> None:
        pass


# --------------------------------------------------------------------------- #
# The FMU pair (fmpy low-level API).
# --------------------------------------------------------------------------- #

class _Slave:
    """One FMU instance on fmpy's FMU2Slave with preallocated buffers."""

    def __init__(self, fmu_path: Path, instance_name: str, outputs: tuple[str, ...],
                 inputs: tuple[str, ...] = ()):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.name = instance_name
        self.path = Path(fmu_path)
        self.log: deque[str] = deque(maxlen=50)
        self._fmu = None
        self._instantiated = False
        self._unzip = None
        try:
            md = read_model_description(str(self.path))
        except Exception as exc:
            raise CosimError(f"{self.path}: not a readable FMU: {exc}") from None
        self.vars = {v.name: v for v in md.modelVariables}
        for name in (*outputs, *inputs):
            if name not in self.vars:
                raise CosimError(f"{self.path.name}: no variable named {name!r}")
        self._unzip = tempfile.mkdtemp(prefix=f"ggins-{instance_name}-")
        extract(str(self.path), self._unzip)
        try:
            self._fmu = FMU2Slave(guid=md.guid, unzipDirectory=self._unzip,
                                  modelIdentifier=md.coSimulation.modelIdentifier,
                                  instanceName=instance_name)
            self._callbacks = self._make_callbacks()
            self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:
            self.close()
            raise CosimError(f"{self.path.name}: cannot instantiate: {exc}"
                             + (f" -- FMU log: {'; '.join(self.log)}" if self.log else "")) \
                from None
        self._instantiated = True
        vr_t = ctypes.c_uint
        self._out_vr = (vr_t * len(outputs))(*(self.vars[n].valueReference for n in outputs))
        self._out_n = len(outputs)
        self.out_buf = (ctypes.c_double * len(outputs))()
        self.out = np.ctypeslib.as_array(self.out_buf)     # a view on out_buf
        self._in_vr = (vr_t * len(inputs))(*(self.vars[n].valueReference for n in inputs))
        self._in_n = len(inputs)
        self._in_ptr = None

    def _make_callbacks(self):
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        labels = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")
        log = self.log

        def logger(component, instance, status, category, message):
            text = message.decode("utf-8", "replace") if message else ""
            label = labels[status] if 0 <= status < len(labels) else str(status)
            log.append(f"[{label}] {text}")

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(cb))
        except Exception:   # the proxy only formats variadic messages
            pass
        return cb

    def _fail(self, what: str, exc: Exception) -> CosimError:
        tail = "; ".join(list(self.log)[-5:])
        return CosimError(f"{self.name} ({self.path.name}): {what} failed: {exc}"
                          + (f" -- FMU log: {tail}" if tail else ""))

    def initialise(self, parameters: dict[str, object]) -> None:
        """setupExperiment(0), set parameters, enter/exit initialisation mode."""
        f = self._fmu
        try:
            f.setupExperiment(startTime=0.0)
            reals = [(self.vars[k].valueReference, float(v)) for k, v in parameters.items()
                     if self.vars[k].type == "Real"]
            strings = [(self.vars[k].valueReference, str(v)) for k, v in parameters.items()
                       if self.vars[k].type == "String"]
            ints = [(self.vars[k].valueReference, int(v)) for k, v in parameters.items()
                    if self.vars[k].type in ("Integer", "Enumeration")]
            bools = [(self.vars[k].valueReference, bool(v)) for k, v in parameters.items()
                     if self.vars[k].type == "Boolean"]
            if reals:
                f.setReal(*zip(*reals))
            if strings:
                f.setString([vr for vr, _ in strings], [s for _, s in strings])
            if ints:
                f.setInteger(*zip(*ints))
            if bools:
                f.setBoolean(*zip(*bools))
            f.enterInitializationMode()
            f.exitInitializationMode()
        except KeyError as exc:
            raise CosimError(f"{self.path.name}: no parameter named {exc.args[0]!r}") from None
        except Exception as exc:
            raise self._fail("initialisation", exc) from None

    def connect_inputs(self, source_buf, offset: int = 0) -> None:
        """Take this FMU's inputs from ``source_buf[offset:offset+n]`` (ctypes doubles)."""
        # An array sharing the source's memory (and keeping the source alive).
        self._in_ptr = (ctypes.c_double * self._in_n).from_buffer(
            source_buf, offset * ctypes.sizeof(ctypes.c_double))

    def read(self):
        """getReal of the outputs into ``out`` (one FMI call)."""
        try:
            self._fmu.fmi2GetReal(self._fmu.component, self._out_vr, self._out_n, self.out_buf)
        except Exception as exc:
            raise self._fail("fmi2GetReal", exc) from None
        return self.out

    def set_inputs(self, _readings=None) -> None:
        """setReal of the inputs from the connected buffer (one FMI call); the
        argument, which the in-process navigator takes, is not needed."""
        try:
            self._fmu.fmi2SetReal(self._fmu.component, self._in_vr, self._in_n, self._in_ptr)
        except Exception as exc:
            raise self._fail("fmi2SetReal", exc) from None

    def step(self, t: float, h: float) -> None:
        try:
            self._fmu.fmi2DoStep(self._fmu.component, t, h, 1)
        except Exception as exc:
            raise self._fail(f"doStep at t = {t:.6g} s", exc) from None

    def close(self) -> None:
        """terminate, freeInstance (unloads the library), remove the unzipped copy."""
        if self._instantiated:
            with contextlib.suppress(Exception):
                self._fmu.terminate()
            with contextlib.suppress(Exception):
                self._fmu.freeInstance()
            self._instantiated = False
        if self._unzip:
            shutil.rmtree(self._unzip, ignore_errors=True)
            self._unzip = None


class _FMUTruth:
    def __init__(self, fmu_path: Path, scenario: Scenario, h: float):
        self.slave = _Slave(fmu_path, "truth", INPUT_NAMES + OUTPUT_NAMES)
        # The exact scenario text goes to the FMU as a file of its own.
        self._tmp = tempfile.mkdtemp(prefix="ggins-scenario-")
        path = Path(self._tmp) / f"{scenario.name}.toml"
        path.write_text(scenario.text, encoding="utf-8")
        try:
            self.slave.initialise(truth_parameters(self.slave.vars, path, h, fmu_path))
        except BaseException:
            self.close()
            raise
        # Views on the output buffer, which every getReal refills in place.
        n = len(INPUT_NAMES)
        self._views = (self.slave.out[:n], self.slave.out[n:])

    def read(self):
        """(readings (18,), state (19,)) at the current step, as views (one getReal)."""
        self.slave.read()
        return self._views

    def step(self, t: float, h: float) -> None:
        self.slave.step(t, h)

    def close(self) -> None:
        self.slave.close()
        shutil.rmtree(self._tmp, ignore_errors=True)


def _fmu_nav(fmu_path: Path, scenario: Scenario, init: dict[str, float],
             truth: _FMUTruth) -> _Slave:
    """The navigator FMU, initialised, its inputs read in place from the truth's
    first 18 outputs (so ``set_inputs`` ignores the readings it is handed)."""
    nav = _Slave(fmu_path, "nav", OUTPUT_NAMES, INPUT_NAMES)
    try:
        nav.initialise(dict(init, L=scenario.gradiometer.L, omega_e=scenario.omega_e))
    except BaseException:
        nav.close()
        raise
    nav.connect_inputs(truth.slave.out_buf, 0)
    return nav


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


def _loop(truth, nav, writer: ResultsWriter, n_steps: int, h: float,
          stop: _StopFlag, callback: Callable[[int, float], None] | None, bar) -> int:
    """Run n_steps Jacobi steps; returns the number taken. Records k = 0..taken."""
    add = writer.add
    tread, nread, nset = truth.read, nav.read, nav.set_inputs
    tstep, nstep = truth.step, nav.step
    every = 1000
    k = 0
    while k < n_steps:
        t = k * h                           # no accumulated round-off
        y, x = tread()                      # readings and true state at t_k
        add(k, x, nread())                  # navigator state at t_k
        nset(y)                             # the reading at t_k (standard semantics)
        tstep(t, h)
        nstep(t, h)
        k += 1
        if callback is not None:
            callback(k, k * h)
        if stop.stop:
            break
        if bar is not None and k % every == 0:
            bar.update(every)
    y, x = tread()
    add(k, x, nread())                      # the state after the last step
    if bar is not None:
        bar.update(k % every)
    return k


def run(scenario: Scenario, out: str | Path | None = None, *, mode: str = "fmu",
        fmu_dir: str | Path | None = None, navigator: str | None = None, results_name: str = "results.csv",
        progress: bool | None = None, callback: Callable[[int, float], None] | None = None,
        chunk: int = 2048, truth_chunk: int = 1000) -> RunResult:
    """Co-simulate a scenario and stream its results into ``out/results_name``.

    mode : "fmu" (GGTruth.fmu + GGNavigator.fmu from ``fmu_dir``) or "in-process".
    navigator : with mode="fmu", "native" (native/fmi2/GGNavigator.fmu), "python"
        (the pythonfmu GGNavigator.fmu) or None: the native one when it is built.
    out : results folder (a temporary one when None).
    progress : tqdm bar on stderr; None = only on a terminal and for long runs.
    chunk : rows buffered by the results writer; truth_chunk : samples the
        in-process truth computes ahead (both bound the memory in use).
    callback : called as callback(k, t) after every step (tests use it to
        interrupt: raising KeyboardInterrupt or sending SIGINT stops the run
        like Ctrl-C).
    Returns a RunResult, whose results.json sidecar is written. status
    "interrupted" means Ctrl-C: the results file keeps its ``.partial`` name.
    Other failures raise CosimError after the partial file is closed and marked.
    """
    if mode not in ("fmu", "in-process"):
        raise ValueError(f"mode must be 'fmu' or 'in-process', got {mode!r}")
    h = float(scenario.step)
    n_steps = scenario.n_steps
    out = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="ggins-run-"))
    started = time.time()

    truth = nav = None
    writer = None
    try:
        if mode == "fmu":
            if fmu_dir is None:
                raise ValueError("mode='fmu' needs fmu_dir (the folder holding the FMUs)")
            fmu_dir = Path(fmu_dir)
            truth = _FMUTruth(fmu_dir / "GGTruth.fmu", scenario, h)
        else:
            truth = _InProcessTruth(scenario, h, truth_chunk)
        _, x0 = truth.read()
        init = initial_nav_parameters(x0, scenario.initial_errors)
        if mode == "fmu":
            nav = _fmu_nav(navigator_fmu(fmu_dir, navigator), scenario, init, truth)
        else:
            try:
                nav = _InProcessNav(scenario, init)
            except ValueError as exc:
                raise CosimError(f"navigator refused its initial state: {exc}") from None

        nav_used = nav.path.relative_to(fmu_dir).as_posix() if mode == "fmu" else "in-process"
        writer = ResultsWriter(out / results_name, h, scenario.record_every, chunk)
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
                    taken = _loop(truth, nav, writer, n_steps, h, stop, callback, bar)
                except KeyboardInterrupt:
                    stop.stop = True
                    taken = -1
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
        for part in (nav, truth):
            if part is not None:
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
    """Keep the exact scenario text next to the results (reproducibility)."""
    path = Path(out) / "scenario.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(scenario.text, encoding="utf-8")
    return path


__all__ = ["run", "RunResult", "Verdict", "Violation", "CosimError", "initial_nav_parameters",
           "truth_parameters", "write_scenario_copy", "NAV_INIT_NAMES"]
