"""The native GGSensor's cost per sample against the Python sensor, in one run:
``python -m benchmarks.native_sensor [--samples N] [--repeat R]``.

    python_sensor(kin, p, earth, seed, repeat) -> dict   # ggins.physics.sensor.Sensor.sample
    native_fmu(fmu, kin, p, earth, seed, repeat) -> dict # the native FMI 2.0 FMU via fmpy
    compare(samples, repeat) -> dict                     # both and their ratio

Every cost is one 100 Hz sample of the flight scenario's motion with every instrument
term on (bias, scale factor, nonlinearity, misalignment, positions, spec draws, white
noise, flicker, random walk, quantisation): the 19 kinematic inputs in, the 18
readings and gravity out (``setReal``, ``getReal``, ``doStep`` through FMI;
``sample`` in-process). Best of ``repeat`` runs in CPU time; the ratio divides CPU
times measured in this run. The JSON document goes to stdout.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import tempfile
import time

import numpy as np


def _case(samples: int):
    """(kinematic rows (n, 19), times (n,), parameters, earth, seed, dt) of the flight."""
    from ggins.master.scenario import load
    from ggins.physics import instrument, sensor as sn
    sc = load("flight")
    errors = instrument.InstrumentErrors(
        bias=np.full((6, 3), 1e-5), scale_factor=np.full((6, 3), 1e-5),
        nonlinearity=np.full((6, 3), 1e-6), misalignment=np.full((6, 3, 2), 1e-5),
        position=np.full((6, 3, 3), 1e-5), spec=instrument.InstrumentSpec(1e-6, 1e-6, 1e-7,
                                                                           1e-6, 1e-6),
        noise_psd=1e-6, bias_instability=1e-7, random_walk=1e-8, resolution=1e-12, seed=1)
    p, earth, seed = sn.parameters_of(
        sc.field, dataclasses.replace(sc.gradiometer, errors=errors), sc.step)
    t = np.arange(samples) * sc.step
    k = sc.trajectory.kinematics(t, sc.omega_e)
    rows = np.hstack([k.r_e, k.v_e, k.acc_e, k.q_eb, k.w_b, k.dw_b])
    return rows, t, p, earth, seed, sc.step


def _best(run, repeat):
    best_cpu = best_wall = float("inf")
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        n = run()
        best_cpu = min(best_cpu, (time.process_time() - c0) / n)
        best_wall = min(best_wall, (time.perf_counter() - w0) / n)
    return {"us_cpu_per_sample": best_cpu * 1e6, "us_wall_per_sample": best_wall * 1e6}


def python_sensor(rows, t, p, earth, seed, repeat=3) -> dict:
    from ggins.physics import sensor as sn
    u, times = rows.tolist(), t.tolist()

    def run():
        s = sn.build(p, earth, seed)
        for tk, uk in zip(times, u):
            s.sample(tk, uk)
        return len(u)
    return _best(run, repeat)


def native_fmu(fmu, rows, t, p, earth, seed, dt, repeat=3) -> dict:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from ggins import INPUT_NAMES
    from ggins.physics import sensor as sn
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    where = extract(str(fmu))
    vin = [vr[n] for n in sn.KINEMATIC_NAMES]
    vout = [vr[n] for n in (*INPUT_NAMES, *sn.GRAVITY_NAMES)]
    u, times = rows.tolist(), t.tolist()

    def run():
        f = FMU2Slave(guid=md.guid, unzipDirectory=where, modelIdentifier="GGSensor",
                      instanceName="bench")
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.setReal([vr[k] for k in p], list(p.values()))
        f.setInteger([vr["seed"]], [seed])
        f.setString([vr["earth"]], [earth])
        f.exitInitializationMode()
        for tk, uk in zip(times, u):
            f.setReal(vin, uk)
            f.getReal(vout)
            f.doStep(currentCommunicationPoint=tk, communicationStepSize=dt)
        f.terminate()
        f.freeInstance()
        return len(u)
    try:
        return _best(run, repeat)
    finally:
        shutil.rmtree(where, ignore_errors=True)


def compare(samples: int = 2000, repeat: int = 3) -> dict:
    from ggins.build import native
    from ggins.build.fmus import navigator_defaults
    rows, t, p, earth, seed, dt = _case(samples)
    with tempfile.TemporaryDirectory(prefix="ggins_bench_sensor_") as tmp:
        fmu = native.build_native_fmu(2, tmp, navigator_defaults(), model="GGSensor")
        nat = native_fmu(fmu, rows, t, p, earth, seed, dt, repeat)
    py = python_sensor(rows, t, p, earth, seed, repeat)
    return {"samples": samples, "python_in_process": py, "native_through_fmpy": nat,
            "ratio_python_over_native": py["us_cpu_per_sample"] / nat["us_cpu_per_sample"]}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    print(json.dumps(compare(a.samples, a.repeat), indent=1))
