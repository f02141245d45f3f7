"""GGAidedNavigator: the aided gyro-free navigator as an FMI 2.0 co-simulation slave.

The slave only moves values in and out of :class:`ggins.nav.aided.AidedNavigator` (the
paper's navigator, Tsai 1998, in closed loop with an error-state filter on baro, GNSS
and star-tracker aiding); the physics and the filter live there.

Variables, in value-reference order
    parameters (fixed): GGNavigator's (``L``, ``omega_e``, ``r0_*``, ``v0_*``, ``g0_*``,
        ``w0_*``, ``q0_*``, same defaults); the filter: ``filter_interval`` [s],
        initial 1-σ per axis ``sig0_r`` [m], ``sig0_v`` [m/s], ``sig0_g`` [m/s²],
        ``sig0_att`` [rad], ``sig0_w`` [rad/s]; the instrument-error model
        ``noise_psd`` [m/s²/√Hz], ``resolution`` [m/s²], ``bias_sigma`` [m/s²] (prior
        σ of each reading's bias); the measurement σ ``baro_sigma`` [m],
        ``gnss_sigma_r`` [m], ``gnss_sigma_v`` [m/s], ``st_sigma`` [rad] (0: that
        measurement is not used).
    inputs: the 18 readings ``a1_x … a6_z`` [m/s²] and the aiding
        (ggins.nav.aiding.AIDING_REALS and the Booleans AIDING_FLAGS, GGTruth's outputs
        under the same names), all at the start of the step.
    outputs: GGNavigator's (ggins.OUTPUT_NAMES), the filter's best estimate; the
        1-σ ``sig_r_n sig_r_e sig_r_d`` [m], ``sig_v_*`` [m/s], ``sig_att_*`` [rad]
        on local-level north, east, down; the estimated decoded-sample biases
        ``bf_*`` [m/s²] (f_O, body axes), ``bs_xx … bs_yz`` [1/s²] (S = sym(A)),
        ``ba_*`` [rad/s²] (ω̇), each with its 1-σ ``sig_bf_*`` etc.

With no valid aiding the navigation outputs are GGNavigator's bit for bit. A refused
measurement (not finite, a non-unit quaternion, an innovation above the χ² gate) is
logged as a warning and changes nothing; the rest of the lifecycle and the failure
behaviour are GGNavigator's (ggins.fmi.slave.GGSlave).
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave
from pythonfmu.enums import Fmi2Status

try:  # an exception escaping this module's import would make the instantiation fatal
    import ggins
    from ggins.fmi import aidingslave as fmuaiding
    from ggins.fmi import navslave as fmunav
    from ggins.fmi import slave as fmuslave
    from ggins.fmi import variables
    from ggins.fmi.slave import GGSlave
except Exception as _exc:  # noqa: BLE001
    ggins = fmuaiding = fmunav = fmuslave = variables = None
    _NO_GGINS = f"cannot import ggins ({type(_exc).__name__}: {_exc})"

    class GGSlave(Fmi2Slave):
        """Stand-in without a usable ggins: logs why; every step is refused. (Kept in
        each slave script on purpose: it must work when ggins cannot be imported.)"""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.log(f"{self.MODEL}: refused: {_NO_GGINS}", Fmi2Status.error)

        def to_xml(self, model_options=dict()):
            raise RuntimeError(f"{self.MODEL}: cannot build the model description: {_NO_GGINS}")

        def do_step(self, current_time, step_size):
            self.log(f"{self.MODEL}: doStep(t={current_time!r} s): not running (refused: "
                     f"{_NO_GGINS})", Fmi2Status.error)
            return False

        get_real = lambda self, vrs: [math.nan] * len(vrs)
        get_integer = get_boolean = lambda self, vrs: [0] * len(vrs)
        get_string = lambda self, vrs: [""] * len(vrs)
        set_real = set_integer = set_boolean = set_string = lambda self, vrs, values: None
        _fmu_state_from_bytes = staticmethod(lambda blob: {})

_I = Fmi2Causality.input

#: Bounds on the filter's 1-σ and estimates, per error-state block (ggins.nav.error_model
#: slices): far above any vehicle's, far below overflow. Biases are per unit of
#: decoded sample; those of S and ω̇ scale with 1/L (a reading bias over the baseline).
_SIGMA_BOUNDS = (("DR", 5e7), ("DV", 1e5), ("DG", 1e3), ("PHI", 10.0), ("DW", 1e3),
                 ("BF", 10.0), ("BS", None), ("BA", None), ("BH", 1e4))
_READING_BIAS_BOUND = 10.0        # m/s²: no accelerometer is biased by a g


def check_filter(P, e, bias, P0, L):
    """ValueError unless the filter state (P, e, bias) is one a run can reach from P0:
    P symmetric, positive semi-definite, every variance bounded and positive where
    P0's is (the measurements have noise, so none is ever known exactly); e zero but
    for the baro bias (the closed loop feeds the rest back after every update); the
    biases bounded."""
    import numpy as np

    from ggins.nav import error_model as em
    n = math.isqrt(len(P0))                     # the filter layout's size
    P, P0 = np.array(P).reshape(n, n), np.array(P0).reshape(n, n)
    if not np.array_equal(P, P.T):
        raise ValueError("the covariance P is not symmetric")
    d = np.diag(P)
    for name, bound in _SIGMA_BOUNDS:
        block = getattr(em, name)
        bound = bound if bound is not None else _READING_BIAS_BOUND / L
        if not np.all(d[block] <= bound * bound):
            raise ValueError(f"a variance of P in block {name} above ({bound!r})²")
    if np.any((np.diag(P0) > 0.0) & ~(d > 0.0)):
        raise ValueError("a variance of P is zero (or negative) where the initial P is not")
    scale = max(float(d.max()), 1e-300)
    if float(np.linalg.eigvalsh(P).min()) < -1e-9 * scale:
        raise ValueError("the covariance P is not positive semi-definite")
    e = np.array(e)
    if np.any(e[:em.N] != 0.0):
        raise ValueError("a filter estimate that the closed loop has not fed back")
    if not abs(e[em.BH][0]) <= 1e4:
        raise ValueError("a baro bias estimate above 1e4 m")
    b = np.abs(np.array(bias))
    nf = em.BF.stop - em.BF.start
    if np.any(b[:nf] > _READING_BIAS_BOUND) or np.any(b[nf:] > _READING_BIAS_BOUND / L):
        raise ValueError("a decoded-sample bias beyond any accelerometer's")


class GGAidedNavigator(GGSlave):
    """Gyro-free navigator in closed loop with baro, GNSS and star-tracker aiding."""

    MODEL, BUILD_INFO, NOUN = "GGAidedNavigator", "ggaided_build.json", "navigator"
    description = variables.AIDED.description if variables else MODEL

    def __init__(self, **kwargs):
        self._aided = None       # ggins.nav.aided.AidedNavigator, built in initialisation mode
        self._h = None
        super().__init__(**kwargs)

    def _specs(self, info):
        return fmuslave.table_specs(variables.AIDED, info["defaults"])

    def _attach(self, info):
        ix = self._rt.index
        self._in0, self._a0 = ix[ggins.INPUT_NAMES[0]], ix["baro_h"]
        self._out0, self._nout = ix[ggins.OUTPUT_NAMES[0]], len(ggins.OUTPUT_NAMES)
        self._sig0, self._est0 = ix["sig_r_n"], ix[variables.INSTRUMENT_ERRORS[0][0]]
        self._flags = fmuaiding.Flags(self, _I, variables.AIDED)

    def _build(self):
        self._aided = None
        p, problem = self._finite_params()
        if problem is not None:
            return problem
        if not p["L"] > 0.0:
            return f"parameter L = {p['L']!r} m: the baseline must be > 0"
        try:
            aided = fmuaiding.aided_navigator(p, lambda msg: self._log(msg, "warning"))
            y = aided.outputs()
        except (ValueError, ArithmeticError) as exc:
            return f"invalid parameters: {exc}"
        if not fmuslave.all_finite(y):
            return "invalid parameters: the initial state gives non-finite outputs"
        self._aided = aided
        self._publish()
        return None

    def _publish(self, y=None):
        """Outputs, sigmas and instrument errors into the values table; y: the
        outputs, when the caller has them already."""
        a, v = self._aided, self._rt.v
        y = a.outputs() if y is None else y
        v[self._out0:self._out0 + self._nout] = y
        s = a.sigma(y[16], y[17])
        v[self._sig0:self._sig0 + 9] = [*s["r_ned"], *s["v_ned"], *s["att_ned"]]
        est, sig = a.instrument_errors()
        n = len(variables.INSTRUMENT_ERRORS)
        v[self._est0:self._est0 + n] = est[:n].tolist()
        v[self._est0 + n:self._est0 + 2 * n] = sig[:n].tolist()

    def _advance(self, current_time, step_size):
        from ggins.nav.aiding import AIDING_REALS, AidingSample
        a = self._aided
        step_size = self._fixed_step(current_time, step_size, self._h, self._t0 + a.nav.t)
        if step_size is None:
            return False
        v, i0, a0 = self._rt.v, self._in0, self._a0
        sample = AidingSample.from_values(v[a0:a0 + len(AIDING_REALS)], self._flags.values)
        saved = a.get_state()
        try:
            a.step(v[i0:i0 + 18], step_size, sample)
            y = a.outputs()
            if not fmuslave.all_finite(y):
                raise ValueError("the step gives non-finite outputs (readings out of any "
                                 "physical range?)")
        except (ValueError, ArithmeticError, FloatingPointError) as exc:
            a.set_state(saved)
            return self._discard(current_time, str(exc))
        except BaseException:
            a.set_state(saved)
            raise
        self._publish(y)
        self._h = step_size
        return True

    def get_boolean(self, vrs):
        if self._rt is not None and self._flags.owns(vrs):
            return self._flags.get(vrs)
        return super().get_boolean(vrs)

    def set_boolean(self, vrs, values):
        if self._rt is not None and self._flags.owns(vrs):
            self._flags.set(vrs, values)
            return
        super().set_boolean(vrs, values)

    # The aided navigator's part of the FMU state (docs/fmu_state.md): the
    # NavigatorState, the filter (ggins.nav.aided.AidedState) and the Boolean inputs.
    STATE_FIELDS = [] if fmuslave is None else [
        *fmunav.STATE_FIELDS,
        fmuslave.Field("P", "f", fmuslave.counts(0, 28 * 28)),
        fmuslave.Field("e", "f", fmuslave.counts(0, 28)),
        fmuslave.Field("bias", "f", fmuslave.counts(0, 12)),
        fmuslave.Field("F", "f", fmuslave.counts(0, 27 * 27)),
        fmuslave.Field("B", "f", fmuslave.counts(0, 27 * 12)),
        fmuslave.Field("steps", "i", fmuslave.counts(0, 3)),
        fmuslave.Field("counts", "i", range(0, 9)),
        fmuslave.Field("flags", "i", fmuslave.counts(3)),
    ]

    def _snapshot(self):
        flags = ("flags", "i", [int(b) for b in self._flags.values])
        if self._aided is None:
            return fmunav.snapshot(None) + [(f.name, f.kind, ()) for f in
                                            self.STATE_FIELDS[len(fmunav.STATE_FIELDS):-1]] + [flags]
        st = self._aided.get_state()
        return fmunav.snapshot(st.nav) + [
            ("P", "f", st.P), ("e", "f", st.e), ("bias", "f", st.bias), ("F", "f", st.F or ()),
            ("B", "f", st.B or ()), ("steps", "i", [st.k_lin, st.k_P, st.every or 0]),
            ("counts", "i", st.counts), flags]

    def _restore(self, f):
        from ggins.nav.aided import AidedState
        flags = [bool(b) for b in f["flags"]]
        if not set(f["flags"]) <= {0, 1}:
            raise ValueError("Boolean flags other than 0 and 1")
        nav = fmunav.state(f)
        aided = None
        if nav is None:
            if f["F"] or f["B"]:
                raise ValueError("a linearisation without a navigator state")
            if f["P"]:        # built, not stepped: its initial state
                aided = fmuaiding.aided_navigator(self._params(f["values"]),
                                                 lambda m: self._log(m, "warning"))
        else:
            if len(f["steps"]) != 3:
                raise ValueError("the filter's step counters are missing")
            k_lin, k_P, every = f["steps"]
            if not (0 <= k_lin <= nav.k and 0 <= k_P <= nav.k and every >= 0) or \
                    min(f["counts"], default=0) < 0:
                raise ValueError("filter step counters or measurement counts out of range")
            p = self._params(f["values"])
            aided = fmuaiding.aided_navigator(p, lambda m: self._log(m, "warning"))
            check_filter(f["P"], f["e"], f["bias"], aided.get_state().P, p["L"])
            aided.set_state(AidedState(nav, f["P"], f["e"], f["bias"], f["F"] or None,
                                       f["B"] or None, k_lin, k_P, every or None, f["counts"]))
            o = self._out0
            if list(aided.outputs()) != list(f["values"][o:o + self._nout]):
                raise ValueError("its outputs are not those of its navigator state")

        def apply():      # the sigmas and estimates: from P and e, never from the blob
            self._aided, self._flags.values[:] = aided, flags
            self._h = None if aided is None else aided.nav.get_state().h
            if aided is not None:
                self._publish()
        return apply
