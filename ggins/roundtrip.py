"""Simulate, then navigate, in process: the truth's readings drive the navigator.

The check every navigation claim rests on: readings computed from exact physics
(``ggins.truth``) go into the navigator with FMI semantics (the reading at t_k
drives the step t_k → t_k + h), and its outputs are compared with the true state.
"""
import time

import numpy as np

from .gradiometer import Gradiometer
from .navigator import ORDER, Navigator
from .rotation import attitude_error
from .truth import Truth


def navigate(trajectory, field, duration, h, gradiometer=None):
    """Truth states and navigator outputs, both (n + 1, 19) in OUTPUT_NAMES order at
    t = 0, h, …, duration [s], and the navigator's cost [µs per step]."""
    gradiometer = gradiometer or Gradiometer()
    truth = Truth(trajectory, field, gradiometer, h)
    n = int(round(duration / h))
    readings, states = truth.sample(np.arange(n + 1) * h)
    s0 = states[0]
    nav = Navigator(gradiometer.L, field.omega_e, s0[0:3], s0[3:6], s0[6:9], s0[9:12], s0[12:16])
    out = np.empty_like(states)
    out[0] = nav.outputs()
    rows = readings.tolist()
    t0 = time.perf_counter()
    for k in range(n):
        nav.step(rows[k], h)
        out[k + 1] = nav.outputs()
    return states, out, (time.perf_counter() - t0) / max(n, 1) * 1e6


def peak_errors(states, out, skip_start=True):
    """Peak error norms per channel (position [m], velocity [m/s], gravity [m/s²],
    rate [rad/s], attitude [rad]); the start-up reports (extrapolations from fewer
    than ORDER samples) are left out when skip_start."""
    if skip_start:
        states, out = states[ORDER:], out[ORDER:]
    e = out - states
    return {
        "position": np.linalg.norm(e[:, 0:3], axis=1).max(),
        "velocity": np.linalg.norm(e[:, 3:6], axis=1).max(),
        "gravity": np.linalg.norm(e[:, 6:9], axis=1).max(),
        "rate": np.linalg.norm(e[:, 9:12], axis=1).max(),
        "attitude": attitude_error(states[:, 12:16], out[:, 12:16]).max(),
    }
