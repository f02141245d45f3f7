"""Vehicle → GGSensor → GGNavigator, with the sensor's feedthrough ordered within each step.

At each communication point t_k: read the vehicle's outputs (its kinematic state at
t_k), set them on GGSensor, read its readings (at t_k: direct feedthrough), set them
on GGNavigator, then step all three from t_k. The navigator therefore gets the
reading at t_k for its step from t_k, as with GGTruth: no step of lag. ``order =
"jacobi"`` instead reads every output before setting any input, as a master that
ignores the feedthrough does: the navigator then gets the reading of t_{k-1}.

    python chain.py [--duration S] [--step S] [--substeps N] [--fmus DIR] [--vehicle FMU]

runs the three FMUs (``--fmus``: GGSensor.fmu and GGNavigator.fmu, e.g. from ``ggins
build``; ``--vehicle``: RigidBodyVehicle.fmu) or, without ``--fmus``, the same chain in
process (rigidbody.RigidBody, ggins.sensor.Sensor, ggins.navigator.Navigator), and
prints the navigator's peak errors against the vehicle and the vehicle's own
consistency (consistency.py).
"""
from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import consistency  # noqa: E402
import rigidbody  # noqa: E402
from ggins import INPUT_NAMES, OUTPUT_NAMES  # noqa: E402
from ggins import sensor as sn  # noqa: E402
from ggins.rotation import attitude_error  # noqa: E402

#: GGSensor's field for this vehicle: the vehicle's own J2 Earth (WGS-84 constants).
SENSOR_PARAMETERS = {"J3": 0.0, "J4": 0.0}
START_UP = 6     # the navigator's first reports extrapolate from fewer samples
CHANNELS = ("position", "velocity", "rate", "attitude")


class Run(NamedTuple):
    """A chain run, sampled at every communication point t_k, k = 0..n."""
    h: float                 # communication step [s]
    vehicle: np.ndarray      # (n+1, 19) vehicle outputs, sensor.KINEMATIC_NAMES order
    readings: np.ndarray     # (n+1, 18) GGSensor readings handed to the navigator at t_k
    nav: np.ndarray          # (n+1, 19) navigator outputs, ggins.OUTPUT_NAMES order


def nav_parameters(u, g0, L=0.1, omega_e=rigidbody.OMEGA):
    """GGNavigator's parameters from the vehicle's outputs u (19) and the sensor's g (3) at t0."""
    p = {"L": L, "omega_e": omega_e}
    for dst, src in (("r0", 0), ("v0", 3), ("w0", 13)):
        p.update({f"{dst}_{a}": float(u[src + i]) for i, a in enumerate("xyz")})
    p.update({f"g0_{a}": float(g0[i]) for i, a in enumerate("xyz")})
    p.update({f"q0_{a}": float(u[9 + i]) for i, a in enumerate("wxyz")})
    return p


def run_in_process(duration, h=0.01, substeps=4, order="ordered", body=None):
    """The chain without FMI: the same models, the same ordering."""
    from ggins.navigator import Navigator
    body = body or rigidbody.RigidBody()
    s = sn.build({**SENSOR_PARAMETERS, "dt": h})
    n = int(round(duration / h))
    U, A, Y = np.empty((n + 1, 19)), np.empty((n + 1, 18)), np.empty((n + 1, 19))
    u = list(body.outputs())
    prev, g0 = s.sample(0.0, u)
    p = nav_parameters(u, g0)
    vec = lambda k: [p[f"{k}_{a}"] for a in "xyz"]  # noqa: E731
    nav = Navigator(p["L"], p["omega_e"], vec("r0"), vec("v0"), vec("g0"), vec("w0"),
                    [p[f"q0_{a}"] for a in "wxyz"])
    for k in range(n + 1):
        u = list(body.outputs())
        a, _ = s.sample(k * h, u)
        if order == "jacobi":          # the reading of the inputs set one step earlier
            a, prev = prev, a
        U[k], A[k], Y[k] = u, a, nav.outputs()
        if k < n:
            nav.step(A[k].tolist(), h)
            body.advance(k * h, h, substeps)
    return Run(h, U, A, Y)


class FMU:
    """One FMU instance on fmpy's low-level API; its log kept in ``log``."""

    def __init__(self, path, name):
        from fmpy import extract, instantiate_fmu, read_model_description
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.log = []
        self._dir = extract(str(path))
        logger = lambda c, i, status, cat, msg: self.log.append((status, msg.decode()))  # noqa: E731
        self.fmu = instantiate_fmu(self._dir, self.md, "CoSimulation", logger=logger,
                                   debug_logging=True)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()

    def set(self, names, values):
        self.fmu.setReal([self.vr[n] for n in names], [float(x) for x in values])

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def parameters(self, values):
        for name, x in values.items():
            setter = {"Integer": self.fmu.setInteger, "String": self.fmu.setString}.get(
                self.types[name], self.fmu.setReal)
            setter([self.vr[name]], [x])

    def close(self):
        try:
            self.fmu.terminate()
            self.fmu.freeInstance()
        finally:
            shutil.rmtree(self._dir, ignore_errors=True)


def run_fmus(vehicle_fmu, sensor_fmu, nav_fmu, duration, h=0.01, substeps=4, order="ordered"):
    """The chain through the three FMUs: a Run."""
    kin, outs = sn.KINEMATIC_NAMES, (*INPUT_NAMES, *sn.GRAVITY_NAMES)
    fmus = []
    try:
        veh = FMU(vehicle_fmu, "vehicle")
        fmus.append(veh)
        sen = FMU(sensor_fmu, "sensor")
        fmus.append(sen)
        nav = FMU(nav_fmu, "nav")
        fmus.append(nav)
        veh.parameters({"substeps": substeps})
        sen.parameters({**SENSOR_PARAMETERS, "dt": h})
        veh.fmu.exitInitializationMode()
        sen.fmu.exitInitializationMode()
        u = veh.get(kin)                  # initialise the navigator from the system at t0
        sen.set(kin, u)
        y = sen.get(outs)
        nav.parameters(nav_parameters(u, y[18:21]))
        nav.fmu.exitInitializationMode()
        n = int(round(duration / h))
        U, A, Y = np.empty((n + 1, 19)), np.empty((n + 1, 18)), np.empty((n + 1, 19))
        for k in range(n + 1):
            u = veh.get(kin)
            if order == "jacobi":
                a = sen.get(INPUT_NAMES)        # of the inputs set at t_{k-1}
                sen.set(kin, u)
            else:
                sen.set(kin, u)                 # feedthrough: set, then read, at t_k
                a = sen.get(INPUT_NAMES)
            U[k], A[k], Y[k] = u, a, nav.get(OUTPUT_NAMES)
            if k < n:
                nav.set(INPUT_NAMES, a)
                for f in (veh, sen, nav):
                    f.fmu.doStep(k * h, h)
        return Run(h, U, A, Y)
    finally:
        for f in fmus:
            f.close()


def peak_errors(run, skip=START_UP):
    """Peak navigation errors against the vehicle after the start-up: position [m],
    velocity [m/s], rate [rad/s], attitude [rad]."""
    U, Y = run.vehicle[skip:], run.nav[skip:]
    return {"position": np.linalg.norm(Y[:, 0:3] - U[:, 0:3], axis=1).max(),
            "velocity": np.linalg.norm(Y[:, 3:6] - U[:, 3:6], axis=1).max(),
            "rate": np.linalg.norm(Y[:, 9:12] - U[:, 13:16], axis=1).max(),
            "attitude": attitude_error(U[:, 9:13], Y[:, 12:16]).max()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--step", type=float, default=0.01)
    ap.add_argument("--substeps", type=int, nargs="+", default=[1, 2, 4, 8])
    ap.add_argument("--fmus", type=Path, help="folder of GGSensor.fmu and GGNavigator.fmu")
    ap.add_argument("--vehicle", type=Path, help="RigidBodyVehicle.fmu (with --fmus)")
    ap.add_argument("--order", choices=["ordered", "jacobi"], default="ordered")
    a = ap.parse_args(argv)
    print(f"{a.duration:g} s at h = {a.step:g} s, {a.order}, "
          f"{'FMUs' if a.fmus else 'in process'}; peaks after {START_UP} samples")
    print("substeps | navigator errors: position m, velocity m/s, rate rad/s, attitude rad "
          "|| predicted from the vehicle's rate inconsistency: the same four "
          "|| vehicle inconsistency: r-int(v) m, v-int(acc) m/s, w-int(dw) rad/s")
    for ss in a.substeps:
        wall = time.perf_counter()
        if a.fmus:
            r = run_fmus(a.vehicle, a.fmus / "GGSensor.fmu", a.fmus / "GGNavigator.fmu",
                         a.duration, a.step, ss, a.order)
        else:
            r = run_in_process(a.duration, a.step, ss, a.order)
        wall = time.perf_counter() - wall
        e = peak_errors(r)
        p = consistency.peaks(consistency.propagate(r), START_UP)
        c = consistency.peaks(consistency.inconsistency(r))
        print(f"{ss:8d} | " + " ".join(f"{e[k]:.2e}" for k in CHANNELS) + " || "
              + " ".join(f"{p[k]:.2e}" for k in CHANNELS) + " || "
              + " ".join(f"{c[k]:.2e}" for k in ("position", "velocity", "rate"))
              + f"   [{wall:.1f} s, {wall / (len(r.nav) - 1) * 1e6:.0f} us/step]")


if __name__ == "__main__":
    main()
