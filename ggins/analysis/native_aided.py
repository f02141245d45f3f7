"""The native GGAidedNavigator FMU (native/ggaided_*.c) as a consistency run reads it.

``NativeAided`` drives the FMU through ggins.fmi.fmiclient and offers the part of
ggins.nav.aided.AidedNavigator's interface that ``ggins.analysis.consistency.run`` reads:
``step``, ``outputs``, ``report``, ``P``, ``e``, ``bias``, ``counts`` and
``instrument_errors``. The covariance and the estimated biases are the FMU's outputs;
the estimate ``e`` is zero (the closed loop feeds every navigation and bias error back
after each update, and the native filter has no baro-bias dynamics: scenarios that
need them are refused, ggins.master.plan.native_aided_problem). The counts of refused
measurements are the FMU's log messages; a valid sample from the navigator's ORDER-th
step on is accepted unless refused (the aiding of a consistency run is always finite).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ggins import INPUT_NAMES, OUTPUT_NAMES
from ggins.fmi.artifacts import navigator_fmu
from ggins.fmi.fmiclient import Slave
from ggins.fmi.variables import INSTRUMENT_ERRORS, AIDED_NATIVE
from ggins.nav import error_model as em
from ggins.nav.aiding import AIDING_FLAGS, AIDING_REALS
from ggins.nav.navigator import ORDER

#: The measurements of a sample's flags (AIDING_FLAGS order).
_BY_FLAG = (("baro",), ("gnss_r", "gnss_v"), ("star_tracker",))
_BIASES = tuple(n for n, _, _ in INSTRUMENT_ERRORS)
_P = AIDED_NATIVE.group("P").elements


def fmu_path(fmu_dir, navigator: str = "native") -> Path:
    """The native GGAidedNavigator FMU in fmu_dir ("native": FMI 2.0, "native-fmi3")."""
    return navigator_fmu(fmu_dir, navigator, aided=True)


class NativeAided:
    """The native aided navigator of GGAidedNavigator's ``parameters`` {name: value}
    (ggins.master.plan.aided_parameters and the start), an FMU at ``fmu``."""

    def __init__(self, fmu, parameters: dict):
        self.slave = Slave(fmu, "aided", keep_log=None)
        try:
            self.slave.initialise(parameters)
            self._in = self.slave.inputs(INPUT_NAMES + AIDING_REALS)
            self._flags = self.slave.flags(AIDING_FLAGS)
            self._out = self.slave.outputs(OUTPUT_NAMES + _BIASES + _P)
        except BaseException:
            self.slave.close()
            raise
        self._used = {n for n in ("baro", "gnss_r", "gnss_v", "star_tracker")
                      if parameters[_SIGMA[n]] > 0 and (n[:4] != "gnss" or min(
                          parameters["gnss_sigma_r"], parameters["gnss_sigma_v"]) > 0)}
        self._seen = {n: 0 for n in self._used}
        self._k, self._fresh = 0, False
        self.e = np.zeros(em.N_FILTER)

    def step(self, readings, h, sample) -> None:
        self._in.write(np.r_[readings, sample.reals()])
        self._flags.write(list(sample.flags()))
        status = self.slave.step(self._k * h, h)
        if status != 0:
            raise RuntimeError(f"native aided navigator: doStep at t = {self._k * h!r} s "
                               f"returned {status}{self.slave.log_tail(3)}")
        if self._k >= ORDER:
            for valid, names in zip(sample.flags(), _BY_FLAG):
                for n in names:
                    if valid and n in self._used:
                        self._seen[n] += 1
        self._k += 1
        self._fresh = False

    def _values(self) -> np.ndarray:
        if not self._fresh:
            self._out.read()
            self._fresh = True
        return self._out.values

    def outputs(self) -> np.ndarray:
        return self._values()[:len(OUTPUT_NAMES)].copy()

    def report(self) -> np.ndarray:
        """The navigator's 16 coordinates (w, q, r, v, g) from the outputs."""
        o = self._values()
        return np.r_[o[9:12], o[12:16], o[0:9]]

    @property
    def P(self) -> np.ndarray:
        n = len(OUTPUT_NAMES) + len(_BIASES)
        return self._values()[n:].reshape(em.N_FILTER, em.N_FILTER).copy()

    @property
    def bias(self) -> np.ndarray:
        n = len(OUTPUT_NAMES)
        return self._values()[n:n + len(_BIASES)].copy()

    def instrument_errors(self):
        return np.r_[self.bias, 0.0], np.sqrt(np.maximum(np.diag(self.P)[em.N_NAV:], 0.0))

    @property
    def counts(self) -> dict:
        refused = {n: sum(f" {n} measurement refused" in m for _, m in self.slave.log)
                   for n in self._used}
        return {n: [self._seen[n] - refused[n], refused[n]] for n in self._used}

    def close(self) -> None:
        self.slave.close()


_SIGMA = {"baro": "baro_sigma", "gnss_r": "gnss_sigma_r", "gnss_v": "gnss_sigma_v",
          "star_tracker": "st_sigma"}
