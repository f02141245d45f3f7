"""GGTruth: trajectory, gravity field and gradiometer as an FMI 2.0 co-simulation slave.

The slave only moves values out of :class:`ggins.truth.TruthStream` (readings by
seed eq. 6 at every sensor's own position, Tsai 1998); the physics lives in ggins.

Parameters (fixed; set before the end of initialisation)
    ``scenario`` (String, default "flight"): a shipped scenario name (the copy
        inside this FMU is used) or a path to a scenario TOML file.
    ``dt`` [s]: instrument sample interval, which must equal the communication
        step (it sets the noise σ = noise_psd/√dt and the sample index that
        seeds the noise). Negative (default): the scenario's ``step``.
    ``L`` [m]: baseline. Negative (default): the scenario's ``[gradiometer] L``.
    ``noise_psd`` [m/s²/√Hz]: white-noise root PSD of every accelerometer.
        Negative (default): the scenario's; 0 switches noise off.
    ``resolution`` [m/s²]: quantisation step. Negative (default): the
        scenario's; 0 switches quantisation off.
    ``seed`` (Integer): noise seed. Negative (default): the scenario's.
    ``bias1_x … bias6_z`` [m/s²]: bias added to the scenario's bias of each
        channel (default 0).
Outputs (at the current time t; valid at the start too: in Initialization Mode,
from the parameters set so far, and from its end on)
    ``a1_x … a6_z`` [m/s²]: the 18 readings at t (ggins.INPUT_NAMES), and the
    true state under ggins.OUTPUT_NAMES with the navigator's units.

Failure behaviour: invalid parameters (unknown scenario, L = 0, …) are refused at
the end of initialisation with a logged message, and every later doStep is
discarded; a communication step other than dt is discarded with a message; any
exception is logged with its message, never raised into pythonfmu.
(pythonfmu 0.7.0 turns an exception into fmi2Fatal, loses its message and frees
the Python instance, so a later call can crash the host; it has no other way to
return fmi2Error from exitInitializationMode. A refusal is therefore an
error-status log message there, and every later doStep returns fmi2Discard.)
"""
import dataclasses
import math
import os

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, String
from pythonfmu.default_experiment import DefaultExperiment

MODEL = "GGTruth"
BUILD_INFO = "ggtruth_build.json"
DEFAULT_SCENARIO = "flight"

try:  # an exception escaping this module's import would crash the host
    import ggins
    from ggins import fmuslave
    _IMPORT_ERROR = None
except Exception as _exc:  # noqa: BLE001
    ggins = fmuslave = None
    _IMPORT_ERROR = f"{type(_exc).__name__}: {_exc}"

_P, _O = Fmi2Causality.parameter, Fmi2Causality.output
_FIXED, _CONT = Fmi2Variability.fixed, Fmi2Variability.continuous


def _check_build(resources):
    """(build info or None, problem message or None)."""
    if _IMPORT_ERROR is not None:
        return None, f"cannot import ggins ({_IMPORT_ERROR})"
    return fmuslave.check_build(resources, BUILD_INFO)


def _specs():
    S = fmuslave.RealSpec
    specs = [
        S("dt", _P, _FIXED, -1.0, "s", "instrument sample interval [s]; must equal the "
          "communication step; negative: the scenario's step"),
        S("L", _P, _FIXED, -1.0, "m", "gradiometer baseline [m]; negative: the scenario's"),
        S("noise_psd", _P, _FIXED, -1.0, "m/s2/Hz0.5", "white noise of every accelerometer, "
          "root two-sided PSD [m/s2/sqrt(Hz)]; negative: the scenario's; 0: off"),
        S("resolution", _P, _FIXED, -1.0, "m/s2", "quantisation step of the readings "
          "[m/s2]; negative: the scenario's; 0: off"),
    ]
    for name in ggins.INPUT_NAMES:
        specs.append(S("bias" + name[1:], _P, _FIXED, 0.0, "m/s2",
                       f"bias added to the scenario's bias of channel {name} [m/s2]"))
    for name in ggins.INPUT_NAMES:
        specs.append(S(name, _O, _CONT, 0.0, "m/s2", fmuslave.reading_description(name)))
    for name in ggins.OUTPUT_NAMES:
        unit, text = fmuslave.STATE_OUTPUTS[name]
        specs.append(S(name, _O, _CONT, 0.0, unit, "true " + text))
    return specs


class GGTruth(Fmi2Slave):
    """Truth trajectory, gravity field and 18-accelerometer gradiometer."""

    author = "ggins"
    description = ("Truth for the gyro-free gradiometer INS: trajectory, gravity field "
                   "and the 18 accelerometer readings (Tsai 1998, eq. 6) of a scenario")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=60.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._rt = None
        self._stream = None
        self._k = 0              # index of the current sample (t = t0 + k·dt)
        self._dt = None
        self._t0 = 0.0
        self._mode = "instantiated"   # -> initialising -> initialised | refused | terminated
        self._refusal = None
        self._build_id = None
        self.scenario = DEFAULT_SCENARIO
        self.seed = -1
        self._vr_seed = self._vr_scenario = None
        self._built_key = self._build_error = None   # parameters the truth was built from
        try:
            info, problem = _check_build(self.resources)
            if problem is not None:
                self._refuse(problem)
                return
            self._build_id = info["build_id"]
            self.version = info.get("ggins_version")
            self._rt = fmuslave.SlaveRuntime(self, MODEL, _specs())
            self._par = [i for i, c in enumerate(self._rt.causality) if c == "parameter"]
            self._ro = self._rt.index[ggins.INPUT_NAMES[0]]
            self._nro = len(ggins.INPUT_NAMES)
            self._so = self._rt.index[ggins.OUTPUT_NAMES[0]]
            self._nso = len(ggins.OUTPUT_NAMES)
            self.register_variable(Integer(
                "seed", causality=_P, variability=_FIXED,
                description="noise seed; negative: the scenario's",
                getter=lambda: self.seed, setter=self._set_seed))
            self.register_variable(String(
                "scenario", causality=_P, variability=_FIXED,
                description="shipped scenario name (e.g. flight, tumbling) or path to a "
                            "scenario TOML file",
                getter=lambda: self.scenario, setter=self._set_scenario))
            self._vr_seed = self._rt.n
            self._vr_scenario = self._rt.n + 1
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

    def _set_seed(self, value):
        if self._mode not in ("instantiated", "initialising"):
            self._log(f"setInteger: parameter seed cannot be set now (value {value!r} "
                      "ignored)", "warning")
        else:
            self.seed = int(value)

    def _set_scenario(self, value):
        if self._mode not in ("instantiated", "initialising"):
            self._log(f"setString: parameter scenario cannot be set now (value {value!r} "
                      "ignored)", "warning")
        else:
            self.scenario = str(value)

    def _load_scenario(self):
        """The Scenario named by the parameter (this FMU's shipped copy first)."""
        from ggins import scenario as sc
        name = self.scenario.strip()
        if not name:
            raise sc.ScenarioError("parameter scenario is empty (expected a shipped "
                                   "scenario name or a TOML file path)")
        key = name[:-5] if name.endswith(".toml") else name
        own = os.path.join(str(self.resources), "ggins", "scenarios", key + ".toml")
        if os.sep not in name and "/" not in name and os.path.isfile(own) \
                and not os.path.isfile(name):
            with open(own, encoding="utf-8") as f:
                return sc.loads(f.read(), source=key + ".toml", name=key)
        return sc.load(name)

    def _truth(self):
        """(Truth, dt) for the parameters, or raise ValueError with a clear message."""
        v = self._rt.v
        p = {self._rt.names[i]: v[i] for i in self._par}
        bad = [f"{k} = {x!r}" for k, x in p.items() if not math.isfinite(x)]
        if bad:
            raise ValueError("parameters not finite: " + ", ".join(bad))
        s = self._load_scenario()
        g, e = s.gradiometer, s.gradiometer.errors
        dt = s.step if p["dt"] < 0 else p["dt"]
        if not dt > 0:
            raise ValueError(f"parameter dt = {p['dt']!r} s: the sample interval must be > 0 "
                             "(negative: the scenario's step)")
        L = g.L if p["L"] < 0 else p["L"]
        if not L > 0:
            raise ValueError(f"parameter L = {p['L']!r} m: the baseline must be > 0 "
                             "(negative: the scenario's)")
        bias = tuple(b + p["bias" + n[1:]] for b, n in zip(e.bias, ggins.INPUT_NAMES))
        errors = dataclasses.replace(
            e, bias=bias,
            noise_psd=e.noise_psd if p["noise_psd"] < 0 else p["noise_psd"],
            resolution=e.resolution if p["resolution"] < 0 else p["resolution"],
            seed=e.seed if self.seed < 0 else self.seed)
        s = dataclasses.replace(s, gradiometer=dataclasses.replace(g, L=L, errors=errors))
        return s.truth(dt), dt

    def _publish(self):
        """Outputs <- sample k; raises ValueError (outputs unchanged) if not finite."""
        readings, state = self._stream.at(self._k)
        r, s = readings.tolist(), state.tolist()
        if not (fmuslave.all_finite(r) and fmuslave.all_finite(s)):
            bad = [n for n, x in zip((*ggins.INPUT_NAMES, *ggins.OUTPUT_NAMES), r + s)
                   if not math.isfinite(x)]
            raise ValueError(f"non-finite outputs {', '.join(bad)} at t = "
                             f"{self._t0 + self._k * self._dt!r} s (parameters out of any "
                             "physical range?)")
        v = self._rt.v
        v[self._ro:self._ro + self._nro] = r
        v[self._so:self._so + self._nso] = s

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
        """Build the truth from the current parameters and publish the outputs at t0.

        Called when outputs are read in Initialization Mode (FMI allows it, and
        masters such as fmpy's container propagate connections there) and at its
        end; rebuilt only when a parameter changed. Returns the refusal message,
        or None.
        """
        from ggins.truth import TruthStream
        ix = self._par
        key = (tuple(self._rt.v[i] for i in ix), self.seed, self.scenario, self._t0)
        if key == self._built_key:
            return self._build_error
        self._built_key, self._stream, self._build_error = key, None, None
        try:
            truth, dt = self._truth()
            self._dt, self._k = dt, 0
            self._stream = TruthStream(truth, self._t0, dt)
            self._publish()
        except (ValueError, ArithmeticError) as exc:   # ScenarioError is a ValueError
            self._stream = None
            self._build_error = f"invalid parameters: {exc}"
            if self._mode == "initialising":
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
            dt = self._dt
            if not abs(step_size - dt) <= 1e-9 * dt:
                self._log(f"doStep(t={current_time!r} s): communication step {step_size!r} s "
                          f"differs from the instrument sample interval dt = {dt!r} s (set "
                          "parameter dt); step refused, state unchanged", "discard")
                return False
            expected = self._t0 + self._k * dt
            if not abs(current_time - expected) <= 0.25 * dt:
                self._log(f"doStep(t={current_time!r} s): the truth is at t = {expected!r} s; "
                          "a step was skipped or repeated without restoring the FMU state; "
                          "step refused, state unchanged", "discard")
                return False
            self._k += 1
            try:
                self._publish()
            except ValueError as exc:
                self._k -= 1
                self._log(f"doStep(t={current_time!r} s): {exc}; step refused, state "
                          "unchanged", "discard")
                return False
            except Exception:
                self._k -= 1
                raise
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

    def _get_other(self, kind, vrs, vr_ok, value, default):
        """getInteger (seed) / getString (scenario): the only variable of each type."""
        out = []
        for vr in vrs:
            if vr == vr_ok:
                out.append(value)
            else:
                self._log(f"{kind}: no such variable with value reference {vr}", "error")
                out.append(default)
        return out

    def _set_other(self, kind, vrs, values, vr_ok, setter):
        for vr, x in zip(vrs, values):
            if vr == vr_ok:
                setter(x)
            else:
                self._log(f"{kind}: no such variable with value reference {vr}", "error")

    def get_integer(self, vrs):
        try:
            return self._get_other("getInteger", vrs, self._vr_seed, self.seed, 0)
        except Exception as exc:  # noqa: BLE001
            self._log(f"getInteger: {type(exc).__name__}: {exc}", "error")
            return [0] * len(vrs)

    def get_string(self, vrs):
        try:
            return self._get_other("getString", vrs, self._vr_scenario, self.scenario, "")
        except Exception as exc:  # noqa: BLE001
            self._log(f"getString: {type(exc).__name__}: {exc}", "error")
            return [""] * len(vrs)

    def set_integer(self, vrs, values):
        try:
            self._set_other("setInteger", vrs, values, self._vr_seed, self._set_seed)
        except Exception as exc:  # noqa: BLE001
            self._log(f"setInteger: {type(exc).__name__}: {exc}", "error")

    def set_string(self, vrs, values):
        try:
            self._set_other("setString", vrs, values, self._vr_scenario, self._set_scenario)
        except Exception as exc:  # noqa: BLE001
            self._log(f"setString: {type(exc).__name__}: {exc}", "error")

    def get_boolean(self, vrs):
        self._log(f"getBoolean: this FMU has no Boolean variables ({list(vrs)})", "error")
        return [False] * len(vrs)

    def set_boolean(self, vrs, values):
        self._log(f"setBoolean: this FMU has no Boolean variables ({list(vrs)})", "error")

    # -- FMU state: the WHOLE internal state, so a rollback continues bit-identically
    def _get_fmu_state(self):
        try:
            st = self._stream
            cache = None if st is None else (st._start, st._readings, st._states)
            return {"model": MODEL, "build_id": self._build_id,
                    "mode": self._mode, "refusal": self._refusal, "t0": self._t0,
                    "k": self._k, "dt": self._dt, "seed": self.seed, "scenario": self.scenario,
                    "v": list(self._rt.v) if self._rt else None,
                    "writable": list(self._rt.writable) if self._rt else None,
                    # chunks are replaced, never written in place: references suffice
                    "stream": None if st is None else (st.truth, st.t0, st.h, st.chunk),
                    "cache": cache}
        except Exception as exc:  # noqa: BLE001
            self._log(f"getFMUstate: {type(exc).__name__}: {exc}", "error")
            return {"invalid": f"getFMUstate failed: {exc}"}

    def _set_fmu_state(self, state):
        try:
            if not isinstance(state, dict) or "invalid" in state:
                why = state.get("invalid") if isinstance(state, dict) else repr(type(state))
                self._log(f"setFMUstate: unusable state ({why}); state unchanged", "error")
                return
            if (state.get("model") != MODEL or state.get("build_id") != self._build_id
                    or self._rt is None):
                self._log(f"setFMUstate: state of {state.get('model')} build "
                          f"{state.get('build_id')} cannot be restored into this {MODEL} "
                          f"instance (build {self._build_id}); state "
                          "unchanged", "error")
                return
            from ggins.truth import TruthStream
            stream = None
            if state["stream"] is not None:
                stream = TruthStream(*state["stream"])
                stream._start, stream._readings, stream._states = state["cache"]
            self._stream = stream
            self._rt.v[:] = state["v"]
            self._rt.writable[:] = state["writable"]
            self._mode, self._refusal = state["mode"], state["refusal"]
            self._t0, self._k, self._dt = state["t0"], state["k"], state["dt"]
            self.seed, self.scenario = state["seed"], state["scenario"]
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
