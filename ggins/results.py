"""Results files: streamed CSV of truth, navigation and error channels.

A run writes ``<name>.csv.partial`` while it goes, in batches, so memory does
not grow with duration. On completion a footer ``# status: complete`` is
written and the file is renamed to ``<name>.csv``. A run that is interrupted
(Ctrl-C) or fails keeps the ``.partial`` name and gets a footer
``# status: partial (...)`` saying why: readable, and never mistaken for a
complete result.

File layout (numbers as Python's repr: shortest text, round-trip exact)::

    # ggins results v1
    # scenario: flight
    # <key>: <value>               (run metadata)
    # units: s,m,m,...             (one per column)
    t,truth_r_x,...,nav_r_x,...,err_r,err_v,...
    0,...
    ...
    # status: complete | partial (<interrupted|failed>: <reason>)
    # stat <channel> final=<v> peak=<v> t_peak=<s> wpeak=<v> t_wpeak=<s>
                                   (peak over EVERY step; wpeak over t >= window_start)

Error channels (navigation − truth), computed for every step:
    err_r, err_v, err_g [m, m/s, m/s²]: norms of δr, δv, δg (ECEF axes);
    err_att [rad]: angle of the rotation from true to navigated attitude;
    err_w [rad/s]: norm of δω (body axes);
    err_r_x.. err_g_z: ECEF components; err_att_x..z: rotation vector φ with
    q_nav = q_true ⊗ exp(φ/2) (body axes); err_w_x..z: body components.
Peaks are of the absolute value; finals keep the sign. Besides the peak over
every step, a *window* peak over t >= ``window_start`` is kept: ``[expect]``
bounds may leave out the navigator's start-up (its first reports are
extrapolations from fewer samples than its order needs, O(h²) at t = h).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Iterable

import numpy as np

from ggins import OUTPUT_NAMES
from ggins.rotation import quat_multiply

FORMAT = "ggins results v1"

_UNITS = dict(r="m", v="m/s", g="m/s2", w="rad/s", q="1", lat="rad", lon="rad", h="m")

#: Error norms (in table order) with units.
ERROR_NORMS = {"err_r": "m", "err_v": "m/s", "err_g": "m/s2", "err_att": "rad",
               "err_w": "rad/s"}
ERROR_AXES = tuple(f"{n}_{ax}" for n in ERROR_NORMS for ax in "xyz")
ERROR_CHANNELS = tuple(ERROR_NORMS) + ERROR_AXES
COLUMNS = ("t",) + tuple(f"truth_{n}" for n in OUTPUT_NAMES) \
    + tuple(f"nav_{n}" for n in OUTPUT_NAMES) + ERROR_CHANNELS

#: Which error norm an ``[expect]`` bound applies to.
EXPECT_CHANNEL = {"position": "err_r", "velocity": "err_v", "gravity": "err_g",
                  "attitude": "err_att", "rate": "err_w"}


def _unit(col: str) -> str:
    if col == "t":
        return "s"
    if col in ERROR_NORMS:
        return ERROR_NORMS[col]
    if col.startswith("err_"):
        return ERROR_NORMS[col[:-2]]
    base = col.split("_", 1)[1]
    return _UNITS[base.split("_")[0]]


UNITS = tuple(_unit(c) for c in COLUMNS)

_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])


def error_channels(truth: np.ndarray, nav: np.ndarray) -> np.ndarray:
    """Error channels (n, len(ERROR_CHANNELS)) from states (n, 19) in OUTPUT_NAMES order."""
    truth = np.asarray(truth, float)
    nav = np.asarray(nav, float)
    d = nav - truth
    dr, dv, dg, dw = d[:, 0:3], d[:, 3:6], d[:, 6:9], d[:, 9:12]
    # q_err = q_true* ⊗ q_nav (body axes), then its rotation vector.
    q_err = quat_multiply(truth[:, 12:16] * _CONJUGATE, nav[:, 12:16])
    qw, qv = q_err[:, :1], q_err[:, 1:]
    s = np.linalg.norm(qv, axis=1, keepdims=True)
    angle = 2.0 * np.arctan2(s, np.abs(qw))      # accurate for tiny angles
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(s > 0, angle / np.where(s > 0, s, 1.0), 2.0 / np.abs(qw))
    phi = qv * np.sign(np.where(qw == 0, 1.0, qw)) * scale
    out = np.empty((len(d), len(ERROR_CHANNELS)))
    out[:, 0] = np.linalg.norm(dr, axis=1)
    out[:, 1] = np.linalg.norm(dv, axis=1)
    out[:, 2] = np.linalg.norm(dg, axis=1)
    out[:, 3] = angle[:, 0]
    out[:, 4] = np.linalg.norm(dw, axis=1)
    out[:, 5:8], out[:, 8:11], out[:, 11:14] = dr, dv, dg
    out[:, 14:17], out[:, 17:20] = phi, dw
    return out


@dataclasses.dataclass
class ChannelStat:
    """One error channel: final value, peak |value| over every step and its time [s],
    and the peak over the window t >= window_start with its time."""

    final: float = float("nan")
    peak: float = 0.0
    t_peak: float = float("nan")
    wpeak: float = 0.0
    t_wpeak: float = float("nan")


@dataclasses.dataclass
class Summary:
    """What a run produced: status, extent, per-channel final and peak."""

    status: str                     # "complete", "interrupted" or "failed"
    steps: int                      # steps taken (rows seen, minus the start)
    t_end: float                    # time of the last state [s]
    stats: dict[str, ChannelStat]
    reason: str = ""
    window_start: float = 0.0       # [s] start of the window of ``wpeak``

    @property
    def complete(self) -> bool:
        return self.status == "complete"


class ResultsWriter:
    """Stream per-step states to a results CSV; peaks and finals over every step.

    ``add(k, t, truth_state, nav_state)`` is called once per step (k = 0 is the
    initial state); rows are kept in a fixed buffer of ``chunk`` rows, errors
    computed per batch, and rows with ``k % record_every == 0`` (plus the last
    one) written. Memory is O(chunk) whatever the duration.
    """

    def __init__(self, path: str | Path, meta: dict[str, object], record_every: int = 1,
                 chunk: int = 2048, window_start: float = 0.0):
        self.path = Path(path)
        self.partial_path = self.path.with_name(self.path.name + ".partial")
        self.record_every = max(1, int(record_every))
        self._chunk = int(chunk)
        self._k = np.empty(self._chunk, np.int64)
        self._t = np.empty(self._chunk)
        self._truth = np.empty((self._chunk, len(OUTPUT_NAMES)))
        self._nav = np.empty((self._chunk, len(OUTPUT_NAMES)))
        self._n = 0
        self._last_written_k = -1
        self._last_row: np.ndarray | None = None
        self._last_k = -1
        # -1 = no step seen yet (any |error| beats it, so t_peak is set even for 0).
        self._peak = np.full(len(ERROR_CHANNELS), -1.0)
        self._t_peak = np.full(len(ERROR_CHANNELS), np.nan)
        self.window_start = float(window_start)
        self._wpeak = np.full(len(ERROR_CHANNELS), -1.0)
        self._t_wpeak = np.full(len(ERROR_CHANNELS), np.nan)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # A complete file from an earlier run must not pass for this run's result.
        for stale in (self.path, self.partial_path):
            stale.unlink(missing_ok=True)
        self._f = open(self.partial_path, "w", encoding="utf-8", newline="\n")
        self._f.write(f"# {FORMAT}\n")
        for key, value in meta.items():
            self._f.write(f"# {key}: {_one_line(value)}\n")
        self._f.write(f"# window_start: {self.window_start!r}\n")
        self._f.write("# units: " + ",".join(UNITS) + "\n")
        self._f.write(",".join(COLUMNS) + "\n")
        self._f.flush()
        self.closed = False

    def add(self, k: int, t: float, truth_state: Iterable[float],
            nav_state: Iterable[float]) -> None:
        """Record the state at step k (time t [s]); 19 values each, OUTPUT_NAMES order."""
        i = self._n
        self._k[i] = k
        self._t[i] = t
        self._truth[i] = truth_state
        self._nav[i] = nav_state
        self._n = i + 1
        if self._n == self._chunk:
            self.flush()

    def _write_rows(self, rows: np.ndarray) -> None:
        # repr is the shortest text that round-trips a double exactly (and the
        # fastest formatting Python has: this is most of the writer's cost).
        rep = float.__repr__
        self._f.write("".join(",".join(map(rep, r)) + "\n" for r in rows.tolist()))

    def flush(self) -> None:
        """Compute the buffered rows' errors, update peaks, write the recorded rows."""
        n = self._n
        if n == 0:
            return
        k, t, truth, nav = self._k[:n], self._t[:n], self._truth[:n], self._nav[:n]
        err = error_channels(truth, nav)
        a = np.abs(err)
        self._peak, self._t_peak = _update_peak(a, t, self._peak, self._t_peak)
        inside = t >= self.window_start
        if inside.any():
            self._wpeak, self._t_wpeak = _update_peak(a[inside], t[inside], self._wpeak,
                                                      self._t_wpeak)
        sel = (k % self.record_every) == 0
        if sel.any():                       # only the recorded rows are assembled
            self._write_rows(np.column_stack([t[sel], truth[sel], nav[sel], err[sel]]))
            self._last_written_k = int(k[sel][-1])
        self._f.flush()
        self._last_row = np.concatenate([t[-1:], truth[-1], nav[-1], err[-1]])
        self._last_k = int(k[-1])
        self._n = 0

    def _finish_rows(self) -> None:
        self.flush()
        if self._last_row is not None and self._last_k != self._last_written_k:
            self._write_rows(self._last_row[None, :])
            self._last_written_k = self._last_k

    def _stats(self) -> dict[str, ChannelStat]:
        finals = self._last_row[1 + 2 * len(OUTPUT_NAMES):] if self._last_row is not None \
            else np.full(len(ERROR_CHANNELS), np.nan)
        def seen(p):             # a peak of -1 means no step: reported as NaN
            return float(p) if p >= 0 or np.isnan(p) else float("nan")
        return {c: ChannelStat(float(finals[j]), seen(self._peak[j]), float(self._t_peak[j]),
                               seen(self._wpeak[j]), float(self._t_wpeak[j]))
                for j, c in enumerate(ERROR_CHANNELS)}

    def _close(self, status: str, status_line: str, reason: str = "") -> Summary:
        """Write the last row and the footer, close the file; the run's Summary."""
        self._finish_rows()
        stats = self._stats()
        self._f.write(f"# status: {status_line}\n")
        for c, s in stats.items():
            self._f.write(f"# stat {c} final={s.final:.17g} peak={s.peak:.17g} "
                          f"t_peak={s.t_peak:.17g} wpeak={s.wpeak:.17g} "
                          f"t_wpeak={s.t_wpeak:.17g}\n")
        self._f.flush()
        os.fsync(self._f.fileno())
        self._f.close()
        self.closed = True
        t_end = float(self._last_row[0]) if self._last_row is not None else 0.0
        return Summary(status, max(self._last_k, 0), t_end, stats, reason, self.window_start)

    def finish(self) -> Summary:
        """Complete the file: footer, then rename ``.partial`` → final name."""
        summary = self._close("complete", "complete")
        os.replace(self.partial_path, self.path)
        return summary

    def abort(self, status: str, reason: str) -> Summary:
        """Leave a readable file marked partial (keeps the ``.partial`` name)."""
        if self.closed:
            raise RuntimeError("results file already closed")
        return self._close(status, f"partial ({status}: {_one_line(reason)})", reason)


def _update_peak(a, t, peak, t_peak):
    """Running peak of |error| per channel over rows a (n, m) at times t; NaN is worst."""
    with np.errstate(invalid="ignore"):
        i = np.argmax(np.where(np.isnan(a), np.inf, a), axis=0)
    cand = a[i, np.arange(a.shape[1])]
    better = ((cand > peak) | np.isnan(cand)) & ~np.isnan(peak)
    return np.where(better, cand, peak), np.where(better, t[i], t_peak)


def _one_line(value: object) -> str:
    return " ".join(str(value).split())


@dataclasses.dataclass
class Results:
    """A results file read back: metadata, columns, data (n, len(columns)), status."""

    path: Path
    meta: dict[str, str]
    columns: tuple[str, ...]
    units: tuple[str, ...]
    data: np.ndarray
    status: str
    stats: dict[str, ChannelStat]

    @property
    def complete(self) -> bool:
        """True only for a finished run under its final name."""
        return self.status == "complete" and not self.path.name.endswith(".partial")

    def __getitem__(self, column: str) -> np.ndarray:
        return self.data[:, self.columns.index(column)]


def read_results(path: str | Path) -> Results:
    """Read a results file (complete or partial). Status 'partial (no footer)' when the
    writer was killed before it could write one."""
    path = Path(path)
    meta: dict[str, str] = {}
    stats: dict[str, ChannelStat] = {}
    status = ""
    columns: tuple[str, ...] = ()
    units: tuple[str, ...] = ()
    with open(path, encoding="utf-8") as f:
        first = f.readline().strip()
        if first != f"# {FORMAT}":
            raise ValueError(f"{path}: not a ggins results file (first line {first!r})")
        for line in f:                                  # header, up to the column row
            if not line.startswith("#"):
                columns = tuple(line.strip().split(","))
                break
            body = line[1:].strip()
            if body.startswith("units:"):
                units = tuple(body[len("units:"):].strip().split(","))
            elif ":" in body:
                key, value = body.split(":", 1)
                meta[key.strip()] = value.strip()
    # The footer sits at the end: read only the tail, whatever the file's size.
    with open(path, "rb") as fb:
        fb.seek(0, os.SEEK_END)
        size = fb.tell()
        fb.seek(max(0, size - 65536))
        tail = fb.read().decode("utf-8", "replace").splitlines()
    for line in tail:
        if not line.startswith("# "):
            continue
        body = line[2:].strip()
        if body.startswith("status:"):
            status = body[len("status:"):].strip()
        elif body.startswith("stat "):
            parts = body.split()
            try:
                vals = dict(p.split("=", 1) for p in parts[2:])
                stats[parts[1]] = ChannelStat(
                    float(vals["final"]), float(vals["peak"]), float(vals["t_peak"]),
                    float(vals.get("wpeak", vals["peak"])),
                    float(vals.get("t_wpeak", vals["t_peak"])))
            except (KeyError, ValueError, IndexError):
                continue
    data = _load_rows(path, len(columns))
    return Results(path, meta, columns, units, data, status or "partial (no footer)", stats)


def _load_rows(path: Path, ncol: int) -> np.ndarray:
    """Numeric rows of a results file, streamed through the parser (no list of lines).
    Comment lines, the column row and a last line cut short by a killed writer are
    skipped."""
    with open(path, encoding="utf-8") as f:
        lines = (ln for ln in f if ln[:1] not in ("#", "t") and ln.endswith("\n")
                 and ln.count(",") == ncol - 1)
        data = np.loadtxt(lines, delimiter=",", ndmin=2)
    return data if data.size else np.empty((0, ncol))
