"""Compiling the native C sources with the system compiler.

One set of flags for everything: C99, warnings as errors, and no contraction of
a*b + c into a fused multiply-add (``-ffp-contract=off``, never ``-ffast-math``), so
the C core repeats the Python navigator's floating-point operations exactly.
"""
import os
import shutil
import subprocess
from pathlib import Path

CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-pedantic")


def find_cc():
    """Path of the C compiler (``$CC`` if set, else ``cc`` on PATH), or None."""
    return shutil.which(os.environ.get("CC") or "cc")


def compile_shared(sources, output, include_dirs=(), extra_flags=()):
    """Compile C ``sources`` into the shared library ``output`` (a path); returns it.

    Raises RuntimeError with the compiler's messages when compilation fails, or when
    no compiler is found.
    """
    cc = find_cc()
    if cc is None:
        raise RuntimeError("no C compiler (cc) on PATH")
    cmd = [cc, *CFLAGS, "-fPIC", "-shared", *extra_flags,
           *(f"-I{d}" for d in include_dirs), *map(str, sources), "-o", str(output), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{done.stderr}")
    return Path(output)
