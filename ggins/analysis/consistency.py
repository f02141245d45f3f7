"""Is the aided navigator's filter consistent? Aided runs against the truth, and a
Monte-Carlo of them on dask.distributed (``ggins.analysis.montecarlo.run_tasks``).

One run (``run``) simulates the scenario's truth and aiding, navigates in closed loop
(``ggins.nav.aided``) and keeps, every ``record_every`` steps, the true error in the
filter's coordinates beside the filter's covariance. Optionally the free-inertial
navigator runs beside it on the same readings from the same start.

Consistency (Bar-Shalom, Li & Kirubarajan 2001, §5.4). For a block of n states the
normalised estimation error squared NEES = eᵀ P⁻¹ e is χ²(n) when the filter is
right; averaged over N independent runs, N·NEES̄ is χ²(N n), so NEES̄ lies inside
[χ²_{0.025}(N n), χ²_{0.975}(N n)] / N at 95 % of the times. Each run of the
Monte-Carlo draws its start error and its instrument biases from the filter's own
prior and has its own reading and aiding noise (seed), so the prior is the truth.
With ``[aiding.filter] calibration`` the scale factors and misalignments are drawn from
the filter's calibration prior too, and the true calibration state vec(W) = vec(D E)
comes from the truth's instrument (``error_model.calibration_state``).

    ggins consistency SCENARIO --runs N [--duration S] [--plot DIR] [--json FILE|-]
                      [--instrument NAME] [--at T1,T2]
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import logging

import numpy as np

from ggins.nav import error_model as em
from ggins.nav.aided import AidedNavigator, calibration_sigmas, initial_covariance
from ggins.physics.earth import C_en
from ggins.nav.aiding import AidingSensors
from ggins.nav.navigator import Navigator
from ggins.physics.rotation import quat_multiply

_LOG = logging.getLogger(__name__)
#: NEES blocks: name -> slice of the filter state.
BLOCKS = {"position": em.DR, "velocity": em.DV, "attitude": em.PHI}
#: Local-level channels of the plots and tables: (name, unit, filter slice).
CHANNELS = (("r", "m", em.DR), ("v", "m/s", em.DV), ("att", "rad", em.PHI))
_AXES = "ned"
#: The 12 decoded-sample biases of the filter state (ggins.nav.error_model BF, BS, BA):
#: (label, unit), in state order.
BIAS_LABELS = (*((f"f_O_{a}", "m/s2") for a in "xyz"),
               *((f"S{ij}", "1/s2") for ij in ("11", "22", "33", "12", "13", "23")),
               *((f"wdot_{a}", "rad/s2") for a in "xyz"))
#: The 36 calibration states (ggins.nav.error_model CAL, vec(W) row-major): W[u, f_c],
#: the error of decoded component u per unit specific force along body axis c.
CAL_LABELS = tuple(f"W[{u},f_{c}]" for u, _ in BIAS_LABELS for c in "xyz")
#: Steps between two progress reports of a run.
_PROGRESS_EVERY = 2000
#: The dask event topic on which Monte-Carlo tasks report simulated seconds.
PROGRESS_TOPIC = "ggins-consistency-progress"


def rotation_vector(q_a, q_b):
    """φ (..., 3) with C_a = exp([φ×]) C_b on E axes, |φ| < π: 2 atan2-scaled vec of
    q_a ⊗ q_b* for quaternions (..., 4) (sign of q ignored)."""
    d = quat_multiply(np.asarray(q_a, float), np.asarray(q_b, float) * [1, -1, -1, -1])
    d = d * np.where(d[..., :1] < 0, -1.0, 1.0)
    s = np.linalg.norm(d[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, d[..., :1])
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(s > 0, d[..., 1:] * angle / np.where(s > 0, s, 1.0), 2.0 * d[..., 1:])


def navigation_error(report, state):
    """The navigation part of the filter state (..., 15), navigated minus true, from the
    navigator's 16 coordinates ``report`` and the true state (19, OUTPUT_NAMES order)."""
    report, state = np.asarray(report, float), np.asarray(state, float)
    e = np.zeros(report.shape[:-1] + (em.N_NAV,))
    e[..., em.DR] = report[..., 7:10] - state[..., 0:3]
    e[..., em.DV] = report[..., 10:13] - state[..., 3:6]
    e[..., em.DG] = report[..., 13:16] - state[..., 6:9]
    e[..., em.DW] = report[..., 0:3] - state[..., 9:12]
    q = report[..., 3:7] / np.linalg.norm(report[..., 3:7], axis=-1, keepdims=True)
    e[..., em.PHI] = rotation_vector(q, state[..., 12:16])
    return e


def _start(truth_state, e):
    """Navigator initial state (r, v, g, w, q) = truth + the error e (15,) in filter
    coordinates (attitude: q = exp(φ/2) ⊗ q_true on E axes)."""
    s = np.asarray(truth_state, float)
    phi = e[em.PHI]
    angle = np.linalg.norm(phi)
    dq = np.r_[math.cos(0.5 * angle), (math.sin(0.5 * angle) / angle if angle else 0.5) * phi]
    q = quat_multiply(dq, s[12:16])
    return (s[0:3] + e[em.DR], s[3:6] + e[em.DV], s[6:9] + e[em.DG], s[9:12] + e[em.DW],
            q / np.linalg.norm(q))


def scenario_error(scenario, truth_state):
    """The scenario's [initial_errors] (15,) in filter coordinates (its attitude is on
    body axes: q_nav = q_true ⊗ exp(φ_b/2), i.e. φ_e = C_eb φ_b)."""
    ie = scenario.initial_errors
    e = np.zeros(em.N_NAV)
    e[em.DR], e[em.DV], e[em.DG], e[em.DW] = ie.dr_e, ie.dv_e, ie.dg_e, ie.dw_b
    e[em.PHI] = em.dcm(truth_state[12:16]) @ np.asarray(ie.attitude, float)
    return e


@dataclass
class AidedRun:
    """One aided run, every ``record_every`` steps from t = 0.

    t (m,) [s]; truth, outputs, free (m, 19): true state, aided outputs, free-inertial
    outputs (None when not run); error (m, n): the true filter state (navigated minus
    true; for the decoded-sample biases, the part not yet taken out of the readings)
    minus the filter's estimate of it, n the filter layout's size; P (m, n, n);
    bias (13,): the true decoded-sample biases and baro bias at the end;
    estimate (13,), estimate_sigma (13,): the filter's at the end; gnss (m,) bool:
    GNSS epochs inside the last record interval (False in an outage);
    counts: {measurement: [accepted, refused]}; us_per_step: aided cost per step;
    calibration, calibration_estimate, calibration_sigma (36,): with the CAL block, the
    true vec(W), the filter's estimate and 1-σ at the end (else None); specific_force
    (3,): the mean decoded f_O over the run [m/s², body axes]; stopped: why the run ended
    early (``run(keep_going=True)``), else None.
    """
    t: np.ndarray
    truth: np.ndarray
    outputs: np.ndarray
    free: np.ndarray | None
    error: np.ndarray
    P: np.ndarray
    bias: np.ndarray
    estimate: np.ndarray
    estimate_sigma: np.ndarray
    gnss: np.ndarray
    counts: dict
    us_per_step: float
    free_us_per_step: float | None = None
    calibration: np.ndarray | None = None
    calibration_estimate: np.ndarray | None = None
    calibration_sigma: np.ndarray | None = None
    specific_force: np.ndarray | None = None
    stopped: str | None = None

    def nees(self, block):
        """NEES (m,) of a block of the filter state (a BLOCKS name or a slice)."""
        s = BLOCKS.get(block, block)
        e, P = self.error[:, s], self.P[:, s, s]
        return np.einsum("ti,ti->t", e, np.linalg.solve(P, e[..., None])[..., 0])

    def ned(self, channel, free=False):
        """(error (m, 3), 1-σ (m, 3)) of a CHANNELS name on local-level N, E, D axes at
        the true position; ``free``: the free-inertial error (σ None)."""
        s = dict((c[0], c[2]) for c in CHANNELS)[channel]
        C = C_en(self.truth[:, 16], self.truth[:, 17])
        if free:
            e = navigation_error(_report(self.free), self.truth)[:, s]
            return np.einsum("tji,tj->ti", C, e), None
        e = np.einsum("tji,tj->ti", C, self.error[:, s])
        Pn = np.einsum("tji,tjk,tkl->til", C, self.P[:, s, s], C)
        return e, np.sqrt(np.maximum(np.einsum("tii->ti", Pn), 0.0))


def _report(outputs):
    """Navigator coordinates (m, 16) from outputs (m, 19): w, q, r, v, g."""
    o = np.asarray(outputs)
    return np.concatenate([o[:, 9:12], o[:, 12:16], o[:, 0:9]], axis=1)


def run(scenario, *, duration=None, seed=None, record_every=None, free=False, log=None,
        progress=None, keep_going=False, navigator=None, fmu_dir=None):
    """An aided run of ``scenario`` (a ggins.master.scenario.Scenario with an [aiding] section).

    seed None: the scenario as written ([initial_errors], its biases and seeds).
    seed s: a Monte-Carlo draw: start error and reading biases from the filter's
    prior (in place of the scenario's), reading noise seed and aiding seed derived
    from s. progress: called as progress(seconds) with the simulated seconds done
    since its last call, every _PROGRESS_EVERY steps (the free-inertial run beside it
    counts too). keep_going: when the aided navigator refuses a step (its state or
    covariance no longer finite: a filter that has lost lock), end the run there and
    return what was recorded (``AidedRun.stopped`` says why) instead of raising.
    navigator "native" or "native-fmi3": the native GGAidedNavigator FMU in
    fmu_dir (ggins.analysis.native_aided) in place of ggins.nav.aided. Returns an AidedRun.
    """
    import time

    from ggins.physics.truth import TruthStream

    if scenario.aiding is None:
        raise ValueError(f"scenario {scenario.name}: no [aiding] section")
    h = scenario.step
    n = int(round((duration or scenario.duration) / h))
    every = record_every or max(1, int(round(scenario.record_interval / h)))
    aiding, grad = scenario.aiding, scenario.gradiometer
    s0 = scenario.truth(h).sample(np.array([0.0]))[1][0]
    probe = Navigator(grad.L, scenario.omega_e, s0[0:3], s0[3:6], s0[6:9], s0[9:12], s0[12:16])
    if seed is None:
        e0 = scenario_error(scenario, s0)
    else:
        rng = np.random.default_rng([int(seed), 0x61696465])
        P0 = initial_covariance(probe, aiding, spec=grad.errors.spec)
        e0 = rng.multivariate_normal(np.zeros(em.N_NAV), P0[:em.N_NAV, :em.N_NAV])
        extra = rng.normal(0.0, aiding.filter.bias_sigma, 18)   # [m/s²], from the prior
        drawn, fs = {}, aiding.filter
        if fs.calibration:                       # k, m from the filter's prior, not the spec
            sk, sm = calibration_sigmas(aiding, grad.errors.spec)
            drawn = dict(scale_factor=rng.normal(0.0, sk, (6, 3)),
                         misalignment=rng.normal(0.0, sm, (6, 3, 2)),
                         spec=dataclasses.replace(grad.errors.spec, scale_factor=0.0,
                                                  misalignment=0.0))
            fs = dataclasses.replace(fs, scale_factor_sigma=sk, misalignment_sigma=sm)
        errors = dataclasses.replace(grad.errors, bias=tuple(extra),
                                     seed=grad.errors.seed + 7919 * int(seed), **drawn)
        grad = dataclasses.replace(grad, errors=errors)
        scenario = dataclasses.replace(scenario, gradiometer=grad,
                                       aiding=dataclasses.replace(aiding, filter=fs,
                                                                  seed=aiding.seed
                                                                  + 104729 * int(seed)))
        aiding = scenario.aiding
    truth = scenario.truth(h)
    stream = TruthStream(truth, 0.0, h)
    start = _start(s0, e0)
    nav = Navigator(grad.L, scenario.omega_e, *start)
    native = navigator in ("native", "native-fmi3")
    if native:                             # the native FMU: the default layout, no CAL
        aided = _native(scenario, nav, start, navigator, fmu_dir)
    else:
        aided = AidedNavigator(nav, aiding, grad.errors.noise_psd, grad.errors.resolution,
                               log=log, spec=grad.errors.spec)
    report = aided.report if native else (lambda: nav.get_state().report)
    cal = aided.layout["CAL"] if not native and "CAL" in aided.layout else None
    true_cal = None if cal is None else em.calibration_state(
        nav, grad.errors.actual("scale_factor"), grad.errors.actual("misalignment"))
    sensors = AidingSensors(aiding, h)
    m = n // every + 1
    nf = em.N_FILTER if native else aided.layout.n
    out = dict(truth=np.empty((m, 19)), outputs=np.empty((m, 19)), error=np.empty((m, nf)),
               P=np.empty((m, nf, nf)), gnss=np.zeros(m, bool))
    D = em.decoding_matrix(nav)
    true_bias = D @ grad.errors.actual("bias").reshape(18)
    baro_bias = lambda k: (sensors.bias("baro", k // sensors._every["baro"])[0]  # noqa: E731
                           if aiding.baro and aiding.baro.bias_sigma else 0.0)

    def record(i, k, state):
        out["truth"][i], out["outputs"][i] = state, aided.outputs()
        x = np.zeros(nf)                           # the true filter state
        x[:em.N_NAV] = navigation_error(report(), state)
        x[em.N_NAV:em.N] = true_bias - aided.bias
        x[em.BH] = baro_bias(k)
        if cal is not None:
            x[cal] = true_cal - aided.calibration
        out["error"][i] = x - aided.e              # what the filter has not found
        out["P"][i] = aided.P

    record(0, 0, stream.at(0)[1])
    seen_gnss = False
    f_sum = np.zeros(3)
    stopped = None
    t0 = time.perf_counter()
    for k in range(n):
        readings, state = stream.at(k)
        if k % every == 0:
            f_sum += D[0:3] @ readings
        sample = sensors.at(k, state)
        seen_gnss |= sample.gnss_valid
        try:
            aided.step(readings.tolist(), h, sample)
        except ValueError as exc:
            if not keep_going:
                raise
            stopped = f"the aided navigator stopped at t = {k * h:g} s: {exc}"
            (log or _LOG.warning)(stopped)
            n, m = k, k // every + 1
            out = {key: v[:m] for key, v in out.items()}
            break
        if (k + 1) % every == 0:
            i = (k + 1) // every
            record(i, k + 1, stream.at(k + 1)[1])
            out["gnss"][i], seen_gnss = seen_gnss, False
        if progress is not None and (k + 1) % _PROGRESS_EVERY == 0:
            progress(_PROGRESS_EVERY * h / (2 if free else 1))
    cost = (time.perf_counter() - t0) / max(n, 1) * 1e6
    est, sig = aided.instrument_errors()
    cal_est, cal_sig = aided.calibration_errors() if cal is not None else (None, None)
    counts = {k: list(v) for k, v in aided.counts.items()}
    if native:
        aided.close()
    free_out, free_cost = None, None
    if free:
        fnav = Navigator(grad.L, scenario.omega_e, *start)
        free_out = np.full((m, 19), np.nan)      # NaN after the free navigator gives out
        free_out[0] = fnav.outputs()
        t0 = time.perf_counter()
        k = 0
        try:
            for k in range(n):
                fnav.step(stream.at(k)[0].tolist(), h)
                if (k + 1) % every == 0:
                    free_out[(k + 1) // every] = fnav.outputs()
                if progress is not None and (k + 1) % _PROGRESS_EVERY == 0:
                    progress(_PROGRESS_EVERY * h / 2)
        except ValueError as exc:                # its errors grew beyond any physical range
            (log or _LOG.warning)(f"free-inertial navigator stopped at t = {k * h:g} s: {exc}")
        free_cost = (time.perf_counter() - t0) / max(k + 1, 1) * 1e6
    return AidedRun(np.arange(m) * every * h, out["truth"], out["outputs"], free_out,
                    out["error"], out["P"], np.r_[true_bias, baro_bias(n)], est, sig,
                    out["gnss"], counts, cost, free_cost, true_cal, cal_est, cal_sig,
                    f_sum / max(1, -(-n // every)), stopped)


def _native(scenario, nav, start, navigator, fmu_dir):
    """The native GGAidedNavigator of the scenario's aiding, from the start (r, v, g, w, q)."""
    from ggins.analysis.native_aided import NativeAided, fmu_path
    from ggins.fmi.variables import NAV_INIT_NAMES
    from ggins.master.plan import aided_parameters, native_aided_problem
    problem = native_aided_problem(scenario)
    if problem is not None:
        raise ValueError(problem)
    values = [float(x) for part in start for x in part]
    p = dict(zip(NAV_INIT_NAMES, values), L=nav.L, omega_e=nav.omega_e)
    p.update(aided_parameters(scenario))
    return NativeAided(fmu_path(fmu_dir, navigator), p)


def with_instrument(scenario, errors):
    """The aided scenario with the truth's instrument replaced by ``errors`` (an
    InstrumentErrors, e.g. a preset's alone) and the filter told about it: the reading
    bias prior the RSS of the scenario filter's bias_sigma, the spec's bias σ, the RMS of
    the given biases and the nonlinearity's bias under 1 g (K2 g², g = 9.81 m/s²); the
    white noise and resolution the instrument's (FilterSettings None); and, when the spec
    has scale factors or misalignments, the calibration block with them as its prior.
    Not modelled by the filter: flicker (bias instability), bias random walk, the
    position errors and the sampling (their effect is what the run shows)."""
    f = scenario.aiding.filter
    sp = errors.spec
    k2 = np.asarray(errors.actual("nonlinearity"))
    bias = math.sqrt(f.bias_sigma**2 + sp.bias**2
                     + float(np.mean(np.square(errors.bias)))
                     + float(np.mean(np.square(k2))) * 9.81**4)
    calibrate = sp.scale_factor > 0 or sp.misalignment > 0
    fs = dataclasses.replace(f, bias_sigma=bias, noise_psd=None, resolution=None,
                             calibration=calibrate or f.calibration,
                             scale_factor_sigma=None if calibrate else f.scale_factor_sigma,
                             misalignment_sigma=None if calibrate else f.misalignment_sigma)
    grad = dataclasses.replace(scenario.gradiometer, errors=errors)
    return dataclasses.replace(scenario, gradiometer=grad,
                               aiding=dataclasses.replace(scenario.aiding, filter=fs))


#: The channels ``errors_at`` reports: local level N, E, D, horizontal; attitude N, E, D.
AT_CHANNELS = ("r_n", "r_e", "r_d", "r_h", "v_n", "v_e", "v_d", "v_h", "att_n", "att_e", "att_d")


def errors_at(r: AidedRun, times) -> dict:
    """{t: {channel: (error, 1-σ)}} of run r at the recorded times nearest ``times`` [s]
    (AT_CHANNELS; r_h, v_h: the horizontal norm and √(σ_n² + σ_e²))."""
    out = {}
    for t in times:
        if t > r.t[-1] + 0.5 * (r.t[1] - r.t[0] if len(r.t) > 1 else 0.0):
            continue                                 # after a run that stopped early
        i = int(np.argmin(np.abs(r.t - t)))
        row = {}
        for name in ("r", "v", "att"):
            e, s = r.ned(name)
            for j, ax in enumerate(_AXES):
                row[f"{name}_{ax}"] = (float(e[i, j]), float(s[i, j]))
            if name != "att":
                row[f"{name}_h"] = (float(np.hypot(e[i, 0], e[i, 1])),
                                    float(np.hypot(s[i, 0], s[i, 1])))
        out[float(r.t[i])] = row
    return out


def errors_at_table(r: AidedRun, times) -> str:
    lines = [f"{'t [s]':>8} " + " ".join(f"{c:>21}" for c in AT_CHANNELS),
             f"{'':>8} " + " ".join(f"{'error (1-sigma)':>21}" for _ in AT_CHANNELS)]
    for t, row in errors_at(r, times).items():
        lines.append(f"{t:8g} " + " ".join(f"{row[c][0]:+10.2e} ({row[c][1]:8.2e})"
                                           for c in AT_CHANNELS))
    return "aided errors (m, m/s, rad; navigated minus true) and the filter's 1-sigma:\n" \
        + "\n".join(lines)


# ------------------------------------------------------------------ Monte-Carlo

def _report_progress(seconds: float) -> None:
    """Tell the client of the dask worker running this task the simulated seconds done."""
    from distributed import get_worker
    try:
        get_worker().log_event(PROGRESS_TOPIC, seconds)
    except ValueError:                    # not on a worker (a synchronous scheduler)
        pass


def _mc_task(scenario, duration, seed, record_every, navigator=None, fmu_dir=None):
    """One Monte-Carlo run (a dask task): what the statistics need, small."""
    r = run(scenario, duration=duration, seed=seed, record_every=record_every,
            log=lambda msg: None, progress=_report_progress, navigator=navigator,
            fmu_dir=fmu_dir)
    ned = [r.ned(c[0]) for c in CHANNELS]
    sb = slice(em.N_NAV, em.N)
    eb, Pb = r.error[-1, sb], r.P[-1, sb, sb]
    out = dict(t=r.t, nees=np.stack([r.nees(b) for b in BLOCKS], -1),
               err=np.concatenate([e for e, _ in ned], -1),
               sig=np.concatenate([s for _, s in ned], -1),
               bias_err=eb, bias_sig=np.sqrt(np.diag(Pb)),
               bias_nees=float(eb @ np.linalg.solve(Pb, eb)), counts=r.counts)
    if r.calibration is not None:
        c = slice(em.N_FILTER, em.N_FILTER + em.N_CAL)
        ec, Pc = r.error[-1, c], r.P[-1, c, c]
        out.update(cal_err=ec, cal_sig=np.sqrt(np.diag(Pc)),
                   cal_nees=float(ec @ np.linalg.solve(Pc, ec)))
    return out


def _add_counts(counts) -> dict:
    """{measurement: [accepted, refused]} summed over runs."""
    total: dict = {}
    for c in counts:
        for name, (accepted, refused) in c.items():
            a, b = total.get(name, (0, 0))
            total[name] = [a + accepted, b + refused]
    return total


@dataclass
class ConsistencyResult:
    """N aided runs of one scenario. t (m,) [s]; nees (N, m, 3) per BLOCKS; err, sig
    (N, m, 9): error and 1-σ on local-level N, E, D for r [m], v [m/s], att [rad];
    bias_err, bias_sig (N, 12): decoded-sample bias error and 1-σ at the end;
    bias_nees (N,); seeds (N,); counts: {measurement: [accepted, refused]} over
    the runs; cal_err, cal_sig (N, 36), cal_nees (N,): the same for the calibration
    states, with them (else None)."""
    scenario: str
    t: np.ndarray
    nees: np.ndarray
    err: np.ndarray
    sig: np.ndarray
    bias_err: np.ndarray
    bias_sig: np.ndarray
    bias_nees: np.ndarray
    seeds: np.ndarray
    counts: dict = dataclasses.field(default_factory=dict)
    cal_err: np.ndarray | None = None
    cal_sig: np.ndarray | None = None
    cal_nees: np.ndarray | None = None

    @property
    def runs(self) -> int:
        return len(self.seeds)

    def band(self, dof=3, confidence=0.95):
        """The central ``confidence`` interval of the average NEES of N runs of a
        ``dof``-state block: χ²(N·dof) quantiles over N."""
        from ggins.nav.kalman import chi2_quantile
        n, a = self.runs, 0.5 * (1.0 - confidence)
        return chi2_quantile(a, n * dof) / n, chi2_quantile(1.0 - a, n * dof) / n

    def mean_nees(self):
        """NEES̄ (m, 3): the average over the runs, per block."""
        return self.nees.mean(axis=0)

    def inside(self):
        """(3,) the fraction of epochs (t > 0) at which NEES̄ lies inside the 95 % band."""
        lo, hi = self.band()
        m = self.mean_nees()[1:]
        return np.mean((m > lo) & (m < hi), axis=0)

    def rms_error(self):
        """(9,) RMS error over runs and epochs (t > 0), N E D per CHANNELS."""
        return np.sqrt(np.mean(self.err[:, 1:]**2, axis=(0, 1)))

    def rms_sigma(self):
        """(9,) RMS reported σ over runs and epochs (t > 0): the σ the ratio divides by."""
        return np.sqrt(np.mean(self.sig[:, 1:]**2, axis=(0, 1)))

    def rms_ratio(self):
        """(9,) RMS error over the RMS reported σ (1 for a consistent filter)."""
        return self.rms_error() / self.rms_sigma()

    def to_json(self) -> dict:
        """The statistics of :meth:`table`, labelled, for a machine (``--json``)."""
        lo, hi = self.band()
        blo, bhi = self.band(dof=self.bias_err.shape[1])
        m, inside = self.mean_nees(), self.inside()
        rms, sig, ratio = self.rms_error(), self.rms_sigma(), self.rms_ratio()
        b = np.abs(self.bias_err / self.bias_sig)
        return {
            "scenario": self.scenario, "runs": self.runs, "duration_s": float(self.t[-1]),
            "seeds": [int(x) for x in self.seeds],
            "nees": {"band_95": [float(lo), float(hi)], "states_per_block": 3, "blocks": {
                name: {"time_mean": float(m[1:, j].mean()), "final": float(m[-1, j]),
                       "fraction_of_epochs_in_band": float(inside[j])}
                for j, name in enumerate(BLOCKS)}},
            "channels": {f"{name}_{_AXES[i]}": {
                "unit": unit, "rms_error": float(rms[3 * j + i]),
                "rms_sigma": float(sig[3 * j + i]), "ratio": float(ratio[3 * j + i])}
                for j, (name, unit, _) in enumerate(CHANNELS) for i in range(3)},
            "decoded_biases": {
                "nees_mean": float(self.bias_nees.mean()), "states": len(BIAS_LABELS),
                "band_95": [float(blo), float(bhi)], "fraction_within_1_sigma": float(np.mean(b < 1)),
                "fraction_within_2_sigma": float(np.mean(b < 2)),
                "final_sigma": {label: {"unit": unit, "value": float(v)} for (label, unit), v
                                in zip(BIAS_LABELS, self.bias_sig.mean(0))}},
            "measurements": {name: {"accepted": int(a), "refused": int(r)}
                             for name, (a, r) in self.counts.items()},
            **({} if self.cal_err is None else {"calibration": self._calibration_stats()}),
        }

    def _calibration_stats(self) -> dict:
        lo, hi = self.band(dof=em.N_CAL)
        b = np.abs(self.cal_err / self.cal_sig)
        return {"nees_mean": float(self.cal_nees.mean()), "states": em.N_CAL,
                "band_95": [float(lo), float(hi)],
                "fraction_within_1_sigma": float(np.mean(b < 1)),
                "fraction_within_2_sigma": float(np.mean(b < 2))}

    def table(self) -> str:
        lo, hi = self.band()
        blo, bhi = self.band(dof=self.bias_err.shape[1])
        m = self.mean_nees()
        lines = [f"Consistency of the aided filter: {self.scenario}, N = {self.runs} runs, "
                 f"{self.t[-1]:g} s each",
                 f"average NEES (3 states) 95 % band [{lo:.3f}, {hi:.3f}]",
                 f"{'block':>9} {'time-mean':>10} {'final':>8} {'epochs in band':>15}"]
        for j, name in enumerate(BLOCKS):
            lines.append(f"{name:>9} {m[1:, j].mean():10.3f} {m[-1, j]:8.3f} "
                         f"{100 * self.inside()[j]:14.1f}%")
        lines.append("RMS error, RMS reported sigma (their ratio), per axis N, E, D:")
        ratio, rms, sig = self.rms_ratio(), self.rms_error(), self.rms_sigma()
        for j, (name, unit, _) in enumerate(CHANNELS):
            cells = "  ".join(f"{_AXES[i].upper()} {rms[3 * j + i]:.3e}, {sig[3 * j + i]:.3e} "
                              f"({ratio[3 * j + i]:.3f})" for i in range(3))
            lines.append(f"{name:>4} [{unit}]: {cells}")
        b = self.bias_err / self.bias_sig
        lines.append(f"decoded-sample biases at the end: NEES̄ {self.bias_nees.mean():.3f} "
                     f"(12 states, band [{blo:.3f}, {bhi:.3f}]); |error| < 1σ in "
                     f"{100 * np.mean(np.abs(b) < 1):.1f} %, < 2σ in "
                     f"{100 * np.mean(np.abs(b) < 2):.1f} % of the components")
        sig0 = self.bias_sig.mean(0)
        lines.append("  final 1-sigma, f_O [m/s2] " + " ".join(f"{s:.2e}" for s in sig0[0:3])
                     + "; S [1/s2] " + " ".join(f"{s:.2e}" for s in sig0[3:9])
                     + "; wdot [rad/s2] " + " ".join(f"{s:.2e}" for s in sig0[9:12]))
        if self.cal_err is not None:
            c = self._calibration_stats()
            lines.append(f"calibration states at the end: NEES̄ {c['nees_mean']:.3f} "
                         f"({em.N_CAL} states, band [{c['band_95'][0]:.3f}, "
                         f"{c['band_95'][1]:.3f}]); |error| < 1σ in "
                         f"{100 * c['fraction_within_1_sigma']:.1f} %, < 2σ in "
                         f"{100 * c['fraction_within_2_sigma']:.1f} % of the components")
        return "\n".join(lines)


def monte_carlo(scenario, runs=20, duration=None, record_every=None, first_seed=1,
                scheduler=None, n_workers=2, progress=True, navigator=None,
                fmu_dir=None) -> ConsistencyResult:
    """N aided runs of ``scenario`` with seeds first_seed … on dask.distributed
    (``navigator``, ``fmu_dir``: as for ``run``)."""
    from ggins.analysis.montecarlo import run_tasks

    if runs < 2:
        raise ValueError(f"runs must be at least 2, got {runs}")
    seeds = np.arange(first_seed, first_seed + runs)
    every = record_every or max(1, int(round(1.0 / scenario.step)))
    seconds = float(duration or scenario.duration)
    out = run_tasks(_mc_task, [(scenario, duration, int(s), every, navigator,
                               None if fmu_dir is None else str(fmu_dir)) for s in seeds],
                    scheduler=scheduler, n_workers=n_workers, progress=progress,
                    desc="consistency", topic=PROGRESS_TOPIC, total=runs * seconds)
    stack = lambda key: np.array([o[key] for o in out]) if key in out[0] else None  # noqa: E731
    return ConsistencyResult(scenario.name, out[0]["t"], stack("nees"), stack("err"),
                             stack("sig"), stack("bias_err"), stack("bias_sig"),
                             stack("bias_nees"), seeds, _add_counts(o["counts"] for o in out),
                             stack("cal_err"), stack("cal_sig"), stack("cal_nees"))


# ------------------------------------------------------------------------ plots

def plot_run(r: AidedRun, path, title, outages=()):
    """Error and ±3σ per local-level channel (rows r, v, att; columns N, E, D), GNSS
    outages shaded, the vertical scale that of t ≥ 60 s; with a free-inertial run, a second figure ``*_vertical.png``: the
    vertical error aided and free-inertial on a log scale. Returns the paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from pathlib import Path

    path = Path(path)
    t = r.t / 60.0
    # Only what falls inside the run is drawn: the axis is the run's.
    outages = [(a, min(b, r.t[-1])) for a, b in outages if a < r.t[-1]]
    fig, axes = plt.subplots(3, 3, figsize=(13, 9), sharex=True)
    for i, (name, unit, _) in enumerate(CHANNELS):
        e, s = r.ned(name)
        for j in range(3):
            ax = axes[i, j]
            ax.fill_between(t, -3 * s[:, j], 3 * s[:, j], color="0.85", label="±3σ")
            ax.plot(t, e[:, j], lw=0.6, color="C0", label="error")
            for a, b in outages:
                ax.axvspan(a / 60.0, b / 60.0, color="C3", alpha=0.12,
                           label="GNSS outage" if a == outages[0][0] else None)
            late = r.t >= 60.0              # the scale of the settled filter, not of the start
            if late.any():
                top = 1.15 * max(np.abs(e[late, j]).max(), 3 * s[late, j].max())
                ax.set_ylim(-top, top)
            ax.set_title(f"{name}_{_AXES[j]} [{unit}]", fontsize=9)
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [min]")
        ax.set_xlim(0.0, t[-1])
    axes[0, 0].legend(fontsize=7, loc="upper right")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    paths = [path]
    if r.free is not None:
        vpath = path.with_name(path.stem + "_vertical.png")
        fig, ax = plt.subplots(figsize=(8, 4.5))
        e, s = r.ned("r")
        f, _ = r.ned("r", free=True)
        ax.semilogy(t, np.abs(f[:, 2]), color="C3", label="free-inertial |δr_d|")
        ax.semilogy(t, np.abs(e[:, 2]), color="C0", lw=0.6, label="aided |δr_d|")
        ax.semilogy(t, 3 * s[:, 2], color="k", lw=0.8, ls="--", label="aided 3σ")
        for a, b in outages:
            ax.axvspan(a / 60.0, b / 60.0, color="C3", alpha=0.12)
        ax.set_xlabel("t [min]")
        ax.set_xlim(0.0, t[-1])
        ax.set_ylabel("vertical position error [m]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        ax.set_title(f"{title}: vertical channel, aided against free-inertial")
        fig.tight_layout()
        fig.savefig(vpath, dpi=110)
        plt.close(fig)
        paths.append(vpath)
    return paths


def run_to_json(r: AidedRun, name: str, outages=()) -> dict:
    """One run's statistics, labelled, for a machine (``ggins consistency --runs 0
    --json``): per local-level channel the peak |error|, the final error and σ and
    the time-mean NEES per block; the decoded-sample biases; the measurement counts."""
    outages = [(a, b) for a, b in outages if a < r.t[-1]]
    channels = {}
    for cname, unit, _ in CHANNELS:
        e, s = r.ned(cname)
        for j, ax in enumerate(_AXES):
            channels[f"{cname}_{ax}"] = {"unit": unit, "peak": float(np.abs(e[:, j]).max()),
                                         "final": float(e[-1, j]), "final_sigma": float(s[-1, j])}
    return {"scenario": name, "runs": 1, "duration_s": float(r.t[-1]), "stopped": r.stopped,
            "outages_s": [[float(a), float(b)] for a, b in outages],
            "nees_time_mean": {b: {"states": 3, "value": float(r.nees(b)[1:].mean())}
                               for b in BLOCKS},
            "channels": channels,
            "decoded_biases": {label: {"unit": unit, "true": float(t), "estimate": float(e),
                                       "sigma": float(s)}
                               for (label, unit), t, e, s in
                               zip(BIAS_LABELS, r.bias, r.estimate, r.estimate_sigma)},
            "measurements": {k: {"accepted": int(a), "refused": int(b)}
                             for k, (a, b) in r.counts.items()},
            **({} if r.calibration is None else {"calibration": _calibration_json(r)})}


def _calibration_json(r: AidedRun) -> dict:
    obs = calibration_observability(r)
    return {"specific_force_mean": [float(v) for v in r.specific_force],
            "states": {label: {"true": float(t), "estimate": float(e), "sigma": float(s),
                               "sigma_ratio": float(q)} for label, t, e, s, q in
                       zip(CAL_LABELS, r.calibration, r.calibration_estimate,
                           r.calibration_sigma, obs["ratio"])},
            "principal_sigma_ratios": [float(v) for v in obs["principal"]],
            "decoded_error_sigma_ratio": {label: float(v) for (label, _), v in
                                          zip(BIAS_LABELS, obs["decoded"])}}


def calibration_observability(r: AidedRun) -> dict:
    """What the aiding of run r has made observable of the calibration states, from the
    filter's covariance at the start (the prior P₀) and at the end (P):

    - ``ratio`` (36,): σ_post/σ_prior of each state vec(W) (CAL_LABELS order);
    - ``principal`` (36,): σ_post/σ_prior along the principal combinations, ascending:
      the square roots of the eigenvalues of L⁻¹ P L⁻ᵀ, P₀ = L Lᵀ (1: still at the prior;
      a combination with a small one is observable);
    - ``decoded`` (12,): σ_post/σ_prior of b + W f̄, the decoded-sample error at the
      run's mean specific force f̄ (bias and calibration together, BIAS_LABELS order).
    """
    cal = slice(em.N_FILTER, em.N_FILTER + em.N_CAL)
    P0, P = r.P[0], r.P[-1]
    L = np.linalg.cholesky(P0[cal, cal])
    Li = np.linalg.inv(L)
    principal = np.sqrt(np.maximum(np.linalg.eigvalsh(Li @ P[cal, cal] @ Li.T), 0.0))
    J = np.zeros((12, em.N_FILTER + em.N_CAL))
    J[:, em.N_NAV:em.N] = np.eye(12)
    J[:, cal] = em.calibration_input(r.specific_force)
    var = lambda M: np.einsum("ij,jk,ik->i", J, M[:J.shape[1], :J.shape[1]], J)  # noqa: E731
    return {"ratio": np.sqrt(np.diag(P)[cal] / np.diag(P0)[cal]), "principal": principal,
            "decoded": np.sqrt(var(P) / var(P0))}


def _calibration_lines(r: AidedRun) -> list[str]:
    obs = calibration_observability(r)
    ratio = obs["ratio"].reshape(12, 3)
    z = np.abs(r.calibration - r.calibration_estimate) / r.calibration_sigma
    f = r.specific_force
    lines = [f"calibration W (decoded error per unit specific force; mean f_O "
             f"[{f[0]:.3g}, {f[1]:.3g}, {f[2]:.3g}] m/s2): sigma_post/sigma_prior per "
             "column f_x f_y f_z, and of b + W f_mean (bias and calibration together):"]
    for i, (label, _) in enumerate(BIAS_LABELS):
        lines.append(f"  {label:>7}: " + " ".join(f"{v:6.3f}" for v in ratio[i])
                     + f"   b+Wf {obs['decoded'][i]:6.3f}")
    p = obs["principal"]
    lines.append(f"  principal combinations: {np.sum(p < 0.5)} of {em.N_CAL} below 0.5, "
                 f"{np.sum(p > 0.95)} above 0.95 (at the prior); smallest "
                 + " ".join(f"{v:.3f}" for v in p[:6]))
    lines.append(f"  calibration error at the end: max |error|/sigma {z.max():.2f}, "
                 f"{100 * np.mean(z < 2):.1f} % within 2 sigma")
    return lines


def summary(r: AidedRun, outages=()) -> str:
    """Peaks per local-level channel: over the run, while GNSS is valid after the first
    minute, inside the outages (with the peak |error|/σ there), and the free-inertial
    peak when it ran."""
    lines = [f"aided run: {r.t[-1]:g} s; aided {r.us_per_step:.1f} µs/step"
             + (f", free-inertial {r.free_us_per_step:.1f} µs/step (ratio "
                f"{r.us_per_step / r.free_us_per_step:.2f})" if r.free_us_per_step else ""),
             f"measurements accepted/refused: {r.counts}"] \
        + ([f"STOPPED EARLY: {r.stopped}"] if r.stopped else [])
    out = np.zeros(len(r.t), bool)
    for a, b in outages:
        out |= (r.t >= a) & (r.t < b)
    settled = (r.t >= 60.0) & ~out
    for name, unit, _ in CHANNELS:
        e, s = r.ned(name)
        f = r.ned(name, free=True)[0] if r.free is not None else None
        for j, ax in enumerate(_AXES):
            cells = [f"{name}_{ax} [{unit}]: peak {np.abs(e[:, j]).max():.3e}",
                     f"outside outages (t>=60 s) "
                     + (f"{np.abs(e[settled, j]).max():.3e}" if settled.any() else "none")]
            if out.any() and settled.any():
                inside = np.mean(np.abs(e[out, j]) <= 3 * s[out, j])
                cells.append(f"outage {np.abs(e[out, j]).max():.3e} "
                             f"(max |e|/σ {np.max(np.abs(e[out, j]) / s[out, j]):.2f}, "
                             f"{100 * inside:.1f} % inside 3σ)")
                after = (r.t >= outages[-1][1] + 300.0) & (r.t < outages[-1][1] + 600.0)
                if after.any():
                    cells.append(f"5-10 min after it {np.abs(e[after, j]).max():.3e}")
            cells.append(f"end {e[-1, j]:+.3e} (σ {s[-1, j]:.3e})")
            if f is not None:
                cells.append(f"free-inertial peak {np.nanmax(np.abs(f[:, j])):.3e}")
            lines.append(", ".join(cells))
    ratio = np.abs(r.error[:, em.N_NAV:]) / np.sqrt(np.maximum(
        np.einsum("tii->ti", r.P[:, em.N_NAV:, em.N_NAV:]), 1e-300))
    lines.append("decoded-sample biases at the end, true / estimated / 1-σ:")
    for (label, unit), t, e, s in zip(BIAS_LABELS, r.bias, r.estimate, r.estimate_sigma):
        lines.append(f"  {label:>7} [{unit}]: {t:+.3e} / {e:+.3e} / {s:.2e}")
    lines.append(f"max |bias error|/σ at the end: {ratio[-1, :12].max():.2f}")
    if r.calibration is not None:
        lines += _calibration_lines(r)
    return "\n".join(lines)
