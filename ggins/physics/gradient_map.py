"""A map of the gravity gradient: a synthetic anomalous field, sampled on a grid, in a file.

The map-matching measurement (``ggins.nav.measurements.GradientMapMatch``) compares the
gradient the gradiometer measures with this map. Four pieces, one concept:

- **The field.** ``AnomalyField``: buried point masses (``ggins.physics.gravity.BuriedMass``)
  plus right-rectangular prisms of density contrast (``ggins.physics.gravity.Prism``), over a
  normal Earth (``ZonalEarth``): the truth's own bodies, computed by the truth's own code.
  Its anomalous gradient ΔT = T − T_normal is resolved on the local-level NED axes of
  each point (``ggins.physics.earth.C_en``), as six components ``COMPONENTS``.
- **The grid.** ``GradientMap``: ΔT sampled on a geodetic (lat, lon) grid at one or more
  ellipsoidal heights (``sample``), with the map-error model it carries (``MapError``).
- **Interpolation.** ``GradientMap.tensor``: the full T (normal + anomaly) on NED axes
  and its gradient ∂T/∂(n, e, d) [s⁻²/m], bicubic splines in (lat, lon); in height a
  cubic Hermite between grid heights whose vertical derivatives come from the map itself
  (T's third derivatives are symmetric: ∂T_ij/∂d = ∂T_id/∂j), so a single height is
  extrapolated to second order (∂²T/∂d² = −∇²_h T, Laplace) within
  ``single_height_band``.
- **The file.** NetCDF through xarray (``to_netcdf`` / ``load``), CF-style units and axes,
  the field's provenance as JSON; ``load`` refuses a bad map with a one-line message.

The prisms are the closed form of ``ggins.physics.gravity.prism_field`` (numpy). The tests
check it against harmonica's ``prism_gravity``, an independent implementation, whose
coordinates are (easting, northing, upward) but whose g_z and mixed components g_ez,
g_nz are taken downward: they are T_dd, T_ed and T_nd of NED axes as they stand.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ggins.physics.earth import C_en, WGS84_A, WGS84_E2, ecef_to_geodetic, geodetic_to_ecef
from ggins.physics.gravity import (G_NEWTON, BuriedMass, GravityField, Prism, ZonalEarth,  # noqa: F401
                                   _point_mass, prism_field)

EOTVOS = 1e-9                                   # 1 E [s⁻²]
#: T on local-level NED axes, the order of every component vector here.
COMPONENTS = ("nn", "ne", "nd", "ee", "ed", "dd")
_INDEX = {"n": 0, "e": 1, "d": 2}
_PAIRS = tuple((_INDEX[c[0]], _INDEX[c[1]]) for c in COMPONENTS)
#: A map whose |ΔT| exceeds this anywhere is refused: no crustal anomaly at flight
#: height comes near it (a 5e14 kg mass at 1 km gives ~70,000 E only at its centre).
MAX_ANOMALY = 1e5 * EOTVOS
#: The trace ΔT_nn + ΔT_ee + ΔT_dd is zero outside the masses (Laplace); a map off by
#: more than this (plus 1e-6 of its largest value) is not a gravity gradient, e.g. one
#: with a flipped sign of T_dd.
TRACE_TOLERANCE = 1e-3 * EOTVOS
FILE_VERSION = 1
#: χ²(3) 99 % quantile: a map slope whose q (``GradientMap.signal_slope``) is below it is
#: explained by the map's white error at 99 %.
SLOPE_SIGNIFICANCE = 11.345


def components(T):
    """The six components (…, 6) of symmetric tensors T (…, 3, 3), ``COMPONENTS`` order."""
    T = np.asarray(T)
    return np.stack([T[..., i, j] for i, j in _PAIRS], -1)


def tensor(c):
    """Symmetric tensors (…, 3, 3) from components (…, 6): the inverse of ``components``."""
    c = np.asarray(c)
    T = np.empty(c.shape[:-1] + (3, 3), c.dtype)
    for k, (i, j) in enumerate(_PAIRS):
        T[..., i, j] = T[..., j, i] = c[..., k]
    return T


def radii(lat):
    """Meridian and prime-vertical radii of curvature (M, N) [m] at geodetic lat [rad]."""
    w2 = 1.0 - WGS84_E2 * np.sin(lat) ** 2
    return WGS84_A * (1.0 - WGS84_E2) / w2**1.5, WGS84_A / np.sqrt(w2)


# ----------------------------------------------------------------------------- field
@dataclass(frozen=True)
class AnomalyField:
    """Buried masses and prisms over a normal Earth ``base``: the anomalous gradient."""
    masses: tuple[BuriedMass, ...] = ()
    prisms: tuple[Prism, ...] = ()
    base: ZonalEarth = ZonalEarth()

    def __post_init__(self):
        object.__setattr__(self, "masses", tuple(self.masses))
        object.__setattr__(self, "prisms", tuple(self.prisms))

    @classmethod
    def of(cls, gravity: GravityField) -> AnomalyField:
        """The anomalies of a truth's GravityField (a scenario's ``[earth]``): its buried
        masses and prisms over its base, which must be a ZonalEarth (the map's normal
        field)."""
        if not isinstance(gravity.base, ZonalEarth):
            raise ValueError(f"AnomalyField.of: the map's normal field is a ZonalEarth, "
                             f"got a {type(gravity.base).__name__}")
        return cls(masses=gravity.anomalies, prisms=gravity.prisms, base=gravity.base)

    def anomaly(self, lat, lon, h):
        """ΔT (n, 6) [s⁻²] on the NED axes of each point, at geodetic lat, lon [rad], h [m]."""
        lat, lon, h = (np.atleast_1d(np.asarray(v, float)) for v in np.broadcast_arrays(lat, lon, h))
        r_e = geodetic_to_ecef(lat, lon, h)
        C = C_en(lat, lon)                                               # (n, 3, 3) N → E
        T_e = np.zeros((len(lat), 3, 3))
        for m in self.masses:
            centre = self.base.surface_point(np.radians(m.lat_deg), np.radians(m.lon_deg), -m.depth)
            T_e += _point_mass(r_e, centre, G_NEWTON * m.mass)[1]
        T_n = np.einsum("nji,njk,nkl->nil", C, T_e, C)                   # C_ne T_e C_en
        for p in self.prisms:
            T_n += self._prism(p, r_e, C)
        return components(T_n)

    def _prism(self, p, r_e, C):
        """ΔT (n, 3, 3) of one prism on the points' NED axes (C: their C_en)."""
        origin, M = p.frame(self.base)
        return np.einsum("nji,njk,nkl->nil", C, prism_field(p, origin, M, r_e)[1], C)

    def provenance(self) -> dict:
        return {"masses": [asdict(m) for m in self.masses],
                "prisms": [asdict(p) for p in self.prisms],
                "base": {"model": type(self.base).__name__, **asdict(self.base)}}


# ------------------------------------------------------------------------ map errors
@dataclass(frozen=True)
class MapError:
    """The map's error model: white σ ``white`` [s⁻²] per grid node and component, plus a
    correlated part of σ ``correlated`` [s⁻²] with correlation length ``length`` [m]
    (exponential, separable along north and east: along any grid line a first-order
    Gauss–Markov process, as MagNav models its map error, with τ = length / speed
    along track). Both are traceless, as the map is (Laplace): ΔT_dd's error is
    −(nn + ee)'s."""
    white: float = 0.0
    correlated: float = 0.0
    length: float = 5000.0

    def __post_init__(self):
        if not (self.white >= 0 and self.correlated >= 0 and self.length > 0
                and all(map(math.isfinite, (self.white, self.correlated, self.length)))):
            raise ValueError(f"MapError: need σ >= 0 [s⁻²] and length > 0 [m], got {self}")

    def along_track(self, speed):
        """(σ [s⁻²], τ [s]) of the correlated error seen at ``speed`` [m/s] along a grid
        line: the parameters of ``ggins.nav.kalman.gauss_markov``."""
        return self.correlated, self.length / speed

    def draw(self, shape, spacing, rng):
        """An error field (…, n_lat, n_lon, 6) [s⁻²] for grid ``shape`` (…, n_lat, n_lon)
        with node spacing (north, east) [m]: white plus AR(1) along both grid axes
        (the exact discretisation of the exponential correlation)."""
        e = np.zeros(tuple(shape) + (6,))
        if self.correlated > 0:
            c = rng.standard_normal(e.shape)
            for axis, step in ((-3, spacing[0]), (-2, spacing[1])):
                a = math.exp(-step / self.length)
                c = np.moveaxis(c, axis, 0)
                for i in range(1, len(c)):                               # stationary AR(1)
                    c[i] = a * c[i - 1] + math.sqrt(1 - a * a) * c[i]
                c = np.moveaxis(c, 0, axis)
            e += self.correlated * c
        if self.white > 0:
            e += self.white * rng.standard_normal(e.shape)
        e[..., 5] = -(e[..., 0] + e[..., 3])
        return e


@dataclass(frozen=True)
class SeenError:
    """The map's white node error as a filter sees it along a straight track: sampled
    every ``step`` [m] through the map's own interpolation (``seen_white_error``).
    sigma (6,) [s⁻²]: its steady σ per component (``COMPONENTS`` order), averaged over
    where the samples fall in a grid cell and over headings; rho (n_lags, 6): its
    autocorrelation at lags 0, 1, … samples, per component."""
    step: float
    sigma: np.ndarray
    rho: np.ndarray

    def of(self, components=("nn", "ne", "nd", "ee", "ed")):
        """(σ [s⁻²], ρ (n_lags,)) over ``components``: the RMS σ and the mean ρ."""
        pick = [COMPONENTS.index(c) for c in components]
        return float(np.sqrt(np.mean(self.sigma[pick] ** 2))), self.rho[:, pick].mean(1)

    def first_order(self, components=("nn", "ne", "nd", "ee", "ed")):
        """(σ [s⁻²], a, misfit): the first-order Gauss–Markov sequence, x_k+1 = a x_k + w,
        that has the same variance and the same sum of its autocorrelation over all
        lags, S = 1 + 2 Σ_k≥1 ρ_k = (1 + a)/(1 − a), as the seen error, over
        ``components`` (RMS σ, mean ρ). S sets the zero-frequency power of the sampled
        error, which is what a filter averaging many updates meets; a single sample
        keeps its variance. misfit: the largest |ρ_k − a^k|, how far the shapes differ.
        a = 0 (white) when the correlations sum to nothing or less."""
        sigma, rho = self.of(components)
        S = 1.0 + 2.0 * float(rho[1:].sum())
        a = max(0.0, (S - 1.0) / (S + 1.0))
        misfit = float(np.max(np.abs(rho - a ** np.arange(len(rho)))))
        return sigma, a, misfit


def seen_white_error(spacing, heights, flight_heights, step, lat_deg=45.0, lags=12,
                     tracks=16, window=3) -> SeenError:
    """The white map error of σ = 1 per node and component (``MapError.draw``: dd is
    −(nn + ee)) as the map's interpolation (``GradientMap.anomaly_values``: bicubic
    splines in (lat, lon), the cubic Hermite in height) spreads it, sampled every
    ``step`` [m] along straight tracks at ``flight_heights`` [m] of a map with nodes
    ``spacing`` [m] apart at ``heights`` [m]; scale by the map's white σ.

    By its cardinal weights, not by drawing maps: the interpolation is linear in the
    node values, so the error at p is Σ_j g(p − x_j) ξ_j, with g the interpolated
    map of a unit value at one node (one such map per height and independent
    component, ξ independent), and its covariance between p and q is
    Σ_j g(p − x_j) g(q − x_j)ᵀ, summed over the nodes within ``window`` of p (the
    cubic spline's cardinal weights fall as (2 − √3)^k = 0.27^k per node). Averaged
    over ``tracks`` start points in a cell and headings (a Halton sequence)."""
    heights = np.atleast_1d(np.asarray(heights, float))
    flight_heights = np.atleast_1d(np.asarray(flight_heights, float))
    if not (spacing > 0 and step > 0 and lags >= 1 and tracks >= 1 and window >= 1):
        raise ValueError("seen_white_error: need spacing > 0, step > 0 [m], lags, tracks, "
                         "window >= 1")
    impulses, centre, per_metre, nodes = _impulses(spacing, heights, lat_deg,
                                                   window + int(math.ceil(lags * step / spacing)) + 4,
                                                   window)
    cov = np.zeros((lags + 1, 6))
    for t in range(tracks):
        u, w, f = _halton(t + 1, 2), _halton(t + 1, 3), _halton(t + 1, 5)
        start = np.array([u, w]) * spacing                         # within a cell
        heading = f * math.pi / 4                                  # the grid's symmetry
        along = np.arange(lags + 1)[:, None] * step * np.array([math.cos(heading), math.sin(heading)])
        p = start + along                                          # (L, 2)
        rel = p[:, None, :] - nodes[None, :, :] - np.round(start / spacing) * spacing
        la = centre[0] + rel[..., 0] * per_metre[0]
        lo = centre[1] + rel[..., 1] * per_metre[1]
        for hf in flight_heights:
            for imp in impulses:
                g = imp.anomaly_values(la.ravel(), lo.ravel(), np.full(la.size, hf))
                g = g.reshape(la.shape + (6,)) / EOTVOS           # (L, J, 6)
                cov += np.einsum("jc,ljc->lc", g[0], g)
    cov /= tracks * len(flight_heights)
    return SeenError(float(step), np.sqrt(cov[0]), cov / cov[0])


def _impulses(spacing, heights, lat_deg, reach, window):
    """The interpolated maps of a unit (1 E) value at one node, one per map height and
    independent component (dd = −(nn + ee), as ``MapError.draw``), on a grid reaching
    ``reach`` nodes either side of that node; its (lat, lon) [rad], d(rad)/dm along
    north and east, and the offsets (N, E) [m] of the nodes within ``window``."""
    lat, lon = grid(lat_deg, 0.0, 2 * reach * spacing, spacing)
    centre = np.array([math.radians(lat[reach]), math.radians(lon[reach])])
    impulses = []
    for i in range(len(heights)):
        for k in (0, 1, 2, 3, 4):
            v = np.zeros((len(heights), len(lat), len(lon), 6))
            v[i, reach, reach, k] = EOTVOS
            if k in (0, 3):
                v[i, reach, reach, 5] = -EOTVOS
            impulses.append(GradientMap(lat, lon, heights, v))
    M, N = radii(centre[0])
    per_metre = np.array([1.0 / M, 1.0 / (N * math.cos(centre[0]))])
    j = np.arange(-window, window + 1) * spacing
    nodes = np.stack(np.meshgrid(j, j, indexing="ij"), -1).reshape(-1, 2)   # (J, 2) N, E
    return impulses, centre, per_metre, nodes


def white_slope_sigma(spacing, heights, at_heights, lat_deg=45.0, points=8, window=3,
                      delta=1.0):
    """σ (len(at_heights), 3, 6) [per unit node error, per m] of the slope ∂ε/∂(n, e, d)
    of the map's white node error of σ = 1 (dd = −(nn + ee)) through the map's
    interpolation, at the heights ``at_heights`` [m] of a map with nodes ``spacing``
    [m] apart at ``heights`` [m]: by the cardinal weights as ``seen_white_error``,
    Σ_j (∂g(p − x_j))², the derivatives by central differences over ±``delta`` [m],
    averaged over ``points`` positions in a cell (a Halton sequence). Scale by the
    map's white σ. This is the slope a filter would take for the field's if it used
    the map's gradient as it stands (``GradientMap.signal_slope``)."""
    heights = np.atleast_1d(np.asarray(heights, float))
    impulses, centre, per_metre, nodes = _impulses(spacing, heights, lat_deg, window + 4, window)
    out = np.zeros((len(at_heights), 3, 6))
    for t in range(points):
        p = np.array([_halton(t + 1, 2), _halton(t + 1, 3)]) * spacing - nodes     # (J, 2)
        steps = np.array([[delta, 0.0, 0.0], [0.0, delta, 0.0], [0.0, 0.0, -delta]])  # n, e, d
        for a, h in enumerate(at_heights):
            for imp in impulses:
                for axis, d in enumerate(steps):
                    val = []
                    for sign in (1.0, -1.0):
                        q = p + sign * d[:2]
                        val.append(imp.anomaly_values(centre[0] + q[:, 0] * per_metre[0],
                                                      centre[1] + q[:, 1] * per_metre[1],
                                                      np.full(len(q), h - sign * d[2])))
                    g = (val[0] - val[1]) / (2 * delta) / EOTVOS            # (J, 6)
                    out[a, axis] += np.sum(g * g, 0)
    return np.sqrt(out / points)


def _halton(i, base):
    """The i-th element of the van der Corput sequence in ``base``, in [0, 1)."""
    x, f = 0.0, 1.0 / base
    while i > 0:
        i, r = divmod(i, base)
        x += r * f
        f /= base
    return x


# ------------------------------------------------------------------------------ map
@dataclass(frozen=True)
class GradientMap:
    """ΔT (n_h, n_lat, n_lon, 6) [s⁻²] on NED axes at the nodes lat × lon [deg, ascending,
    uniform] and heights [m, ascending], over the normal field ``base``; ``error``: the
    map-error model it was made with (its white σ enters the measurement's R);
    ``provenance``: where the values come from (JSON-able); ``single_height_band`` [m]:
    how far from a single-height map's height it may be used."""
    lat: np.ndarray
    lon: np.ndarray
    height: np.ndarray
    values: np.ndarray
    error: MapError = MapError()
    base: ZonalEarth = ZonalEarth()
    provenance: dict = field(default_factory=dict)
    single_height_band: float = 100.0

    def __post_init__(self):
        problem = _problem(self.lat, self.lon, self.height, self.values)
        if problem:
            raise ValueError(f"GradientMap: {problem}")
        object.__setattr__(self, "_splines", _splines(self.lat, self.lon, self.values))

    @staticmethod
    def _per_metre(lat, h):
        """d(deg)/dm along north and east at geodetic lat [rad], height h [m]."""
        M, N = radii(lat)
        return math.degrees(1.0 / (M + h)), math.degrees(1.0 / ((N + h) * math.cos(lat)))

    @property
    def spacing(self):
        """Node spacing (north, east) [m] at the map's centre."""
        kn, ke = self._per_metre(math.radians(float(np.mean(self.lat))), float(np.mean(self.height)))
        return float(self.lat[1] - self.lat[0]) / kn, float(self.lon[1] - self.lon[0]) / ke

    def outside(self, lat, lon, h) -> str | None:
        """None inside the map (geodetic lat, lon [rad], h [m]), else why it cannot be used."""
        la, lo = math.degrees(lat), math.degrees(lon)
        if not (self.lat[0] <= la <= self.lat[-1] and self.lon[0] <= lo <= self.lon[-1]):
            return (f"({la:.6f}°, {lo:.6f}°) is outside the map's [{self.lat[0]}, {self.lat[-1]}]° N "
                    f"× [{self.lon[0]}, {self.lon[-1]}]° E")
        band = self.single_height_band if len(self.height) == 1 else 0.0
        if not self.height[0] - band <= h <= self.height[-1] + band:
            return f"height {h:.1f} m is outside the map's [{self.height[0] - band}, {self.height[-1] + band}] m"
        return None

    def _level(self, i, la, lo, per_metre):
        """ΔT (6,) at grid height i, its derivatives along n, e, d (each (6,)), those of
        ∂ΔT/∂d along n and e (for the Hermite in height), and its horizontal Laplacian
        (= −∂²ΔT/∂d²: every component of T is harmonic)."""
        kn, ke = per_metre
        ev = lambda dx, dy: np.array([s(la, lo, dx=dx, dy=dy, grid=False)  # noqa: E731
                                      for s in self._splines[i]]) * kn**dx * ke**dy
        dn, de, dnn, dne, dee = ev(1, 0), ev(0, 1), ev(2, 0), ev(1, 1), ev(0, 2)
        return (ev(0, 0), dn, de, _vertical(dn, de),
                _vertical(dnn, dne), _vertical(dne, dee), dnn + dee)

    def anomaly(self, lat, lon, h):
        """(ΔT (6,), ∂ΔT/∂(n, e, d) (6, 3) [s⁻²/m]) at geodetic lat, lon [rad], h [m]
        (inside the map: see ``outside``)."""
        la, lo = math.degrees(lat), math.degrees(lon)
        hs = self.height
        k = self._per_metre(lat, h)
        if len(hs) == 1:                 # second order in Δd = −(h − h₀), ∂²/∂d² = −lap
            v, dn, de, dd, ddn, dde, lap = self._level(0, la, lo, k)
            dz = h - hs[0]
            return (v - dd * dz - 0.5 * lap * dz * dz,
                    np.column_stack([dn - ddn * dz, de - dde * dz, dd + lap * dz]))
        i = int(np.clip(np.searchsorted(hs, h) - 1, 0, len(hs) - 2))
        lo_, hi_ = self._level(i, la, lo, k), self._level(i + 1, la, lo, k)
        step = hs[i + 1] - hs[i]
        s = (h - hs[i]) / step
        # cubic Hermite in h on the values and their ∂/∂h = −∂/∂d, and its s-derivative
        b = (2*s**3 - 3*s**2 + 1, s**3 - 2*s**2 + s, -2*s**3 + 3*s**2, s**3 - s**2)
        db = (6*s**2 - 6*s, 3*s**2 - 4*s + 1, -6*s**2 + 6*s, 3*s**2 - 2*s)

        def hermite(w, value, slope):                     # slope: index of the ∂/∂d term
            return (w[0] * lo_[value] - w[1] * step * lo_[slope]
                    + w[2] * hi_[value] - w[3] * step * hi_[slope])
        v = hermite(b, 0, 3)
        dv_dh = hermite(db, 0, 3) / step
        return v, np.column_stack([hermite(b, 1, 4), hermite(b, 2, 5), -dv_dh])

    def anomaly_values(self, lat, lon, h):
        """ΔT (n, 6) [s⁻²] at arrays of geodetic lat, lon [rad], h [m] inside the map:
        ``anomaly``'s interpolation, vectorised, without its derivative (for searches
        over many points, ``ggins.nav.acquisition``)."""
        lat, lon, h = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, float)) for v in (lat, lon, h)))
        la, lo = np.degrees(lat), np.degrees(lon)
        M, N = radii(lat)
        kn, ke = np.degrees(1.0 / (M + h)), np.degrees(1.0 / ((N + h) * np.cos(lat)))

        def level(i):                     # (value, ∂/∂d, horizontal Laplacian), each (6, n)
            ev = lambda dx, dy: np.array([s(la, lo, dx=dx, dy=dy, grid=False)  # noqa: E731
                                          for s in self._splines[i]]) * kn**dx * ke**dy
            dn, de = ev(1, 0), ev(0, 1)
            return ev(0, 0), _vertical(dn, de), ev(2, 0) + ev(0, 2)
        hs = self.height
        if len(hs) == 1:
            v, dd, lap = level(0)
            dz = h - hs[0]
            return (v - dd * dz - 0.5 * lap * dz * dz).T
        out = np.empty((len(h), 6))
        i_of = np.clip(np.searchsorted(hs, h) - 1, 0, len(hs) - 2)
        for i in np.unique(i_of):
            (v0, d0, _), (v1, d1, _) = level(i), level(i + 1)
            step = hs[i + 1] - hs[i]
            s_ = (h - hs[i]) / step
            b = (2*s_**3 - 3*s_**2 + 1, s_**3 - 2*s_**2 + s_, -2*s_**3 + 3*s_**2, s_**3 - s_**2)
            v = b[0] * v0 - b[1] * step * d0 + b[2] * v1 - b[3] * step * d1
            out[i_of == i] = v.T[i_of == i]
        return out

    def slope_noise(self, h):
        """σ (3, 6) [s⁻²/m] of the slope ∂ε/∂(n, e, d) of the map's white error at height
        h [m] (``white_slope_sigma``, tabulated once per map over its heights and
        interpolated linearly in h); zeros for a map without white error."""
        if self.error.white == 0:
            return np.zeros((3, 6))
        table = self.__dict__.get("_slope_table")
        if table is None:
            hs = self.height
            at = (np.linspace(hs[0], hs[-1], 4 * (len(hs) - 1) + 1) if len(hs) > 1
                  else hs[0] + np.array([-1.0, 0.0, 1.0]) * self.single_height_band)
            sn, se = self.spacing
            table = (at, self.error.white * white_slope_sigma(0.5 * (sn + se), hs, at,
                                                              float(np.mean(self.lat))))
            object.__setattr__(self, "_slope_table", table)
        at, sig = table
        i = int(np.clip(np.searchsorted(at, h) - 1, 0, len(at) - 2))
        w = float(np.clip((h - at[i]) / (at[i + 1] - at[i]), 0.0, 1.0))
        return (1 - w) * sig[i] + w * sig[i + 1]

    def signal_slope(self, lat, lon, h):
        """(ΔT (6,), the field's slope ∂ΔT/∂(n, e, d) (6, 3) [s⁻²/m] as far as the map can
        tell it from its white error's): the spline's slope g of each component, shrunk
        as g · √max(0, 1 − c/q), q = Σ_axes (g/σ_∇)² (σ_∇: ``slope_noise``), which is
        χ²(3) where g is the white error's alone; c = its 99 % quantile
        (``SLOPE_SIGNIFICANCE``): a slope the map's error explains at 99 % is taken as
        none. Over a rough region (|g| ≈ 0.03 E/m against σ_∇ ≈ 2e-4 E/m horizontally
        for a 0.1 E map at 500 m; q ≈ 10⁴) the factor is 1; over a flat one the
        spline's slope is its error's, and a filter taking it for the field's finds
        position where there is none (docs/mapnav.md, "The slope of the map's error")."""
        v, g = self.anomaly(lat, lon, h)
        sigma = self.slope_noise(h).T                                          # (6, 3)
        if not np.all(sigma > 0):
            return v, g
        q = np.sum((g / sigma) ** 2, 1)               # χ²(3) per component if g were noise
        w = np.sqrt(np.clip(1.0 - SLOPE_SIGNIFICANCE / np.where(q > 0, q, 1e-300), 0.0, 1.0))
        return v, g * w[:, None]

    def tensor(self, lat, lon, h, slope="map"):
        """(T (6,), ∂T/∂(n, e, d) (6, 3)): the full gradient (normal + anomaly) on NED axes
        at geodetic lat, lon [rad], h [m], and its derivative as a field of NED components.
        ``slope="signal"``: the anomaly's derivative as ``signal_slope`` gives it."""
        if slope not in ("map", "signal"):
            raise ValueError(f"GradientMap.tensor: slope must be 'map' or 'signal', got {slope!r}")
        val, grad = (self.signal_slope if slope == "signal" else self.anomaly)(lat, lon, h)
        normal, dnormal = normal_tensor(self.base, lat, lon, h)
        return val + normal, grad + dnormal

    # ---------------------------------------------------------------------- file
    def to_netcdf(self, path):
        """Write the map as NetCDF (engine h5netcdf): components in E, CF axes."""
        import xarray as xr

        dims = ("height", "lat", "lon")
        data = {f"T_{c}": (dims, self.values[..., k] / EOTVOS,
                           {"units": "E", "long_name": f"anomalous gravity gradient T_{c}, local-level NED axes"})
                for k, c in enumerate(COMPONENTS)}
        ds = xr.Dataset(
            data,
            coords={"height": ("height", self.height, {"units": "m", "standard_name": "height_above_reference_ellipsoid"}),
                    "lat": ("lat", self.lat, {"units": "degrees_north", "standard_name": "latitude"}),
                    "lon": ("lon", self.lon, {"units": "degrees_east", "standard_name": "longitude"})},
            attrs={"title": "ggins gravity-gradient anomaly map", "Conventions": "CF-1.8",
                   "ggins_map_version": FILE_VERSION,
                   "frame": "local-level north-east-down, geodetic WGS-84; T = normal + anomaly",
                   "normal_field": json.dumps({"model": type(self.base).__name__, **asdict(self.base)}),
                   "map_error": json.dumps(asdict(self.error)), "map_error_units": "s-2, s-2, m",
                   "single_height_band_m": self.single_height_band,
                   "provenance": json.dumps(self.provenance)})
        ds.to_netcdf(path, engine="h5netcdf")


def _vertical(dn, de):
    """∂ΔT/∂d (6,) from ∂ΔT/∂n and ∂ΔT/∂e: T's third derivatives are symmetric
    (T = ∇∇U), so ∂T_nn/∂d = ∂T_nd/∂n, ∂T_ne/∂d = ∂T_nd/∂e, ∂T_nd/∂d = ∂T_dd/∂n,
    ∂T_ee/∂d = ∂T_ed/∂e, ∂T_ed/∂d = ∂T_dd/∂e and, with Laplace,
    ∂T_dd/∂d = −(∂T_nd/∂n + ∂T_ed/∂e)."""
    return np.array([dn[2], de[2], dn[5], de[4], de[5], -(dn[2] + de[4])])


def _uniform(x):
    step = np.diff(x)
    return bool(np.all(step > 0) and np.allclose(step, step[0], rtol=1e-6, atol=0))


def _problem(lat, lon, height, values) -> str | None:
    """Why (lat, lon, height, values) is not a usable map, or None."""
    lat, lon, height, values = (np.asarray(v, float) for v in (lat, lon, height, values))
    if lat.ndim != 1 or lon.ndim != 1 or height.ndim != 1 or len(height) < 1:
        return "lat, lon and height must be 1-D axes"
    if values.shape != (len(height), len(lat), len(lon), 6):
        return (f"values have shape {values.shape}, expected (height, lat, lon, 6) = "
                f"{(len(height), len(lat), len(lon), 6)}")
    if len(lat) < 4 or len(lon) < 4:
        return f"a bicubic map needs at least 4 × 4 nodes, got {len(lat)} × {len(lon)}"
    for name, axis, lo, hi in (("lat", lat, -89.0, 89.0), ("lon", lon, -180.0, 360.0),
                               ("height", height, -11000.0, 1e5)):
        if not np.all(np.isfinite(axis)):
            return f"axis {name} has non-finite values"
        if not (lo <= axis.min() and axis.max() <= hi):
            return f"axis {name} spans [{axis.min()}, {axis.max()}], outside [{lo}, {hi}]"
    for name, axis in (("lat", lat), ("lon", lon)):
        if not _uniform(axis):
            return f"axis {name} must be strictly ascending with a uniform step"
    if len(height) > 1 and not np.all(np.diff(height) > 0):
        return "axis height must be strictly ascending"
    bad = ~np.isfinite(values)
    if bad.any():
        k, i, j, c = np.argwhere(bad)[0]
        return (f"{int(bad.sum())} non-finite values, the first T_{COMPONENTS[c]} at "
                f"height {height[k]} m, lat {lat[i]}°, lon {lon[j]}°")
    peak = float(np.abs(values).max())
    if peak > MAX_ANOMALY:
        return f"|ΔT| reaches {peak / EOTVOS:.4g} E, beyond {MAX_ANOMALY / EOTVOS:.0f} E: wrong units?"
    trace = np.abs(values[..., 0] + values[..., 3] + values[..., 5]).max()
    if trace > TRACE_TOLERANCE + 1e-6 * peak:
        return (f"T_nn + T_ee + T_dd reaches {trace / EOTVOS:.4g} E; a gravity gradient is "
                "traceless outside the masses (a flipped sign of T_dd?)")
    return None


def _splines(lat, lon, values):
    """Interpolating bicubic splines [height][component] over (lat, lon) [deg]."""
    from scipy.interpolate import RectBivariateSpline

    return [[RectBivariateSpline(lat, lon, level[..., k], kx=3, ky=3, s=0) for k in range(6)]
            for level in values]


def normal_tensor(base, lat, lon, h, step=10.0):
    """(T (6,), ∂T/∂(n, e, d) (6, 3)) of the normal field on NED axes; the derivative by
    central differences over ±``step`` [m] (T ≈ 3e-6 s⁻² changes by ~1e-11 s⁻² over
    them, so rounding leaves ~1e-10 of it), all seven points in one call."""
    offsets = np.vstack([np.zeros(3), step * np.eye(3), -step * np.eye(3)])
    r_e = geodetic_to_ecef(lat, lon, h) + offsets @ C_en(lat, lon).T
    C = C_en(*ecef_to_geodetic(r_e)[:2])
    c = components(np.einsum("nji,njk,nkl->nil", C, base.gravitation(r_e)[1], C))
    return c[0], (c[1:4] - c[4:7]).T / (2 * step)


# ----------------------------------------------------------------------- making maps
def grid(lat0, lon0, extent, spacing):
    """Geodetic axes (lat, lon) [deg] of a square region ``extent`` [m] wide centred at
    lat0, lon0 [deg], with nodes ``spacing`` [m] apart at its centre."""
    M, N = radii(math.radians(lat0))
    n = int(round(extent / spacing)) + 1
    offsets = (np.arange(n) - (n - 1) / 2) * spacing
    return (lat0 + np.degrees(offsets / M),
            lon0 + np.degrees(offsets / (N * math.cos(math.radians(lat0)))))


def sample(field_, lat, lon, heights, error=MapError(), rng=None, **kwargs) -> GradientMap:
    """The map of ``field_`` (an AnomalyField) at the nodes lat × lon [deg] and heights [m],
    with the errors of ``error`` drawn from ``rng`` (numpy Generator) added."""
    lat, lon, heights = (np.atleast_1d(np.asarray(v, float)) for v in (lat, lon, heights))
    H, LA, LO = np.meshgrid(heights, np.radians(lat), np.radians(lon), indexing="ij")
    values = field_.anomaly(LA.ravel(), LO.ravel(), H.ravel()).reshape(H.shape + (6,))
    if error.white > 0 or error.correlated > 0:
        M, N = radii(np.radians(lat.mean()))
        spacing = (np.radians(lat[1] - lat[0]) * M,
                   np.radians(lon[1] - lon[0]) * N * math.cos(np.radians(lat.mean())))
        values = values + error.draw(values.shape[:-1], spacing, rng or np.random.default_rng(0))
    return GradientMap(lat, lon, heights, values, error=error, base=field_.base,
                       provenance=field_.provenance(), **kwargs)


def rough_field(lat0, lon0) -> AnomalyField:
    """The "rough" region around lat0, lon0 [deg]: tens to hundreds of E at 1 km height.
    Three buried masses and four shallow prisms (a basement high, a dyke, a salt body of
    negative contrast, a block), over ~40 km; densities are crustal contrasts."""
    km = 1.0 / 111.0                               # ~1 km in degrees of latitude
    c = math.cos(math.radians(lat0))
    at = lambda dn, de: (lat0 + dn * km, lon0 + de * km / c)          # noqa: E731
    masses = (BuriedMass(*at(-6, 4), 6000.0, 5e14), BuriedMass(*at(8, -9), 9000.0, 8e14),
              BuriedMass(*at(3, 12), 4000.0, -2e14))
    prisms = (Prism(*at(0, 0), 4000.0, 6000.0, 800.0, 3000.0, 250.0),
              Prism(*at(-10, -5), 800.0, 14000.0, 500.0, 4000.0, 300.0),
              Prism(*at(12, 6), 5000.0, 5000.0, 1000.0, 4000.0, -200.0),
              Prism(*at(-3, -14), 3000.0, 3000.0, 600.0, 1600.0, 400.0))
    return AnomalyField(masses, prisms)


def flat_field() -> AnomalyField:
    """The control region: no anomaly; the map carries only the normal field."""
    return AnomalyField()


# ------------------------------------------------------------------------ the file
def load(path) -> GradientMap:
    """Read a map written by ``GradientMap.to_netcdf``; ValueError naming the file and
    the problem for anything that is not a usable map."""
    import xarray as xr

    def refuse(why):
        return ValueError(f"gradient map {path}: {why}")
    try:
        ds = xr.open_dataset(path, engine="h5netcdf")
    except (OSError, ValueError) as exc:
        raise refuse(f"not a readable NetCDF file ({type(exc).__name__}: {exc})") from None
    with ds:
        for axis, unit in (("height", "m"), ("lat", "degrees_north"), ("lon", "degrees_east")):
            if axis not in ds.coords:
                raise refuse(f"no axis {axis!r}")
            if ds[axis].attrs.get("units") != unit:
                raise refuse(f"axis {axis} in {ds[axis].attrs.get('units')!r}, expected {unit!r}")
        values = []
        for c in COMPONENTS:
            name = f"T_{c}"
            if name not in ds:
                raise refuse(f"no variable {name}")
            var = ds[name]
            if var.dims != ("height", "lat", "lon"):
                raise refuse(f"{name} has dimensions {var.dims}, expected ('height', 'lat', 'lon')")
            if var.attrs.get("units") != "E":
                raise refuse(f"{name} in {var.attrs.get('units')!r}, expected 'E' (eötvös)")
            values.append(np.asarray(var.values, float) * EOTVOS)
        try:
            base = json.loads(ds.attrs["normal_field"])
            error = MapError(**json.loads(ds.attrs["map_error"]))
            provenance = json.loads(ds.attrs.get("provenance", "{}"))
            band = float(ds.attrs.get("single_height_band_m", 100.0))
        except (KeyError, TypeError, ValueError) as exc:
            raise refuse(f"bad or missing attribute ({type(exc).__name__}: {exc})") from None
        if base.pop("model", None) != "ZonalEarth":
            raise refuse(f"normal field {ds.attrs['normal_field']}: only ZonalEarth is known")
        try:
            return GradientMap(np.asarray(ds.lat.values, float), np.asarray(ds.lon.values, float),
                               np.asarray(ds.height.values, float), np.stack(values, -1),
                               error=error, base=ZonalEarth(**base), provenance=provenance,
                               single_height_band=band)
        except (TypeError, ValueError) as exc:
            raise refuse(str(exc).removeprefix("GradientMap: ")) from None
