"""The run-wide hooks of ``tests/conftest.py``: the banner of a run that did not check the layout."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).parent


def _run(tmp_path: Path, browser_tests: str) -> str:
    """Stdout of a pytest run of ``browser_tests`` as ``test_book_browser.py`` beside this conftest,
    with one other, skipped, test."""
    shutil.copy(HERE / "conftest.py", tmp_path / "conftest.py")
    (tmp_path / "test_book_browser.py").write_text(browser_tests)
    (tmp_path / "test_other.py").write_text("import pytest\n\n\n@pytest.mark.skip(reason='other')\n"
                                            "def test_other():\n    pass\n")
    result = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-q", str(tmp_path)],
                            cwd=tmp_path, capture_output=True, text=True, timeout=120,
                            env={**os.environ, "PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1"})
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


def test_a_skipped_layout_test_ends_the_run_with_a_banner(tmp_path):
    out = _run(tmp_path, "import pytest\n\n\n@pytest.mark.skipif(True, reason='no chromium found')\n"
                         "def test_layout():\n    pass\n\n\ndef test_static():\n    pass\n")
    banner = out[out.index("THE BOOK'S LAYOUT WAS NOT CHECKED"):]
    assert "1 browser test(s) of test_book_browser.py skipped: no chromium found" in banner
    assert "make browser-deps" in banner and "other" not in banner


@pytest.mark.parametrize("tests", ["def test_layout():\n    pass\n",
                                   "import pytest\n\n\n@pytest.mark.skipif(False, reason='x')\n"
                                   "def test_layout():\n    pass\n"])
def test_no_banner_when_the_layout_tests_ran(tmp_path, tests):
    assert "NOT CHECKED" not in _run(tmp_path, tests)


def test_longest_files_come_first_in_the_given_order_and_the_rest_keep_theirs():
    sys.path.insert(0, str(HERE))
    from conftest import longest_first

    class Item:
        def __init__(self, nodeid):
            self.nodeid = nodeid

    ids = ["tests/test_a.py::t1", "_build/nbtest/08_x.ipynb::Cell 0", "tests/test_b.py::t1",
           "tests/test_heavy.py::t1", "tests/test_a.py::t2", "tests/test_heavy.py::t2",
           "_build/nbtest/08_x.ipynb::Cell 1", "shimmylib/x.py::shimmylib.x.f"]
    out = [i.nodeid for i in longest_first([Item(i) for i in ids], ("test_heavy.py", "08_x.ipynb"))]
    assert out == ["tests/test_heavy.py::t1", "tests/test_heavy.py::t2", "_build/nbtest/08_x.ipynb::Cell 0",
                   "_build/nbtest/08_x.ipynb::Cell 1", "tests/test_a.py::t1", "tests/test_b.py::t1",
                   "tests/test_a.py::t2", "shimmylib/x.py::shimmylib.x.f"]
