"""The navigator's error model, in the coordinates an error-state filter estimates.

It is the complete linearisation of the navigator's own equations (``Navigator._deriv``,
the paper's eqs. 3, 4, 5, 7, 12 on E axes; ``Navigator.jacobians``), mapped from the navigator's 16 coordinates to the error state below.
Nothing is dropped and nothing is written twice: the equations have one home, the
navigator.

Error state (navigated minus true), 27 values, with the named slices below:

    DR, DV, DG  δr_e [m], δv_e [m/s], δg_e [m/s²]      E axes
    PHI         attitude error φ [rad], E axes:       C_nav = (I + [φ×]) C_true
    DW          δω_b [rad/s], body axes
    BF          bias of the decoded specific force f_O [m/s²], body axes
    BS          bias of S = sym(A) [s⁻²]: S11 S22 S33 S12 S13 S23
    BA          bias of the decoded angular acceleration ω̇ [rad/s²], body axes

so that δė = F δe + B n, with n (12,) the white noise of the decoded sample
u = (f_O, S, ω̇) (the order of ``Navigator._decode``) and its intensity Q_u = q² D Dᵀ for
a root PSD q on each of the 18 readings (D: the decoding, which is linear). The biases
are constants: their rows of F are zero.

Optional calibration block CAL (36 values, ``calibration=True``): the scale factor k and
the misalignment (m₀, m₁) of accelerometer (i, j) add k·f_j + m₀·f_(j+1) + m₁·f_(j+2)
to its reading (``ggins.physics.instrument``; f the specific force at its point, here
the common f_O: the lever-arm part, k·(Ω² + Ω̇ − T)ρ, is second order). Through the
linear decoding u = D a (eqs. 7-9) the decoded sample's error is then

    δu = b + W f_O,   W (12, 3) = D E,   E (18, 3): row (i, j) = k e_j + m₀ e_(j+1) + m₁ e_(j+2)

so W's rows 0-2 map the common specific force into f_O (the common scale factors and
misalignments), rows 3-8 into S and 9-11 into ω̇ (the differential ones of each pair,
over L). CAL is vec(W) row-major, W[r, c] at 3 r + c: a random constant, entering
like the bias through F[nav, CAL] = B_nav (I₁₂ ⊗ f_Oᵀ) (``calibration_input``).

The attitude error obeys φ̇ = C_eb δω_b − ω_e × φ; the mapping's own time derivative
(φ is defined through the moving q) contributes the ½ [(C_eb ω_rel)×] term added below.
"""
from __future__ import annotations

import numpy as np

from ggins.nav.linalg import ceil_log2, norm, product, row_sums, solve
from ggins.nav.navigator import DECODED_SIZE, STATE_SIZE, Navigator

DR, DV, DG, PHI, DW = (slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15))
BF, BS, BA = slice(15, 18), slice(18, 24), slice(24, 27)
N_NAV, N = 15, 27
#: The aided filter's state (ggins.nav.aided, :class:`FilterLayout`) is this error state
#: followed by BH, the barometer's bias [m] (baro reads h_true + b + noise), then the
#: optional blocks its configuration asks for.
BH = slice(27, 28)
#: The size of the default layout (the 27 states and BH, no optional block).
N_FILTER = 28
#: The size of the calibration block: vec(W), W (12, 3) (module docstring).
N_CAL = 36
# The navigator's 16 coordinates: w_b (3), q_eb (4), r_e (3), v_e (3), g_e (3).
_W, _Q, _R, _V, _G = slice(0, 3), slice(3, 7), slice(7, 10), slice(10, 13), slice(13, 16)
# The decoded sample: f_O (3), S (6), ω̇ (3).
_F, _S, _A = slice(0, 3), slice(3, 9), slice(9, 12)

class FilterLayout:
    """Where each block of the aided filter's state lies: the 27-value error state
    (the slices DR … BA above), BH, then optional named blocks in the order given.

    ``blocks``: ((name, size), …) appended after BH. ``dynamic``: the names among them
    whose error enters the navigation error through F (they are discretised together
    with the 27 states, ``system``); the others evolve on their own (their Φ and Q_d
    are the owner's). The default layout, ``FilterLayout()``, is the 28 states of
    ``N_FILTER``. A new block is added with ``with_block``; every user of the state
    takes its sizes and slices from here (``n``, ``layout["BH"]``, ``layout.dynamic_index``).
    """

    __slots__ = ("blocks", "dynamic", "n", "_slices")

    def __init__(self, blocks=(), dynamic=()):
        slices = {"NAV": slice(0, N_NAV), "BIAS": slice(N_NAV, N), "ERROR": slice(0, N),
                  "BH": BH}
        n = BH.stop
        for name, size in blocks:
            if name in slices or not isinstance(size, int) or size <= 0:
                raise ValueError(f"FilterLayout: block {name!r} of size {size!r}: a new "
                                 "name and a positive integer size are needed")
            slices[name], n = slice(n, n + size), n + size
        unknown = [d for d in dynamic if d not in dict(blocks)]
        if unknown:
            raise ValueError(f"FilterLayout: dynamic blocks {unknown} are not among the blocks")
        self.blocks, self.dynamic = tuple((str(a), int(b)) for a, b in blocks), tuple(dynamic)
        self.n, self._slices = n, slices

    def __getitem__(self, name) -> slice:
        try:
            return self._slices[name]
        except KeyError:
            raise KeyError(f"FilterLayout: no block {name!r} (blocks: "
                           f"{', '.join(self._slices)})") from None

    def __contains__(self, name):
        return name in self._slices

    def __eq__(self, other):
        return isinstance(other, FilterLayout) and (self.blocks, self.dynamic) == \
            (other.blocks, other.dynamic)

    def __hash__(self):
        return hash((self.blocks, self.dynamic))

    def __repr__(self):
        return f"FilterLayout(blocks={self.blocks!r}, dynamic={self.dynamic!r})"

    def with_block(self, name, size, dynamic=False) -> "FilterLayout":
        """This layout with a block ``name`` of ``size`` states appended."""
        return FilterLayout(self.blocks + ((name, size),),
                            self.dynamic + ((name,) if dynamic else ()))

    @property
    def dynamic_index(self) -> np.ndarray:
        """Indices of the states discretised together through F: the 27, then the
        dynamic blocks (in that order: the order of ``system``'s F)."""
        return np.r_[np.arange(N), *(np.arange(self[d].start, self[d].stop)
                                      for d in self.dynamic)].astype(int)

    def zeros(self, rows=None) -> np.ndarray:
        """A zero H (rows, n), or a zero state (n,) when rows is None."""
        return np.zeros(self.n if rows is None else (rows, self.n))


#: The default layout: the 27 states and BH.
DEFAULT_LAYOUT = FilterLayout()


def _quat_right(q):
    """Matrix of · ⊗ q (4, 4)."""
    w, x, y, z = q
    return np.array([[w, -x, -y, -z], [x, w, z, -y], [y, -z, w, x], [z, y, -x, w]])


def coordinates(q_eb):
    """(T, T⁺): δx (16,) = T δe (15,) for the navigation part of the error state, and
    its left inverse on unit-norm perturbations, at the attitude q_eb (4,).

    δq = ½ (0, φ) ⊗ q (C_nav = (I + [φ×]) C_true to first order), so φ = 2 vec(δq ⊗ q*).
    """
    q = np.asarray(q_eb, float) / norm(q_eb)
    conj = q * np.array([1.0, -1.0, -1.0, -1.0])
    T = np.zeros((STATE_SIZE, N_NAV))
    T[_W, DW] = T[_R, DR] = T[_V, DV] = T[_G, DG] = np.eye(3)
    T[_Q, PHI] = 0.5 * _quat_right(q)[:, 1:]
    Tinv = np.zeros((N_NAV, STATE_SIZE))
    Tinv[DW, _W] = Tinv[DR, _R] = Tinv[DV, _V] = Tinv[DG, _G] = np.eye(3)
    Tinv[PHI, _Q] = 2.0 * _quat_right(conj)[1:, :]
    return T, Tinv


def dcm(q_eb):
    """C_eb (3, 3) of a quaternion (4,), normalised as the navigator does."""
    qw, qx, qy, qz = np.asarray(q_eb, float) / norm(q_eb)
    return np.array([[qw*qw + qx*qx - qy*qy - qz*qz, 2*(qx*qy - qw*qz), 2*(qx*qz + qw*qy)],
                     [2*(qx*qy + qw*qz), qw*qw - qx*qx + qy*qy - qz*qz, 2*(qy*qz - qw*qx)],
                     [2*(qx*qz - qw*qy), 2*(qy*qz + qw*qx), qw*qw - qx*qx - qy*qy + qz*qz]])


def jacobians_along(nav: Navigator, X, U):
    """(J_x (n, 16, 16), J_u (n, 16, 12)) of ``Navigator.jacobians`` at n points at once,
    X (n, 16), U (n, 12): the navigator's own ``_deriv`` evaluated on arrays (its
    arithmetic is elementwise), by the same complex step."""
    step = 1e-30
    xs, us = list(np.asarray(X, complex).T), list(np.asarray(U, complex).T)
    n = len(xs[0])

    def columns(perturb_x, size):
        out = np.empty((n, STATE_SIZE, size))
        for j in range(size):
            rows = list(xs if perturb_x else us)
            rows[j] = rows[j] + 1j * step
            d = nav._deriv(rows, us) if perturb_x else nav._deriv(xs, rows)
            out[:, :, j] = np.array([np.broadcast_to(c, (n,)).imag for c in d]).T / step
        return out

    return columns(True, STATE_SIZE), columns(False, DECODED_SIZE)


def system(nav: Navigator, x, u, jacobians=None, calibration=False):
    """(F (n, n), B (n, 12)) of δė = F δe + B n at the navigator state x (16,) driven
    by the decoded sample u (12,); see the module docstring. n = 27, or 27 + N_CAL with
    ``calibration`` (the CAL block after the 27). ``jacobians``: the navigator's
    (J_x, J_u) at that point when already known (``jacobians_along``)."""
    jx, ju = nav.jacobians(x, u) if jacobians is None else jacobians
    T, Tinv = coordinates(x[_Q])
    n = N + (N_CAL if calibration else 0)
    F = np.zeros((n, n))
    F[:N_NAV, :N_NAV] = product(Tinv, jx, T)
    # φ is defined through the moving q: d/dt of T⁺ adds ½ (C_eb ω_rel) × φ, with
    # ω_rel = ω_b − C_ebᵀ ω_e the rate relative to the Earth (body axes).
    C = dcm(x[_Q])
    w_rel = np.asarray(x[_W], float) - product(C.T, np.array([0.0, 0.0, nav.omega_e]))
    F[PHI, PHI] += 0.5 * _skew(product(C, w_rel))
    B = np.zeros((n, DECODED_SIZE))
    B[:N_NAV] = product(Tinv, ju)
    F[:N_NAV, N_NAV:N] = B[:N_NAV]           # a constant bias enters like its noise
    if calibration:                          # δu = W f_O: B_nav (I ⊗ f_Oᵀ) vec(W)
        F[:N_NAV, N:] = product(B[:N_NAV], calibration_input(u[_F]))
    return F, B


def calibration_input(f_O):
    """∂δu/∂vec(W) (12, 36) = I₁₂ ⊗ f_Oᵀ: the decoded-sample error of the calibration
    states at the specific force f_O (3,) [m/s²] (vec row-major)."""
    return np.kron(np.eye(DECODED_SIZE), np.asarray(f_O, float).reshape(1, 3))


def reading_calibration(scale_factor, misalignment):
    """E (18, 3): reading error E f of each accelerometer under the common specific force
    f, k e_j + m₀ e_(j+1) + m₁ e_(j+2) in row (i, j) (reading order), from the scale
    factors (6, 3) [-] and misalignments (6, 3, 2) [rad] (module docstring)."""
    k = np.asarray(scale_factor, float).reshape(6, 3)
    m = np.asarray(misalignment, float).reshape(6, 3, 2)
    E = np.zeros((6, 3, 3))
    for j in range(3):
        E[:, j, j] = k[:, j]
        E[:, j, (j + 1) % 3] = m[:, j, 0]
        E[:, j, (j + 2) % 3] = m[:, j, 1]
    return E.reshape(18, 3)


def calibration_state(nav: Navigator, scale_factor, misalignment):
    """vec(W) (36,) = vec(D E) of an instrument's scale factors and misalignments."""
    return product(decoding_matrix(nav), reading_calibration(scale_factor, misalignment)).ravel()


def calibration_covariance(nav: Navigator, sigma_k, sigma_m):
    """Cov vec(W) (36, 36) for independent scale factors of 1σ ``sigma_k`` [-] and
    misalignment angles of 1σ ``sigma_m`` [rad]: (D ⊗ I₃) Σ_E (D ⊗ I₃)ᵀ, Σ_E diagonal
    over vec(E) (each entry of E is one accelerometer's k, m₀ or m₁)."""
    var = np.diag(reading_calibration(np.full((6, 3), sigma_k**2),
                                      np.full((6, 3, 2), sigma_m**2)).ravel())
    K = np.kron(decoding_matrix(nav), np.eye(3))
    return product(K, var, K.T)


def _skew(v):
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def decoding_matrix(nav: Navigator):
    """D (12, 18): the navigator's decoding u = D a (eqs. 7-9 are linear)."""
    return np.array([nav._decode(list(e)) for e in np.eye(18)]).T


def bias_to_readings(nav: Navigator):
    """D⁺ (18, 12): the reading offsets of least norm that decode to a given offset of
    the decoded sample (D D⁺ = I), so a filter can take an estimated decoded-sample
    bias out of the readings before the navigator sees them."""
    D = decoding_matrix(nav)
    return solve(product(D, D.T), D).T  # Dᵀ (D Dᵀ)⁻¹, D Dᵀ symmetric (ggins.nav.linalg)


def noise_intensity(nav: Navigator, psd):
    """Q_u (12, 12) of the decoded sample for white reading noise of root two-sided PSD
    ``psd`` [m/s²/√Hz] on each of the 18 channels."""
    D = decoding_matrix(nav)
    return psd * psd * product(D, D.T)


def _halvings(size: float) -> int:
    """s with size / 2^s ≤ ½: ⌈log₂ size⌉ + 1 when size > ½, else 0 (expm's scaling)."""
    return max(0, ceil_log2(size) + 1) if size > 0.5 else 0


def expm(A):
    """Matrix exponential by scaling and squaring of a Taylor series (small, dense A):
    s = ⌈log₂ ‖A‖∞⌉ + 1 halvings when ‖A‖∞ > ½ (the largest row sum of |A|), the
    series to order 12, s squarings (every sum in ``ggins.nav.linalg``'s orders)."""
    A = np.asarray(A, float)
    s = _halvings(row_sums(A).max() if len(A) else 0.0)
    A = A / 2.0**s
    term, out = np.eye(len(A)), np.eye(len(A))
    for k in range(1, 13):
        term = product(term, A) / k
        out = out + term
    for _ in range(s):
        out = product(out, out)
    return out


def discretise(F, B, Q_u, dt, constants=0):
    """(Φ, Q_d) over dt [s] with F, B held constant: the transition matrix and the
    covariance of the noise accumulated over the interval.

    Without ``constants``: Van Loan's method, expm of [[−F, B Q_u Bᵀ], [0, Fᵀ]] dt.
    ``constants``: the last states are random constants (their rows of F and B are zero,
    as for the decoded-sample biases and CAL), ``hold_constants``: the same Φ and Q_d
    from the m others alone, for the aided filter's 27 states with the 12 biases constant
    15 × 27 and 15 × 15 products instead of Van Loan's 54 × 54."""
    if constants:
        m = len(F) - constants
        if np.any(F[m:]) or np.any(B[m:]):
            raise ValueError("discretise: the constant states must have zero rows of F and B")
        return hold_constants(F, B, Q_u, dt, m)
    n = len(F)
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -F, product(B, Q_u, B.T), F.T
    E = expm(M * dt)
    Phi = E[n:, n:].T
    Qd = product(Phi, E[:n, n:])
    return Phi, 0.5 * (Qd + Qd.T)


#: hold_constants' series: dt halved until ν ≤ SERIES_NORM, then at most SERIES_TERMS terms.
SERIES_NORM = 4.0
SERIES_TERMS = 40
#: The unit roundoff, 2⁻⁵³: the series stops where its remainder is below it.
UNIT_ROUNDOFF = 2.0**-53


def _remainder_below(term, ratio, scale, m) -> bool:
    """A series whose terms shrink at least by ``ratio`` < 1 from ``term`` (m × m) on:
    is the rest, ≤ m·max|term|·ratio/(1 − ratio) in the ∞-norm, at most 2⁻⁵³·scale?"""
    return ratio < 1.0 and m * np.abs(term).max() * ratio / (1.0 - ratio) <= UNIT_ROUNDOFF * scale


def hold_constants(F, B, Q_u, dt, m):
    """(Φ, Q_d) over dt of F = [[F₁₁, F₁₂], [0, 0]], B = [[B₁], [0]] (the states from m
    on random constants): Φ = exp(F dt) = [[Φ₁₁, Φ₁₂], [0, I]] and Q_d = [[Q, 0], [0, 0]],
    Q = ∫₀^dt Φ₁₁(t) G Φ₁₁(t)ᵀ dt, G = B₁ Q_u B₁ᵀ, by scaling, series and doubling:

    - h = dt / 2^s, s the fewest halvings with ν / 2^s ≤ SERIES_NORM, ν the larger of the
      largest row and column sums of |F₁₁ dt|; X₁₁ = F₁₁ h, X₁₂ = F₁₂ h;
    - over h, T₀ = I, T_k = T_{k−1} X₁₁ · (1/k) (X₁₁^k / k!): Φ₁₁ = Σ T_k, Ψ = Σ T_k · (1/(k+1))
      and Φ₁₂ = Ψ X₁₂ (Φ₁₂ = Σ X₁₁^{k−1} X₁₂ / k!); and Q = Σ D_k with D₀ = G h,
      D_k = (Y + Yᵀ) · (1/(k+1)), Y = X₁₁ D_{k−1} (D_k = h^{k+1} L^k(G)/(k+1)!,
      L(C) = F₁₁ C + C F₁₁ᵀ; D symmetric, so Yᵀ is D X₁₁ᵀ to the bit);
    - the series stop after the first k whose remainders are below 2⁻⁵³ of Φ₁₁ (≥ 1) and of
      max|Q|, bounded from the terms themselves (``_remainder_below``): ‖T_{k+1}‖ ≤
      ‖T_k‖ ν_h/(k+1) and ‖D_{k+1}‖ ≤ ‖D_k‖ 2ν_h/(k+2), ν_h = ν / 2^s. F₁₁ is nearly
      nilpotent (δω → φ, δg → δv → δr), so its terms vanish long before the norm's a
      priori bound says: 7 or 8 terms and s 0–1 on the default flight, against 12 terms
      and s 2–4 for a series to order 12 over ν / 2^s ≤ ½ (ν 1.5–6.2 at dt = 0.1 s);
    - s doublings: Q ← Φ₁₁ Q Φ₁₁ᵀ + Q, Φ₁₂ ← Φ₁₁ Φ₁₂ + Φ₁₂, then Φ₁₁ ← Φ₁₁ Φ₁₁.

    Mathematically Van Loan's Φ and Q_d; every sum in ``ggins.nav.linalg``'s orders."""
    n = len(F)
    if m == 0:
        return np.eye(n), np.zeros((n, n))
    A = F[:m, :m] * dt
    nu = max(row_sums(A).max(), row_sums(A.T).max())
    s = _halvings(nu * (0.5 / SERIES_NORM))
    h, nu_h = dt / 2.0**s, nu / 2.0**s
    X11, X12 = F[:m, :m] * h, F[:m, m:] * h
    G = product(B[:m], Q_u, B[:m].T)
    D = 0.5 * (G + G.T) * h
    term, P11, Psi, Q = np.eye(m), np.eye(m), np.eye(m), D
    for k in range(1, SERIES_TERMS + 1):
        term = product(term, X11) * (1.0 / k)
        P11 = P11 + term
        Psi = Psi + term * (1.0 / (k + 1))
        Y = product(X11, D)
        D = (Y + Y.T) * (1.0 / (k + 1))
        Q = Q + D
        if (_remainder_below(term, nu_h / (k + 1), 1.0, m)
                and _remainder_below(D, 2.0 * nu_h / (k + 2), np.abs(Q).max(), m)):
            break
    P12 = product(Psi, X12)
    for _ in range(s):
        Q = product(P11, Q, P11.T) + Q
        P12 = product(P11, P12) + P12
        P11 = product(P11, P11)
    Phi, Qd = np.eye(n), np.zeros((n, n))
    Phi[:m, :m], Phi[:m, m:], Qd[:m, :m] = P11, P12, 0.5 * (Q + Q.T)
    return Phi, Qd
