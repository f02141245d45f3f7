"""The aided gyro-free navigator: the paper's free-inertial navigator (Tsai 1998) in
closed loop with an error-state Kalman filter on baro, GNSS and star-tracker aiding.

It only orchestrates:

- ``ggins.nav.navigator.Navigator`` integrates the paper's equations from the readings;
- ``ggins.nav.error_model`` linearises it (F, B) and discretises (Φ, Q_d);
- ``ggins.nav.measurements`` gives each aiding's residual y = h(x) − z, H and R;
- ``ggins.nav.kalman`` predicts, updates (Joseph form) and gates (χ², GATE_PROBABILITY).

Filter state (``ggins.nav.error_model``, laid out by ``filter_layout``): δr, δv, δg, φ,
δω, the decoded-sample biases (f_O, S, ω̇) and the baro bias, navigated minus true, then
the optional blocks the configuration asks for. The covariance is propagated with
F held over ``FilterSettings.interval`` (0.1 s by default: the baro's rate, and short
against the fastest change of F, the 7 s attitude wobble of the flight, and against
the 570 s e-folding of the vertical channel), and to any step where a measurement
arrives; at the end of each interval it is that of the reported state, between
interval ends it lags the reported state by less than one interval. After the updates of a step the estimate is fed back (closed loop):

- navigation errors through ``Navigator.correct(−T ê)``, which keeps the multistep
  history consistent;
- decoded-sample biases by taking D⁺ b̂ out of every later reading (D: the decoding),
  so the navigator itself is untouched;
- with ``[aiding.filter] calibration``, the scale-factor and misalignment combinations
  Ŵ (``error_model`` CAL: δu = W f_O) likewise, by taking D⁺ Ŵ f̂_O out of every later
  reading, f̂_O the decoded specific force of that reading;
- the baro bias stays in the filter (a Gauss–Markov state is not reset).

Measurements before the navigator's multistep has started (its first ORDER − 1
samples, 0.05 s at 100 Hz) are not used: the start-up cannot take a correction.
With no valid aiding nothing is ever fed back and the readings go in unchanged, so
the navigator's outputs are GGNavigator's bit for bit.
"""
from __future__ import annotations

import logging
import math
from typing import NamedTuple

import numpy as np

from ggins.nav import error_model as em
from ggins.nav import kalman
from ggins.nav.aiding import NO_AIDING, Aiding, AidingSample
from ggins.nav.linalg import product
from ggins.nav.measurements import (BaroAltitude, GnssPosition, GnssVelocity, GradientMapMatch,
                                    StarTracker)
from ggins.nav.navigator import ORDER, Navigator, NavigatorState

_LOG = logging.getLogger(__name__)
_Q = slice(3, 7)                      # the quaternion among the navigator's coordinates
_FEEDBACK = slice(0, em.N)            # states reset into the navigator after each update


def _local_level(lat, lon):
    """C_en (3, 3) of ``ggins.physics.earth.C_en`` (columns north, east, down on E axes),
    from math's sin and cos, the C library's that the native filter calls."""
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    return np.array([[-sl * co, -so, -cl * co], [-sl * so, co, -cl * so], [cl, 0.0, -sl]])


class AidedState(NamedTuple):
    """The whole internal state of an AidedNavigator: plain numbers only. nav: the
    NavigatorState; P (n², row-major), e (n,): covariance and estimate (n: the layout's
    size); bias (12,): decoded-sample bias taken out of the readings; F (d², row-major),
    B (d·12): the held linearisation of the d dynamic states (``FilterLayout.dynamic_index``) (None before the first step); k_lin, k_P: its
    step and that of P; every: steps per filter interval (None before the first
    step); counts: accepted, refused per measurement, in ``measurements`` order;
    calibration (36,): vec(Ŵ) taken out of the readings, () without the CAL block."""
    nav: tuple
    P: tuple
    e: tuple
    bias: tuple
    F: tuple | None
    B: tuple | None
    k_lin: int
    k_P: int
    every: int | None
    counts: tuple
    calibration: tuple = ()


def filter_layout(aiding: Aiding) -> em.FilterLayout:
    """The filter state's layout for an Aiding section: the 27 error states and the baro
    bias, then the optional blocks its configuration switches on: CAL (dynamic), and
    MAP, one map-error Gauss–Markov state per matched component
    (``[aiding.gradient_map] map_error_*``)."""
    layout = em.DEFAULT_LAYOUT
    if aiding.filter.calibration:
        layout = layout.with_block("CAL", em.N_CAL, dynamic=True)
    g = aiding.gradient_map
    if g is not None and g.map_error_sigma > 0:
        layout = layout.with_block("MAP", len(g.components))
    return layout


def calibration_sigmas(aiding: Aiding, spec=None) -> tuple[float, float]:
    """(σ_k [-], σ_m [rad]): the calibration prior, [aiding.filter]'s
    scale_factor_sigma and misalignment_sigma, else the instrument spec's (an
    ``InstrumentSpec``, or None: 0). ValueError when calibration is on and both are 0."""
    f = aiding.filter
    pick = lambda own, key: own if own is not None else float(getattr(spec, key, 0.0))  # noqa: E731
    sk, sm = pick(f.scale_factor_sigma, "scale_factor"), pick(f.misalignment_sigma, "misalignment")
    if f.calibration and not (sk > 0 or sm > 0):
        raise ValueError("aiding.filter: calibration = true needs a prior: "
                         "scale_factor_sigma or misalignment_sigma, or the instrument's "
                         "[gradiometer.spec] scale_factor or misalignment")
    return sk, sm


def initial_covariance(nav: Navigator, aiding: Aiding, layout=None, spec=None) -> np.ndarray:
    """P0 (n, n) of the layout (None: ``filter_layout(aiding)``) from the FilterSettings:
    independent axes for the navigation errors, σ_b² D Dᵀ for the decoded-sample bias of
    independent reading biases of σ_b, the baro bias's steady-state σ², and for CAL the
    covariance of vec(D E) (``error_model.calibration_covariance``) of the priors of
    ``calibration_sigmas`` (``spec``: the instrument's InstrumentSpec)."""
    f = aiding.filter
    layout = filter_layout(aiding) if layout is None else layout
    P = np.zeros((layout.n, layout.n))
    for s, sigma in ((em.DR, f.sigma_r), (em.DV, f.sigma_v), (em.DG, f.sigma_g),
                     (em.PHI, f.sigma_att), (em.DW, f.sigma_w)):
        P[s, s] = np.eye(3) * sigma**2
    D = em.decoding_matrix(nav)
    P[em.N_NAV:em.N, em.N_NAV:em.N] = f.bias_sigma**2 * product(D, D.T)
    if aiding.baro is not None:
        P[em.BH, em.BH] = aiding.baro.bias_sigma**2
    if "CAL" in layout:
        cal = layout["CAL"]
        P[cal, cal] = em.calibration_covariance(nav, *calibration_sigmas(aiding, spec))
    if "MAP" in layout:                                # the map error's steady state
        s = layout["MAP"]
        P[s, s] = np.eye(s.stop - s.start) * (aiding.gradient_map.map_error_sigma * 1e-9)**2
    return P


class AidedNavigator:
    """A Navigator in closed loop with the error-state filter.

    nav: the Navigator, at its start (k = 0). aiding: the Aiding section (its sensors
    set which measurements are modelled; its ``filter`` the filter). noise_psd
    [m/s²/√Hz], resolution [m/s²]: the readings' white noise and quantisation, used
    when the FilterSettings leave them None. P0: initial covariance (default
    ``initial_covariance``). log: called with a message for every refused measurement
    (default: a warning on the ``ggins.nav.aided`` logger). spec: the instrument's
    InstrumentSpec, for the calibration prior the FilterSettings leave None.
    """

    def __init__(self, nav: Navigator, aiding: Aiding, noise_psd=0.0, resolution=0.0,
                 P0=None, log=None, spec=None):
        if nav.t != 0.0:
            raise ValueError("AidedNavigator: the navigator must be at its start")
        self.nav, self.aiding = nav, aiding
        f = aiding.filter
        psd = f.noise_psd if f.noise_psd is not None else noise_psd
        self._resolution = f.resolution if f.resolution is not None else resolution
        self._psd = float(psd)
        self._D = em.decoding_matrix(nav)
        self._Dplus = em.bias_to_readings(nav)
        self._log = log or (lambda msg: _LOG.warning(msg))
        self.layout = layout = filter_layout(aiding)
        self._dynamic = layout.dynamic_index
        self._calibrated = "CAL" in layout
        self.measurements = {}
        if aiding.baro:
            self.measurements["baro"] = BaroAltitude(aiding.baro.sigma, layout)
        if aiding.gnss:
            self.measurements["gnss_r"] = GnssPosition(aiding.gnss.sigma_r, layout)
            self.measurements["gnss_v"] = GnssVelocity(aiding.gnss.sigma_v, layout)
        if aiding.star_tracker:
            self.measurements["star_tracker"] = StarTracker(aiding.star_tracker.sigma, layout)
        self._map_h = None
        if aiding.gradient_map:            # Σ_S (per sample) is set at the first step's h
            from ggins.physics.gradient_map import load
            self.measurements["gradient_map"] = GradientMapMatch(
                load(aiding.gradient_map.path), np.zeros((6, 6)), aiding.gradient_map.components,
                layout)
        self._P0 = initial_covariance(nav, aiding, layout, spec) if P0 is None \
            else np.array(P0, float)
        if self._P0.shape != (layout.n, layout.n):
            raise ValueError(f"AidedNavigator: P0 must be {layout.n} × {layout.n}")
        self.reset()

    def reset(self):
        """Back to the start, exactly (the navigator too)."""
        self.nav.reset()
        self.P = self._P0.copy()
        self.e = self.layout.zeros()         # estimate of the filter state
        self.bias = np.zeros(em.N - em.N_NAV)  # decoded-sample bias taken out so far
        self._offset = None                  # −D⁺ bias (18,) added to the readings
        self.calibration = np.zeros(em.N_CAL if self._calibrated else 0)  # vec(Ŵ) taken out
        self._unscale = None                 # −D⁺ Ŵ D_f (18, 18): a ↦ the reading's correction
        self._F = self._B = None             # linearisation held since step _k_lin
        self._k_lin = self._k_P = 0          # steps of the linearisation and of P
        self._every = None                   # steps per filter interval
        self._cache = None                   # (Δ steps, Φ, Q_d) for the held F
        self.counts = {n: [0, 0] for n in self.measurements}  # accepted, refused
        self.innovations = []                # (k, name, NIS, accepted), when recording
        self.record = False

    # ----------------------------------------------------------------- state
    def get_state(self) -> "AidedState":
        """The whole internal state as plain numbers (continuing from it, after
        set_state, is bit-identical)."""
        flat = lambda a: None if a is None else tuple(a.ravel().tolist())  # noqa: E731
        return AidedState(self.nav.get_state(), flat(self.P), flat(self.e), flat(self.bias),
                          flat(self._F), flat(self._B), self._k_lin, self._k_P, self._every,
                          tuple(c for n in self.measurements for c in self.counts[n]),
                          flat(self.calibration))

    def set_state(self, state: "AidedState"):
        """Restore a get_state() (ValueError, changing nothing, for one of the wrong
        shape or with non-finite numbers)."""
        st = AidedState(*state)
        n, nb, d = self.layout.n, em.N - em.N_NAV, len(self._dynamic)
        shapes = ((st.P, n * n), (st.e, n), (st.bias, nb),
                  (st.calibration, len(self.calibration)))
        if any(v is None or len(v) != size for v, size in shapes) or \
                (st.F is None) != (st.B is None) or len(st.counts) != 2 * len(self.measurements):
            raise ValueError("AidedNavigator.set_state: a filter state of the wrong shape")
        if st.F is not None and (len(st.F) != d * d or len(st.B) != d * 12):
            raise ValueError("AidedNavigator.set_state: a linearisation of the wrong shape")
        if not np.all(np.isfinite([*st.P, *st.e, *st.bias, *st.calibration, *(st.F or ()),
                                   *(st.B or ())])):
            raise ValueError("AidedNavigator.set_state: a non-finite number")
        self.nav.set_state(NavigatorState(*st.nav).check())
        self.P, self.e = np.array(st.P).reshape(n, n), np.array(st.e)
        self.bias = np.array(st.bias)
        self._offset = tuple((-product(self._Dplus, self.bias)).tolist()) if self.bias.any() \
            else None
        self._set_calibration(np.array(st.calibration, float))
        self._F = None if st.F is None else np.array(st.F).reshape(d, d)
        self._B = None if st.B is None else np.array(st.B).reshape(d, 12)
        self._k_lin, self._k_P, self._every, self._cache = st.k_lin, st.k_P, st.every, None
        self.counts = {m: list(st.counts[2 * i:2 * i + 2]) for i, m in enumerate(self.measurements)}

    # ------------------------------------------------------------------ step
    def step(self, readings, h, aiding: AidingSample = NO_AIDING):
        """Use the aiding sample of the current time, then consume the 18 readings [m/s²]
        of the current time and advance by h [s] (Navigator.step's semantics).

        A refused or unusable measurement is logged and changes nothing. Raises
        ValueError, changing nothing, where Navigator.step would.
        """
        nav = self.nav
        # Every piece of state is replaced, never changed in place (counts excepted),
        # so holding the references is a snapshot to go back to if the step fails.
        kept = (nav.get_state(), self.P, self.e, self.bias, self._offset, self.calibration,
                self._unscale, self._F, self._B, self._k_lin, self._k_P, self._every,
                self._cache, {n: list(c) for n, c in self.counts.items()},
                len(self.innovations))
        try:
            k = kept[0].k
            if self._every is None:
                self._every = max(1, int(round(self.aiding.filter.interval / h)))
            due = self._F is not None and k - self._k_lin >= self._every
            found = self._measurements(aiding, k, h) if aiding is not NO_AIDING else []
            if due or found:
                self._propagate(k, h)
            if found:
                self._update(found, k, h)
            a = self._corrected(readings)
            if "gradient_map" in self.measurements:
                a = self._match_map(readings, a, k, h)
            if self._F is None or due:
                self._linearise(a, k)
            nav.step(a, h)
            if k + 1 - self._k_lin >= self._every:
                self._propagate(k + 1, h)      # P at the reported time at each interval's end
        except BaseException:
            nav.set_state(kept[0])
            (self.P, self.e, self.bias, self._offset, self.calibration, self._unscale,
             self._F, self._B, self._k_lin, self._k_P, self._every, self._cache,
             self.counts) = kept[1:-1]
            del self.innovations[kept[-1]:]
            raise

    def _measurements(self, s: AidingSample, k, h):
        """[(name, z)] of the valid, usable measurements of sample s at step k."""
        wanted = []
        if s.baro_valid:
            wanted.append(("baro", (s.baro_h,)))
        if s.gnss_valid:
            wanted += [("gnss_r", s.gnss_r), ("gnss_v", s.gnss_v)]
        if s.st_valid:
            wanted.append(("star_tracker", s.st_q))
        found = []
        for name, z in wanted:
            m = self.measurements.get(name)
            if m is None:
                continue                       # a sensor the filter does not model
            problem = m.check(z)
            if problem is None and self.nav.get_state().k < ORDER:
                continue                       # the start-up cannot take a correction
            if problem is not None:
                self._refuse(name, k, h, problem)
            else:
                found.append((name, z))
        return found

    def _match_map(self, readings, a, k, h):
        """Match this step's decoded S to the map every ``gradient_map.interval``, where
        the navigated position is on the map; the readings as corrected afterwards."""
        m = self.measurements["gradient_map"]
        if self._map_h != h:            # one sample's S: σ² = (psd² + Δ²·h/12)/h, as _propagate
            psd = self._reading_psd(h)
            m.S_covariance, self._map_h = em.noise_intensity(self.nav, psd)[3:9, 3:9] / h, h
        every = max(1, int(round(self.aiding.gradient_map.interval / h)))
        x = self.nav.get_state().report
        if k % every or k < ORDER or m.outside(x) is not None:
            return a
        self._propagate(k, h)
        self._update([("gradient_map", product(self._D, np.asarray(a, float))[3:9])], k, h)
        return self._corrected(readings)

    def _corrected(self, readings):
        """The readings with the fed-back biases (and calibration) taken out."""
        if self._unscale is not None:
            a = np.asarray(readings, float)
            return (a + np.asarray(self._offset or 0.0) + product(self._unscale, a)).tolist()
        return readings if self._offset is None else \
            [r + o for r, o in zip(readings, self._offset)]

    def _set_calibration(self, w):
        """Take vec(Ŵ) = w (36,) out of every later reading: a ↦ a − D⁺ Ŵ (D a)[0:3] (the
        decoded f_O of the raw reading: the bias's and Ŵ's own share are second order)."""
        self.calibration = w
        self._unscale = -product(self._Dplus, w.reshape(12, 3), self._D[0:3]) if w.any() else None

    def _refuse(self, name, k, h, why):
        self.counts[name][1] += 1
        self._log(f"aided navigator: t = {k * h!r} s: {name} measurement refused: {why}; "
                  "state unchanged")

    def _linearise(self, readings, k):
        x = self.nav.get_state().report
        u = product(self._D, np.asarray(readings, float))
        self._F, self._B = em.system(self.nav, x, u, calibration=self._calibrated)
        self._k_lin, self._cache = k, None

    def _reading_psd(self, h):
        """Root PSD of each reading's white error at step h: the noise and the
        quantisation, white with variance Δ²/12 per sample, i.e. PSD Δ²·h/12."""
        return math.sqrt(self._psd**2 + self._resolution**2 * h / 12.0)

    def _propagate(self, k, h):
        """P and the estimate from step _k_P to k with the held linearisation."""
        n = k - self._k_P
        if n <= 0:
            return
        if self._cache is None or self._cache[0] != n:
            Qu = em.noise_intensity(self.nav, self._reading_psd(h))
            # the decoded-sample biases and CAL are random constants (zero rows of F, B)
            Phi_d, Q_d = em.discretise(self._F, self._B, Qu, n * h, len(self._dynamic) - em.N_NAV)
            Phi, Qd = np.zeros((self.layout.n,) * 2), np.zeros((self.layout.n,) * 2)
            dyn = np.ix_(self._dynamic, self._dynamic)
            Phi[dyn], Qd[dyn] = Phi_d, Q_d
            for block, a, q in self._own_transitions(n * h):
                Phi[block, block], Qd[block, block] = a, q
            self._cache = (n, Phi, Qd)
        _, Phi, Qd = self._cache
        self.e, self.P = kalman.predict(self.e, self.P, Phi, Qd)
        self._k_P = k

    def _own_transitions(self, dt):
        """[(slice, Φ, Q_d)] over dt [s] of the blocks that evolve on their own (not
        through F): the baro bias, a Gauss–Markov process."""
        b = self.aiding.baro
        a, q = kalman.gauss_markov(b.bias_sigma, b.bias_tau, dt) if b else (1.0, 0.0)
        out = [(em.BH, a, q)]
        if "MAP" in self.layout:                       # the map error along track
            g, s = self.aiding.gradient_map, self.layout["MAP"]
            a, q = kalman.gauss_markov(g.map_error_sigma * 1e-9, g.map_error_tau, dt)
            eye = np.eye(s.stop - s.start)
            out.append((s, a * eye, q * eye))
        return out

    def _update(self, found, k, h):
        x = self.nav.get_state().report
        for name, z in found:
            y, H = self.measurements[name].residual(x, z)
            res = kalman.update(self.e, self.P, y, H, self.measurements[name].covariance(x))
            if self.record:
                self.innovations.append((k, name, res.nis, res.accepted))
            if not res.accepted:
                gate = kalman.GATE_THRESHOLDS[len(y)]
                self._refuse(name, k, h, f"NIS {res.nis:.4g} above the χ² gate {gate:.4g} "
                             f"(P = {kalman.GATE_PROBABILITY})")
                continue
            self.counts[name][0] += 1
            self.e, self.P = res.x, res.P
        self._feed_back()

    def _feed_back(self):
        """Reset the estimated navigation errors, decoded-sample biases and calibration
        into the navigator (closed loop); their estimate returns to zero."""
        e = self.e[_FEEDBACK]
        if self._calibrated and self.e[self.layout["CAL"]].any():
            cal = self.layout["CAL"]
            self._set_calibration(self.calibration + self.e[cal])
            self.e = self.e.copy()
            self.e[cal] = 0.0
        if not e.any():
            return
        T, _ = em.coordinates(self.nav.get_state().report[_Q])
        self.nav.correct((-product(T, e[:em.N_NAV])).tolist())
        db = e[em.N_NAV:em.N]
        if db.any():
            self.bias = self.bias + db
            self._offset = tuple((-product(self._Dplus, self.bias)).tolist())
        self.e = self.e.copy()
        self.e[_FEEDBACK] = 0.0

    # --------------------------------------------------------------- outputs
    def outputs(self):
        """The navigator's outputs (19 floats, OUTPUT_NAMES order): the best estimate."""
        return self.nav.outputs()

    def sigma(self, lat=None, lon=None):
        """1-σ of the navigation errors at the time of the covariance, {name: (3,)}:
        r_ned [m], v_ned [m/s], att_ned [rad] (local level north, east, down at the
        navigated position, whose lat, lon [rad] a caller may pass), g_e [m/s²], w_b
        [rad/s]."""
        if lat is None:
            lat, lon = self.nav.outputs()[16:18]
        C = _local_level(lat, lon)
        P = self.P
        ned = lambda s: np.sqrt(np.maximum(np.diag(product(C.T, P[s, s], C)), 0.0))  # noqa: E731
        diag = np.sqrt(np.maximum(np.diag(P), 0.0))
        return {"r_ned": ned(em.DR), "v_ned": ned(em.DV), "att_ned": ned(em.PHI),
                "g_e": diag[em.DG], "w_b": diag[em.DW]}

    def calibration_errors(self):
        """(estimate (36,), 1-σ (36,)) of vec(W), W (12, 3) the decoded-sample error per
        unit specific force (``error_model`` CAL): what is taken out of the readings
        plus what is not yet fed back. Empty without calibration."""
        if not self._calibrated:
            return np.zeros(0), np.zeros(0)
        cal = self.layout["CAL"]
        return (self.calibration + self.e[cal],
                np.sqrt(np.maximum(np.diag(self.P)[cal], 0.0)))

    def instrument_errors(self):
        """(estimate (13,), 1-σ (13,)): the decoded-sample biases f_O [m/s²], S [s⁻²],
        ω̇ [rad/s²] (``bias`` plus what is not yet fed back), then the baro bias [m]."""
        est = np.r_[self.bias + self.e[em.N_NAV:em.N], self.e[em.BH]]
        sig = np.sqrt(np.maximum(np.r_[np.diag(self.P)[em.N_NAV:em.N], self.P[em.BH, em.BH][0]],
                                 0.0))
        return est, sig
