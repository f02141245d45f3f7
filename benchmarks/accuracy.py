"""Navigator accuracy with ideal readings: the figures of the README's accuracy table.

    python -m benchmarks.accuracy            # all cases (about 3 minutes)
    python -m benchmarks.accuracy tumbling   # one case

Truth readings from the exact model drive the in-process navigator with FMI
semantics (the reading at t drives the step from t); peaks over the run after the
start-up (the first ORDER reports are extrapolations from fewer samples).
"""
import sys

from ggins.gradiometer import Gradiometer
from ggins.gravity import BuriedMass, GravityField, PointMass, ZonalEarth
from ggins.roundtrip import navigate, peak_errors
from ggins.trajectory import EquatorialCruise, Flight, Stationary, Tumbling
from ggins.truth import Truth

_FIELD = GravityField(ZonalEarth(), (BuriedMass(45.1, 10.1, 8000.0, 5e14),))

#: name -> (trajectory, field, duration [s], step [s])
CASES = {
    "flight_600s": (Flight(), _FIELD, 600.0, 0.01),
    "flight_3600s": (Flight(), _FIELD, 3600.0, 0.01),
    "tumbling_120s": (Tumbling(), _FIELD, 120.0, 0.01),
    "equator_300s": (EquatorialCruise(), GravityField(PointMass(), omega_e=0.0), 300.0, 0.01),
    "stationary_300s": (Stationary(), _FIELD, 300.0, 0.01),
    "flight_300s_h0.04": (Flight(), _FIELD, 300.0, 0.04),
    "flight_300s_h0.02": (Flight(), _FIELD, 300.0, 0.02),
}


def main(names):
    for name in names or CASES:
        trajectory, field, duration, h = CASES[name]
        trip = navigate(Truth(trajectory, field, Gradiometer(), h), duration)
        print(f"{name:20s} " + "  ".join(f"{k} {v:.2g}" for k, v in peak_errors(trip).items())
              + f"  us_per_step {trip.us_per_step:.1f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
