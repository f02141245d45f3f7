"""A standing mutation check: plant each bug of MUTATIONS, one at a time, in a scratch
copy of the project and run the fast test suite on it. Every one must be caught.

    python tools/mutants.py                  # all of them: the fast suite once each
    python tools/mutants.py --list           # the list, nothing run
    python tools/mutants.py coriolis order-4 # only these
    python tools/mutants.py --first          # stop each run at its first failure
    python tools/mutants.py order-4 --tests tests/test_navigator.py   # a quick look

First the unmutated copy must pass (otherwise every mutation would look caught).
The suite is the fast one without tests/test_mutants.py (whose list check fails in any
mutated copy).
Then, for each mutation, the tool prints whether it was caught and by which tests
(from the run's JUnit report), and at the end a summary. The exit status is 0 only
when the copy passes unmutated and every mutation is caught; 1 when one got through;
2 when the list is stale (a mutation's text is not found exactly once).

Each run gets a fresh copy of the project's files in a temp folder (everything but
.git, virtual environments, build output and caches), laid out as an installed ggins
(scenarios and slave sources inside the package), with the copy first on PYTHONPATH;
the copy is removed afterwards. A run takes as long as the fast suite (about a
minute on 2 cores when the machine is otherwise idle).

Keep the list growing with the code: a mutation is (name, file, old text, new text,
what it breaks). ``optional=True`` marks one whose file may be absent (skipped, and
reported, then); the C core's are. ``tests/test_mutants.py`` checks in the fast suite
that every mutation's text is still found exactly once, and runs the whole check
(slow-marked).
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parent.parent


class Mutation(NamedTuple):
    name: str
    file: str            # path in the project
    old: str             # must occur exactly once in file
    new: str
    description: str
    optional: bool = False


MUTATIONS = [
    Mutation("coriolis", "ggins/nav/navigator.py",
             "gx + 2*we*vy\n        dvy = c10*fx + c11*fy + c12*fz + gy - 2*we*vx",
             "gx - 2*we*vy\n        dvy = c10*fx + c11*fy + c12*fz + gy + 2*we*vx",
             "the sign of the Coriolis term in v̇ (eq. 3)"),
    Mutation("am-weight", "ggins/nav/navigator.py",
             "AM_WEIGHTS = _adams_weights(range(1, 1 - ORDER, -1))  # Adams–Moulton: nodes 1, 0, −1, …\n",
             "AM_WEIGHTS = _adams_weights(range(1, 1 - ORDER, -1))  # Adams–Moulton: nodes 1, 0, −1, …\n"
             "AM_WEIGHTS = (AM_WEIGHTS[0] * 1.0001, *AM_WEIGHTS[1:])\n",
             "the newest Adams–Moulton weight ×1.0001"),
    Mutation("omega2-in-gdot", "ggins/nav/navigator.py",
             "        yx = s11*bx + s12*by + s13*bz + wx*wb - ww*bx\n"
             "        yy = s12*bx + s22*by + s23*bz + wy*wb - ww*by\n"
             "        yz = s13*bx + s23*by + s33*bz + wz*wb - ww*bz\n",
             "        yx = s11*bx + s12*by + s13*bz\n"
             "        yy = s12*bx + s22*by + s23*bz\n"
             "        yz = s13*bx + s23*by + s33*bz\n",
             "Ω² dropped from ġ = G v (eqs. 4, 5, 7)"),
    Mutation("earth-rate-in-gdot", "ggins/nav/navigator.py",
             "                c00*yx + c01*yy + c02*yz + we2*vx,\n"
             "                c10*yx + c11*yy + c12*yz + we2*vy,\n",
             "                c00*yx + c01*yy + c02*yz,\n"
             "                c10*yx + c11*yy + c12*yz,\n",
             "Ω'² (the Earth rate's) dropped from ġ"),
    Mutation("decode-triads", "ggins/physics/gradiometer.py",
             "    f_o = f.mean(axis=-2)\n",
             "    f = f[..., [0, 2, 1, 3, 4, 5], :]\n    f_o = f.mean(axis=-2)\n",
             "triads 2 and 3 swapped in ggins.physics.gradiometer.decode"),
    Mutation("nav-decode-triads", "ggins/nav/navigator.py",
             "        k = 1.0 / self.L\n",
             "        a = (*a[0:3], *a[6:9], *a[3:6], *a[9:18])\n        k = 1.0 / self.L\n",
             "triads 2 and 3 swapped in Navigator._decode"),
    Mutation("nav-eq9-sign", "ggins/nav/navigator.py",
             "0.5 * (m21 - m12), 0.5 * (m02 - m20), 0.5 * (m10 - m01))",
             "0.5 * (m12 - m21), 0.5 * (m20 - m02), 0.5 * (m01 - m10))",
             "the sign of ω̇ in Navigator._decode (eq. 9)"),
    Mutation("order-4", "ggins/nav/navigator.py",
             "ORDER = 6  # Adams order", "ORDER = 4  # Adams order",
             "a fourth-order Adams method instead of the sixth"),
    Mutation("compensation", "ggins/nav/navigator.py",
             "        los.append((a - (s - bb)) + (b - bb))\n",
             "        los.append(0.0)\n",
             "the two-sum compensation of the state update dropped"),
    Mutation("no-finite-guard", "ggins/nav/navigator.py",
             "        if not _finite(update[-1]):\n",
             "        if False:\n",
             "Navigator.step's check of a non-finite result removed"),
    Mutation("set-state-report", "ggins/nav/navigator.py",
             "        (self._k, self._h, self._x, self._lo, self._hist, self._start,\n"
             "         self._report, self._u) = NavigatorState(*state)",
             "        (self._k, self._h, self._x, self._lo, self._hist, self._start,\n"
             "         _, self._u) = NavigatorState(*state)",
             "Navigator.set_state keeps the current report instead of the restored one"),
    Mutation("eq6-wdot-sign", "ggins/physics/gradiometer.py",
             "+ cross(wd, rho) -", "- cross(wd, rho) -",
             "the sign of Ω̇ρ in the readings (eq. 6, truth side)"),
    Mutation("noise-psd", "ggins/physics/instrument.py",
             "return out * (self.noise_psd / np.sqrt(dt))",
             "return out * (self.noise_psd * np.sqrt(2.0 / dt))",
             "reading noise √2 too large for its PSD"),
    Mutation("eq16-sign", "ggins/analysis/errors/eq16.py",
             "    out[..., 8] = g * (-dw[1] / w0**2 * w - da[2] / g",
             "    out[..., 8] = g * (dw[1] / w0**2 * w - da[2] / g",
             "the sign of the constant δω_y term in eq. 16's δg_z"),
    Mutation("linear-coriolis", "ggins/analysis/errors/linear.py",
             "f + g - np.cross(w + we, v),", "f + g - np.cross(w - we, v),",
             "the sign of the Earth rate in the linear model's v̇"),
    Mutation("linear-noise", "ggins/analysis/errors/linear.py",
             "Qu = noise_psd**2 * D @ D.T", "Qu = 2 * noise_psd**2 * D @ D.T",
             "the linear covariance's noise intensity doubled (a √2 PSD error)"),
    Mutation("fmu-refuses-after-discard", "fmu_src/ggnavigator_slave.py",
             "            nav.set_state(saved)\n            return self._discard(current_time, str(exc))\n",
             "            nav.set_state(saved)\n"
             "            self._advance = lambda t, h: self._discard(t, 'refusing everything')\n"
             "            return self._discard(current_time, str(exc))\n",
             "GGNavigator discards every step after its first discard"),
    Mutation("sensor-coriolis", "ggins/physics/trajectory.py",
             "a_e = kin.acc_e + 2.0 * cross(we, kin.v_e)", "a_e = kin.acc_e - 2.0 * cross(we, kin.v_e)",
             "the sign of the Coriolis term from a vehicle's kinematics to the readings (GGSensor, "
             "the truth)"),
    Mutation("state-finite-check", "ggins/fmi/fmustate.py",
             "if kind == \"f\" and f.finite and not all(map(math.isfinite, numbers)):",
             "if False:", "a serialized FMU state may hold non-finite numbers"),
    Mutation("kalman-gain-sign", "ggins/nav/kalman.py",
             "    x = x + product(K, r)\n", "    x = x - product(K, r)\n",
             "the Kalman update moves the estimate away from the measurement"),
    Mutation("kalman-no-gate", "ggins/nav/kalman.py",
             "    if not nis <= limit:                            # NaN fails too",
             "    if nis != nis:", "the χ² gate lets every finite innovation through"),
    Mutation("kalman-simple-form", "ggins/nav/kalman.py",
             "    P = product(IKH, P, IKH.T) + product(K, R, K.T)   # Joseph form",
             "    P = product(IKH, P)                               # Joseph form",
             "the simple form (I − K H) P instead of the Joseph form: an ill-conditioned "
             "update loses its R floor"),
    Mutation("kalman-gate-ndim", "ggins/nav/kalman.py",
             "limit = GATE_THRESHOLDS[len(y)] if gate is None",
             "limit = GATE_THRESHOLDS[y.ndim] if gate is None",
             "every update gated at the 1-dof threshold"),
    Mutation("kalman-predict-asymmetric", "ggins/nav/kalman.py",
             "    return product(Phi, x), 0.5 * (P + P.T)\n", "    return product(Phi, x), P\n",
             "the predicted P not symmetrised"),
    Mutation("aided-quantisation-psd", "ggins/nav/aided.py",
             "self._resolution**2 * h / 12.0)", "self._resolution**2 / (12.0 * h))",
             "the quantisation PSD Δ²/(12 h) instead of Δ² h/12 in the filter's process noise"),
    Mutation("aided-sigma-axes", "ggins/nav/aided.py",
             "np.diag(product(C.T, P[s, s], C))", "np.diag(product(C, P[s, s], C.T))",
             "sigma() resolves the covariance with C P Cᵀ: north, east, down on the wrong axes"),
    Mutation("aiding-star-tracker-slice", "ggins/nav/aiding.py",
             "tuple(r[7:11]), bool(flags[2])", "tuple(r[6:10]), bool(flags[2])",
             "AidingSample.from_values takes the star-tracker quaternion from the wrong slice"),
    # The C core (native/), once it is in the tree.
    Mutation("c-coriolis", "native/ggnav_core.c",
             "gx + 2.0*we*vy;\n    const double dvy = c10*fx + c11*fy + c12*fz + gy - 2.0*we*vx;",
             "gx - 2.0*we*vy;\n    const double dvy = c10*fx + c11*fy + c12*fz + gy + 2.0*we*vx;",
             "the sign of the Coriolis term in the C core's v̇", optional=True),
    Mutation("c-omega2-in-gdot", "native/ggnav_core.c",
             "s13*bz + wx*wb - ww*bx;", "s13*bz;",
             "Ω² dropped from the x component of the C core's ġ", optional=True),
    Mutation("c-state-t0", "native/ggfmu_state.c",
             "    g->t0 = s->t0;\n", "",
             "the native FMU's setFMUstate does not restore the start time t0", optional=True),
]

_IGNORE = shutil.ignore_patterns(".git", ".venv", "venv", "__pycache__", ".pytest_cache",
                                 ".hypothesis", "*.egg-info", "*.fmu")
#: Output folders, left out at the top only (the package has a ``ggins/build``).
_IGNORE_AT_TOP = {"build", "runs"}


#: The data folders an installed ggins holds as packages (pyproject.toml's package-dir);
#: a copy must import all of them from itself, the C sources (ggins.native) too.
_DATA_PACKAGES = (("scenarios", "ggins/scenarios"), ("fmu_src", "ggins/fmu_src"),
                  ("native", "ggins/native"))


def _ignore(root):
    """copytree's ignore for a copy of root."""
    def ignore(folder, names):
        top = _IGNORE_AT_TOP.intersection(names) if Path(folder) == Path(root) else set()
        return set(_IGNORE(folder, names)) | top
    return ignore


def check_list(mutations=MUTATIONS, root=ROOT):
    """Problems with the list against the tree at root: a mutation whose text is not
    found exactly once (its file present), or a required one whose file is absent.
    Returns (problems, absent optional mutations)."""
    problems, absent = [], []
    for m in mutations:
        path = root / m.file
        if not path.is_file():
            if m.optional:
                absent.append(m)
            else:
                problems.append(f"{m.name}: {m.file} does not exist")
            continue
        n = path.read_text(encoding="utf-8").count(m.old)
        if n != 1:
            problems.append(f"{m.name}: its text occurs {n} times in {m.file}, not once")
    return problems, absent


def snapshot(root=ROOT):
    """A plain copy of the project's files at root in a temp folder (its path; the
    caller removes its parent): what every run of one check starts from, so edits made
    while the check runs do not reach it."""
    dest = Path(tempfile.mkdtemp(prefix="ggins-mutant-")) / "project"
    shutil.copytree(root, dest, ignore=_ignore(root))
    return dest


def scratch_copy(mutation=None, root=ROOT):
    """A fresh copy of the project at root in a temp folder, mutated, laid out as an
    installed ggins. Returns its path (the caller removes its parent)."""
    dest = snapshot(root)
    if mutation is not None:
        path = dest / mutation.file
        path.write_text(path.read_text(encoding="utf-8").replace(mutation.old, mutation.new, 1),
                        encoding="utf-8")
    for data, package in _DATA_PACKAGES:
        if (dest / data).is_dir():
            shutil.copytree(dest / data, dest / package, dirs_exist_ok=True)
    return dest


def env_for(copy):
    """The environment of a run on copy: copy first on PYTHONPATH."""
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    env["PYTHONPATH"] = os.pathsep.join([str(copy), *filter(None, [env.get("PYTHONPATH")])])
    return env


def check_imports(copy):
    """Refuse to run a copy whose ggins would be imported from anywhere else."""
    names = ["ggins", *(package.replace("/", ".") for _, package in _DATA_PACKAGES)]
    probe = (f"import {', '.join(names)}\n"
             f"for m in ({', '.join(names)}): print(m.__file__)")
    r = subprocess.run([sys.executable, "-c", probe], cwd=copy, env=env_for(copy),
                       capture_output=True, text=True)
    files = r.stdout.split()
    if r.returncode != 0 or len(files) != len(names) or not all(
            Path(f).resolve().is_relative_to(copy.resolve()) for f in files):
        raise RuntimeError(f"the scratch copy's ggins is not the one imported: {r.stdout}{r.stderr}")


def failed_tests(junit):
    """Node ids of the failed or erroring test cases in a JUnit XML report."""
    out = []
    for case in ET.parse(junit).getroot().iter("testcase"):
        if case.find("failure") is not None or case.find("error") is not None:
            module = case.get("classname", "").replace(".", "/")
            out.append(f"{module}.py::{case.get('name')}")
    return out


def run_suite(copy, first=False, tests=(), timeout=3600):
    """The fast suite (or only the test paths in tests) on copy:
    (passed, failed node ids, seconds, output tail)."""
    check_imports(copy)
    junit = copy.parent / "junit.xml"
    # tests/test_mutants.py is left out: in a mutated copy its check that every
    # mutation's text is still there fails, which would "catch" every mutation.
    cmd = [sys.executable, "-m", "pytest", "-m", "not slow", "-q", "-p", "no:cacheprovider",
           "--ignore=tests/test_mutants.py", f"--junitxml={junit}", *(["-x"] if first else []),
           *tests]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(cmd, cwd=copy, env=env_for(copy), capture_output=True, text=True,
                           timeout=timeout)
    except subprocess.TimeoutExpired:
        return False, ["(the suite did not finish within the timeout)"], time.perf_counter() - t0, ""
    seconds = time.perf_counter() - t0
    tail = "\n".join(r.stdout.splitlines()[-3:])
    failed = failed_tests(junit) if junit.is_file() else []
    if r.returncode != 0 and not failed:
        failed = [f"(pytest exit status {r.returncode} without a failed test: {tail})"]
    return r.returncode == 0, failed, seconds, tail


def _one(mutation, first, tests, root):
    copy = scratch_copy(mutation, root)
    try:
        return run_suite(copy, first, tests)
    finally:
        shutil.rmtree(copy.parent, ignore_errors=True)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("names", nargs="*", help="run only these mutations")
    p.add_argument("--list", action="store_true", help="print the list and stop")
    p.add_argument("--first", action="store_true", help="stop each run at its first failure")
    p.add_argument("--tests", nargs="+", default=[], metavar="PATH",
                   help="run only these tests (pytest paths or node ids) instead of the fast suite")
    args = p.parse_args(argv)

    chosen = [m for m in MUTATIONS if not args.names or m.name in args.names]
    unknown = set(args.names) - {m.name for m in MUTATIONS}
    if unknown:
        p.error(f"unknown mutation(s): {', '.join(sorted(unknown))}")
    if args.list:
        for m in chosen:
            print(f"{m.name:26} {m.file:30} {m.description}")
        return 0
    problems, absent = check_list(chosen)
    if problems:
        print("The mutation list is stale:\n  " + "\n  ".join(problems))
        return 2
    for m in absent:
        print(f"{m.name}: skipped, {m.file} is not in the tree")
    chosen = [m for m in chosen if m not in absent]
    # A terminated check still kills its test run and removes its copies.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    pristine = snapshot()
    try:
        return _check(chosen, absent, args, pristine)
    finally:
        shutil.rmtree(pristine.parent, ignore_errors=True)


def _check(chosen, absent, args, pristine):
    ok, failed, seconds, tail = _one(None, False, args.tests, pristine)
    print(f"unmutated: {'passes' if ok else 'FAILS'} ({seconds:.0f} s; {tail.strip()})", flush=True)
    if not ok:
        print("  failing: " + ", ".join(failed))
        return 1
    missed = []
    for m in chosen:
        ok, failed, seconds, _ = _one(m, args.first, args.tests, pristine)
        if ok:
            missed.append(m.name)
            print(f"{m.name}: MISSED - {m.description} ({seconds:.0f} s)", flush=True)
        else:
            print(f"{m.name}: caught by {len(failed)} test{'s' * (len(failed) != 1)} - "
                  f"{m.description} ({seconds:.0f} s)", flush=True)
            for name in failed:
                print(f"    {name}")
    print(f"{len(chosen) - len(missed)} of {len(chosen)} mutations caught"
          + (f"; missed: {', '.join(missed)}" if missed else "")
          + (f"; {len(absent)} skipped (file absent)" if absent else ""))
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
