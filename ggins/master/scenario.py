"""Scenarios: TOML files that describe one co-simulation run, strictly validated.

A scenario file maps 1:1 onto the core dataclasses' keyword fields; their
``dataclasses.fields`` and type annotations are the single source of truth for
what is accepted, so a field added to a core class is immediately a valid key::

    # <one-line description: what the scenario shows>      (first comment line)
    duration = 120.0          # [s]    -> RunSettings; a whole number of steps
    step = 0.01               # [s]
    record_interval = 0.1     # [s]    rows written to the results file; whole steps

    [trajectory]              # ggins.physics.trajectory.<kind>(**fields)
    kind = "Flight"           # or "Recorded" with file = "<csv>" (ggins.master.external.Recorded;
                              # relative to the scenario file's folder)

    [earth]                   # ggins.physics.gravity.GravityField(base=<model>(**fields),
    model = "ZonalEarth"      #                            anomalies=..., omega_e=...)
    omega_e = 7.292115e-5
    [[earth.anomalies]]       # ggins.physics.gravity.BuriedMass(**fields), any number
    lat_deg = 0.1
    ...
    [[earth.prisms]]          # ggins.physics.gravity.Prism(**fields), any number

    [gradiometer]             # ggins.physics.gradiometer.Gradiometer(L=...)
    L = 0.1
    instrument = "paper"      # a preset, scenarios/instruments/<name>.toml (optional)
    [gradiometer.errors]      # ggins.physics.instrument.InstrumentErrors(**fields)
    [gradiometer.spec]        # ggins.physics.instrument.InstrumentSpec: 1σ, drawn, added

    [initial_errors]          # InitialErrors: navigator start minus truth
    [expect]                  # Expect: bounds on peak errors, for CI

Every problem (unknown key, wrong type, missing field, value refused by a
constructor, TOML syntax, a duration or record interval that is not a whole
number of steps, a step below ``timegrid.MIN_STEP``, a value out of its physical
range) raises :class:`ScenarioError` whose message names the file, the dotted key,
what was expected and, when the key is written in the file, its line and column.

Physical ranges, checked at load (:func:`_physical_problem`): every latitude within
±90°; an anomaly's depth > 0 (below the reference surface); a built-in trajectory
finite and above ``ggins.physics.sensor.MIN_HEIGHT`` (the floor GGSensor refuses
below) at 65 times over the run, so that speeds and rates that overflow, or a
height inside the Earth, are refused before the run, not found by the navigator.

A scenario file is a regular file (not a folder, a FIFO or a device) of at most
:data:`MAX_FILE_BYTES`, UTF-8, with or without a byte-order mark.
"""

from __future__ import annotations

import dataclasses
from collections import abc
import difflib
import importlib
import importlib.resources
import math
import tomllib
import types
import typing
from pathlib import Path
from typing import Any

from ggins.master import timegrid

#: Scenario run by ``ggins run`` when none is named.
DEFAULT_SCENARIO = "flight"
#: The largest scenario file read [bytes]: the shipped ones are about 2 kB.
MAX_FILE_BYTES = 1 << 20
#: Times at which a built-in trajectory is checked against the physical ranges.
_CHECK_TIMES = 65


class ScenarioError(ValueError):
    """A scenario file or name that cannot be used; the message is for the user."""


# --------------------------------------------------------------------------- #
# The scenario layer's own dataclasses (validated by the same machinery).
# --------------------------------------------------------------------------- #

@dataclasses.dataclass(frozen=True)
class RunSettings:
    """Top-level keys of a scenario file.

    duration : run length [s], > 0, a whole number of steps
    step : communication step h [s], > 0 (the navigator's sample interval)
    record_interval : interval between rows of the results file [s], a whole
        number of steps. Peaks and finals are taken over every step regardless.

    Whole numbers are meant as decimals: 600 s is 60000 steps of 0.01 s; 10 s is
    no whole number of steps of 0.03 s, and is refused rather than rounded.
    """

    duration: float
    step: float
    record_interval: float = 0.1


@dataclasses.dataclass(frozen=True)
class InitialErrors:
    """Errors injected into the navigator's initial state (navigator − truth).

    dr_e : position [m], ECEF axes
    dv_e : Earth-relative velocity [m/s], ECEF axes
    dg_e : gravity [m/s²], ECEF axes
    dw_b : absolute angular rate [rad/s], body axes (the paper's δω, eq. 16)
    attitude : small rotation vector φ [rad], body axes: q_nav = q_true ⊗ exp(φ/2)
    """

    dr_e: tuple[float, float, float] = (0.0, 0.0, 0.0)
    dv_e: tuple[float, float, float] = (0.0, 0.0, 0.0)
    dg_e: tuple[float, float, float] = (0.0, 0.0, 0.0)
    dw_b: tuple[float, float, float] = (0.0, 0.0, 0.0)
    attitude: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def is_zero(self) -> bool:
        return all(x == 0.0 for f in dataclasses.fields(self) for x in getattr(self, f.name))


@dataclasses.dataclass(frozen=True)
class Expect:
    """Bounds on peak errors (absent = not checked), for users' CI.

    position [m] (|δr|), velocity [m/s] (|δv|), gravity [m/s²] (|δg|),
    attitude [rad] (rotation angle between true and navigated attitude),
    rate [rad/s] (|δω|). A bound holds the peak, the one defined in
    :mod:`ggins.master.results` (after the navigator's start-up), and only for the
    duration and step it was written for: a run that overrides either does not
    apply the bounds, and says so.
    """

    position: float | None = None
    velocity: float | None = None
    gravity: float | None = None
    attitude: float | None = None
    rate: float | None = None

    def bounds(self) -> dict[str, float]:
        """The declared bounds, {name: value}, in field order."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if getattr(self, f.name) is not None}


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A validated scenario: the core objects plus the run settings.

    ``trajectory``, ``field`` (GravityField) and ``gradiometer`` are instances of
    the core classes; ``text`` is the TOML source (so a truth FMU can be handed
    the exact same scenario). ``written`` holds the run settings as the file has
    them; ``duration``, ``step`` and ``record_interval`` are those of this run
    (:meth:`with_run` overrides them).
    """

    name: str
    description: str
    source: str
    text: str
    trajectory: Any
    field: Any
    gradiometer: Any
    duration: float
    step: float
    record_interval: float
    initial_errors: InitialErrors
    expect: Expect
    written: RunSettings
    aiding: Any = None   # ggins.nav.aiding.Aiding of an [aiding] section, else None
    instrument: str = ""  # the instrument preset of [gradiometer], or ""

    @property
    def omega_e(self) -> float:
        """Earth rate of the gravity field [rad/s]."""
        return float(self.field.omega_e)

    @property
    def n_steps(self) -> int:
        """Number of steps of the run, duration / step (a whole number, validated)."""
        return timegrid.whole_steps(self.duration, self.step)

    @property
    def record_every(self) -> int:
        """Rows are written every this many steps (a whole number >= 1, validated)."""
        return timegrid.whole_steps(self.record_interval, self.step)

    @property
    def overrides(self) -> dict[str, float]:
        """The run settings of this run that differ from the file's: {key: value}."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(RunSettings)
                if getattr(self, f.name) != getattr(self.written, f.name)}

    @property
    def bounds_hold(self) -> bool:
        """True when the ``[expect]`` bounds apply: this run has the duration and step
        they were written for (the record interval does not change a peak)."""
        return (self.duration, self.step) == (self.written.duration, self.written.step)

    @property
    def motion_kind(self) -> str:
        """Where the motion comes from: "builtin" (a ggins.physics.trajectory kind, sampled by
        GGTruth), "recorded" (a CSV played back into GGSensor) or "vehicle" (a vehicle
        FMU driving GGSensor; it has no motion to sample in process)."""
        from ggins.master.vehicle import VehicleFMU
        if isinstance(self.trajectory, VehicleFMU):
            return "vehicle"
        from ggins.master.external import Recorded
        if isinstance(self.trajectory, Recorded):
            return "recorded"
        return "builtin"

    def truth(self, dt: float | None = None):
        """The core ``Truth`` sampler for this scenario at sample interval dt [s]."""
        from ggins.physics.truth import Truth
        return Truth(self.trajectory, self.field, self.gradiometer,
                     self.step if dt is None else dt)

    def with_run(self, *, duration: float | None = None, step: float | None = None,
                 record_interval: float | None = None) -> "Scenario":
        """A copy with run settings overridden, validated like the file's: positive,
        and the duration and record interval whole numbers of steps. The messages
        name the options of ``ggins run`` (--duration, --step, --record-interval)."""
        changes = {"duration": duration, "step": step, "record_interval": record_interval}
        for key, value in changes.items():
            if value is not None and not (isinstance(value, (int, float))
                                          and not isinstance(value, bool)
                                          and math.isfinite(value) and value > 0):
                raise ScenarioError(f"{_option(key)}: expected a positive "
                                    f"number of seconds, got {value!r}")
        if step is not None and timegrid.step_problem(step):
            raise ScenarioError(f"--step: {timegrid.step_problem(step)}")
        new = dataclasses.replace(self, **{k: float(v) for k, v in changes.items()
                                           if v is not None})
        given = {k for k, v in changes.items() if v is not None}
        problem = _grid_problem(new, given)
        if problem is None and duration is not None and duration > self.duration:
            found = _trajectory_problem(new.trajectory, new.field, new.duration)
            if found:
                problem = f"--duration {timegrid.shown(new.duration)}: {found[1]}"
        if problem is None and hasattr(new.trajectory, "run_problem"):
            found = new.trajectory.run_problem(new.duration, new.step)   # a recording
            if found:
                key, why = found
                value = timegrid.shown(getattr(new, key))
                problem = (f"{_option(key)} {value}" if key in given
                           else f"the scenario's {key} ({value} s, {new.source})") + f": {why}"
        if problem:
            raise ScenarioError(problem)
        return new

    def with_instrument(self, name: str) -> "Scenario":
        """The scenario with instrument preset `name` (``ggins run --instrument``): its
        text gets ``instrument = "name"`` in [gradiometer], so that a truth FMU handed
        the text runs the same instrument; the run settings of this run are kept."""
        if name not in instrument_presets():
            raise ScenarioError(_unknown_preset(name, "--instrument"))
        new = loads(_set_instrument(self.text, name), source=self.source, name=self.name)
        return dataclasses.replace(new, duration=self.duration, step=self.step,
                                   record_interval=self.record_interval)


def _option(key: str) -> str:
    return "--" + key.replace("_", "-")


def _grid_problem(sc: Scenario, given: set[str]) -> str | None:
    """Why the run settings of sc (some given on the command line) are not a whole
    number of steps, saying what would be; None when they are."""
    def named(key):
        value = timegrid.shown(getattr(sc, key))
        return f"{_option(key)} {value}" if key in given \
            else f"the scenario's {key} ({value} s, {sc.source})"

    h = timegrid.text(sc.step)
    if timegrid.whole_steps(sc.duration, sc.step) is None:
        durations = " or ".join(timegrid.neighbours(sc.duration, sc.step))
        steps = " or ".join(timegrid.dividing_steps(sc.duration, sc.step))
        if "duration" in given:
            fix = f"--duration {durations} would be"
            if "step" in given and steps:
                fix += f", or --step {steps} would divide {timegrid.text(sc.duration)} s"
        else:
            fix = (f"--step {steps} would divide it" if steps else
                   f"give --duration too, e.g. {durations}")
        return (f"{named('duration')} is not a whole number of steps of {h} s "
                f"({'--step' if 'step' in given else 'the scenario step'}): {fix}")
    if timegrid.whole_steps(sc.record_interval, sc.step) is None:
        near = " or ".join(timegrid.neighbours(sc.record_interval, sc.step))
        return (f"{named('record_interval')} is not a whole number of steps of {h} s: "
                f"--record-interval {near} would be")
    return None


# --------------------------------------------------------------------------- #
# Generic, annotation-driven conversion of TOML values.
# --------------------------------------------------------------------------- #

class _Ctx:
    """Where we are: the file and its text (for messages)."""

    def __init__(self, source: str, text: str = ""):
        self.source, self.text = source, text

    def error(self, path: str, message: str) -> ScenarioError:
        where = f"{self.source}: {path}" if path else self.source
        at = key_position(self.text, path) if path else None
        line = f" (line {at[0]}, column {at[1]})" if at else ""
        return ScenarioError(f"{where}: {message}{line}")


def key_position(text: str, path: str) -> tuple[int, int] | None:
    """(line, column), both from 1, where the dotted key ``path`` (``trajectory.h0``,
    ``earth.anomalies[1].depth``, a table such as ``trajectory``) is written in the
    TOML text: its ``key =`` line, or its table header. An index into an array value
    (``bias[3]``) gives the array's key. None when the key is not written plainly
    (an inline table, a dotted key)."""
    import re
    target = re.sub(r"\[\d+\]$", "", path)
    table, counts = "", {}
    header = re.compile(r"\s*(\[\[?)\s*([A-Za-z0-9_.\- ]+?)\s*\]\]?\s*(#.*)?$")
    key = re.compile(r"\s*([A-Za-z0-9_\-]+)\s*=")
    for number, line in enumerate(text.splitlines(), start=1):
        m = header.match(line)
        if m:
            name = ".".join(part.strip() for part in m.group(2).split("."))
            if m.group(1) == "[[":
                counts[name] = counts.get(name, -1) + 1
                name = f"{name}[{counts[name]}]"
            else:        # a sub-table of the last element of an array of tables
                for array, i in counts.items():
                    if name.startswith(array + "."):
                        name = f"{array}[{i}]" + name[len(array):]
            table = name
            if table == path:
                return number, line.index("[") + 1
            continue
        m = key.match(line)
        if m and (f"{table}.{m.group(1)}" if table else m.group(1)) == target:
            return number, m.start(1) + 1
    return None


def _toml_type(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a float"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _short(value: Any, width: int = 40) -> str:
    """repr(value), cut to ``width`` characters: a message stays one short line."""
    text = repr(value)
    return text if len(text) <= width else text[:width - 1] + "…"


def _describe(tp: Any) -> str:
    """Human-readable name of an annotation."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is str:
        return "a string"
    if tp is bool:
        return "true or false"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in args if a is not type(None))
    if origin is tuple or tp is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"an array of {_describe(args[0]).removeprefix('a ').removeprefix('an ')}s"
        if args:
            return f"an array of {len(args)} numbers" if all(a in (float, int) for a in args) \
                else f"an array of {len(args)} values"
        return "an array"
    if dataclasses.is_dataclass(tp):
        return "a table"
    return getattr(tp, "__name__", str(tp))


def _convert(value: Any, tp: Any, path: str, ctx: _Ctx) -> Any:
    """Convert one TOML value to the annotated type, or raise ScenarioError."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any or tp is object:
        return value
    if origin in (typing.Union, types.UnionType):
        if len([a for a in args if a is not type(None)]) == 1:   # X | None: X's own message
            return _convert(value, next(a for a in args if a is not type(None)), path, ctx)
        last: ScenarioError | None = None
        for a in args:
            if a is type(None):
                continue
            try:
                return _convert(value, a, path, ctx)
            except ScenarioError as exc:
                last = exc
        raise ctx.error(path, f"expected {_describe(tp)}, got {_toml_type(value)}") from last
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ctx.error(path, f"expected a number, got {_toml_type(value)} ({_short(value)})")
        if not math.isfinite(value):
            raise ctx.error(path, f"expected a finite number, got {value!r}")
        return float(value)
    if tp in (int, bool, str):
        # bool is a subclass of int, but true/false is no integer here.
        if not isinstance(value, tp) or (tp is int and isinstance(value, bool)):
            raise ctx.error(path, f"expected {_describe(tp)}, got {_toml_type(value)} ({_short(value)})")
        return value
    if origin is tuple or tp is tuple or tp is list or origin in (list, abc.Sequence):
        if not isinstance(value, list):
            raise ctx.error(path, f"expected {_describe(tp)}, got {_toml_type(value)} ({_short(value)})")
        if origin is tuple and args and not (len(args) == 2 and args[1] is Ellipsis):
            if len(value) != len(args):
                raise ctx.error(path, f"expected {_describe(tp)}, got {_toml_type(value)}")
            return tuple(_convert(v, a, f"{path}[{i}]", ctx)
                         for i, (v, a) in enumerate(zip(value, args)))
        item = args[0] if args else float
        return tuple(_convert(v, item, f"{path}[{i}]", ctx) for i, v in enumerate(value))
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ctx.error(path, f"expected a table, got {_toml_type(value)} ({_short(value)})")
        return _build(tp, value, path, ctx)
    # An annotation we do not know: accept the TOML value as it is; the
    # constructor has the last word (its ValueError is reported with the path).
    return value


def _field_type(f: dataclasses.Field, hints: dict[str, Any]) -> Any:
    tp = hints.get(f.name, f.type)
    if isinstance(tp, str):
        # Unresolvable string annotation: infer from the default value.
        default = f.default if f.default is not dataclasses.MISSING else None
        if isinstance(default, bool):
            return bool
        if isinstance(default, float):
            return float
        if isinstance(default, int):
            return int
        if isinstance(default, tuple):
            return tuple[float, ...]
        return Any
    return tp


def _hints(cls: type) -> dict[str, Any]:
    try:
        return typing.get_type_hints(cls)
    except Exception:  # forward references the core does not export
        return {}


def _did_you_mean(word: str, choices, cutoff: float) -> str:
    """'; did you mean 'x'?' for the closest of choices (the same word in another
    case first: 'l' → 'L'), or ''."""
    choices = list(choices)
    close = [c for c in choices if c.lower() == word.lower()] \
        or difflib.get_close_matches(word, choices, n=1, cutoff=cutoff)
    return f"; did you mean '{close[0]}'?" if close else ""


def _unknown_key(key: str, valid: list[str], path: str, ctx: _Ctx) -> ScenarioError:
    return ctx.error(path, f"unknown key{_did_you_mean(key, valid, 0.6)} "
                     f"(valid keys here: {', '.join(valid)})")


def _kwargs(cls: type, table: dict, prefix: str, ctx: _Ctx,
            skip: tuple[str, ...] = (), extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """Validate ``table`` against ``cls``'s init fields; return constructor kwargs.

    ``skip``: fields filled by the caller (not accepted from the table).
    ``extra``: table keys the caller handles itself (accepted, not converted).
    """
    hints = _hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init and f.name not in skip}
    valid = [*extra, *fields]
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else key
        if key in extra:
            continue
        if key not in fields:
            raise _unknown_key(key, valid, path, ctx)
        out[key] = _convert(value, _field_type(fields[key], hints), path, ctx)
    for name, f in fields.items():
        if name not in out and f.default is dataclasses.MISSING \
                and f.default_factory is dataclasses.MISSING:
            path = f"{prefix}.{name}" if prefix else name
            raise ctx.error(path, f"missing required key (expected "
                            f"{_describe(_field_type(f, hints))})")
    return out


def _construct(cls: type, kwargs: dict, prefix: str, ctx: _Ctx) -> Any:
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ctx.error(prefix or "(top level)",
                        f"invalid values: {exc}") from None


def _build(cls: type, table: dict, prefix: str, ctx: _Ctx, **kw) -> Any:
    return _construct(cls, _kwargs(cls, table, prefix, ctx, **kw), prefix, ctx)


def _table(doc: dict, key: str, ctx: _Ctx, required: bool) -> dict:
    if key not in doc:
        if required:
            raise ctx.error(key, "missing required table")
        return {}
    value = doc[key]
    if not isinstance(value, dict):
        raise ctx.error(key, f"expected a table [{key}], got {_toml_type(value)}")
    return value


def _choose(kinds: dict[str, type], table: dict, key: str, prefix: str, ctx: _Ctx) -> type:
    path = f"{prefix}.{key}"
    if key not in table:
        raise ctx.error(path, f"missing required key (expected one of: {', '.join(kinds)})")
    name = table[key]
    if not isinstance(name, str):
        raise ctx.error(path, f"expected a string (one of: {', '.join(kinds)}), "
                        f"got {_toml_type(name)}")
    if name not in kinds:
        raise ctx.error(path, f"unknown {key} '{name}'{_did_you_mean(name, kinds, 0.5)} "
                        f"(expected one of: {', '.join(kinds)})")
    return kinds[name]


# --------------------------------------------------------------------------- #
# The registries of selectable core classes.
# --------------------------------------------------------------------------- #

def trajectory_kinds() -> dict[str, type]:
    """Public dataclasses of ggins.physics.trajectory that have a ``motion`` method, and
    ``VehicleFMU`` (ggins.master.vehicle): a vehicle FMU's motion."""
    from ggins.master.vehicle import VehicleFMU
    mod = importlib.import_module("ggins.physics.trajectory")
    kinds = {name: obj for name, obj in vars(mod).items()
             if isinstance(obj, type) and dataclasses.is_dataclass(obj)
             and not name.startswith("_") and callable(getattr(obj, "motion", None))
             and obj.__module__ == mod.__name__}
    return {**kinds, "VehicleFMU": VehicleFMU}


def _all_trajectory_kinds() -> dict[str, type]:
    """The kinds a ``[trajectory]`` table may name: the built-in ones and ``Recorded``
    (``ggins.master.external``: the rows of a recording, ``file`` a CSV path)."""
    from ggins.master.external import Recorded
    return {**trajectory_kinds(), "Recorded": Recorded}


def _recorded(cls: type, table: dict, ctx: _Ctx) -> Any:
    """A Recorded trajectory: its ``file`` resolved against the scenario file's folder
    (the current folder for a scenario given as text), read and checked; a problem is
    reported at ``trajectory.file``."""
    kwargs = _kwargs(cls, table, "trajectory", ctx, extra=("kind",))
    file = Path(kwargs["file"])
    if not file.is_absolute() and not ctx.source.startswith("<"):
        file = Path(ctx.source).parent / file
    try:
        return cls(file=str(file))
    except ValueError as exc:
        raise ctx.error("trajectory.file", str(exc)) from None


def earth_models() -> dict[str, type]:
    """Base gravity models of ggins.physics.gravity (dataclasses with ``gravitation``,
    other than the GravityField container and the BuriedMass anomaly)."""
    mod = importlib.import_module("ggins.physics.gravity")
    return {name: obj for name, obj in vars(mod).items()
            if isinstance(obj, type) and dataclasses.is_dataclass(obj)
            and not name.startswith("_") and name not in ("GravityField", "BuriedMass", "Prism")
            and callable(getattr(obj, "gravitation", None))
            and obj.__module__ == mod.__name__}


# --------------------------------------------------------------------------- #
# Loading.
# --------------------------------------------------------------------------- #

_TOP_TABLES = ("trajectory", "earth", "gradiometer", "initial_errors", "expect", "aiding")


def description_of(text: str) -> str:
    """The first header comment line (without '#'), or ''."""
    for line in text.splitlines():
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            return s.lstrip("#").strip()
        break
    return ""


def loads(text: str, source: str = "<string>", name: str | None = None) -> Scenario:
    """Parse and validate a scenario from TOML text. ``source`` names it in messages."""
    from ggins.physics import gradiometer
    from ggins.physics import gravity

    text = text.removeprefix("\ufeff")          # a byte-order mark is no part of the TOML
    ctx = _Ctx(source, text)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ctx.error("", f"not valid TOML: {exc}") from None
    except RecursionError:
        raise ctx.error("", "not a scenario: arrays or tables nested too deeply to read") \
            from None

    settings_fields = [f.name for f in dataclasses.fields(RunSettings)]
    for key, value in doc.items():
        if key in _TOP_TABLES:
            continue
        if key not in settings_fields:
            raise _unknown_key(key, [*settings_fields, *_TOP_TABLES], key, ctx)
    run = _build(RunSettings, {k: v for k, v in doc.items() if k in settings_fields}, "", ctx)
    for key in ("duration", "step", "record_interval"):
        if getattr(run, key) <= 0:
            raise ctx.error(key, f"expected a positive number of seconds, got {getattr(run, key)}")
    if timegrid.step_problem(run.step):
        raise ctx.error("step", timegrid.step_problem(run.step))
    h = timegrid.text(run.step)
    for key in ("duration", "record_interval"):
        value = getattr(run, key)
        if timegrid.whole_steps(value, run.step) is None:
            near = " or ".join(timegrid.neighbours(value, run.step))
            raise ctx.error(key, f"{timegrid.text(value)} s is not a whole number of steps "
                            f"of {h} s (step); {near} would be")

    # [trajectory]
    tt = _table(doc, "trajectory", ctx, required=True)
    kinds = _all_trajectory_kinds()
    tcls = _choose(kinds, tt, "kind", "trajectory", ctx)
    if tcls is kinds["Recorded"]:
        trajectory = _recorded(tcls, tt, ctx)
        problem = trajectory.run_problem(run.duration, run.step)
        if problem:
            key, why = problem
            raise ctx.error(key, f"{timegrid.text(getattr(run, key))} s: {why}")
    else:
        trajectory = _build(tcls, tt, "trajectory", ctx, extra=("kind",))

    # [earth] = GravityField(base=<model>(...), anomalies=(BuriedMass...), omega_e)
    et = _table(doc, "earth", ctx, required=True)
    mcls = _choose(earth_models(), et, "model", "earth", ctx)
    gf_fields = [f.name for f in dataclasses.fields(gravity.GravityField)
                 if f.init and f.name != "base"]
    base = _build(mcls, et, "earth", ctx, extra=("model", *gf_fields))
    anomalies = []
    raw = et.get("anomalies", [])
    if not isinstance(raw, list) or not all(isinstance(a, dict) for a in raw):
        raise ctx.error("earth.anomalies", "expected an array of tables "
                        "([[earth.anomalies]] with lat_deg, lon_deg, depth, mass)")
    for i, a in enumerate(raw):
        anomalies.append(_build(gravity.BuriedMass, a, f"earth.anomalies[{i}]", ctx))
    prisms = []                          # [[earth.prisms]]: gravity.Prism(**fields)
    raw = et.get("prisms", [])
    if not isinstance(raw, list) or not all(isinstance(a, dict) for a in raw):
        raise ctx.error("earth.prisms", "expected an array of tables ([[earth.prisms]] with "
                        "lat_deg, lon_deg, east, north, top, bottom, density)")
    for i, a in enumerate(raw):
        prisms.append(_build(gravity.Prism, a, f"earth.prisms[{i}]", ctx))
    gf_kwargs = _kwargs(gravity.GravityField,
                        {k: v for k, v in et.items() if k in gf_fields and k not in ("anomalies", "prisms")},
                        "earth", ctx, skip=("base", "anomalies", "prisms"))
    field = _construct(gravity.GravityField,
                       dict(base=base, anomalies=tuple(anomalies), prisms=tuple(prisms), **gf_kwargs),
                       "earth", ctx)

    # [gradiometer], its instrument preset, [gradiometer.errors] and [gradiometer.spec]
    gt = _table(doc, "gradiometer", ctx, required=False)
    grad = _gradiometer(gt, ctx, text)

    initial = _build(InitialErrors, _table(doc, "initial_errors", ctx, False),
                     "initial_errors", ctx)
    expect = _build(Expect, _table(doc, "expect", ctx, False), "expect", ctx)
    for key, bound in expect.bounds().items():
        if bound <= 0:
            raise ctx.error(f"expect.{key}", f"expected a positive bound, got {bound}")

    problem = _physical_problem(trajectory, field, run.duration)
    if problem:
        raise ctx.error(*problem)

    from ggins.nav.aiding import Aiding
    aiding = _build(Aiding, _table(doc, "aiding", ctx, False), "aiding", ctx) \
        if "aiding" in doc else None

    if name is None:
        name = Path(source).stem if source and not source.startswith("<") else "scenario"
    return Scenario(name=name, description=description_of(text), source=source, text=text,
                    trajectory=trajectory, field=field, gradiometer=grad,
                    duration=run.duration, step=run.step,
                    record_interval=run.record_interval,
                    initial_errors=initial, expect=expect, written=run, aiding=aiding,
                    instrument=gt.get("instrument", ""))


# --------------------------------------------------------------------------- #
# The gradiometer and its instrument.
# --------------------------------------------------------------------------- #

_GRADIOMETER_KEYS = ("L", "instrument", "errors", "spec")


def _line_of(text: str, table: str, key: str) -> str:
    """"line N, column C: " of ``key =`` in ``[table]`` of a TOML text, or "" (a key
    written another way, or a value from a default)."""
    current = ""
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if s.startswith("[") and not s.startswith("[["):
            current = s.strip("[]").strip()
        elif current == table:
            stripped = line.lstrip()
            if stripped.split("=", 1)[0].strip() == key and "=" in stripped:
                return f"line {n}, column {len(line) - len(stripped) + 1}: "
    return ""


class _Origin:
    """Where a table of the instrument comes from: its file's context, text and the
    table's name there (for messages with line and column)."""

    def __init__(self, ctx: _Ctx, text: str, table: str, prefix: str):
        self.ctx, self.text, self.table, self.prefix = ctx, text, table, prefix

    def error(self, key: str, message: str) -> ScenarioError:
        where = _line_of(self.text, self.table, key.split("[")[0])
        return self.ctx.error(f"{where}{self.prefix}.{key}", message)


def instruments_dir() -> Path:
    """The shipped instrument presets: scenarios/instruments/<name>.toml."""
    return shipped_dir() / "instruments"


def instrument_presets() -> dict[str, str]:
    """Shipped instrument presets: {name: one-line description}, sorted by name."""
    folder = instruments_dir()
    if not folder.is_dir():
        return {}
    return {p.stem: description_of(p.read_text(encoding="utf-8"))
            for p in sorted(folder.glob("*.toml"))}


def _unknown_preset(name: Any, where: str) -> str:
    names = list(instrument_presets())
    return (f"{where}: unknown instrument preset {name!r}"
            f"{_did_you_mean(str(name), names, 0.5)} (shipped: {', '.join(names)}; "
            "see 'ggins instrument')")


def _preset_tables(name: str) -> list[tuple[dict, _Origin]]:
    """[errors] and [spec] of a preset, each with its origin."""
    path = instruments_dir() / f"{name}.toml"
    text = path.read_text(encoding="utf-8")
    ctx = _Ctx(f"instruments/{name}.toml")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ctx.error("", f"not valid TOML: {exc}") from None
    for key in doc:
        if key not in ("errors", "spec"):
            raise _unknown_key(key, ["errors", "spec"], key, ctx)
    return [(_table(doc, t, ctx, False), _Origin(ctx, text, t, t)) for t in ("errors", "spec")]


def _set_instrument(text: str, name: str) -> str:
    """The TOML text with ``instrument = "name"`` as the first key of [gradiometer]."""
    lines, out, inside, done = text.splitlines(), [], False, False
    for line in lines:
        s = line.strip()
        if s.startswith("["):
            inside = s.split("#", 1)[0].strip() == "[gradiometer]"
            out.append(line)
            if inside:
                out.append(f'instrument = "{name}"')
                done = True
            continue
        if inside and s.split("=", 1)[0].strip() == "instrument":
            continue
        out.append(line)
    if not done:
        out += ["", "[gradiometer]", f'instrument = "{name}"']
    return "\n".join(out) + "\n"


def _gradiometer(gt: dict, ctx: _Ctx, text: str) -> Any:
    """Gradiometer of a [gradiometer] table: its preset's [errors] and [spec], then the
    scenario's [gradiometer.errors] and [gradiometer.spec] over them (key by key). A
    noise term may be in either table of one file, not in both."""
    from ggins.physics import gradiometer, instrument as ins
    for key in gt:
        if key not in _GRADIOMETER_KEYS:
            raise _unknown_key(key, list(_GRADIOMETER_KEYS), f"gradiometer.{key}", ctx)
    tables = []
    name = gt.get("instrument")
    if name is not None:
        if not isinstance(name, str) or name not in instrument_presets():
            where = f"{ctx.source}: {_line_of(text, 'gradiometer', 'instrument')}"
            raise ScenarioError(_unknown_preset(name, where + "gradiometer.instrument"))
        tables += _preset_tables(name)
    for t in ("errors", "spec"):
        value = gt.get(t, {})
        if not isinstance(value, dict):
            raise ctx.error(f"gradiometer.{t}", f"expected a table [gradiometer.{t}], got "
                            f"{_toml_type(value)}")
        tables.append((value, _Origin(ctx, text, f"gradiometer.{t}", f"gradiometer.{t}")))

    errors: dict[str, tuple[Any, _Origin]] = {}     # key -> (value, origin)
    spec: dict[str, tuple[Any, _Origin]] = {}
    spec_keys = [f.name for f in dataclasses.fields(ins.InstrumentSpec)]
    error_keys = [f.name for f in dataclasses.fields(ins.InstrumentErrors) if f.name != "spec"]
    for (errors_t, errors_o), (spec_t, spec_o) in (tables[i:i + 2] for i in range(0, len(tables), 2)):
        for key in errors_t:
            if key not in error_keys:
                raise _unknown_key(key, error_keys, f"{errors_o.prefix}.{key}", errors_o.ctx)
            errors[key] = (errors_t[key], errors_o)
        for key in spec_t:
            if key in ins.NOISE_TERMS or key == "flicker_band":
                if key in errors_t:
                    raise spec_o.error(key, f"given in [{errors_o.table}] too: give a noise "
                                       "term once")
                errors[key] = (spec_t[key], spec_o)
            elif key in spec_keys:
                spec[key] = (spec_t[key], spec_o)
            else:
                raise _unknown_key(key, [*spec_keys, *ins.NOISE_TERMS, "flicker_band"],
                                   f"{spec_o.prefix}.{key}", spec_o.ctx)

    hints = _hints(ins.InstrumentErrors)
    fields = {f.name: f for f in dataclasses.fields(ins.InstrumentErrors)}
    kwargs = {k: _convert(v, _field_type(fields[k], hints), f"{o.prefix}.{k}", o.ctx)
              for k, (v, o) in errors.items()}
    spec_kwargs = {k: _convert(v, float, f"{o.prefix}.{k}", o.ctx) for k, (v, o) in spec.items()}
    try:
        spec_value = ins.InstrumentSpec(**spec_kwargs)
    except ValueError as exc:
        key = str(exc).split()[1]
        raise spec[key][1].error(key, str(exc)) from None
    try:
        e = ins.InstrumentErrors(**kwargs, spec=spec_value)
    except ValueError as exc:
        key = str(exc).replace(":", " ").split()[0]
        origin = errors[key][1] if key in errors else tables[-2][1]
        raise origin.error(key, str(exc).removeprefix(f"{key}: ")) from None
    L = _convert(gt.get("L", gradiometer.Gradiometer.L), float, "gradiometer.L", ctx)
    return _construct(gradiometer.Gradiometer, dict(L=L, errors=e), "gradiometer", ctx)


def _physical_problem(trajectory, field, duration: float) -> tuple[str, str] | None:
    """(dotted key, why) for the first value out of its physical range, or None:
    latitudes within ±90°, anomaly depths > 0, a built-in trajectory finite and above
    the floor GGSensor refuses below (:func:`_trajectory_problem`)."""
    tables = [("trajectory", trajectory)] + [(f"earth.anomalies[{i}]", a)
                                             for i, a in enumerate(field.anomalies)] \
        + [(f"earth.prisms[{i}]", p) for i, p in enumerate(field.prisms)]
    for path, obj in tables:
        if not dataclasses.is_dataclass(obj):
            continue
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if f.name.startswith("lat") and f.name.endswith("_deg") and not abs(value) <= 90:
                return f"{path}.{f.name}", f"{value:g}°: a latitude is within ±90°"
    for i, a in enumerate(field.anomalies):
        if not a.depth > 0:
            return (f"earth.anomalies[{i}].depth", f"{a.depth:g} m: the depth of a buried "
                    "mass below the reference surface is > 0")
    return _trajectory_problem(trajectory, field, duration)


def _trajectory_problem(trajectory, field, duration: float) -> tuple[str, str] | None:
    """(dotted key, why) when a built-in trajectory is not finite, or goes below
    ``ggins.physics.sensor.MIN_HEIGHT``, at one of _CHECK_TIMES times over [0, duration];
    None otherwise, and for a recording or a vehicle FMU (GGSensor checks those)."""
    import numpy as np

    from ggins.physics.sensor import MIN_HEIGHT
    if not any(trajectory is not None and isinstance(trajectory, k)
               for k in trajectory_kinds().values()) or not hasattr(trajectory, "path"):
        return None
    t = np.linspace(0.0, duration, _CHECK_TIMES)
    with np.errstate(all="ignore"):
        try:
            rates = trajectory.motion(t, 0.0)
            motion = trajectory.motion(t, field.omega_e)
        except (ValueError, ArithmeticError):
            rates = motion = None
    heights = [f.name for f in dataclasses.fields(trajectory) if f.name in ("h0", "h")]
    table = f"trajectory.{heights[0]}" if heights else "trajectory"
    for m, blame in ((rates, "trajectory"), (motion, "earth.omega_e")):
        bad = None if m is None else next(
            (i for i in range(len(t)) if not all(np.isfinite(a[i]).all() for a in m)), None)
        if m is None or bad is not None:
            when = "" if m is None else f" at t = {t[bad]:g} s"
            return blame, (f"the motion is not finite{when}: speeds and rates (and the "
                           "Earth rate) must keep the trajectory finite")
    for i, r in enumerate(motion.r_e):
        try:
            h = field.base.height(*map(float, r))
        except (ValueError, ArithmeticError):
            h = math.nan
        if not h >= MIN_HEIGHT:
            return table, (f"at t = {t[i]:g} s the trajectory is {h:.6g} m above the "
                           f"reference surface: inside the Earth, below {MIN_HEIGHT:g} m "
                           "(ggins.physics.sensor.MIN_HEIGHT)")
    return None


def shipped_dir() -> Path:
    """The shipped scenarios folder: package data when installed (or bundled in
    an FMU), else the source checkout's top-level scenarios/."""
    try:
        p = Path(str(importlib.resources.files("ggins.scenarios")))
        if p.is_dir():
            return p
    except (ModuleNotFoundError, TypeError):
        pass
    return Path(__file__).resolve().parent.parent / "scenarios"


def shipped() -> dict[str, str]:
    """Shipped scenarios: {name: one-line description}, sorted by name."""
    out = {}
    for entry in sorted(shipped_dir().iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            out[entry.name[:-5]] = description_of(entry.read_text(encoding="utf-8"))
    return out


def read_text(path: Path) -> str:
    """The text of a scenario file: a regular file of at most MAX_FILE_BYTES, UTF-8
    (a byte-order mark is dropped by :func:`loads`). The message names the file, never
    its contents."""
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(f"{path}: {size} bytes, more than a scenario file has (at "
                                f"most {MAX_FILE_BYTES} bytes)")
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror or exc}") from None


def load(name_or_path: str | Path | None = None) -> Scenario:
    """Load a scenario by shipped name (``flight``) or by file path.

    None loads :data:`DEFAULT_SCENARIO`. An existing file path wins over a
    shipped name. Anything with a folder in it (``../x/missing.toml``) is a path
    only, and a missing one is reported as a missing file.
    """
    if name_or_path is None:
        name_or_path = DEFAULT_SCENARIO
    p = Path(name_or_path)
    if p.is_file():
        return loads(read_text(p), source=str(p), name=p.stem)
    if p.exists() and not p.is_dir():
        raise ScenarioError(f"{p}: not a regular file (a device, a FIFO or a socket): a "
                            "scenario is a .toml file")
    names = list(shipped())
    key = p.name[:-5] if p.name.endswith(".toml") else p.name
    entry = shipped_dir() / f"{key}.toml"
    if p.parent == Path(".") and entry.is_file():
        return loads(entry.read_text(encoding="utf-8"), source=f"{key}.toml", name=key)
    listing = f"(shipped: {', '.join(names)}; see 'ggins scenarios')"
    if p.is_dir():
        inside = sorted(q.name for q in p.glob("*.toml"))
        return_hint = (f"name a file in it ({', '.join(str(p / n) for n in inside[:3])}"
                       f"{', ...' if len(inside) > 3 else ''}) or a shipped scenario"
                       if inside else "name a scenario file or a shipped scenario")
        raise ScenarioError(f"{p}: a folder, not a scenario: {return_hint} {listing}; "
                            "to list the shipped scenarios: ggins scenarios")
    if p.parent != Path("."):
        raise ScenarioError(f"{p}: no such file (looked for {p.resolve()})")
    raise ScenarioError(f"{name_or_path}: no such scenario file here, nor a shipped "
                        f"scenario of that name{_did_you_mean(key, names, 0.5)} {listing}")
