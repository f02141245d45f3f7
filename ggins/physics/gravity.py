"""Gravity fields with exact gradients: the truth side of the gradiometer.

A field is a normal Earth plus buried anomalies: point masses (``BuriedMass``) and
right-rectangular prisms of density contrast (``Prism``, the closed form of Nagy,
Papp & Benedek 2000, J. Geodesy 74:552, vectorised in numpy). The gradient map
(``ggins.physics.gradient_map``) is made of the same bodies by the same code, so a
scenario's truth and its map share one field definition.

Every model gives the gravitation g'(r) (attraction only) and its gradient tensor
T = ∇g' analytically, vectorised over n points r_e (n, 3) [m] in E:
``gravitation(r_e) -> (gp_e (n, 3) [m/s²], T_e (n, 3, 3) [s⁻²])``.
Gravity adds the centrifugal part (eqs. 3, 5): g = g' − ω_e×(ω_e×r),
G = ∇g = T − Ω'².

The navigator never uses these: it propagates g from the measured gradient.
"""
import math
from dataclasses import asdict, dataclass

import numpy as np

from ggins.physics.earth import (C_en, WGS84_A, WGS84_E2, WGS84_GM, WGS84_J2, WGS84_J3, WGS84_J4, OMEGA_E,
                    ecef_to_geodetic_scalar, geodetic_to_ecef)

G_NEWTON = 6.67430e-11  # m³/(kg s²), CODATA 2018

# Legendre polynomials P_n(s) and their first two derivatives, n = 2..4.
_LEGENDRE = {
    2: (lambda s: (3 * s**2 - 1) / 2, lambda s: 3 * s, lambda s: 3.0 + 0 * s),
    3: (lambda s: (5 * s**3 - 3 * s) / 2, lambda s: (15 * s**2 - 3) / 2, lambda s: 15 * s),
    4: (lambda s: (35 * s**4 - 30 * s**2 + 3) / 8, lambda s: (140 * s**3 - 60 * s) / 8,
        lambda s: (420 * s**2 - 60) / 8),
}


def _as_points(r_e):
    """(n, 3) float array, keeping extended precision when the caller uses it."""
    r_e = np.atleast_2d(np.asarray(r_e))
    return r_e.astype(np.result_type(r_e.dtype, np.float64), copy=False)


def _zonal_term(r_e, n):
    """Gradient and Hessian of F_n = r^-(n+1) P_n(z/r) at r_e (m, 3).

    With e = r/|r|, s = z/r and w = ẑ − s e (so that ∇s = w/r):
    ∇F = F_r e + F_s w / r,
    ∇∇F = F_rr eeᵀ + F_rs (ewᵀ + weᵀ)/r + F_ss wwᵀ/r² + F_r (I − eeᵀ)/r
          − F_s (ewᵀ + weᵀ + s (I − eeᵀ))/r².
    """
    r = np.linalg.norm(r_e, axis=-1)
    e = r_e / r[:, None]
    s = e[:, 2]
    w = -s[:, None] * e
    w[:, 2] += 1.0
    p, dp, ddp = (f(s) for f in _LEGENDRE[n])
    rn1 = r ** -(n + 1)
    f_r = -(n + 1) * rn1 / r * p
    f_rr = (n + 1) * (n + 2) * rn1 / r**2 * p
    f_s = rn1 * dp
    f_ss = rn1 * ddp
    f_rs = -(n + 1) * rn1 / r * dp
    grad = f_r[:, None] * e + (f_s / r)[:, None] * w
    ee = e[:, :, None] * e[:, None, :]
    ew = e[:, :, None] * w[:, None, :]
    ew = ew + np.swapaxes(ew, 1, 2)
    ww = w[:, :, None] * w[:, None, :]
    perp = np.eye(3) - ee
    hess = (f_rr[:, None, None] * ee + (f_rs / r)[:, None, None] * ew + (f_ss / r**2)[:, None, None] * ww
            + (f_r / r)[:, None, None] * perp - (f_s / r**2)[:, None, None] * (ew + s[:, None, None] * perp))
    return grad, hess


def _central_difference(r_e, d_e, gm):
    """g'(r + d) − g'(r) of a point mass gm at the origin, for r (n, 3) and offsets
    d (n, s, 3), accurate to rounding of the *difference*: with s = (2 r·d + d·d)/|r|²,
    Δ = −gm/|r|³ [d + (r + d)·expm1(−1.5·log1p(s))]. A plain subtraction of two
    ~10 m/s² values would leave ~1e-15 m/s², i.e. 1e-5 E per pair at L = 0.1 m."""
    r = r_e[:, None, :]
    r2 = np.einsum("ni,ni->n", r_e, r_e)[:, None]
    s = (2.0 * np.einsum("nsi,nsi->ns", np.broadcast_to(r, d_e.shape), d_e)
         + np.einsum("nsi,nsi->ns", d_e, d_e)) / r2
    m = np.expm1(-1.5 * np.log1p(s))[..., None]
    return (-gm / r2 ** 1.5)[..., None] * (d_e + (r + d_e) * m)


def _point_mass(r_e, p_e, gm, hessian=True):
    """Attraction and gradient of a point mass gm [m³/s²] at p_e: g' = −gm d/|d|³."""
    d = r_e - p_e
    dn = np.linalg.norm(d, axis=-1)[:, None]
    g = -gm * d / dn**3
    if not hessian:
        return g, None
    dd = d[:, :, None] * d[:, None, :]  # exactly symmetric: d_i·d_j = d_j·d_i in floating point
    T = gm * (3.0 * dd / dn[:, :, None] ** 5 - np.eye(3) / dn[:, :, None] ** 3)
    return g, T


@dataclass(frozen=True)
class PointMass:
    """A homogeneous spherical Earth (the paper's model): g' = −μ r/|r|³.

    mu: GM [m³/s²]; radius: the sphere's radius [m], the reference surface for
    buried anomalies and the paper's R.
    """
    mu: float = WGS84_GM
    radius: float = 6371e3

    def surface_point(self, lat, lon, h):
        return geodetic_to_ecef(lat, lon, h, a=self.radius, e2=0.0)

    def height(self, x, y, z):
        """Height [m] of the point (x, y, z) [m, E] above the sphere."""
        return math.sqrt(x * x + y * y + z * z) - self.radius

    def gravitation(self, r_e, gradient=True):
        return _point_mass(r_e, np.zeros(3), self.mu, gradient)

    def offset_differences(self, r_e, d_e):
        return _central_difference(r_e, d_e, self.mu)


@dataclass(frozen=True)
class ZonalEarth:
    """An Earth with zonal harmonics J2..J4 (defaults WGS-84 / EGM96):
    U = μ/r [1 − Σ_n J_n (a/r)ⁿ P_n(sin φ_c)]. Buried anomalies are placed
    relative to the WGS-84 ellipsoid."""
    mu: float = WGS84_GM
    a: float = WGS84_A
    J2: float = WGS84_J2
    J3: float = WGS84_J3
    J4: float = WGS84_J4

    def surface_point(self, lat, lon, h):
        return geodetic_to_ecef(lat, lon, h, a=WGS84_A, e2=WGS84_E2)

    def height(self, x, y, z):
        """Height [m] of the point (x, y, z) [m, E] above the WGS-84 ellipsoid."""
        return ecef_to_geodetic_scalar(x, y, z)[2]

    def _harmonics(self, r_e, gradient):
        """The J_n terms alone (≤ 1e-2 m/s²) and, if asked, their gradient."""
        terms = [(n, -self.mu * jn * self.a**n) for n, jn in ((2, self.J2), (3, self.J3), (4, self.J4)) if jn]
        if not gradient:
            # ∇F_n = F_r e + F_s w / r summed over n first: two scalars per point.
            r = np.linalg.norm(r_e, axis=-1)
            e = r_e / r[:, None]
            s = e[:, 2]
            w = -s[:, None] * e
            w[:, 2] += 1.0
            a_r = sum(k * -(n + 1) * r ** -(n + 2) * _LEGENDRE[n][0](s) for n, k in terms)
            a_s = sum(k * r ** -(n + 2) * _LEGENDRE[n][1](s) for n, k in terms)
            return a_r[:, None] * e + a_s[:, None] * w, None
        g, T = np.zeros_like(r_e), np.zeros(r_e.shape + (3,))
        for n, k in terms:
            gn, tn = _zonal_term(r_e, n)
            g, T = g + k * gn, T + k * tn
        return g, T

    def gravitation(self, r_e, gradient=True):
        g, T = _point_mass(r_e, np.zeros(3), self.mu, gradient)
        gh, th = self._harmonics(r_e, gradient)
        return g + gh, None if T is None else T + th

    def offset_differences(self, r_e, d_e):
        # Only the central term needs the careful difference: the J_n terms are small
        # enough that subtracting them directly is exact to ~1e-18 m/s².
        shifted = (r_e[:, None, :] + d_e).reshape(-1, 3)
        gh_shifted = self._harmonics(shifted, False)[0].reshape(d_e.shape)
        return _central_difference(r_e, d_e, self.mu) + gh_shifted - self._harmonics(r_e, False)[0][:, None, :]


@dataclass(frozen=True)
class BuriedMass:
    """A point-mass anomaly [kg] at geodetic lat/lon [deg], depth [m] below the
    base model's reference surface. 5e14 kg at 8 km depth gives tens of E above it."""
    lat_deg: float
    lon_deg: float
    depth: float
    mass: float


@dataclass(frozen=True)
class Prism:
    """A right-rectangular prism of density contrast ``density`` [kg/m³], its top and
    bottom ``top``, ``bottom`` [m] below the base model's reference surface, ``east`` ×
    ``north`` [m] wide, centred under geodetic lat/lon [deg]; its faces are those of the
    local-level frame at that centre (an exact body: the field is Newton's, not a
    flat-Earth one)."""
    lat_deg: float
    lon_deg: float
    east: float
    north: float
    top: float
    bottom: float
    density: float

    def __post_init__(self):
        values = asdict(self).values()
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise ValueError(f"Prism: every value must be a finite number, got {self}")
        if not (self.east > 0 and self.north > 0 and self.bottom > self.top >= 0):
            raise ValueError(f"Prism: need east, north > 0 and bottom > top >= 0 [m], got {self}")

    def frame(self, base):
        """(origin_e (3,) [m], M (3, 3)): the point on ``base``'s reference surface above
        the centre, and the rotation of the prism's east-north-up axes to ECEF."""
        lat0, lon0 = math.radians(self.lat_deg), math.radians(self.lon_deg)
        return base.surface_point(lat0, lon0, 0.0), C_en(lat0, lon0) @ _ENU_TO_NED


#: East-north-up → north-east-down (a permutation and a flip; its own inverse).
_ENU_TO_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def _safe_log(a, b, c):
    """ln(a + √(a² + b² + c²)) without the cancellation for a < 0 (then it is
    ln((b² + c²)/(r − a))); 0 where b = c = 0 and a < 0 (a singular edge whose terms
    cancel in the sum over corners, as in harmonica)."""
    r = np.sqrt(a * a + b * b + c * c)
    bc = b * b + c * c
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(a >= 0, np.log(a + r), np.log(bc / (r - a)))
    return np.where((a < 0) & (bc == 0), 0.0, out)


def _safe_atan(num, den):
    """atan(num/den) in (−π/2, π/2), 0 where den = 0 (the kernel's convention)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den == 0, 0.0, np.arctan(num / np.where(den == 0, 1.0, den)))


def prism_field(prism: Prism, origin_e, M, r_e, gradient=True):
    """Attraction g' (n, 3) [m/s²] and gradient T (n, 3, 3) [s⁻²] (None unless
    ``gradient``) of ``prism`` on ECEF axes at r_e (n, 3), with its ``frame``
    (origin_e, M). Nagy et al. (2000), eqs. 8-12 of the closed form, with x, y, z the
    corner minus the point on the prism's east-north-up axes and r = |(x, y, z)|:

        g_x = −Gρ ⟦y ln(z + r) + z ln(y + r) − x atan(yz/(xr))⟧  (cyclic for y, z),
        T_xx = −Gρ ⟦atan(yz/(xr))⟧,  T_xy = Gρ ⟦ln(z + r)⟧  (cyclic),

    ⟦f⟧ = Σ over the 8 corners of (−1)^(i+j+k+1) f, i, j, k = 1 at the upper bounds."""
    p = (np.asarray(r_e, np.float64) - origin_e) @ M                    # the points, ENU
    bounds = ((-prism.east / 2, prism.east / 2), (-prism.north / 2, prism.north / 2),
              (-prism.bottom, -prism.top))
    n = len(p)
    g = np.zeros((n, 3))
    T = np.zeros((n, 3, 3)) if gradient else None
    for i in (0, 1):
        x = bounds[0][i] - p[:, 0]
        for j in (0, 1):
            y = bounds[1][j] - p[:, 1]
            for k in (0, 1):
                z = bounds[2][k] - p[:, 2]
                sign = 1.0 if (i + j + k) % 2 else -1.0
                r = np.sqrt(x * x + y * y + z * z)
                lx, ly, lz = _safe_log(x, y, z), _safe_log(y, z, x), _safe_log(z, x, y)
                ax, ay, az = _safe_atan(y * z, x * r), _safe_atan(z * x, y * r), _safe_atan(x * y, z * r)
                g[:, 0] -= sign * (y * lz + z * ly - x * ax)
                g[:, 1] -= sign * (z * lx + x * lz - y * ay)
                g[:, 2] -= sign * (x * ly + y * lx - z * az)
                if gradient:
                    T[:, 0, 0] -= sign * ax
                    T[:, 1, 1] -= sign * ay
                    T[:, 2, 2] -= sign * az
                    T[:, 0, 1] += sign * lz
                    T[:, 0, 2] += sign * ly
                    T[:, 1, 2] += sign * lx
    k = G_NEWTON * prism.density
    g = k * g @ M.T
    if gradient:
        T[:, 1, 0], T[:, 2, 0], T[:, 2, 1] = T[:, 0, 1], T[:, 0, 2], T[:, 1, 2]
        T = k * np.einsum("ij,njk,lk->nil", M, T, M)
        T = 0.5 * (T + np.swapaxes(T, 1, 2))          # exactly symmetric, as _point_mass's
    return g, T


@dataclass(frozen=True)
class GravityField:
    """An Earth model plus buried anomalies (point masses, prisms), rotating at
    omega_e [rad/s] about z_E."""
    base: PointMass | ZonalEarth = ZonalEarth()
    anomalies: tuple[BuriedMass, ...] = ()
    omega_e: float = OMEGA_E
    prisms: tuple[Prism, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "anomalies", tuple(self.anomalies))
        object.__setattr__(self, "prisms", tuple(self.prisms))
        centres = [self.base.surface_point(np.radians(m.lat_deg), np.radians(m.lon_deg), -m.depth)
                   for m in self.anomalies]
        object.__setattr__(self, "_centres", centres)
        object.__setattr__(self, "_frames", [p.frame(self.base) for p in self.prisms])

    def gravitation(self, r_e, gradient=True):
        """g'_e (n, 3) [m/s²] and T_e (n, 3, 3) [s⁻²] (None unless `gradient`) at r_e (n, 3) [m]."""
        r_e = _as_points(r_e)
        g, T = self.base.gravitation(r_e, gradient)
        for m, c in zip(self.anomalies, self._centres):
            gm, tm = _point_mass(r_e, c, G_NEWTON * m.mass, gradient)
            g = g + gm
            T = None if T is None else T + tm
        for p, (origin, M) in zip(self.prisms, self._frames):
            gp, tp = prism_field(p, origin, M, r_e, gradient)
            g = g + gp
            T = None if T is None else T + tp
        return g, T

    def offset_differences(self, r_e, d_e):
        """g'(r + d) − g'(r) (n, s, 3) [m/s²] for points r_e (n, 3) and offsets d_e
        (n, s, 3) [m], accurate to rounding of the difference (the gradiometer's
        pair differences are ~1e-7 of the readings)."""
        r_e, d_e = _as_points(r_e), np.asarray(d_e, float)
        diff = self.base.offset_differences(r_e, d_e)
        for m, c in zip(self.anomalies, self._centres):
            gm = G_NEWTON * m.mass   # anomalies are ≤ 1e-3 m/s²: a plain difference is exact enough
            diff = diff + (_point_mass((r_e[:, None, :] + d_e).reshape(-1, 3), c, gm, False)[0].reshape(d_e.shape)
                           - _point_mass(r_e, c, gm, False)[0][:, None, :])
        if self.prisms:                 # ≤ 1e-3 m/s² too: a plain difference
            shifted = (r_e[:, None, :] + d_e).reshape(-1, 3)
            for p, (origin, M) in zip(self.prisms, self._frames):
                diff = diff + (prism_field(p, origin, M, shifted, False)[0].reshape(d_e.shape)
                               - prism_field(p, origin, M, r_e, False)[0][:, None, :])
        return diff

    def gravity(self, r_e, gradient=True):
        """g_e = g' − ω_e×(ω_e×r) (eq. 3) and G_e = T − Ω'² (eq. 5; None unless
        `gradient`) at r_e (n, 3)."""
        r_e = _as_points(r_e)
        g, T = self.gravitation(r_e, gradient)
        w2 = self.omega_e**2
        # −ω×(ω×r) with ω = ω_e ẑ is ω_e² (x, y, 0); −Ω'² = ω_e² diag(1, 1, 0).
        g = g + w2 * np.stack([r_e[:, 0], r_e[:, 1], np.zeros(len(r_e))], -1)
        return g, None if T is None else T + w2 * np.diag([1.0, 1.0, 0.0])
