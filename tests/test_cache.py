"""The on-disk cache (issue 14, item 5): bad entries are reported by path, removed and recomputed;
a change of the computing code, or of any first-party module it imports, gives a new key."""

from __future__ import annotations

import importlib
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

from shimmylib.runtime import cache
from shimmylib.models.paper import paper_params


class Counter:
    """A computation that counts its calls and returns arrays named like a cached cycle branch."""

    def __init__(self):
        self.calls = 0

    def __call__(self) -> dict[str, np.ndarray]:
        self.calls += 1
        return {"V": np.linspace(1.0, 2.0, 5), "amplitude": np.arange(5.0) ** 2, "reason": np.array("bounds")}


def _entry(tmp_path: Path, compute: Counter) -> Path:
    cache.cached_arrays("limit_cycle_branch", {"k": 1}, compute, directory=tmp_path)
    (path,) = (tmp_path / "limit_cycle_branch").glob("*.npz")
    return path


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _empty(path: Path) -> None:
    path.write_bytes(b"")


def _garble(path: Path) -> None:  # flip bytes inside the stored arrays, the zip structure intact
    data = bytearray(path.read_bytes())
    for i in range(200, 260):
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def _drop_an_array(path: Path) -> None:  # a valid .npz without "V" (the KeyError 'V' of the issue)
    with np.load(path) as d:
        kept = {k: d[k] for k in d.files if k != "V"}
    with open(path, "wb") as fh:
        np.savez(fh, **kept)


def _change_an_array(path: Path) -> None:  # a valid .npz whose "amplitude" is not what was computed
    with np.load(path) as d:
        arrays = {k: d[k] for k in d.files}
    arrays["amplitude"] = arrays["amplitude"] + 1.0
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def _foreign(path: Path) -> None:  # a valid .npz of someone else's format (no manifest)
    with open(path, "wb") as fh:
        np.savez(fh, V=np.zeros(2))


@pytest.mark.parametrize("damage", [_truncate, _empty, _garble, _drop_an_array, _change_an_array, _foreign])
def test_a_bad_entry_is_reported_by_path_removed_and_recomputed(tmp_path, damage):
    compute = Counter()
    path = _entry(tmp_path, compute)
    damage(path)
    with pytest.warns(cache.CacheWarning, match="unreadable") as record:
        again = cache.cached_arrays("limit_cycle_branch", {"k": 1}, compute, directory=tmp_path)
    assert str(path) in str(record[0].message)
    assert compute.calls == 2
    np.testing.assert_array_equal(again["V"], np.linspace(1.0, 2.0, 5))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the rewritten entry reads back cleanly
        third = cache.cached_arrays("limit_cycle_branch", {"k": 1}, compute, directory=tmp_path)
    assert compute.calls == 2 and sorted(third) == ["V", "amplitude", "reason"]
    assert str(third["reason"]) == "bounds"


def test_an_entry_round_trips_exactly(tmp_path):
    compute = Counter()
    first = cache.cached_arrays("demo", {"k": 1}, compute, directory=tmp_path)
    second = cache.cached_arrays("demo", {"k": 1}, compute, directory=tmp_path)
    assert compute.calls == 1 and sorted(first) == sorted(second)
    for k in first:
        assert first[k].dtype == second[k].dtype and np.array_equal(first[k], second[k])


def test_an_unwritable_cache_returns_the_result_and_says_where(tmp_path):
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")
    compute = Counter()
    with pytest.warns(cache.CacheWarning, match="could not be written") as record:
        out = cache.cached_arrays("demo", {"k": 1}, compute, directory=blocker)
    assert str(blocker / "demo") in str(record[0].message) and out["amplitude"][-1] == 16.0


def test_keep_false_is_returned_but_not_stored(tmp_path):
    compute = Counter()
    for _ in range(2):
        cache.cached_arrays("demo", {"k": 1}, compute, directory=tmp_path, keep=lambda a: False)
    assert compute.calls == 2 and not (tmp_path / "demo").exists()


def test_the_manifest_name_is_reserved(tmp_path):
    with pytest.raises(ValueError, match="reserved"):
        cache.cached_arrays("demo", {}, lambda: {"__manifest__": np.zeros(1)}, directory=tmp_path)


# --------------------------------------------------------------------------- issue 22, item 2
def _make_read_only(monkeypatch) -> None:
    """From now on the cache's file system is read-only (EROFS refuses root too; chmod would not)."""
    def refuse(*args, **kwargs):
        raise OSError(30, "Read-only file system")

    monkeypatch.setattr(Path, "unlink", refuse)
    monkeypatch.setattr(cache, "atomic_write_bytes", refuse)


@pytest.mark.parametrize("damage", [_truncate, _garble, _foreign])
def test_a_bad_entry_in_a_read_only_cache_is_recomputed_and_returned_uncached(tmp_path, monkeypatch, damage):
    compute = Counter()
    path = _entry(tmp_path, compute)
    damage(path)
    _make_read_only(monkeypatch)
    with pytest.warns(cache.CacheWarning) as record:
        out = cache.cached_arrays("limit_cycle_branch", {"k": 1}, compute, directory=tmp_path)
    messages = [str(w.message) for w in record]
    assert compute.calls == 2 and out["amplitude"][-1] == 16.0
    assert any("unreadable" in t and "not removed" in t and str(path) in t for t in messages)
    assert any("could not be written" in t and "not cached" in t for t in messages)
    assert path.exists()  # left as it was: the cache is read-only


def test_a_folder_at_an_entry_path_is_recomputed_and_reported(tmp_path):
    compute = Counter()
    path = cache.cache_path("demo", {"k": 1}, [Counter], directory=tmp_path)
    (path / "inside").mkdir(parents=True)
    for call in (1, 2):  # every call recomputes, and says why
        with pytest.warns(cache.CacheWarning, match="is a folder") as record:
            out = cache.cached_arrays("demo", {"k": 1}, compute, directory=tmp_path, code=[Counter])
        assert compute.calls == call and out["V"][-1] == 2.0
        assert str(path) in str(record[0].message) and "left in place" in str(record[0].message)
    assert (path / "inside").is_dir()  # someone's folder is not deleted


def test_an_entry_of_another_computation_copied_onto_a_key_is_recomputed(tmp_path):
    calls = []

    def compute(k):
        calls.append(k)
        return {"V": np.array([float(k)])}

    for k in (1, 2):
        cache.cached_arrays("demo", {"k": k}, lambda: compute(k), directory=tmp_path, code=[Counter])
    one, two = (cache.cache_path("demo", {"k": k}, [Counter], directory=tmp_path) for k in (1, 2))
    one.write_bytes(two.read_bytes())  # a valid entry, with an intact manifest, of k = 2
    with pytest.warns(cache.CacheWarning, match="another computation") as record:
        out = cache.cached_arrays("demo", {"k": 1}, lambda: compute(1), directory=tmp_path, code=[Counter])
    assert out["V"].tolist() == [1.0] and calls == [1, 2, 1] and str(one) in str(record[0].message)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the rewritten entry is k = 1's again
        assert cache.cached_arrays("demo", {"k": 1}, lambda: compute(1), directory=tmp_path,
                                   code=[Counter])["V"].tolist() == [1.0]
    assert calls == [1, 2, 1]


def test_temporaries_left_by_a_killed_writer_are_removed_by_the_next_write(tmp_path):
    """A writer killed with SIGKILL between mkstemp and the rename leaves ``.<key>.npz.<random>.tmp``;
    a child process is killed so, and the next write into the folder removes the file once it is
    STALE_TEMPORARY_S old, while a temporary file of a write in progress (fresh) is kept."""
    import os
    import signal
    import subprocess
    import time

    folder = tmp_path / "demo"
    script = textwrap.dedent(f"""
        import os, tempfile
        fd, tmp = tempfile.mkstemp(dir={str(folder)!r}, prefix=".0123.npz.", suffix=".tmp")
        os.write(fd, b"x" * 1_000_000)
        print(tmp, flush=True)
        os.kill(os.getpid(), {int(signal.SIGKILL)})
    """)
    folder.mkdir()
    child = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert child.returncode == -signal.SIGKILL
    stale = Path(child.stdout.strip())
    assert stale.stat().st_size == 1_000_000
    old = time.time() - cache.STALE_TEMPORARY_S - 60
    os.utime(stale, (old, old))
    fresh = folder / ".4567.npz.abcd.tmp"
    fresh.write_bytes(b"in progress")
    cache.cached_arrays("demo", {"k": 1}, Counter(), directory=tmp_path)
    assert not stale.exists() and fresh.exists()
    assert len(list(folder.glob("*.npz"))) == 1


# --------------------------------------------------------------------------- code fingerprints
@pytest.fixture
def package(tmp_path, monkeypatch):
    """A throw-away package ``fpkg``: ``fpkg.algo.solve`` calls ``fpkg.helper.step`` (imported in a
    function body); returns a function that rewrites one of its files and re-imports it."""
    root = tmp_path / "src"
    (root / "fpkg").mkdir(parents=True)
    files = {
        "__init__.py": "",
        "helper.py": '"""Helper."""\n\ndef step(x):\n    return x + 1\n',
        "algo.py": '"""Algorithm."""\n\ndef solve(x):\n    from .helper import step\n    return {"y": step(x)}\n',
        "unrelated.py": "def other():\n    return 0\n",
    }
    for name, text in files.items():
        (root / "fpkg" / name).write_text(text)
    monkeypatch.syspath_prepend(str(root))
    cache._module_digest.cache_clear()

    def rewrite(name: str, text: str):
        (root / "fpkg" / name).write_text(textwrap.dedent(text))
        cache._module_digest.cache_clear()  # a new process would read the files afresh
        for mod in [m for m in sys.modules if m == "fpkg" or m.startswith("fpkg.")]:
            del sys.modules[mod]
        return importlib.import_module("fpkg.algo")

    yield rewrite
    for mod in [m for m in sys.modules if m == "fpkg" or m.startswith("fpkg.")]:
        del sys.modules[mod]
    cache._module_digest.cache_clear()


def test_a_change_in_a_module_the_code_imports_gives_a_new_key(package):
    algo = importlib.import_module("fpkg.algo")
    before = cache.cache_key("demo", {"x": 1}, [algo.solve])
    assert cache.cache_key("demo", {"x": 1}, [algo.solve]) == before
    package("unrelated.py", "def other():\n    return 1\n")  # not imported by algo: same key
    assert cache.cache_key("demo", {"x": 1}, [algo.solve]) == before
    package("helper.py", '"""Helper, reworded."""\n# a comment\n\n\ndef step(x):\n    """Add one."""\n    return x + 1\n')
    assert cache.cache_key("demo", {"x": 1}, [algo.solve]) == before  # docstrings, comments, layout
    algo = package("helper.py", "def step(x):\n    return x + 2\n")  # the algorithm below solve changed
    assert cache.cache_key("demo", {"x": 1}, [algo.solve]) != before


def test_cached_arrays_recomputes_after_a_code_change(tmp_path, package):
    algo = importlib.import_module("fpkg.algo")
    first = cache.cached_arrays("demo", {"x": 1}, lambda: algo.solve(1), directory=tmp_path, code=[algo])
    algo = package("helper.py", "def step(x):\n    return x + 2\n")
    second = cache.cached_arrays("demo", {"x": 1}, lambda: algo.solve(1), directory=tmp_path, code=[algo])
    assert int(first["y"]) == 2 and int(second["y"]) == 3
    assert len(list((tmp_path / "demo").glob("*.npz"))) == 2


def test_the_default_code_is_the_computing_function_and_covers_the_library():
    from shimmylib.analyses import limit_cycles
    from shimmylib.engines.continuation import collocation

    deps = set()
    todo = ["shimmylib.analyses.limit_cycles"]
    while todo:  # the closure over the continuation engine is covered through the module imports
        name = todo.pop()
        if name not in deps:
            deps.add(name)
            todo.extend(cache._module_digest(name)[1])
    assert collocation.__name__ in deps and limit_cycles.__name__ in deps
    assert cache.cache_key("x", {}, [limit_cycles.cached_branch]) == cache.cache_key("x", {}, [limit_cycles])


def test_code_of_an_unknown_object_is_refused():
    with pytest.raises(TypeError, match="module"):
        cache.code_fingerprint(3)


def test_issue_reproducer_a_truncated_cycle_branch_entry_is_recomputed(tmp_path, monkeypatch):
    """Issue 14 item 5 on the real caller: truncate an entry under ``limit_cycle_branch/``."""
    from shimmylib import Absorber, Params
    from shimmylib.analyses import limit_cycles

    monkeypatch.setattr(cache, "cache_dir", lambda: tmp_path)  # generated model code stays cached
    p = paper_params(k_nl=-0.05)
    first = limit_cycles.cached_branch(p, 0, (0.05, 10.0), quality="test", max_steps=4)
    (entry,) = (tmp_path / "limit_cycle_branch").glob("*.npz")
    _truncate(entry)
    with pytest.warns(cache.CacheWarning, match="unreadable") as record:
        again = limit_cycles.cached_branch(p, 0, (0.05, 10.0), quality="test", max_steps=4)
    assert str(entry) in str(record[0].message)
    np.testing.assert_array_equal(again.V, first.V)
    np.testing.assert_array_equal(again.amplitude, first.amplitude)


def test_a_module_file_is_found_without_importing_its_package(package):
    assert cache._module_file("fpkg.helper").name == "helper.py"
    assert cache._module_file("fpkg").name == "__init__.py"
    assert cache._module_file("fpkg.helper.step") is None and cache._module_file("fpkg.missing") is None
    assert not [m for m in sys.modules if m == "fpkg" or m.startswith("fpkg.")]


def test_a_package_directory_wins_over_a_module_of_the_same_name_as_in_python(package):
    """``fpkg/sub/__init__.py`` and ``fpkg/sub.py`` side by side: the one Python imports is fingerprinted."""
    import fpkg

    root = Path(fpkg.__file__).parent
    (root / "sub").mkdir()
    (root / "sub" / "__init__.py").write_text("WHICH = 'package'\n")
    (root / "sub.py").write_text("WHICH = 'module'\n")
    for mod in [m for m in sys.modules if m == "fpkg" or m.startswith("fpkg.")]:
        del sys.modules[mod]
    found = cache._module_file("fpkg.sub")
    assert found == root / "sub" / "__init__.py"
    assert importlib.import_module("fpkg.sub").WHICH == "package" and Path(sys.modules["fpkg.sub"].__file__) == found


def test_parsed_modules_are_remembered_on_disk_and_a_garbled_memo_is_parsed_again(tmp_path, monkeypatch, package):
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path / "cache"))
    algo = importlib.import_module("fpkg.algo")
    first = cache.code_fingerprint(algo.solve)
    memos = sorted((tmp_path / "cache" / "code_digests").glob("*.json"))
    assert len(memos) == 2  # fpkg.algo and fpkg.helper
    cache._module_digest.cache_clear()  # as a fresh process would
    assert cache.code_fingerprint(algo.solve) == first
    for memo, damage in zip(memos, ["[3, {", '[3, ["fpkg.helper"]]']):
        memo.write_text(damage)
    cache._module_digest.cache_clear()
    assert cache.code_fingerprint(algo.solve) == first
    assert all(memo.read_text().startswith('["') for memo in memos)  # rewritten
    algo = package("helper.py", "def step(x):\n    return x + 2\n")
    assert cache.code_fingerprint(algo.solve) != first
