"""Every example in README.md runs as written (issue 14, item 12).

The README's fenced ``bash`` and ``python`` blocks are parsed; each shell command is one test and
the Python blocks run as one script. Shell commands run in a temporary folder holding a copy of
``notebooks/`` and a link to ``.venv`` (so relative paths work and nothing is written into the
repository), with ``$SHIMMYLIB_RESULTS`` pointing there too. Two substitutions keep them cheap, and
are the only changes made to a command:

* ``-p quality paper`` (the paper-resolution example) runs as ``-p quality test``: the same command
  and code path at the fast resolution (the paper resolution takes hours);
* a ``shimmylib sweep`` that sets no ``quality`` gets ``-p quality test`` added, for the same reason.

Not run: the ``make book`` / ``make test`` lines (they are the build itself), the commands that
check the built book (they need ``make book`` first; the browser test checks a small book) and
commands with a placeholder (``...``, or an upper-case name such as ``HOST``), each listed as a skip with its reason.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
README = ROOT / "README.md"
FENCE = re.compile(r"^```(\w+)\n(.*?)^```", re.DOTALL | re.MULTILINE)


def blocks(language: str) -> list[str]:
    """The bodies of the README's fenced blocks in ``language``, in order."""
    return [body for lang, body in FENCE.findall(README.read_text(encoding="utf-8")) if lang == language]


def commands(block: str) -> list[str]:
    """The commands of a shell block: continuation lines joined, comments and blank lines dropped."""
    out = []
    for line in re.sub(r"\\\n\s*", " ", block).splitlines():
        line = re.sub(r"\s+#.*$", "", line).strip()
        if line and not line.startswith("#"):
            out.append(line)
    return out


def plan(command: str) -> tuple[str, str]:
    """``("run", command as run)``, or ``("skip", reason)`` for a command this test does not run."""
    if command.startswith("make "):
        return "skip", "the build entry point itself (make book / make test), not an example"
    if "_build/html" in command:
        return "skip", f"needs the book that `make book` builds (run after it): {command}"
    if "..." in command.split() or re.search(r"\b[A-Z]{3,}\b", command):
        return "skip", f"has a placeholder, not a runnable command: {command}"
    command = command.replace("-p quality paper", "-p quality test")
    if " -m shimmylib sweep " in command and "-p quality" not in command:
        command = command.replace(" -p ", " -p quality test -p ", 1)
    return "run", command


def _params():
    out = []
    for i, command in enumerate(c for block in blocks("bash") for c in commands(block)):
        action, what = plan(command)
        marks = [pytest.mark.skip(reason=what)] if action == "skip" else []
        out.append(pytest.param(what, id=f"bash{i}", marks=marks))
    return out


@pytest.fixture
def workdir(tmp_path):
    shutil.copytree(ROOT / "notebooks", tmp_path / "notebooks")
    (tmp_path / ".venv").symlink_to(ROOT / ".venv")
    return tmp_path


def test_the_readme_has_examples_of_each_kind():
    runnable = [c for block in blocks("bash") for c in commands(block) if plan(c)[0] == "run"]
    assert any("nbrun execute" in c for c in runnable) and any("shimmylib sweep" in c for c in runnable)
    assert blocks("python"), "the README's library example is gone"


def test_plan_substitutes_only_the_quality():
    assert plan("python -m shimmylib sweep nb.ipynb -p e 1 --out o")[1] == \
        "python -m shimmylib sweep nb.ipynb -p quality test -p e 1 --out o"
    assert plan("x nbrun execute a b -p quality paper")[1] == "x nbrun execute a b -p quality test"
    assert plan("make test")[0] == "skip" and plan("python -m shimmylib sweep ... --scheduler tcp://H:1")[0] == "skip"


@pytest.mark.parametrize("command", _params())
def test_shell_example_runs(command, workdir):
    env = {**os.environ, "SHIMMYLIB_RESULTS": str(workdir / "results"), "PYDEVD_DISABLE_FILE_VALIDATION": "1"}
    result = subprocess.run(command, shell=True, cwd=workdir, env=env, capture_output=True, text=True,
                            timeout=3600)
    assert result.returncode == 0, f"{command}\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    if " -m shimmylib sweep " in command:
        out = workdir / command.split("--out ")[1].split()[0]
        assert "0 failed" in result.stdout and (out / "results.csv").stat().st_size > 0


def test_python_examples_run(tmp_path):
    script = tmp_path / "readme_example.py"
    script.write_text("\n\n".join(blocks("python")), encoding="utf-8")
    result = subprocess.run([sys.executable, str(script)], cwd=tmp_path,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    # the "Your own model" example prints the Hopf point, the fold of cycles and the LIM: its exact
    # answers are mu = 0, mu = -1/4 and the unstable cycle's radius at mu = -0.1, from
    # mu + r^2 - r^4 = 0 (the LIM estimate is the distance of a non-returning point: not below it)
    hopf, fold, lim = map(float, result.stdout.split()[-3:])
    radius = ((1 - (1 + 4 * -0.1) ** 0.5) / 2) ** 0.5
    assert abs(hopf) < 1e-8 and abs(fold + 0.25) < 1e-6
    assert radius * (1 - 1e-3) <= lim <= radius * 1.02
