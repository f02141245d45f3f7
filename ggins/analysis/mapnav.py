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
from ggins.physics.trajectory import Trajectory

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
    """The heights [m] at the midpoints of ``n`` equal parts of the distribution of the
    truth's height over the flight (65 samples): where the map's error is seen (its σ
    depends on the height between the map's levels)."""
    t = np.linspace(0.0, scenario.duration, 65)
    h = np.sort(scenario.truth(scenario.step).sample(t)[1][:, 18])
    return tuple(float(v) for v in np.quantile(h, (np.arange(n) + 0.5) / n).round(1))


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
    sigma_s, rho_w = seen.of(g.components)
    sigma_s *= spec.white_E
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
    fixes: list | None = None
    reused: int = 0
    runs_dir: str = ""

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
            "own_maps": self.own_maps, "runs_reused": self.reused, "runs_dir": self.runs_dir,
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
            "acquisition": None if self.fixes is None else {
                "summary": _fixes_summary(self.fixes), "runs": self.fixes},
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
        if self.fixes is not None:
            lines.append(_fixes_line(self.fixes))
        ff = self.false_fixes()
        lines.append(f"false fixes (horizontal error beyond {FALSE_FIX_SIGMA:g}σ): {int(ff.sum())} "
                     f"of {self.runs}" + (f", seeds {list(map(int, self.seeds[ff]))}" if ff.any() else ""))
        lines.append(f"largest horizontal error of any run: "
                     f"{np.linalg.norm(self.err, axis=-1).max():.3f} m")
        lines.append(f"measurements accepted/refused: {self.counts}")
        if self.runs_dir:
            lines.append(f"runs kept in {self.runs_dir}: {self.reused} reused, "
                         f"{len(self.fixes or self.seeds) - self.reused} run now")
        return "\n".join(lines)


def _fixes_summary(fixes) -> dict:
    """Counts of an acquisition's outcomes: fixes, refusals (honest: "fits nowhere",
    "two fits"), wrong locks (a fix whose error left is beyond FALSE_FIX_SIGMA of its
    own σ: a false fix), and what a match costs."""
    ok = [f for f in fixes if f["ok"]]
    wrong = [f for f in ok if f["mahalanobis"] > FALSE_FIX_SIGMA]
    return {"runs": len(fixes), "fixes": len(ok), "refused": len(fixes) - len(ok),
            "refusals": sorted({f["why"].split(":")[0] for f in fixes if not f["ok"]}),
            "wrong_locks": len(wrong), "wrong_lock_seeds": [f["seed"] for f in wrong],
            "max_left_m": max((f["left_m"] for f in ok), default=None),
            "rms_sigma_m": (math.sqrt(np.mean([f["sigma_m"] ** 2 for f in ok])) if ok else None),
            "max_mahalanobis": max((f["mahalanobis"] for f in ok), default=None),
            "evaluations_per_match": fixes[0]["evaluations"] if fixes else 0,
            "cpu_s_per_run_mean": float(np.mean([f["cpu_s"] for f in fixes])) if fixes else 0.0}


def _fixes_line(fixes) -> str:
    s = _fixes_summary(fixes)
    line = (f"acquisition: {s['fixes']} fixes of {s['runs']}, {s['refused']} refused "
            f"{s['refusals'] or ''}, {s['wrong_locks']} wrong locks (error left beyond "
            f"{FALSE_FIX_SIGMA:g}σ of the fix)")
    if s["fixes"]:
        line += (f"; error left ≤ {s['max_left_m']:.2f} m, fix σ RMS {s['rms_sigma_m']:.2f} m, "
                 f"largest error/σ {s['max_mahalanobis']:.2f}")
    return line + (f"; {s['evaluations_per_match']} map evaluations and "
                   f"{s['cpu_s_per_run_mean']:.1f} CPU s per match (profile flight included)")


def _marks(t):
    """Indices of about ten evenly spread epochs, the last included."""
    m = len(t)
    return sorted({0, *np.linspace(0, m - 1, 11).round().astype(int).tolist()})


#: The format of a saved run (``resumable``); bump it when a run's result changes
#: (3: the map measurement's H takes the signal slope, ``GradientMap.signal_slope``;
#: 4: runs kept as .npz).
RUN_FORMAT = 4
#: The arrays a kept run of each task must have, and their shapes' ranks.
_KEPT_ARRAYS = {"_task": {"t": 1, "err": 2, "P": 3, "nees": 2},
                "_acquired_task": {},
                "_sweep_task": {"aided": 1}}


def run_path(runs_dir, fn, args) -> Path:
    """Where the result of task ``fn(*args)`` is kept: a name that hashes the format,
    the task and everything it is given (the scenario with its map file's name, which
    hashes the field and the map spec; duration, record interval, seed, …)."""
    digest = hashlib.sha256(repr((RUN_FORMAT, fn.__name__, args)).encode()).hexdigest()[:16]
    seed = next((a for a in args if isinstance(a, int)), 0)
    return Path(runs_dir) / f"{fn.__name__.strip('_')}_{seed}_{digest}.npz"


def _json_default(v):
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(f"not JSON: {type(v).__name__}")


def _saving(fn, path, *args):
    """A task that keeps its result in ``path`` as soon as it is done (tmp + rename):
    its arrays as they are, everything else (counts, a fix, None) as JSON in ``meta``,
    all in one .npz, which loads without running code (``_kept``)."""
    out = fn(*args)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {k: v for k, v in out.items() if isinstance(v, np.ndarray)}
    meta = {k: v for k, v in out.items() if not isinstance(v, np.ndarray)}
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        np.savez(f, meta=np.array(json.dumps(meta, default=_json_default)), **arrays)
    os.replace(tmp, path)
    return out


def _kept(path, fn):
    """The kept result at ``path`` of a task ``fn``, or None when there is none; a file
    that is not such a result is reported (naming it and why) and recomputed."""
    if not Path(path).is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            out = {k: z[k] for k in z.files if k != "meta"}
            out.update(json.loads(str(z["meta"])))
        want = dict(_KEPT_ARRAYS[fn.__name__])
        if fn.__name__ == "_acquired_task" and "t" in out:
            want = _KEPT_ARRAYS["_task"]
        for k, rank in want.items():
            if k not in out or np.ndim(out[k]) != rank:
                raise ValueError(f"no {k!r} of rank {rank}")
        if "t" in want and not (len(out["t"]) == len(out["err"]) == len(out["P"]) == len(out["nees"])):
            raise ValueError("t, err, P and nees of different lengths")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        import sys
        print(f"ggins mapnav: kept run {path} is not a run of {fn.__name__.strip('_')} "
              f"({exc}): computing it again", file=sys.stderr)
        return None
    return out


def resumable(fn, arglists, runs_dir, **kwargs):
    """(results, reused): ``montecarlo.run_tasks(fn, arglists, **kwargs)``, but each
    finished task's result is kept in ``runs_dir`` at once (``run_path``, ``_saving``),
    and the tasks found there already are loaded instead of run (``_kept``): a stopped
    Monte-Carlo, run again, computes only the missing runs. ``kwargs['total']``, the
    progress total, is scaled to the tasks run."""
    from ggins.analysis.montecarlo import run_tasks

    paths = [run_path(runs_dir, fn, tuple(a)) for a in arglists]
    results = [_kept(p, fn) for p in paths]
    missing = [i for i, r in enumerate(results) if r is None]
    if missing:
        if kwargs.get("total"):
            kwargs["total"] = kwargs["total"] * len(missing) / len(arglists)
        out = run_tasks(_saving, [(fn, paths[i], *arglists[i]) for i in missing], **kwargs)
        for i, o in zip(missing, out):
            results[i] = o
    return results, len(arglists) - len(missing)


def monte_carlo(scenario, runs, spec: MapSpec, folder, duration=None, record_every=None,
                scheduler=None, n_workers=2, progress=True, with_crlb=True,
                states=True, own_maps=True, acquire=None, profile=60.0,
                runs_dir=None) -> MapnavResult:
    """N aided runs of ``scenario`` over its map (made into ``folder``) on dask, seeds
    1 … N, and the CRLB along its truth (``states``: see ``with_map``).

    ``own_maps``: run s flies its own draw of the map's error (``spec`` with seed s), so
    the ANEES averages over the map error the filter models as it does over the
    instrument's noise and the start. With one map (False) every run meets the same
    error along the same track: the runs share a bias, and their ANEES band, which
    assumes independent runs, does not hold. The CRLB flies ``spec``'s own map.

    ``acquire`` [m]: every run starts that far off horizontally and first matches a
    ``profile`` [s] long profile (``acquire_one``); on a fix its EKF starts at the
    profile's end from the fix with the fix's σ (``after_fix``), and the statistics are
    those of the runs with a fix, from then on; a refused match is counted, not run on.
    The CRLB then starts with the RMS of the fixes' σ.

    ``runs_dir`` (default ``folder``/runs): each finished run is kept there at once, and
    a rerun loads the runs it finds instead of running them (``resumable``;
    ``MapnavResult.reused`` says how many)."""
    if runs < 2:
        raise ValueError(f"runs must be at least 2, got {runs}")
    sc = with_map(scenario, map_for(scenario, spec, folder), spec, states)
    seeds = np.arange(1, runs + 1)
    every = record_every or max(1, int(round(scenario.record_interval / scenario.step)))
    seconds = float(duration or scenario.duration)
    if acquire is not None and not 0 < profile < seconds:
        raise ValueError(f"the profile ({profile:g} s) must be shorter than the run ({seconds:g} s)")

    def of(seed):
        if not own_maps:
            return sc
        own = dataclasses.replace(spec, seed=int(seed))
        return with_map(scenario, map_for(scenario, own, folder), own, states)
    keep = Path(folder) / "runs" if runs_dir is None else Path(runs_dir)
    if acquire is None:
        tasks = [(of(s), duration, int(s), every) for s in seeds]
        out, reused = resumable(_task, tasks, keep, scheduler=scheduler, n_workers=n_workers,
                                progress=progress, desc="mapnav", topic=PROGRESS_TOPIC,
                                total=runs * seconds)
        fixes, t0 = None, 0.0
    else:
        tasks = [(of(s), spec, seconds, int(s), every, float(acquire), float(profile)) for s in seeds]
        out, reused = resumable(_acquired_task, tasks, keep, scheduler=scheduler,
                                n_workers=n_workers, progress=progress, desc="mapnav",
                                topic=PROGRESS_TOPIC, total=runs * (seconds - profile))
        fixes, t0 = [o["fix"] for o in out], float(profile)
        out = [o for o in out if "t" in o]
        if len(out) < 2:
            raise ValueError(f"acquisition: {len(out)} of {runs} runs found a fix; the "
                             "statistics need 2 ("
                             + "; ".join(sorted({f['why'] for f in fixes if not f['ok']})) + ")")
    bound = None
    if with_crlb:
        csc = sc
        if fixes is not None:
            sigma = math.sqrt(np.mean([f["sigma_m"] ** 2 for f in fixes if f["ok"]]))
            csc = after_fix(sc, spec, {"sigma_m": sigma, "left_ne_m": [0.0, 0.0]}, 0, t0)
        bound = crlb(csc, seconds - t0, every)[1]
    stack = lambda key: np.array([o[key] for o in out])  # noqa: E731
    ran = np.array([int(s) for s, o in zip(seeds, out)]) if fixes is None else \
        np.array([f["seed"] for f in fixes if f["ok"]])
    return MapnavResult(scenario.name, out[0]["t"], stack("err"), stack("P"), stack("nees"),
                        ran, bound, cons._add_counts(o["counts"] for o in out), spec,
                        float(np.mean([o["us_per_step"] for o in out])),
                        map_error_model(sc, spec) if states else None, own_maps, fixes,
                        reused, str(keep))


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
          map_errors=SWEEP_MAP_E, scheduler=None, n_workers=2, progress=True,
          runs_dir=None) -> dict:
    """DRMS at the end of ``duration`` for each sensor noise × map error, beside baro +
    star tracker alone and free-inertial (from the same starts), over ``runs`` seeds;
    run s over its own draw of the map's error (seed s), with the derived map-error
    states (``with_map``); resumable as ``monte_carlo`` (``runs_dir``)."""
    seconds = float(duration or scenario.duration)
    configs, tasks = [], []                       # (noise, map error or None); the runs
    for noise in noises:
        errors = dataclasses.replace(scenario.gradiometer.errors,
                                     noise_psd=reading_psd(noise, scenario.gradiometer.L))
        sc = dataclasses.replace(scenario, gradiometer=dataclasses.replace(
            scenario.gradiometer, errors=errors))
        for m in map_errors:
            configs.append((noise, m))
            for s in range(1, runs + 1):
                mspec = dataclasses.replace(spec, white_E=m, seed=s)
                tasks.append((with_map(sc, map_for(sc, mspec, folder), mspec), duration, s, False))
        configs.append((noise, None))
        bare = dataclasses.replace(sc, aiding=dataclasses.replace(sc.aiding, gradient_map=None))
        tasks += [(bare, duration, s, True) for s in range(1, runs + 1)]
    out, reused = resumable(_sweep_task, tasks, Path(folder) / "runs" if runs_dir is None else runs_dir,
                            scheduler=scheduler, n_workers=n_workers, progress=progress,
                            desc="mapnav sweep", topic=PROGRESS_TOPIC,
                            total=sum(seconds * (2 if t[3] else 1) for t in tasks))
    drms = lambda es: float(np.sqrt(np.mean(np.sum(np.array(es)**2, -1))))  # noqa: E731
    rows = {}
    for i, (noise, m) in enumerate(configs):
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
            "runs_reused": reused, "rows": list(rows.values())}


def sweep_table(doc) -> str:
    maps = doc["map_errors_E"]
    head = " ".join(f"{f'map {m:g} E':>11}" for m in maps)
    lines = [f"DRMS [m] at {doc['duration_s']:g} s, {doc['scenario']}, {doc['runs']} runs per cell",
             f"{'noise [E/√Hz]':>14} {head} {'baro+ST':>11} {'free-inertial':>14}"]
    for r in doc["rows"]:
        cells = " ".join(f"{r[f'map_{m:g}E_drms_m']:11.3f}" for m in maps)
        lines.append(f"{r['sensor_noise_E_per_rtHz']:14g} {cells} "
                     f"{r['baro_star_tracker_drms_m']:11.3f} {r['free_inertial_drms_m']:14.3f}")
    lines.append(f"runs reused from an earlier, stopped sweep: {doc.get('runs_reused', 0)}")
    return "\n".join(lines)


# ------------------------------------------------------------------------ acquisition
def _profile(sc, seed, error, seconds):
    """The acquisition's profile of one run: ``seconds`` of free-inertial flight (the
    run's own reading noise) from a start ``error`` [m] off horizontally, in a
    direction drawn from ``seed``. Returns (lat, lon, h (n,), T_e (n, 3, 3), the true
    offset (N, E) [m] at the profile's first point, σ_S [s⁻²] of one decoded sample)."""
    from ggins.nav.navigator import Navigator
    from ggins.physics.earth import ecef_to_geodetic
    from ggins.physics.rotation import skew
    from ggins.physics.truth import TruthStream

    h, grad = sc.step, sc.gradiometer
    grad = dataclasses.replace(grad, errors=dataclasses.replace(
        grad.errors, seed=grad.errors.seed + 7919 * int(seed) + 1))
    sc = dataclasses.replace(sc, gradiometer=grad)
    every = int(round(sc.aiding.gradient_map.interval / h))
    stream = TruthStream(sc.truth(h), 0.0, h)
    s0 = stream.at(0)[1]
    C0 = C_en(s0[16], s0[17])
    probe = Navigator(grad.L, sc.omega_e, s0[0:3], s0[3:6], s0[6:9], s0[9:12], s0[12:16])
    D = em.decoding_matrix(probe)
    sigma_S = math.sqrt(np.mean(np.diag(em.noise_intensity(probe, grad.errors.noise_psd)[3:9, 3:9])) / h)
    angle = np.random.default_rng([int(seed), 0x61637121]).uniform(0.0, 2 * math.pi)
    d_ne = error * np.array([math.cos(angle), math.sin(angle)])
    nav = Navigator(grad.L, sc.omega_e, s0[0:3] + C0[:, :2] @ d_ne, s0[3:6], s0[6:9],
                    s0[9:12], s0[12:16])
    pos, T_e = [], []
    for k in range(int(round(seconds / h))):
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
    Cp = C_en(lat[0], lon[0])[:, :2]
    return lat, lon, hh, np.array(T_e), Cp.T @ (C0[:, :2] @ d_ne), sigma_S


def profile_sigma(sc, spec, sigma_S):
    """σ [s⁻²] per component of the profile match's J: one decoded sample's σ_S and the
    map's error as it is seen, at its zero-frequency power (``map_error_model``: σ² S,
    S = (1 + a)/(1 − a), a = e^(−interval/τ)), since the profile's samples share it;
    the white node σ without the model."""
    model = map_error_model(sc, spec)
    if model is None or model.tau_s == 0:
        return math.hypot(sigma_S, spec.white_E * EOTVOS)
    a = math.exp(-sc.aiding.gradient_map.interval / model.tau_s)
    return math.sqrt(sigma_S**2 + (model.sigma_E * EOTVOS) ** 2 * (1 + a) / (1 - a))


def acquire_one(sc, spec, gmap, seed, error=1000.0, seconds=60.0, radius=1500.0, step=100.0):
    """One run's batch profile match (``ggins.nav.acquisition``) from a horizontal start
    error of ``error`` [m] (``_profile``), over ±``radius`` at ``step``. Returns a
    dict: the start error and the fix's (N, E) [m], the error left, the fix's σ
    (major axis) and Mahalanobis distance of the error left under its covariance,
    ok/why, cost, evaluations and seconds."""
    from ggins.nav.acquisition import profile_match

    import time
    cpu = time.process_time()
    lat, lon, hh, T_e, true, sigma_S = _profile(sc, seed, error, seconds)
    fix = profile_match(gmap, lat, lon, hh, T_e, profile_sigma(sc, spec, sigma_S),
                        sc.aiding.gradient_map.components, radius=radius, step=step)
    left = true - fix.offset                      # navigated minus true, after the fix
    return {"seed": int(seed), "start_error_ne_m": [float(v) for v in true],
            "fix_ne_m": [float(v) for v in fix.offset], "left_ne_m": [float(v) for v in left],
            "left_m": float(np.linalg.norm(left)), "sigma_m": fix.sigma(),
            "mahalanobis": float(math.sqrt(left @ np.linalg.solve(fix.covariance, left))),
            "ok": fix.ok, "why": fix.why, "cost": fix.cost, "expected": fix.expected,
            "runner_up": fix.runner_up, "evaluations": fix.evaluations,
            "seconds": fix.seconds, "cpu_s": time.process_time() - cpu}


def acquire(scenario, seeds, folder, spec=MapSpec(), error=1000.0, seconds=60.0,
            radius=1500.0, step=100.0):
    """``acquire_one`` for each seed over ``spec``'s map: the fixes alone, no EKF."""
    from ggins.physics.gradient_map import load

    sc = with_map(scenario, map_for(scenario, spec, folder), spec)
    gmap = load(sc.aiding.gradient_map.path)
    return [acquire_one(sc, spec, gmap, seed, error, seconds, radius, step) for seed in seeds]


@dataclass(frozen=True)
class Later(Trajectory):
    """A trajectory flown from ``t0`` [s] on: the EKF's after the acquisition's profile
    (its attributes are the inner trajectory's)."""
    inner: Trajectory
    t0: float

    @property
    def ellipsoid(self):
        return self.inner.ellipsoid

    def path(self, t):
        return self.inner.path(t + self.t0)

    def __getattr__(self, name):
        if name in ("inner", "t0") or name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.inner, name)


def after_fix(sc, spec, fix, seed, seconds):
    """The scenario of run ``seed``'s EKF after a fix: flown from the profile's end
    (``Later``), its filter's σ_r the fix's σ (major axis, every axis), its start error
    the fix's error left horizontally and drawn from the filter's prior otherwise
    (down, velocity, gravity, attitude, rate: the scenario's σ; the profile's own drift
    is not carried), and its own noise seeds."""
    from ggins.master.scenario import InitialErrors
    from ggins.nav.aided import initial_covariance
    from ggins.nav.navigator import Navigator

    a = sc.aiding
    sc = dataclasses.replace(sc, trajectory=Later(sc.trajectory, float(seconds)),
                             duration=sc.duration - seconds,
                             aiding=dataclasses.replace(a, filter=dataclasses.replace(
                                 a.filter, sigma_r=fix["sigma_m"]), seed=a.seed + 104729 * int(seed)))
    grad = sc.gradiometer
    sc = dataclasses.replace(sc, gradiometer=dataclasses.replace(grad, errors=dataclasses.replace(
        grad.errors, seed=grad.errors.seed + 7919 * int(seed))))
    s0 = sc.truth(sc.step).sample(np.array([0.0]))[1][0]
    probe = Navigator(grad.L, sc.omega_e, s0[0:3], s0[3:6], s0[6:9], s0[9:12], s0[12:16])
    P0 = initial_covariance(probe, sc.aiding)[:em.N_NAV, :em.N_NAV]
    e = np.random.default_rng([int(seed), 0x61696465]).multivariate_normal(np.zeros(em.N_NAV), P0)
    C = C_en(s0[16], s0[17])
    dr = C[:, :2] @ np.asarray(fix["left_ne_m"]) + C[:, 2] * (C[:, 2] @ e[em.DR])
    ie = InitialErrors(tuple(dr), tuple(e[em.DV]), tuple(e[em.DG]), tuple(e[em.DW]),
                       tuple(em.dcm(s0[12:16]).T @ e[em.PHI]))
    return dataclasses.replace(sc, initial_errors=ie)


def _acquired_task(scenario, spec, duration, seed, record_every, error, seconds):
    """One Monte-Carlo run from a large start error: the profile match, then (on a fix)
    the EKF from it (``after_fix``). A refused match ends the run there."""
    from ggins.physics.gradient_map import load

    fix = acquire_one(scenario, spec, load(scenario.aiding.gradient_map.path), seed, error, seconds)
    if not fix["ok"]:
        return dict(fix=fix)
    sc = after_fix(scenario, spec, fix, seed, seconds)
    r = cons.run(sc, duration=duration - seconds, record_every=record_every,
                 log=lambda msg: None, progress=cons._report_progress)
    e, P = horizontal(r)
    return dict(fix=fix, t=r.t + seconds, err=e, P=P,
                nees=np.stack([r.nees(b) for b in cons.BLOCKS], -1),
                counts=r.counts, us_per_step=r.us_per_step)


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
