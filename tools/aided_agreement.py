"""The native aided filter against the Python one over a stretch of aided_flight.

    python tools/aided_agreement.py [SECONDS]        # default 600 s (60,000 steps)

Compiles the C core (native/ggnav_core.c, native/ggaided_*.c; no FMU layer), runs it and
ggins.nav.aided side by side on the scenario's readings and aiding, and prints the
largest difference of every output relative to that output's largest magnitude over
the run, and the measurement counts, which must agree after every step (the same
comparison as tests/test_native_aided.py, whose slow test runs the whole 2 h).
"""
from __future__ import annotations

import ctypes
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import test_native_aided as t  # noqa: E402  (the tests' driver of the C core)

from ggins.build import cc as cbuild  # noqa: E402


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    seconds = float(argv[0]) if argv else 600.0
    steps = int(round(seconds / 0.01))
    with tempfile.TemporaryDirectory(prefix="ggins-agree-") as tmp:
        lib = ctypes.CDLL(str(cbuild.compile_shared(
            [t.NATIVE / f for f in t.CORE_FILES], Path(tmp) / "core.so",
            include_dirs=[t.NATIVE])))
        lib.gga_state_size.restype = ctypes.c_size_t
        w0 = time.perf_counter()
        detail = {}
        rel, counts = t.compare_run(lib, steps, detail)
    i = int(np.argmax(rel))
    bias = slice(t.N_OUT - 24, t.N_OUT - 12)           # the estimated biases, then their σ
    over_sigma = (detail["worst"][bias] / detail["sigma"]).max()
    print(f"{steps} steps ({seconds:g} s of aided_flight): largest relative difference "
          f"{rel.max():.3g} ({t.OUTPUTS[i]}); navigation outputs {rel[:19].max():.3g}; "
          f"counts (accepted, refused: baro, gnss_r, gnss_v, star_tracker) {counts}, the "
          f"same after every step; {time.perf_counter() - w0:.0f} s wall")
    print(f"  {t.OUTPUTS[i]}: largest |C - Python| {detail['worst'][i]:.3g}, its largest "
          f"|value| {detail['scale'][i]:.3g}; the bias estimates' largest difference over "
          f"their final 1-sigma {over_sigma:.3g}")
    return 0 if rel.max() <= 1e-9 else 1


if __name__ == "__main__":
    raise SystemExit(main())
