"""A recorded trajectory: the CSV of GGSensor's inputs at the step (ggins.master.external).

The format round-trips bit for bit; every refusal names the file, the line and the
column; a scenario with ``kind = "Recorded"`` resolves and checks its file. The point
of it all: the recording of a built-in trajectory navigates exactly as the built-in
one, in process, through the GGSensor FMU fed row by row, and through the fmpy
script of the README.
"""
import re
import runpy
from pathlib import Path

import numpy as np
import pytest

from ggins import INPUT_NAMES
from ggins.master import cosim
from ggins.master import external
from ggins.master import timegrid
from ggins.physics import sensor as sn
from ggins.master.external import COLUMNS, Recorded, RecordingError, read_kinematics, record
from ggins.fmi.fmiclient import Slave
from ggins.nav.navigator import Navigator
from ggins.master.results import read_results
from ggins.master.scenario import ScenarioError, load, loads
from ggins.physics.truth import Truth

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
FLIGHT_S = 120.0


def grid(sc, n):
    """t_k = k·h, k = 0 … n, of a scenario's step: a recording's time column."""
    return timegrid.times(np.arange(n + 1), sc.step)


def sampled(sc, n):
    """h·k as a double product, k = 0 … n: where the truth (TruthStream) samples a
    trajectory, and so where ``record`` evaluates it (an ulp from grid at most)."""
    return sc.step * np.arange(n + 1)


def chain(trajectory, sc, n):
    """The in-process chain over n steps: (readings (n+1, 18), true states (n+1, 19),
    navigator outputs (n+1, 19)) at t_k. The readings of ggins.physics.truth.Truth at t_k; the
    navigator started from the trajectory's kinematics at t = 0 (gravity from the
    truth) and stepped from t_k by the reading at t_k."""
    t = sampled(sc, n)
    readings, states = Truth(trajectory, sc.field, sc.gradiometer, sc.step).sample(t)
    k0 = trajectory.kinematics(t[:1], sc.omega_e)
    nav = Navigator(sc.gradiometer.L, sc.omega_e, k0.r_e[0], k0.v_e[0], states[0, 6:9],
                    k0.w_b[0], k0.q_eb[0])
    out = [nav.outputs()]
    for row in readings[:-1].tolist():
        nav.step(row, sc.step)
        out.append(nav.outputs())
    return readings, states, np.array(out)


@pytest.fixture(scope="module")
def recorded_flight(tmp_path_factory):
    """(the flight scenario cut to FLIGHT_S, its recording's path)."""
    sc = load("flight").with_run(duration=FLIGHT_S)
    return sc, record(sc, tmp_path_factory.mktemp("recorded") / "flight.csv")


# --------------------------------------------------------------------------- #
# The format.
# --------------------------------------------------------------------------- #

@pytest.mark.parametrize("name", ["flight", "tumbling"])
def test_a_recording_round_trips_bit_for_bit(tmp_path, name):
    sc = load(name)
    path = record(sc, tmp_path / "a.csv", duration=30.0)
    t, kin = read_kinematics(path)
    n = timegrid.whole_steps(30.0, sc.step)
    assert np.array_equal(t, grid(sc, n))
    exact = sc.trajectory.kinematics(sampled(sc, n), sc.omega_e)  # at once, not in chunks
    for name_, a, b in zip(exact._fields[1:], exact[1:], kin[1:]):
        assert a.dtype == b.dtype and np.array_equal(a, b), name_
        assert np.array_equal(np.signbit(a), np.signbit(b)), name_   # -0.0 stays -0.0
    again = external.write_kinematics(tmp_path / "b.csv", t, kin)
    assert again.read_bytes() == path.read_bytes()
    lines = path.read_text().splitlines()
    assert lines[0] == ",".join(COLUMNS) == "t," + ",".join(sn.KINEMATIC_NAMES)
    assert lines[1].split(",")[0] == "0.0" and lines[36].split(",")[0] == "0.35"


def test_the_header_may_carry_the_units(tmp_path, recorded_flight):
    _, path = recorded_flight
    lines = path.read_text().splitlines()
    units = ",".join(f"{c} [{external.UNITS[c]}]" for c in COLUMNS)
    assert units.startswith("t [s],r_x [m],r_y [m],r_z [m],v_x [m/s]") and "dw_z [rad/s2]" in units
    (tmp_path / "u.csv").write_text("\n".join([units, *lines[1:50]]) + "\n")
    t, kin = read_kinematics(tmp_path / "u.csv")
    t0, kin0 = read_kinematics(path)
    assert np.array_equal(t, t0[:49]) and np.array_equal(kin.q_eb, kin0.q_eb[:49])


def _mutated(lines, case):
    """The lines of a recording changed as named; returns (lines, line, column, words)."""
    lines = list(lines)
    head = lines[0].split(",")
    row = lambda i: lines[i].split(",")                       # noqa: E731

    def put(i, col, text):
        r = row(i)
        r[COLUMNS.index(col)] = text
        lines[i] = ",".join(r)

    if case == "missing column":
        lines[0] = ",".join(head[:-1])
        return lines, 1, 20, "missing column dw_z"
    if case == "extra column":
        lines[0] = ",".join([*head, "temperature"])
        return lines, 1, 21, "not a column name"
    if case == "misspelt column":
        lines[0] = lines[0].replace("acc_y", "ac_y")
        return lines, 1, 9, "did you mean 'acc_y'"
    if case == "misordered columns":
        head[1], head[2] = head[2], head[1]
        lines[0] = ",".join(head)
        return lines, 1, 2, "'r_y' where 'r_x' belongs"
    if case == "repeated column":
        head[3] = "r_x"
        lines[0] = ",".join(head)
        return lines, 1, 4, "'r_x' again (first in column 2)"
    if case == "wrong unit":
        lines[0] = lines[0].replace("v_z", "v_z [km/h]")
        return lines, 1, 7, "'v_z': a unit other than 'm/s'"
    if case == "no header":
        lines[0] = ""
        return lines, 1, 1, "no header"
    if case == "too few fields":
        lines[5] = ",".join(row(5)[:-2])
        return lines, 6, "dw_y", "18 fields, expected 20: no value for dw_y, dw_z"
    if case == "too many fields":
        lines[5] = lines[5] + ",1.0"
        return lines, 6, 21, "21 fields, expected 20"
    if case == "not a number":
        put(7, "v_y", "12.5m/s")
        return lines, 8, "v_y", "not a number"
    if case == "empty line":
        lines.insert(4, "")
        return lines, 5, "t", "an empty line"
    if case == "nan":
        put(9, "acc_z", "nan")
        return lines, 10, "acc_z", "nan is not finite"
    if case == "infinity":
        put(3, "dw_x", "-inf")
        return lines, 4, "dw_x", "-inf is not finite"
    if case == "not from 0":
        lines = [lines[0], *lines[2:]]
        return lines, 2, "t", "starts at t = 0"
    if case == "not increasing":
        put(6, "t", row(5)[0])
        return lines, 7, "t", "must increase strictly"
    if case == "not at k·h":
        put(36, "t", repr(35 * 0.01))                         # 0.35000000000000003
        return lines, 37, "t", "0.35000000000000003 s, expected 0.35 s"
    if case == "a step left out":
        del lines[8]
        return lines, 9, "t", "0.08 s, expected 0.07 s"
    if case == "quaternion not unit":
        put(11, "q_w", repr(float(row(11)[COLUMNS.index("q_w")]) + 2e-5))
        return lines, 12, "q_w q_x q_y q_z", "must be unit to 1e-06"
    if case == "one row":
        return lines[:2], 3, "t", "at least two rows"
    raise AssertionError(case)


CASES = ["missing column", "extra column", "misspelt column", "misordered columns",
         "repeated column", "wrong unit", "no header", "too few fields", "too many fields",
         "not a number", "empty line", "nan", "infinity", "not from 0", "not increasing",
         "not at k·h", "a step left out", "quaternion not unit", "one row"]


@pytest.mark.parametrize("case", CASES)
def test_every_refusal_names_the_file_the_line_and_the_column(tmp_path, recorded_flight, case):
    _, good = recorded_flight
    lines, line, column, words = _mutated(good.read_text().splitlines()[:40], case)
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(RecordingError) as info:
        read_kinematics(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: line {line}, column {column}: "), msg
    assert words in msg, msg
    with pytest.raises(ScenarioError, match=re.escape(f"trajectory.file: {path}: line {line}")):
        loads(_scenario_text(path.name, duration=0.1), source=str(tmp_path / "s.toml"))


def test_writing_checks_what_it_writes(tmp_path, recorded_flight):
    t, kin = read_kinematics(recorded_flight[1])
    with pytest.raises(RecordingError, match=r"line 37, column t: 0.35000000000000003 s, "
                                             r"expected 0\.35 s"):
        external.write_kinematics(tmp_path / "x.csv", np.arange(len(t)) * 0.01, kin)
    with pytest.raises(ValueError, match=r"Kinematics.q_eb has shape \(12001, 3\)"):
        external.write_kinematics(tmp_path / "x.csv", t, kin._replace(q_eb=kin.q_eb[:, :3]))
    with pytest.raises(ValueError, match="not a whole number of steps of 0.03 s; 9.99 or 10.02"):
        record(load("flight"), tmp_path / "x.csv", duration=10.0, step=0.03)


def test_recorded_serves_rows_only(recorded_flight):
    sc, path = recorded_flight
    rec = Recorded(str(path))
    assert (rec.step, rec.duration, rec.n_steps) == (0.01, FLIGHT_S, 12000)
    kin = rec.kinematics(np.arange(12001) * 0.01, sc.omega_e)   # k·h one ulp off: row k
    assert np.array_equal(kin.t, grid(sc, 12000))
    assert np.array_equal(rec.motion([0.5], sc.omega_e).C_eb,
                          sc.trajectory.motion([0.5], sc.omega_e).C_eb)
    for t in (0.005, -0.01, 120.01):
        with pytest.raises(ValueError, match=rf"t = {t!r} s is not a row of the recording "
                                             r"\(rows at t = k·0.01 s, k = 0 … 12000"):
            rec.kinematics([0.0, t], sc.omega_e)
    assert rec == Recorded(str(path)) and hash(rec) == hash(Recorded(str(path)))


# --------------------------------------------------------------------------- #
# Scenarios.
# --------------------------------------------------------------------------- #

def _scenario_text(file, duration=FLIGHT_S, step=0.01):
    """The flight scenario with its trajectory replaced by a recording."""
    text = (ROOT / "scenarios" / "flight.toml").read_text()
    text = re.sub(r"\[trajectory\].*?\n\n", f'[trajectory]\nkind = "Recorded"\nfile = "{file}"\n\n',
                  text, flags=re.S)
    assert 'kind = "Recorded"' in text
    return (text.replace("duration = 600.0", f"duration = {duration!r}")
            .replace("step = 0.01 ", f"step = {step!r} "))


def test_a_scenario_names_its_recording_relative_to_its_folder(tmp_path, recorded_flight,
                                                               monkeypatch):
    _, path = recorded_flight
    folder = tmp_path / "trials"
    folder.mkdir()
    (folder / "flight.csv").symlink_to(path)
    (folder / "rec.toml").write_text(_scenario_text("flight.csv"))
    monkeypatch.chdir(tmp_path)
    sc = load("trials/rec.toml")
    assert sc.trajectory == Recorded("trials/flight.csv")
    assert sc.n_steps == 12000 and sc.field == load("flight").field
    assert load(str(folder / "rec.toml")).trajectory == Recorded(str(folder / "flight.csv"))
    # As text, relative to the current folder; absolute paths as they are.
    assert loads(_scenario_text("trials/flight.csv")).trajectory == sc.trajectory
    assert loads(_scenario_text(str(path))).trajectory == Recorded(str(path))


@pytest.mark.parametrize("change, words", [
    (dict(duration=120.5), "rec.toml: duration: 120.5 s: longer than the recording "),
    (dict(step=0.02), "rec.toml: step: 0.02 s: the recording "),
    (dict(file="nowhere.csv"), "rec.toml: trajectory.file: "),
    (dict(file=3), "rec.toml: trajectory.file: expected a string, got an integer (3)"),
])
def test_a_scenario_and_its_recording_must_agree(tmp_path, recorded_flight, change, words):
    _, path = recorded_flight
    (tmp_path / "flight.csv").symlink_to(path)
    kw = {"file": "flight.csv", **change}
    text = _scenario_text(kw.pop("file"), **kw)
    if change.get("file") == 3:
        text = text.replace('file = "3"', "file = 3")
    (tmp_path / "rec.toml").write_text(text)
    with pytest.raises(ScenarioError) as info:
        load(str(tmp_path / "rec.toml"))
    msg = str(info.value)
    assert words in msg, msg
    if "duration" in change:
        assert "ends at 120 s" in msg
    if "step" in change:
        assert "sampled at h = 0.01 s" in msg
    if change.get("file") == "nowhere.csv":
        assert f"{tmp_path / 'nowhere.csv'}: cannot read" in msg


def test_run_options_must_fit_the_recording(tmp_path, recorded_flight):
    _, path = recorded_flight
    sc = loads(_scenario_text(str(path), duration=60.0))
    assert sc.with_run(duration=FLIGHT_S).n_steps == 12000
    with pytest.raises(ScenarioError, match=r"^--duration 600: longer than the recording .* "
                                            r"ends at 120 s$"):
        sc.with_run(duration=600)
    with pytest.raises(ScenarioError, match=r"^--step 0.005: the recording .* is sampled at "
                                            r"h = 0.01 s"):
        sc.with_run(step=0.005)


# --------------------------------------------------------------------------- #
# The same errors as the built-in trajectory, sampled.
# --------------------------------------------------------------------------- #

def test_the_recorded_flight_navigates_as_the_built_in_flight_bit_for_bit(recorded_flight):
    sc, path = recorded_flight
    built_in = chain(sc.trajectory, sc, sc.n_steps)
    recorded = chain(Recorded(str(path)), sc, sc.n_steps)
    for a, b in zip(built_in, recorded):                  # readings, truth, navigator
        assert np.array_equal(a, b)
    err = np.linalg.norm(recorded[2][6:, 0:3] - recorded[1][6:, 0:3], axis=1).max()
    assert 0 < err < 1e-6                                  # m: a real run, near the floor


def test_the_navigator_is_no_more_right_than_acc_and_dw_are_derivatives(tmp_path,
                                                                       recorded_flight):
    """What docs/recorded.md says of a logger's acc and dw: finite differences of v and
    w (numpy.gradient at the step) in place of the exact derivatives."""
    sc, path = recorded_flight
    t, kin = read_kinematics(path)

    def peak(**change):
        twin = external.write_kinematics(tmp_path / "twin.csv", t, kin._replace(**change))
        _, states, out = chain(Recorded(str(twin)), sc, sc.n_steps)
        return np.linalg.norm(out[6:, 0:3] - states[6:, 0:3], axis=1).max()

    exact = peak()
    acc = peak(acc_e=np.gradient(kin.v_e, sc.step, axis=0))
    dw = peak(dw_b=np.gradient(kin.w_b, sc.step, axis=0))
    # measured: 2.2e-8 m, 4.5e-5 m, 8.6 m (the figures of docs/recorded.md)
    assert exact < 1e-7 and 1e-5 < acc < 1e-4 and 1.0 < dw < 100.0, (exact, acc, dw)


def test_the_master_in_process_navigates_a_recording_as_the_chain(tmp_path, recorded_flight):
    sc, path = recorded_flight
    rec = loads(_scenario_text(str(path)), source=str(tmp_path / "rec.toml"))
    res = cosim.run(rec, tmp_path / "run", mode="in-process", progress=False)
    _, states, out = chain(rec.trajectory, rec, rec.n_steps)
    table = read_results(res.results_path)
    k = np.arange(0, rec.n_steps + 1, rec.record_every)
    assert np.array_equal(table.data[:, 0], grid(rec, rec.n_steps)[k])
    assert np.array_equal(table.data[:, 1:20], states[k])
    # The master starts the navigator from the truth's state (q normalised once more):
    # the same outputs here, bit for bit.
    assert np.array_equal(table.data[:, 20:39], out[k])


@pytest.mark.parametrize("mode", ["in-process", "fmu"])
def test_the_master_runs_a_recording_as_the_built_in_trajectory_bit_for_bit(
        tmp_path, recorded_flight, mode, request):
    """The must-show: a recorded trajectory gives the built-in one's errors, and its whole
    results file, bit for bit. Through the FMUs the built-in runs GGTruth → navigator and
    the recording runs the master's playback → GGSensor → navigator."""
    fmu_dir = request.getfixturevalue("built_fmus") if mode == "fmu" else None
    sc, path = recorded_flight
    rec = loads(_scenario_text(str(path)), source=str(tmp_path / "rec.toml"))
    assert rec.motion_kind == "recorded"
    runs = [cosim.run(s, tmp_path / name, mode=mode, fmu_dir=fmu_dir, progress=False)
            for name, s in (("built-in", sc), ("recorded", rec))]
    assert all(r.complete for r in runs)
    a, b = (read_results(r.results_path).data for r in runs)
    assert a.shape == b.shape and np.array_equal(a, b)


@pytest.mark.parametrize("name, duration", [("flight", FLIGHT_S), ("noisy_flight", 2.0)])
def test_the_sensor_fmu_fed_row_by_row_gives_the_in_process_readings(built_fmus, tmp_path,
                                                                     name, duration):
    # noisy_flight: the noise is a function of the sample index, which the FMU counts.
    sc = load(name).with_run(duration=duration)
    rec = Recorded(str(record(sc, tmp_path / f"{name}.csv")))
    t, kin = read_kinematics(rec.file)
    rows = np.column_stack([kin.r_e, kin.v_e, kin.acc_e, kin.q_eb, kin.w_b, kin.dw_b])
    p, earth, seed = sn.parameters_of(sc.field, sc.gradiometer, sc.step)
    got = np.empty((len(t), 21))
    with Slave(built_fmus / "GGSensor.fmu", "sensor") as s:
        s.initialise({**p, "earth": earth, "seed": seed})
        inputs, outputs = s.inputs(sn.KINEMATIC_NAMES), s.outputs([*INPUT_NAMES, *sn.GRAVITY_NAMES])
        for k, tk in enumerate(t.tolist()):
            inputs.write(rows[k])                        # the kinematics at t_k …
            got[k] = outputs.read()                      # … give the readings at t_k
            if k < len(t) - 1:
                s.step(tk, sc.step)
    readings, states, out = chain(rec, sc, len(t) - 1)
    assert np.array_equal(got[:, :18], readings) and np.array_equal(got[:, 18:], states[:, 6:9])
    if name == "flight":
        assert np.array_equal(out, chain(sc.trajectory, sc, len(t) - 1)[2])


def _doc_script():
    """The README's fmpy script of a recorded trajectory."""
    found = [b for b in re.findall(r"^```python\n(.*?)^```", README.read_text(encoding="utf-8"),
                                   flags=re.S | re.M) if "external.record(" in b]
    assert len(found) == 1, "README: one fmpy script of a recorded trajectory"
    return found[0]


SCRIPT_RUN = 'ggins.load_scenario("flight").with_run(duration=60)'


@pytest.mark.parametrize("run", [SCRIPT_RUN, 'ggins.load_scenario("noisy_flight").with_run(duration=2)'])
def test_the_fmpy_script_gives_the_in_process_chains_errors_bit_for_bit(built_fmus, tmp_path,
                                                                       monkeypatch, capsys, run):
    # noisy_flight: the readings at t_k carry the noise of sample k, as in process.
    (tmp_path / "build").mkdir()
    (tmp_path / "build" / "fmu").symlink_to(built_fmus)
    script = _doc_script()
    assert SCRIPT_RUN in script
    (tmp_path / "script.py").write_text(script.replace(SCRIPT_RUN, run))
    monkeypatch.chdir(tmp_path)
    ns = runpy.run_path(str(tmp_path / "script.py"), run_name="__main__")
    printed = capsys.readouterr().out
    sc, u, y, nav = ns["sc"], ns["u"], ns["y"], ns["nav"]
    n = sc.n_steps
    assert len(u) == len(y) == len(nav) == n + 1
    readings, states, out = chain(Recorded(str(tmp_path / "flight.csv")), sc, n)
    assert np.array_equal(np.column_stack([y[c] for c in INPUT_NAMES]), readings)
    names = ("r_x", "r_y", "r_z", "v_x", "v_y", "v_z")
    assert np.array_equal(np.column_stack([nav[c] for c in names]), out[:, :6])
    dr = np.linalg.norm(out[:, 0:3] - states[:, 0:3], axis=1)
    dv = np.linalg.norm(out[:, 3:6] - states[:, 3:6], axis=1)
    assert np.array_equal(ns["dr"], dr) and np.array_equal(ns["dv"], dv)
    assert printed == f"peak |dr| {dr[6:].max():.2e} m, |dv| {dv[6:].max():.2e} m/s\n"
    if run == SCRIPT_RUN:                     # the README says what the script prints:
        # float-floor figures, whose last digit follows the machine's libm and numpy's
        # SIMD loops (AVX-512 exp/log differ by an ulp), so held to 2 % each
        said = re.search(r"It prints `peak \|dr\| (\S+) m, \|dv\| (\S+) m/s`",
                         README.read_text(encoding="utf-8"))
        assert said, "the README no longer says what the script prints"
        assert float(said[1]) == pytest.approx(dr[6:].max(), rel=0.02)
        assert float(said[2]) == pytest.approx(dv[6:].max(), rel=0.02)
    if sc.name == "flight":                   # and the built-in flight gives the same
        assert np.array_equal(chain(sc.trajectory, sc, n)[2], out)


def test_fmpy_records_a_feedthrough_fmus_outputs_of_the_inputs_a_step_before(built_fmus,
                                                                           tmp_path):
    """Why the script shifts GGSensor's table: fed the recording as it is, the row fmpy
    records at t_k holds the readings of the kinematics at t_k-1."""
    from fmpy import simulate_fmu
    from fmpy.util import read_csv

    sc = load("flight").with_run(duration=0.5)
    rec = Recorded(str(record(sc, tmp_path / "flight.csv")))
    p, earth, seed = sn.parameters_of(sc.field, sc.gradiometer, sc.step)
    y = simulate_fmu(str(built_fmus / "GGSensor.fmu"), stop_time=sc.duration,
                     output_interval=sc.step, input=read_csv(rec.file), output=INPUT_NAMES,
                     start_values={**p, "earth": earth, "seed": seed})
    got = np.column_stack([y[c] for c in INPUT_NAMES])
    readings = chain(rec, sc, sc.n_steps)[0]
    assert np.array_equal(got[0], readings[0]) and np.array_equal(got[1:], readings[:-1])
