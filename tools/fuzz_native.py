"""Fuzz a native FMU's state reader under ASan, UBSan and LeakSanitizer.

    python tools/fuzz_native.py [N] [MODEL ...]

For each native model (default: all of ggins.build.native.NATIVE_MODELS), builds its
FMI 2.0 FMU and its library with the sanitizers, the bare host tests/bare_host.c for it
(its descriptor tests/bare_host_<prefix>.h) with the same flags, and runs the host's
mode ``fuzz N`` (default 100000): N mutations of a state after 8 steps, each
deserialized. Prints the host's line per model, "fuzz: N mutations, M accepted"; the
exit status is 0 when every model accepted none and no sanitizer spoke.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from ggins import INPUT_NAMES  # noqa: E402
from ggins.build import cc, native  # noqa: E402
from ggins.build import docs as fmudocs  # noqa: E402
from ggins.build.fmus import navigator_defaults  # noqa: E402

SANITIZE = ("-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
            "-fno-sanitize-recover=all")


def inputs(model: str, folder: Path) -> str:
    """The host's INPUTS for ``model``: a READINGS.csv of the reference run (10 s), its
    aiding and flags for the aided navigator; "-" for the sensor (its own motion)."""
    if model == "GGSensor":
        return "-"
    run = fmudocs.reference_run(navigator_defaults())
    columns, names = [run.t, run.readings], ["time", *INPUT_NAMES]
    if model == "GGAidedNavigator":
        from benchmarks.native_aided import _inputs
        from ggins.nav.aiding import AIDING_FLAGS, AIDING_REALS
        _, run, reals, flags = _inputs(float(run.t[-1]))
        columns, names = ([run.t, run.readings, reals, flags],
                          ["time", *INPUT_NAMES, *AIDING_REALS, *AIDING_FLAGS])
    path = folder / "inputs.csv"
    np.savetxt(path, np.column_stack(columns), fmt="%.17g", delimiter=",", comments="",
               header=",".join(f'"{n}"' for n in names))
    return str(path)


def fuzz(model: str, n: int) -> tuple[bool, str]:
    """(passed, the host's fuzz line) for one model."""
    m = native.native_model(model)
    work = Path(tempfile.mkdtemp(prefix=f"ggins-fuzz-{m.prefix}-"))
    try:
        fmu = native.build_native_fmu(2, work, navigator_defaults(), model=model)
        unzipped = work / "fmu"
        zipfile.ZipFile(fmu).extractall(unzipped)
        src = unzipped / "sources"
        cc.compile_shared([src / u for u in native.compilation_units(2, model)],
                          unzipped / native.binary_path(2, model=model), include_dirs=[src],
                          extra_flags=(*native.EXTRA_FLAGS, *SANITIZE))
        flags = ["-pthread", *SANITIZE]
        if m.prefix != "ggnav":
            flags.append(f'-DBARE_HOST_MODEL="bare_host_{m.prefix}.h"')
        host = cc.compile_program([REPO / "tests" / "bare_host.c"], work / "bare_host",
                                  include_dirs=[src], extra_flags=flags)
        r = subprocess.run([str(host), str(unzipped), inputs(model, work), "fuzz", str(n)],
                           capture_output=True, text=True, timeout=7200,
                           env={"PATH": "/usr/bin:/bin", "ASAN_OPTIONS": "detect_leaks=1"})
        line = next((s for s in r.stdout.splitlines() if "fuzz:" in s), r.stderr[-2000:])
        ok = (r.returncode == 0 and ", 0 accepted" in line and "Sanitizer" not in r.stderr
              and "runtime error" not in r.stderr)
        return ok, line
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main(argv) -> int:
    n = int(argv[0]) if argv else 100_000
    models = argv[1:] or list(native.NATIVE_MODELS)
    failed = 0
    for model in models:
        ok, line = fuzz(model, n)
        print(f"{model}: {line}{'' if ok else '  FAILED'}")
        failed += not ok
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
