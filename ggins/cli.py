"""The ``ggins`` command.

    ggins run [SCENARIO] [--duration S] [--step S] [--record-interval S] [--out DIR]
              [--no-plot] [--junit FILE] [--fmu-dir DIR] [--in-process] [--no-progress]
    ggins build [--out DIR] [--no-systems]
    ggins validate [--fmu-dir DIR]
    ggins scenarios
    ggins errors ...
    ggins consistency SCENARIO [--runs N] [--duration S] [--plot DIR]

Exit status: 0 success; 1 an ``[expect]`` bound exceeded, a run that failed, or
FMUs that do not validate; 2 a usage or scenario error (message on stderr, no
traceback); 130 interrupted (Ctrl-C; partial results are kept, marked as such).
Set ``GGINS_DEBUG=1`` to get the traceback of an unexpected internal error.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import traceback
from pathlib import Path

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class UsageError(Exception):
    """A user error: reported as one line on stderr, exit status 2."""


def _err(msg: str) -> None:
    print(f"ggins: error: {msg}", file=sys.stderr)


def _note(msg: str) -> None:
    print(f"ggins: {msg}", file=sys.stderr)


def _fmu_dir(arg: str | None) -> Path:
    from ggins import fmubuild
    return Path(arg) if arg else fmubuild.DEFAULT_OUT


def _build_fmus(fmu_dir: Path, models=None) -> dict[str, Path]:
    """Build the FMUs (all, or ``models``); a folder that cannot be written is a user error."""
    from ggins import fmubuild
    try:
        return fmubuild.build_fmus(fmu_dir, models)
    except OSError as exc:
        raise UsageError(f"cannot build the FMUs into {fmu_dir}: {exc}") from None


def _ensure_fmus(fmu_dir: Path) -> None:
    """Build the FMUs that are missing or stale (and refresh the system files)."""
    from ggins import fmubuild
    try:
        fmubuild.ensure_fmus(fmu_dir, note=_note)
    except OSError as exc:
        raise UsageError(f"cannot build the FMUs into {fmu_dir}: {exc}") from None


# --------------------------------------------------------------------------- #
# Subcommands.
# --------------------------------------------------------------------------- #

def cmd_run(args) -> int:
    from ggins import cosim, report
    from ggins.scenario import ScenarioError, load

    try:
        sc = load(args.scenario)
        sc = sc.with_run(duration=args.duration, step=args.step,
                         record_interval=args.record_interval)
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None
    if sc.n_steps < 1:
        raise UsageError(f"the duration ({sc.duration:g} s) is shorter than one step "
                         f"({sc.step:g} s)")
    out = Path(args.out) if args.out else Path("runs") / sc.name
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create the output folder {out}: {exc}") from None
    # Products of an earlier run must not pass for this run's.
    for stale in ("errors.png", "summary.txt", "scenario.toml"):
        (out / stale).unlink(missing_ok=True)
    if args.junit:
        Path(args.junit).unlink(missing_ok=True)

    mode = "in-process" if args.in_process else "fmu"
    fmu_dir = None
    if mode == "fmu":
        fmu_dir = _fmu_dir(args.fmu_dir)
        _ensure_fmus(fmu_dir)
    _note(f"running {sc.name} ({mode}): {sc.duration:g} s at h = {sc.step:g} s, "
          f"{sc.n_steps} steps")
    try:
        res = cosim.run(sc, out, mode=mode, fmu_dir=fmu_dir,
                        progress=False if args.no_progress else None)
    except cosim.CosimError as exc:
        message = f"the run failed: {exc}"
        _err(message)
        if args.junit:
            report.write_junit_error(args.junit, sc, message)
        partial = out / "results.csv.partial"
        if partial.exists():
            _note(f"partial results (marked as such): {partial}")
        return EXIT_FAIL
    cosim.write_scenario_copy(sc, out)

    table = report.error_table(res.summary)
    header = (f"{sc.name}: {res.status}, {res.summary.steps} steps to t = "
              f"{res.summary.t_end:g} s, {res.wall_time:.1f} s wall ({mode})")
    print(header)
    print(table)
    (out / "summary.txt").write_text(header + "\n" + table + "\n", encoding="utf-8")

    bounds = sc.expect.bounds()
    if not args.no_plot:
        png = report.plot_errors(res.results_path, out / "errors.png", sc.name, bounds=bounds)
    if args.junit:
        report.write_junit(args.junit, res)

    if not res.complete:
        _note(f"interrupted: partial results in {res.results_path}")
        return EXIT_INTERRUPTED
    print(f"results: {res.results_path}")
    if not args.no_plot:
        print(f"plot:    {png}")
    if args.junit:
        print(f"junit:   {args.junit}")
    if bounds and not res.bounds_checked():
        _note(f"the [expect] bounds apply from t = {sc.expect.after:g} s, after the end of "
              f"this run: not checked")
        return EXIT_OK
    violations = res.violations()
    if violations:
        for v in violations:
            print(f"FAIL [expect] {v}", file=sys.stderr)
        return EXIT_FAIL
    if bounds:
        print(f"all {len(bounds)} [expect] bounds met")
    return EXIT_OK


def cmd_build(args) -> int:
    out = _fmu_dir(args.out)
    for p in _build_fmus(out).values():
        print(f"built {p}")
    if not args.no_systems:
        from ggins.systems import write_systems
        try:
            written = write_systems(out)
        except OSError as exc:
            raise UsageError(f"cannot write the system descriptions into {out}: {exc}") \
                from None
        for p in written.values():
            print(f"wrote {p}")
    return EXIT_OK


def cmd_validate(args) -> int:
    from fmpy.validation import validate_fmu

    from ggins import fmubuild
    fmu_dir = _fmu_dir(args.fmu_dir)
    _ensure_fmus(fmu_dir)
    bad = 0
    paths = [fmu_dir / f"{model}.fmu" for model in fmubuild.SLAVES]
    container = fmu_dir / "GGSystem.fmu"
    if container.exists():                      # written by ggins build
        paths.append(container)
    for path in paths:
        problems = validate_fmu(str(path))
        if problems:
            bad += 1
            print(f"{path}: {len(problems)} problem(s)")
            for p in problems:
                print(f"  - {p}")
        else:
            print(f"{path}: valid")
    return EXIT_FAIL if bad else EXIT_OK


def cmd_scenarios(args) -> int:
    from ggins.scenario import DEFAULT_SCENARIO, shipped
    items = shipped()
    width = max(len(n) for n in items)
    for name, desc in items.items():
        mark = " (default)" if name == DEFAULT_SCENARIO else ""
        print(f"{name.ljust(width)}  {desc}{mark}")
    return EXIT_OK


def cmd_errors(argv: list[str]) -> int:
    try:
        from ggins.errors import cli_main
    except ImportError as exc:
        raise UsageError(f"'ggins errors' is not available in this installation ({exc})") \
            from None
    return int(cli_main(argv) or 0)


# --------------------------------------------------------------------------- #
# Parser and entry point.
# --------------------------------------------------------------------------- #

def positive_number(text: str) -> float:
    """argparse ``type``: a finite number > 0, else an error saying what was expected.

    Shared by the ``ggins`` and ``ggins errors`` parsers.
    """
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    if not x > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return x


def build_parser() -> argparse.ArgumentParser:
    from ggins import __version__
    p = argparse.ArgumentParser(
        prog="ggins",
        description="Gyro-free inertial navigation on a gravity gradiometer: co-simulate "
                    "the GGTruth and GGNavigator FMUs on a scenario.")
    p.add_argument("--version", action="version", version=f"ggins {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    r = sub.add_parser("run", help="co-simulate a scenario (default: flight)",
                       description="Co-simulate a scenario through the FMUs (built if missing "
                                   "or stale), print final and peak errors, write the results "
                                   "file and a plot into DIR.")
    r.add_argument("scenario", nargs="?", default=None, metavar="SCENARIO",
                   help="shipped scenario name (see 'ggins scenarios') or a .toml file; "
                        "default: flight")
    r.add_argument("--duration", type=positive_number, metavar="S",
                   help="override the duration [s]")
    r.add_argument("--step", type=positive_number, metavar="S",
                   help="override the step h [s]")
    r.add_argument("--record-interval", type=positive_number, metavar="S",
                   help="override the interval between recorded rows [s]")
    r.add_argument("--out", metavar="DIR", help="output folder (default: runs/<scenario>)")
    r.add_argument("--no-plot", action="store_true", help="do not write errors.png")
    r.add_argument("--junit", metavar="FILE", help="write a JUnit XML report of the "
                   "[expect] bounds")
    r.add_argument("--fmu-dir", metavar="DIR", help="where the FMUs are built "
                   "(default: build/fmu)")
    r.add_argument("--in-process", action="store_true",
                   help="run the navigator and truth in this process, without the FMUs")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)

    b = sub.add_parser("build", help="build GGNavigator.fmu and GGTruth.fmu")
    b.add_argument("--out", metavar="DIR", help="output folder (default: build/fmu)")
    b.add_argument("--no-systems", action="store_true",
                   help="only the two FMUs (no OSP/SSP/container files)")
    b.set_defaults(func=cmd_build)

    v = sub.add_parser("validate", help="validate the built FMUs with fmpy")
    v.add_argument("--fmu-dir", metavar="DIR", help="folder of the FMUs (default: build/fmu)")
    v.set_defaults(func=cmd_validate)

    s = sub.add_parser("scenarios", help="list the shipped scenarios")
    s.set_defaults(func=cmd_scenarios)

    sub.add_parser("errors", help="error analysis: the seed's eqs. 15-16 against the "
                   "nonlinear navigator ('ggins errors --help')", add_help=False)
    sub.add_parser("consistency", help="NEES/NIS Monte-Carlo of the aided navigator "
                   "('ggins consistency --help')", add_help=False)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ggins`` console script; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        if argv and argv[0] == "errors":
            return cmd_errors(argv[1:])
        if argv and argv[0] == "consistency":          # the aided filter (ggins.consistency)
            from ggins.consistency import main as consistency_main
            return consistency_main(argv[1:])
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:          # argparse: usage errors exit 2, --help 0
            return int(exc.code or 0)
        if args.command is None:
            parser.print_help(sys.stderr)
            return EXIT_USAGE
        return args.func(args)
    except UsageError as exc:
        _err(str(exc))
        return EXIT_USAGE
    except KeyboardInterrupt:
        _note("interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_FAIL
    except Exception as exc:               # a bug, not a user error: one line unless asked
        if os.environ.get("GGINS_DEBUG"):
            traceback.print_exc()
        _err(f"internal error: {type(exc).__name__}: {exc} (set GGINS_DEBUG=1 for the "
             f"traceback)")
        return EXIT_FAIL


if __name__ == "__main__":
    sys.exit(main())
