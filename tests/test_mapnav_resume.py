"""A stopped ``ggins mapnav`` Monte-Carlo, run again, loads the runs it kept and
computes only the missing ones; its statistics are those of one uninterrupted run.
The runs go through a serial stand-in for ``montecarlo.run_tasks`` (the dask cluster
is not what is tested here: which tasks run, and what is kept, is)."""
import dataclasses

import numpy as np
import pytest

pytest.importorskip("scipy")
pytest.importorskip("xarray")

from ggins.analysis import mapnav as mn  # noqa: E402
from ggins.analysis import montecarlo  # noqa: E402
from ggins.master.scenario import load  # noqa: E402

SPEC = mn.MapSpec(extent=32000.0, spacing=500.0)


class Stop(Exception):
    pass


def _serial(stop_after=None, ran=None):
    def run_tasks(fn, arglists, **kwargs):
        out = []
        for a in arglists:
            if stop_after is not None and len(out) == stop_after:
                raise Stop
            out.append(fn(*a))
            if ran is not None:
                ran.append(a)
        return out
    return run_tasks


def test_a_stopped_monte_carlo_resumes_with_the_same_statistics(tmp_path, monkeypatch):
    sc = load("mapnav_rough").with_run(duration=2.0, record_interval=1.0)
    go = dict(with_crlb=False, progress=False)
    monkeypatch.setattr(montecarlo, "run_tasks", _serial(stop_after=1))
    with pytest.raises(Stop):                                  # stopped after one run
        mn.monte_carlo(sc, 3, SPEC, tmp_path / "maps", runs_dir=tmp_path / "a", **go)
    kept = list((tmp_path / "a").glob("*.npz"))
    assert len(kept) == 1 and not list((tmp_path / "a").glob("*.tmp"))
    with np.load(kept[0], allow_pickle=False) as z:                   # arrays and JSON only
        assert {"t", "err", "P", "nees", "meta"} <= set(z.files)
    ran = []
    monkeypatch.setattr(montecarlo, "run_tasks", _serial(ran=ran))
    resumed = mn.monte_carlo(sc, 3, SPEC, tmp_path / "maps", runs_dir=tmp_path / "a", **go)
    assert resumed.reused == 1 and len(ran) == 2                # only the missing two ran
    whole = mn.monte_carlo(sc, 3, SPEC, tmp_path / "maps", runs_dir=tmp_path / "b", **go)
    assert whole.reused == 0
    for key in ("err", "P", "nees"):
        np.testing.assert_array_equal(getattr(resumed, key), getattr(whole, key))
    assert resumed.counts == whole.counts
    # a different run (another duration) is not mistaken for a kept one
    ran.clear()
    other = mn.monte_carlo(dataclasses.replace(sc, duration=3.0), 2, SPEC, tmp_path / "maps",
                           runs_dir=tmp_path / "a", **go)
    assert other.reused == 0 and len(ran) == 2


def test_a_kept_file_that_is_not_a_run_is_refused_and_run_again(tmp_path, monkeypatch, capsys):
    sc = load("mapnav_rough").with_run(duration=2.0, record_interval=1.0)
    go = dict(with_crlb=False, progress=False, runs_dir=tmp_path / "a")
    monkeypatch.setattr(montecarlo, "run_tasks", _serial())
    first = mn.monte_carlo(sc, 2, SPEC, tmp_path / "maps", **go)
    bad = sorted((tmp_path / "a").glob("*.npz"))[0]
    np.savez(bad, t=np.zeros(3))                                   # not a run: no err, P, nees
    again = mn.monte_carlo(sc, 2, SPEC, tmp_path / "maps", **go)
    err = capsys.readouterr().err
    assert again.reused == 1 and str(bad) in err and "computing it again" in err
    np.testing.assert_array_equal(again.err, first.err)
