"""Test-run wide hooks: the longest files first under pytest-xdist, and a banner when the book's
layout could not be checked (issue 25, item 10).

``make test`` runs on two processes (pytest-xdist, ``--dist loadfile``: a file, or a notebook's
cells, stays on one process, and files are handed out in collection order). The run cannot end
before its longest file does, so the files of :data:`LONGEST_FIRST` are collected first, in that
order; the rest keep theirs. A serial run is left in its own order.

The layout tests of ``tests/test_book_browser.py`` need headless Chromium and chromedriver
(``make browser-deps`` apt-installs them when it can). Where they are missing those tests skip, and
a skip is one line among hundreds; so the run ends with a banner saying that the layout was not
checked, why, and how to get the browser.
"""

from __future__ import annotations

import os
from pathlib import Path

#: The test module whose skipped tests are the layout checks.
BROWSER_TESTS = "test_book_browser.py"

#: Test files and notebooks (file names) that take longest, longest first, as measured on the
#: 2-core machine, one at a time, with empty caches (issue 24; under load, in seconds: the small book's
#: build and browser check 450-530, chapter 8 340, chapter 5 140, test_sweep 130, test_any_model
#: 40-130, chapters 6, 7, 9 and 4 47-61, test_readme 30).
LONGEST_FIRST = (BROWSER_TESTS, "08_tyre_models.ipynb", "05_quasiperiodicity.ipynb", "test_sweep.py",
                 "test_any_model.py", "06_integrity.ipynb", "07_design_sweeps.ipynb", "09_robust_design.ipynb",
                 "04_continuation.ipynb", "test_readme.py")


def longest_first(items: list, order: tuple[str, ...] = LONGEST_FIRST) -> list:
    """``items`` (pytest items) with those of the files named in ``order`` first, in that order; a
    stable sort, so each file's items, and the other files, keep their order."""
    rank = {name: i for i, name in enumerate(order)}
    return sorted(items, key=lambda item: rank.get(Path(item.nodeid.split("::")[0]).name, len(order)))


def pytest_collection_modifyitems(session, config, items) -> None:
    """Under pytest-xdist (a worker's collection), put the longest files first."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        items[:] = longest_first(items)


def layout_skips(terminalreporter) -> list:
    """The skip reports of the browser test module in this run."""
    return [r for r in terminalreporter.stats.get("skipped", [])
            if Path(r.nodeid.split("::")[0]).name == BROWSER_TESTS]


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    """End the run with a banner when any layout test was skipped."""
    skipped = layout_skips(terminalreporter)
    if not skipped:
        return
    reasons = sorted({(r.longrepr[2] if isinstance(r.longrepr, tuple) else str(r.longrepr)).removeprefix("Skipped: ")
                      for r in skipped})
    tr = terminalreporter
    tr.write_sep("!", "THE BOOK'S LAYOUT WAS NOT CHECKED", red=True, bold=True)
    tr.write_line(f"{len(skipped)} browser test(s) of {BROWSER_TESTS} skipped: " + "; ".join(reasons))
    tr.write_line("Nothing checked the rendered pages (images, links, TeX, widths, figure text). Install "
                  "Chromium and chromedriver (`make browser-deps`, as root or with password-less sudo) and "
                  "run again.")
    tr.write_sep("!", "THE BOOK'S LAYOUT WAS NOT CHECKED", red=True, bold=True)
