"""Generic Kalman-filter operations: no INS knowledge here.

The aided navigator (``ggins.nav.aided``) builds its error-state filter from these:

- ``predict``: P ← Φ P Φᵀ + Q_d (and the estimate x ← Φ x);
- ``update``: the Joseph form P ← (I − K H) P (I − K H)ᵀ + K R Kᵀ, which stays
  symmetric and positive semi-definite to rounding for any gain, with the
  innovation's normalised square (NIS) and a χ² gate on it;
- ``chi2_quantile``: χ² quantiles for an integer number of degrees of freedom from
  the closed-form CDF (numpy only, so the FMUs need no scipy; tests compare it with
  scipy);
- ``gauss_markov``: the exact discretisation of a first-order Gauss–Markov process.

Measurement convention: y = H x + ν, ν ~ N(0, R), with x the filter's state. In the
error-state filter of ``ggins.nav.aided`` x is the navigation error (navigated minus true)
and y = h(navigated state) − z; see ``ggins.nav.measurements``.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ggins.nav.linalg import product, solve

#: Probability of the gate: an innovation is refused when its NIS exceeds the
#: χ²(m) quantile of this probability. 1 − 1e-4 refuses one good measurement in
#: 10,000 (one GNSS fix in about 3 h at 1 Hz) while a fix 10 km off, NIS ≈ 4e7, can
#: never pass. The thresholds: χ²(1) 15.14, χ²(3) 21.11 (``GATE_THRESHOLDS``).
GATE_PROBABILITY = 0.9999


def chi2_cdf(x: float, dof: int) -> float:
    """P(χ²(dof) ≤ x) for an integer dof ≥ 1 (the regularised lower gamma function
    P(dof/2, x/2) in closed form: the erf series for odd dof, the Poisson sum for even)."""
    if dof < 1 or int(dof) != dof:
        raise ValueError(f"chi2_cdf: dof must be a positive integer, got {dof!r}")
    if x <= 0.0:
        return 0.0
    h = 0.5 * x
    if dof % 2 == 0:                      # 1 − e^{−h} Σ_{k<dof/2} h^k / k!
        term, total = 1.0, 1.0
        for k in range(1, dof // 2):
            term *= h / k
            total += term
        return max(0.0, 1.0 - math.exp(-h) * total)
    # odd: erf(√h) − e^{−h} Σ_{k=1}^{(dof−1)/2} h^{k−1/2} / Γ(k + 1/2)
    total, term = 0.0, math.sqrt(h) / math.gamma(1.5)
    for k in range(1, (dof + 1) // 2):
        total += term
        term *= h / (k + 0.5)
    return min(1.0, max(0.0, math.erf(math.sqrt(h)) - math.exp(-h) * total))


def chi2_quantile(p: float, dof: int) -> float:
    """x with P(χ²(dof) ≤ x) = p, 0 < p < 1, by bisection on ``chi2_cdf`` (to 1e-12
    relative)."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"chi2_quantile: p must lie in (0, 1), got {p!r}")
    lo, hi = 0.0, max(1.0, 2.0 * dof)
    while chi2_cdf(hi, dof) < p:
        hi *= 2.0
    while hi - lo > 1e-12 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if chi2_cdf(mid, dof) < p else (lo, mid)
    return 0.5 * (lo + hi)


#: χ² gate threshold per measurement dimension (1 … 6) at GATE_PROBABILITY.
GATE_THRESHOLDS = {m: chi2_quantile(GATE_PROBABILITY, m) for m in range(1, 7)}


def predict(x, P, Phi, Qd):
    """(Φ x, Φ P Φᵀ + Q_d), symmetrised (products: ``linalg.product``)."""
    P = product(Phi, P, Phi.T) + Qd
    return product(Phi, x), 0.5 * (P + P.T)


class Update(NamedTuple):
    """Result of one measurement update (or its refusal)."""
    x: np.ndarray        # (n,) estimate after the update (unchanged when refused)
    P: np.ndarray        # (n, n) covariance after the update (unchanged when refused)
    nis: float           # yᵀ S⁻¹ y of the innovation against the prior
    accepted: bool       # False: NIS above the gate, nothing changed


def update(x, P, y, H, R, gate=None) -> Update:
    """Measurement update of (x (n,), P (n, n)) by y (m,) = H x + ν, ν ~ N(0, R (m, m)).
    ``gate``: refuse (changing nothing) when the NIS exceeds it (None:
    ``GATE_THRESHOLDS[m]``; math.inf: never refuse)."""
    y = np.asarray(y, float)
    H, R = np.atleast_2d(H), np.atleast_2d(R)
    r = y - product(H, x)                           # innovation against the estimate
    HP = product(H, P)
    S = product(HP, H.T) + R
    nis = float(product(r, solve(S, r)))
    limit = GATE_THRESHOLDS[len(y)] if gate is None else gate
    if not nis <= limit:                            # NaN fails too
        return Update(x, P, nis, False)
    K = solve(S, HP).T                              # P Hᵀ S⁻¹ (S and P symmetric)
    x = x + product(K, r)
    IKH = np.eye(len(x)) - product(K, H)
    P = product(IKH, P, IKH.T) + product(K, R, K.T)   # Joseph form
    return Update(x, 0.5 * (P + P.T), nis, True)


def gauss_markov(sigma: float, tau: float, dt: float) -> tuple[float, float]:
    """(a, q): b(t + dt) = a b(t) + w, w ~ N(0, q), for a first-order Gauss–Markov
    process of steady-state σ and correlation time τ [s] (exact: a = e^{−dt/τ},
    q = σ²(1 − a²)); τ = 0 means a random constant (a = 1, q = 0)."""
    if tau == 0.0:
        return 1.0, 0.0
    a = math.exp(-dt / tau)
    return a, sigma * sigma * (1.0 - a * a)
