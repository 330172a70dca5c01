"""Every example in README.md runs as written and prints what the README says (issues 14 and 25).

The README's fenced ``bash`` and ``python`` blocks are parsed. Each ``bash`` block is one test: its
commands run one after the other in one temporary folder holding a copy of ``notebooks/`` and a
link to ``.venv`` (so relative paths work, a later command sees what an earlier one wrote, and
nothing is written into the repository), with ``$SHIMMYLIB_RESULTS`` pointing there too. Each
``python`` block is one test, run as a script of its own. A block followed (after at most one
sentence ending in ":") by a ``text`` block promises that output: the test compares what the
commands print on stdout (the temporary folder's path written as the README's ``/your/clone``)
with it, line by line, words exactly and each number to within half a unit of its last printed
digit (so ``0.3358`` matches 0.33581, and ``-0.0000`` matches ``0.0000``).

Two substitutions keep the commands cheap, and are the only changes made to a command:

* ``-p quality paper`` (the paper-resolution example) runs as ``-p quality test``: the same command
  and code path at the fast resolution (the paper resolution takes hours);
* a ``shimmylib sweep`` that sets no ``quality`` gets ``-p quality test`` added, for the same reason.

Not run: the ``make book`` / ``make test`` lines (they are the build itself; ``make env`` runs, in
the repository, where the environment is already set up), the commands that check the built book
(they need ``make book`` first; the browser test checks a small book) and commands with a
placeholder (``...``, or an upper-case name such as ``HOST``); a block with nothing to run is
skipped with their reasons.
"""

from __future__ import annotations

import json
import math
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).parent.parent
README = ROOT / "README.md"
FENCE = re.compile(r"^```(\w+)\n(.*?)^```\n", re.DOTALL | re.MULTILINE)
#: How the README writes the path of the clone in a promised output.
CLONE = "/your/clone"
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")

#: What each chapter records at any parameters (issue 21, item 7): the values a sweep collects.
SWEEP_VALUES = {
    "03_nltva_tuning": [f"wheel alone: {q}" for q in ("v_min", "v_max", "unstable measure")]
    + [f"{objective} optimum: {q}" for objective in ("v_max", "v_min", "width")
       for q in ("value", "k_a", "c_a", "gamma", "zeta_a", "kind", "on_edge", "v_min", "v_max",
                 "unstable measure")],
}


def examples(language: str) -> list[tuple[str, str | None]]:
    """``(body, promised output or None)`` of the README's fenced blocks in ``language``, in order."""
    text = README.read_text(encoding="utf-8")
    found = list(FENCE.finditer(text))
    out = []
    for i, m in enumerate(found):
        if m.group(1) != language:
            continue
        after = found[i + 1] if i + 1 < len(found) else None
        between = text[m.end():after.start()].strip() if after else ""
        # an example's output: the next block, if it is text and at most one sentence ending in ":"
        # introduces it
        promised = (after is not None and after.group(1) == "text"
                    and (not between or (between.endswith(":") and "\n\n" not in between)))
        out.append((m.group(2), after.group(2) if promised else None))
    return out


def blocks(language: str) -> list[str]:
    """The bodies of the README's fenced blocks in ``language``, in order."""
    return [body for body, _ in examples(language)]


def commands(block: str) -> list[str]:
    """The commands of a shell block: continuation lines joined, comments and blank lines dropped."""
    out = []
    for line in re.sub(r"\\\n\s*", " ", block).splitlines():
        line = re.sub(r"\s+#.*$", "", line).strip()
        if line and not line.startswith("#"):
            out.append(line)
    return out


def plan(command: str) -> tuple[str, str]:
    """``("run", command as run)``, ``("repo", command)`` for one that runs in the repository itself
    (``make env``), or ``("skip", reason)`` for a command this test does not run."""
    if command == "make env":
        return "repo", command
    if command.startswith("make "):
        return "skip", f"the build entry point itself, not an example: {command}"
    if "_build/html" in command:
        return "skip", f"needs the book that `make book` builds (run after it): {command}"
    if "..." in command.split() or re.search(r"\b[A-Z]{3,}\b", command):
        return "skip", f"has a placeholder, not a runnable command: {command}"
    command = command.replace("-p quality paper", "-p quality test")
    if " -m shimmylib sweep " in command and "-p quality" not in command:
        command = command.replace(" -p ", " -p quality test -p ", 1)
    return "run", command


def same_output(printed: str, promised: str) -> bool:
    """Whether ``printed`` says what ``promised`` says: the same lines and words, and numbers equal
    to within half a unit of the promised number's last digit.

    >>> same_output("LIM 0.33581, mu = -0.0000\\n", "LIM 0.3358, mu = 0.0000\\n")
    True
    >>> same_output("LIM 0.3366\\n", "LIM 0.3358\\n"), same_output("a\\nb\\n", "a\\n")
    (False, False)
    """
    got, want = printed.strip().splitlines(), promised.strip().splitlines()
    if len(got) != len(want):
        return False
    for g, w in zip(got, want):
        g_numbers, w_numbers = NUMBER.findall(g), NUMBER.findall(w)
        if NUMBER.sub("#", g) != NUMBER.sub("#", w) or len(g_numbers) != len(w_numbers):
            return False
        for a, b in zip(g_numbers, w_numbers):
            digits = len(b.split(".")[1]) if "." in b and "e" not in b.lower() else 0
            if not math.isclose(float(a), float(b), abs_tol=0.5 * 10.0**-digits * (1 + 1e-9)):
                return False
    return True


def _shell_params():
    out = []
    for i, (block, promised) in enumerate(examples("bash")):
        planned = [plan(c) for c in commands(block)]
        skipped = [what for action, what in planned if action == "skip"]
        runnable = [(action, what) for action, what in planned if action != "skip"]
        marks = [] if runnable else [pytest.mark.skip(reason="; ".join(skipped))]
        out.append(pytest.param(runnable, promised, id=f"bash{i}", marks=marks))
    return out


@pytest.fixture
def workdir(tmp_path):
    shutil.copytree(ROOT / "notebooks", tmp_path / "notebooks")
    (tmp_path / ".venv").symlink_to(ROOT / ".venv")
    return tmp_path


def test_the_readme_has_examples_of_each_kind():
    runnable = [c for block in blocks("bash") for c in commands(block) if plan(c)[0] != "skip"]
    assert any("nbrun execute" in c for c in runnable) and any("shimmylib sweep" in c for c in runnable)
    assert any("shimmylib collect" in c for c in runnable) and "make env" in runnable
    assert blocks("python"), "the README's library example is gone"
    # every library example says what it prints
    assert all(promised for _, promised in examples("python"))


def test_plan_substitutes_only_the_quality():
    assert plan("python -m shimmylib sweep nb.ipynb -p e 1 --out o")[1] == \
        "python -m shimmylib sweep nb.ipynb -p quality test -p e 1 --out o"
    assert plan("x nbrun execute a b -p quality paper")[1] == "x nbrun execute a b -p quality test"
    assert plan("make test")[0] == "skip" and plan("python -m shimmylib sweep ... --scheduler tcp://H:1")[0] == "skip"
    assert plan("make env") == ("repo", "make env")


def test_examples_find_the_promised_output():
    (_, promised), *_ = [e for e in examples("bash") if "shimmylib sweep" in e[0]]
    assert promised and "0 failed" in promised
    assert examples("bash")[0][1] is None  # `make book` / `make test` promise nothing


@pytest.mark.parametrize(("runnable", "promised"), _shell_params())
def test_shell_example_runs(runnable, promised, workdir):
    env = {**os.environ, "SHIMMYLIB_RESULTS": str(workdir / "results"), "PYDEVD_DISABLE_FILE_VALIDATION": "1"}
    printed = ""
    for action, command in runnable:
        if action == "repo" and subprocess.run(["make", "-q", "env"], cwd=ROOT).returncode != 0:
            pytest.skip("`make env` would set up the environment again here (it is not up to date); "
                        "`make test` runs it first")
        result = subprocess.run(command, shell=True, cwd=ROOT if action == "repo" else workdir, env=env,
                                capture_output=True, text=True, timeout=3600)
        assert result.returncode == 0, f"{command}\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
        assert "without encryption" not in result.stderr, f"{command}: the kernel's TCP warning is printed"
        if action == "run":
            printed += result.stdout.replace(str(workdir), CLONE)
        if " -m shimmylib sweep " in command:
            _check_sweep(command, workdir)
    if promised is not None:
        assert same_output(printed, promised), f"printed:\n{printed}\nthe README says:\n{promised}"


def _check_sweep(command: str, workdir: Path) -> None:
    """The sweep's ``results.csv`` has one row per grid point with each value its notebook records at
    any parameters (:data:`SWEEP_VALUES`), and these values are consistent."""
    words = shlex.split(command)
    notebook = Path(next(w for w in words if w.endswith(".ipynb"))).stem
    # -p NAME VALUE ...: the values run to the next option (-p or --name; a value may be negative)
    groups = " ".join(words).split(" -p ")[1:]
    n_points = math.prod(len(g.split(" --")[0].split()) - 1 for g in groups)
    values = pd.read_csv(workdir / words[words.index("--out") + 1] / "results.csv").set_index("point")
    assert len(values) == n_points, values.index.tolist()
    missing = sorted(set(SWEEP_VALUES.get(notebook, [])) - set(values.columns))
    assert not missing and values[SWEEP_VALUES.get(notebook, [])].notna().all().all(), missing
    if notebook == "03_nltva_tuning":
        for objective in ("v_max", "v_min"):  # the optimum's value is its unstable set's end
            assert (values[f"{objective} optimum: value"].astype(float)
                    == values[f"{objective} optimum: {objective}"].astype(float)).all()
        assert values["v_max optimum: k_a"].nunique() == n_points  # each point its own optimum


@pytest.mark.parametrize(("source", "promised"), [pytest.param(*e, id=f"python{i}")
                                                  for i, e in enumerate(examples("python"))])
def test_python_example_prints_what_the_readme_says(source, promised, tmp_path):
    script = tmp_path / "readme_example.py"
    own_model = "cycles_from_hopf" in source
    # the "Your own model" example: its variables at full precision, for the exact answers below
    probe = "\nimport json\njson.dump([hopf.u[-1], fold.u[-1], lim.radius], open('exact.json', 'w'))\n"
    script.write_text(source + (probe if own_model else ""), encoding="utf-8")
    result = subprocess.run([sys.executable, str(script)], cwd=tmp_path,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    assert same_output(result.stdout, promised), f"printed:\n{result.stdout}\nthe README says:\n{promised}"
    if own_model:
        # its exact answers are mu = 0, mu = -1/4 and the unstable cycle's radius at mu = -0.1, from
        # mu + r^2 - r^4 = 0 (the LIM estimate is the distance of a non-returning point: not below it)
        hopf, fold, lim = json.loads((tmp_path / "exact.json").read_text())
        radius = ((1 - (1 + 4 * -0.1) ** 0.5) / 2) ** 0.5
        assert abs(hopf) < 1e-8 and abs(fold + 0.25) < 1e-6
        assert radius * (1 - 1e-3) <= lim <= radius * 1.02


def test_ci_runs_the_readmes_test_command():
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()
          if line.strip() and not line.lstrip().startswith("#")]
    readme = [c for block in blocks("bash") for c in commands(block)]
    assert ci[-1] == "make test" and "make test" in readme
    assert not any(line.startswith(("make ", "pytest", "python")) for line in ci[:-1]), ci
