"""One FMI client: an FMU instance on fmpy's low-level API, FMI 2.0 or 3.0.

The project's master (``ggins.master.cosim``), the example vehicle chain and the tests all
drive FMUs through :class:`Slave`. It knows the few things every host must get right:

* the archive is extracted into a folder of its own and removed by :meth:`Slave.close`,
  which also terminates and frees the instance (a host that leaves an instance behind
  is what makes pythonfmu abort at process exit);
* every message the FMU logs is kept (``log``: (status, text)), and a failed call
  raises :class:`FMIError` naming the instance, the call and the last messages;
* variables are named by their FMI 2.0 scalar names in both versions: an FMI 3.0 FMU of
  ggins declares arrays (``a[6,3]``), whose elements ``ggins.fmi.variables`` names
  (``a1_x`` … ``a6_z``), so one list of names serves both;
* per step, reading outputs and setting inputs is one FMI call each, on buffers
  allocated once (:meth:`Slave.outputs`, :meth:`Slave.inputs`).
"""
from __future__ import annotations

import contextlib
import ctypes
import shutil
import tempfile
from collections import deque
from pathlib import Path

import numpy as np

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
STATUS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")


class FMIError(RuntimeError):
    """An FMU that refused a call; ``status`` is the FMI status it returned (or None)."""

    def __init__(self, message: str, status: int | None = None):
        super().__init__(message)
        self.status = status


class _Block:
    """A list of Real variables as one FMI call's value references and a buffer.

    FMI 2.0: one value reference per name. FMI 3.0: the names must cover whole arrays,
    in order; the call then takes the arrays' value references.
    """

    def __init__(self, slave: "Slave", names):
        self.names = tuple(names)
        self.n = len(self.names)
        vrs = slave._value_references(self.names)
        self.vr = (ctypes.c_uint * len(vrs))(*vrs)
        self.buf = (ctypes.c_double * self.n)()
        self.values = np.ctypeslib.as_array(self.buf)     # a view on buf


class Outputs(_Block):
    """Outputs read into ``values`` (a view: each :meth:`read` refills it in place)."""

    def __init__(self, slave, names):
        super().__init__(slave, names)
        self._get = slave._get_real

    def read(self) -> np.ndarray:
        self._get(self.vr, self.buf, self.n)
        return self.values


class Inputs(_Block):
    """Inputs set from ``values``, or from a slice of another buffer (:meth:`connect`)."""

    def __init__(self, slave, names):
        super().__init__(slave, names)
        self._set = slave._set_real

    def connect(self, source: _Block, offset: int = 0) -> None:
        """Take the values from ``source.buf[offset:offset + n]`` (shared memory, no copy)."""
        if offset < 0 or offset + self.n > source.n:
            raise ValueError(f"{self.n} inputs from offset {offset} of {source.n} values")
        self.buf = (ctypes.c_double * self.n).from_buffer(
            source.buf, offset * ctypes.sizeof(ctypes.c_double))
        self.values = np.ctypeslib.as_array(self.buf)

    def write(self, values=None) -> None:
        """setReal of ``values`` (copied into the buffer), or of the buffer as it is."""
        if values is not None:
            self.values[:] = values
        self._set(self.vr, self.buf, self.n)


class Flags:
    """A list of Boolean variables (FMI 2.0): ``values`` read by :meth:`read`, set by
    :meth:`write` (the aiding's *_valid flags, a few per step)."""

    def __init__(self, slave: "Slave", names):
        self.names = tuple(names)
        for n in self.names:
            v = slave.variables.get(n)
            if v is None or v.type != "Boolean":
                raise FMIError(f"{slave.path.name}: no Boolean variable named {n!r}")
        self._slave = slave
        self.vr = [slave.variables[n].valueReference for n in self.names]
        self.values = [False] * len(self.names)

    def read(self) -> list:
        try:
            self.values[:] = self._slave.fmu.getBoolean(self.vr)
        except Exception as exc:
            raise self._slave._fail("get of the Boolean outputs", exc) from None
        return self.values

    def write(self, values) -> None:
        try:
            self._slave.fmu.setBoolean(self.vr, [bool(x) for x in values])
        except Exception as exc:
            raise self._slave._fail("set of the Boolean inputs", exc) from None


class Slave:
    """One co-simulation instance of an FMU (FMI 2.0 or 3.0).

    ``variables``: {name: fmpy ModelVariable}; ``fmi``: 2 or 3; ``log``: the FMU's
    messages, (status, text), the last ``keep_log`` of them (``keep_log=None``: all of
    them, in a list, which slices).
    Life cycle: ``Slave(...)`` instantiates; :meth:`enter_initialisation` (start time,
    parameters) and :meth:`exit_initialisation`, or both at once with
    :meth:`initialise`; :meth:`step`; :meth:`close`.
    """

    def __init__(self, fmu_path, instance_name: str = "instance", *, unzip_dir=None,
                 keep_log: int | None = 200):
        from fmpy import extract, read_model_description

        self.path = Path(fmu_path)
        self.name = instance_name
        self.log: deque[tuple[int, str]] | list[tuple[int, str]] = (
            [] if keep_log is None else deque(maxlen=keep_log))
        self._fmu = None
        self._instantiated = False
        self._own_unzip = unzip_dir is None
        self._unzip = None
        try:
            md = read_model_description(str(self.path))
        except Exception as exc:
            raise FMIError(f"{self.path}: not a readable FMU: {exc}") from None
        if md.coSimulation is None:
            raise FMIError(f"{self.path.name}: not a co-simulation FMU")
        self.model_description = md
        self.fmi = 3 if md.fmiVersion.startswith("3") else 2
        self.variables = {v.name: v for v in md.modelVariables}
        self._elements = self._array_elements(md) if self.fmi == 3 else {}
        try:
            if self.path.is_dir():
                self._unzip = str(self.path)
                self._own_unzip = False
            else:
                self._unzip = str(unzip_dir) if unzip_dir else tempfile.mkdtemp(
                    prefix=f"ggins-{instance_name}-")
                extract(str(self.path), self._unzip)
            self._instantiate(md)
        except Exception as exc:
            self.close()
            raise FMIError(f"{self.path.name}: cannot instantiate {instance_name!r}: {exc}"
                           + self.log_tail()) from None
        self._instantiated = True

    # ------------------------------------------------------------- set-up
    def _instantiate(self, md) -> None:
        identifier = md.coSimulation.modelIdentifier
        if self.fmi == 2:
            from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                                   fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                                   fmi2CallbackLoggerTYPE)
            from fmpy import calloc, free

            def logger(component, instance, status, category, message):
                # The message is a printf format; the arguments of a variadic call
                # cannot reach Python, so it is taken as a format without any: '%%' is
                # '%'. (fmpy's formatting proxy keeps one logger for the whole process:
                # the last instance's, which then receives every instance's messages.)
                self._logged(status, message.replace(b"%%", b"%") if message else message)

            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(logger)
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self._callbacks = cb
            f = self._fmu = FMU2Slave(guid=md.guid, unzipDirectory=self._unzip,
                                      modelIdentifier=identifier, instanceName=self.name)
            f.instantiate(callbacks=cb, loggingOn=True)
            self._get = f.fmi2GetReal
            self._set = f.fmi2SetReal
            self._do_step = lambda t, h: f.fmi2DoStep(f.component, t, h, 1)
        else:
            from fmpy.fmi3 import FMU3Slave

            def logger(env, status, category, message):
                self._logged(status, message)

            f = self._fmu = FMU3Slave(guid=md.guid, unzipDirectory=self._unzip,
                                      modelIdentifier=identifier, instanceName=self.name)
            f.instantiate(loggingOn=True, logMessage=logger)
            self._get = f.fmi3GetFloat64
            self._set = f.fmi3SetFloat64
            flags = [ctypes.c_bool() for _ in range(3)]
            last = ctypes.c_double()
            refs = [ctypes.byref(x) for x in (*flags, last)]
            self._do_step = lambda t, h: f.fmi3DoStep(f.component, t, h, True, *refs)

    def _logged(self, status, message) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        self.log.append((int(status), text))

    @staticmethod
    def _array_elements(md) -> dict[str, tuple[str, int]]:
        """{FMI 2.0 element name: (array name, index)} from ggins' variable table of the
        model, if it has one (other FMI 3.0 FMUs are named by their own variables)."""
        from ggins.fmi.variables import FMI3_MODELS
        model = FMI3_MODELS.get(md.modelName)
        if model is None:
            return {}
        return {e: (g.name, i) for g in model.groups for i, e in enumerate(g.elements)}

    def _value_references(self, names) -> list[int]:
        """Value references of one block of Real names (see :class:`_Block`)."""
        for n in names:
            if n not in self.variables and n not in self._elements:
                raise FMIError(f"{self.path.name}: no variable named {n!r}")
        if self.fmi == 2:
            return [self.variables[n].valueReference for n in names]
        vrs, i, names = [], 0, list(names)
        while i < len(names):
            name = names[i]
            if name in self.variables:
                array, size = name, 1
                var = self.variables[name]
                for d in var.dimensions or ():
                    size *= int(d.start) if d.start is not None else 1
            else:
                array, index = self._elements[name]
                var = self.variables[array]
                size = sum(1 for a, _ in self._elements.values() if a == array)
                if index != 0 or names[i:i + size] != [e for e, (a, _) in
                                                       self._elements.items() if a == array]:
                    raise FMIError(f"{self.path.name} (FMI 3.0): {name!r} is an element of "
                                   f"{array!r}; name all of its elements, in order")
            vrs.append(var.valueReference)
            i += size
        return vrs

    def outputs(self, names) -> Outputs:
        """A block of outputs (or any Real variables) to read each step."""
        return Outputs(self, names)

    def inputs(self, names) -> Inputs:
        """A block of inputs to set each step."""
        return Inputs(self, names)

    def flags(self, names) -> Flags:
        """A block of Boolean variables to read or set each step."""
        return Flags(self, names)

    def _get_real(self, vr, buf, n) -> None:
        try:
            if self.fmi == 2:
                self._get(self._fmu.component, vr, len(vr), buf)
            else:
                self._get(self._fmu.component, vr, len(vr), buf, n)
        except Exception as exc:
            raise self._fail("get of the outputs", exc) from None

    def _set_real(self, vr, buf, n) -> None:
        try:
            if self.fmi == 2:
                self._set(self._fmu.component, vr, len(vr), buf)
            else:
                self._set(self._fmu.component, vr, len(vr), buf, n)
        except Exception as exc:
            raise self._fail("set of the inputs", exc) from None

    def get(self, names) -> np.ndarray:
        """Real values by name (a new array; for per-step reads use :meth:`outputs`)."""
        return self.outputs(names).read().copy()

    def set(self, names, values) -> None:
        """Set Real values by name."""
        self.inputs(names).write(np.asarray(values, float))

    def set_parameters(self, values: dict) -> None:
        """Set parameters by name, each by its declared type (Real, Integer, Boolean,
        String; FMI 3.0: Float64, Int64/Int32, Boolean, String; arrays take a sequence)."""
        f = self._fmu
        for name, value in self._arrays(values).items():
            var = self.variables.get(name)
            if var is None:
                if name in self._elements:
                    raise FMIError(f"{self.path.name} (FMI 3.0): {name!r} is an element of "
                                   f"{self._elements[name][0]!r}; set the whole array")
                raise FMIError(f"{self.path.name}: no parameter named {name!r}")
            vr, kind = [var.valueReference], var.type
            seq = list(np.ravel(value)) if not isinstance(value, str) else [value]
            try:
                if kind in ("Real", "Float64", "Float32"):
                    (f.setReal if self.fmi == 2 else f.setFloat64)(vr, [float(x) for x in seq])
                elif kind in ("Integer", "Enumeration", "Int32"):
                    (f.setInteger if self.fmi == 2 else f.setInt32)(vr, [int(x) for x in seq])
                elif kind == "Int64":
                    f.setInt64(vr, [int(x) for x in seq])
                elif kind == "Boolean":
                    f.setBoolean(vr, [bool(x) for x in seq])
                elif kind == "String":
                    f.setString(vr, [str(x) for x in seq])
                else:
                    raise FMIError(f"{self.path.name}: {name!r} has type {kind}, which "
                                   "this client does not set")
            except FMIError:
                raise
            except Exception as exc:
                raise self._fail(f"setting {name} = {value!r}", exc) from None

    def _arrays(self, values: dict) -> dict:
        """FMI 3.0: the FMI 2.0 element names among ``values`` gathered into their arrays
        (every element of an array given: the array; some: left for set_parameters to
        refuse, naming the array)."""
        if not self._elements:
            return values
        out, arrays = {}, {}
        for name, value in values.items():
            if name in self._elements and name not in self.variables:
                array, index = self._elements[name]
                arrays.setdefault(array, {})[index] = value
            else:
                out[name] = value
        for array, given in arrays.items():
            size = sum(1 for a, _ in self._elements.values() if a == array)
            if len(given) == size:
                out[array] = [given[i] for i in range(size)]
            else:
                out.update({e: given[i] for e, (a, i) in self._elements.items()
                            if a == array and i in given})
        return out

    # ------------------------------------------------------------- life cycle
    def enter_initialisation(self, parameters: dict | None = None,
                             start_time: float = 0.0) -> None:
        """Set the parameters and enter Initialization Mode at ``start_time`` [s]."""
        f = self._fmu
        try:
            if self.fmi == 2:
                f.setupExperiment(startTime=start_time)
                self.set_parameters(parameters or {})
                f.enterInitializationMode()
            else:
                f.enterInitializationMode(startTime=start_time)
                self.set_parameters(parameters or {})
        except FMIError:
            raise
        except Exception as exc:
            raise self._fail("initialisation", exc) from None

    def exit_initialisation(self) -> None:
        try:
            self._fmu.exitInitializationMode()
        except Exception as exc:
            raise self._fail("initialisation", exc) from None

    def initialise(self, parameters: dict | None = None, start_time: float = 0.0) -> None:
        self.enter_initialisation(parameters, start_time)
        self.exit_initialisation()

    def step(self, t: float, h: float) -> int:
        """doStep from t [s] over h [s]: OK or WARNING; FMIError for any other status."""
        try:
            return self._do_step(t, h)
        except Exception as exc:
            raise self._fail(f"doStep at t = {t:.6g} s", exc) from None

    def step_status(self, t: float, h: float) -> int:
        """doStep from t [s] over h [s], returning the FMI status whatever it is (OK,
        WARNING, DISCARD, ERROR, ...; the log says why) instead of raising: for a host
        that retries a discarded step, and for tests of the refusals."""
        try:
            return self._do_step(t, h)
        except Exception as exc:
            if getattr(exc, "status", None) is None:
                raise self._fail(f"doStep at t = {t:.6g} s", exc) from None
            return exc.status

    def log_tail(self, n: int = 5) -> str:
        """' -- FMU log: ...' with the last n messages, or '' (for error messages)."""
        tail = "; ".join(f"[{STATUS[s] if 0 <= s < len(STATUS) else s}] {m}"
                         for s, m in list(self.log)[-n:])
        return f" -- FMU log: {tail}" if tail else ""

    def _fail(self, what: str, exc: Exception) -> FMIError:
        return FMIError(f"{self.name} ({self.path.name}): {what} failed: {exc}"
                        + self.log_tail(), getattr(exc, "status", None))

    @property
    def fmu(self):
        """The fmpy FMU2Slave or FMU3Slave, for calls this client does not wrap."""
        return self._fmu

    def close(self) -> None:
        """terminate, freeInstance, and remove the extracted copy (safe to call twice)."""
        if self._instantiated:
            with contextlib.suppress(Exception):
                self._fmu.terminate()
            with contextlib.suppress(Exception):
                self._fmu.freeInstance()
            self._instantiated = False
        if self._unzip and self._own_unzip:
            shutil.rmtree(self._unzip, ignore_errors=True)
        self._unzip = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
