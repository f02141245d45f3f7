"""The ``ggins`` command: run end to end, [expect] bounds and JUnit, bounds under
overridden runs, exit statuses, user errors without tracebacks, inputs that are no
whole number of steps, Ctrl-C, a closed pipe, build/validate/scenarios and the errors
dispatch."""

import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from ggins.cli import command as cli
from ggins.build import fmus as fmubuild
from ggins.master.results import read_results
from ggins.master.scenario import load, shipped

ROOT = Path(__file__).resolve().parent.parent


def run_cli(*argv):
    return cli.main([str(a) for a in argv])


def _env():
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    env.pop("GGINS_DEBUG", None)
    return env


def ggins_subprocess(*argv, **kw):
    return subprocess.run([sys.executable, "-m", "ggins.cli.command", *map(str, argv)],
                          capture_output=True, text=True, env=_env(), timeout=300, **kw)


# --------------------------------------------------------------------------- run

def test_run_the_default_scenario_end_to_end(tmp_path, built_fmus, capsys):
    out = tmp_path / "out"
    assert run_cli("run", "--duration", "2", "--out", out, "--fmu-dir", built_fmus) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("flight: complete")
    for label in ("position", "velocity", "gravity", "attitude", "rate", "horizontal",
                  "down (vertical)", "north", "east", "local-level", "start-up"):
        assert label in printed
    res = read_results(out / "results.csv")
    assert res.complete and res.info["settings"]["mode"] == "fmu"
    assert res.info["scenario"]["name"] == "flight"
    assert res["t"][-1] == 2.0
    png = (out / "errors.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert (out / "scenario.toml").read_text() == load("flight").text
    assert "flight: complete" in (out / "summary.txt").read_text()
    assert not list(out.glob("*.partial"))


def test_run_builds_missing_fmus_and_says_where_outputs_go(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)                      # relative folders, named absolutely
    fmus = Path("fmus")
    assert run_cli("run", "tumbling", "--duration", "0.2", "--out", "o",
                   "--fmu-dir", fmus, "--no-plot") == 0
    err = capsys.readouterr().err
    assert f"building" in err and f"into {tmp_path / 'fmus'}" in err
    assert f"into {tmp_path / 'o'}" in err
    assert (fmus / "GGTruth.fmu").is_file() and (fmus / "GGNavigator.fmu").is_file()
    assert fmubuild.stale_fmus(fmus) == []
    assert not (tmp_path / "o" / "errors.png").exists()      # --no-plot


def test_stale_fmus_are_detected(tmp_path, built_fmus):
    import shutil
    assert fmubuild.stale_fmus(built_fmus) == []
    d = tmp_path / "f"
    d.mkdir()
    (d / "GGTruth.fmu").write_bytes(b"not an fmu")                       # unreadable build id
    for model in ("GGNavigator", "GGSensor", "GGAidedNavigator"):
        shutil.copy2(built_fmus / f"{model}.fmu", d / f"{model}.fmu")
    assert fmubuild.stale_fmus(d) == ["GGTruth"]
    (d / "GGTruth.fmu").unlink()
    assert fmubuild.stale_fmus(d) == ["GGTruth"]                              # missing
    past = time.time() - 10 * 365 * 86400                                # older than its script
    os.utime(d / "GGNavigator.fmu", (past, past))
    assert "GGNavigator" in fmubuild.stale_fmus(d)


def test_run_in_process_with_overrides(tmp_path, capsys):
    out = tmp_path / "o"
    assert run_cli("run", "paper_equator", "--in-process", "--duration", "1", "--step", "0.02",
                   "--record-interval", "0.5", "--out", out, "--no-plot") == 0
    res = read_results(out / "results.csv")
    assert res.info["settings"]["mode"] == "in-process" and res.info["settings"]["step"] == 0.02
    assert list(res["t"]) == [0.0, 0.5, 1.0]
    assert "[expect] not applied" in capsys.readouterr().out


def _strict_flight(tmp_path, bound="1e-30", duration="1.0"):
    """The flight as a file of its own, 1 s long, with a position bound."""
    text = load("flight").text
    text = text.replace("position = 1e-4", f"position = {bound}")
    text = text.replace("duration = 600.0", f"duration = {duration}")
    path = tmp_path / "strict.toml"
    path.write_text(text)
    return path


def test_expect_exceeded_exits_1_says_which_and_writes_junit(tmp_path, capsys):
    junit = tmp_path / "report" / "junit.xml"
    code = run_cli("run", _strict_flight(tmp_path), "--in-process",
                   "--out", tmp_path / "o", "--no-plot", "--junit", junit)
    assert code == 1
    captured = capsys.readouterr()
    err = captured.err
    assert "FAIL [expect] peak position error" in err and "1.000e-30" in err
    assert "velocity" not in err
    assert "≤ 1e-30 FAIL" in captured.out and "≤ 1e-06 met" in captured.out
    root = ET.parse(junit).getroot()
    suite = root.find("testsuite")
    assert suite.get("name") == "ggins.strict" and suite.get("failures") == "1"
    cases = {c.get("name"): c for c in suite.iter("testcase")}
    assert cases["peak position error <= 1e-30"].find("failure") is not None
    assert cases["peak velocity error <= 1e-06"].find("failure") is None
    assert cases["run completes"].find("error") is None
    assert read_results(tmp_path / "o" / "results.csv").complete   # the results are fine


def test_expect_met_writes_a_passing_junit(tmp_path, capsys):
    junit = tmp_path / "j.xml"
    assert run_cli("run", _strict_flight(tmp_path, "1.0", duration="0.5"), "--in-process",
                   "--out", tmp_path / "o", "--no-plot", "--junit", junit) == 0
    assert "[expect] all 4 bounds met" in capsys.readouterr().out
    suite = ET.parse(junit).getroot().find("testsuite")
    cases = {c.get("name"): c for c in suite.iter("testcase")}
    assert cases["peak position error <= 1"].find("failure") is None
    assert suite.get("failures") == "0" and suite.get("skipped") == "0"


def test_bounds_are_not_applied_to_an_overridden_run_which_says_so_and_exits_0(tmp_path,
                                                                                 capsys):
    """The README's ggins run flight --duration 3600, shortened: the bounds hold for the
    600 s they were written for. Here a bound no run can meet, so applying it would fail."""
    junit = tmp_path / "j.xml"
    assert run_cli("run", _strict_flight(tmp_path), "--in-process", "--duration", "2",
                   "--out", tmp_path / "o", "--no-plot", "--junit", junit) == 0
    captured = capsys.readouterr()
    said = [ln for ln in captured.out.splitlines() if "[expect]" in ln and "not applied" in ln]
    assert said == ["[expect] not applied: the [expect] bounds hold for 1 s at h = 0.01 s; "
                    "this run has --duration 2"]
    assert "FAIL" not in captured.err
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite.get("failures") == "0" and suite.get("skipped") == "4"
    info = read_results(tmp_path / "o" / "results.csv").info
    assert info["expect"]["verdict"] == "not applied"
    assert info["expect"]["bounds"]["position"]["met"] is False     # but not applied


def test_flight_with_a_longer_duration_through_the_fmus_exits_0(tmp_path, built_fmus, capsys):
    assert run_cli("run", "flight", "--duration", "3", "--out", tmp_path / "o", "--fmu-dir",
                   built_fmus, "--no-plot") == 0
    out = capsys.readouterr().out
    assert ("[expect] not applied: the [expect] bounds hold for 600 s at h = 0.01 s; "
            "this run has --duration 3") in out


# --------------------------------------------------------------------------- user errors

@pytest.mark.parametrize("argv, needle", [
    (["run", "flihgt"], "did you mean 'flight'"),
    (["run", "../x/missing.toml"], "../x/missing.toml: no such file"),
    (["run", "--duration", "-1"], "positive number"),
    (["run", "--step", "abc"], "expected a number"),
    (["run", "--frobnicate"], "unrecognized arguments"),
    (["fly"], "invalid choice"),
    # Inputs that are no whole number of steps (they used to run 9.99 s, 10.01 s and
    # rows every 0.02 s without a word).
    (["run", "tumbling", "--duration", "10", "--step", "0.03"],
     "--duration 9.99 or 10.02 would be"),
    (["run", "--duration", "10.005"], "--duration 10 or 10.01 would be"),
    (["run", "--record-interval", "0.015"], "--record-interval 0.01 or 0.02 would be"),
    (["run", "--step", "0.07"], "--step 0.06 or 0.08 would divide it"),
])
def test_user_errors_exit_2_with_a_message(argv, needle, capsys):
    assert run_cli(*argv, "--in-process") == 2 if argv[0] == "run" else run_cli(*argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_a_file_duration_that_is_no_whole_number_of_steps_exits_2(tmp_path, capsys):
    p = tmp_path / "odd.toml"
    p.write_text(load("stationary").text.replace("duration = 15192.0", "duration = 120.005")
                 .replace("step = 0.02 ", "step = 0.01 "))
    assert run_cli("run", p, "--in-process", "--out", tmp_path / "o") == 2
    err = capsys.readouterr().err
    assert f"{p}: duration: 120.005 s is not a whole number of steps of 0.01 s" in err
    assert "120 or 120.01 would be" in err


def test_run_scenarios_in_a_folder_named_scenarios_points_at_ggins_scenarios(capsys,
                                                                            monkeypatch):
    monkeypatch.chdir(ROOT)                           # the checkout has a scenarios/ folder
    assert run_cli("run", "scenarios", "--in-process") == 2
    err = capsys.readouterr().err
    assert "scenarios: a folder, not a scenario" in err and "ggins scenarios" in err


def test_a_bad_scenario_file_names_file_and_key(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text(load("flight").text.replace("wobble_deg", "wobble_dg"))
    out = tmp_path / "o"
    assert run_cli("run", p, "--out", out, "--in-process") == 2
    err = capsys.readouterr().err
    assert str(p) in err and "trajectory.wobble_dg" in err and "'wobble_deg'" in err
    assert not out.exists() or not any(out.iterdir())             # nothing written


def test_no_command_prints_help_and_exits_2(capsys):
    assert run_cli() == 2
    assert "usage: ggins" in capsys.readouterr().err


def test_a_failed_run_leaves_no_result_looking_complete(tmp_path, capsys, monkeypatch):
    from ggins.master import cosim
    from ggins.master import parts
    out = tmp_path / "o"
    out.mkdir()
    for name in ("results.csv", "errors.png", "summary.txt"):     # an earlier run's products
        (out / name).write_text("old")

    def boom(self, t, h):
        if t > 0.5:
            raise cosim.CosimError("navigator refused the step at t = 0.51 s: test")
        self._nav.step(self._u, h)

    monkeypatch.setattr(parts.InProcessNav, "step", boom)
    junit = tmp_path / "junit.xml"
    assert run_cli("run", "--in-process", "--duration", "2", "--out", out,
                   "--junit", junit) == 3
    err = capsys.readouterr().err
    assert "the run failed" in err and "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == ["results.csv.partial", "results.json"]
    assert read_results(out / "results.csv.partial").status == "failed"
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite.get("errors") == "1"
    assert "t = 0.51 s" in suite.find("testcase/error").get("message")


def test_no_traceback_reaches_the_user_from_the_console(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("duration = [")
    r = ggins_subprocess("run", p, "--in-process")
    assert r.returncode == 2
    assert "not valid TOML" in r.stderr and "Traceback" not in r.stderr


def test_ctrl_c_exits_130_and_leaves_a_marked_partial_file(tmp_path):
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "ggins.cli.command", "run", "flight", "--in-process",
                             "--duration", "600", "--out", str(out), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env())
    partial = out / "results.csv.partial"
    deadline = time.time() + 120
    try:
        while not (partial.exists() and partial.stat().st_size > 50_000):
            assert proc.poll() is None, proc.communicate()
            assert time.time() < deadline, "the run never started writing"
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    assert not (out / "results.csv").exists()
    res = read_results(partial)
    assert not res.complete and res.status == "interrupted"
    assert 0 < res["t"][-1] < 600
    assert (out / "errors.png").exists()       # the plot of what was run, titled INTERRUPTED


@pytest.mark.parametrize("reader", ["head -1", "true"])
def test_a_closed_pipe_is_not_a_failed_bound(tmp_path, reader):
    """ggins run tumbling | head -1: the output is cut, the run goes on, status 0."""
    cmd = (f"set -o pipefail; {sys.executable} -m ggins.cli.command run tumbling --in-process "
           f"--duration 1 --no-plot --out {tmp_path / 'o'} | {reader}")
    r = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, env=_env(),
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr
    if reader == "head -1":
        assert r.stdout.startswith("tumbling: complete")
    assert read_results(tmp_path / "o" / "results.csv").complete


# --------------------------------------------------------------------------- other commands

def test_scenarios_lists_names_with_descriptions(capsys):
    assert run_cli("scenarios") == 0
    out = capsys.readouterr().out
    for name, desc in shipped().items():
        assert any(line.startswith(name) and desc in line for line in out.splitlines())
    assert "(default)" in next(line for line in out.splitlines() if line.startswith("flight "))


def test_build_and_validate(tmp_path, capsys):
    d = tmp_path / "fmus"
    assert run_cli("build", "--out", d, "--no-systems") == 0
    assert all((d / f"{model}.fmu").is_file() for model in fmubuild.SLAVES)
    assert (d / fmubuild.VEHICLE_FMU).is_file()               # the example vehicle too
    capsys.readouterr()
    assert run_cli("validate", "--fmu-dir", d) == 0
    out = capsys.readouterr().out
    from ggins.build import cc as cbuild
    from ggins.build.native import NATIVE_MODELS
    # FMI 2.0 and 3.0 of every native model
    native = 0 if cbuild.find_cc() is None else 2 * len(NATIVE_MODELS)
    assert out.count(": valid") == len(fmubuild.SLAVES) + 1 + native
    for m in NATIVE_MODELS:
        assert (f"native/fmi3/{m}.fmu: valid" in out) == bool(native), m


def test_validate_never_builds_a_truncated_fmu_fails_and_stays_as_it_was(tmp_path, built_fmus,
                                                                       capsys):
    import shutil
    d = tmp_path / "f"
    shutil.copytree(built_fmus, d)
    cut = (built_fmus / "GGTruth.fmu").read_bytes()[:1000]
    (d / "GGTruth.fmu").write_bytes(cut)
    assert run_cli("validate", "--fmu-dir", d) == 1
    out = capsys.readouterr()
    assert f"{d / 'GGTruth.fmu'}: not a readable FMU" in out.out
    assert f"{d / 'GGNavigator.fmu'}: valid" in out.out
    assert "did not validate" in out.err and "building" not in out.err
    assert (d / "GGTruth.fmu").read_bytes() == cut                 # left exactly as it was


def test_validate_names_missing_and_broken_fmus_and_builds_nothing(tmp_path, built_fmus,
                                                                   capsys):
    import shutil
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run_cli("validate", "--fmu-dir", empty) == 1
    out = capsys.readouterr().out
    assert all(f"{empty / f'{m}.fmu'}: missing" in out for m in fmubuild.SLAVES)
    assert list(empty.iterdir()) == []
    d = tmp_path / "f"
    shutil.copytree(built_fmus, d)
    (d / "GGSensor.fmu").write_bytes(b"PK\x05\x06" + b"\0" * 18)     # an empty zip
    assert run_cli("validate", "--fmu-dir", d) == 1
    assert f"{d / 'GGSensor.fmu'}: not a readable FMU of this model" in capsys.readouterr().out
    assert run_cli("validate", "--fmu-dir", tmp_path / "nowhere") == 2
    assert "no such folder" in capsys.readouterr().err
    assert not (tmp_path / "nowhere").exists()


def test_errors_dispatches_to_the_error_analysis(monkeypatch):
    import ggins.cli.errors
    seen = []
    monkeypatch.setattr(ggins.cli.errors, "cli_main", lambda argv: seen.append(argv) or 7)
    assert run_cli("errors", "--foo", "bar") == 7
    assert seen == [["--foo", "bar"]]


def test_a_rebuild_refreshes_the_system_files(tmp_path, built_fmus):
    import shutil
    d = tmp_path / "f"
    shutil.copytree(built_fmus, d)
    from ggins.build.systems import write_systems
    write_systems(d)
    before = {f: (d / f).stat().st_mtime_ns for f in fmubuild.SYSTEM_FILES}
    (d / "GGTruth.fmu").write_bytes(b"not an fmu")                 # stale: must be rebuilt
    fmubuild.ensure_fmus(d)
    assert fmubuild.stale_fmus(d) == []
    assert all((d / f).stat().st_mtime_ns > before[f] for f in fmubuild.SYSTEM_FILES)
