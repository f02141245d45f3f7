"""From a wheel, not only from a checkout (issues 9, 20): the C sources and the example
vehicle travel as package data.

``python -m build --wheel`` (no setuptools warning), the wheel installed into a fresh
virtual environment, then ``ggins build`` from an empty folder writes the native FMUs
too. Slow (the build fetches its own setuptools); CI runs it as a step of its own.
"""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from ggins.build.cc import find_cc

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_ggins_build_from_an_installed_wheel_writes_the_native_fmus(tmp_path):
    pytest.importorskip("build")
    if find_cc() is None:
        pytest.skip("no C compiler (cc) on PATH: the native FMUs cannot be built")
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    dist = tmp_path / "dist"
    r = subprocess.run([sys.executable, "-m", "build", "--wheel", "--outdir", str(dist),
                        str(REPO)], capture_output=True, text=True, env=env, timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "Deprecat" not in r.stdout + r.stderr, "the wheel builds with a deprecation warning"
    (wheel,) = dist.glob("ggins-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for f in ("ggnav_core.c", "ggnav_core.h", "ggnav_fmu.c", "ggfmu.h", "ggfmu.c",
              "ggfmu_state.c", "ggfmu_fmi2.c", "ggfmu_fmi3.c"):
        assert f"ggins/native/{f}" in names, f
    for f in ("vehicle_slave.py", "rigidbody.py", "README.md"):     # the example vehicle
        assert f"ggins/vehicle_example/{f}" in names, f
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    assert "License-Expression: MIT" in zipfile.ZipFile(wheel).read(meta).decode()

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)],
                   check=True, env=env, timeout=300)
    py = venv / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "--no-deps", "--quiet", str(wheel)],
                   check=True, env=env, timeout=300)
    empty = tmp_path / "empty"
    empty.mkdir()
    where = subprocess.run([str(py), "-c", "import ggins; print(ggins.__file__)"], cwd=empty,
                           capture_output=True, text=True, env=env, check=True).stdout
    assert str(venv) in where, f"ggins imported from {where}, not from the wheel"
    r = subprocess.run([str(venv / "bin" / "ggins"), "build"], cwd=empty, capture_output=True,
                       text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    out = empty / "build" / "fmu"
    for rel in ("native/fmi2/GGNavigator.fmu", "native/fmi3/GGNavigator.fmu",
                "native/fmi2/GGNavigator_in.csv", "GGNavigator.fmu", "GGTruth.fmu",
                "GGSystem.fmu", "RigidBodyVehicle.fmu"):
        assert (out / rel).is_file(), rel
    assert "native/fmi2/GGNavigator.fmu" in r.stdout          # "built ..." for each FMU
    # Every shipped scenario runs from the fresh install, the vehicle one included.
    r = subprocess.run([str(venv / "bin" / "ggins"), "run", "vehicle", "--duration", "5",
                        "--no-plot", "--no-progress"], cwd=empty, capture_output=True,
                       text=True, env=env, timeout=600)
    assert r.returncode == 0 and "vehicle: complete" in r.stdout, r.stdout + r.stderr
