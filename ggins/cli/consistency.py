"""``ggins consistency``: the aided navigator's filter against its own covariance
(ggins.analysis.consistency).

    ggins consistency SCENARIO [--runs N] [--duration S] [--plot DIR] [--json FILE|-]
                      [--scheduler ADDRESS | --workers N] [--no-progress]
                      [--instrument NAME] [--at T1,T2]
                      [--navigator python|native|native-fmi3] [--fmu-dir DIR]

Exit statuses are those of ``ggins`` (``ggins.cli.command``): usage problems exit 2
with one line, before any run.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ggins.analysis.consistency import (errors_at, errors_at_table, monte_carlo, plot_run, run,
                                       run_to_json, summary, with_instrument)
from ggins.cli.common import (EXIT_OK, UsageError, add_cluster_options, count,
                              positive_number, subcommand, writable_file, writable_folder)
from ggins.master import timegrid
from ggins.master.scenario import load


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ggins consistency", description=(
        "Consistency of the aided navigator's filter on a scenario with an [aiding] "
        "section: N Monte-Carlo runs on dask.distributed (average NEES against its "
        "chi-square band, RMS error against the RMS reported sigma per channel), or, "
        "with --runs 0, the scenario as written once, with plots."),
        epilog=f"Limits: --runs 0 or at least 2; at most {timegrid.MAX_STEPS:,} steps "
               "per run; --duration a whole number of the scenario's steps.")
    p.add_argument("scenario", metavar="SCENARIO", help="shipped scenario name (see 'ggins "
                   "scenarios') or a .toml file, with an [aiding] section (e.g. aided_flight)")
    p.add_argument("--runs", type=count, default=20, metavar="N", help="Monte-Carlo runs, at "
                   "least 2 (default 20); 0: one run of the scenario as written")
    p.add_argument("--duration", type=positive_number, metavar="S",
                   help="override the duration [s], a whole number of steps")
    add_cluster_options(p)
    p.add_argument("--plot", metavar="DIR", help="with --runs 0: write the plots here")
    p.add_argument("--json", metavar="FILE", help="also write the statistics as JSON to FILE "
                   "('-': standard output, the table then going to standard error)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (it counts "
                   "the simulated seconds of all runs, on standard error)")
    p.add_argument("--instrument", metavar="NAME", help="the truth's instrument: preset NAME "
                   "alone (the scenario's own [gradiometer.errors] and [gradiometer.spec] "
                   "dropped), the filter's instrument model from it (docs/aiding.md)")
    p.add_argument("--at", metavar="T1,T2", help="with --runs 0: the errors and the "
                   "filter's 1-sigma at these times [s]")
    p.add_argument("--navigator", choices=("python", "native", "native-fmi3"),
                   default="python", help="the aided navigator: python (ggins.nav.aided, "
                   "in process; the default) or the native GGAidedNavigator FMU, FMI 2.0 "
                   "(native) or 3.0 (native-fmi3), built into --fmu-dir when missing")
    p.add_argument("--fmu-dir", metavar="DIR", help="with a native --navigator: the FMU "
                   "folder (default build/fmu)")
    return p


def main(argv=None) -> int:
    """``ggins consistency``."""
    return subcommand("ggins consistency", _parser(), _main, argv)


def _times(text, duration):
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise UsageError(f"--at: expected seconds separated by commas, got {text!r}") from None
    if not values or not all(0 < v <= duration for v in values):
        raise UsageError(f"--at {text}: times in (0, {duration:g}] s, the run's duration")
    return values


def _main(args) -> int:
    if args.runs == 1:
        raise UsageError("--runs 1: a Monte-Carlo needs at least 2 runs (--runs 0: the "
                         "scenario once, as written)")
    if args.workers < 1:
        raise UsageError("--workers 0: at least one worker")
    sc = load(args.scenario)
    if sc.aiding is None:
        raise UsageError(f"scenario {sc.name} has no [aiding] section "
                         "(aided_flight has one)")
    if args.duration is not None:
        sc = sc.with_run(duration=args.duration)          # the strict time grid of ggins run
    if args.instrument:
        from ggins.cli.instrument import preset_errors
        sc = with_instrument(sc, preset_errors(args.instrument))
    at = _times(args.at, sc.duration) if args.at else None
    if at and args.runs != 0:
        raise UsageError("--at: with --runs 0 (one run of the scenario)")
    if sc.n_steps > timegrid.MAX_STEPS:
        raise UsageError(f"{sc.n_steps} steps per run, more than {timegrid.MAX_STEPS}: "
                         "a shorter --duration")
    fmu_dir = None
    if args.navigator != "python":
        fmu_dir = _native_fmus(sc, args)
    if args.json and args.json != "-":
        writable_file(Path(args.json), "--json", "consistency.json")
    if args.plot:
        writable_folder(Path(args.plot), "--plot")
    tell = print if args.json != "-" else (lambda *a: print(*a, file=sys.stderr))
    progress = not args.no_progress and sys.stderr.isatty()
    if args.runs == 0:
        bar = None
        if progress:
            from tqdm import tqdm

            from ggins.master.cosim import PROGRESS_DELAY, PROGRESS_FORMAT
            bar = tqdm(total=sc.duration, desc=sc.name, bar_format=PROGRESS_FORMAT,
                       delay=PROGRESS_DELAY, file=sys.stderr)
        try:
            r = run(sc, free=True, progress=bar.update if bar else None, keep_going=True,
                    navigator=args.navigator, fmu_dir=fmu_dir)
        finally:
            if bar is not None:
                bar.close()
        outages = sc.aiding.gnss.outages if sc.aiding.gnss else ()
        tell(summary(r, outages))
        doc = run_to_json(r, sc.name, outages)
        if at:
            tell(errors_at_table(r, at))
            doc["at"] = {f"{t:g}": {c: {"error": e, "sigma": s} for c, (e, s) in row.items()}
                         for t, row in errors_at(r, at).items()}
        if args.instrument:
            doc["instrument"] = args.instrument
        if args.plot:
            title = (f"{sc.name}: one run of {timegrid.text(sc.duration)} s at h = "
                     f"{timegrid.text(sc.step)} s, as written (reading noise seed "
                     f"{sc.gradiometer.errors.seed}, aiding seed {sc.aiding.seed})")
            for path in plot_run(r, Path(args.plot) / f"{sc.name}.png", title, outages):
                tell(f"plot: {path}")
    else:
        res = monte_carlo(sc, runs=args.runs, duration=sc.duration, scheduler=args.scheduler,
                          n_workers=args.workers, progress=progress,
                          navigator=args.navigator, fmu_dir=fmu_dir)
        tell(res.table())
        doc = res.to_json()
    if args.json:
        text = json.dumps(doc, indent=1)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text + "\n", encoding="utf-8")
            tell(f"json: {Path(args.json).resolve()}")
    return EXIT_OK


def _native_fmus(sc, args) -> Path:
    """The FMU folder of a native --navigator, its FMUs built when missing or stale; a
    UsageError when the scenario needs what the C does not mirror, or no FMU can be built."""
    from ggins.analysis.native_aided import fmu_path
    from ggins.build import fmus as fmubuild
    from ggins.fmi.artifacts import DEFAULT_OUT
    from ggins.master.plan import native_aided_problem
    problem = native_aided_problem(sc)
    if problem is not None:
        raise UsageError(f"--navigator {args.navigator}: {problem}")
    fmu_dir = Path(args.fmu_dir or DEFAULT_OUT).resolve()
    writable_folder(fmu_dir, "--fmu-dir")
    fmubuild.ensure_fmus(fmu_dir, note=lambda m: print(f"ggins consistency: {m}",
                                                         file=sys.stderr))
    if not fmu_path(fmu_dir, args.navigator).is_file():
        raise UsageError(f"--navigator {args.navigator}: no native GGAidedNavigator in "
                         f"{fmu_dir} (it needs a C compiler: cc)")
    return fmu_dir
