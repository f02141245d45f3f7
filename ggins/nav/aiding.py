"""Aiding sensors: the ``[aiding]`` scenario section and the measurements it makes.

Three sensors measure the true state (``ggins.physics.truth``) at their own epochs:

    baro            height above the WGS-84 ellipsoid [m]
    gnss            position of O, ECEF [m], and its velocity relative to the Earth [m/s]
    star_tracker    attitude body → ECEF, a unit quaternion (scalar first)

Each has a rate (``interval`` [s], a whole number of navigator steps), white noise,
optionally a bias (a random constant, or a first-order Gauss–Markov process) and
outage windows [start, end) [s] of time since the start. Everything is a pure
function of (seed, sensor, epoch index): a restored FMU state or a second run asks
again and gets the same bits. Epoch j of a sensor is at t = j·interval; at other
steps, and in an outage, the sensor gives nothing (``valid`` false, values 0).

The section, in a scenario file::

    [aiding]
    seed = 7
    [aiding.baro]                 # Baro(...)
    interval = 0.1
    sigma = 0.5
    [aiding.gnss]                 # Gnss(...)
    outages = [[2400.0, 3300.0]]
    [aiding.star_tracker]         # StarTracker(...)
    sigma_arcsec = 5.0
    [aiding.filter]               # FilterSettings(...): the aided navigator's filter
    [aiding.gradient_map]         # GradientMapAiding(...): match the measured T to a map
    path = "rough.nc"

A sensor whose table is absent is not there. No ``[aiding]`` at all: no aiding.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ggins.nav.measurements import ARCSEC
from ggins.physics.rotation import quat_multiply

Outages = tuple[tuple[float, float], ...]

#: Noise blocks: the noise of epoch j is row j % _BLOCK of the block j // _BLOCK.
_BLOCK = 4096
#: Stream numbers of the sensors' random draws (noise, bias increments).
_BARO, _GNSS_R, _GNSS_V, _STAR = 1, 2, 3, 4
_BIAS = 100


def _check_common(name, interval, sigmas, bias_sigma, bias_tau, outages):
    if not (math.isfinite(interval) and interval > 0):
        raise ValueError(f"{name}: interval must be a positive number of seconds, got {interval!r}")
    for key, s in sigmas.items():
        if not (math.isfinite(s) and s > 0):
            raise ValueError(f"{name}: {key} must be a positive number, got {s!r}")
    if not (bias_sigma >= 0 and bias_tau >= 0):
        raise ValueError(f"{name}: bias_sigma and bias_tau must be >= 0")
    for w in outages:
        if len(w) != 2 or not w[0] < w[1]:
            raise ValueError(f"{name}: each outage is [start, end) with start < end [s], got {w}")


@dataclass(frozen=True)
class Baro:
    """Barometric altimeter. interval [s]; sigma [m] white noise; bias: steady-state
    σ [m] and correlation time [s] of a Gauss–Markov bias (tau 0: a random constant;
    bias_sigma 0: none); outages [[start, end), ...] [s]."""
    interval: float = 0.1
    sigma: float = 0.5
    bias_sigma: float = 0.0
    bias_tau: float = 0.0
    outages: Outages = ()

    def __post_init__(self):
        _check_common("aiding.baro", self.interval, {"sigma": self.sigma}, self.bias_sigma,
                      self.bias_tau, self.outages)


@dataclass(frozen=True)
class Gnss:
    """GNSS receiver (antenna at O). interval [s]; sigma_r [m] and sigma_v [m/s] white
    noise per ECEF axis; a position bias per axis as for Baro (bias_sigma [m],
    bias_tau [s]); outages [s]."""
    interval: float = 1.0
    sigma_r: float = 1.5
    sigma_v: float = 0.05
    bias_sigma: float = 0.0
    bias_tau: float = 0.0
    outages: Outages = ()

    def __post_init__(self):
        _check_common("aiding.gnss", self.interval, {"sigma_r": self.sigma_r,
                      "sigma_v": self.sigma_v}, self.bias_sigma, self.bias_tau, self.outages)


@dataclass(frozen=True)
class StarTracker:
    """Star tracker. interval [s]; sigma_arcsec: white noise per axis [arcsec] (a
    small rotation on E axes, q_st = exp(ε/2) ⊗ q_true); outages [s]."""
    interval: float = 1.0
    sigma_arcsec: float = 5.0
    outages: Outages = ()

    def __post_init__(self):
        _check_common("aiding.star_tracker", self.interval,
                      {"sigma_arcsec": self.sigma_arcsec}, 0.0, 0.0, self.outages)

    @property
    def sigma(self) -> float:
        """White noise per axis [rad]."""
        return self.sigma_arcsec * ARCSEC


@dataclass(frozen=True)
class FilterSettings:
    """The aided navigator's error-state filter.

    interval [s]: the filter re-linearises the error model (F held over the
    interval) and propagates the covariance this often (a whole number of steps).
    Initial 1-σ per axis: sigma_r [m], sigma_v [m/s], sigma_g [m/s²], sigma_att
    [rad], sigma_w [rad/s]. The instrument-error model: bias_sigma [m/s²], prior σ of
    each reading's constant bias; noise_psd [m/s²/√Hz] and resolution [m/s²] of the
    readings (None: the scenario's instrument, [gradiometer.errors]).
    calibration: also estimate the scale factors' and misalignments' effect on the
    decoded sample (the CAL block of ``ggins.nav.error_model``, 36 random constants),
    from priors of 1σ scale_factor_sigma [-] and misalignment_sigma [rad] per
    accelerometer (None: the instrument's [gradiometer.spec]).
    """
    interval: float = 0.1
    sigma_r: float = 3.0
    sigma_v: float = 0.05
    sigma_g: float = 1e-5
    sigma_att: float = 1e-4
    sigma_w: float = 1e-7
    bias_sigma: float = 0.0
    noise_psd: float | None = None
    resolution: float | None = None
    calibration: bool = False
    scale_factor_sigma: float | None = None
    misalignment_sigma: float | None = None

    def __post_init__(self):
        if not isinstance(self.calibration, bool):
            raise ValueError(f"aiding.filter: calibration must be true or false, got "
                             f"{self.calibration!r}")
        if not (math.isfinite(self.interval) and self.interval > 0):
            raise ValueError(f"aiding.filter: interval must be positive, got {self.interval!r}")
        for key in ("sigma_r", "sigma_v", "sigma_g", "sigma_att", "sigma_w"):
            if not getattr(self, key) > 0:
                raise ValueError(f"aiding.filter: {key} must be positive")
        for key in ("bias_sigma", "noise_psd", "resolution", "scale_factor_sigma",
                    "misalignment_sigma"):
            v = getattr(self, key)
            if v is not None and not v >= 0:
                raise ValueError(f"aiding.filter: {key} must be >= 0")


@dataclass(frozen=True)
class GradientMapAiding:
    """Map matching of the gradient the instrument measures itself (no sensor of its
    own: ``ggins.nav.measurements.GradientMapMatch``). path: the map's NetCDF file
    (``ggins.physics.gradient_map.load``); interval [s]: one decoded sample is matched
    this often (a whole number of steps); components: the matched NED components;
    map_error_sigma [E], map_error_tau [s]: the map's error as the filter sees it along
    track, one first-order Gauss–Markov state per component (as MagNav models its map
    error; ``ggins.analysis.mapnav.map_error_model`` derives σ and τ from the map's
    spacing, error and the speed); the states carry all of the map's error, so R then
    holds none of it; 0: no map-error states, the map's white node error in R."""
    path: str = ""
    interval: float = 1.0
    components: tuple[str, ...] = ("nn", "ne", "nd", "ee", "ed")
    map_error_sigma: float = 0.0
    map_error_tau: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "components", tuple(self.components))
        from ggins.physics.gradient_map import COMPONENTS
        if not self.components or not set(self.components) <= set(COMPONENTS):
            raise ValueError(f"aiding.gradient_map: components must be among {COMPONENTS}, "
                             f"got {list(self.components)}")
        if not self.path:
            raise ValueError("aiding.gradient_map: path must name the map's NetCDF file")
        _check_common("aiding.gradient_map", self.interval, {}, 0.0, 0.0, ())
        if not (self.map_error_sigma >= 0 and self.map_error_tau >= 0
                and (self.map_error_sigma > 0) == (self.map_error_tau > 0)
                and math.isfinite(self.map_error_sigma) and math.isfinite(self.map_error_tau)):
            raise ValueError("aiding.gradient_map: map_error_sigma [E] and map_error_tau [s] "
                             "must both be positive (map-error states) or both 0 (none)")


@dataclass(frozen=True)
class Aiding:
    """The ``[aiding]`` section: the sensors present (None: absent), the filter, and
    the random seed of every sensor's noise."""
    baro: Baro | None = None
    gnss: Gnss | None = None
    star_tracker: StarTracker | None = None
    filter: FilterSettings = field(default_factory=FilterSettings)
    seed: int = 0
    gradient_map: GradientMapAiding | None = None

    @property
    def sensors(self) -> dict:
        """{name: sensor} of the sensors present."""
        return {n: s for n, s in (("baro", self.baro), ("gnss", self.gnss),
                                  ("star_tracker", self.star_tracker)) if s is not None}


#: The aiding variables (GGTruth outputs, GGAidedNavigator inputs): Reals, then Booleans.
AIDING_REALS = ("baro_h", "gnss_r_x", "gnss_r_y", "gnss_r_z", "gnss_v_x", "gnss_v_y",
                "gnss_v_z", "st_q_w", "st_q_x", "st_q_y", "st_q_z")
AIDING_FLAGS = ("baro_valid", "gnss_valid", "st_valid")


class AidingSample(NamedTuple):
    """What the aiding sensors give at one step; values are 0 where not valid."""
    baro_h: float = 0.0
    baro_valid: bool = False
    gnss_r: tuple = (0.0, 0.0, 0.0)
    gnss_v: tuple = (0.0, 0.0, 0.0)
    gnss_valid: bool = False
    st_q: tuple = (0.0, 0.0, 0.0, 0.0)
    st_valid: bool = False

    def reals(self) -> tuple:
        """The AIDING_REALS values."""
        return (self.baro_h, *self.gnss_r, *self.gnss_v, *self.st_q)

    def flags(self) -> tuple:
        """The AIDING_FLAGS values."""
        return (self.baro_valid, self.gnss_valid, self.st_valid)

    @classmethod
    def from_values(cls, reals, flags) -> "AidingSample":
        """From AIDING_REALS and AIDING_FLAGS values (e.g. FMU inputs)."""
        r = [float(x) for x in reals]
        return cls(r[0], bool(flags[0]), tuple(r[1:4]), tuple(r[4:7]), bool(flags[1]),
                   tuple(r[7:11]), bool(flags[2]))


NO_AIDING = AidingSample()


class _Stream:
    """Standard-normal draws (dim,) per epoch of one (seed, stream), by blocks."""

    def __init__(self, seed, stream, dim):
        self.key, self.dim = (int(seed), int(stream)), dim
        self._block, self._rows = None, None

    def __call__(self, j):
        b = j // _BLOCK
        if b != self._block:
            gen = np.random.Generator(np.random.PCG64([*self.key, b]))
            self._rows, self._block = gen.standard_normal((_BLOCK, self.dim)), b
        return self._rows[j % _BLOCK]


class _Bias:
    """b_j of a Gauss–Markov bias (σ, τ; τ = 0 a random constant), dim components:
    b_0 = σ w_0, b_{j+1} = a b_j + σ √(1 − a²) w_{j+1}, w from its own stream. The
    recursion is run block by block and each block's first value is kept, so any
    epoch costs at most one block of steps once the earlier blocks are known."""

    def __init__(self, seed, stream, dim, sigma, tau, interval):
        self.sigma, self.dim = float(sigma), dim
        self.a = math.exp(-interval / tau) if tau > 0 else 1.0
        self.c = sigma * math.sqrt(1.0 - self.a * self.a)
        self._w = _Stream(seed, _BIAS + stream, dim)
        self._starts = [self.sigma * self._w(0)]     # b at the first epoch of each block
        self._block, self._values = None, None

    def __call__(self, j):
        if self.sigma == 0.0:
            return np.zeros(self.dim)
        b = j // _BLOCK
        if b != self._block:
            while len(self._starts) <= b:
                self._starts.append(self._run(len(self._starts) - 1)[-1] * self.a
                                    + self.c * self._w(len(self._starts) * _BLOCK))
            self._values, self._block = self._run(b), b
        return self._values[j % _BLOCK]

    def _run(self, b):
        out = np.empty((_BLOCK, self.dim))
        out[0] = self._starts[b]
        for i in range(1, _BLOCK):
            out[i] = self.a * out[i - 1] + self.c * self._w(b * _BLOCK + i)
        return out


def _every(name, interval, dt):
    n = int(round(interval / dt))
    if n < 1 or abs(n * dt - interval) > 1e-9 * interval:
        raise ValueError(f"aiding.{name}: interval {interval!r} s must be a whole number of "
                         f"navigator steps ({dt!r} s)")
    return n


class AidingSensors:
    """The sensors of an ``Aiding`` section at navigator step dt [s]: ``at(k, state)``
    gives the AidingSample of step k (t = k·dt) from the true state (19,) in
    ``ggins.OUTPUT_NAMES`` order."""

    def __init__(self, aiding: Aiding, dt: float):
        self.aiding, self.dt = aiding, float(dt)
        seed = aiding.seed
        self._every = {n: _every(n, s.interval, dt) for n, s in aiding.sensors.items()}
        self._noise, self._bias = {}, {}
        if aiding.baro:
            b = aiding.baro
            self._noise["baro"] = _Stream(seed, _BARO, 1)
            self._bias["baro"] = _Bias(seed, _BARO, 1, b.bias_sigma, b.bias_tau, b.interval)
        if aiding.gnss:
            g = aiding.gnss
            self._noise["gnss_r"], self._noise["gnss_v"] = _Stream(seed, _GNSS_R, 3), \
                _Stream(seed, _GNSS_V, 3)
            self._bias["gnss"] = _Bias(seed, _GNSS_R, 3, g.bias_sigma, g.bias_tau, g.interval)
        if aiding.star_tracker:
            self._noise["star_tracker"] = _Stream(seed, _STAR, 3)

    def epoch(self, name, k):
        """The epoch index j of sensor ``name`` at step k, or None when it gives nothing
        there (between epochs, or in an outage)."""
        every = self._every.get(name)
        if every is None or k % every:
            return None
        t = k * self.dt
        if any(a <= t < b for a, b in self.aiding.sensors[name].outages):
            return None
        return k // every

    def bias(self, name, j):
        """The bias (dim,) of sensor ``name`` ('baro' [m] or 'gnss' [m]) at epoch j."""
        return self._bias[name](j)

    def at(self, k, state) -> AidingSample:
        a, out = self.aiding, {}
        j = self.epoch("baro", k)
        if j is not None:
            h = float(state[18] + self.bias("baro", j)[0] + a.baro.sigma * self._noise["baro"](j)[0])
            out.update(baro_h=h, baro_valid=True)
        j = self.epoch("gnss", k)
        if j is not None:
            r = np.asarray(state[0:3]) + self.bias("gnss", j) + a.gnss.sigma_r * self._noise["gnss_r"](j)
            v = np.asarray(state[3:6]) + a.gnss.sigma_v * self._noise["gnss_v"](j)
            out.update(gnss_r=tuple(r.tolist()), gnss_v=tuple(v.tolist()), gnss_valid=True)
        j = self.epoch("star_tracker", k)
        if j is not None:
            eps = a.star_tracker.sigma * self._noise["star_tracker"](j)
            angle = float(np.linalg.norm(eps))
            axis = eps / angle if angle > 0 else eps
            dq = np.r_[math.cos(0.5 * angle), math.sin(0.5 * angle) * axis]
            q = quat_multiply(dq, np.asarray(state[12:16], float))
            out.update(st_q=tuple((q / np.linalg.norm(q)).tolist()), st_valid=True)
        return AidingSample(**out)

