"""``python -m benchmarks.budget --quick``: one JSON document with both costs and their
ratios, and the Monte-Carlo answering the budget's question (spread/σ inside its band)."""
import json


def test_the_quick_budget_benchmark_reports_the_ratio(capsys):
    from benchmarks.budget import main
    assert main(["--quick", "--workers", "1"]) == 0
    out = capsys.readouterr()
    d = json.loads(out.out)
    assert d["duration_s"] == 60.0 and d["runs"] == 4 and d["step_s"] == 0.01
    assert d["budget"]["cpu_s"] > 0 and d["one_run"]["cpu_s"] > 0
    assert d["ratio_cpu_mc_over_budget"] == d["monte_carlo"]["cpu_s_estimate"] / d["budget"]["cpu_s"]
    assert d["spread_over_sigma"] and d["within_band"], d["spread_over_sigma"]
    assert "ratio Monte-Carlo / budget, CPU" in out.err
