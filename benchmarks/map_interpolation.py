"""The gradient map's interpolation error on the rough region (docs/mapnav.md).

    python -m benchmarks.map_interpolation             # 1000, 500 and 250 m grids
    python -m benchmarks.map_interpolation 500         # some spacings [m]

``rough_field(45, 10)`` (buried masses and prisms) is sampled on a 40 km square at
heights 950 and 1050 m; ``GradientMap.anomaly`` at 300 random points inside is compared
with the field itself.
"""
from __future__ import annotations

import sys

import numpy as np

from ggins.physics import gradient_map as gm


def main(argv):
    spacings = [float(a) for a in argv] or [1000.0, 500.0, 250.0]
    E = gm.EOTVOS
    field = gm.rough_field(45.0, 10.0)
    rng = np.random.default_rng(1)
    n = 300
    pts = np.column_stack([np.radians(45 + rng.uniform(-0.12, 0.12, n)),
                           np.radians(10 + rng.uniform(-0.17, 0.17, n)), rng.uniform(950, 1050, n)])
    truth = field.anomaly(pts[:, 0], pts[:, 1], pts[:, 2])
    print(f"rough field at the {n} points: |ΔT| max {np.abs(truth).max() / E:.1f} E, "
          f"RMS {np.sqrt((truth**2).mean()) / E:.1f} E")
    print("| spacing | max error | RMS error |\n|---|---|---|")
    for spacing in spacings:
        lat, lon = gm.grid(45.0, 10.0, 40000.0, spacing)
        gmap = gm.sample(field, lat, lon, [950.0, 1050.0])
        err = np.abs(np.array([gmap.anomaly(*p)[0] for p in pts]) - truth)
        print(f"| {spacing:.0f} m | {err.max() / E:.4f} E | {np.sqrt((err**2).mean()) / E:.4f} E |")


if __name__ == "__main__":
    main(sys.argv[1:])
