"""``ggins run`` on a scenario with [aiding] (issue 20): GGTruth with its aiding outputs
feeds GGAidedNavigator.fmu through the master; the results add the filter's 1-σ
columns, the table prints them, the plot draws ±3σ; [expect] holds the aided errors;
the in-process twin (ggins.nav.aided.AidedNavigator) gives the same results bit for
bit; ``--navigator`` chooses, and the run says which navigator it used."""
import json

import numpy as np
import pytest

from ggins.cli import command as cli
from ggins.fmi.variables import SIGMA_NAMES
from ggins.master import cosim
from ggins.master.results import read_results
from ggins.master.scenario import load, shipped_dir


def _states(res):
    return np.column_stack([res.data[:, i] for i, h in enumerate(res.headers)
                            if h.startswith(("truth_", "nav_", "sig_"))])


def test_the_aided_run_through_the_fmus_is_its_in_process_twin_bit_for_bit(tmp_path,
                                                                          built_fmus):
    sc = load("aided_flight").with_run(duration=3.0, record_interval=0.1)
    fmu = cosim.run(sc, tmp_path / "fmu", mode="fmu", fmu_dir=built_fmus)
    twin = cosim.run(sc, tmp_path / "ip", mode="in-process")
    assert fmu.navigator == "GGAidedNavigator.fmu" and twin.navigator == "in-process aided"
    a, b = read_results(fmu.results_path), read_results(twin.results_path)
    assert a.headers == b.headers and all(f"{n} [" in " ".join(a.headers) for n in SIGMA_NAMES)
    assert np.array_equal(_states(a), _states(b))          # every state and σ, exactly
    assert {k: v for k, v in fmu.summary.stats.items()} == twin.summary.stats
    # The filter is at work: GNSS fixes at 1 Hz pull the 2.7 m start error down, and
    # its σ falls from the prior's 3 m (independent of the errors: the covariance).
    assert fmu.summary.stats["err_r"].final < 0.5 * fmu.summary.stats["err_r"].startup
    assert fmu.summary.stats["sig_r_n"].final < 0.5 * 3.0
    free = cosim.run(sc, tmp_path / "free", mode="fmu", fmu_dir=built_fmus,
                     navigator="python")
    assert free.navigator == "GGNavigator.fmu"
    assert not any(h.startswith("sig_") for h in read_results(free.results_path).headers)
    assert free.summary.stats["err_r"].final > 2 * fmu.summary.stats["err_r"].final


def test_expect_bounds_hold_the_aided_errors(tmp_path, built_fmus, capsys):
    """Started on the truth, the free-inertial navigator stays within 1 cm for 3 s; the
    aided one follows 1.5 m GNSS noise: a 1 cm bound fails the aided run and is met by
    the free one on the same scenario, so the verdict is the aided navigator's."""
    text = (shipped_dir() / "aided_flight.toml").read_text(encoding="utf-8")
    text = text.replace("duration = 7200.0", "duration = 3.0") + "\n[expect]\nposition = 0.01\n"
    for line in ("dr_e = [2.0, -1.5, 1.0]", "dv_e = [0.03, -0.02, 0.01]",
                 "dg_e = [5e-6, -3e-6, 4e-6]", "dw_b = [5e-8, -8e-8, 3e-8]",
                 "attitude = [5e-5, -3e-5, 8e-5]"):
        assert line in text
        text = text.replace(line, line.split("=")[0] + "= [0.0, 0.0, 0.0]")
    path = tmp_path / "aided_short.toml"
    path.write_text(text, encoding="utf-8")
    common = ["--fmu-dir", str(built_fmus), "--no-plot", "--no-progress"]
    assert cli.main(["run", str(path), "--out", str(tmp_path / "a"), *common]) == 1
    out = capsys.readouterr()
    assert "FAIL [expect] peak position error" in out.err
    assert "(fmu, aided navigator GGAidedNavigator.fmu)" in out.out
    assert cli.main(["run", str(path), "--out", str(tmp_path / "f"), "--navigator", "python",
                     *common]) == 0
    out = capsys.readouterr()
    assert "[expect] all 1 bounds met" in out.out
    assert "free-inertial navigator does not use the scenario's [aiding]" in out.err
    assert "(fmu, python navigator GGNavigator.fmu)" in out.out


def test_navigator_aided_needs_aiding(tmp_path, capsys):
    assert cli.main(["run", "flight", "--navigator", "aided", "--in-process", "--out",
                     str(tmp_path)]) == 2
    assert "--navigator aided: flight has no [aiding] section" in capsys.readouterr().err


@pytest.mark.slow
def test_ggins_run_aided_flight_60_s_reports_aided_errors_with_sigma(tmp_path, built_fmus,
                                                                     capsys):
    out = tmp_path / "run"
    assert cli.main(["run", "aided_flight", "--duration", "60", "--fmu-dir", str(built_fmus),
                     "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr()
    assert "(fmu, aided navigator GGAidedNavigator.fmu)" in printed.out
    assert "aided_flight: complete, 6000 steps" in printed.out and "final 1σ" in printed.out
    res = read_results(out / "results.csv")
    assert res.info["settings"]["navigator"] == "GGAidedNavigator.fmu"
    side = json.loads((out / "results.json").read_text())
    assert all(f"{n} [" in " ".join(side["columns"]) for n in SIGMA_NAMES)
    # Consistent at the end: every N, E, D position error within 3σ of the filter.
    for a in "ned":
        assert abs(res.stats[f"err_r_{a}"].final) < 3 * res.stats[f"sig_r_{a}"].final, a
    assert res.stats["err_r"].final < 1.0                 # metres: GNSS-aided
    assert (out / "errors.png").stat().st_size > 10_000


def test_a_run_says_what_the_aided_navigator_cannot_carry(tmp_path, capsys):
    """GGAidedNavigator has no calibration parameters: ggins run says so, and that
    ggins consistency runs them; a scenario without them gets no such line."""
    assert cli.main(["run", "calibrated_flight", "--in-process", "--duration", "0.1",
                     "--no-plot", "--no-progress", "--out", str(tmp_path / "c")]) == 0
    err = capsys.readouterr().err
    assert "calibrated_flight: GGAidedNavigator has no parameters for the calibration " \
        "states ([aiding.filter] calibration); this run goes without them" in err
    assert cli.main(["run", "aided_flight", "--in-process", "--duration", "0.1",
                     "--no-plot", "--no-progress", "--out", str(tmp_path / "a")]) == 0
    assert "has no parameters for" not in capsys.readouterr().err
