"""GNSS-free navigation on the gradiometer's own tensor, judged the way MagNav judges
magnetic map matching: a Monte-Carlo of aided runs against the Cramér–Rao bound.

- **The map** (``MapSpec``, ``map_for``): made from the scenario's own ``[earth]`` (the
  truth's bodies, ``gradient_map.AnomalyField.of``), sampled on a square around the
  trajectory's centre, with white map error drawn from a fixed random seed; written once into a
  folder under a name that hashes everything it depends on (deterministic, cached).
- **The runs** (``monte_carlo``): ``ggins.analysis.consistency.run`` with seeds 1 … N
  (start error from the filter's prior, own reading and aiding noise), on
  dask.distributed (``ggins.analysis.montecarlo.run_tasks``). Each keeps the horizontal
  error and covariance on local-level N, E axes at the true position.
- **The CRLB** (``crlb``): the filter's covariance along the *true* trajectory, every
  matrix (F, B, each H and R) linearised at the true state and driven by the noise-free
  decoded samples, with every measurement the filter would take accepted; MagNav's
  posterior-CRLB recipe. No estimate is fed back, so no feedback noise enters it.
- **The statistics** (``MapnavResult``): DRMS(t) = √(mean over runs of δn² + δe²);
  DRMS/CRLB with CRLB_DRMS = √(P_nn + P_ee); the horizontal (2-state) ANEES against its
  χ² 95 % band, and the 3-state blocks of ``consistency``; the false-fix rate: runs whose
  horizontal error leaves 5σ (Mahalanobis distance above 5 at any epoch), which is also
  how a lock onto a wrong map location shows (a confident filter far from the truth).

    ggins mapnav SCENARIO --runs N [--duration S] [--json FILE|-] [--plot DIR] [--workers N]
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ggins.analysis import consistency as cons
from ggins.nav import error_model as em
from ggins.nav import kalman
from ggins.physics.earth import C_en

EOTVOS = 1e-9
#: The horizontal error leaving this many σ (Mahalanobis, 2 states) is a false fix.
FALSE_FIX_SIGMA = 5.0
#: Dask event topic of the runs' progress (seconds simulated).
PROGRESS_TOPIC = cons.PROGRESS_TOPIC


# ----------------------------------------------------------------------------- the map
@dataclass(frozen=True)
class MapSpec:
    """The map ``ggins mapnav`` makes from a scenario: a square ``extent`` [m] wide with
    nodes ``spacing`` [m] apart, centred on the trajectory's (lat0, lon0), at ``heights``
    [m]; white map error ``white_E`` [E] per node and component, and a correlated part
    ``correlated_E`` [E] of correlation length ``length`` [m], drawn from ``seed``; the
    filter then carries map-error states (``with_map``).
    500 m nodes keep the interpolation error of the rough region at 0.014 E max,
    0.0009 E RMS (docs/mapnav.md), below a 0.1 E map's own error."""
    extent: float = 40000.0
    spacing: float = 500.0
    heights: tuple[float, ...] = (950.0, 1100.0)
    white_E: float = 0.1
    seed: int = 0
    correlated_E: float = 0.0
    length: float = 5000.0

    def __post_init__(self):
        object.__setattr__(self, "heights", tuple(float(h) for h in self.heights))
        if not (self.extent > 0 and 0 < self.spacing <= self.extent / 3 and self.white_E >= 0
                and self.correlated_E >= 0 and self.length > 0
                and self.heights and all(map(math.isfinite, self.heights))):
            raise ValueError(f"MapSpec: need extent > 0, 0 < spacing <= extent/3 [m], "
                             f"white_E >= 0 [E] and finite heights, got {self}")


def centre_of(scenario):
    """(lat0, lon0) [deg] of the scenario's trajectory: where its map is centred."""
    tr = scenario.trajectory
    for lat, lon in (("lat0_deg", "lon0_deg"), ("lat_deg", "lon_deg")):
        if hasattr(tr, lat) and hasattr(tr, lon):
            return float(getattr(tr, lat)), float(getattr(tr, lon))
    raise ValueError(f"scenario {scenario.name}: a {type(tr).__name__} trajectory has no "
                     "centre (lat0_deg, lon0_deg) to put a map on")


_CLEAN_MAPS = {}                          # the field sampled without error, per process


def map_for(scenario, spec: MapSpec, folder) -> Path:
    """The map file of ``scenario``'s field under ``spec`` in ``folder``: made once, then
    found again by its name (a hash of the field, the spec and the centre). The field
    is sampled once per process; each error draw (``spec.seed``) is added to it."""
    from ggins.physics import gradient_map as gm

    field = gm.AnomalyField.of(scenario.field)
    lat0, lon0 = centre_of(scenario)
    key = json.dumps({"field": field.provenance(), "spec": dataclasses.asdict(spec),
                      "centre": [lat0, lon0], "version": gm.FILE_VERSION}, sort_keys=True)
    digest = hashlib.sha256(key.encode()).hexdigest()[:12]
    folder = Path(folder)
    path = folder / f"{scenario.name}_{digest}.nc"
    if path.is_file():
        return path
    folder.mkdir(parents=True, exist_ok=True)
    lat, lon = gm.grid(lat0, lon0, spec.extent, spec.spacing)
    clean_key = json.dumps([field.provenance(), lat0, lon0, spec.extent, spec.spacing,
                            spec.heights], sort_keys=True)
    if clean_key not in _CLEAN_MAPS:
        _CLEAN_MAPS[clean_key] = gm.sample(field, lat, lon, spec.heights)
    clean = _CLEAN_MAPS[clean_key]
    error = gm.MapError(white=spec.white_E * EOTVOS, correlated=spec.correlated_E * EOTVOS,
                        length=spec.length)
    drawn = error.draw(clean.values.shape[:-1], clean.spacing,
                       np.random.default_rng([spec.seed, 0x6D6170]))
    m = dataclasses.replace(clean, values=clean.values + drawn, error=error)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    m.to_netcdf(tmp)
    os.replace(tmp, path)                 # another process making the same map: same bytes
    return path


def flight_heights(scenario, n=4):
    """The midpoints of ``n`` equal parts of the heights the trajectory flies between
    (its h0 to h0 + climb when it has them) [m]: where the map's error is seen (its σ
    depends on the height between the map's levels)."""
    tr = scenario.trajectory
    h0 = float(getattr(tr, "h0", getattr(tr, "h", 0.0)))
    climb = abs(float(getattr(tr, "climb", 0.0)))
    return tuple(h0 + climb * (i + 0.5) / n for i in range(n))


@functools.lru_cache(maxsize=32)
def _seen(spacing, heights, flight, step, lat_deg):
    from ggins.physics.gradient_map import seen_white_error
    return seen_white_error(spacing, heights, flight, step, lat_deg=lat_deg, tracks=8)


@dataclass(frozen=True)
class MapErrorModel:
    """The map's error as the filter sees it, one first-order Gauss–Markov state per
    matched component: sigma_E [E], tau_s [s]; misfit: the largest difference of the
    fitted autocorrelation a^k from the seen one over the lags (how first-order it is
    not); seen_sigma_E, rho: the seen white part's σ [E] and its autocorrelation at the
    update lags 0, 1, …, averaged over the matched components."""
    sigma_E: float
    tau_s: float
    misfit: float
    seen_sigma_E: float
    rho: tuple


def map_error_model(scenario, spec: MapSpec) -> MapErrorModel | None:
    """The map-error states of ``scenario`` flown over a map made under ``spec``, derived,
    not tuned (docs/mapnav.md, "The map error the filter sees"):

    - the white node error σ_w = ``spec.white_E``, through the map's own interpolation,
      sampled every speed × interval metres along track at the flight's heights
      (``gradient_map.seen_white_error``, by the interpolation's cardinal weights): its
      σ_s and the sum of its autocorrelation over the lags, S_w = 1 + 2 Σ ρ_k;
    - the correlated part σ_c = ``spec.correlated_E`` over ``spec.length`` ℓ, an
      exponential along track: a_c = e^(−step/ℓ), S_c = (1 + a_c)/(1 − a_c) (the spline
      passes it nearly unchanged for ℓ ≫ spacing);
    - one first-order Gauss–Markov process with the same variance σ² = σ_s² + σ_c² and
      the same zero-frequency power, S = (σ_s² S_w + σ_c² S_c)/σ² = (1 + a)/(1 − a):
      τ = interval / ln(1/a). What a filter averaging many updates meets is that power.

    None without map error or for a trajectory without a speed."""
    speed = getattr(scenario.trajectory, "speed", None)
    g = scenario.aiding.gradient_map if scenario.aiding else None
    if not speed or g is None or not (spec.white_E > 0 or spec.correlated_E > 0):
        return None
    step = float(speed) * g.interval
    lat0, _ = centre_of(scenario)
    seen = _seen(float(spec.spacing), tuple(spec.heights), flight_heights(scenario), step, lat0)
    sigma_s, a_w, _ = seen.first_order(g.components)
    sigma_s *= spec.white_E
    pick = [("nn", "ne", "nd", "ee", "ed", "dd").index(c) for c in g.components]
    rho_w = seen.rho[:, pick].mean(1)
    S_w = 1.0 + 2.0 * float(rho_w[1:].sum())
    a_c = math.exp(-step / spec.length)
    S_c = (1.0 + a_c) / (1.0 - a_c)
    var = sigma_s**2 + spec.correlated_E**2
    S = (sigma_s**2 * S_w + spec.correlated_E**2 * S_c) / var
    a = max(0.0, (S - 1.0) / (S + 1.0))
    rho = (sigma_s**2 * rho_w + spec.correlated_E**2 * a_c ** np.arange(len(rho_w))) / var
    misfit = float(np.max(np.abs(rho - a ** np.arange(len(rho)))))
    tau = g.interval / math.log(1.0 / a) if a > 0 else 0.0
    return MapErrorModel(math.sqrt(var), tau, misfit, sigma_s, tuple(float(r) for r in rho_w))


def with_map(scenario, path, spec: MapSpec | None = None, states=True):
    """The scenario with its ``[aiding.gradient_map]`` reading ``path``; with a ``spec``
    that has map error and ``states``, its filter carries the map-error states of
    ``map_error_model`` (and R then none of the map's error); ``states`` False: the
    map's white node error in R as if independent per update, its correlated part not
    modelled (the former model, for comparison; also what a trajectory without a
    speed, or a seen error without correlation, gets)."""
    a = scenario.aiding
    if a is None or a.gradient_map is None:
        raise ValueError(f"scenario {scenario.name}: no [aiding.gradient_map] section")
    g = dataclasses.replace(a.gradient_map, path=str(path), map_error_sigma=0.0, map_error_tau=0.0)
    sc = dataclasses.replace(scenario, aiding=dataclasses.replace(a, gradient_map=g))
    model = map_error_model(sc, spec) if (spec is not None and states) else None
    if model is not None and model.tau_s > 0:
        g = dataclasses.replace(g, map_error_sigma=model.sigma_E, map_error_tau=model.tau_s)
        sc = dataclasses.replace(sc, aiding=dataclasses.replace(a, gradient_map=g))
    return sc


# ------------------------------------------------------------------------------ the runs
def horizontal(r: cons.AidedRun):
    """(error (m, 2), covariance (m, 2, 2)) of a run's position on local-level N, E at
    the true position."""
    C = C_en(r.truth[:, 16], r.truth[:, 17])[:, :, :2]
    e = np.einsum("tji,tj->ti", C, r.error[:, em.DR])
    P = np.einsum("tji,tjk,tkl->til", C, r.P[:, em.DR, em.DR], C)
    return e, P


def _task(scenario, duration, seed, record_every):
    """One Monte-Carlo run (a dask task): its horizontal error, covariance and NEES."""
    r = cons.run(scenario, duration=duration, seed=seed, record_every=record_every,
                 log=lambda msg: None, progress=cons._report_progress)
    e, P = horizontal(r)
    return dict(t=r.t, err=e, P=P, nees=np.stack([r.nees(b) for b in cons.BLOCKS], -1),
                counts=r.counts, us_per_step=r.us_per_step)


def _nees2(e, P):
    return np.einsum("...i,...i->...", e, np.linalg.solve(P, e[..., None])[..., 0])


@dataclass
class MapnavResult:
    """N runs of a map scenario and its CRLB. t (m,) [s]; err (N, m, 2) horizontal
    error N, E [m]; P (N, m, 2, 2) the filter's horizontal covariance; nees (N, m, 3)
    per ``consistency.BLOCKS``; crlb (m, 2, 2) or None; counts over the runs."""
    scenario: str
    t: np.ndarray
    err: np.ndarray
    P: np.ndarray
    nees: np.ndarray
    seeds: np.ndarray
    crlb: np.ndarray | None
    counts: dict
    map_spec: MapSpec
    us_per_step: float
    map_model: MapErrorModel | None = None
    own_maps: bool = False

    @property
    def runs(self):
        return len(self.seeds)

    def drms(self):
        """(m,) √(mean over runs of δn² + δe²) [m]."""
        return np.sqrt(np.mean(np.sum(self.err**2, -1), 0))

    def sigma_drms(self):
        """(m,) √(mean over runs of P_nn + P_ee): the filter's own DRMS [m]."""
        return np.sqrt(np.mean(np.einsum("rtii->rt", self.P), 0))

    def crlb_drms(self):
        """(m,) √(P_nn + P_ee) of the CRLB [m] (None without one)."""
        return None if self.crlb is None else np.sqrt(np.einsum("tii->t", self.crlb))

    def nees_h(self):
        """(N, m) the horizontal 2-state NEES of each run."""
        return _nees2(self.err, self.P)

    def band(self, dof, confidence=0.95):
        n, a = self.runs, 0.5 * (1.0 - confidence)
        return kalman.chi2_quantile(a, n * dof) / n, kalman.chi2_quantile(1.0 - a, n * dof) / n

    def false_fixes(self):
        """(N,) bool: runs whose horizontal error leaves FALSE_FIX_SIGMA σ (Mahalanobis)."""
        return np.sqrt(np.max(self.nees_h()[:, 1:], 1)) > FALSE_FIX_SIGMA

    def _anees(self):
        """{name: (time-mean ANEES, fraction of epochs in band, band)} for the horizontal
        block and consistency's three."""
        out = {}
        for name, dof, series in [("horizontal", 2, self.nees_h())] + [
                (b, 3, self.nees[..., j]) for j, b in enumerate(cons.BLOCKS)]:
            lo, hi = self.band(dof)
            a = series.mean(0)[1:]
            out[name] = (float(a.mean()), float(np.mean((a > lo) & (a < hi))), (lo, hi), dof)
        return out

    def to_json(self) -> dict:
        d, s = self.drms(), self.sigma_drms()
        c = self.crlb_drms()
        marks = _marks(self.t)
        ff = self.false_fixes()
        return {
            "scenario": self.scenario, "runs": self.runs, "duration_s": float(self.t[-1]),
            "seeds": [int(x) for x in self.seeds],
            "map": dataclasses.asdict(self.map_spec),
            "map_error_states": None if self.map_model is None else dataclasses.asdict(self.map_model),
            "own_maps": self.own_maps,
            "us_per_step": self.us_per_step,
            "final": {"drms_m": float(d[-1]), "filter_sigma_drms_m": float(s[-1]),
                      "crlb_drms_m": None if c is None else float(c[-1]),
                      "drms_over_crlb": None if c is None else float(d[-1] / c[-1]),
                      "max_drms_m": float(d.max())},
            "anees": {name: {"states": dof, "time_mean": m, "fraction_of_epochs_in_band": f,
                             "band_95": [float(lo), float(hi)]}
                      for name, (m, f, (lo, hi), dof) in self._anees().items()},
            "false_fix": {"sigma": FALSE_FIX_SIGMA, "runs": int(ff.sum()),
                          "rate": float(ff.mean()),
                          "seeds": [int(x) for x in self.seeds[ff]],
                          "max_horizontal_error_m": float(np.linalg.norm(self.err, axis=-1).max())},
            "series": {"t_s": [float(self.t[i]) for i in marks],
                       "drms_m": [float(d[i]) for i in marks],
                       "filter_sigma_drms_m": [float(s[i]) for i in marks],
                       "crlb_drms_m": None if c is None else [float(c[i]) for i in marks]},
            "measurements": {n: {"accepted": int(a), "refused": int(r)}
                             for n, (a, r) in self.counts.items()},
        }

    def table(self) -> str:
        d, s, c = self.drms(), self.sigma_drms(), self.crlb_drms()
        lines = [f"Map navigation: {self.scenario}, N = {self.runs} runs of {self.t[-1]:g} s "
                 f"(map {self.map_spec.spacing:g} m nodes, {self.map_spec.white_E:g} E white error"
                 + (f", {self.map_spec.correlated_E:g} E correlated over {self.map_spec.length:g} m"
                    if self.map_spec.correlated_E else "") + ")",
                 ("map error: " + (f"states σ = {self.map_model.sigma_E:.4g} E, τ = "
                                   f"{self.map_model.tau_s:.3g} s (seen white σ "
                                   f"{self.map_model.seen_sigma_E:.4g} E, first-order misfit "
                                   f"{self.map_model.misfit:.2f})" if self.map_model else
                                   "the white node error in R, no states")
                  + ("; each run its own map draw" if self.own_maps else "; one map for all runs")),
                 f"{'t [s]':>8} {'DRMS [m]':>10} {'filter σ [m]':>13} {'CRLB [m]':>10} {'DRMS/CRLB':>10}"]
        for i in _marks(self.t):
            lines.append(f"{self.t[i]:8g} {d[i]:10.3f} {s[i]:13.3f} "
                         + (f"{c[i]:10.3f} {d[i] / c[i]:10.3f}" if c is not None else f"{'-':>10} {'-':>10}"))
        lines.append("ANEES (time mean over t > 0; fraction of epochs inside the 95 % band):")
        for name, (m, f, (lo, hi), dof) in self._anees().items():
            lines.append(f"  {name:>10} ({dof} states): {m:.3f}, band [{lo:.3f}, {hi:.3f}], "
                         f"{100 * f:.1f} % of epochs in band")
        ff = self.false_fixes()
        lines.append(f"false fixes (horizontal error beyond {FALSE_FIX_SIGMA:g}σ): {int(ff.sum())} "
                     f"of {self.runs}" + (f", seeds {list(map(int, self.seeds[ff]))}" if ff.any() else ""))
        lines.append(f"largest horizontal error of any run: "
                     f"{np.linalg.norm(self.err, axis=-1).max():.3f} m")
        lines.append(f"measurements accepted/refused: {self.counts}")
        return "\n".join(lines)


def _marks(t):
    """Indices of about ten evenly spread epochs, the last included."""
    m = len(t)
    return sorted({0, *np.linspace(0, m - 1, 11).round().astype(int).tolist()})


def monte_carlo(scenario, runs, spec: MapSpec, folder, duration=None, record_every=None,
                scheduler=None, n_workers=2, progress=True, with_crlb=True,
                states=True, own_maps=True) -> MapnavResult:
    """N aided runs of ``scenario`` over its map (made into ``folder``) on dask, seeds
    1 … N, and the CRLB along its truth (``states``: see ``with_map``).

    ``own_maps``: run s flies its own draw of the map's error (``spec`` with seed s), so
    the ANEES averages over the map error the filter models as it does over the
    instrument's noise and the start. With one map (False) every run meets the same
    error along the same track: the runs share a bias, and their ANEES band, which
    assumes independent runs, does not hold. The CRLB flies ``spec``'s own map."""
    from ggins.analysis.montecarlo import run_tasks

    if runs < 2:
        raise ValueError(f"runs must be at least 2, got {runs}")
    sc = with_map(scenario, map_for(scenario, spec, folder), spec, states)
    seeds = np.arange(1, runs + 1)
    every = record_every or max(1, int(round(scenario.record_interval / scenario.step)))
    seconds = float(duration or scenario.duration)

    def of(seed):
        if not own_maps:
            return sc
        own = dataclasses.replace(spec, seed=int(seed))
        return with_map(scenario, map_for(scenario, own, folder), own, states)
    out = run_tasks(_task, [(of(s), duration, int(s), every) for s in seeds], scheduler=scheduler,
                    n_workers=n_workers, progress=progress, desc="mapnav",
                    topic=PROGRESS_TOPIC, total=runs * seconds)
    bound = crlb(sc, duration, every)[1] if with_crlb else None
    stack = lambda key: np.array([o[key] for o in out])  # noqa: E731
    return MapnavResult(scenario.name, out[0]["t"], stack("err"), stack("P"), stack("nees"),
                        seeds, bound, cons._add_counts(o["counts"] for o in out), spec,
                        float(np.mean([o["us_per_step"] for o in out])),
                        map_error_model(sc, spec) if states else None, own_maps)


# ------------------------------------------------------------------------------ the CRLB
def crlb(scenario, duration=None, record_every=None):
    """(t (m,), P_h (m, 2, 2)): the filter's horizontal covariance along the true
    trajectory, on local-level N, E axes, every ``record_every`` steps.

    The aided filter's own recipe (``ggins.nav.aided``: F held over the filter interval
    and discretised by ``error_model.discretise``, the baro bias a Gauss–Markov state,
    baro, star-tracker and map updates at their epochs, the map only on the map and
    after the navigator's start-up), but every Jacobian at the true state, driven by the
    noise-free decoded samples, and no update refused."""
    from ggins.nav.aided import AidedNavigator, filter_layout
    from ggins.nav.measurements import BaroAltitude, GradientMapMatch, StarTracker
    from ggins.nav.navigator import ORDER, Navigator
    from ggins.physics.gradient_map import load
    from ggins.physics.instrument import InstrumentErrors

    h = scenario.step
    n = int(round((duration or scenario.duration) / h))
    every = record_every or max(1, int(round(scenario.record_interval / h)))
    aiding, grad = scenario.aiding, scenario.gradiometer
    ideal = dataclasses.replace(scenario, gradiometer=dataclasses.replace(grad, errors=InstrumentErrors()))
    from ggins.physics.truth import TruthStream
    stream = TruthStream(ideal.truth(h), 0.0, h)
    s0 = stream.at(0)[1]
    nav = Navigator(grad.L, scenario.omega_e, s0[0:3], s0[3:6], s0[6:9], s0[9:12], s0[12:16])
    layout = filter_layout(aiding)
    # The filter's own pieces: its P0, reading PSD and the transitions of its own blocks.
    probe = AidedNavigator(nav, aiding, grad.errors.noise_psd, grad.errors.resolution,
                           spec=grad.errors.spec)
    P = probe.P.copy()
    Qu = em.noise_intensity(nav, probe._reading_psd(h))
    D = em.decoding_matrix(nav)
    dyn = np.ix_(layout.dynamic_index, layout.dynamic_index)
    f_every = max(1, int(round(aiding.filter.interval / h)))
    meas = []                                      # (model, steps between epochs, z(state, u))
    if aiding.baro:
        meas.append((BaroAltitude(aiding.baro.sigma, layout), int(round(aiding.baro.interval / h)),
                     lambda s, u: (s[18],)))
    if aiding.star_tracker:
        meas.append((StarTracker(aiding.star_tracker.sigma, layout),
                     int(round(aiding.star_tracker.interval / h)), lambda s, u: s[12:16]))
    if aiding.gradient_map:
        gmm = GradientMapMatch(load(aiding.gradient_map.path), Qu[3:9, 3:9] / h,
                               aiding.gradient_map.components, layout)
        meas.append((gmm, int(round(aiding.gradient_map.interval / h)), lambda s, u: u[3:9]))
    base = math.gcd(f_every, every, *(ev for _, ev, _ in meas))
    out = np.empty((n // every + 1, 2, 2))
    k_P = k_lin = 0
    F = B = None
    for k in range(0, n + 1, base):
        readings, state = stream.at(k)
        x = cons._report(state[None, :])[0]            # the true navigator coordinates
        u = D @ readings                               # the noise-free decoded sample
        due = [(m, z) for m, ev, z in meas if k % ev == 0 and k >= ORDER
               and (not isinstance(m, GradientMapMatch) or m.outside(x) is None)]
        if F is not None and k > k_P and (due or k - k_lin >= f_every or k % every == 0):
            Phi_d, Q_d = em.discretise(F, B, Qu, (k - k_P) * h)
            Phi, Qd = np.zeros((layout.n,) * 2), np.zeros((layout.n,) * 2)
            Phi[dyn], Qd[dyn] = Phi_d, Q_d
            for block, a, q in probe._own_transitions((k - k_P) * h):
                Phi[block, block], Qd[block, block] = a, q
            P = Phi @ P @ Phi.T + Qd
            P, k_P = 0.5 * (P + P.T), k
        if k % every == 0:             # before this epoch's updates, as the runs record
            C = C_en(state[16], state[17])[:, :2]
            out[k // every] = C.T @ P[em.DR, em.DR] @ C
        for m, z in due:
            _, H = m.residual(x, z(state, u))
            P = kalman.update(np.zeros(layout.n), P, np.zeros(len(H)), H, m.covariance(x),
                              gate=math.inf).P
        if F is None or k - k_lin >= f_every:
            F, B = em.system(nav, x, u, calibration="CAL" in layout)
            k_lin = k
    return np.arange(len(out)) * every * h, out


# ------------------------------------------------------------------------------ the plot
def plot(res: MapnavResult, path, title):
    """Horizontal error of every run, the DRMS, the filter's σ (as a DRMS) and the CRLB
    against time, on a log scale. Returns the path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = res.t / 60.0
    fig, ax = plt.subplots(figsize=(9, 5))
    for e in np.linalg.norm(res.err, axis=-1):
        ax.semilogy(t[1:], e[1:], color="0.75", lw=0.4)
    ax.semilogy([], [], color="0.75", lw=0.4, label=f"|horizontal error|, {res.runs} runs")
    ax.semilogy(t[1:], res.drms()[1:], color="C0", lw=1.5, label="DRMS over the runs")
    ax.semilogy(t[1:], res.sigma_drms()[1:], color="k", ls="--", lw=1.0, label="filter 1σ (DRMS)")
    if res.crlb is not None:
        ax.semilogy(t[1:], res.crlb_drms()[1:], color="C3", ls=":", lw=1.5, label="CRLB (DRMS)")
    ax.set_xlabel("t [min]")
    ax.set_ylabel("horizontal position [m]")
    ax.set_xlim(0.0, t[-1])
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


# ----------------------------------------------------------------------------- the sweep
#: Lee, Kwon & Yu (2015)'s table: sensor noise [E/√Hz] × map error [E].
SWEEP_NOISE_E = (0.01, 0.1, 1.0, 3.0)
SWEEP_MAP_E = (0.1, 1.0)


def reading_psd(gradient_psd_E, L):
    """The reading PSD [m/s²/√Hz] whose pair difference over L [m] has the gradient PSD
    ``gradient_psd_E`` [E/√Hz]: √2·psd/L (the paper's 1e-12 at 0.1 m: 0.014 E/√Hz)."""
    return gradient_psd_E * EOTVOS * L / math.sqrt(2.0)


def _sweep_task(scenario, duration, seed, free):
    r = cons.run(scenario, duration=duration, seed=seed, free=free, log=lambda msg: None,
                 progress=cons._report_progress)
    e = horizontal(r)[0][-1]
    f = r.ned("r", free=True)[0][-1, :2] if free else None
    return dict(aided=e, free=f)


def sweep(scenario, runs, folder, duration=None, spec=MapSpec(), noises=SWEEP_NOISE_E,
          map_errors=SWEEP_MAP_E, scheduler=None, n_workers=2, progress=True) -> dict:
    """DRMS at the end of ``duration`` for each sensor noise × map error, beside baro +
    star tracker alone and free-inertial (from the same starts), over ``runs`` seeds."""
    from ggins.analysis.montecarlo import run_tasks

    seconds = float(duration or scenario.duration)
    configs = []                                  # (noise, map error or None, scenario)
    for noise in noises:
        errors = dataclasses.replace(scenario.gradiometer.errors,
                                     noise_psd=reading_psd(noise, scenario.gradiometer.L))
        sc = dataclasses.replace(scenario, gradiometer=dataclasses.replace(
            scenario.gradiometer, errors=errors))
        for m in map_errors:
            mspec = dataclasses.replace(spec, white_E=m)
            configs.append((noise, m, with_map(sc, map_for(sc, mspec, folder), mspec)))
        configs.append((noise, None, dataclasses.replace(
            sc, aiding=dataclasses.replace(sc.aiding, gradient_map=None))))
    tasks = [(sc, duration, s, m is None) for _, m, sc in configs for s in range(1, runs + 1)]
    out = run_tasks(_sweep_task, tasks, scheduler=scheduler, n_workers=n_workers,
                    progress=progress, desc="mapnav sweep", topic=PROGRESS_TOPIC,
                    total=sum(seconds * (2 if t[3] else 1) for t in tasks))
    drms = lambda es: float(np.sqrt(np.mean(np.sum(np.array(es)**2, -1))))  # noqa: E731
    rows = {}
    for i, (noise, m, _) in enumerate(configs):
        chunk = out[i * runs:(i + 1) * runs]
        row = rows.setdefault(noise, {"sensor_noise_E_per_rtHz": noise,
                                      "reading_psd": reading_psd(noise, scenario.gradiometer.L)})
        if m is None:
            row["baro_star_tracker_drms_m"] = drms([o["aided"] for o in chunk])
            row["free_inertial_drms_m"] = drms([o["free"] for o in chunk])
        else:
            row[f"map_{m:g}E_drms_m"] = drms([o["aided"] for o in chunk])
    return {"scenario": scenario.name, "runs": runs, "duration_s": seconds,
            "map": dataclasses.asdict(spec), "map_errors_E": list(map_errors),
            "rows": list(rows.values())}


def sweep_table(doc) -> str:
    maps = doc["map_errors_E"]
    head = " ".join(f"{f'map {m:g} E':>11}" for m in maps)
    lines = [f"DRMS [m] at {doc['duration_s']:g} s, {doc['scenario']}, {doc['runs']} runs per cell",
             f"{'noise [E/√Hz]':>14} {head} {'baro+ST':>11} {'free-inertial':>14}"]
    for r in doc["rows"]:
        cells = " ".join(f"{r[f'map_{m:g}E_drms_m']:11.3f}" for m in maps)
        lines.append(f"{r['sensor_noise_E_per_rtHz']:14g} {cells} "
                     f"{r['baro_star_tracker_drms_m']:11.3f} {r['free_inertial_drms_m']:14.3f}")
    return "\n".join(lines)


# ------------------------------------------------------------------------ acquisition
def acquire(scenario, seeds, folder, spec=MapSpec(), error=1000.0, seconds=60.0,
            radius=1500.0, step=100.0):
    """The batch profile match (``ggins.nav.acquisition``) from a horizontal start error
    of ``error`` [m] in a direction drawn from each seed: ``seconds`` of free-inertial
    flight from the wrong start, one measured gradient per ``[aiding.gradient_map]``
    interval, matched over ±``radius`` at ``step``. Returns one dict per seed: the start
    error and the fix's (N, E) [m], the error left, ok/why, evaluations and seconds."""
    from ggins.nav.acquisition import profile_match
    from ggins.nav.navigator import Navigator
    from ggins.physics.earth import ecef_to_geodetic
    from ggins.physics.gradient_map import load
    from ggins.physics.rotation import skew
    from ggins.physics.truth import TruthStream

    sc = with_map(scenario, map_for(scenario, spec, folder), spec)
    gmap = load(sc.aiding.gradient_map.path)
    h, grad = sc.step, sc.gradiometer
    every = int(round(sc.aiding.gradient_map.interval / h))
    n = int(round(seconds / h))
    stream = TruthStream(sc.truth(h), 0.0, h)
    s0 = stream.at(0)[1]
    C0 = C_en(s0[16], s0[17])
    probe = Navigator(grad.L, sc.omega_e, s0[0:3], s0[3:6], s0[6:9], s0[9:12], s0[12:16])
    D = em.decoding_matrix(probe)
    sigma_S = math.sqrt(np.mean(np.diag(em.noise_intensity(probe, grad.errors.noise_psd)[3:9, 3:9])) / h)
    sigma = math.hypot(sigma_S, gmap.error.white)
    out = []
    for seed in seeds:
        angle = np.random.default_rng([int(seed), 0x61637121]).uniform(0.0, 2 * math.pi)
        d_ne = error * np.array([math.cos(angle), math.sin(angle)])
        nav = Navigator(grad.L, sc.omega_e, s0[0:3] + C0[:, :2] @ d_ne, s0[3:6], s0[6:9],
                        s0[9:12], s0[12:16])
        pos, T_e = [], []
        for k in range(n):
            readings = stream.at(k)[0]
            if k % every == 0 and k >= every:
                x = nav.get_state().report
                W = skew(np.asarray(x[0:3]))
                S = np.asarray(D @ readings)[3:9]
                Sm = np.array([[S[0], S[3], S[4]], [S[3], S[1], S[5]], [S[4], S[5], S[2]]])
                C = em.dcm(x[3:7])
                pos.append(x[7:10])
                T_e.append(C @ (Sm + W @ W) @ C.T)      # eq. 7: T = A + Ω² + Ω̇, sym part
            nav.step(readings.tolist(), h)
        lat, lon, hh = ecef_to_geodetic(np.array(pos))
        fix = profile_match(gmap, lat, lon, hh, np.array(T_e), sigma,
                            sc.aiding.gradient_map.components, radius=radius, step=step)
        # the offset is on the N, E axes at the profile's first point: compare there
        Cp = C_en(lat[0], lon[0])[:, :2]
        true = Cp.T @ (C0[:, :2] @ d_ne)
        out.append({"seed": int(seed), "start_error_ne_m": [float(v) for v in true],
                    "fix_ne_m": [float(v) for v in fix.offset],
                    "left_m": float(np.linalg.norm(fix.offset - true)), "ok": fix.ok,
                    "why": fix.why, "cost": fix.cost, "expected": fix.expected,
                    "runner_up": fix.runner_up, "evaluations": fix.evaluations,
                    "seconds": fix.seconds})
    return out


def acquire_table(rows, name, error, seconds) -> str:
    ok = [r for r in rows if r["ok"]]
    lines = [f"Acquisition on {name}: a {error:g} m horizontal start error, a {seconds:g} s "
             f"profile, {len(rows)} runs",
             f"{'seed':>5} {'start N, E [m]':>20} {'fix N, E [m]':>20} {'left [m]':>9} "
             f"{'J/χ²mean':>9} {'cost [s]':>9}  verdict"]
    for r in rows:
        lines.append(f"{r['seed']:5d} {r['start_error_ne_m'][0]:9.1f} {r['start_error_ne_m'][1]:9.1f}"
                     f"  {r['fix_ne_m'][0]:9.1f} {r['fix_ne_m'][1]:9.1f} {r['left_m']:9.2f} "
                     f"{r['cost'] / r['expected']:9.3f} {r['seconds']:9.2f}  {r['why']}")
    lines.append(f"fixes: {len(ok)} of {len(rows)}; largest error left by a fix: "
                 + (f"{max(r['left_m'] for r in ok):.2f} m" if ok else "none")
                 + f"; {rows[0]['evaluations'] if rows else 0} map evaluations per match")
    return "\n".join(lines)
