"""Sweeps and executors: the grid, resuming after an interruption, failures, dask.distributed.

The notebook runs use a tiny notebook written by the ``notebook`` fixture (not a file under
``tests/``, where nbval would collect it): it records ``x_squared = x**2`` and raises for negative
``x``; with ``die=True`` its kernel kills itself in the middle of writing a results file. Each run
starts a kernel (a few seconds). The fault tests (issue 14) check that a failed rerun, a killed point,
a crash between the renames that install a point and a read-only folder lose nothing computed and
are reported by point and path; one test runs the issue's own reproducer on chapter 1.
"""

from __future__ import annotations

import ast
import concurrent.futures
import dataclasses
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import nbformat
import numpy as np
import pandas as pd
import pytest

from shimmylib.analyses.tuning import OptimumKind
from shimmylib.compendium import sweep
from shimmylib.runtime import executors
from shimmylib.runtime.fanout import fan_out

ROOT = Path(__file__).parent.parent
POINT_CODE = """import os
import signal
import time

from shimmylib.compendium.results import Recorder, results_dir

if x < 0:
    raise ValueError(f"x must be non-negative, got {x}")
if die:  # killed in the middle of writing a results file
    with open(results_dir() / "sweep_point.json", "w") as fh:
        fh.write('{"notebook": "sweep_po')
        fh.flush()
        os.kill(os.getpid(), signal.SIGKILL)
if os.environ.get("SWEEP_TEST_SLEEPING"):  # a folder: each point says there that it starts to sleep
    open(os.path.join(os.environ["SWEEP_TEST_SLEEPING"], f"x={x}"), "w").close()
time.sleep(delay)
rec = Recorder("sweep_point")
rec.value("x_squared", x**2)
rec.value("label", label)
rec.value("pair_type", type(pair).__name__)
rec.value("pair_sum", sum(pair))
rec.claim("T", "x squared is x times x", paper=x * x, ours=x**2, rel_tol=1e-12)"""


@pytest.fixture(scope="module")
def notebook(tmp_path_factory) -> Path:
    """A notebook with parameters ``x``, ``delay``, ``label``, ``pair`` and ``die`` that records ``x**2``."""
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    params = nbformat.v4.new_code_cell('x = 1.0\ndelay = 0.0\nlabel = "a"\npair = (0.0, 1.0)\ndie = False')
    params.metadata["tags"] = ["parameters"]
    nb.cells = [nbformat.v4.new_markdown_cell("# Sweep test notebook"), params, nbformat.v4.new_code_cell(POINT_CODE)]
    path = tmp_path_factory.mktemp("notebook") / "sweep_point.ipynb"
    nbformat.write(nb, path)
    return path


def _square(x: float) -> float:
    return x * x


# --------------------------------------------------------------------------- executors
@pytest.mark.parametrize("jobs", [0, -1, 1.5, True])
def test_get_executor_rejects_bad_jobs(jobs):
    with pytest.raises(ValueError, match="jobs"):
        executors.get_executor(jobs, scheduler="local")


def test_get_executor_rejects_bad_kind():
    with pytest.raises(ValueError, match="kind"):
        executors.get_executor(2, scheduler="local", kind="fiber")


def test_get_executor_uses_the_configured_scheduler(monkeypatch):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster:
        monkeypatch.setenv(executors.SCHEDULER_ENV, cluster.scheduler_address)
        ex = executors.get_executor(4)
        try:
            assert isinstance(ex, executors.DaskExecutor)
            assert fan_out(_square, [(1,), (2,), (3,)], executor=ex) == [1, 4, 9]
        finally:
            ex.shutdown()
        with executors.get_executor(2, scheduler="local", kind="thread") as local:
            assert isinstance(local, concurrent.futures.ThreadPoolExecutor)  # "local" overrides it


# --------------------------------------------------------------------------- the grid
def test_parameter_grid_is_the_cartesian_product_last_axis_fastest():
    grid = sweep.parameter_grid({"a": [1, 2], "b": ["x", "y", "z"]})
    assert len(grid) == 6 and grid[0] == {"a": 1, "b": "x"} and grid[1] == {"a": 1, "b": "y"}
    assert grid[-1] == {"a": 2, "b": "z"}


@pytest.mark.parametrize("axes, match", [({}, "at least one"), ({"a": []}, "non-empty"),
                                         ({"a": "12"}, "non-empty"), ({"a": [1, 1]}, "repeats"),
                                         ({"1a": [1]}, "identifier")])
def test_parameter_grid_rejects_bad_axes(axes, match):
    with pytest.raises(ValueError, match=match):
        sweep.parameter_grid(axes)


def test_point_names_are_stable_and_distinct():
    a, b = sweep.point_name({"x": 1, "s": "p q"}), sweep.point_name({"x": 1.0, "s": "p q"})
    assert a == sweep.point_name({"x": 1, "s": "p q"}) and a != b  # 1 and 1.0 are kept apart
    assert "/" not in sweep.point_name({"path": "a/b"}) and " " not in a


def test_unknown_parameter_is_refused_before_anything_runs(tmp_path, notebook):
    with pytest.raises(ValueError, match="no parameter"):
        sweep.run_sweep(notebook, {"x": [1], "y": [2]}, tmp_path / "s", jobs=1, progress=False)
    assert not (tmp_path / "s" / "points").exists()


# --------------------------------------------------------------------------- notebook sweeps
def _cli(notebook: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "shimmylib", "sweep", str(notebook), "-p", "x", "1", "2",
            "-p", "delay", "3.0", "--out", str(out), "--jobs", "1", *extra]


def _ctrl_c_as_in_a_terminal() -> None:
    """Run in the child before exec: SIGINT with its default action and not blocked, as a shell gives
    it. Both are inherited, and a pytest-xdist worker can hold SIGINT ignored (a Python child then
    never raises KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def test_two_point_sweep_interrupted_resumes_and_collects(tmp_path, notebook):
    out, sleeping = tmp_path / "sweep", tmp_path / "sleeping"
    sleeping.mkdir()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "SWEEP_TEST_SLEEPING": str(sleeping)}
    proc = subprocess.Popen(_cli(notebook, out), cwd=tmp_path, env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=_ctrl_c_as_in_a_terminal)
    first = out / "points" / sweep.point_name({"x": 1, "delay": 3.0})
    second = out / "points" / sweep.point_name({"x": 2, "delay": 3.0})
    deadline = time.monotonic() + 120
    # the second point's kernel can take seconds to start on a loaded machine: wait until it sleeps
    while not ((first / "point.json").exists() and (sleeping / "x=2").exists()):
        assert proc.poll() is None, proc.stdout.read()
        assert time.monotonic() < deadline, "the second point did not start sleeping in 120 s"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C while the second point sleeps
    output, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, output
    assert not (second / "point.json").exists() and not (second / "notebook.ipynb").exists()
    stamp = (first / "point.json").stat().st_mtime_ns

    resumed = subprocess.run(_cli(notebook, out), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=180)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert "1 run, 1 already done, 0 failed" in resumed.stdout
    assert (first / "point.json").stat().st_mtime_ns == stamp  # skipped, not rerun
    assert json.loads((second / "point.json").read_text())["parameters"] == {"x": 2, "delay": 3.0}

    points, table, ds = sweep.collect(out)
    squares = table[(table.kind == "value") & (table.name == "x_squared")].set_index("x")["value"]
    assert squares.to_dict() == {1: 1, 2: 4}
    np.testing.assert_array_equal(ds["x_squared"].values, [1.0, 4.0])
    assert ds["done"].all() and float(ds["delay"]) == 3.0
    assert (out / "records.csv").read_text().count("x_squared") == 2
    # results.csv: one row per point, one column per recorded value
    wide = pd.read_csv(out / "results.csv")
    assert len(wide) == 2 and wide.set_index("x")["x_squared"].to_dict() == {1: 1, 2: 4}
    assert points.set_index("x")["x_squared"].to_dict() == {1: 1, 2: 4}


def test_same_sweep_on_a_local_cluster_reports_a_failure_and_goes_on(tmp_path, capsys, notebook):
    distributed = pytest.importorskip("distributed")
    axes = {"x": [2.0, -1.0, 3.0], "label": ["dask"]}
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        report = sweep.run_sweep(notebook, axes, tmp_path / "s", scheduler=cluster, progress=False)
    assert [p.status for p in report.points] == ["done", "failed", "done"]
    bad = report.failed[0]
    assert "ValueError: x must be non-negative, got -1.0" in bad.error
    assert Path(bad.notebook).is_file() and "failed.ipynb" in bad.notebook
    assert "x must be non-negative" in capsys.readouterr().err
    *_, ds = sweep.collect(tmp_path / "s")
    np.testing.assert_array_equal(ds["x_squared"].values, [4.0, np.nan, 9.0])
    np.testing.assert_array_equal(ds["done"].values, [True, False, True])
    assert str(ds["label"].values) == "dask"


# --------------------------------------------------------------------------- library grids
CALLS: list[dict] = []


@dataclasses.dataclass
class _Outcome:
    total: float
    parts: dict
    label: str


def _combine(a: float, b: float, scale: float = 1.0, offset: float = 0.0) -> _Outcome:
    CALLS.append({"a": a, "b": b})
    if b < 0:
        raise ArithmeticError(f"negative b = {b}")
    if b == 0:
        warnings.warn("b is zero", RuntimeWarning)
    return _Outcome(scale * (a + b) + offset, {"product": a * b}, f"{a}|{b}")


@pytest.mark.parametrize("jobs", [1, 2])
def test_map_grid_gathers_fields_over_the_grid(jobs):
    ds = sweep.map_grid(_combine, {"a": [1.0, 2.0, 3.0], "b": [10.0, 20.0]}, ["total", "parts.product", "label"],
                        fixed={"scale": 2.0}, along={"a": {"offset": [0.5, 0.25, 0.0]}}, jobs=jobs, progress=False)
    assert ds["total"].dims == ("a", "b")
    np.testing.assert_array_equal(ds["total"].values, [[22.5, 42.5], [24.25, 44.25], [26.0, 46.0]])
    np.testing.assert_array_equal(ds["parts.product"].sel(a=2.0).values, [20.0, 40.0])
    assert ds["label"].sel(a=3.0, b=20.0).item() == "3.0|20.0" and (ds["error"] == "").all()


def _optimum_kind(a: float) -> _Outcome:
    return _Outcome(a, {"kind": OptimumKind.JUMP if a > 1 else OptimumKind.STABLE_EVERYWHERE}, "")


def test_map_grid_keeps_an_enum_field_as_its_value():
    ds = sweep.map_grid(_optimum_kind, {"a": [1.0, 2.0]}, ["parts.kind"], progress=False)
    assert list(ds["parts.kind"].values) == ["stable_everywhere", "jump"]


@pytest.mark.parametrize("jobs", [1, 2])
def test_map_grid_reports_failures_and_warnings_and_keeps_the_other_points(jobs):
    with pytest.warns(RuntimeWarning) as record:
        ds = sweep.map_grid(_combine, {"a": [1.0], "b": [-1.0, 0.0, 4.0]}, ["total"], jobs=jobs, progress=False)
    messages = [str(w.message) for w in record]
    assert any("1 of 3 points of _combine failed" in m and "negative b" in m for m in messages), messages
    assert any("1 of 3 points of _combine raised warnings" in m and "b is zero" in m for m in messages), messages
    assert np.isnan(ds["total"].sel(b=-1.0)).item() and ds["total"].sel(b=4.0).item() == 5.0
    assert "ArithmeticError" in ds["error"].sel(b=-1.0).item()
    assert ds["warnings"].sel(b=0.0).item() == "RuntimeWarning: b is zero" and ds["warnings"].sel(b=4.0).item() == ""


def test_map_grid_cache_computes_each_grid_once(tmp_path, monkeypatch):
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    CALLS.clear()
    axes = {"a": [1.0, 2.0], "b": [3.0]}
    first = sweep.map_grid(_combine, axes, ["total", "label"], cache="test_map_grid", progress=False)
    again = sweep.map_grid(_combine, axes, ["total", "label"], cache="test_map_grid", progress=False)
    other = sweep.map_grid(_combine, axes, ["total"], fixed={"scale": 3.0}, cache="test_map_grid", progress=False)
    assert len(CALLS) == 4 and first.identical(again)  # two points, then two for the new scale
    np.testing.assert_array_equal(other["total"].values.ravel(), [12.0, 15.0])
    CALLS.clear()
    for _ in range(2):  # a grid with a failed point is recomputed, not served from the cache
        with pytest.warns(RuntimeWarning, match="failed"):
            sweep.map_grid(_combine, {"a": [1.0], "b": [-1.0]}, ["total"], cache="test_map_grid", progress=False)
    assert len(CALLS) == 2


def test_map_grid_rejects_a_bad_along():
    with pytest.raises(ValueError, match="not an axis"):
        sweep.map_grid(_combine, {"a": [1.0]}, ["total"], fixed={"b": 1.0}, along={"b": {"scale": [1.0]}})
    with pytest.raises(ValueError, match="has 1 values for 2 points"):
        sweep.map_grid(_combine, {"a": [1.0, 2.0]}, ["total"], fixed={"b": 1.0}, along={"a": {"scale": [1.0]}})


def test_map_grid_refuses_fields_that_clash_with_axes():
    with pytest.raises(ValueError, match="clash"):
        sweep.map_grid(_combine, {"a": [1.0], "b": [2.0]}, ["total", "a"])


# --------------------------------------------------------------------------- faults (issue 14)
def _run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "shimmylib", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)


def _usage_error(capsys, *args: str) -> tuple[int, str]:
    """Exit status and stderr of ``python -m shimmylib *args``, run in this process.

    For the usage errors, which stop before anything runs: a fresh process would spend seconds
    importing the library for each (the process's own exit status is checked by the tests above and
    by :func:`test_cli_missing_notebook_and_non_sweep_folder_exit_2`). The SIGTERM handler that
    ``main`` installs is put back.
    """
    from shimmylib.__main__ import main

    handler = signal.getsignal(signal.SIGTERM)
    try:
        code = main(list(args))
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    finally:
        signal.signal(signal.SIGTERM, handler)
    return code, capsys.readouterr().err


def _values(out: Path, name: str) -> dict:
    table = sweep.results_table(out)
    rows = table[(table.kind == "value") & (table.name == name)]
    return {row.point: (row.value, row.state) for row in rows.itertuples()}


def test_a_failed_forced_rerun_keeps_the_last_good_results_and_is_rerun(tmp_path, notebook):
    out, axes = tmp_path / "s", {"x": [3.0]}
    name = sweep.point_name({"x": 3.0})
    assert sweep.run_sweep(notebook, axes, out, jobs=1, progress=False).count("done") == 1
    good = (out / "points" / name / "notebook.ipynb").read_bytes()
    rerun = sweep.run_sweep(notebook, axes, out, jobs=1, progress=False, force=True, timeout=0.01)
    assert [p.status for p in rerun.points] == ["failed"]
    assert "timed out" in rerun.failed[0].error and str(out / "points" / name) in rerun.failed[0].error
    assert (out / "points" / name / "notebook.ipynb").read_bytes() == good  # the last good run is kept
    assert _values(out, "x_squared") == {name: (9.0, "failed")}  # ... and marked failed in results.csv
    *_, ds = sweep.collect(out)
    assert bool(ds["failed"]) and not bool(ds["done"]) and float(ds["x_squared"]) == 9.0
    again = sweep.run_sweep(notebook, axes, out, jobs=1, progress=False)  # no --force: reruns the failed point
    assert [p.status for p in again.points] == ["done"]
    assert _values(out, "x_squared") == {name: (9.0, "done")}
    assert not (out / "points" / name / "error.txt").exists()


def test_issue_reproducer_failed_force_rerun_of_chapter_1(tmp_path):
    """Issue 14 item 4 as written: ``$S; $S --force --timeout 1; $S`` on chapter 1."""
    s = [str(ROOT / "notebooks" / "01_wheel_stability.ipynb"), "-p", "quality", "test", "--out", "D",
         "--jobs", "1"]
    first = _run_cli("sweep", *s, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    rows = (tmp_path / "D" / "results.csv").read_text().splitlines()
    forced = _run_cli("sweep", *s, "--force", "--timeout", "1", cwd=tmp_path)
    assert forced.returncode == 1 and "0 run, 0 already done, 1 failed" in forced.stdout
    assert "timed out after 1.0 s" in forced.stderr and "points/quality=test-" in forced.stderr
    third = _run_cli("sweep", *s, cwd=tmp_path)
    assert third.returncode == 0 and "1 run, 0 already done, 0 failed" in third.stdout, third.stdout
    assert len(rows) > 1 and len((tmp_path / "D" / "results.csv").read_text().splitlines()) == len(rows)


def test_a_point_killed_while_writing_is_reported_and_loses_nothing(tmp_path, notebook):
    out = tmp_path / "s"
    sweep.run_sweep(notebook, {"x": [2.0], "die": [False]}, out, jobs=1, progress=False)
    report = sweep.run_sweep(notebook, {"x": [2.0, 5.0], "die": [True]}, out, jobs=1, progress=False)
    assert [p.status for p in report.points] == ["failed", "failed"]
    for p in report.points:  # the kernel died: named by point and folder, its partial file kept aside
        point_dir = out / "points" / p.name
        assert p.name in str(point_dir) and str(point_dir) in p.error and "died" in p.error.lower()
        assert (point_dir / "failed-results" / "sweep_point.json").read_text() == '{"notebook": "sweep_po'
    assert not list((out / "attempts").iterdir())
    sweep.collect(out)  # the partial file is not read; the earlier grid's point is untouched
    assert _values(out, "x_squared") == {sweep.point_name({"x": 2.0, "die": False}): (4.0, "done")}
    earlier = sweep.run_sweep(notebook, {"x": [2.0], "die": [False]}, out, jobs=1, progress=False)
    assert earlier.count("skipped") == 1  # the first grid's point is still done


def test_a_crash_between_the_install_renames_is_repaired(tmp_path, notebook):
    out, axes = tmp_path / "s", {"x": [4.0]}
    name = sweep.point_name({"x": 4.0})
    sweep.run_sweep(notebook, axes, out, jobs=1, progress=False)
    (out / "replaced").mkdir()
    os.replace(out / "points" / name, out / "replaced" / name)  # as if killed between the renames
    report = sweep.run_sweep(notebook, axes, out, jobs=1, progress=False)
    assert report.count("skipped") == 1 and _values(out, "x_squared") == {name: (16.0, "done")}
    assert not (out / "replaced" / name).exists()


@pytest.fixture
def read_only():
    """Make a folder unwritable (chmod; as root, where chmod does not stop writes, ``chattr +i``)."""
    made: list[Path] = []

    def freeze(folder: Path) -> None:
        folder.chmod(0o555)
        made.append(folder)
        if _writable(folder):
            subprocess.run(["chattr", "+i", str(folder)], capture_output=True)
        if _writable(folder):
            pytest.skip("cannot make a folder read-only here (root without chattr)")

    def thaw(folder: Path) -> None:
        subprocess.run(["chattr", "-i", str(folder)], capture_output=True)
        folder.chmod(0o755)

    freeze.thaw = thaw
    yield freeze
    for folder in made:
        thaw(folder)


def _writable(folder: Path) -> bool:
    probe = folder / ".probe"
    try:
        probe.write_text("")
    except OSError:
        return False
    probe.unlink()
    return True


def test_a_read_only_points_folder_loses_nothing_and_the_next_run_installs(tmp_path, notebook, read_only):
    out = tmp_path / "s"
    sweep.run_sweep(notebook, {"x": [1.0]}, out, jobs=1, progress=False)
    read_only(out / "points")  # a full disk: nothing can be added to points/
    report = sweep.run_sweep(notebook, {"x": [1.0, 6.0]}, out, jobs=1, progress=False)
    assert [p.status for p in report.points] == ["skipped", "failed"]
    bad = report.failed[0]
    attempt = out / "attempts" / bad.name
    assert str(attempt) in bad.error and str(out / "points" / bad.name) in bad.error
    assert (attempt / "point.json").exists() and bad.notebook == str(attempt)  # computed, kept
    read_only.thaw(out / "points")
    resumed = sweep.run_sweep(notebook, {"x": [1.0, 6.0]}, out, jobs=1, progress=False)
    assert resumed.count("skipped") == 2  # installed, not recomputed
    assert sorted(v for v, _ in _values(out, "x_squared").values()) == [1.0, 36.0]


def test_a_read_only_output_folder_exits_3_and_keeps_what_is_there(tmp_path, notebook, read_only):
    out = tmp_path / "s"
    sweep.run_sweep(notebook, {"x": [1.0]}, out, jobs=1, progress=False)
    before = (out / "results.csv").read_text()
    read_only(out)
    result = _run_cli("sweep", str(notebook), "-p", "x", "1.0", "7.0", "--out", str(out), "--jobs", "1",
                      cwd=tmp_path)
    assert result.returncode == 3, result.stderr
    assert "cannot write the output folder" in result.stderr and str(out) in result.stderr
    assert (out / "results.csv").read_text() == before


# --------------------------------------------------------------------------- non-scalar values (issue 14)
@pytest.mark.parametrize("values, kind", [(["(0.0, 1.0)", "(0.0, 2.0)"], "tuple"),
                                          (["[0.0, 2.0]", "[0.0, 1.5]"], "list")])
def test_tuple_and_list_values_are_injected_and_collected(tmp_path, notebook, values, kind):
    out = tmp_path / "s"
    result = _run_cli("sweep", str(notebook), "-p", "pair", *values, "--out", str(out), "--jobs", "1",
                      cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    _, table, ds = sweep.collect(out)
    types = table[table.name == "pair_type"]["value"]
    assert list(types) == [kind, kind]
    expected = [ast.literal_eval(v) for v in values]
    np.testing.assert_array_equal(ds["pair_sum"].values, [sum(v) for v in expected])
    assert list(ds["pair"].values) == [repr(v) for v in expected]  # one dimension, labelled by repr
    assert sorted(map(repr, table[table.name == "pair_sum"]["pair"])) == sorted(map(repr, expected))


def test_tuple_and_list_values_with_equal_elements_are_different_points():
    assert sweep.point_name({"pair": (0.0, 1.0)}) != sweep.point_name({"pair": [0.0, 1.0]})
    grid = sweep.parameter_grid({"pair": [(0.0, 1.0), [0.0, 1.0]]})
    assert [type(p["pair"]) for p in grid] == [tuple, list]
    with pytest.raises(ValueError, match="repeats"):
        sweep.parameter_grid({"pair": [(0.0, 1.0), (0.0, 1.0)]})


def test_values_that_are_not_literals_are_refused_before_anything_runs(tmp_path, notebook):
    with pytest.raises(ValueError, match="axis 'x'.*not a Python literal"):
        sweep.run_sweep(notebook, {"x": [object()]}, tmp_path / "s", jobs=1, progress=False)
    assert not (tmp_path / "s").exists()


# --------------------------------------------------------------------------- issue 22, items 3 and 4
def test_two_sweeps_started_at_once_into_one_folder_run_each_point_once(tmp_path, notebook):
    """They raced (a raw papermill FileNotFoundError, a computed point marked failed); now the second
    waits for the first's lock, says so, and then skips every point the first has done."""
    out = tmp_path / "sweep"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = [subprocess.Popen(_cli(notebook, out), cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [proc.communicate(timeout=300) for proc in procs]
    assert [proc.returncode for proc in procs] == [0, 0], results
    summaries = sorted(next(line for line in stdout.splitlines() if "points:" in line) for stdout, _ in results)
    assert summaries[0].startswith("2 points: 0 run, 2 already done, 0 failed")
    assert summaries[1].startswith("2 points: 2 run, 0 already done, 0 failed")
    waiter = next(stderr for stdout, stderr in results if "0 run, 2 already done" in stdout)
    assert f"another sweep is writing into {out}" in waiter and "has finished; going on" in waiter
    for x in (1, 2):
        point = out / "points" / sweep.point_name({"x": x, "delay": 3.0})
        assert (point / "point.json").exists() and not (point / "error.txt").exists()
    attempts = out / "attempts"
    assert not attempts.exists() or not any(attempts.iterdir())
    assert sorted(v for v, _ in _values(out, "x_squared").values()) == [1, 4]


def test_a_lock_held_by_a_killed_sweep_is_released_with_it(tmp_path, notebook):
    out = tmp_path / "s"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import os, signal, sys
        from filelock import FileLock
        FileLock({str(out / sweep.LOCK_NAME)!r}, preserve_lock_file=True).acquire()
        print("held", flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
    """)], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    holder.wait(timeout=30)
    report = sweep.run_sweep(notebook, {"x": [2.0]}, out, jobs=1, progress=False)
    assert report.count("done") == 1 and report.recorded == 1


@pytest.mark.parametrize("value", ["(0.0, 1.0", "[1, 2,,]", " (a, b)", "[0.0, nan]"])
def test_cli_a_value_starting_with_a_bracket_that_is_not_a_literal_exits_2(tmp_path, capsys, notebook, value):
    code, err = _usage_error(capsys, "sweep", str(notebook), "-p", "pair", "(0.0, 2.0)", value,
                             "--out", str(tmp_path / "o"))
    assert code == 2, err
    assert f"-p pair: {value!r} starts with '(' or '[' but is not a Python literal" in err
    assert not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def silent_notebook(tmp_path_factory) -> Path:
    """A notebook that records ``x`` only where its parameter ``record`` is True."""
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    params = nbformat.v4.new_code_cell("x = 1.0\nrecord = True")
    params.metadata["tags"] = ["parameters"]
    code = ("from shimmylib.compendium.results import Recorder\n\n"
            "if record:\n    Recorder('silent').value('x', x)")
    nb.cells = [params, nbformat.v4.new_code_cell(code)]
    path = tmp_path_factory.mktemp("silent") / "silent.ipynb"
    nbformat.write(nb, path)
    return path


def test_a_sweep_in_which_no_point_recorded_anything_warns_and_exits_1(tmp_path, silent_notebook):
    out = tmp_path / "s"
    result = _run_cli("sweep", str(silent_notebook), "-p", "x", "1", "2", "-p", "record", "False",
                      "--out", str(out), "--jobs", "1", cwd=tmp_path)
    assert result.returncode == 1, result.stdout + result.stderr
    assert "2 run, 0 already done, 0 failed" in result.stdout and "no point recorded anything" in result.stdout
    assert "error: no point recorded anything" in result.stderr and str(out / "points") in result.stderr
    with pytest.warns(RuntimeWarning, match="no point of the sweep .* recorded anything"):
        report = sweep.run_sweep(silent_notebook, {"x": [1, 2], "record": [False]}, out, jobs=1, progress=False)
    assert report.recorded == 0 and report.count("skipped") == 2
    # one point that records is enough
    mixed = _run_cli("sweep", str(silent_notebook), "-p", "x", "1", "-p", "record", "False", "True",
                     "--out", str(tmp_path / "m"), "--jobs", "1", cwd=tmp_path)
    assert mixed.returncode == 0 and "no point recorded" not in mixed.stdout + mixed.stderr, mixed.stderr


# --------------------------------------------------------------------------- the command line (issue 14)
def test_cli_out_pointing_at_a_file_is_a_usage_error(tmp_path, capsys, notebook):
    (tmp_path / "afile").write_text("x")
    code, err = _usage_error(capsys, "sweep", str(notebook), "-p", "x", "1", "--out", str(tmp_path / "afile"))
    assert code == 2 and f"output folder {tmp_path / 'afile'} exists and is not a folder" in err


@pytest.mark.parametrize("content", [b"", b"not json", b'{"a": 1}', b"\xff\xfe\x00"])
def test_cli_a_file_that_is_not_a_notebook_is_named(tmp_path, capsys, content):
    bad = tmp_path / "bad.ipynb"
    bad.write_bytes(content)
    code, err = _usage_error(capsys, "sweep", str(bad), "-p", "x", "1", "--out", str(tmp_path / "o"))
    assert code == 2 and f"{bad} is not a Jupyter notebook" in err


@pytest.mark.parametrize("args, message", [
    (["-p", "y", "1"], "has no parameter(s) ['y']"),
    (["-p", "x", "1", "--jobs", "0"], "jobs must be a positive integer"),
    (["-p", "x", "1", "--timeout", "-1"], "timeout must be a positive number"),
    (["-p", "x"], "needs at least one value"),
    (["-p", "x", "1", "--bogus"], "unrecognized arguments"),
])
def test_cli_bad_input_exits_2_naming_it(tmp_path, capsys, notebook, args, message):
    code, err = _usage_error(capsys, "sweep", str(notebook), *args, "--out", str(tmp_path / "o"))
    assert code == 2 and message in err, err
    assert not (tmp_path / "o" / "points").exists()


def test_cli_missing_notebook_and_non_sweep_folder_exit_2(tmp_path):
    result = _run_cli("sweep", str(tmp_path / "nope.ipynb"), "-p", "x", "1", cwd=tmp_path)
    assert result.returncode == 2 and "does not exist" in result.stderr
    result = _run_cli("collect", str(tmp_path), cwd=tmp_path)
    assert result.returncode == 2 and "is not a sweep folder" in result.stderr


def test_cli_exit_codes_are_documented_in_the_readme():
    from shimmylib.__main__ import EXIT_CODES

    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Command line exit codes", 1)[1].split("\n## ", 1)[0]
    for code in EXIT_CODES:
        assert f"| {code} |" in section, code


def test_map_grid_recomputes_a_corrupt_cache_entry_and_names_it(tmp_path, monkeypatch):
    from shimmylib.runtime import cache

    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    CALLS.clear()
    axes = {"a": [1.0, 2.0], "b": [3.0]}
    first = sweep.map_grid(_combine, axes, ["total"], cache="test_map_grid", progress=False)
    (entry,) = (tmp_path / "test_map_grid").glob("*.npz")
    entry.write_bytes(entry.read_bytes()[:100])  # killed mid-write by something that is not atomic
    with pytest.warns(cache.CacheWarning, match="unreadable") as record:
        again = sweep.map_grid(_combine, axes, ["total"], cache="test_map_grid", progress=False)
    assert str(entry) in str(record[0].message) and len(CALLS) == 4 and first.identical(again)
