"""ggins benchmarks (issue 6): ``python -m benchmarks [--quick] [--ggins-run] [--json FILE]``.

Measures, on this machine, in one run:

* navigator step cost in-process [µs per 100 Hz sample], streaming;
* truth generation cost [µs per sample], streamed from chunks and vectorised;
* the native navigator's cost per step in the bare C host (tests/bare_host.c, no
  Python in its process) and through fmpy, against the Python navigator in-process
  and the Python FMU through fmpy, in CPU time, with the ratios (benchmarks.native);
* the native aided navigator's cost per step in the bare C host against the Python
  aided navigator in-process, with numpy's products and in the fixed order the C
  repeats (benchmarks.native_aided, its part 1), and the native GGSensor's per sample
  through fmpy against the Python sensor (benchmarks.native_sensor);
* the whole system through the FMUs with the project master (recording
  included) [steps/s], with the native navigator when built and with the Python
  one, and side by side the FMI floor: two trivial pythonfmu
  FMUs built here with the same 18 links, outputs and recorded row width,
  driven by a minimal fmpy loop; their ratio system/floor;
* peak memory of master runs of 10 min and 1 h (child processes);
* how each cost grows with duration and with step rate;
* with ``--ggins-run``: ``ggins run`` end to end for one hour at 100 Hz
  (FMU check, co-simulation, results file, plot), wall time and peak memory.

The readable table goes to stderr and the JSON document to stdout, so
``python -m benchmarks > bench.json`` keeps both.  ``--quick`` shrinks every
size to a smoke test of a few seconds (figures then mean little).  Timings
are the best of repeated runs; the load average before and after is recorded
because other work on the machine inflates them.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _sizes(quick: bool) -> dict:
    if quick:
        return dict(base=2.0, durations=[1.0, 2.0], rates=[50.0, 100.0], rate_duration=1.0,
                    repeat=1, memory=[2.0, 5.0], ggins_run=2.0, sensor_samples=200)
    return dict(base=60.0, durations=[10.0, 60.0, 600.0], rates=[50.0, 100.0, 200.0],
                rate_duration=60.0, repeat=3, memory=[600.0, 3600.0], ggins_run=3600.0,
                sensor_samples=2000)


def machine() -> dict:
    import fmpy
    import numpy
    import pythonfmu

    import ggins

    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")),
                       cpu)
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "numpy": numpy.__version__,
            "fmpy": fmpy.__version__, "pythonfmu": pythonfmu.__version__,
            "ggins": ggins.__version__,
            "load_average_start": [round(x, 2) for x in os.getloadavg()]}


def _child_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO)] + [p for p in
                                         env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def _run_child(cmd: list[str], cwd) -> tuple[int, str, str]:
    """Run a child to completion: (returncode, stdout, stderr)."""
    p = subprocess.run(cmd, cwd=cwd, env=_child_env(), capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def memory(fmu_dir, durations, out_root) -> list[dict]:
    rows = []
    for d in durations:
        out = Path(out_root) / f"mem_{int(d)}"
        cmd = [sys.executable, "-m", "benchmarks.memrun", "--fmu-dir", str(fmu_dir),
               "--duration", repr(d), "--out", str(out)]
        rc, so, se = _run_child(cmd, REPO)
        if rc != 0:
            raise RuntimeError(f"memory run of {d} s failed (exit {rc}): {se.strip()[-500:]}")
        rows.append(json.loads(so.strip().splitlines()[-1]))
    return rows


def ggins_run(duration: float, out_root) -> dict:
    """``ggins run`` end to end in a fresh folder (it builds the FMUs there)."""
    work = Path(out_root) / "ggins_run"
    work.mkdir(parents=True, exist_ok=True)
    args = ["run", "--duration", repr(duration), "--out", str(work / "out"),
            "--fmu-dir", str(work / "fmu"), "--no-progress"]
    report = work / "peak.json"
    cmd = [sys.executable, "-m", "benchmarks.peakrun", str(report), *args]
    t0 = time.perf_counter()
    rc, _, err = _run_child(cmd, REPO)
    wall = time.perf_counter() - t0
    files = sorted(f.name for f in (work / "out").iterdir()) if (work / "out").is_dir() else []
    # Exit 1 with a complete results file is an [expect] bound exceeded: the run
    # itself is timed all the same, and the verdict is kept.
    if "results.csv" not in files or not report.is_file():
        raise RuntimeError(f"ggins run failed (exit {rc}): {err.strip()[-500:]}")
    peak = json.loads(report.read_text())["peak_rss_mib"]
    from ggins.master import scenario
    steps = scenario.load().with_run(duration=duration).n_steps     # the default scenario's
    from ggins.fmi.artifacts import navigator_fmu
    nav = navigator_fmu(work / "fmu").relative_to(work / "fmu").as_posix()
    return {"command": "ggins " + " ".join(args), "navigator": nav, "duration_s": duration,
            "steps": steps, "wall_s": wall, "peak_rss_mib": peak,
            "files": files, "exit_status": rc,
            "expect_failures": [ln for ln in err.splitlines() if ln.startswith("FAIL")]}


def run(quick: bool, with_ggins_run: bool, with_memory: bool, repeat: int | None) -> dict:
    from ggins.master import scenario

    from benchmarks import inprocess, native, native_aided, native_sensor, system
    from benchmarks.floor import build_floor_fmus

    sz = _sizes(quick)
    rep = repeat or sz["repeat"]
    doc: dict = {"benchmark": "ggins", "quick": quick, "machine": machine(),
                 "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    sc = scenario.load()
    doc["scenario"] = sc.name
    tmp = Path(tempfile.mkdtemp(prefix="ggins-benchmarks-"))
    try:
        from ggins.build.fmus import build_fmus
        fmu_dir = tmp / "fmu"
        build_fmus(fmu_dir)
        floor = build_floor_fmus(tmp / "floor")

        base, h = sz["base"], 0.01

        def sweep(cost) -> dict:
            """cost(duration, step, repeat) at the base size, then across the duration
            and the step-rate sweeps (once each)."""
            return {"base": cost(base, h, rep),
                    "by_duration": [cost(d, h, 1) for d in sz["durations"]],
                    "by_rate": [cost(sz["rate_duration"], 1 / r, 1) for r in sz["rates"]]}

        doc["navigator"] = sweep(lambda d, step, n: inprocess.navigator_cost(sc, d, step, n))
        doc["truth"] = sweep(lambda d, step, n: inprocess.truth_cost(sc, d, step, n))
        doc["aided"] = inprocess.aided_cost(base, h, rep)     # the same run: a ratio
        doc["system"] = sweep(lambda d, step, n: system.side_by_side(fmu_dir, floor, d, step,
                                                                     n, tmp))
        doc["system_python_navigator"] = {"base": system.side_by_side(
            fmu_dir, floor, base, h, rep, tmp, navigator="python")}
        from ggins.fmi.artifacts import navigator_fmu
        if navigator_fmu(fmu_dir).parent == fmu_dir:
            doc["native"] = {"skipped": "the native navigator is not built (no C compiler)"}
        else:
            doc["native"] = native.compare(fmu_dir, base, rep)
        from ggins.fmi.artifacts import native_fmu
        if not (fmu_dir / native_fmu(native_aided.MODEL, 2)).is_file():
            doc["native_aided"] = doc["native_sensor"] = {
                "skipped": "the native FMUs are not built (no C compiler)"}
        else:
            doc["native_aided"] = native_aided.per_step(fmu_dir, base, rep)
            doc["native_sensor"] = native_sensor.compare(sz["sensor_samples"], rep)

        if with_memory:
            doc["memory"] = memory(fmu_dir, sz["memory"], tmp)
        if with_ggins_run:
            doc["ggins_run"] = ggins_run(sz["ggins_run"], tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    doc["machine"]["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    return doc


def table(doc: dict) -> str:
    """The readable summary of a benchmark document."""
    m = doc["machine"]
    L = [f"ggins benchmarks{' (quick: sizes too small to mean much)' if doc['quick'] else ''}",
         f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy {m['numpy']}, "
         f"fmpy {m['fmpy']}, pythonfmu {m['pythonfmu']}; load {m['load_average_start']} -> "
         f"{m.get('load_average_end')}",
         f"scenario: {doc['scenario']}", ""]
    n, t, s = doc["navigator"], doc["truth"], doc["system"]
    b = s["base"]
    L += [f"{'cost':<52}{'value':>14}",
          f"{'navigator step, in-process, 100 Hz [us/sample]':<52}"
          f"{n['base']['us_per_sample']:>14.2f}",
          f"{'aided navigator step (aided_flight), 100 Hz [us/sample]':<52}"
          f"{doc['aided']['aided_us_per_step']:>14.2f}",
          f"{'  ratio aided/navigator, same run':<52}"
          f"{doc['aided']['ratio_aided_over_navigator']:>14.2f}",
          f"{'truth, streamed from chunks [us/sample]':<52}"
          f"{t['base']['us_per_sample_streamed']:>14.2f}",
          f"{'truth, one vectorised call [us/sample]':<52}"
          f"{t['base']['us_per_sample_vectorised']:>14.2f}",
          f"{'system via FMUs + master + recording [steps/s]':<52}"
          f"{b['system']['steps_per_s']:>14.0f}",
          f"{'  = [us/step], navigator ' + b['system']['navigator']:<52}"
          f"{b['system']['us_per_step']:>14.1f}",
          f"{'FMI floor, trivial FMUs, same run [steps/s]':<52}{b['floor']['steps_per_s']:>14.0f}",
          f"{'  = [us/step]':<52}{b['floor']['us_per_step']:>14.1f}",
          f"{'ratio system/floor (target >= 0.5)':<52}{b['ratio_system_over_floor']:>14.3f}"]
    if "system_python_navigator" in doc:
        p = doc["system_python_navigator"]["base"]
        L += [f"{'system with the Python navigator [us/step]':<52}"
              f"{p['system']['us_per_step']:>14.1f}",
              f"{'  ratio system/floor, same floor runs as its own':<52}"
              f"{p['ratio_system_over_floor']:>14.3f}"]
    nat = doc.get("native", {})
    if "skipped" in nat:
        L += ["", f"native navigator: {nat['skipped']}"]
    elif nat:
        L += ["", f"navigator cost per 100 Hz step, CPU time, same run ({nat['duration_s']:g} s "
                  "of the flight)",
              f"{'native, bare C host (no Python) [us/step]':<52}"
              f"{nat['native_bare_host']['us_cpu_per_step']:>14.3f}",
              f"{'native FMU through fmpy [us/step]':<52}"
              f"{nat['native_through_fmpy']['us_cpu_per_step']:>14.3f}",
              f"{'Python navigator in-process [us/step]':<52}"
              f"{nat['python_in_process']['us_cpu_per_step']:>14.3f}",
              f"{'Python FMU through fmpy [us/step]':<52}"
              f"{nat['python_fmu_through_fmpy']['us_cpu_per_step']:>14.3f}",
              f"{'ratio Python in-process / native C host (target >= 30)':<52}"
              f"{nat['ratio_python_over_native_bare_host']:>14.1f}",
              f"{'ratio Python FMU / native FMU, both through fmpy':<52}"
              f"{nat['ratio_python_fmu_over_native_fmu_through_fmpy']:>14.1f}"]
    for name in ("native_aided", "native_sensor"):
        if "skipped" in doc.get(name, {}):
            L += ["", f"{name}: {doc[name]['skipped']}"]
    if "python_in_process" in doc.get("native_aided", {}):
        from benchmarks import native_aided
        L += ["", native_aided.summary(doc["native_aided"])]
    sen = doc.get("native_sensor", {})
    if "ratio_python_over_native" in sen:
        L += [f"sensor, {sen['samples']} samples: Python in process "
              f"{sen['python_in_process']['us_cpu_per_sample']:.1f} us CPU/sample, native FMU "
              f"through fmpy {sen['native_through_fmpy']['us_cpu_per_sample']:.1f}: ratio "
              f"{sen['ratio_python_over_native']:.1f}"]
    for title, first, key, value in (
            ("growth with duration at 100 Hz [us per step]", "duration [s]", "by_duration",
             lambda a: a["duration_s"]),
            ("growth with step rate [us per step]", "rate [Hz]", "by_rate",
             lambda a: 1 / a["step_s"])):
        L += ["", title, f"{first:>14}{'navigator':>12}{'truth':>12}{'system':>12}"
                         f"{'floor':>12}{'ratio':>8}"]
        for a, c, d in zip(n[key], t[key], s[key]):
            L.append(f"{value(a):>14.0f}{a['us_per_sample']:>12.2f}"
                     f"{c['us_per_sample_streamed']:>12.2f}{d['system']['us_per_step']:>12.1f}"
                     f"{d['floor']['us_per_step']:>12.1f}{d['ratio_system_over_floor']:>8.3f}")
    if "memory" in doc:
        L += ["", "memory of master runs at 100 Hz (child processes)",
              f"{'duration [s]':>14}{'peak RSS [MiB]':>16}{'RSS first/last sample':>24}"
              f"{'wall [s]':>10}"]
        for r in doc["memory"]:
            rs = r["rss_mib_during_run"]
            first_last = f"{rs[0][1]:.1f} / {rs[-1][1]:.1f}" if rs else "-"
            L.append(f"{r['duration_s']:>14.0f}{r['peak_rss_mib']:>16.1f}{first_last:>24}"
                     f"{r['wall_s']:>10.1f}")
    if "ggins_run" in doc:
        g = doc["ggins_run"]
        L += ["", f"ggins run end to end, {g['duration_s']:.0f} s at 100 Hz, navigator "
                  f"{g['navigator']}: {g['wall_s']:.1f} s wall, peak RSS "
                  f"{g['peak_rss_mib']:.1f} MiB ({g['command']})"]
    return "\n".join(L)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="tiny sizes: a smoke test of the runner")
    p.add_argument("--ggins-run", action="store_true",
                   help="also time `ggins run` end to end (one hour at 100 Hz; minutes)")
    p.add_argument("--no-memory", action="store_true", help="skip the 10 min / 1 h memory runs")
    p.add_argument("--repeat", type=int, default=None, help="repeats of the base timings")
    p.add_argument("--json", metavar="FILE", help="also write the JSON document to FILE")
    a = p.parse_args(argv)
    if a.repeat is not None and a.repeat < 1:
        p.error("--repeat must be at least 1")
    try:
        doc = run(a.quick, a.ggins_run, not a.no_memory, a.repeat)
    except KeyboardInterrupt:
        print("benchmarks: interrupted", file=sys.stderr)
        return 130
    except (RuntimeError, OSError, ValueError) as exc:
        print(f"benchmarks: {exc}", file=sys.stderr)
        return 1
    text = json.dumps(doc, indent=2)
    if a.json:
        Path(a.json).write_text(text + "\n", encoding="utf-8")
    print(table(doc), file=sys.stderr)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
