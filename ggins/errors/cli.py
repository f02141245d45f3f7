"""``ggins errors``: the seed's error analysis (eqs. 15-16) against the co-simulation.

    ggins errors [--json [FILE]] [--out DIR] [--duration S] [--step S]
                 [--backend fmu|in-process|direct] [--fmu-dir DIR] [--sources dax,dwy,...]
                 [--monte-carlo N [--noise-psd Q] [--scheduler ADDRESS | --workers N]]
                 [--resolution] [--no-plot]

Prints the table; writes one PNG per source into DIR (default runs/errors) and,
with --json, the JSON document (to FILE, to DIR/errors.json when no FILE is given,
or to standard output with ``--json -``).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..cli import positive_number
from .analysis import BACKENDS, SimSettings, analyse, plot, table, to_json
from .eq16 import CHANNELS, EquatorialCase
from .resolution import report as resolution_report
from .sources import SOURCES, source


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        raise _UsageError(message)


class _UsageError(Exception):
    pass


def _parser():
    case = EquatorialCase()
    p = _Parser(prog="ggins errors", description=(
        "The seed's error analysis: for each instrument error of eq. 16, the nonlinear "
        "co-simulation of the equatorial case (error run minus error-free run, body-parallel "
        "axes), eq. 16's printed closed form and the complete linearisation."))
    p.add_argument("--json", nargs="?", const="", default=None, metavar="FILE",
                   help="write the JSON results (FILE; DIR/errors.json if omitted; - for stdout)")
    p.add_argument("--out", default="runs/errors", metavar="DIR",
                   help="folder for the plots and the JSON (default: runs/errors)")
    p.add_argument("--duration", type=positive_number, default=None, metavar="S",
                   help=f"seconds (default one Schuler period, {case.schuler_period:.1f} s)")
    p.add_argument("--step", type=positive_number, default=1.0, metavar="S",
                   help="co-simulation step [s] (default 1; the error dynamics are slow)")
    p.add_argument("--backend", choices=BACKENDS, default="fmu",
                   help="fmu: the two FMUs through fmpy (default); in-process: the same "
                        "master without FMI; direct: bare in-process loop (fastest)")
    p.add_argument("--fmu-dir", default=None, metavar="DIR",
                   help="folder of the built FMUs (built there when missing or stale)")
    p.add_argument("--sources", default=None, metavar="LIST",
                   help="comma-separated subset of " + ",".join(s.name for s in SOURCES))
    p.add_argument("--no-plot", action="store_true", help="do not write the PNG plots")
    p.add_argument("--resolution", action="store_true",
                   help="print the seed's resolution claims as a calculation and exit")
    p.add_argument("--monte-carlo", type=int, default=0, metavar="N",
                   help="run an N-run noise Monte-Carlo instead (dask.distributed)")
    p.add_argument("--noise-psd", type=positive_number, default=None, metavar="Q",
                   help="Monte-Carlo reading noise, root PSD [m/s²/√Hz] (default 1e-12)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="existing dask scheduler (default: a LocalCluster with --workers)")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    return p


def _write_json(doc, spec, out_dir: Path):
    text = json.dumps(doc, indent=1)
    if spec == "-":
        print(text)
        return None
    path = Path(spec) if spec else out_dir / "errors.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".partial")
    tmp.write_text(text + "\n", encoding="utf-8")
    tmp.replace(path)          # never leave a half-written file under the final name
    return path


def _monte_carlo(args, case, out_dir):
    from ..montecarlo import SEED_NOISE_PSD, run_monte_carlo

    if args.monte_carlo < 2:
        raise ValueError(f"--monte-carlo needs at least 2 runs, got {args.monte_carlo}")
    res = run_monte_carlo(n_runs=args.monte_carlo, noise_psd=args.noise_psd or SEED_NOISE_PSD,
                          duration=args.duration, step=args.step, record=args.step,
                          case=case, backend=args.backend, fmu_dir=args.fmu_dir,
                          scheduler=args.scheduler, n_workers=args.workers,
                          progress=sys.stderr.isatty())
    print(res.table())
    if args.json is not None:
        ok = res.within([len(res.t) - 1])[0]
        doc = {"monte_carlo": {"n_runs": len(res.seeds), "noise_psd": res.noise_psd,
                               "t": float(res.t[-1]), "bounds_ratio": [float(b) for b in res.bounds()],
                               "channels": {ch: {"sigma": float(res.sigma[-1, j]),
                                                 "spread": float(res.spread[-1, j]),
                                                 "within": bool(ok[j])}
                                            for j, ch in enumerate(CHANNELS)}}}
        p = _write_json(doc, args.json, out_dir)
        if p:
            print(f"wrote {p}")
    return 0 if res.within().all() else 1


def cli_main(argv: list[str]) -> int:
    """Entry point of ``ggins errors``; returns the exit status (no traceback on user errors)."""
    try:
        args = _parser().parse_args(argv)
    except _UsageError as exc:
        print(f"ggins errors: {exc}", file=sys.stderr)
        return 2
    case = EquatorialCase()
    if args.resolution:
        print(resolution_report(case.L))
        return 0
    out_dir = Path(args.out)
    try:
        if args.monte_carlo:
            return _monte_carlo(args, case, out_dir)
        sources = SOURCES
        if args.sources:
            sources = tuple(source(n.strip()) for n in args.sources.split(",") if n.strip())
        settings = SimSettings(duration=args.duration or case.schuler_period, step=args.step,
                               record=args.step, backend=args.backend,
                               fmu_dir=Path(args.fmu_dir) if args.fmu_dir else None,
                               progress=False)
        log = (lambda m: print(m, file=sys.stderr)) if sys.stderr.isatty() else None
        results = analyse(case, settings, sources, log=log)
    except ValueError as exc:
        print(f"ggins errors: {exc}", file=sys.stderr)
        return 2
    except (OSError, RuntimeError) as exc:
        # OSError: e.g. --scheduler unreachable; RuntimeError: a co-simulation that
        # failed (CosimError) or stopped.
        print(f"ggins errors: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("ggins errors: interrupted; nothing written", file=sys.stderr)
        return 130
    # With --json - the JSON owns standard output; the table goes to standard error.
    say = print if args.json != "-" else (lambda *a: print(*a, file=sys.stderr))
    say(f"Seed's case: v0 = {case.speed:g} m/s on a non-rotating sphere R = {case.radius:g} m, "
          f"L = {case.L:g} m, {settings.duration:.1f} s, step {settings.step:g} s, "
          f"backend {settings.backend}")
    say(table(results))
    try:
        if not args.no_plot:
            paths = plot(results, out_dir)
            say(f"wrote {len(paths)} plots into {out_dir}")
        if args.json is not None:
            p = _write_json(to_json(results), args.json, out_dir)
            if p:
                say(f"wrote {p}")
    except OSError as exc:               # e.g. --out not writable
        print(f"ggins errors: {exc}", file=sys.stderr)
        return 1
    return 0


def main() -> None:  # pragma: no cover - for ``python -m ggins.errors``
    sys.exit(cli_main(sys.argv[1:]))
