"""GGNavigator: the gyro-free navigator as an FMI 2.0 co-simulation slave (pythonfmu).

The slave only moves values in and out of :class:`ggins.navigator.Navigator`
(the seed's ideal algorithm, Tsai 1998, eqs. 10-14); the physics lives there.

Variables, in value-reference order
    parameters (fixed): ``L`` [m] baseline, ``omega_e`` [rad/s] Earth rate,
        initial state ``r0_x r0_y r0_z`` [m, ECEF], ``v0_x v0_y v0_z`` [m/s,
        Earth-relative, ECEF axes], ``g0_x g0_y g0_z`` [m/s², gravity incl.
        centrifugal, ECEF axes], ``w0_x w0_y w0_z`` [rad/s, absolute rate, body
        axes], ``q0_w q0_x q0_y q0_z`` (unit quaternion body→ECEF, scalar first).
        The initial-state defaults are GGTruth's default scenario state at t = 0
        (written at build time into ``ggnavigator_build.json``).
    inputs: ``a1_x … a6_z`` [m/s²], the 18 readings (ggins.INPUT_NAMES); the
        value set before ``doStep(t, h)`` is the reading at t.
    outputs: ggins.OUTPUT_NAMES at the current communication point, valid at
        the start too: in Initialization Mode (from the parameters set so far)
        and from its end on.

Failure behaviour: a non-finite input makes doStep return fmi2Discard with the
state unchanged (the log names the input and the time); invalid parameters are
refused at the end of initialisation (logged; every later doStep is discarded);
any exception is logged with its message, never raised into pythonfmu.
(pythonfmu 0.7.0 turns an exception into fmi2Fatal, loses its message and frees
the Python instance, so a later call can crash the host; it has no other way to
return fmi2Error from exitInitializationMode. A refusal is therefore an
error-status log message there, and every later doStep returns fmi2Discard.)
"""
import copy
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.default_experiment import DefaultExperiment

MODEL = "GGNavigator"
BUILD_INFO = "ggnavigator_build.json"

try:  # an exception escaping this module's import would crash the host
    import ggins
    from ggins import fmuslave
    _IMPORT_ERROR = None
except Exception as _exc:  # noqa: BLE001
    ggins = fmuslave = None
    _IMPORT_ERROR = f"{type(_exc).__name__}: {_exc}"

_P, _I, _O = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output
_FIXED, _CONT = Fmi2Variability.fixed, Fmi2Variability.continuous


def _check_build(resources):
    """(build info or None, problem message or None)."""
    if _IMPORT_ERROR is not None:
        return None, f"cannot import ggins ({_IMPORT_ERROR})"
    return fmuslave.check_build(resources, BUILD_INFO)


def _specs(defaults):
    S = fmuslave.RealSpec
    specs = [
        S("L", _P, _FIXED, defaults.get("L", 0.1), "m",
          "gradiometer baseline: distance between the two triads of a pair [m], > 0"),
        S("omega_e", _P, _FIXED, defaults.get("omega_e", 7.292115e-5), "rad/s",
          "Earth rotation rate about ECEF z [rad/s]"),
    ]
    groups = (("r0", "m", "initial position of O, ECEF {a} [m]"),
              ("v0", "m/s", "initial velocity of O relative to the Earth, ECEF {a} [m/s]"),
              ("g0", "m/s2", "initial gravity (incl. centrifugal) at O, ECEF {a} [m/s2]"),
              ("w0", "rad/s", "initial absolute angular rate, body {a} [rad/s]"))
    for p, unit, text in groups:
        for a in "xyz":
            specs.append(S(f"{p}_{a}", _P, _FIXED, defaults[f"{p}_{a}"], unit, text.format(a=a)))
    for a in "wxyz":
        specs.append(S(f"q0_{a}", _P, _FIXED, defaults[f"q0_{a}"], "1",
                       f"initial attitude quaternion body->ECEF, component {a} "
                       "(scalar first; must be unit to 1e-6)"))
    for name in ggins.INPUT_NAMES:
        specs.append(S(name, _I, _CONT, 0.0, "m/s2",
                       fmuslave.reading_description(name) + "; the value at the start of the step"))
    for name in ggins.OUTPUT_NAMES:
        unit, text = fmuslave.STATE_OUTPUTS[name]
        specs.append(S(name, _O, _CONT, 0.0, unit, "navigated " + text))
    return specs


class GGNavigator(Fmi2Slave):
    """Gyro-free strapdown navigator on a canonical gravity gradiometer (18 accelerometers)."""

    author = "ggins"
    description = ("Gyro-free strapdown INS on a canonical gravity gradiometer "
                   "(Tsai 1998, eqs. 6-14): 18 accelerometer readings in, "
                   "position, velocity, gravity, rate, attitude out")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=60.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._rt = None          # SlaveRuntime (values table, logging)
        self._nav = None         # ggins.navigator.Navigator, built in initialisation mode
        self._t0 = 0.0
        self._h = None           # the fixed communication step, from the first step on
        self._built_key = self._build_error = None   # parameters the navigator was built from
        self._mode = "instantiated"   # -> initialising -> initialised | refused | terminated
        self._refusal = None
        self._build_id = None
        try:
            info, problem = _check_build(self.resources)
            if problem is not None:
                self._refuse(problem)
                return
            self._build_id = info["build_id"]
            self.version = info.get("ggins_version")
            self._rt = fmuslave.SlaveRuntime(self, MODEL, _specs(info["defaults"]))
            self._par = [i for i, c in enumerate(self._rt.causality) if c == "parameter"]
            self._in0 = self._rt.index[ggins.INPUT_NAMES[0]]
            self._out0 = self._rt.index[ggins.OUTPUT_NAMES[0]]
            self._nout = len(ggins.OUTPUT_NAMES)
        except Exception as exc:  # noqa: BLE001
            self._refuse(f"instantiation failed: {type(exc).__name__}: {exc}")

    # -- model description --------------------------------------------------------
    def to_xml(self, model_options=dict()):
        if self._rt is None:  # build time only: fail the build with the reason
            raise RuntimeError(f"{MODEL}: cannot build the model description: {self._refusal}")
        root = super().to_xml(model_options)
        starts = {n: self._rt.v[i] for n, i in self._rt.index.items()}
        return fmuslave.finish_model_description(root, self._rt.units, starts)

    # -- helpers ---------------------------------------------------------------
    def _refuse(self, message):
        from pythonfmu.enums import Fmi2Status
        self._mode, self._refusal = "refused", message
        self.log(f"{MODEL}: refused: {message}", Fmi2Status.error)

    def _log(self, msg, status="ok"):
        if self._rt is not None:
            self._rt.log(msg, status)
        else:
            from pythonfmu.enums import Fmi2Status
            self.log(f"{MODEL}: {msg}", getattr(Fmi2Status, status))

    def _params(self):
        v = self._rt.v
        return {self._rt.names[i]: v[i] for i in self._par}

    # -- FMI callbacks (none may raise) -------------------------------------------
    def setup_experiment(self, start_time=0.0, stop_time=None, tolerance=None):
        try:
            if not math.isfinite(start_time):
                self._refuse(f"setupExperiment: start time {start_time!r} is not finite")
            else:
                self._t0 = float(start_time)
        except Exception as exc:  # noqa: BLE001
            self._log(f"setupExperiment: {type(exc).__name__}: {exc}", "error")

    def enter_initialization_mode(self):
        if self._mode == "instantiated":
            self._mode = "initialising"

    def _prepare(self):
        """Build the navigator from the current parameters and publish the outputs at t0.

        Called when outputs are read in Initialization Mode (FMI allows it, and
        masters such as fmpy's container propagate connections there) and at its
        end; rebuilt only when a parameter changed. Returns the refusal message,
        or None.
        """
        v = self._rt.v
        key = tuple(v[i] for i in self._par)
        if key == self._built_key:
            return self._build_error
        self._built_key, self._nav, self._build_error = key, None, None
        p = self._params()
        bad = [f"{k} = {x!r}" for k, x in p.items() if not math.isfinite(x)]
        if bad:
            self._build_error = "parameters not finite: " + ", ".join(bad)
        elif not p["L"] > 0.0:
            self._build_error = f"parameter L = {p['L']!r} m: the baseline must be > 0"
        else:
            from ggins.navigator import Navigator
            vec = lambda k: tuple(p[f"{k}_{a}"] for a in "xyz")  # noqa: E731
            try:
                nav = Navigator(p["L"], p["omega_e"], vec("r0"), vec("v0"), vec("g0"),
                                vec("w0"), tuple(p[f"q0_{a}"] for a in "wxyz"))
                y = nav.outputs()
            except (ValueError, ArithmeticError) as exc:   # overflow of absurd values too
                self._build_error = f"invalid parameters: {exc}"
            else:
                if fmuslave.all_finite(y):
                    self._nav = nav
                    v[self._out0:self._out0 + self._nout] = y
                else:
                    bad = [n for n, x in zip(ggins.OUTPUT_NAMES, y) if not math.isfinite(x)]
                    self._build_error = (f"invalid parameters: the initial state gives "
                                         f"non-finite outputs {', '.join(bad)} (out of any "
                                         "physical range?)")
        if self._build_error is not None and self._mode == "initialising":
            self._log(f"initialisation: {self._build_error}", "error")
        return self._build_error

    def exit_initialization_mode(self):
        try:
            if self._mode == "refused":
                self._log(f"exitInitializationMode: refused earlier: {self._refusal}", "error")
                return
            self._mode = "exiting"      # _prepare logs once, as the refusal below
            problem = self._prepare()
            if problem is not None:
                self._refuse(problem)
                return
            self._rt.end_initialisation()
            self._mode = "initialised"
        except Exception as exc:  # noqa: BLE001
            self._refuse(f"exitInitializationMode: {type(exc).__name__}: {exc}")

    def do_step(self, current_time, step_size):
        try:
            if self._mode != "initialised":
                self._log(f"doStep(t={current_time!r} s): not running ({self._mode}"
                          + (f": {self._refusal}" if self._refusal else "") + ")", "error")
                return False
            nav = self._nav
            if not (step_size > 0.0 and math.isfinite(step_size)):
                self._log(f"doStep(t={current_time!r} s): step size {step_size!r} s must be "
                          "positive and finite; step refused, state unchanged", "discard")
                return False
            h = self._h
            if h is not None and step_size != h and abs(step_size - h) <= 1e-9 * h:
                step_size = h   # rounding in the host's step arithmetic: the fixed step
            expected = self._t0 + nav.t
            if not abs(current_time - expected) <= 0.25 * step_size:
                self._log(f"doStep(t={current_time!r} s): the navigator is at t = {expected!r} s; "
                          "a step was skipped or repeated without restoring the FMU state; "
                          "step refused, state unchanged", "discard")
                return False
            v, i0 = self._rt.v, self._in0
            u = v[i0:i0 + 18]
            if not fmuslave.all_finite(u):
                bad = ", ".join(f"{self._rt.names[i0 + j]} = {x!r}" for j, x in enumerate(u)
                                if not math.isfinite(x))
                self._log(f"doStep(t={current_time!r} s): non-finite input {bad}; "
                          "step refused, state unchanged", "discard")
                return False
            saved = nav.get_state()
            try:
                nav.step(u, step_size)
                y = nav.outputs()
                if not fmuslave.all_finite(y):
                    bad = [n for n, x in zip(ggins.OUTPUT_NAMES, y) if not math.isfinite(x)]
                    raise ValueError(f"the step gives non-finite outputs {', '.join(bad)} "
                                     "(readings out of any physical range?)")
            except (ValueError, ArithmeticError) as exc:  # e.g. a changed step size
                nav.set_state(saved)
                self._log(f"doStep(t={current_time!r} s): {exc}; step refused, state unchanged",
                          "discard")
                return False
            except BaseException:
                nav.set_state(saved)
                raise
            o = self._out0
            v[o:o + self._nout] = y
            self._h = step_size
            return True
        except Exception as exc:  # noqa: BLE001
            self._log(f"doStep(t={current_time!r} s): {type(exc).__name__}: {exc}", "error")
            return False

    def terminate(self):
        if self._mode == "initialised":
            self._mode = "terminated"

    def get_real(self, vrs):
        try:
            if self._mode == "initialising":
                self._prepare()
            return self._rt.get_real(vrs)
        except Exception as exc:  # noqa: BLE001 (also: refused at instantiation)
            self._log(f"getReal: {type(exc).__name__}: {exc}", "error")
            return [math.nan] * len(vrs)

    def set_real(self, vrs, values):
        try:
            self._rt.set_real(vrs, values)
        except Exception as exc:  # noqa: BLE001
            self._log(f"setReal: {type(exc).__name__}: {exc}", "error")

    def _no_such(self, kind, vrs, n=None):
        self._log(f"{kind}: this FMU has no variables of that type (value references "
                  f"{list(vrs)})", "error")
        return n

    def get_integer(self, vrs):
        return self._no_such("getInteger", vrs, [0] * len(vrs))

    def get_boolean(self, vrs):
        return self._no_such("getBoolean", vrs, [False] * len(vrs))

    def get_string(self, vrs):
        return self._no_such("getString", vrs, [""] * len(vrs))

    def set_integer(self, vrs, values):
        self._no_such("setInteger", vrs)

    def set_boolean(self, vrs, values):
        self._no_such("setBoolean", vrs)

    def set_string(self, vrs, values):
        self._no_such("setString", vrs)

    # -- FMU state: the WHOLE internal state, so a rollback continues bit-identically
    def _get_fmu_state(self):
        try:
            return {"model": MODEL, "build_id": self._build_id,
                    "mode": self._mode, "refusal": self._refusal, "t0": self._t0,
                    "h": self._h, "v": list(self._rt.v) if self._rt else None,
                    "writable": list(self._rt.writable) if self._rt else None,
                    "nav": copy.deepcopy(self._nav.get_state()) if self._nav else None}
        except Exception as exc:  # noqa: BLE001
            self._log(f"getFMUstate: {type(exc).__name__}: {exc}", "error")
            return {"invalid": f"getFMUstate failed: {exc}"}

    def _set_fmu_state(self, state):
        try:
            if not isinstance(state, dict) or "invalid" in state:
                why = state.get("invalid") if isinstance(state, dict) else repr(type(state))
                self._log(f"setFMUstate: unusable state ({why}); state unchanged", "error")
                return
            if state.get("model") != MODEL or state.get("build_id") != self._build_id:
                self._log(f"setFMUstate: state of {state.get('model')} build "
                          f"{state.get('build_id')} cannot be restored into {MODEL} build "
                          f"{self._build_id}; state unchanged", "error")
                return
            if self._rt is None:
                self._log("setFMUstate: instance refused earlier; state unchanged", "error")
                return
            nav = self._nav
            if state["nav"] is not None:
                if nav is None:   # restoring into a fresh instance: rebuild, then overwrite
                    from ggins.navigator import Navigator
                    p = {self._rt.names[i]: state["v"][i] for i in self._par}
                    vec = lambda k: tuple(p[f"{k}_{a}"] for a in "xyz")  # noqa: E731
                    nav = Navigator(p["L"], p["omega_e"], vec("r0"), vec("v0"), vec("g0"),
                                    vec("w0"), tuple(p[f"q0_{a}"] for a in "wxyz"))
                nav.set_state(copy.deepcopy(state["nav"]))
            else:
                nav = None
            self._nav = nav
            self._rt.v[:] = state["v"]
            self._rt.writable[:] = state["writable"]
            self._mode, self._refusal, self._t0 = state["mode"], state["refusal"], state["t0"]
            self._h = state["h"]
        except Exception as exc:  # noqa: BLE001
            self._log(f"setFMUstate: {type(exc).__name__}: {exc}", "error")

    @staticmethod
    def _fmu_state_to_bytes(state):
        try:
            return fmuslave.state_to_bytes(state)
        except Exception:  # noqa: BLE001 (static: cannot log; an empty blob is refused on restore)
            return b""

    @staticmethod
    def _fmu_state_from_bytes(blob):
        try:
            return fmuslave.state_from_bytes(blob)
        except Exception as exc:  # noqa: BLE001
            return {"invalid": f"{type(exc).__name__}: {exc}"}
