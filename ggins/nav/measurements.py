"""One class per aiding measurement: its validity check, residual, H and R.

Every measurement z is compared with the same quantity of the navigated state x
(the navigator's 16 coordinates, ``ggins.nav.navigator.STATE_SIZE``):

    y = h(x) − z = H e + ν,   ν ~ N(0, R)

with e the aided filter's state (``ggins.nav.error_model``: navigated minus true, then
the aiding-sensor states), to first order in e; H has the columns of the measurement's
``layout`` (``error_model.FilterLayout``, the default one unless given). ``check`` returns a message for a
measurement that cannot be used at all (not finite, a non-unit quaternion); such
a measurement never reaches the filter. The χ² gate on the innovation is the
filter's (``ggins.nav.kalman.update``).
"""
from __future__ import annotations

import math

import numpy as np

from ggins.nav import error_model as em
from ggins.nav.linalg import norm
from ggins.physics.earth import C_en, ecef_to_geodetic_scalar
from ggins.physics.gradient_map import COMPONENTS, radii, tensor
from ggins.physics.gradient_map import components as ned_components
from ggins.physics.rotation import quat_multiply, skew

#: A star-tracker quaternion whose norm is off 1 by more than this is refused
#: (the same tolerance as the navigator's initial attitude).
UNIT_TOLERANCE = 1e-6
#: 1 arcsecond [rad].
ARCSEC = math.pi / (180.0 * 3600.0)

# The navigator's coordinates (ggins.nav.navigator): w_b, q_eb, r_e, v_e, g_e.
_Q, _R, _V = slice(3, 7), slice(7, 10), slice(10, 13)


def _finite(z) -> str | None:
    return None if all(math.isfinite(c) for c in z) else f"not finite: {list(z)}"


class Measurement:
    """Base: ``size`` components with independent white noise of σ ``sigma`` each.
    ``layout``: the filter state H is built for (None: ``error_model.DEFAULT_LAYOUT``)."""

    name = "measurement"
    size = 1
    unit = ""
    layout = em.DEFAULT_LAYOUT

    def __init__(self, sigma: float, layout=None):
        if layout is not None:
            self.layout = layout
        if not (math.isfinite(sigma) and sigma > 0):
            raise ValueError(f"{self.name}: σ must be a positive number [{self.unit}], "
                             f"got {sigma!r}")
        self.sigma = float(sigma)
        self.R = np.eye(self.size) * self.sigma**2

    def check(self, z) -> str | None:
        """None when z can be used, else why not."""
        if len(z) != self.size:
            return f"expected {self.size} values, got {len(z)}"
        return _finite(z)

    def residual(self, x, z):
        """(y (m,), H (m, layout.n)) of the checked measurement z at the navigated state x."""
        raise NotImplementedError

    def covariance(self, x):
        """R at the navigated state x (the same everywhere unless a subclass says)."""
        return self.R


class BaroAltitude(Measurement):
    """Barometric height above the WGS-84 ellipsoid [m], z = h + b + ν with b the
    filter's baro-bias state (BH). ∂h/∂r_e is the ellipsoid normal."""

    name, size, unit = "baro", 1, "m"

    def residual(self, x, z):
        lat, lon, h = ecef_to_geodetic_scalar(*x[_R])
        H = self.layout.zeros(1)
        H[0, em.DR] = (math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon),
                       math.sin(lat))
        H[0, em.BH] = -1.0
        return np.array([h - z[0]]), H


class _Direct(Measurement):
    """A measurement of three of the navigator's coordinates (slice ``coords``) that are
    three states of the filter (slice ``states``) as they are."""

    coords = states = None

    def residual(self, x, z):
        H = self.layout.zeros(3)
        H[:, self.states] = np.eye(3)
        return np.asarray(x[self.coords], float) - np.asarray(z, float), H


class GnssPosition(_Direct):
    """GNSS position of O, ECEF [m] (no lever arm: the antenna is taken at O)."""

    name, size, unit, coords, states = "gnss_r", 3, "m", _R, em.DR


class GnssVelocity(_Direct):
    """GNSS velocity of O relative to the Earth, ECEF axes [m/s]."""

    name, size, unit, coords, states = "gnss_v", 3, "m/s", _V, em.DV


class StarTracker(Measurement):
    """Attitude body → ECEF as a unit quaternion (scalar first); σ [rad] per axis.

    The residual is the rotation vector of q_nav ⊗ q_st*: with C_nav = (I + [φ×]) C
    and C_st = (I + [ε×]) C it is φ − ε (E axes), so H picks PHI."""

    name, size, unit = "star_tracker", 4, "rad"

    def __init__(self, sigma: float, layout=None):
        super().__init__(sigma, layout)
        self.R = np.eye(3) * self.sigma**2

    def check(self, z):
        problem = super().check(z)
        if problem is not None:
            return problem
        norm = math.sqrt(sum(c * c for c in z))
        if not abs(norm - 1.0) <= UNIT_TOLERANCE:
            return f"not a unit quaternion: |q| = {norm!r}"
        return None

    def residual(self, x, z):
        q = np.asarray(x[_Q], float)
        d = quat_multiply(q / norm(q), np.asarray(z, float) * [1, -1, -1, -1])
        # 2·vec for a small rotation, the sign of q (q and −q are one attitude) fixed by d_w
        y = 2.0 * d[1:] * (1.0 if d[0] >= 0 else -1.0)
        H = self.layout.zeros(3)
        H[:, em.PHI] = np.eye(3)
        return y, H


#: The map-matched components: the five independent ones of the traceless T (T_dd is
#: −(T_nn + T_ee) for the map). With all six (``gradient_map.COMPONENTS``) the sixth adds
#: the measured trace, zero for the truth, which informs on ω only through Ω̂²'s −2|ω|².
MAP_COMPONENTS = ("nn", "ne", "nd", "ee", "ed")
# The decoded S = sym(A) in the navigator's order S11 S22 S33 S12 S13 S23, as (i, j).
_S_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def _symmetric(values, pairs=_S_PAIRS):
    S = np.zeros((3, 3))
    for v, (i, j) in zip(values, pairs):
        S[i, j] = S[j, i] = v
    return S


class GradientMapMatch(Measurement):
    """The gravity gradient the instrument measures, on local-level axes, against a map.

    z: the decoded S = sym(A) of a sample (6: S11 S22 S33 S12 S13 S23 [s⁻²], body axes;
    the navigator's decoded u[3:9]). The measured gradient is T_b = S + Ω̂²: the paper's
    eq. 7 with A = −M gives T = A + Ω² + Ω̇, and A's antisymmetric part is −Ω̇, so Ω̇
    cancels. It is rotated to the NED axes at the navigated position with the navigated
    attitude, T_n = C_nb T_b C_bn, C_nb = C_ne(r̂) C_eb(q̂), and compared with the map's
    T (normal + anomaly, ``ggins.physics.gradient_map.GradientMap.tensor``) there:

        y = T_map(r̂) − T_n,  components ``components`` (default MAP_COMPONENTS).

    To first order, with ψ = C_ne (φ − θ) the tilt of the navigated local level (θ: the
    turn of the NED axes with δr) and T the map's tensor:

        δy = ∂T/∂(n, e, d) C_ne δr − ([ψ×] T − T [ψ×]) − C_nb (Ω δΩ + δΩ Ω) C_bn
             − C_nb δS C_bn,   δΩ = [δω×], δS the bias of S (BS).

    R = K Σ_S Kᵀ + the map's error, with Σ_S the covariance of the decoded S
    (``from_instrument``: the reading noise through the decoding) and K the rotation of
    S's components to T_n's (``covariance``: R depends on the attitude unless Σ_S is
    isotropic, as it is for equal noise on the 18 channels). No update outside the map
    (``outside``). The map's error enters one of two ways:
    - with a ``MAP`` block in the layout (``ggins.nav.aided.filter_layout``), one
      Gauss–Markov state per component, map minus truth, enters y with H = I, and it
      carries all of the map's error as the filter sees it (its σ and τ:
      ``ggins.analysis.mapnav.map_error_model``, from the interpolation of the map's
      white node error, ``gradient_map.seen_white_error``, and its correlated part);
      R then holds the instrument's noise only, so no error is counted twice;
    - without one, R adds the map's white node error as if independent per update
      (traceless: its dd is −(nn + ee)).
    """

    name, size, unit = "gradient_map", 6, "s⁻²"

    def __init__(self, gradient_map, S_covariance, components=MAP_COMPONENTS, layout=None):
        if layout is not None:
            self.layout = layout
        unknown = [c for c in components if c not in COMPONENTS]
        S_covariance = np.asarray(S_covariance, float)
        if unknown or not components:
            raise ValueError(f"{self.name}: components must be among {COMPONENTS}, got {components!r}")
        if S_covariance.shape != (6, 6) or not np.all(np.isfinite(S_covariance)):
            raise ValueError(f"{self.name}: S_covariance must be a finite 6 × 6 [s⁻⁴]")
        self.map, self.components = gradient_map, tuple(components)
        if "MAP" in self.layout and self.layout["MAP"].stop - self.layout["MAP"].start != len(components):
            raise ValueError(f"{self.name}: the layout's MAP block must have one state per "
                             f"component ({len(components)})")
        self._pick = [COMPONENTS.index(c) for c in self.components]
        self.S_covariance = S_covariance
        w = 0.0 if "MAP" in self.layout else gradient_map.error.white ** 2
        W = np.diag([w, w, w, w, w, 2 * w])                 # nn ne nd ee ed dd = −(nn + ee)
        W[0, 5] = W[5, 0] = W[3, 5] = W[5, 3] = -w
        self._map_white = W[np.ix_(self._pick, self._pick)]

    @classmethod
    def from_instrument(cls, gradient_map, nav, psd, dt, components=MAP_COMPONENTS):
        """Σ_S of one sample for white reading noise of root PSD ``psd`` [m/s²/√Hz] on
        each channel, sampled at ``dt`` [s] (σ = psd/√dt), through ``nav``'s decoding."""
        return cls(gradient_map, em.noise_intensity(nav, psd)[3:9, 3:9] / dt, components)

    def _frame(self, x):
        lat, lon, h = ecef_to_geodetic_scalar(*x[_R])
        C_ne = C_en(lat, lon).T
        return lat, lon, h, C_ne, C_ne @ em.dcm(x[_Q])

    def outside(self, x) -> str | None:
        """None when the navigated position of x is on the map, else why not."""
        return self.map.outside(*ecef_to_geodetic_scalar(*x[_R]))

    def measured_tensor(self, x, z):
        """T_n (6,) [s⁻²], all six components on NED axes: the decoded S plus Ω̂², rotated
        with the navigated attitude and position of x."""
        C_nb = self._frame(x)[4]
        W = skew(np.asarray(x[0:3], float))
        return ned_components(C_nb @ (_symmetric(z) + W @ W) @ C_nb.T)

    def covariance(self, x):
        """R (m, m) [s⁻⁴] at the navigated attitude of x."""
        C_nb = self._frame(x)[4]
        K = np.column_stack([ned_components(C_nb @ _symmetric(e) @ C_nb.T) for e in np.eye(6)])
        K = K[self._pick]
        return K @ self.S_covariance @ K.T + self._map_white

    def residual(self, x, z):
        lat, lon, h, C_ne, C_nb = self._frame(x)
        T_map, grad = self.map.tensor(lat, lon, h, slope="signal")
        y = (T_map - self.measured_tensor(x, z))[self._pick]
        T = tensor(T_map)
        comm = lambda psi: ned_components(skew(psi) @ T - T @ skew(psi))  # noqa: E731
        # θ (E axes) of δr: the NED axes turn by ẑ δλ − ê δφ, δφ = δr_n/(M + h),
        # δλ = δr_e/((N + h) cos φ)
        M, N = radii(lat)
        north, east = C_ne[0], C_ne[1]
        theta = (np.outer([0.0, 0.0, 1.0], east) / ((N + h) * math.cos(lat))
                 - np.outer(east, north) / (M + h))             # θ = theta @ δr_e
        W = skew(np.asarray(x[0:3], float))
        H = self.layout.zeros(6)
        for j, e in enumerate(np.eye(3)):
            H[:, em.DR.start + j] = grad @ (C_ne @ e) + comm(C_ne @ theta @ e)
            H[:, em.PHI.start + j] = -comm(C_ne @ e)
            dW = skew(e)
            H[:, em.DW.start + j] = -ned_components(C_nb @ (W @ dW + dW @ W) @ C_nb.T)
        for k, e in enumerate(np.eye(6)):
            H[:, em.BS.start + k] = -ned_components(C_nb @ _symmetric(e) @ C_nb.T)
        if "MAP" in self.layout:         # the map's correlated error, map minus truth: T_map's
            for j, c in enumerate(self._pick):
                H[c, self.layout["MAP"].start + j] = 1.0
        return y, H[self._pick]
