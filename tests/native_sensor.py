"""The native GGSensor's C core through ctypes, for tests/test_native_sensor.py: build
it, drive it as ggins.physics.sensor.Sensor is driven, and compare the two on a flight
with every instrument term on.

Run as a script, it prints that comparison as JSON (the test runs it with numpy's
SIMD dispatch off, where numpy's transcendental functions are libm's)."""
import ctypes
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from ggins.build.cc import compile_shared
from ggins.master.scenario import load
from ggins.physics import instrument, sensor as sn
from ggins.physics.instrument import MEAN_NODES

NATIVE = Path(__file__).resolve().parents[1] / "native"
CORE = ("ggsensor_core.c", "ggsensor_random.c")
D = ctypes.c_double


def compile_core(out_dir):
    """The core as a shared library in out_dir, loaded."""
    lib = ctypes.CDLL(str(compile_shared([NATIVE / f for f in CORE],
                                         Path(out_dir) / "libggsensor_core.so",
                                         include_dirs=[NATIVE])))
    lib.ggs_sizeof_sensor.restype = ctypes.c_size_t
    lib.ggs_parameter_name.restype = ctypes.c_char_p
    lib.ggs_parameter_default.restype = ctypes.c_double
    return lib


class CSensor:
    """ggs_sensor: sn.build's parameters in, Sensor.sample's readings out."""

    def __init__(self, lib, p, earth="ZonalEarth", seed=0, sampling="instant"):
        self.lib = lib
        self.buf = ctypes.create_string_buffer(lib.ggs_sizeof_sensor())
        p = {**sn.DEFAULTS, **p}
        par = (D * len(sn.PARAMETERS))(*[p[q.name] for q in sn.PARAMETERS])
        why = ctypes.create_string_buffer(512)
        code = {"ZonalEarth": 1, "PointMass": 0}.get(earth, 7)
        if lib.ggs_build(self.buf, par, code, ctypes.c_uint64(seed),
                         1 if sampling == "mean" else 0, why, 512):
            raise ValueError(why.value.decode())

    def sample(self, t, u, nodes=None):
        r, g, why = (D * 18)(), (D * 3)(), ctypes.create_string_buffer(512)
        nd = None if nodes is None else ((D * 19) * 3)(*[(D * 19)(*x) for x in nodes])
        if self.lib.ggs_sample(self.buf, D(t), (D * 19)(*u), nd, r, g, why, 512):
            raise sn.InputError(why.value.decode())
        return np.array(r[:]), np.array(g[:])


def every_term(seed=42, resolution=0.0):
    """InstrumentErrors with every term on (~1e-5 relative errors, noise well above
    the readings' last bits)."""
    rng = np.random.default_rng(5)
    return instrument.InstrumentErrors(
        bias=rng.normal(0, 1e-5, (6, 3)), scale_factor=rng.normal(0, 1e-5, (6, 3)),
        nonlinearity=rng.normal(0, 1e-6, (6, 3)), misalignment=rng.normal(0, 1e-5, (6, 3, 2)),
        position=rng.normal(0, 1e-5, (6, 3, 3)),
        spec=instrument.InstrumentSpec(1e-6, 1e-6, 1e-7, 1e-6, 1e-6), noise_psd=1e-6,
        bias_instability=1e-7, random_walk=1e-8, resolution=resolution, baseline_error=1e-6,
        seed=seed)


def rows_of(kin):
    return np.hstack([kin.r_e, kin.v_e, kin.acc_e, kin.q_eb, kin.w_b, kin.dw_b])


def compare(lib, name="flight", start=4000, n=200, sampling="instant", errors=None):
    """(Python readings, C readings, Python gravity, C gravity), arrays (n, 18) and
    (n, 3), of scenario `name`'s motion at samples start … start + n − 1 (the noise's
    first block boundary is at 4096)."""
    sc = load(name)
    e = errors or every_term()
    grad = dataclasses.replace(sc.gradiometer, errors=e)
    p, earth, seed = sn.parameters_of(sc.field, grad, sc.step)
    py, c = sn.build(p, earth, seed), CSensor(lib, p, earth, seed, sampling)
    t = np.arange(start, start + n) * sc.step
    kin = sc.trajectory.kinematics(t, sc.omega_e)
    rows = rows_of(kin)
    if sampling == "mean":
        grad = dataclasses.replace(grad, errors=dataclasses.replace(e, sampling="mean"))
        nodes = [sc.trajectory.kinematics(t + off * sc.step, sc.omega_e) for off, _ in MEAN_NODES]
        a, _, ga = sn.measure(kin, py.field, grad, sc.step, nodes)
        node_rows = [rows_of(k) for k in nodes]
        got = [c.sample(tk, u, [nr[i] for nr in node_rows])
               for i, (tk, u) in enumerate(zip(t.tolist(), rows.tolist()))]
    else:
        want = [py.sample(tk, u) for tk, u in zip(t.tolist(), rows.tolist())]
        a, ga = np.array([w[0] for w in want]), np.array([w[1] for w in want])
        got = [c.sample(tk, u) for tk, u in zip(t.tolist(), rows.tolist())]
    return a, np.array([x[0] for x in got]), ga, np.array([x[1] for x in got])


def summary(a, b):
    """{equal: share of readings with the same bits, ulps: the largest difference in
    ulps of that reading, of_g: in ulps of 9.8 m/s²}."""
    d = np.abs(a - b)
    return {"equal": float(np.mean(a.view(np.uint64) == b.view(np.uint64))),
            "ulps": float(np.max(d / np.spacing(np.abs(a)))),
            "of_g": float(d.max() / np.spacing(9.8)), "max": float(d.max())}


CASES = (("flight", 4000, "instant"), ("tumbling", 0, "instant"), ("stationary", 0, "instant"),
         ("paper_equator", 0, "instant"), ("flight", 4000, "mean"))

if __name__ == "__main__":
    import tempfile
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    with tempfile.TemporaryDirectory() as tmp:
        lib = compile_core(tmp)
        out = {}
        for name, start, sampling in CASES:
            a, b, ga, gb = compare(lib, name, start, n, sampling)
            out[f"{name} {sampling}"] = {"readings": summary(a, b), "gravity": summary(ga, gb)}
    print(json.dumps(out, indent=1))
