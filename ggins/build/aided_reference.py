"""The cross-check reference files of the native GGAidedNavigator (FMI-LS-REF).

Beside ``native/fmi<v>/GGAidedNavigator.fmu``: ``GGAidedNavigator_in.csv`` (the
readings of the default scenario, the aiding of a baro, a GNSS receiver and a star
tracker of ggins.nav.aiding's default sensors on its true state, and their flags),
``GGAidedNavigator_ref.csv`` (the Python aided navigator's navigation outputs and
1-σ on those inputs, from the FMU's default parameters) and ``GGAidedNavigator_ref.opt``,
for the reference run of ggins.build.docs (10 s at 100 Hz). The reference is
ggins.nav.aided itself, in ggins.nav.linalg's fixed order of products (the C's, which
it repeats bit for bit: tests/test_native_aided.py), so a plain ``fmpy simulate`` of the
FMU on the inputs reproduces it to REFERENCE_RELTOL and more.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ggins.build.docs import MAX_CSV_BYTES, REFERENCE_RELTOL, ReferenceRun, _columns, _csv
from ggins.fmi.variables import AIDED_NATIVE, SIGMA_NAMES

MODEL = AIDED_NATIVE.identifier
#: The reference's aiding: the default sensors (ggins.nav.aiding), this noise seed.
AIDING_SEED = 1998


def _defaults(defaults: dict[str, float]) -> dict[str, float]:
    """The FMU's default parameters: the navigator's build defaults, the table's for
    the filter."""
    p = {}
    for s in AIDED_NATIVE.scalars(defaults):
        if s.causality == "parameter":
            p[s.name] = float(s.start)
    return p


def reference_outputs(defaults: dict[str, float], run: ReferenceRun):
    """(aiding reals (n, 11), flags (n, 3), outputs (n, 28)): the aiding of the reference
    run and the Python aided navigator's outputs (OUTPUT_NAMES, then SIGMA_NAMES) on it,
    its products in the fixed order (the C's)."""
    from ggins.fmi.aidingslave import aided_navigator
    from ggins.nav import aiding, linalg

    sensors = aiding.AidingSensors(aiding.Aiding(baro=aiding.Baro(), gnss=aiding.Gnss(),
                                                 star_tracker=aiding.StarTracker(),
                                                 seed=AIDING_SEED), run.step)
    n = len(run.t)
    reals, flags, out = np.zeros((n, 11)), np.zeros((n, 3)), np.zeros((n, 28))
    with linalg.fixed_order():
        nav = aided_navigator(_defaults(defaults), log=lambda msg: None)

        def publish(k):
            y = nav.outputs()
            s = nav.sigma(y[16], y[17])
            out[k] = [*y, *s["r_ned"], *s["v_ned"], *s["att_ned"]]

        publish(0)
        rows = run.readings.tolist()
        for k in range(n):
            sample = sensors.at(k, run.truth[k])
            reals[k], flags[k] = sample.reals(), sample.flags()
            if k + 1 < n:
                nav.step(rows[k], run.step, sample)
                publish(k + 1)
    return reals, flags, out


def reference_files(defaults: dict[str, float], run: ReferenceRun, fmi: int) -> dict[str, str]:
    """{file name: text} of GGAidedNavigator's reference files in FMI ``fmi``."""
    reals, flags, out = reference_outputs(defaults, run)
    model = AIDED_NATIVE
    inputs = [g for g in model.groups if g.causality == "input" and g.type == "Real"]
    booleans = [g for g in model.groups if g.type == "Boolean"]
    wanted = set(model.names("output")[:len(out[0])])
    outputs = [g for g in model.groups if g.causality == "output" and set(g.elements) <= wanted]
    assert [n for g in outputs for n in g.elements] == list(model.names("output")[:19]) + \
        list(SIGMA_NAMES)
    values_in = np.column_stack([run.readings, reals])
    name = (lambda g: g.elements) if fmi == 2 else (lambda g: (g.name,))  # noqa: E731
    in_names = [n for g in (*inputs, *booleans) for n in name(g)]
    out_names = [n for g in outputs for n in name(g)]
    if fmi == 2:
        in_cols = [*values_in.T, *flags.T]
        out_cols = list(out.T)
    else:
        in_cols = [*_columns(inputs, values_in), *flags.T]
        out_cols = _columns(outputs, out)
    files = {
        f"{MODEL}_in.csv": _csv(in_names, run.t, in_cols),
        f"{MODEL}_ref.csv": _csv(out_names, run.t, out_cols),
        f"{MODEL}_ref.opt": "".join(
            f"{key}, {float(value)!r}\n" for key, value in (
                ("StartTime", run.t[0]), ("StopTime", run.t[-1]), ("StepSize", run.step),
                ("RelTol", REFERENCE_RELTOL))),
    }
    for file, text in files.items():
        if len(text.encode()) > MAX_CSV_BYTES:
            raise ValueError(f"{file}: {len(text.encode())} bytes, over the {MAX_CSV_BYTES} "
                             "of FMI-LS-REF; shorten the reference run")
    return files


def write_reference_files(defaults, run: ReferenceRun, folder, fmi: int) -> list[Path]:
    """Write GGAidedNavigator's reference files (FMI ``fmi``) into ``folder``."""
    paths = []
    for file, text in reference_files(defaults, run, fmi).items():
        (Path(folder) / file).write_text(text, encoding="utf-8")
        paths.append(Path(folder) / file)
    return paths
