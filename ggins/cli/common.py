"""What every ``ggins`` subcommand shares: the exit statuses, the user error, the
one-line messages and the argparse types. The statuses are documented in
``ggins.cli.command``.
"""
from __future__ import annotations

import argparse
import difflib
import errno
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_RUN_FAILED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class UsageError(Exception):
    """A user error: reported as one line on stderr, exit status 2."""


def error(msg: str) -> None:
    print(f"ggins: error: {msg}", file=sys.stderr)


def note(msg: str) -> None:
    print(f"ggins: {msg}", file=sys.stderr)


def say(*lines: str) -> None:
    """Print to standard output. Once its reader has gone (a closed pipe, as in
    ``ggins run | head -1``), drop the rest silently and carry on, so that the exit
    status still tells the run's result."""
    try:
        print(*lines, sep="\n", flush=True)
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())       # later writes and the exit flush
        os.close(devnull)


def positive_number(text: str) -> float:
    """argparse ``type``: a finite number > 0, else an error saying what was expected.

    Shared by every ``ggins`` parser.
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


def count(text: str) -> int:
    """argparse ``type``: an integer >= 0 (a count of runs, workers)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return n


def unknown_options(parser: argparse.ArgumentParser, extra: list[str]) -> None:
    """Report arguments ``parser`` does not know as its own usage error (its usage, not
    the top-level one), suggesting the closest option: exits 2."""
    options = [o for a in parser._actions for o in a.option_strings]
    hint = ""
    for word in extra:
        close = difflib.get_close_matches(word.split("=")[0], options, n=1, cutoff=0.6)
        if word.startswith("-") and close:
            hint = f"; did you mean {close[0]}?"
            break
    parser.error(f"unrecognized arguments: {' '.join(extra)}{hint}")


# --------------------------------------------------------------------------- limits

#: Errors of the file system that are the user's to fix (full, read-only, not allowed).
USER_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM,
               errno.EFBIG}


def writable_folder(path: Path, what: str) -> Path:
    """Create the folder (and its parents) and check that a file can be written in
    it, before any work; UsageError naming ``what`` (``--out``) otherwise."""
    if path.exists() and not path.is_dir():
        raise UsageError(f"{what} {path}: a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise UsageError(f"{what} {path}: cannot write there: "
                         f"{exc.strerror or exc}") from None
    return path


def writable_file(path: Path, what: str, example: str = "report.xml") -> Path:
    """Check, before any work, that ``path`` can be written as a file: not a folder, in
    a folder that can be written (made, with its parents, when missing, as the writer
    would); an existing file is left as it was."""
    if path.is_dir():
        raise UsageError(f"{what} {path}: a folder; name a file (e.g. {path / example})")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path.parent):
            pass
        if path.exists():
            with open(path, "ab"):
                pass
    except OSError as exc:
        raise UsageError(f"{what} {path}: cannot write there: {exc.strerror or exc}") from None
    return path


def existing_parent(path: Path, what: str) -> Path:
    """A folder that may be created, as ``mkdir`` (not ``mkdir -p``) would: its parent
    exists. A mistyped path (``/nonexistent/dir``) is refused, not created."""
    if not path.is_dir() and not path.parent.is_dir():
        raise UsageError(f"{what} {path}: no such folder, nor its parent {path.parent} "
                         "(a new folder is made only inside an existing one)")
    if path.exists() and not path.is_dir():
        raise UsageError(f"{what} {path}: not a folder")
    return path


def check_size(n_steps: int, out_bytes: int, out: Path, force: bool) -> None:
    """Refuse, unless forced, a run above ``timegrid.MAX_STEPS`` steps or whose results
    (``out_bytes``) would not fit the free space of ``out``."""
    from ggins.master.timegrid import MAX_STEPS
    if force:
        return
    if n_steps > MAX_STEPS:
        raise UsageError(f"{n_steps:.4g} steps, more than {MAX_STEPS} (the cap on a run): a "
                         "shorter --duration or a longer --step, or --force")
    free = shutil.disk_usage(out).free
    if out_bytes > free:
        raise UsageError(f"the results would take about {out_bytes / 1e6:.3g} MB, more "
                         f"than the {free / 1e6:.3g} MB free in {out}: a longer "
                         "--record-interval or a shorter --duration, or --force")


def file_system_error(exc: OSError) -> str | None:
    """The one-line message of an OSError the user can fix (a full disk, a read-only
    folder), or None for one that is a bug."""
    if exc.errno not in USER_ERRNOS:
        return None
    where = f"{exc.filename}: " if exc.filename else ""
    full = exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
    return f"{where}{exc.strerror or exc}" + (
        ": the disk filled during the run; free some space, or write elsewhere (--out) "
        "or fewer rows (--record-interval)" if full else "")


def add_cluster_options(parser: argparse.ArgumentParser) -> None:
    """--scheduler and --workers, for the subcommands that run a Dask Monte-Carlo."""
    parser.add_argument("--scheduler", metavar="ADDRESS", help="an existing dask scheduler")
    parser.add_argument("--workers", type=count, default=2, metavar="N",
                        help="LocalCluster workers, at least 1 (default 2)")


def subcommand(prog: str, parser: argparse.ArgumentParser, body, argv) -> int:
    """Parse ``argv`` (an unknown option refused with a suggestion; --help exits 0),
    then ``body(args)``; a UsageError or ScenarioError is one line on stderr, exit 2."""
    from ggins.master.scenario import ScenarioError

    try:
        args, extra = parser.parse_known_args(argv)
        if extra:
            unknown_options(parser, extra)
    except SystemExit as exc:              # usage errors exit 2, --help 0
        return int(exc.code or 0)
    try:
        return body(args)
    except (UsageError, ScenarioError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
