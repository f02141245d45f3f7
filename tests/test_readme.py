"""The README runs: every shell and Python code block, in order, as a user would.

The Quick start's first command comes first; its second command (the test suite,
this very run) is left out. Blocks tagged ``text`` (the synopsis) are not commands.

* ``test_the_readme_runs`` (slow) is the user's session itself: a copy of the
  checkout, a fresh virtual environment, ``pip install -e . && ggins run`` as
  written, then every block as written.
* ``test_the_readme_runs_quickly`` (the default run) does the same in this
  environment with two differences, and only these: ``pip install -e .`` is
  checked instead of run (this checkout is installed), and a ``ggins run`` without
  ``--duration`` is cut to 2 s (the default is 600 s through the FMUs). Every
  other block runs as written.
* ``test_the_readme_accuracy_table_is_what_the_command_prints`` (slow) compares the
  README's accuracy table and order line with ``python -m benchmarks.accuracy``.
"""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
QUICK_START_TEST_COMMAND = "python -m pytest"


def blocks() -> list[tuple[str, str]]:
    """(language, text) of every fenced code block of the README, in order."""
    found = re.findall(r"^```(\w*)\n(.*?)^```", README.read_text(encoding="utf-8"),
                       flags=re.S | re.M)
    return [(lang, text) for lang, text in found]


def test_every_block_says_what_it_is():
    langs = [lang for lang, _ in blocks()]
    assert set(langs) <= {"sh", "python", "text"}, langs
    first = blocks()[0]
    assert first[0] == "sh" and first[1].splitlines()[0] == "pip install -e . && ggins run"
    assert QUICK_START_TEST_COMMAND in first[1].splitlines()[1]


def _commands(shorten: bool):
    """The README's runnable blocks as (language, text), the Quick start's second command
    left out; shortened as described in the module docstring when ``shorten``."""
    out = []
    for i, (lang, text) in enumerate(blocks()):
        if lang == "text":
            continue
        if i == 0:
            text = text.splitlines()[0] + "\n"         # not the test suite itself
            if shorten:
                text = text.replace("pip install -e . && ", "")
        if shorten and lang == "sh":
            text = re.sub(r"^(ggins run\b(?!.*--duration).*)$", r"\1 --duration 2", text,
                          flags=re.M)
        out.append((lang, text))
    return out


def _run_blocks(commands, cwd: Path, bin_dir: Path, timeout: float):
    env = dict(os.environ, MPLBACKEND="Agg", PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    env.pop("PYTHONPATH", None)
    env.pop("GGINS_DEBUG", None)
    for lang, text in commands:
        argv = ["bash", "-e", "-o", "pipefail", "-c", text] if lang == "sh" \
            else [str(bin_dir / "python"), "-"]
        r = subprocess.run(argv, input=None if lang == "sh" else text, cwd=cwd, env=env,
                           capture_output=True, text=True, timeout=timeout)
        assert r.returncode == 0, f"README block failed ({lang}):\n{text}\n--- stdout\n" \
                                  f"{r.stdout[-3000:]}\n--- stderr\n{r.stderr[-3000:]}"
        assert "Traceback" not in r.stderr, r.stderr


def test_the_readme_runs_quickly(tmp_path):
    import ggins
    assert Path(ggins.__file__).resolve().is_relative_to(ROOT)     # pip install -e . holds
    for folder in ("tests", "examples"):   # the bare host and the example vehicle build there
        (tmp_path / folder).symlink_to(ROOT / folder)
    _run_blocks(_commands(shorten=True), tmp_path, Path(sys.executable).parent, 600)
    assert (tmp_path / "runs" / "flight" / "results.json").is_file()
    assert (tmp_path / "build" / "fmu" / "GGSystem.fmu").is_file()


def _copy_checkout(dest: Path) -> Path:
    """The files git tracks, as they are in the working tree (a user's fresh clone)."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for name in filter(None, files):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest


@pytest.mark.slow
def test_the_readme_runs(tmp_path):
    clone = _copy_checkout(tmp_path / "ggins")
    venv = tmp_path / "venv"
    # The system's packages stand in for what pip would download (numpy, fmpy, ...).
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)],
                   check=True)
    _run_blocks(_commands(shorten=False), clone, venv / "bin", 1800)
    assert (clone / "runs" / "flight" / "results.json").is_file()


@pytest.mark.slow
def test_the_readme_accuracy_table_is_what_the_command_prints():
    r = subprocess.run([sys.executable, "-m", "benchmarks.accuracy"], cwd=ROOT,
                       capture_output=True, text=True, timeout=1800, check=True)
    readme = README.read_text(encoding="utf-8")
    for paragraph in r.stdout.strip().split("\n\n"):
        assert paragraph in readme, paragraph
