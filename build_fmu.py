"""Build GGNavigator.fmu and GGTruth.fmu: ``python build_fmu.py [--out DIR]``.

DIR defaults to build/fmu (git-ignored). The work is done by ggins.fmubuild.
"""
import sys
from pathlib import Path

if __name__ == "__main__":
    # Run from a source checkout without installing: make ggins importable.
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from ggins.fmubuild import main

    sys.exit(main())
