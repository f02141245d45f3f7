"""Reports of a run: the error table, the PNG plot of errors against time, JUnit XML.

The table reads the run's :class:`ggins.results.Summary`, the JUnit report its
:class:`ggins.cosim.RunResult`; the plot reads the results file (its recorded
rows, drawn as block maxima when there are many). Matplotlib is driven through
the Agg backend (no screen needed).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from ggins.results import ERROR_NORMS, EXPECT_CHANNEL, Summary, read_results

#: Most points drawn per curve; longer results are drawn as block maxima.
_MAX_POINTS = 5000

_LABELS = {"err_r": ("position", "|δr|"), "err_v": ("velocity", "|δv|"),
           "err_g": ("gravity", "|δg|"), "err_att": ("attitude", "angle"),
           "err_w": ("rate", "|δω|")}


def error_table(summary: Summary) -> str:
    """Plain-text table of final and peak errors per channel (each norm, then its axes)."""
    window = summary.window_start > 0
    rows = [("channel", "unit", "final", "peak", "t_peak [s]")
            + ((f"peak t>={summary.window_start:g}s", "t_peak [s]") if window else ())]
    for ch, unit in ERROR_NORMS.items():
        for name in (ch, *(f"{ch}_{a}" for a in "xyz")):
            s = summary.stats[name]
            label = f"{_LABELS[ch][0]} {_LABELS[ch][1]}" if name == ch else f"  {name[-1]}"
            rows.append((label, unit, f"{s.final:+.3e}" if name != ch else f"{s.final:.3e}",
                         f"{s.peak:.3e}", f"{s.t_peak:.2f}")
                        + ((f"{s.wpeak:.3e}", f"{s.t_wpeak:.2f}") if window else ()))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = []
    for j, r in enumerate(rows):
        lines.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w)
                               for i, (c, w) in enumerate(zip(r, widths))).rstrip())
        if j == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def plot_errors(results_path: str | Path, png_path: str | Path, title: str = "",
                bounds: dict[str, float] | None = None) -> Path:
    """PNG of the error norms (log scale) and their components against time.

    bounds : optional ``[expect]`` bounds {position: .., velocity: .., ...} drawn
    as dashed lines on their channels.
    """
    import matplotlib
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    res = read_results(results_path)
    t = res["t"]
    # Long runs: plot the envelope (max |error| per block of rows), not every row.
    block = max(1, -(-len(t) // _MAX_POINTS))

    def env(x):
        x = np.abs(x)
        if block == 1:
            return x
        n = len(x) // block * block
        head = x[:n].reshape(-1, block).max(axis=1)
        return np.concatenate([head, x[n:].max(keepdims=True)]) if n < len(x) else head

    tt = t[::block] if block > 1 else t
    fig, axs = plt.subplots(len(ERROR_NORMS), 1, figsize=(9, 11), sharex=True)
    tiny = np.finfo(float).tiny
    for ax, (ch, unit) in zip(axs, ERROR_NORMS.items()):
        for a, color in zip("xyz", ("tab:red", "tab:green", "tab:blue")):
            ax.semilogy(tt, np.maximum(env(res[f"{ch}_{a}"]), tiny), lw=0.6, color=color,
                        alpha=0.6, label=a)
        ax.semilogy(tt, np.maximum(env(res[ch]), tiny), lw=1.2, color="k",
                    label=_LABELS[ch][1])
        ax.set_ylabel(f"{_LABELS[ch][0]} [{unit}]")
        ax.grid(True, which="major", alpha=0.3)
        finite = res[ch][np.isfinite(res[ch]) & (res[ch] > 0)]
        bound = next((b for n, b in (bounds or {}).items() if EXPECT_CHANNEL[n] == ch), None)
        if finite.size:
            top = max(finite.max(), bound or 0.0)
            ax.set_ylim(max(finite.min() / 3, top * 1e-40), top * 3)
        if bound is not None:
            ax.axhline(bound, color="tab:red", ls="--", lw=1.0, label="[expect]")
        ax.legend(loc="lower right", fontsize=7, ncol=5)
    axs[-1].set_xlabel("t [s]")
    status = "" if res.complete else f"  [{res.status.upper()}]"
    fig.suptitle((title or res.meta.get("scenario", "")) + status
                 + f"\nnavigation − truth, {res.meta.get('mode', '')}, "
                   f"h = {res.meta.get('step', '?')} s", fontsize=10)
    fig.tight_layout()
    png_path = Path(png_path)
    tmp = png_path.with_name(png_path.name + ".partial")
    fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    os.replace(tmp, png_path)
    return png_path


def write_junit(path: str | Path, result, suite: str | None = None) -> Path:
    """JUnit XML: one test case per ``[expect]`` bound, plus one for the run itself.

    ``result`` is a :class:`ggins.cosim.RunResult`. An exceeded bound is a
    <failure>; a run that did not complete is an <error> on the run case.
    """
    sc = result.scenario
    name = suite or f"ggins.{sc.name}"
    cases = []
    run_case = ET.Element("testcase", classname=name, name="run completes",
                          time=f"{result.wall_time:.3f}")
    if not result.complete:
        err = ET.SubElement(run_case, "error", type=result.status,
                            message=f"run {result.status}: {result.summary.reason}")
        err.text = f"partial results: {result.results_path}"
    cases.append(run_case)
    violations = {v.name: v for v in result.violations()}
    after = result.summary.window_start
    window = f" over t >= {after:g} s" if after > 0 else ""
    for bound_name, bound in sc.expect.bounds().items():
        ch = EXPECT_CHANNEL[bound_name]
        s = result.summary.stats[ch]
        case = ET.Element("testcase", classname=name,
                          name=f"peak {bound_name} error <= {bound:g}", time="0")
        text = (f"{ch}: peak{window} {s.wpeak!r} at t = {s.t_wpeak!r} s, bound {bound!r} "
                f"(peak over every step {s.peak!r} at t = {s.t_peak!r} s)")
        if bound_name in violations:
            f = ET.SubElement(case, "failure", type="BoundExceeded",
                              message=str(violations[bound_name]))
            f.text = text
        else:
            ET.SubElement(case, "system-out").text = text
        cases.append(case)
    props = {"scenario": sc.source, "mode": result.mode, "step": repr(sc.step),
             "duration": repr(sc.duration), "results": str(result.results_path)}
    return _write_suite(path, name, cases, result.wall_time, props)


def write_junit_error(path: str | Path, scenario, message: str) -> Path:
    """JUnit XML for a run that failed before it could be evaluated: one <error>."""
    name = f"ggins.{scenario.name}"
    case = ET.Element("testcase", classname=name, name="run completes", time="0")
    ET.SubElement(case, "error", type="RunFailed", message=message).text = message
    return _write_suite(path, name, [case], 0.0)


def _write_suite(path: str | Path, name: str, cases: list, wall_time: float,
                 properties: dict[str, str] | None = None) -> Path:
    """One <testsuite> of ``cases`` in a <testsuites>, counts filled in, written to path."""
    failures = str(sum(1 for c in cases if c.find("failure") is not None))
    errors = str(sum(1 for c in cases if c.find("error") is not None))
    suites = ET.Element("testsuites", name="ggins", tests=str(len(cases)),
                        failures=failures, errors=errors)
    ts = ET.SubElement(suites, "testsuite", name=name, tests=str(len(cases)),
                       failures=failures, errors=errors, skipped="0",
                       time=f"{wall_time:.3f}",
                       timestamp=time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime()))
    if properties:
        props = ET.SubElement(ts, "properties")
        for k, v in properties.items():
            ET.SubElement(props, "property", name=k, value=v)
    ts.extend(cases)
    ET.indent(suites)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ET.ElementTree(suites).write(path, encoding="utf-8", xml_declaration=True)
    return path
