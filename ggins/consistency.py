"""Is the aided navigator's filter consistent? Aided runs against the truth, and a
Monte-Carlo of them on dask.distributed (``ggins.montecarlo.run_tasks``).

One run (``run``) simulates the scenario's truth and aiding, navigates in closed loop
(``ggins.aided``) and keeps, every ``record_every`` steps, the true error in the
filter's coordinates beside the filter's covariance. Optionally the free-inertial
navigator runs beside it on the same readings from the same start.

Consistency (Bar-Shalom, Li & Kirubarajan 2001, §5.4). For a block of n states the
normalised estimation error squared NEES = eᵀ P⁻¹ e is χ²(n) when the filter is
right; averaged over N independent runs, N·NEES̄ is χ²(N n), so NEES̄ lies inside
[χ²_{0.025}(N n), χ²_{0.975}(N n)] / N at 95 % of the times. Each run of the
Monte-Carlo draws its start error and its instrument biases from the filter's own
prior and has its own reading and aiding noise (seed), so the prior is the truth.

    python -m ggins.consistency SCENARIO --runs N [--duration S] [--plot DIR]
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from . import error_model as em
from .aided import AidedNavigator, initial_covariance, ned_axes
from .aiding import AidingSensors
from .navigator import ORDER, Navigator
from .rotation import quat_multiply

#: NEES blocks: name -> slice of the filter state.
BLOCKS = {"position": em.DR, "velocity": em.DV, "attitude": em.PHI}
#: Local-level channels of the plots and tables: (name, unit, filter slice).
CHANNELS = (("r", "m", em.DR), ("v", "m/s", em.DV), ("att", "rad", em.PHI))
_AXES = "ned"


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
    outputs (None when not run); error (m, 28): the true filter state (navigated minus
    true; for the decoded-sample biases, the part not yet taken out of the readings)
    minus the filter's estimate of it; P (m, 28, 28);
    bias (28 − 15,): the true decoded-sample biases and baro bias at the end;
    estimate (13,), estimate_sigma (13,): the filter's at the end; gnss (m,) bool:
    GNSS epochs inside the last record interval (False in an outage);
    counts: {measurement: [accepted, refused]}; us_per_step: aided cost per step.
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

    def nees(self, block):
        """NEES (m,) of a block of the filter state (a BLOCKS name or a slice)."""
        s = BLOCKS.get(block, block)
        e, P = self.error[:, s], self.P[:, s, s]
        return np.einsum("ti,ti->t", e, np.linalg.solve(P, e[..., None])[..., 0])

    def ned(self, channel, free=False):
        """(error (m, 3), 1-σ (m, 3)) of a CHANNELS name on local-level N, E, D axes at
        the true position; ``free``: the free-inertial error (σ None)."""
        s = dict((c[0], c[2]) for c in CHANNELS)[channel]
        C = np.array([ned_axes(la, lo) for la, lo in self.truth[:, 16:18]])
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


def run(scenario, *, duration=None, seed=None, record_every=None, free=False, log=None):
    """An aided run of ``scenario`` (a ggins.scenario.Scenario with an [aiding] section).

    seed None: the scenario as written ([initial_errors], its biases and seeds).
    seed s: a Monte-Carlo draw: start error and reading biases from the filter's
    prior (added to the scenario's biases), reading noise seed and aiding seed
    derived from s. Returns an AidedRun.
    """
    import time

    from .truth import TruthStream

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
        P0 = initial_covariance(probe, aiding)
        e0 = rng.multivariate_normal(np.zeros(em.N_NAV), P0[:em.N_NAV, :em.N_NAV])
        extra = rng.normal(0.0, aiding.filter.bias_sigma, 18)
        errors = dataclasses.replace(grad.errors, bias=tuple(np.add(grad.errors.bias, extra)),
                                     seed=grad.errors.seed + 7919 * int(seed))
        grad = dataclasses.replace(grad, errors=errors)
        scenario = dataclasses.replace(scenario, gradiometer=grad,
                                       aiding=dataclasses.replace(aiding, seed=aiding.seed
                                                                  + 104729 * int(seed)))
        aiding = scenario.aiding
    truth = scenario.truth(h)
    stream = TruthStream(truth, 0.0, h)
    start = _start(s0, e0)
    nav = Navigator(grad.L, scenario.omega_e, *start)
    aided = AidedNavigator(nav, aiding, grad.errors.noise_psd, grad.errors.resolution, log=log)
    sensors = AidingSensors(aiding, h)
    m = n // every + 1
    out = dict(truth=np.empty((m, 19)), outputs=np.empty((m, 19)), error=np.empty((m, em.N_FILTER)),
               P=np.empty((m, em.N_FILTER, em.N_FILTER)), gnss=np.zeros(m, bool))
    true_bias = aided._D @ np.asarray(grad.errors.bias)
    baro_bias = lambda k: (sensors.bias("baro", k // sensors._every["baro"])[0]  # noqa: E731
                           if aiding.baro and aiding.baro.bias_sigma else 0.0)

    def record(i, k, state):
        out["truth"][i], out["outputs"][i] = state, aided.outputs()
        x = np.zeros(em.N_FILTER)                  # the true filter state
        x[:em.N_NAV] = navigation_error(nav.get_state().report, state)
        x[em.N_NAV:em.N] = true_bias - aided.bias
        x[em.BH] = baro_bias(k)
        out["error"][i] = x - aided.e              # what the filter has not found
        out["P"][i] = aided.P

    record(0, 0, stream.at(0)[1])
    seen_gnss = False
    t0 = time.perf_counter()
    for k in range(n):
        readings, state = stream.at(k)
        sample = sensors.at(k, state)
        seen_gnss |= sample.gnss_valid
        aided.step(readings.tolist(), h, sample)
        if (k + 1) % every == 0:
            i = (k + 1) // every
            record(i, k + 1, stream.at(k + 1)[1])
            out["gnss"][i], seen_gnss = seen_gnss, False
    cost = (time.perf_counter() - t0) / max(n, 1) * 1e6
    est, sig = aided.instrument_errors()
    free_out, free_cost = None, None
    if free:
        fnav = Navigator(grad.L, scenario.omega_e, *start)
        free_out = np.empty((m, 19))
        free_out[0] = fnav.outputs()
        t0 = time.perf_counter()
        for k in range(n):
            fnav.step(stream.at(k)[0].tolist(), h)
            if (k + 1) % every == 0:
                free_out[(k + 1) // every] = fnav.outputs()
        free_cost = (time.perf_counter() - t0) / max(n, 1) * 1e6
    return AidedRun(np.arange(m) * every * h, out["truth"], out["outputs"], free_out,
                    out["error"], out["P"], np.r_[true_bias, baro_bias(n)], est, sig,
                    out["gnss"], {k: list(v) for k, v in aided.counts.items()}, cost, free_cost)
