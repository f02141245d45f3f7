"""``ggins mapnav``: GNSS-free navigation on the gradiometer's own tensor, a Monte-Carlo
against the CRLB (ggins.analysis.mapnav).

    ggins mapnav SCENARIO [--runs N] [--duration S] [--maps DIR] [--map-error E]
                 [--map-correlated E [--map-length M]] [--white-map-r] [--one-map] [--runs-dir DIR]
                 [--json FILE|-] [--plot DIR] [--scheduler ADDRESS | --workers N]
                 [--sweep | --acquire M [--profile S] [--fix-only]] [--no-progress]

Exit statuses are those of ``ggins`` (``ggins.cli.command``): usage problems exit 2
with one line, before any run.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ggins.cli.common import (EXIT_OK, UsageError, add_cluster_options, count,
                              positive_number, subcommand, writable_file, writable_folder)
from ggins.master import timegrid
from ggins.master.scenario import load


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ggins mapnav", description=(
        "Map-matched navigation on the measured gravity gradient, without GNSS: N "
        "Monte-Carlo runs on dask.distributed of a scenario with [aiding.gradient_map], "
        "over a map made from the scenario's own [earth]; the horizontal DRMS against "
        "time, the CRLB (the filter's covariance along the true trajectory) and "
        "DRMS/CRLB, ANEES against its chi-square band, the false-fix rate. --sweep: "
        "sensor noise x map error -> DRMS, beside baro + star tracker and free-inertial."),
        epilog=f"Limits: --runs at least 2; at most {timegrid.MAX_STEPS:,} steps per run; "
               "--duration a whole number of the scenario's steps.")
    p.add_argument("scenario", metavar="SCENARIO", help="shipped scenario name or a .toml "
                   "file with [aiding.gradient_map] (mapnav_rough, mapnav_flat)")
    p.add_argument("--runs", type=count, default=50, metavar="N",
                   help="Monte-Carlo runs, at least 2 (default 50; with --sweep, per cell)")
    p.add_argument("--duration", type=positive_number, metavar="S",
                   help="override the duration [s], a whole number of steps")
    p.add_argument("--maps", metavar="DIR", default="mapnav_maps",
                   help="folder of the generated map files, made once and reused "
                        "(default ./mapnav_maps)")
    p.add_argument("--map-error", type=positive_number, metavar="E", default=0.1,
                   help="white map error [E] (default 0.1)")
    p.add_argument("--map-correlated", type=positive_number, metavar="E", default=None,
                   help="a correlated map error [E] over --map-length, with map-error "
                        "Gauss-Markov states in the filter (default none)")
    p.add_argument("--map-length", type=positive_number, metavar="M", default=5000.0,
                   help="its correlation length [m] (default 5000)")
    p.add_argument("--white-map-r", action="store_true",
                   help="the former map-error model, for comparison: the white node error in "
                        "R as if independent per update, no map-error states (default: "
                        "states of the error the filter sees, derived from the map's "
                        "interpolation, spacing, error and the speed)")
    p.add_argument("--one-map", action="store_true",
                   help="every run over the same draw of the map's error (default: run s "
                        "over its own draw, seed s, so ANEES averages over the map error too)")
    p.add_argument("--runs-dir", metavar="DIR", default=None,
                   help="folder where each finished run is kept at once; a rerun of the same "
                        "command loads them and runs only the missing ones (default "
                        "MAPS/runs)")
    add_cluster_options(p)
    p.add_argument("--plot", metavar="DIR", help="write the plot of error, 1-sigma and CRLB here")
    p.add_argument("--json", metavar="FILE", help="also write the statistics as JSON to FILE "
                   "('-': standard output, the table then going to standard error)")
    p.add_argument("--sweep", action="store_true", help="the sensor-noise x map-error table")
    p.add_argument("--acquire", type=positive_number, metavar="M", default=None,
                   help="every run starts M metres off horizontally: the batch profile match "
                        "over the first --profile seconds, then the EKF from the fix with its "
                        "own sigma; the statistics over the runs with a fix")
    p.add_argument("--profile", type=positive_number, metavar="S", default=60.0,
                   help="the acquisition's profile [s] (default 60)")
    p.add_argument("--fix-only", action="store_true",
                   help="with --acquire: the fixes alone, no EKF (over --profile seconds)")
    p.add_argument("--no-crlb", action="store_true", help="skip the CRLB pass")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv=None) -> int:
    """``ggins mapnav``."""
    return subcommand("ggins mapnav", _parser(), _main, argv)


def _main(args) -> int:
    from ggins.analysis import mapnav as mn

    if args.runs < 2:
        raise UsageError(f"--runs {args.runs}: a Monte-Carlo needs at least 2 runs")
    if args.workers < 1:
        raise UsageError("--workers 0: at least one worker")
    sc = load(args.scenario)
    if sc.aiding is None or sc.aiding.gradient_map is None:
        raise UsageError(f"scenario {sc.name} has no [aiding.gradient_map] section "
                         "(mapnav_rough has one)")
    try:
        mn.centre_of(sc)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.duration is not None:
        sc = sc.with_run(duration=args.duration)
    if sc.n_steps > timegrid.MAX_STEPS:
        raise UsageError(f"{sc.n_steps} steps per run, more than {timegrid.MAX_STEPS}: "
                         "a shorter --duration")
    if args.json and args.json != "-":
        writable_file(Path(args.json), "--json", "mapnav.json")
    if args.plot:
        writable_folder(Path(args.plot), "--plot")
    tell = print if args.json != "-" else (lambda *a: print(*a, file=sys.stderr))
    progress = not args.no_progress and sys.stderr.isatty()
    spec = mn.MapSpec(white_E=args.map_error, correlated_E=args.map_correlated or 0.0,
                      length=args.map_length)
    if args.fix_only and args.acquire is None:
        raise UsageError("--fix-only needs --acquire M")
    if args.acquire is not None and args.sweep:
        raise UsageError("--acquire and --sweep: one at a time")
    if args.acquire is not None and not args.fix_only and args.profile >= sc.duration:
        raise UsageError(f"--profile {args.profile:g} s: shorter than the run ({sc.duration:g} s)")
    if args.fix_only:
        rows = mn.acquire(sc, range(1, args.runs + 1), args.maps, spec, error=args.acquire,
                          seconds=args.profile)
        tell(mn.acquire_table(rows, sc.name, args.acquire, args.profile))
        doc = {"scenario": sc.name, "start_error_m": args.acquire,
               "profile_s": args.profile, "runs": rows}
    elif args.sweep:
        doc = mn.sweep(sc, args.runs, args.maps, duration=sc.duration, spec=spec,
                       scheduler=args.scheduler, n_workers=args.workers, progress=progress,
                       runs_dir=args.runs_dir)
        tell(mn.sweep_table(doc))
    else:
        res = mn.monte_carlo(sc, args.runs, spec, args.maps, duration=sc.duration,
                             scheduler=args.scheduler, n_workers=args.workers,
                             progress=progress, with_crlb=not args.no_crlb,
                             states=not args.white_map_r, own_maps=not args.one_map,
                             acquire=args.acquire, profile=args.profile,
                             runs_dir=args.runs_dir)
        tell(res.table())
        doc = res.to_json()
        if args.plot:
            title = (f"{sc.name}: {res.runs} runs of {timegrid.text(sc.duration)} s at h = "
                     f"{timegrid.text(sc.step)} s, no GNSS; map {spec.spacing:g} m, "
                     f"{spec.white_E:g} E")
            tell(f"plot: {mn.plot(res, Path(args.plot) / f'{sc.name}_mapnav.png', title)}")
    if args.json:
        text = json.dumps(doc, indent=1)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text + "\n", encoding="utf-8")
            tell(f"json: {Path(args.json).resolve()}")
    return EXIT_OK
