"""The gyro-free navigator: the ideal algorithm of Tsai (1998), streaming, sixth order.

Inputs are the 18 readings only; there is no gravity model and no gyroscope.
From each sample the decoding (the paper's eqs. 7-9) gives f_O, the symmetric part S
of A and ω̇. The paper's navigation equations (eqs. 3, 4, 10-14, in the first-order
form of the README's "The system") are integrated with r, v, g resolved on E axes rather than
body-parallel axes: the two are the same equations seen through C_eb, and on E
axes the transport terms (ω − ω_e)× drop out, which keeps a tumbling body's fast
rotation out of the translational states:

    ω̇_b = ω̇ (measured)                                   eq. 12 (ω = ∫ω̇ dt)
    q̇   = ½ q ⊗ (ω_b − C_ebᵀ ω_e)                       attitude, Ċ = C(Ω − Ω')
    ṙ_e = v_e                                            eq. 4 (second), E axes
    v̇_e = C_eb f_O + g_e − 2 ω_e × v_e                   eq. 3, E axes
    ġ_e = G_e v_e,  G_e = C_eb (S + Ω²) C_ebᵀ − Ω'²_e     eq. 4 (first), 5, 7: T = A + Ω² + Ω̇

Integration: Adams–Bashforth–Moulton of order ORDER (6) in PECE form, one
sample per step, two derivative evaluations. Standard FMI semantics come for free: the corrector for the interval ending
at t_k needs only the sample at t_k, and the state reported at t_k + h is the
Adams–Bashforth prediction from the committed state (never fed back except as
the corrector's first guess). The start needs ORDER samples: until then the
reports are predictions from the samples so far, and at sample ORDER − 1 the
first intervals are integrated by sub-stepped RK4 on the polynomial through all
start-up samples, so no low-order rate error is ever committed (ω is a pure
integral of ω̇ and would keep such an error forever).

Reproducible arithmetic. The state update is compensated (Knuth's two-sum): each
state component carries the rounding error of its last update, so increments below
half an ulp of the state (h·v ≈ 1e-11 m against an ulp of 9.3e-10 m at |r| ≈ 6.4e6 m)
accumulate instead of being rounded away. Every sum is written out in a fixed order
(no BLAS, no ``sum()``, whose algorithm changed in Python 3.12, and the Adams weights
are exact fractions rounded once), so the C core in ``native/`` repeats the same
operations and gets the same bits; it mirrors this module function for function.

The hot loop is plain Python floats: numpy's per-call overhead on 3-vectors
would cost more than the arithmetic.
"""
import math
from fractions import Fraction
from typing import NamedTuple

import numpy as np

from ggins import INPUT_NAMES
from ggins.nav.linalg import product
from ggins.physics.earth import ecef_to_geodetic_scalar

ORDER = 6  # Adams order: samples in the derivative history
STATE_SIZE = 16  # w_b (3), q_eb (4), r_e (3), v_e (3), g_e (3)
DECODED_SIZE = 12  # f_O (3), S11 S22 S33 S12 S13 S23, ω̇ (3)


def _adams_weights(nodes):
    """∫₀¹ of the Lagrange basis on `nodes` (in steps from the newest committed
    sample): the weights of an Adams formula, newest node first. Computed in exact
    fractions and rounded once, so they equal the C core's literal fractions."""
    weights = []
    for j in nodes:
        poly = [Fraction(1)]                     # basis polynomial in τ, lowest power first
        for m in nodes:
            if m != j:                           # multiply by (τ − m)/(j − m)
                poly = [Fraction(0)] + poly
                for i in range(len(poly) - 1):
                    poly[i] -= m * poly[i + 1]
                poly = [c / (j - m) for c in poly]
        weights.append(float(sum(c / (i + 1) for i, c in enumerate(poly))))
    return tuple(weights)


AB_WEIGHTS = _adams_weights(range(0, -ORDER, -1))     # Adams–Bashforth: nodes 0, −1, …
AM_WEIGHTS = _adams_weights(range(1, 1 - ORDER, -1))  # Adams–Moulton: nodes 1, 0, −1, …


def _weighted(weights, rows):
    """Σ_j weights[j]·rows[j], component by component, summed in order j = 0, 1, …"""
    acc = [weights[0] * c for c in rows[0]]
    for w, row in zip(weights[1:], rows[1:]):
        acc = [a + w * c for a, c in zip(acc, row)]
    return acc


def _accumulate(x, lo, increment):
    """Compensated x + increment: (x', lo') with x' + lo' = x + (increment + lo) exactly
    (Knuth's two-sum), so the part of an increment below half an ulp of x is kept."""
    xs, los = [], []
    for a, c, d in zip(x, lo, increment):
        b = d + c
        s = a + b
        bb = s - a
        xs.append(s)
        los.append((a - (s - bb)) + (b - bb))
    return tuple(xs), tuple(los)


class NavigatorState(NamedTuple):
    """The whole internal state of a Navigator: plain numbers only.

    k: samples consumed; h [s]: the fixed step (None before the first step);
    x, lo: committed state (16 floats, see STATE_SIZE) and the rounding error its
    compensated update carries (None before the multistep starts); hist: ORDER
    derivative rows of 16, newest first (None likewise); start: the decoded
    start-up samples (12 floats each, fewer than ORDER); report: the state
    reported at the current time (16 floats); u: the decoded sample of the newest
    step (12 floats; None before the first), at which ``correct`` linearises.
    """
    k: int
    h: float | None
    x: tuple | None
    lo: tuple | None
    hist: tuple | None
    start: tuple
    report: tuple
    u: tuple | None = None

    def check(self):
        """Raise ValueError unless this is a state some run can be in (shapes, phase,
        finiteness); for a state that comes from outside, e.g. a serialized FMU state."""
        k, h, x, lo, hist, start, report, u = self
        rows = lambda v, n: all(len(r) == n for r in v)  # noqa: E731
        numbers = [*(x or ()), *(lo or ()), *report, *(u or ()),
                   *(c for r in (*(hist or ()), *start) for c in r)]
        if not (isinstance(k, int) and k >= 0):
            raise ValueError(f"sample count k = {k!r} must be an integer >= 0")
        if (h is None) != (k == 0) or (h is not None and not (math.isfinite(h) and h > 0)):
            raise ValueError(f"step h = {h!r} with k = {k}: h > 0 exactly when k > 0")
        committed = k >= ORDER
        if any((v is None) == committed for v in (x, lo, hist)):
            raise ValueError(f"k = {k}: the committed state, its compensation and the "
                             f"history exist exactly from sample {ORDER} on")
        if committed and not (len(x) == len(lo) == STATE_SIZE and len(hist) == ORDER
                              and rows(hist, STATE_SIZE)):
            raise ValueError("committed state or history of the wrong shape")
        if len(start) != (0 if committed else k) or not rows(start, DECODED_SIZE):
            raise ValueError(f"k = {k} with {len(start)} start-up samples")
        if (u is None) != (k == 0) or (u is not None and len(u) != DECODED_SIZE):
            raise ValueError(f"k = {k}: the newest decoded sample exists exactly when k > 0")
        if len(report) != STATE_SIZE or not _finite(numbers):
            raise ValueError("report of the wrong shape, or a non-finite number")
        return self


def _finite(values):
    """True when every value is finite."""
    return all(map(math.isfinite, values))


class Navigator:
    """Streaming gyro-free navigator.

    L [m] gradiometer baseline; omega_e [rad/s] Earth rate; initial state r0_e (3,) [m]
    and v0_e (3,) [m/s] Earth-relative on E axes, g0_e (3,) [m/s²] gravity incl.
    centrifugal on E axes, w0_b (3,) [rad/s] absolute rate on body axes, q0_eb (4,)
    unit quaternion body → E (scalar first).
    """

    def __init__(self, L, omega_e, r0_e, v0_e, g0_e, w0_b, q0_eb):
        values = {"L": ([L], 1), "omega_e": ([omega_e], 1), "r0_e": (r0_e, 3), "v0_e": (v0_e, 3),
                  "g0_e": (g0_e, 3), "w0_b": (w0_b, 3), "q0_eb": (q0_eb, 4)}
        for name, (v, size) in values.items():
            v = [float(x) for x in v]
            if len(v) != size:
                raise ValueError(f"Navigator: {name} needs {size} components, got {len(v)}")
            if not _finite(v):
                raise ValueError(f"Navigator: {name} must be finite, got {v}")
        if not L > 0:
            raise ValueError(f"Navigator: baseline L must be positive, got {L!r} m")
        qw, qx, qy, qz = (float(x) for x in q0_eb)
        qn = math.sqrt(qw*qw + qx*qx + qy*qy + qz*qz)
        if not abs(qn - 1.0) <= 1e-6:
            shown = math.hypot(qw, qx, qy, qz)   # the true norm, even where the squares overflow
            raise ValueError(f"Navigator: q0_eb must be a unit quaternion, |q| = {shown!r}")
        self.L, self.omega_e = float(L), float(omega_e)
        q = [float(x) / qn for x in q0_eb]
        self._x0 = tuple(float(x) for x in (*w0_b, *q, *r0_e, *v0_e, *g0_e))
        self.reset()

    # ----------------------------------------------------------------- state
    def reset(self):
        """Back to the initial state, exactly."""
        self._k = 0              # samples consumed
        self._h = None           # the (fixed) step
        self._x = None           # committed state (16-tuple) at the newest committed sample
        self._lo = None          # its compensation: the rounding error of its last update
        self._hist = None        # derivatives (ORDER tuples of 16) at the newest samples, newest first
        self._start = ()         # decoded samples of the start-up phase (the first ORDER)
        self._report = self._x0  # state reported at the current time (16-tuple)
        self._u = None           # decoded sample of the newest step (12-tuple)

    def get_state(self):
        """A NavigatorState snapshot of the whole internal state (immutable tuples)."""
        return NavigatorState(self._k, self._h, self._x, self._lo, self._hist, self._start,
                              self._report, self._u)

    def set_state(self, state):
        """Restore a NavigatorState from get_state(); continuing is then bit-identical."""
        (self._k, self._h, self._x, self._lo, self._hist, self._start,
         self._report, self._u) = NavigatorState(*state)

    def correct(self, dx):
        """Add dx (16,) to the state at the current time (a closed-loop reset by a
        filter), keeping the multistep consistent with it: every stored derivative
        moves by J dx and the committed state, one step back, by dx − h J dx, with
        J = ∂ẋ/∂x at the newest sample. The reported state then moves by dx, and so
        does every later one to first order. Only once the multistep has started
        (from sample ORDER on); raises ValueError, changing nothing, before that or
        for a non-finite dx.
        """
        dx = [float(d) for d in dx]
        if len(dx) != STATE_SIZE or not _finite(dx):
            raise ValueError(f"Navigator.correct: dx needs {STATE_SIZE} finite values")
        if self._k < ORDER:
            raise ValueError(f"Navigator.correct: no correction before sample {ORDER} "
                             f"(t = {self.t!r} s): the start-up is not committed yet")
        jdx = product(self.jacobians(self._x, self._u)[0], np.array(dx)).tolist()  # linalg's order
        h = self._h
        self._x = tuple(a + (d - h * j) for a, d, j in zip(self._x, dx, jdx))
        self._hist = tuple(tuple(a + j for a, j in zip(row, jdx)) for row in self._hist)
        self._report = tuple(a + d for a, d in zip(self._report, dx))

    def jacobians(self, x, u):
        """(J_x (16, 16), J_u (16, 12)): ∂ẋ/∂x and ∂ẋ/∂u of the navigation equations at
        the state x (16,) and decoded sample u (12,), by complex step (exact to rounding:
        the right-hand side is rational, and no difference of nearby values is formed)."""
        step = 1e-30
        x, u = [complex(c) for c in x], [complex(c) for c in u]
        jx, ju = np.empty((STATE_SIZE, STATE_SIZE)), np.empty((STATE_SIZE, DECODED_SIZE))
        for j in range(STATE_SIZE):
            xj = list(x)
            xj[j] += 1j * step
            jx[:, j] = [d.imag / step for d in self._deriv(xj, u)]
        for j in range(DECODED_SIZE):
            uj = list(u)
            uj[j] += 1j * step
            ju[:, j] = [d.imag / step for d in self._deriv(x, uj)]
        return jx, ju

    @property
    def t(self):
        """Time since the start [s]."""
        return 0.0 if self._h is None else self._k * self._h

    # ------------------------------------------------------------------ step
    def step(self, readings, h):
        """Consume the 18 readings [m/s²] at the current time and advance by h [s].

        Raises ValueError, changing nothing, on a non-finite reading, a step that is
        not positive or differs from the first one, or a non-finite result.
        """
        if len(readings) != 18:
            raise ValueError(f"Navigator.step: expected 18 readings, got {len(readings)}")
        if not _finite(readings):
            bad = [f"{n}={v!r}" for n, v in zip(INPUT_NAMES, readings) if not math.isfinite(v)]
            raise ValueError(f"non-finite reading at t = {self.t!r} s: {', '.join(bad)}")
        h = float(h)
        if self._h is None:
            if not (h > 0 and math.isfinite(h)):
                raise ValueError(f"Navigator.step: step must be positive, got {h!r}")
        elif h != self._h:
            raise ValueError(f"Navigator.step: the step must stay {self._h!r} s, got {h!r} "
                             "(fixed-step multistep integration)")
        u = self._decode(readings)
        if self._k < ORDER - 1:
            update = self._startup_predict(u, h)
        elif self._k == ORDER - 1:
            update = self._startup_commit(u, h)
        else:
            update = self._pece(u)
        if not _finite(update[-1]):
            raise ValueError(f"Navigator.step: the state became non-finite at t = {self.t!r} s "
                             "(readings out of any physical range?)")
        # Commit only now, so a refused step leaves everything as it was.
        self._h = h
        self._x, self._lo, self._hist, self._start, self._report = update
        self._u = u
        self._k += 1

    def _decode(self, a):
        """Readings → (f_O, S = sym(A), ω̇) as 12 floats, eqs. 7-9.

        Column k of M is pair k's difference over L; A = −M (eq. 7), so
        S = −(M + Mᵀ)/2 and ω̇ = vee((M − Mᵀ)/2) (eq. 9).
        """
        k = 1.0 / self.L
        # M[i][j]: component i of the difference of pair j (triads 2j+1, 2j+2).
        m00, m10, m20 = (a[3] - a[0]) * k, (a[4] - a[1]) * k, (a[5] - a[2]) * k
        m01, m11, m21 = (a[9] - a[6]) * k, (a[10] - a[7]) * k, (a[11] - a[8]) * k
        m02, m12, m22 = (a[15] - a[12]) * k, (a[16] - a[13]) * k, (a[17] - a[14]) * k
        s = 1.0 / 6.0
        return ((a[0] + a[3] + a[6] + a[9] + a[12] + a[15]) * s,                 # f_O
                (a[1] + a[4] + a[7] + a[10] + a[13] + a[16]) * s,
                (a[2] + a[5] + a[8] + a[11] + a[14] + a[17]) * s,
                -m00, -m11, -m22,                                                # S diagonal
                -0.5 * (m01 + m10), -0.5 * (m02 + m20), -0.5 * (m12 + m21),      # S12 S13 S23
                0.5 * (m21 - m12), 0.5 * (m02 - m20), 0.5 * (m10 - m01))         # ω̇ (eq. 9)

    def _deriv(self, x, u):
        """Time derivative of the 16-float state x for decoded sample u."""
        wx, wy, wz, qw, qx, qy, qz, _, _, _, vx, vy, vz, gx, gy, gz = x
        fx, fy, fz, s11, s22, s33, s12, s13, s23, ax, ay, az = u
        we = self.omega_e
        # C_eb of q/|q|: exactly orthogonal whatever the integrator does to |q|, so the
        # norm needs no renormalisation step (which would itself perturb the solution).
        n = 1.0 / (qw*qw + qx*qx + qy*qy + qz*qz)
        t = 2.0 * n
        c00 = (qw*qw + qx*qx - qy*qy - qz*qz) * n; c01 = (qx*qy - qw*qz) * t; c02 = (qx*qz + qw*qy) * t
        c10 = (qx*qy + qw*qz) * t; c11 = (qw*qw - qx*qx + qy*qy - qz*qz) * n; c12 = (qy*qz - qw*qx) * t
        c20 = (qx*qz - qw*qy) * t; c21 = (qy*qz + qw*qx) * t; c22 = (qw*qw - qx*qx - qy*qy + qz*qz) * n
        # Rate relative to E on body axes: ω_b − C_ebᵀ ω_e (row 2 of C is C_ebᵀ ẑ).
        ox, oy, oz = wx - we * c20, wy - we * c21, wz - we * c22
        # v̇ = C f_O + g − 2 ω_e × v  (eq. 3)
        dvx = c00*fx + c01*fy + c02*fz + gx + 2*we*vy
        dvy = c10*fx + c11*fy + c12*fz + gy - 2*we*vx
        dvz = c20*fx + c21*fy + c22*fz + gz
        # ġ = C (S + Ω²) Cᵀ v − Ω'² v  (eqs. 4, 5, 7), with Ω² b = ω (ω·b) − |ω|² b
        bx = c00*vx + c10*vy + c20*vz
        by = c01*vx + c11*vy + c21*vz
        bz = c02*vx + c12*vy + c22*vz
        wb = wx*bx + wy*by + wz*bz
        ww = wx*wx + wy*wy + wz*wz
        yx = s11*bx + s12*by + s13*bz + wx*wb - ww*bx
        yy = s12*bx + s22*by + s23*bz + wy*wb - ww*by
        yz = s13*bx + s23*by + s33*bz + wz*wb - ww*bz
        we2 = we * we
        return (ax, ay, az,                                              # eq. 12
                -0.5 * (qx*ox + qy*oy + qz*oz),                          # q̇ = ½ q ⊗ (0, ω_rel)
                0.5 * (qw*ox + qy*oz - qz*oy),
                0.5 * (qw*oy - qx*oz + qz*ox),
                0.5 * (qw*oz + qx*oy - qy*ox),
                vx, vy, vz,                                              # eq. 4
                dvx, dvy, dvz,
                c00*yx + c01*yy + c02*yz + we2*vx,
                c10*yx + c11*yy + c12*yz + we2*vy,
                c20*yx + c21*yy + c22*yz)

    # ------------------------------------------------------------- integrators
    # Each returns the update (x, lo, hist, start, report) without touching self.
    def _rk4(self, x, lo, u0, um, u1, h):
        """One RK4 interval with inputs at its start, middle and end; the update of
        (x, lo) is compensated."""
        f = self._deriv
        k1 = f(x, u0)
        k2 = f(tuple(a + 0.5 * h * b for a, b in zip(x, k1)), um)
        k3 = f(tuple(a + 0.5 * h * b for a, b in zip(x, k2)), um)
        k4 = f(tuple(a + h * b for a, b in zip(x, k3)), u1)
        return _accumulate(x, lo, [h / 6.0 * (b + 2.0 * (c + d) + e)
                                   for b, c, d, e in zip(k1, k2, k3, k4)])

    def _start_path(self, samples, n, h, substeps=8):
        """States (x, lo) at t_0 … t_n by RK4 from x_0, inputs from the polynomial
        through the start-up samples (Lagrange in τ = (t − t_0)/h). Each interval is
        split into `substeps` RK4 steps: the start is committed forever (a rate error
        made here never decays), so it is integrated to the accuracy of the
        interpolation."""
        nodes = range(len(samples))

        def u_at(tau):
            weights = []
            for j in nodes:
                w = 1.0
                for m in nodes:
                    if m != j:
                        w *= (tau - m) / (j - m)
                weights.append(w)
            return _weighted(weights, samples)

        x, lo, d = self._x0, (0.0,) * STATE_SIZE, 1.0 / substeps
        path = [(x, lo)]
        for j in range(n):
            for s in range(substeps):
                tau = j + s * d
                x, lo = self._rk4(x, lo, u_at(tau), u_at(tau + 0.5 * d), u_at(tau + d), h * d)
            path.append((x, lo))
        return path

    def _startup_predict(self, u, h):
        """Samples 0 … ORDER−2: report a prediction from the samples so far
        (extrapolated over the last interval); nothing is committed."""
        start = self._start + (u,)
        return None, None, None, start, self._start_path(start, len(start), h)[-1][0]

    def _startup_commit(self, u, h):
        """Sample ORDER−1: RK4 over the first ORDER−1 intervals on the polynomial
        through all start-up samples (interpolation only), then start the multistep."""
        start = self._start + (u,)
        path = self._start_path(start, ORDER - 1, h)
        hist = tuple(self._deriv(x, uj) for (x, _), uj in zip(reversed(path), reversed(start)))
        x, lo = path[-1]
        return x, lo, hist, (), self._predict(x, lo, hist, h)

    def _pece(self, u):
        """Adams–Bashforth–Moulton PECE: correct the interval ending at the current
        sample (E on the prediction, C), re-evaluate (E) and predict the next (P)."""
        h, hist = self._h, self._hist
        f_pred = self._deriv(self._report, u)
        x, lo = _accumulate(self._x, self._lo,
                            _weighted([h * w for w in AM_WEIGHTS], (f_pred, *hist[:-1])))
        hist = (self._deriv(x, u), *hist[:-1])
        return x, lo, hist, (), self._predict(x, lo, hist, h)

    @staticmethod
    def _predict(x, lo, hist, h):
        """Adams–Bashforth prediction to the next sample: reported, never committed."""
        increment = _weighted([h * w for w in AB_WEIGHTS], hist)
        return tuple(a + (d + c) for a, c, d in zip(x, lo, increment))

    # ---------------------------------------------------------------- outputs
    def outputs(self):
        """The state at the current time as 19 floats in OUTPUT_NAMES order."""
        x = self._report
        qw, qx, qy, qz = x[3:7]
        n = 1.0 / math.sqrt(qw*qw + qx*qx + qy*qy + qz*qz)
        lat, lon, hgt = ecef_to_geodetic_scalar(x[7], x[8], x[9])
        return (*x[7:16], *x[0:3], qw * n, qx * n, qy * n, qz * n, lat, lon, hgt)
