"""Consistency of the aided filter by Monte-Carlo (ggins.analysis.consistency) on dask.

The fast test runs the machinery on two short runs; the slow one is the claim: with
20 runs of 10 minutes of aided_flight, each drawing its start error and its 18
accelerometer biases from the filter's prior, the average NEES of position, velocity
and attitude lies in the 95 % χ² band, and the biases end inside their σ.
"""
import numpy as np
import pytest

from ggins.analysis.consistency import BLOCKS, monte_carlo
from ggins.master.scenario import load


def test_the_monte_carlo_machinery_on_two_short_runs():
    res = monte_carlo(load("aided_flight"), runs=2, duration=5.0, n_workers=1, progress=False)
    assert res.nees.shape == (2, 6, len(BLOCKS)) and np.all(np.isfinite(res.nees))
    assert not np.allclose(res.err[0], res.err[1])          # two different draws
    lo, hi = res.band()
    assert 0 < lo < 3 < hi and "NEES" in res.table()


@pytest.mark.slow
def test_twenty_runs_of_ten_minutes_are_consistent():
    res = monte_carlo(load("aided_flight"), runs=20, duration=600.0, progress=False)
    print(res.table())
    lo, hi = res.band()
    m = res.mean_nees()[1:].mean(axis=0)
    # measured (20 × 600 s, 2 min at a load of 2, ~7 min at 7): time-mean NEES̄ 2.92
    # position, 2.92 velocity, 2.92 attitude in [2.02, 4.17]; 98.8, 98.0, 99.8 % of the
    # epochs in the band; RMS error / RMS σ 0.91 … 1.06; bias NEES̄ 13.1 in
    # [9.95, 14.24] (12 states); 94.2 % of the bias components within 2σ
    assert np.all((m > lo) & (m < hi)), m
    assert np.all(res.inside() >= 0.9), res.inside()
    assert np.all(np.abs(res.rms_ratio() - 1.0) < 0.2), res.rms_ratio()
    blo, bhi = res.band(dof=12)
    assert blo < res.bias_nees.mean() < bhi
    assert np.mean(np.abs(res.bias_err / res.bias_sig) < 2.0) > 0.9


def test_the_command_refuses_a_scenario_without_aiding(capsys):
    from ggins.cli.command import main
    assert main(["consistency", "flight"]) == 2
    assert "no [aiding] section" in capsys.readouterr().err
    assert main(["consistency", "aided_flight", "--runs", "0", "--duration", "2"]) == 0
    assert "measurements accepted/refused" in capsys.readouterr().out


@pytest.mark.slow
def test_aided_flight_two_hours():
    """The claims of docs/aiding.md for aided_flight (2 h, ~6 min): vertical bounded
    against free-inertial divergence, horizontal bounded while GNSS is valid, inside
    3σ in the outage, reconverged after it."""
    from ggins.analysis.consistency import run
    sc = load("aided_flight")
    r = run(sc, free=True)
    (a, b), = sc.aiding.gnss.outages
    out, valid = (r.t >= a) & (r.t < b), (r.t >= 60.0) & ((r.t < a) | (r.t >= b))
    e, s = r.ned("r")
    f, _ = r.ned("r", free=True)
    # measured: vertical 6.95 cm (free-inertial 5.9e6 m); horizontal 0.70, 0.84 m;
    # in the outage 100 % (N, E) and 99.9 % (D) inside 3σ; 0.27, 0.11 m 5-10 min after
    assert np.abs(e[valid | out, 2]).max() < 0.1 < 1e6 < np.abs(f[:, 2]).max()
    assert np.abs(e[valid, :2]).max() < 1.2
    assert np.all(np.mean(np.abs(e[out]) <= 3 * s[out], axis=0) >= 0.99)
    after = (r.t >= b + 300.0) & (r.t < b + 600.0)
    assert np.abs(e[after, :2]).max() < 0.5
    ratio = np.abs(r.error[-1, 15:27]) / np.sqrt(np.einsum("ii->i", r.P[-1, 15:27, 15:27]))
    assert ratio.max() < 2.0                       # measured 1.27


@pytest.mark.slow
def test_baro_only_ten_hours():
    """Vertical bounded over 10 h; the horizontal free-inertial, inside the filter's
    3σ (~12 min on 2 loaded cores)."""
    from ggins.analysis.consistency import run
    r = run(load("baro_only"))
    e, s = r.ned("r")
    late = r.t >= 60.0
    # measured: vertical at most 0.19 m after the first minute; horizontal 147 and
    # 224 m at most, inside 3σ; σ_h 137 and 194 m at 10 h
    assert np.abs(e[late, 2]).max() < 0.3
    assert np.all(np.abs(e[late, :2]) <= 3 * s[late, :2])
    assert np.mean(np.abs(e[late, 2]) <= 3 * s[late, 2]) >= 0.99
    assert np.all(s[-1, :2] > 50.0)                # nothing observes the horizontal


def test_the_command_runs_a_preset_and_reports_the_errors_at_given_times(capsys):
    import json

    from ggins.cli.command import main
    assert main(["consistency", "aided_flight", "--runs", "0", "--duration", "2",
                 "--instrument", "navigation", "--at", "1,2", "--json", "-"]) == 0
    out = capsys.readouterr()
    doc = json.loads(out.out)
    assert doc["instrument"] == "navigation" and set(doc["at"]) == {"1", "2"}
    assert doc["at"]["2"]["r_h"]["sigma"] > 0 and "calibration" in doc   # the spec has k, m
    assert "aided errors" in out.err
    assert main(["consistency", "aided_flight", "--runs", "2", "--at", "1"]) == 2
    assert "--at: with --runs 0" in capsys.readouterr().err
    assert main(["consistency", "aided_flight", "--runs", "0", "--duration", "2",
                 "--at", "3"]) == 2
    assert "times in (0, 2] s" in capsys.readouterr().err


def test_a_preset_replaces_the_instrument_and_tunes_the_filter():
    import math

    from ggins.analysis.consistency import with_instrument
    from ggins.cli.instrument import preset_errors
    sc = load("aided_flight")
    nav = with_instrument(sc, preset_errors("navigation"))
    e, f = nav.gradiometer.errors, nav.aiding.filter
    assert e == preset_errors("navigation") and not any(e.bias[0])    # the scenario's biases gone
    # bias prior: the scenario's 1e-10, the spec's 4e-4 and K2 g² of the 1e-6 nonlinearity
    k2 = np.sqrt(np.mean(np.square(e.actual("nonlinearity"))))
    assert f.bias_sigma == pytest.approx(math.sqrt(1e-20 + 4e-4**2 + (k2 * 9.81**2)**2))
    assert f.calibration and f.noise_psd is None and f.resolution is None
    paper = with_instrument(sc, preset_errors("paper")).aiding.filter
    assert not paper.calibration and paper.bias_sigma == pytest.approx(1e-10)
