"""Acquisition: a large initial position error (≈ 1 km) taken out by a batch profile
match over the gradient map (TERCOM-like), before the map-matching EKF takes over.

The EKF linearises the map: it needs the navigated position within a fraction of the
field's correlation length (≈ the depth of the sources, 1–2 km here) of the truth, and
its χ² gate refuses every map update when the start is far off. The profile match
needs no linearisation:

- **The profile.** n samples along a short stretch of free-inertial (or baro- and
  star-tracker-aided) flight: the navigated positions p_i and the measured gradient on
  ECEF axes, T_e,i = C_eb (S_i + Ω̂_i²) C_be (Tsai 1998, eq. 7 with A = −M: S = sym(A)).
  Over a minute the navigated track is the true one shifted by the start error δ: the
  free-inertial drift of the paper's instrument over that time is millimetres.
- **The search.** J(d) = Σ_i Σ_c (T_map,c(p_i − d) − T_meas,c(p_i − d))² / σ_c² over
  horizontal offsets d on a square grid of ±``radius`` at ``step``, then on a finer grid
  around the best node. T_map is the map's full T (anomaly plus the normal field, to
  first order in d) and T_meas the measured ECEF tensor rotated to the NED axes *at the
  candidate* (the frame turns by d/R: about 1 E of the 3000 E normal field per km).
  The fix is d̂ = argmin J; the corrected start is p − d̂.
- **The failure modes** (``Fix.ok`` false, with ``why``): the profile fits nowhere (the
  best J is far above its χ²(n·m) expectation: a wrong map, or a profile off the map's
  area), or it fits in two places (a second minimum further than ``separation`` from
  the best whose J is within ``ambiguity`` (a Δχ² of 2 states) of it: a map too flat or
  too repetitive for the profile's noise). Over the flat control the normal field
  alone still tells offsets apart: its turn with position, T_dd/R ≈ 5e-4 E/m, is
  0.5 E per km, so 60 samples at 0.1 E place a 1 km error to tens of metres.

Its cost: (2·radius/step + 1)² · n map evaluations of the five components on the
coarse grid (vectorised splines), plus the refinement; ``Fix.evaluations`` counts
them and ``Fix.seconds`` times them.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ggins.physics.earth import C_en
from ggins.physics.gradient_map import COMPONENTS, normal_tensor, radii
from ggins.physics.gradient_map import components as ned_components


@dataclass(frozen=True)
class Fix:
    """A profile match's result. offset (2,) [m]: d̂ on N, E axes at the profile's
    first point (navigated minus true); cost: J(d̂); expected: its χ² mean n·m;
    runner_up: the smallest J further than ``separation`` from d̂ (inf if none); ok,
    why: whether the fix can be used; evaluations: map evaluations; seconds: wall time;
    covariance (2, 2) [m²]: the fix's own, 2 A⁻¹ with A the Hessian of J at d̂ (J is a
    χ², so ½ A is the Fisher information of the profile), from a quadratic fitted to J
    over the refinement nodes within 2 steps of the best, whose minimum is d̂."""
    offset: np.ndarray
    cost: float
    expected: float
    runner_up: float
    ok: bool
    why: str
    evaluations: int
    seconds: float
    covariance: np.ndarray = None

    def sigma(self):
        """The fix's largest 1σ [m] (the major axis of its covariance)."""
        return float(math.sqrt(max(np.linalg.eigvalsh(self.covariance))))


def profile_match(gmap, lat, lon, h, T_e, sigma, components=("nn", "ne", "nd", "ee", "ed"),
                  radius=3000.0, step=100.0, separation=500.0, ambiguity=11.8,
                  misfit=3.0) -> Fix:
    """The offset that best fits the measured profile to the map (see the module
    docstring). lat, lon [rad], h [m] (n,): the navigated positions; T_e (n, 3, 3)
    [s⁻²]: the measured gradient on ECEF axes; sigma (m,) or scalar [s⁻²]: each chosen
    component's error (instrument plus map white error); radius, step [m]: the coarse
    grid; separation [m], ambiguity: two minima further apart than separation whose J
    differ by less than this (Δχ² of 2 states; 11.8 is 3σ) are a failure; misfit: a best J above misfit × its
    χ² mean is a failure."""
    t0 = time.perf_counter()
    lat, lon, h = (np.asarray(v, float) for v in (lat, lon, h))
    T_e = np.asarray(T_e, float)
    pick = [COMPONENTS.index(c) for c in components]
    sigma = np.broadcast_to(np.asarray(sigma, float), (len(pick),))
    if not (len(lat) == len(lon) == len(h) == len(T_e) > 0 and np.all(sigma > 0)
            and radius > 0 and 0 < step <= radius):
        raise ValueError("profile_match: need n > 0 positions and tensors, σ > 0, "
                         "0 < step <= radius")
    M, N = radii(lat[0])
    normal = [normal_tensor(gmap.base, a, b, c) for a, b, c in zip(lat, lon, h)]
    normal_v = np.array([v for v, _ in normal])                              # (n, 6)
    normal_g = np.array([g for _, g in normal])                              # (n, 6, 3)
    evaluations = 0

    def cost(dn, de):
        """J at offsets dn, de (k,) [m]: (k,)."""
        nonlocal evaluations
        la = lat[None, :] - dn[:, None] / (M + h[None, :])                  # (k, n)
        lo = lon[None, :] - de[:, None] / ((N + h[None, :]) * np.cos(lat[None, :]))
        anomaly = gmap.anomaly_values(la.ravel(), lo.ravel(), np.broadcast_to(h, la.shape).ravel())
        anomaly = anomaly.reshape(la.shape + (6,))
        shift = np.stack([-dn, -de, np.zeros_like(dn)], -1)                # (k, 3) NED
        norm = normal_v[None] + np.einsum("ncj,kj->knc", normal_g, shift)   # first order in d
        C = C_en(la, lo)                                                     # (k, n, 3, 3) N → E
        meas = ned_components(np.einsum("knji,njl,knlm->knim", C, T_e, C))
        r = (anomaly + norm - meas)[..., pick] / sigma
        evaluations += la.size
        return np.einsum("knc,knc->k", r, r)

    def grid(cn, ce, half, d):
        k = int(round(half / d))
        a = np.arange(-k, k + 1) * d
        gn, ge = np.meshgrid(cn + a, ce + a, indexing="ij")
        return gn.ravel(), ge.ravel()

    gn, ge = grid(0.0, 0.0, radius, step)
    J = np.concatenate([cost(gn[i:i + 256], ge[i:i + 256]) for i in range(0, len(gn), 256)])
    best = int(np.argmin(J))
    far = np.hypot(gn - gn[best], ge - ge[best]) > separation
    runner_up = float(J[far].min()) if far.any() else math.inf
    fn, fe = grid(gn[best], ge[best], step, step / 10.0)                    # the refinement
    Jf = cost(fn, fe)
    i = int(np.argmin(Jf))
    offset, covariance = _quadratic(fn, fe, Jf, i, step / 10.0)
    expected = float(len(lat) * len(pick))
    ok, why = True, "a unique fit"
    if Jf[i] > misfit * expected:
        ok, why = False, (f"the profile fits nowhere: J = {Jf[i]:.4g} against a χ² mean of "
                          f"{expected:g} (a wrong map, or off its area)")
    elif runner_up - Jf[i] < ambiguity:
        ok, why = False, (f"two fits: J = {Jf[i]:.4g} and {runner_up:.4g} more than "
                          f"{separation:g} m apart (a flat or repetitive map)")
    return Fix(offset, float(Jf[i]), expected, runner_up, ok, why,
               evaluations, time.perf_counter() - t0, covariance)


def _quadratic(gn, ge, J, best, d):
    """(d̂ (2,), 2 A⁻¹ (2, 2)): J ≈ c + gᵀx + ½ xᵀ A x fitted by least squares to the
    nodes within 2 d of node ``best``; d̂ its minimum, kept within them (else the best
    node, and A from the fit as it is)."""
    near = np.hypot(gn - gn[best], ge - ge[best]) <= 2.0 * d * math.sqrt(2.0) + 1e-9
    x, y = gn[near] - gn[best], ge[near] - ge[best]
    X = np.column_stack([np.ones_like(x), x, y, 0.5 * x * x, x * y, 0.5 * y * y])
    c = np.linalg.lstsq(X, J[near], rcond=None)[0]
    A = np.array([[c[3], c[4]], [c[4], c[5]]])
    if not np.all(np.linalg.eigvalsh(A) > 0):           # no curvature: the grid's own spread
        return np.array([gn[best], ge[best]]), np.eye(2) * (2.0 * d) ** 2
    step = -np.linalg.solve(A, c[1:3])
    if np.max(np.abs(step)) > 2.0 * d:
        step = np.zeros(2)
    return np.array([gn[best], ge[best]]) + step, 2.0 * np.linalg.inv(A)
