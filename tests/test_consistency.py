"""Consistency of the aided filter by Monte-Carlo (ggins.consistency) on dask.

The fast test runs the machinery on two short runs; the slow one is the claim: with
20 runs of 10 minutes of aided_flight, each drawing its start error and its 18
accelerometer biases from the filter's prior, the average NEES of position, velocity
and attitude lies in the 95 % χ² band, and the biases end inside their σ.
"""
import numpy as np
import pytest

from ggins.consistency import BLOCKS, monte_carlo
from ggins.scenario import load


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
    # measured (20 × 600 s, ~7 min on 2 loaded cores): time-mean NEES̄ 2.93 position,
    # 2.93 velocity, 2.93 attitude in [2.02, 4.17]; 98.7, 98.0, 100 % of the epochs in
    # the band; RMS error / RMS σ 0.91 … 1.06; bias NEES̄ 13.1 in [9.95, 14.24] (12
    # states); 94.2 % of the bias components within 2σ
    assert np.all((m > lo) & (m < hi)), m
    assert np.all(res.inside() >= 0.9), res.inside()
    assert np.all(np.abs(res.rms_ratio() - 1.0) < 0.2), res.rms_ratio()
    blo, bhi = res.band(dof=12)
    assert blo < res.bias_nees.mean() < bhi
    assert np.mean(np.abs(res.bias_err / res.bias_sig) < 2.0) > 0.9


def test_the_command_refuses_a_scenario_without_aiding(capsys):
    from ggins.cli import main
    assert main(["consistency", "flight"]) == 2
    assert "no [aiding] section" in capsys.readouterr().err
    assert main(["consistency", "aided_flight", "--runs", "0", "--duration", "2"]) == 0
    assert "measurements accepted/refused" in capsys.readouterr().out
