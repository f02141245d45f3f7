"""Do two builds of the native FMUs write the same FMU-state blobs?

    python tools/compare_blobs.py OLD NEW [STEPS]

OLD and NEW are output folders of two builds (each holding native/fmi2/<model>.fmu, as
``ggins build`` writes them; build the old one from an older checkout). For every
native model, an instance of each build is initialised with the default parameters and
stepped STEPS times (default 12) on its inputs' start values; after each step its state
is serialized. A blob holds its build id (20 hex digits, which any change of the sources
changes) and a SHA-256 of the rest, so those are set aside: the rest must be the same
bytes. Prints, per model, how many of the blobs are.
"""
from __future__ import annotations

import re
import shutil
import sys
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

MODELS = ("GGNavigator", "GGSensor", "GGAidedNavigator")
BUILD_ID = re.compile(rb"[0-9a-f]{20}")
DIGEST = 32


def blobs(folder, model: str, steps: int) -> list[bytes]:
    """The serialized states of ``model``'s FMI 2.0 FMU in ``folder`` after each step."""
    fmu = Path(folder) / "native" / "fmi2" / f"{model}.fmu"
    md = read_model_description(str(fmu))
    where = extract(str(fmu))
    s = FMU2Slave(guid=md.guid, unzipDirectory=where, modelIdentifier=model,
                  instanceName="compare")
    inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    out = []
    for k in range(steps):
        s.setReal([v.valueReference for v in inputs],
                  [float(v.start or 0.0) for v in inputs])
        s.doStep(k * 0.01, 0.01)
        state = s.getFMUstate()
        out.append(bytes(s.serializeFMUstate(state)))
        s.freeFMUstate(state)
    s.terminate()
    s.freeInstance()
    shutil.rmtree(where, ignore_errors=True)
    return out


def comparable(blob: bytes) -> bytes:
    """The blob without its digest, its build id masked."""
    return BUILD_ID.sub(b"B" * 20, blob[:-DIGEST], count=1)


def main(argv) -> int:
    old, new = argv[:2]
    steps = int(argv[2]) if len(argv) > 2 else 12
    for model in MODELS:
        a, b = blobs(old, model, steps), blobs(new, model, steps)
        same = sum(len(x) == len(y) and comparable(x) == comparable(y) for x, y in zip(a, b))
        print(f"{model}: {same} of {len(a)} blobs the same bytes but for the build id and "
              f"digest ({len(a[-1])} bytes each)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
