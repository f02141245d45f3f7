"""The accelerometers' errors: what each of the gradiometer's 18 accelerometers adds to
the specific force it should measure.

Accelerometer (i, j) is the one of triad i = 1…6 (arrays index 0…5) that measures body
axis j = x, y, z (0, 1, 2); the readings are ordered a1_x … a6_z (``ggins.INPUT_NAMES``).

The model of one accelerometer
------------------------------
- its point: the triad's nominal point ρ_i = ±L/2 ê (``ggins.physics.gradiometer``)
  plus ``position[i, j]`` [m, body axes]: each single-axis accelerometer has its own
  point, where the specific force f is Tsai (1998) eq. 6, exact;
- its sensitive axis: the unit vector u along e_j + m₀·e_(j+1) + m₁·e_(j+2) (indices
  mod 3), m = ``misalignment[i, j]`` [rad];
- its output: (1 + k)·s + K2·s² with s = u·f, k = ``scale_factor[i, j]``,
  K2 = ``nonlinearity[i, j]`` [1/(m/s²)];
- sampling: "instant" takes s at the sample time t_k; "mean" takes the mean of the output
  over the sample interval (t_k − dt, t_k] (what an integrating accelerometer gives,
  Δv/Δt), by 3-point Gauss–Legendre quadrature on the trajectory's exact motion
  (:data:`MEAN_NODES`: exact for outputs polynomial in t up to degree 5);
- then + ``bias[i, j]`` [m/s²] + noise, and the sum rounded to a multiple of
  ``resolution`` [m/s²] (quantisation; 0: off).

Every deterministic term may also be given as a 1σ spec (:class:`InstrumentSpec`):
the value used is the given one plus σ·z, z a standard normal drawn per accelerometer
(and per component) from the random seed: ``PCG64([seed, SPEC_TAG, term])`` draws the term's
whole array in one ``standard_normal(shape)``, terms numbered in :data:`TERMS` order.

The noise and its generator
---------------------------
Three independent terms per accelerometer, added in this order:
``noise = white + ((flicker_0 + … + flicker_(C−1)) + random_walk)``.

- white: root two-sided PSD ``noise_psd`` n [m/s²/√Hz], σ = n/√dt per sample; Allan
  deviation n/√τ. The sample of index k is row k mod 4096 of
  ``PCG64([seed, k // 4096]).standard_normal((4096, 18))`` (one block for all 18).
- bias instability (flicker): an Allan-deviation floor ``bias_instability`` B [m/s²]
  over the band ``flicker_band`` = (τ₁, τ₂) [s], made of C first-order Gauss–Markov
  processes (:func:`flicker_components`): time constants 2 per decade, log-spaced from
  τ₁/(1.89·10) to τ₂·10/1.89 (a Gauss–Markov process's Allan deviation peaks at
  τ ≈ 1.89 T_c), all of one variance σ², scaled so that the Allan deviation of the sum
  is exactly B at the band's geometric centre √(τ₁τ₂); it is within 3 % of B over the
  band, and falls off outside it (white below, bounded above).
- random walk: ``random_walk`` K [m/s²/√s]; Allan deviation K·√(τ/3).

Each coloured stream s (flicker component c: s = 2 + c; random walk: s = 1) of
accelerometer a = 3·i + j is the recursion x_k = φ·x_(k−1) + q·w_k, x_0 = s₀·w_0,
with w_k the entry k mod 4096 of ``PCG64([seed, NOISE_TAG, s, a, k // 4096])
.standard_normal(4096)``: a Gauss–Markov component has φ = exp(−dt/T_c),
q = σ·√(1 − φ²) and s₀ = σ (stationary from the start); the random walk φ = 1,
q = s₀ = K·√dt. Every number is thus a pure function of (seed, term, accelerometer,
block of samples): any sample range is reproducible (a block's start state is the end
state of the one before, cached), and a C port mirrors it with PCG64, numpy's
normal sampler and the multiply-add in this order.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

NOISE_BLOCK = 4096       # samples per noise block: noise is a pure function of (seed, block)
SPEC_TAG = 0x53504543    # "SPEC": the random-seed words of the spec draws
NOISE_TAG = 0x4e4f4953   # "NOIS": the random-seed words of the coloured noise streams
SAMPLINGS = ("instant", "mean")
DEFAULT_FLICKER_BAND = (1.0, 1000.0)   # [s]
_GM_PEAK = 1.89          # a Gauss–Markov process's Allan deviation peaks at τ ≈ 1.89 T_c

# 3-point Gauss–Legendre on (t − dt, t]: node offsets [in units of dt] and weights (sum 1).
_x, _w = np.polynomial.legendre.leggauss(3)
MEAN_NODES = tuple(zip((0.5 * (_x - 1.0)).tolist(), (0.5 * _w).tolist()))
del _x, _w


class Term(NamedTuple):
    """One deterministic error of every accelerometer: name, per-accelerometer shape,
    unit, what it is."""
    name: str
    tail: tuple
    unit: str
    what: str


#: The deterministic terms, each an array (6, 3) + tail: row i is triad i + 1, column j
#: the axis x, y, z it measures.
TERMS = (
    Term("bias", (), "m/s2", "constant bias"),
    Term("scale_factor", (), "1", "scale-factor error k: the output is (1 + k)·s"),
    Term("nonlinearity", (), "s2/m", "quadratic nonlinearity K2: adds K2·s²"),
    Term("misalignment", (2,), "rad", "sensitive axis tilted by m0 towards axis j+1 and "
         "m1 towards axis j+2 (mod 3)"),
    Term("position", (3,), "m", "offset of the accelerometer's point from its triad's "
         "nominal point, body x, y, z"),
)
TERM_NAMES = tuple(t.name for t in TERMS)
#: The noise terms (scalars, the same for all 18 accelerometers) and their units.
NOISE_TERMS = {"noise_psd": "m/s2/Hz0.5", "bias_instability": "m/s2", "random_walk": "m/s2/s0.5"}


def _shape(term):
    return (6, 3) + term.tail


def _as_term_array(term, value):
    """A term's value as a float array (6, 3, *tail), or ValueError naming the shape
    expected. bias, scale_factor and nonlinearity also take 18 values a1_x … a6_z."""
    shape = _shape(term)
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{term.name}: expected numbers in an array "
                         f"{''.join(f'[{n}]' for n in shape)}") from None
    if a.shape == (18,) + term.tail:
        a = a.reshape(shape)
    if a.shape != shape:
        dims = "".join(f"[{n}]" for n in shape)
        got = "".join(f"[{n}]" for n in a.shape) or "a single number"
        also = (f"; then {term.tail[0]} values" if term.tail
                else "; or 18 values a1_x ... a6_z")
        raise ValueError(f"{term.name}: expected an array {dims} (row i: triad i+1; columns "
                         f"x, y, z{also}), got {got}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{term.name}: every value must be finite")
    return a


def _frozen(a):
    """Nested tuples of an array: hashable, comparable, printable."""
    return tuple(_frozen(x) for x in a) if np.ndim(a) else float(a)


@dataclass(frozen=True)
class InstrumentSpec:
    """The 1σ of each deterministic term, the same for every accelerometer (and each of
    its components): bias [m/s²], scale_factor [-], nonlinearity [1/(m/s²)],
    misalignment [rad] (each angle), position [m] (each component). 0: none."""
    bias: float = 0.0
    scale_factor: float = 0.0
    nonlinearity: float = 0.0
    misalignment: float = 0.0
    position: float = 0.0

    def __post_init__(self):
        for name in TERM_NAMES:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0:
                raise ValueError(f"spec {name} = {v!r}: a 1σ must be a finite number >= 0")
            object.__setattr__(self, name, float(v))

    def draw(self, seed):
        """{term: σ·z (6, 3, *tail)} for every term with σ > 0 (module docstring)."""
        out = {}
        for index, term in enumerate(TERMS):
            sigma = getattr(self, term.name)
            if sigma > 0:
                rng = np.random.Generator(np.random.PCG64([seed, SPEC_TAG, index]))
                out[term.name] = sigma * rng.standard_normal(_shape(term))
        return out


@functools.lru_cache(maxsize=4)
def _white_block(seed, block):
    """Standard normals (NOISE_BLOCK, 18) of one block, read-only: cached, because a
    one-sample caller (GGSensor) would otherwise draw the whole block every sample."""
    rows = np.random.Generator(np.random.PCG64([seed, block])).standard_normal((NOISE_BLOCK, 18))
    rows.flags.writeable = False
    return rows


def flicker_components(level, band):
    """(time constants T_c (C,) [s], σ of each [m/s²]) of the Gauss–Markov processes whose
    sum has an Allan deviation flat at `level` over `band` = (τ₁, τ₂) [s]."""
    t1, t2 = band
    lo, hi = math.log10(t1 / _GM_PEAK) - 1.0, math.log10(t2 / _GM_PEAK) + 1.0
    tc = np.logspace(lo, hi, int(math.ceil(2.0 * (hi - lo))) + 1)
    centre = math.sqrt(t1 * t2)
    unit = math.sqrt(float(np.sum(gauss_markov_avar(1.0, tc, centre))))
    return tc, np.full(tc.shape, level / unit)


def gauss_markov_avar(sigma, tc, tau):
    """Allan variance of a first-order Gauss–Markov process of standard deviation sigma
    and time constant tc at averaging times tau (continuous time):
    σ²(T_c/τ)²·(2τ/T_c − 3 + 4e^(−τ/T_c) − e^(−2τ/T_c))."""
    x = np.asarray(tau, float) / tc
    return sigma**2 * (2.0 * x - 3.0 + 4.0 * np.exp(-x) - np.exp(-2.0 * x)) / x**2


def ar1_avar(sigma, phi, m):
    """Allan variance of a sampled first-order Gauss–Markov process (x_k = φ·x_(k−1) +
    q·w_k, stationary variance σ²) averaged over m samples: (Var S − Cov(S₁, S₂))/m²
    for sums S of m consecutive samples; φ = 1: the random walk of steps σ, whose
    Allan variance is σ²(2m² + 1)/(6m)."""
    m = np.asarray(m, float)
    if phi == 1.0:
        return sigma**2 * (2.0 * m * m + 1.0) / (6.0 * m)
    var_s = m + 2.0 * phi * (m * (1.0 - phi) - (1.0 - phi**m)) / (1.0 - phi) ** 2
    cov = phi * (1.0 - phi**m) ** 2 / (1.0 - phi) ** 2
    return sigma**2 * (var_s - cov) / m**2


def theoretical_adev(term, level, tau, band=DEFAULT_FLICKER_BAND, dt=None):
    """The Allan deviation [m/s²] of one noise term at averaging times tau [s]: white
    n/√τ, bias instability the sum of its Gauss–Markov components, random walk
    K·√(τ/3), resolution (quantisation of a noisy reading: white of σ Δ/√12 per sample,
    needs dt) Δ/√12·√(dt/τ). With dt [s], those of the sampled processes this module
    generates (τ a multiple of dt), which differ from the continuous ones near τ = dt."""
    tau = np.asarray(tau, float)
    if term == "noise_psd":
        return level / np.sqrt(tau)
    if term == "resolution":
        return level / math.sqrt(12.0) * np.sqrt(dt / tau)
    if term == "random_walk":
        if dt is None:
            return level * np.sqrt(tau / 3.0)
        return np.sqrt(ar1_avar(level * math.sqrt(dt), 1.0, np.rint(tau / dt)))
    if term == "bias_instability":
        tc, sigma = flicker_components(level, band)
        if dt is None:
            return np.sqrt(sum(gauss_markov_avar(s, t, tau) for t, s in zip(tc, sigma)))
        return np.sqrt(sum(ar1_avar(s, math.exp(-dt / t), np.rint(tau / dt))
                           for t, s in zip(tc, sigma)))
    raise ValueError(f"no noise term {term!r}")


class _ColouredNoise:
    """The coloured streams of one instrument at one sample interval: block values
    (NOISE_BLOCK, 18), the sum over the streams of each accelerometer."""

    def __init__(self, seed, dt, phi, q, s0, term_ids):
        self.seed, self.phi, self.q, self.s0 = seed, phi, q, s0
        self.term_ids = term_ids             # stream ids, one per term (S,)
        self.ends = {}                       # block -> end state (S·18,)
        self._blocks = {}

    def _innovations(self, block):
        w = np.empty((NOISE_BLOCK, len(self.term_ids), 18))
        for s, term in enumerate(self.term_ids):
            for a in range(18):
                rng = np.random.Generator(np.random.PCG64([self.seed, NOISE_TAG, term, a, block]))
                w[:, s, a] = rng.standard_normal(NOISE_BLOCK)
        return w.reshape(NOISE_BLOCK, -1)

    def _run(self, block):
        """The stream values (NOISE_BLOCK, S·18) of one block (the ones before it first)."""
        start = max([b for b in self.ends if b < block], default=-1)
        for b in range(start + 1, block):
            self._run(b)
        w = self._innovations(block)
        u = w * np.repeat(self.q, 18)
        if block == 0:
            u[0] = w[0] * np.repeat(self.s0, 18)      # x_0 = s₀·w_0 (φ·0 + u_0)
            x = np.zeros(u.shape[1])
        else:
            x = self.ends[block - 1]
        phi = np.repeat(self.phi, 18)
        out = np.empty_like(u)
        for m in range(NOISE_BLOCK):
            x = phi * x + u[m]
            out[m] = x
        self.ends[block] = x
        return out

    def block(self, block):
        if block not in self._blocks:
            if len(self._blocks) >= 4:
                self._blocks.pop(next(iter(self._blocks)))
            x = self._run(block).reshape(NOISE_BLOCK, len(self.term_ids), 18)
            total = x[:, 0]
            for s in range(1, len(self.term_ids)):       # flicker components, then the walk
                total = total + x[:, s]
            total.flags.writeable = False
            self._blocks[block] = total
        return self._blocks[block]


@functools.lru_cache(maxsize=8)
def _coloured(seed, dt, bias_instability, band, random_walk):
    phi, q, s0, ids = [], [], [], []
    if bias_instability > 0:
        for c, (tc, sigma) in enumerate(zip(*flicker_components(bias_instability, band))):
            p = math.exp(-dt / tc)
            phi.append(p), q.append(sigma * math.sqrt(-math.expm1(-2.0 * dt / tc)))
            s0.append(sigma), ids.append(2 + c)
    if random_walk > 0:
        phi.append(1.0), q.append(random_walk * math.sqrt(dt)), s0.append(q[-1]), ids.append(1)
    return _ColouredNoise(seed, dt, np.array(phi), np.array(q), np.array(s0), tuple(ids))


def _zeros(shape):
    return lambda: _frozen(np.zeros(shape))


@dataclass(frozen=True)
class InstrumentErrors:
    """The errors of the 18 accelerometers (module docstring), all off by default.

    Deterministic, arrays (6, 3) + tail as nested tuples (row i: triad i + 1; columns
    x, y, z; an array or 18 values in reading order are accepted): ``bias`` [m/s²],
    ``scale_factor`` [-], ``nonlinearity`` [1/(m/s²)], ``misalignment`` (…, 2) [rad],
    ``position`` (…, 3) [m]. ``spec``: their 1σ (:class:`InstrumentSpec`), drawn from
    ``seed`` and added. Noise: ``noise_psd`` [m/s²/√Hz], ``bias_instability`` [m/s²]
    over ``flicker_band`` (τ₁, τ₂) [s], ``random_walk`` [m/s²/√s]. ``resolution``
    [m/s²]: quantisation step. ``sampling``: "instant" or "mean".
    ``baseline_error`` [m]: every triad is ±(L + baseline_error)/2 from O while
    decoding assumes L (an error in L, common to all three accelerometers of a triad).
    ``seed``: of the noise and the spec draws.
    """
    bias: Any = field(default_factory=_zeros((6, 3)))
    scale_factor: Any = field(default_factory=_zeros((6, 3)))
    nonlinearity: Any = field(default_factory=_zeros((6, 3)))
    misalignment: Any = field(default_factory=_zeros((6, 3, 2)))
    position: Any = field(default_factory=_zeros((6, 3, 3)))
    spec: InstrumentSpec = field(default_factory=InstrumentSpec)
    noise_psd: float = 0.0
    bias_instability: float = 0.0
    flicker_band: tuple[float, float] = DEFAULT_FLICKER_BAND
    random_walk: float = 0.0
    resolution: float = 0.0
    sampling: str = "instant"
    baseline_error: float = 0.0
    seed: int = 0

    def __post_init__(self):
        given = {t.name: _as_term_array(t, getattr(self, t.name)) for t in TERMS}
        for name, a in given.items():
            object.__setattr__(self, name, _frozen(a))
        if not isinstance(self.spec, InstrumentSpec):
            raise ValueError(f"spec: expected an InstrumentSpec, got {type(self.spec).__name__}")
        for name in (*NOISE_TERMS, "resolution", "baseline_error"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name} = {v!r}: expected a finite number")
            if name != "baseline_error" and v < 0:
                raise ValueError(f"{name} = {v!r}: must be >= 0 (0: off)")
        band = tuple(float(x) for x in self.flicker_band)
        if not (len(band) == 2 and all(math.isfinite(x) for x in band)
                and 0 < band[0] < band[1]):
            raise ValueError(f"flicker_band = {self.flicker_band!r}: expected [tau1, tau2] "
                             "in seconds, 0 < tau1 < tau2")
        object.__setattr__(self, "flicker_band", band)
        if self.sampling not in SAMPLINGS:
            raise ValueError(f"sampling = {self.sampling!r}: expected one of "
                             f"{', '.join(SAMPLINGS)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) \
                or not 0 <= self.seed < 2**63:
            raise ValueError(f"seed = {self.seed!r}: expected an integer >= 0")
        drawn = self.spec.draw(self.seed)
        actual = {n: given[n] + drawn[n] if n in drawn else given[n] for n in TERM_NAMES}
        for a in actual.values():
            a.flags.writeable = False
        object.__setattr__(self, "_actual", actual)

    def actual(self, name):
        """The value in effect of a deterministic term: given + drawn, (6, 3, *tail)."""
        return self._actual[name]

    @functools.cached_property
    def sensitive_axes(self):
        """Unit sensitive axes u (6, 3, 3) on body axes, or None when none is misaligned."""
        m = self._actual["misalignment"]
        if not m.any():
            return None
        u = np.zeros((6, 3, 3))
        for j in range(3):
            u[:, j, j] = 1.0
            u[:, j, (j + 1) % 3] = m[:, j, 0]
            u[:, j, (j + 2) % 3] = m[:, j, 1]
        return u / np.linalg.norm(u, axis=-1, keepdims=True)

    def output(self, f):
        """Each accelerometer's output (n, 6, 3) before bias and noise, (1 + k)·s + K2·s²
        with s = u·f, from the specific force at its point: f (n, 6, 3) when the three
        accelerometers of each triad share its point (f[:, i] the triad's vector), or
        (n, 6, 3, 3) (f[:, i, j] the vector at accelerometer (i, j)'s own point)."""
        u = self.sensitive_axes
        if f.ndim == 3:
            s = f if u is None else np.einsum("ijc,nic->nij", u, f)
        else:
            s = np.diagonal(f, axis1=2, axis2=3) if u is None else np.einsum("ijc,nijc->nij", u, f)
        k2 = self._actual["nonlinearity"]
        out = s * (1.0 + self._actual["scale_factor"])
        return out + k2 * (s * s) if k2.any() else out

    def white(self, k, dt):
        """White noise (n, 18) [m/s²] at integer sample indices k, σ = noise_psd/√dt."""
        k = np.asarray(k, np.int64)
        out = np.zeros((k.size, 18))
        if self.noise_psd == 0.0:
            return out
        blocks = k // NOISE_BLOCK
        for b in np.unique(blocks):
            sel = blocks == b
            out[sel] = _white_block(self.seed, int(b))[k[sel] % NOISE_BLOCK]
        return out * (self.noise_psd / np.sqrt(dt))

    def coloured(self, k, dt):
        """Bias instability + random walk (n, 18) [m/s²] at sample indices k, or None."""
        if self.bias_instability == 0.0 and self.random_walk == 0.0:
            return None
        k = np.asarray(k, np.int64)
        if k.size and k.min() < 0:
            raise ValueError("coloured noise: sample indices must be >= 0")
        gen = _coloured(self.seed, float(dt), self.bias_instability, self.flicker_band,
                        self.random_walk)
        out = np.zeros((k.size, 18))
        blocks = k // NOISE_BLOCK
        for b in np.unique(blocks):
            sel = blocks == b
            out[sel] = gen.block(int(b))[k[sel] % NOISE_BLOCK]
        return out

    def noise(self, k, dt):
        """All the noise (n, 18) [m/s²] at sample indices k: white + coloured."""
        white = self.white(k, dt)
        coloured = self.coloured(k, dt)
        return white if coloured is None else white + coloured

    def finish(self, outputs, k, dt):
        """Readings (n, 18) [m/s²] from the outputs (n, 18): + bias + noise, quantised."""
        f = outputs + self._actual["bias"].reshape(18) + self.noise(k, dt)
        if self.resolution > 0:
            f = np.round(f / self.resolution) * self.resolution
        return f

    def summary(self):
        """{term: largest |value| in effect} of the terms that are on, for a plot's title."""
        out = {n: float(np.abs(self._actual[n]).max()) for n in TERM_NAMES
               if self._actual[n].any()}
        out.update({n: getattr(self, n) for n in (*NOISE_TERMS, "resolution", "baseline_error")
                    if getattr(self, n)})
        return out


# --------------------------------------------------------------------------- flat form
# The FMUs' parameters (FMI 2.0 scalars): every term flat, row-major over (6, 3, *tail).

_AXES = "xyz"


def flat_names(term):
    """The scalar names of a term, row-major: ``bias1_x`` … ``bias6_z``;
    ``misalignment1_x_y`` (axis x of triad 1 towards y: m0) and ``misalignment1_x_z``
    (m1); ``position1_x_x`` … ``position1_x_z`` (its point's offset, body x, y, z)."""
    out = []
    for i in range(6):
        for j, a in enumerate(_AXES):
            base = f"{term.name}{i + 1}_{a}"
            if term.name == "misalignment":
                out += [f"{base}_{_AXES[(j + 1) % 3]}", f"{base}_{_AXES[(j + 2) % 3]}"]
            elif term.name == "position":
                out += [f"{base}_{c}" for c in _AXES]
            else:
                out.append(base)
    return tuple(out)


def flat_description(term, name):
    """One scalar's description, for the FMUs' model descriptions."""
    i, a = int(name[len(term.name)]), name[len(term.name) + 2]
    if term.name == "misalignment":
        return (f"misalignment of accelerometer a{i}_{a} towards body {name[-1]} [rad] "
                f"(its axis is along e_{a} + m0 e_(next) + m1 e_(after next))")
    if term.name == "position":
        return f"offset of accelerometer a{i}_{a}'s point from triad {i}'s, body {name[-1]} [m]"
    return f"{term.what} of accelerometer a{i}_{a} [{term.unit}]"


#: Scalar parameters besides the terms: (name, unit, description); the spec's σs are
#: ``spec_<term>``.
SCALARS = (
    *((f"spec_{t.name}", t.unit, f"1 sigma of every accelerometer's {t.name} "
       f"[{t.unit}], drawn from the random seed and added; 0: none") for t in TERMS),
    ("noise_psd", NOISE_TERMS["noise_psd"], "white noise of every accelerometer, root "
     "two-sided PSD [m/s2/sqrt(Hz)], >= 0; 0: off"),
    ("bias_instability", "m/s2", "bias instability: Allan-deviation floor over the "
     "flicker band [m/s2], >= 0; 0: off"),
    ("flicker_tau1", "s", "lower end of the flicker band [s], > 0"),
    ("flicker_tau2", "s", "upper end of the flicker band [s], > flicker_tau1"),
    ("random_walk", NOISE_TERMS["random_walk"], "bias random walk [m/s2/sqrt(s)], >= 0; 0: off"),
    ("resolution", "m/s2", "quantisation step of the readings [m/s2], >= 0; 0: off"),
    ("baseline_error", "m", "every triad at +-(L + baseline_error)/2 while decoding assumes L [m]"),
)


def to_flat(errors):
    """{scalar name: value} of InstrumentErrors (the given terms, not the drawn ones)."""
    out = {}
    for t in TERMS:
        out.update(zip(flat_names(t), np.ravel(getattr(errors, t.name)).tolist()))
    out.update({f"spec_{t.name}": getattr(errors.spec, t.name) for t in TERMS})
    out.update({n: getattr(errors, n) for n in (*NOISE_TERMS, "resolution",
                                                "baseline_error")})
    out["flicker_tau1"], out["flicker_tau2"] = errors.flicker_band
    return out


def from_flat(p, sampling="instant", seed=0):
    """InstrumentErrors of scalar values p {name: value} (every name of :func:`to_flat`);
    ValueError naming the value if any is invalid."""
    terms = {t.name: np.reshape([p[n] for n in flat_names(t)], _shape(t)) for t in TERMS}
    spec = InstrumentSpec(**{t.name: p[f"spec_{t.name}"] for t in TERMS})
    return InstrumentErrors(**terms, spec=spec, noise_psd=p["noise_psd"],
                            bias_instability=p["bias_instability"],
                            flicker_band=(p["flicker_tau1"], p["flicker_tau2"]),
                            random_walk=p["random_walk"], resolution=p["resolution"],
                            baseline_error=p["baseline_error"], sampling=sampling, seed=seed)
