"""The ``ggins`` command.

    ggins run [SCENARIO] [--duration S] [--step S] [--record-interval S] [--out DIR]
              [--no-plot] [--junit FILE] [--fmu-dir DIR] [--in-process] [--no-progress]
              [--navigator aided|native|native-fmi3|python] [--instrument NAME] [--force]
    ggins build [--out DIR] [--no-systems] [--platforms LIST] [--vehicle SCENARIO]
    ggins validate [--fmu-dir DIR]
    ggins scenarios
    ggins instrument [PRESET] [--allan DIR]
    ggins errors ...
    ggins consistency SCENARIO [--runs N] [--duration S] [--plot DIR] [--json FILE|-]
    ggins budget SCENARIO [--instrument NAME] [--at T,...] [--json FILE|-] [--plot DIR]
                 [--target CH=V@T]
    ggins compare RUN_DIR RUN_DIR [...] [--plot PNG | --no-plot]

Exit status (the same for every subcommand):

    0    success: the run completed and its ``[expect]`` bounds were met, or not
         applied (an overridden --duration or --step, said in one line), or absent
    1    a check failed: an ``[expect]`` bound exceeded, an FMU that does not
         validate, a Monte-Carlo spread out of its bounds
    2    bad input: usage, a scenario file, an option value (one line on stderr
         naming what and where, no traceback)
    3    a run that could not complete: an FMU or the navigator refused to go on
         (partial results are kept, marked as such), or an internal error
    130  interrupted (Ctrl-C; partial results are kept, marked as such)

Every usage problem is found before any run, build or replaced file: a scenario
(its keys, types, time grid and physical ranges, with line and column), the options,
an --out or --junit that cannot be written, an --fmu-dir neither there nor inside an
existing folder (a mistyped path is refused, not created and built into), and the
limits below. A disk that fills during a run, or a folder made read-only, is exit 2
too, with one line; a MemoryError says so in one line.

Limits (why: a mistyped duration must not start a run that never ends or fills the
disk; each can be lifted where it is a choice):

    step        at least ggins.master.timegrid.MIN_STEP (1e-4 s, 10 kHz)
    steps       at most timegrid.MAX_STEPS (10 million, 27.8 h at 100 Hz) unless --force
    results     must fit the free space of --out (rows × about 1.15 kB) unless --force
    scenario    a regular file of at most 1 MiB (ggins.master.scenario.MAX_FILE_BYTES)
    recording   a regular file of at most 1 GiB (ggins.master.external.MAX_BYTES)

A run into a folder that holds an earlier run's results says, in one line, that it
replaces them. No message quotes a file's contents.

A closed standard output (``ggins run | head -1``) is not an error: the rest of
the output is dropped, the run goes on, and the status is what it would have
been. Set ``GGINS_DEBUG=1`` to get the traceback of an unexpected internal error.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from pathlib import Path

from ggins.cli.common import (EXIT_FAIL, EXIT_INTERRUPTED, EXIT_OK, EXIT_RUN_FAILED, EXIT_USAGE,
                              UsageError, check_size, error, existing_parent, file_system_error,
                              note, positive_number, say, unknown_options, writable_file,
                              writable_folder)
from ggins.build import cc as cbuild
from ggins.fmi import artifacts
from ggins.master import timegrid

#: The limits of a run, enforced before it starts (exit 2, one line): the help's epilog.
LIMITS = (f"Limits: a step of at least {timegrid.MIN_STEP:g} s; at most "
          f"{timegrid.MAX_STEPS:,} steps and results that fit the free disk space, unless "
          "--force; a scenario file of at most 1 MiB and a recording of at most 1 GiB, "
          "each a regular file; --out and --junit writable, checked before the run; an "
          "--fmu-dir that exists or whose parent does.")


def _platforms(spec: str) -> list[str]:
    """A --platforms value: its platform names (ggins.build.cc.parse_platforms)."""
    try:
        return cbuild.parse_platforms(spec)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _fmu_dir(arg: str | None) -> Path:
    return Path(arg) if arg else artifacts.DEFAULT_OUT


def _build_fmus(fmu_dir: Path, models=None, platforms=None) -> dict[str, Path]:
    """Build the FMUs (all, or ``models``; the native ones for ``platforms``); a folder
    that cannot be written is a user error."""
    from ggins.build import fmus as fmubuild
    try:
        return fmubuild.build_fmus(fmu_dir, models, note=note, platforms=platforms)
    except OSError as exc:
        raise UsageError(f"cannot build the FMUs into {fmu_dir}: {exc}") from None


def _ensure_fmus(fmu_dir: Path) -> str | None:
    """Build the FMUs that are missing or stale (and refresh the system files); the
    note names the folder absolutely, wherever the command was run from. Returns why
    the native navigator is not there although it was to be (ensure_fmus), or None."""
    from ggins.build import fmus as fmubuild
    try:
        return fmubuild.ensure_fmus(fmu_dir.resolve(), note=note)
    except OSError as exc:
        raise UsageError(f"cannot build the FMUs into {fmu_dir.resolve()}: {exc}") from None


def _navigator(sc, choice: str | None, fmu_dir: Path | None,
               native_problem: str | None = None) -> tuple[str, str]:
    """(the navigator a run of scenario ``sc`` uses, its name in what the run prints):
    the choice; or, by default, the aided one (GGAidedNavigator) for a scenario with
    [aiding] on a built-in trajectory, else native when it is built (python in process).
    ``fmu_dir`` None: in process. ``native_problem``: why the native navigator could not
    be built from the current sources (said above by the build; its FMUs are then gone):
    a native choice stops, the default falls back to Python and says so."""
    from ggins.master.plan import NATIVE_AIDED, native_aided_problem
    aidable = sc.aiding is not None and sc.motion_kind == "builtin"
    if choice is None:
        choice = "aided" if aidable else None
    if choice == "aided" and not aidable:
        raise UsageError(f"--navigator aided: {sc.name} has no [aiding] section" if
                         sc.aiding is None else f"--navigator aided: {sc.name} has no "
                         "built-in trajectory (GGTruth makes the aiding measurements)")
    native_aided = aidable and choice in NATIVE_AIDED and fmu_dir is not None
    if sc.aiding is not None and choice != "aided" and not native_aided:
        note(f"{sc.name}: the free-inertial navigator does not use the scenario's [aiding]")
    if choice == "aided":
        lacking = [what for what, on in (
            ("the calibration states ([aiding.filter] calibration)", sc.aiding.filter.calibration),
            ("the gradient map ([aiding.gradient_map])", sc.aiding.gradient_map is not None)) if on]
        if lacking:
            note(f"{sc.name}: GGAidedNavigator has no parameters for {' or '.join(lacking)}; "
                 "this run goes without them (ggins consistency and ggins mapnav run them)")
    if fmu_dir is None:
        return choice, ("in-process aided navigator (ggins.nav.aided)" if choice == "aided"
                        else "in-process free-inertial navigator")
    if choice == "aided":
        return choice, "aided navigator GGAidedNavigator.fmu"
    if native_aided and native_aided_problem(sc) is not None:
        raise UsageError(f"--navigator {choice}: {native_aided_problem(sc)}")
    path = artifacts.navigator_fmu(fmu_dir, choice, aided=native_aided)
    if not path.is_file():
        why = "it cannot be built from the current sources, see above" if native_problem \
            else "it needs a C compiler: cc"
        raise UsageError(f"no native navigator in {fmu_dir} ({why}); use --navigator python")
    if choice is None and native_problem:
        note("running the Python navigator: the native one cannot be built from the "
             "current sources (see above)")
    kind = "python" if path == fmu_dir / "GGNavigator.fmu" else \
        "native FMI 3.0" if choice == "native-fmi3" else "native"
    kind += " aided" if native_aided else ""
    return choice or ("python" if kind == "python" else "native"), \
        f"{kind} navigator {path.relative_to(fmu_dir).as_posix()}"


# --------------------------------------------------------------------------- #
# Subcommands.
# --------------------------------------------------------------------------- #

def cmd_run(args) -> int:
    from ggins.master import cosim, provenance, timegrid
    from ggins.report import junit, plots, table
    from ggins.master.results import ROW_BYTES, sidecar_path
    from ggins.master.scenario import ScenarioError, load
    from ggins.master.vehicle import VehicleFMU
    from ggins.master.vehicle import resolve as vehicle_fmu

    try:
        sc = load(args.scenario)
        if args.instrument:
            sc = sc.with_instrument(args.instrument)
        sc = sc.with_run(duration=args.duration, step=args.step,
                         record_interval=args.record_interval)
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None
    out = (Path(args.out) if args.out else Path("runs") / sc.name).resolve()
    # Every setting is checked before anything is built, run or replaced.
    earlier = [n for n in ("results.csv", "results.csv.partial", "results.json")
               if (out / n).exists()]
    writable_folder(out, "--out")
    if args.junit:
        writable_file(Path(args.junit), "--junit", "junit.xml")
    if args.fmu_dir:
        existing_parent(Path(args.fmu_dir), "--fmu-dir")
    rows = sc.n_steps // sc.record_every + 1 + (sc.n_steps % sc.record_every > 0)
    check_size(sc.n_steps, rows * ROW_BYTES, out, args.force)
    if earlier:
        note(f"{out} holds the results of an earlier run: this run replaces them")
    # Products of an earlier run must not pass for this run's.
    for stale in ("errors.png", "summary.txt", "scenario.toml"):
        (out / stale).unlink(missing_ok=True)
    if args.junit:
        Path(args.junit).unlink(missing_ok=True)

    mode = "in-process" if args.in_process else "fmu"
    fmu_dir = None
    vehicle = sc.trajectory if isinstance(sc.trajectory, VehicleFMU) else None
    if vehicle is not None and mode != "fmu":
        raise UsageError(f"{sc.name}: the motion is a vehicle FMU ({vehicle.fmu}), which "
                         "runs only through the FMUs: drop --in-process")
    if mode == "fmu":
        fmu_dir = _fmu_dir(args.fmu_dir).resolve()
        native_problem = _ensure_fmus(fmu_dir)   # the example vehicle too, before it is looked for
        if vehicle is not None:
            try:
                label = f"vehicle {vehicle_fmu(vehicle, sc.source, fmu_dir).name} -> GGSensor, "
            except FileNotFoundError as exc:
                raise UsageError(str(exc)) from None
        else:
            label = ""
        navigator, used = _navigator(sc, args.navigator, fmu_dir, native_problem)
        label = f"fmu, {label}{used}"
    else:
        navigator, label = _navigator(sc, args.navigator, None)
    note(f"running {sc.name} ({label}): {timegrid.text(sc.duration)} s at h = "
          f"{timegrid.text(sc.step)} s, {sc.n_steps} steps; a row every "
          f"{timegrid.text(sc.record_interval)} s ({rows} rows, about "
          f"{rows * ROW_BYTES / 1e6:.2g} MB) into {out}")
    try:
        res = cosim.run(sc, out, mode=mode, fmu_dir=fmu_dir, navigator=navigator,
                        progress=False if args.no_progress else None)
    except cosim.CosimError as exc:
        message = f"the run failed: {exc}"
        error(message)
        if args.junit:
            junit.write_junit_error(args.junit, sc, message)
        partial = out / "results.csv.partial"
        if partial.exists():
            note(f"partial results (marked as such): {partial}")
        return EXIT_RUN_FAILED
    provenance.write_scenario_copy(sc, out)

    verdict = res.verdict()
    bounds = sc.expect.bounds()
    header = (f"{sc.name}: {res.status}, {res.summary.steps} steps to t = "
              f"{timegrid.text(res.summary.t_end)} s at h = {timegrid.text(sc.step)} s, "
              f"{res.wall_time:.1f} s wall ({label})")
    text = "\n".join([header, table.table_notes(res.summary), "",
                      table.error_table(res.summary, bounds, verdict)])
    say(text)
    (out / "summary.txt").write_text(text + "\n", encoding="utf-8")
    if not args.no_plot:
        png = plots.plot_errors(res.results_path, out / "errors.png", sc, verdict)
    if args.junit:
        junit.write_junit(args.junit, res)

    if not res.complete:
        note(f"interrupted: partial results in {res.results_path}")
        return EXIT_INTERRUPTED
    say(f"results: {res.results_path} (and {sidecar_path(res.results_path).name})")
    if not args.no_plot:
        say(f"plot:    {png}")
    if args.junit:
        say(f"junit:   {Path(args.junit).resolve()}")
    if verdict.failed:
        for v in verdict.violations:
            print(f"FAIL [expect] {v}", file=sys.stderr)
        return EXIT_FAIL
    if verdict.state != "none":
        say(f"[expect] {verdict.state}: {verdict.reason}" if verdict.state != "met"
            else f"[expect] {verdict.reason}")
    return EXIT_OK


def cmd_build(args) -> int:
    out = _fmu_dir(args.out)
    vehicle = _vehicle_scenario(args.vehicle) if args.vehicle else None   # before building
    for p in _build_fmus(out, platforms=args.platforms).values():
        say(f"built {p.resolve()}")
    if not args.no_systems:
        from ggins.build.systems import write_systems
        try:
            written = write_systems(out)
        except OSError as exc:
            raise UsageError(f"cannot write the system descriptions into {out}: {exc}") \
                from None
        for p in written.values():
            say(f"wrote {p.resolve()}")
    if vehicle is not None:
        for p in _vehicle_systems(vehicle, out).values():
            say(f"wrote {p.resolve()}")
    return EXIT_OK


def _vehicle_scenario(name: str):
    """The scenario of ``--vehicle NAME``; a usage error unless its motion is a vehicle FMU."""
    from ggins.master.scenario import ScenarioError, load
    try:
        sc = load(name)
    except ScenarioError as exc:
        raise UsageError(f"--vehicle {name}: {exc}") from None
    if sc.motion_kind != "vehicle":
        raise UsageError(f"--vehicle {name}: its motion is not a vehicle FMU "
                         f"([trajectory] kind = \"VehicleFMU\")")
    return sc


def _vehicle_systems(sc, out: Path) -> dict[str, Path]:
    """The system files of a vehicle scenario (ggins.build.systems.write_vehicle_systems): its
    vehicle FMU and parameters, GGSensor configured from its [earth] and [gradiometer],
    its step and duration; the navigator starts from the vehicle's state at t = 0."""
    import os

    from ggins.physics import sensor
    from ggins.master import vehicle
    from ggins.build.systems import write_vehicle_systems
    try:
        fmu = vehicle.resolve(sc.trajectory, sc.source, out)
    except FileNotFoundError as exc:
        raise UsageError(str(exc)) from None
    reals, earth, seed = sensor.parameters_of(sc.field, sc.gradiometer, sc.step)
    try:
        return write_vehicle_systems(out, os.path.relpath(fmu, out),
                                     vehicle_parameters=sc.trajectory.parameters,
                                     sensor_parameters=dict(reals, earth=earth, seed=seed),
                                     step=sc.step, stop_time=sc.duration)
    except (OSError, ValueError) as exc:
        raise UsageError(f"cannot write the vehicle system files into {out}: {exc}") \
            from None


def cmd_validate(args) -> int:
    """Check the FMUs in the folder as they are: never build, never repair. Every Python
    FMU must be there, readable, of these sources and valid by fmpy; the native
    navigators, the vehicle and GGSystem.fmu are checked when they are there (the
    native ones are built only where there is a C compiler)."""
    from fmpy.validation import validate_fmu

    from ggins.build import fmus as fmubuild
    from ggins.build import native as nativebuild

    fmu_dir = _fmu_dir(args.fmu_dir)
    if not fmu_dir.is_dir():
        raise UsageError(f"--fmu-dir {fmu_dir}: no such folder (build the FMUs there first: "
                         f"ggins build --out {fmu_dir})")
    current = artifacts.source_build_id()
    checks = {fmu_dir / f"{m}.fmu": fmubuild.stale_reason(fmu_dir, m, current)
              for m in artifacts.SLAVES}
    stale_native = nativebuild.stale_natives(fmu_dir, fmubuild.navigator_defaults())
    for m in nativebuild.NATIVE_MODELS.values():
        for fmi in m.c_files:
            if (fmu_dir / m.fmu(fmi)).exists():
                checks[fmu_dir / m.fmu(fmi)] = (
                    "stale: not built from these sources (its instantiation token differs)"
                    if (m.identifier, fmi) in stale_native else None)
    for extra in (fmubuild.VEHICLE_FMU, "GGSystem.fmu"):
        if (fmu_dir / extra).exists():
            checks[fmu_dir / extra] = None
    bad = 0
    for path, reason in checks.items():
        problems = []
        if reason is None:
            try:
                problems = validate_fmu(str(path))
            except Exception as exc:       # fmpy on a file that is no FMU at all
                problems = [f"{type(exc).__name__}: {exc}"]
            reason = f"{len(problems)} problem(s)" if problems else None
        if reason is None:
            say(f"{path}: valid")
        else:
            bad += 1
            say(f"{path}: {reason}", *(f"  - {p}" for p in problems))
    if bad:
        error(f"{bad} FMU(s) in {fmu_dir.resolve()} did not validate; rebuild them: "
              f"ggins build --out {fmu_dir}")
    return EXIT_FAIL if bad else EXIT_OK


def cmd_scenarios(args) -> int:
    from ggins.master.scenario import DEFAULT_SCENARIO, shipped
    items = shipped()
    width = max(len(n) for n in items)
    for name, desc in items.items():
        mark = " (default)" if name == DEFAULT_SCENARIO else ""
        say(f"{name.ljust(width)}  {desc}{mark}")
    return EXIT_OK


def cmd_errors(argv: list[str]) -> int:
    try:
        from ggins.cli.errors import cli_main
    except ImportError as exc:
        raise UsageError(f"'ggins errors' is not available in this installation ({exc})") \
            from None
    return int(cli_main(argv) or 0)


# --------------------------------------------------------------------------- #
# Parser and entry point.
# --------------------------------------------------------------------------- #

def build_parser() -> argparse.ArgumentParser:
    from ggins import __version__
    from ggins.master import timegrid
    p = argparse.ArgumentParser(
        prog="ggins",
        description="Gyro-free inertial navigation on a gravity gradiometer: co-simulate "
                    "the GGTruth and GGNavigator FMUs on a scenario.")
    p.add_argument("--version", action="version", version=f"ggins {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    r = sub.add_parser("run", help="co-simulate a scenario (default: flight)",
                       description="Co-simulate a scenario through the FMUs (built if missing "
                                   "or stale), print the final, peak and start-up errors, and "
                                   "write results.csv, results.json and errors.png into DIR "
                                   "(replacing an earlier run's, which it says). "
                                   "Exit status: 0 ok, 1 an [expect] bound exceeded, 2 bad "
                                   "input, 3 the run failed, 130 interrupted.",
                       epilog=LIMITS)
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
    r.add_argument("--no-progress", action="store_true", help="no progress bar (it shows "
                   "on a terminal, counting simulated seconds, once a run takes more than "
                   "a few seconds)")
    r.add_argument("--force", action="store_true", help="run even above the cap of "
                   f"{timegrid.MAX_STEPS:,} steps, or when the results would not fit the "
                   "free disk space")
    r.add_argument("--navigator", choices=artifacts.NAVIGATORS, default=None,
                   help="which navigator: aided (GGAidedNavigator, pythonfmu, fed GGTruth's "
                        "aiding; the default for a scenario with [aiding]), or the "
                        "free-inertial GGNavigator: native (C, FMI 2.0; the default when "
                        "built), native-fmi3 (C, FMI 3.0) or python (pythonfmu); on a "
                        "scenario with [aiding], native and native-fmi3 are the native "
                        "GGAidedNavigator (C)")
    r.add_argument("--instrument", metavar="NAME", help="instrument preset (see 'ggins "
                   "instrument'), in place of the scenario's")
    r.set_defaults(func=cmd_run)

    b = sub.add_parser("build", help="build the FMUs (GGNavigator, native too when cc is "
                       "there, GGTruth, GGSensor) and the OSP, SSP and container-FMU "
                       "(GGSystem.fmu) files of the system",
                       description="Build the FMUs into DIR: GGTruth, GGSensor, GGNavigator "
                                   "and GGAidedNavigator (pythonfmu), the native GGNavigator "
                                   "(FMI 2.0 and 3.0) when a C compiler (cc) is there, and "
                                   "the files that describe the system to other masters: "
                                   "OSP (libcosim), SSP and a container FMU (GGSystem.fmu). "
                                   "ggins run builds what is missing or stale by itself.")
    b.add_argument("--out", metavar="DIR", help="output folder (default: build/fmu)")
    b.add_argument("--no-systems", action="store_true",
                   help="only the FMUs (no OSP, SSP or container files)")
    b.add_argument("--vehicle", metavar="SCENARIO",
                   help="also the system files of a vehicle scenario (e.g. vehicle: "
                        "GGVehicleSystem.xml/.ssp, GGVehicleSensor.fmu, "
                        "GGVehicleSystemOrdered.xml; docs/systems.md)")
    b.add_argument("--platforms", metavar="LIST", type=_platforms, default=None,
                   help="the native FMUs' binaries: comma-separated among "
                        f"{', '.join(cbuild.PLATFORMS)}, host (the default) or all")
    b.set_defaults(func=cmd_build)

    v = sub.add_parser("validate", help="validate the built FMUs with fmpy",
                       description="Check every FMU in DIR with fmpy's validator (the model "
                                   "description and the files it names) and print each "
                                   "one's problems. Exit status 0 when all are valid, 1 "
                                   "otherwise.")
    v.add_argument("--fmu-dir", metavar="DIR", help="folder of the FMUs (default: build/fmu)")
    v.set_defaults(func=cmd_validate)

    s = sub.add_parser("scenarios", help="list the shipped scenarios",
                       description="List the scenarios shipped with ggins, each with its "
                                   "one-line description; 'ggins run NAME' runs one, and a "
                                   "copy of its file (in the results folder, scenario.toml) "
                                   "is the start of a scenario of your own.")
    s.set_defaults(func=cmd_scenarios)

    from ggins.cli import instrument
    instrument.add_parser(sub)

    sub.add_parser("errors", help="error analysis: the paper's eqs. 15-16 against the "
                   "nonlinear navigator, on body-parallel axes ('ggins errors --help')",
                   add_help=False)
    sub.add_parser("budget", help="error budget: each accelerometer error's share of the "
                   "navigation errors, and the specs a target needs ('ggins budget --help')",
                   add_help=False)
    sub.add_parser("consistency", help="NEES/NIS Monte-Carlo of the aided navigator "
                   "('ggins consistency --help')", add_help=False)
    sub.add_parser("mapnav", help="GNSS-free map matching on the measured gradient: "
                   "Monte-Carlo against the CRLB ('ggins mapnav --help')", add_help=False)
    from ggins.cli.compare import add_parser as add_compare
    add_compare(sub)
    p.commands = sub.choices               # for the usage of a subcommand's mistakes
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ggins`` console script; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        if argv and argv[0] == "errors":
            return cmd_errors(argv[1:])
        if argv and argv[0] == "budget":               # the error budget (ggins.cli.budget)
            from ggins.cli.budget import main as budget_main
            return budget_main(argv[1:])
        if argv and argv[0] == "consistency":          # the aided filter (ggins.cli.consistency)
            from ggins.cli.consistency import main as consistency_main
            return consistency_main(argv[1:])
        if argv and argv[0] == "mapnav":               # map matching (ggins.cli.mapnav)
            from ggins.cli.mapnav import main as mapnav_main
            return mapnav_main(argv[1:])
        parser = build_parser()
        try:
            args, extra = parser.parse_known_args(argv)
            if extra:                      # the subcommand's usage, with a suggestion
                sub = parser.commands.get(args.command, parser)
                unknown_options(sub, extra)
        except SystemExit as exc:          # argparse: usage errors exit 2, --help 0
            return int(exc.code or 0)
        if args.command is None:
            parser.print_help(sys.stderr)
            return EXIT_USAGE
        return args.func(args)
    except UsageError as exc:
        error(str(exc))
        return EXIT_USAGE
    except KeyboardInterrupt:
        note("interrupted")
        return EXIT_INTERRUPTED
    except OSError as exc:                 # a full disk, a read-only folder: the user's to fix
        message = file_system_error(exc)
        if message is None:
            return _internal_error(exc)
        error(message)
        return EXIT_USAGE
    except MemoryError:
        error("not enough memory for this run: a shorter --duration or a longer "
              "--record-interval")
        return EXIT_USAGE
    except Exception as exc:               # a bug, not a user error: one line unless asked
        return _internal_error(exc)


def _internal_error(exc: BaseException) -> int:
    if os.environ.get("GGINS_DEBUG"):
        traceback.print_exc()
    error(f"internal error: {type(exc).__name__}: {exc} (set GGINS_DEBUG=1 for the "
          f"traceback)")
    return EXIT_RUN_FAILED


if __name__ == "__main__":
    sys.exit(main())
