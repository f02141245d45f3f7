"""The native GGAidedNavigator's cost against the Python aided navigator, in one run.

    python -m benchmarks.native_aided [--duration S] [--repeat N]
                                      [--consistency-runs N] [--consistency-duration S]
                                      [--no-consistency] [--json FILE]

1. Per step: one 100 Hz step of the default flight aided by the default baro, GNSS and
   star tracker (ggins.build.aided_reference: the FMU's own reference inputs, longer),
   from GGAidedNavigator's default parameters, so both compute the same numbers:
   - ``python_in_process``: ggins.nav.aided.AidedNavigator, step and the outputs the FMU
     publishes (outputs, sigma, instrument_errors), numpy's products (the default);
   - ``python_fixed_order``: the same inside ``ggins.nav.linalg.fixed_order()``, the
     order the C repeats bit for bit (what that order costs the Python);
   - ``native_bare_host``: the native FMI 2.0 FMU in the bare C host (tests/bare_host.c,
     mode run: setReal of the 29 inputs, setBoolean of the 3 flags, doStep, getReal of
     the 52 outputs before P, those the Python step yields: like for like), CPU time per
     step per instance; ``native_bare_host_with_P`` the same reading every output, the
     covariance's 784 included;
   - ``native_core``: the C core alone (tests/aided_stack.c: gga_step, outputs included), so
     that the FMU layer's cost per step is the difference.
   Each is the best of ``repeat`` rounds that take every measurement in turn, in CPU
   time; the ratio divides the two.
2. ``ggins consistency aided_flight --runs N --duration S`` with ``--navigator native``
   and with the Python navigator, each a child process, wall time (the Monte-Carlo runs
   on two dask workers), and their ratio.

The table goes to stderr, the JSON document to stdout (or --json FILE).
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
BARE_HOST = REPO / "tests" / "bare_host.c"
MODEL = "GGAidedNavigator"
AIDED_STACK = REPO / "tests" / "aided_stack.c"


def _shim(covariance: bool) -> str:
    """tests/bare_host.c's header for GGAidedNavigator: every output, the covariance P
    included, or (not ``covariance``) the 52 before P, those the Python step yields."""
    count = "GGAIDED_NOUTPUTS" if covariance else "(GGAIDED_VR_P_0_0 - GGAIDED_FIRST_OUTPUT)"
    return "\n".join(["#include \"ggaided_variables.h\""] + [
        f"#define GGNAV_{n} GGAIDED_{n}" for n in (
            "MODEL_IDENTIFIER", "NINPUTS", "FIRST_INPUT", "FIRST_OUTPUT", "NSCALARS",
            "VR_L", "NBOOLEANS", "FIRST_BOOLEAN")] + [f"#define GGNAV_NOUTPUTS {count}"]) + "\n"


def _inputs(duration: float):
    """(reference run, aiding reals (n, 11), flags (n, 3)) of ``duration`` s."""
    from ggins.build import aided_reference
    from ggins.build import docs as fmudocs
    from ggins.build import fmus as fmubuild
    d = fmubuild.navigator_defaults()
    run = fmudocs.reference_run(d, duration=duration)
    reals, flags, _ = aided_reference.reference_outputs(d, run)
    return d, run, reals, flags


def python_in_process(duration: float, repeat: int = 3, fixed: bool = False) -> dict:
    """ggins.nav.aided in process: step and the published outputs per sample; its
    products numpy's (the default) or, with ``fixed``, ggins.nav.linalg's fixed order
    (the C's)."""
    from ggins.build import aided_reference
    from ggins.fmi.aidingslave import aided_navigator
    from ggins.nav import linalg
    from ggins.nav.aiding import AidingSample
    d, run, reals, flags = _inputs(duration)
    rows = run.readings[:-1].tolist()
    samples = [AidingSample.from_values(r, f) for r, f in zip(reals, flags)]
    best = float("inf")
    with linalg.fixed_order(fixed):
        for _ in range(repeat):
            a = aided_navigator(aided_reference._defaults(d), log=lambda m: None)
            c0 = time.process_time()
            for row, s in zip(rows, samples):
                a.step(row, run.step, s)
                y = a.outputs()
                a.sigma(y[16], y[17])
                a.instrument_errors()
            best = min(best, time.process_time() - c0)
    return {"steps": len(rows), "us_cpu_per_step": 1e6 * best / len(rows),
            "products": "fixed order" if fixed else "numpy"}


def native_bare_host(fmu_dir, duration: float, repeat: int = 3, covariance=False) -> dict:
    """The native FMI 2.0 GGAidedNavigator in tests/bare_host.c, mode run (two instances,
    compared bit for bit at every step), reading the 52 outputs the Python step yields
    or, with ``covariance``, every output (P's 784 too)."""
    from ggins.build import cc as cbuild
    from ggins.fmi.artifacts import native_fmu
    _, run, reals, flags = _inputs(duration)
    work = Path(tempfile.mkdtemp(prefix="ggins-bench-aided-"))
    try:
        unzipped = work / "fmu"
        shutil.unpack_archive(str(Path(fmu_dir) / native_fmu(MODEL, 2)), str(unzipped), "zip")
        (work / "shim").mkdir()
        (work / "shim" / "ggnav_variables.h").write_text(_shim(covariance))
        exe = cbuild.compile_program([BARE_HOST], work / "bare_host",
                                     include_dirs=[work / "shim", unzipped / "sources"],
                                     extra_flags=("-pthread",))
        csv = work / "inputs.csv"
        from ggins import INPUT_NAMES
        from ggins.nav.aiding import AIDING_FLAGS, AIDING_REALS
        np.savetxt(csv, np.column_stack([run.t, run.readings, reals, flags]), fmt="%.17g",
                   delimiter=",", comments="", header=",".join(
                       f'"{n}"' for n in ("time", *INPUT_NAMES, *AIDING_REALS, *AIDING_FLAGS)))
        best = float("inf")
        for _ in range(repeat):
            p = subprocess.run([str(exe), str(unzipped), str(csv), "run"], capture_output=True,
                               text=True, env={"PATH": "/usr/bin:/bin"}, timeout=1800)
            m = re.search(r"([0-9.]+) us CPU", p.stdout)
            if p.returncode != 0 or m is None:
                raise RuntimeError(f"bare host failed (exit {p.returncode}): {p.stderr[-500:]}")
            best = min(best, float(m.group(1)))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return {"steps": len(run.t) - 1, "instances": 2, "us_cpu_per_step": best,
            "host": "tests/bare_host.c, mode run",
            "outputs": "all, P included" if covariance else "the 52 before P"}


def native_core(duration: float, repeat: int = 3) -> dict:
    """The C core alone (native/ggaided_*.c, no FMU layer: gga_step, outputs included, per
    step) in tests/aided_stack.c, on a 1 MiB stack, from the same inputs."""
    from ggins.build import aided_reference
    from ggins.build import cc as cbuild
    from ggins.fmi import variables
    d, run, reals, flags = _inputs(duration)
    p = aided_reference._defaults(d)
    native = REPO / "native"
    rows = np.column_stack([run.readings[:-1], flags[:-1], reals[:-1]])
    data = np.r_[len(rows), run.step, [p[n] for n in variables.AIDED.names("parameter")],
                 rows.ravel()]
    with tempfile.TemporaryDirectory(prefix="ggins-bench-core-") as tmp:
        exe = cbuild.compile_program(
            [AIDED_STACK, *(native / f for f in ("ggnav_core.c", "ggaided_kalman.c",
                                                 "ggaided_model.c", "ggaided_core.c"))],
            Path(tmp) / "aided_stack", include_dirs=[native], extra_flags=("-pthread",))
        (Path(tmp) / "in.bin").write_bytes(np.asarray(data, float).tobytes())
        best = float("inf")
        for _ in range(repeat):
            out = subprocess.run([str(exe), str(Path(tmp) / "in.bin"), "1024"],
                                 capture_output=True, text=True, timeout=1800)
            m = re.search(r"([0-9.]+) us CPU per step", out.stdout)
            if out.returncode != 0 or m is None:
                raise RuntimeError(f"aided_stack failed (exit {out.returncode}): "
                                   f"{out.stderr[-500:]}")
            best = min(best, float(m.group(1)))
    return {"steps": len(rows), "us_cpu_per_step": best,
            "host": "tests/aided_stack.c: gga_step (outputs included), no FMU layer"}


def fmus_in_one_host(fmu_dir, duration: float, repeat: int = 3) -> dict:
    """The two GGAidedNavigator FMUs a user deploys, the pythonfmu one and the native FMI
    2.0 one, driven by the same host loop (ggins.fmi.fmiclient on fmpy): per step, one
    setReal of the 29 inputs, one setBoolean of the 3 flags, doStep, one getReal of the
    52 outputs; CPU time per step of this process (pythonfmu runs its slave in it)."""
    from ggins import INPUT_NAMES
    from ggins.fmi import fmiclient, variables
    from ggins.fmi.artifacts import native_fmu
    from ggins.nav.aiding import AIDING_FLAGS, AIDING_REALS
    _, run, reals, flags = _inputs(duration)
    rows = np.column_stack([run.readings[:-1], reals[:-1]])
    bits = flags[:-1].astype(bool).tolist()
    outs = variables.AIDED.names("output")
    out = {}
    for key, fmu in (("python_fmu", Path(fmu_dir) / f"{MODEL}.fmu"),
                     ("native_fmu", Path(fmu_dir) / native_fmu(MODEL, 2))):
        best, last = float("inf"), None
        for _ in range(repeat):
            with fmiclient.Slave(fmu, "bench") as s:
                s.initialise()
                u, f, y = s.inputs((*INPUT_NAMES, *AIDING_REALS)), s.flags(AIDING_FLAGS), s.outputs(outs)
                c0 = time.process_time()
                for k, (row, b) in enumerate(zip(rows, bits)):
                    u.write(row)
                    f.write(b)
                    s.step(k * run.step, run.step)
                    y.read()
                best = min(best, time.process_time() - c0)
                last = y.values.copy()
        out[key] = {"fmu": str(fmu.relative_to(fmu_dir)), "us_cpu_per_step": 1e6 * best / len(rows),
                    "last_outputs": last}
    # The same inputs, the same numbers: the two FMUs agree (else the timing compares
    # different work).
    py, nat = out["python_fmu"].pop("last_outputs"), out["native_fmu"].pop("last_outputs")
    out["largest_relative_difference"] = float(np.max(np.abs(py - nat) / np.maximum(np.abs(py), 1e-300)))
    out["steps"] = len(rows)
    out["ratio_python_fmu_over_native_fmu"] = (out["python_fmu"]["us_cpu_per_step"]
                                               / out["native_fmu"]["us_cpu_per_step"])
    return out


def _best_fmus(a: dict, b: dict) -> dict:
    """Two rounds of fmus_in_one_host: each FMU's best, their ratio of those."""
    out = dict(a)
    for key in ("python_fmu", "native_fmu"):
        out[key] = min(a[key], b[key], key=lambda r: r["us_cpu_per_step"])
    out["largest_relative_difference"] = max(a["largest_relative_difference"],
                                             b["largest_relative_difference"])
    out["ratio_python_fmu_over_native_fmu"] = (out["python_fmu"]["us_cpu_per_step"]
                                               / out["native_fmu"]["us_cpu_per_step"])
    return out


def per_step(fmu_dir, duration: float, repeat: int = 3) -> dict:
    """Part 1: the Python (numpy's products, then the fixed order) and the native FMU
    in the bare C host, per step, measured in this run, and their ratios.

    ``repeat`` rounds, each taking every measurement once in turn, each keeping its best
    over the rounds: a shared machine whose speed drifts over minutes then slows both
    sides of a ratio alike, not the one measured last."""
    parts = {"py": lambda: python_in_process(duration, 1),
             "fixed": lambda: python_in_process(duration, 1, fixed=True),
             "host": lambda: native_bare_host(fmu_dir, duration, 1),
             "with_p": lambda: native_bare_host(fmu_dir, duration, 1, covariance=True),
             "core": lambda: native_core(duration, 1)}
    best, fmus = {}, None
    for _ in range(repeat):
        for key, measure in parts.items():
            r = measure()
            if key not in best or r["us_cpu_per_step"] < best[key]["us_cpu_per_step"]:
                best[key] = r
        f = fmus_in_one_host(fmu_dir, duration, 1)
        fmus = f if fmus is None else _best_fmus(fmus, f)
    py, fixed, host, with_p, core = (best[k] for k in ("py", "fixed", "host", "with_p", "core"))
    return {"duration_s": duration, "fmus_in_one_host": fmus, "python_in_process": py, "python_fixed_order": fixed,
            "native_bare_host": host, "native_bare_host_with_P": with_p, "native_core": core,
            "ratio_python_over_native_bare_host": py["us_cpu_per_step"] / host["us_cpu_per_step"],
            "ratio_python_over_native_bare_host_with_P":
                py["us_cpu_per_step"] / with_p["us_cpu_per_step"],
            "ratio_python_over_native_core": py["us_cpu_per_step"] / core["us_cpu_per_step"],
            "fmu_layer_us_per_step": host["us_cpu_per_step"] - core["us_cpu_per_step"],
            "ratio_fixed_order_over_numpy": fixed["us_cpu_per_step"] / py["us_cpu_per_step"]}


def summary(doc: dict) -> str:
    """The per-step lines of the table."""
    us = lambda key: doc[key]["us_cpu_per_step"]  # noqa: E731
    fm = doc["fmus_in_one_host"]
    return (f"aided navigator, {doc['duration_s']:g} s at 100 Hz: Python in process "
            f"{us('python_in_process'):.1f} us CPU/step (in the fixed order "
            f"{us('python_fixed_order'):.1f}: {doc['ratio_fixed_order_over_numpy']:.2f}x), "
            f"native in the bare C host {us('native_bare_host'):.2f} us CPU/step (the 52 "
            f"outputs the Python yields): ratio {doc['ratio_python_over_native_bare_host']:.1f}"
            f"\n  the native reading P's 784 too: {us('native_bare_host_with_P'):.2f} us CPU/"
            f"step (ratio {doc['ratio_python_over_native_bare_host_with_P']:.1f}); the C core "
            f"alone, no FMU layer: {us('native_core'):.2f} us CPU/step (ratio "
            f"{doc['ratio_python_over_native_core']:.1f}; the FMU layer "
            f"{doc['fmu_layer_us_per_step']:.2f} us/step)"
            f"\n  the two FMUs a user deploys in one host (fmpy): pythonfmu GGAidedNavigator "
            f"{fm['python_fmu']['us_cpu_per_step']:.1f} us CPU/step, native "
            f"{fm['native_fmu']['us_cpu_per_step']:.2f}: ratio "
            f"{fm['ratio_python_fmu_over_native_fmu']:.1f} (outputs within "
            f"{fm['largest_relative_difference']:.1e} of each other)")


def consistency(fmu_dir, runs: int, duration: float) -> dict:
    """``ggins consistency aided_flight`` with each navigator, wall time of each."""
    out = {}
    for nav in ("native", "python"):
        cmd = [sys.executable, "-c", "import sys; from ggins.cli.command import main; "
               "sys.exit(main(sys.argv[1:]))", "consistency", "aided_flight", "--runs",
               str(runs), "--duration", repr(float(duration)), "--no-progress",
               "--navigator", nav, "--json", "-"]
        if nav != "python":
            cmd += ["--fmu-dir", str(fmu_dir)]
        w0 = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=24 * 3600)
        wall = time.perf_counter() - w0
        if p.returncode != 0:
            raise RuntimeError(f"ggins consistency --navigator {nav} failed: {p.stderr[-800:]}")
        doc = json.loads(p.stdout)
        out[nav] = {"wall_s": wall, "command": "ggins " + " ".join(cmd[3:]),
                    "nees_time_mean": {b: v["time_mean"]
                                       for b, v in doc["nees"]["blocks"].items()},
                    "measurements": doc["measurements"]}
    out["ratio_python_over_native_wall"] = out["python"]["wall_s"] / out["native"]["wall_s"]
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.native_aided",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=60.0, help="per-step run [s]")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--consistency-runs", type=int, default=20)
    p.add_argument("--consistency-duration", type=float, default=600.0)
    p.add_argument("--no-consistency", action="store_true")
    p.add_argument("--fmu-dir", help="FMU folder (default: built into a temporary one)")
    p.add_argument("--json", help="write the JSON document here (default stdout)")
    args = p.parse_args(argv)
    tmp = None
    fmu_dir = Path(args.fmu_dir) if args.fmu_dir else None
    if fmu_dir is None:
        tmp = Path(tempfile.mkdtemp(prefix="ggins-bench-fmus-"))
        fmu_dir = tmp
    try:
        from ggins.build import fmus as fmubuild
        fmubuild.ensure_fmus(fmu_dir)
        doc = per_step(fmu_dir, args.duration, args.repeat)
        print(summary(doc), file=sys.stderr)
        if not args.no_consistency:
            c = consistency(fmu_dir, args.consistency_runs, args.consistency_duration)
            doc["consistency"] = c
            print(f"ggins consistency aided_flight --runs {args.consistency_runs} --duration "
                  f"{args.consistency_duration:g}: native {c['native']['wall_s']:.1f} s, "
                  f"python {c['python']['wall_s']:.1f} s wall: ratio "
                  f"{c['ratio_python_over_native_wall']:.2f}", file=sys.stderr)
        text = json.dumps(doc, indent=1)
        if args.json:
            Path(args.json).write_text(text + "\n")
        else:
            print(text)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
