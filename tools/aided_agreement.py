"""The native aided filter against the Python one over a stretch of aided_flight.

    python tools/aided_agreement.py [SECONDS] [--against fixed|blas|python]

SECONDS: default 600 (60,000 steps). ``--against``:

- ``fixed`` (default): the C core (native/ggnav_core.c, native/ggaided_*.c; no FMU layer)
  against ggins.nav.aided with its products in ggins.nav.linalg's fixed order, the order
  of the C: every output and P must be the same bits after every step;
- ``blas``: the C core against ggins.nav.aided with numpy's products (BLAS);
- ``python``: no C: ggins.nav.aided with numpy's products against itself in the fixed
  order, i.e. how far a BLAS-based reference is from the same arithmetic in one order.

Prints the largest difference of every output relative to that output's largest
magnitude over the run, and the measurement counts, which must agree after every step
(the comparison of tests/test_native_aided.py, whose slow test runs the whole 2 h).
Exit status 0 when every output is within 1e-9 (``fixed``: bit for bit).
"""
from __future__ import annotations

import argparse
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

WHAT = {"fixed": "C core vs Python in the fixed order",
        "blas": "C core vs Python with numpy's products",
        "python": "Python, numpy's products vs the fixed order"}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python tools/aided_agreement.py",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("seconds", nargs="?", type=float, default=600.0)
    p.add_argument("--against", choices=tuple(WHAT), default="fixed")
    args = p.parse_args(argv)
    steps = int(round(args.seconds / 0.01))
    exact = args.against == "fixed"
    with tempfile.TemporaryDirectory(prefix="ggins-agree-") as tmp:
        if args.against == "python":
            make = (t.Python, lambda q: t.Python(q, fixed=False))
        else:
            lib = ctypes.CDLL(str(cbuild.compile_shared(
                [t.NATIVE / f for f in t.CORE_FILES], Path(tmp) / "core.so",
                include_dirs=[t.NATIVE])))
            lib.gga_state_size.restype = ctypes.c_size_t
            make = (lambda q: t.Python(q, fixed=exact), lambda q: t.Core(lib, q))
        w0 = time.perf_counter()
        detail = {}
        rel, counts = t.compare_run(make, steps, detail, exact=exact)
    i = int(np.argmax(rel))
    bias = slice(t.N_OUT - 24, t.N_OUT - 12)           # the estimated biases, then their σ
    over_sigma = (detail["worst"][bias] / detail["sigma"]).max()
    same = " every output and P bit for bit after every step;" if exact else ""
    print(f"{WHAT[args.against]}, {steps} steps ({args.seconds:g} s of aided_flight):{same} "
          f"largest relative difference {rel.max():.3g} ({t.OUTPUTS[i]}); navigation "
          f"outputs {rel[:19].max():.3g}; counts (accepted, refused: baro, gnss_r, gnss_v, "
          f"star_tracker) {counts}, the same after every step; "
          f"{time.perf_counter() - w0:.0f} s wall")
    print(f"  {t.OUTPUTS[i]}: largest |difference| {detail['worst'][i]:.3g}, its largest "
          f"|value| {detail['scale'][i]:.3g}; the bias estimates' largest difference over "
          f"their final 1-sigma {over_sigma:.3g}")
    return 0 if (rel.max() == 0.0 if exact else rel.max() <= 1e-9) else 1


if __name__ == "__main__":
    raise SystemExit(main())
