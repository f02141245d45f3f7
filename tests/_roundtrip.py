"""Simulate-then-navigate in process: truth readings → Navigator, errors vs truth."""
import numpy as np

from ggins.gradiometer import Gradiometer
from ggins.navigator import ORDER, Navigator
from ggins.rotation import attitude_error
from ggins.truth import Truth


def navigate(trajectory, field, duration, h, gradiometer=None):
    """Run the navigator on the truth's readings with FMI semantics (the reading at
    t_k drives the step t_k → t_k + h). Returns (truth states, nav outputs), both
    (n + 1, 19) at t = 0, h, …, duration."""
    truth = Truth(trajectory, field, gradiometer or Gradiometer(), h)
    n = int(round(duration / h))
    readings, states = truth.sample(np.arange(n + 1) * h)
    s0 = states[0]
    nav = Navigator(0.1 if gradiometer is None else gradiometer.L, field.omega_e,
                    s0[0:3], s0[3:6], s0[6:9], s0[9:12], s0[12:16])
    out = np.empty_like(states)
    out[0] = nav.outputs()
    for k in range(n):
        nav.step(readings[k].tolist(), h)
        out[k + 1] = nav.outputs()
    return states, out


def errors(states, out, skip_start=True):
    """Peak errors per channel; the start-up reports (extrapolations from fewer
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
