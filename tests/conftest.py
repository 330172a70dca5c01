"""Test-run wide hooks: a banner when the book's layout could not be checked (issue 25, item 10).

The layout tests of ``tests/test_book_browser.py`` need headless Chromium and chromedriver
(``make browser-deps`` apt-installs them when it can). Where they are missing those tests skip, and
a skip is one line among hundreds; so the run ends with a banner saying that the layout was not
checked, why, and how to get the browser.
"""

from __future__ import annotations

from pathlib import Path

#: The test module whose skipped tests are the layout checks.
BROWSER_TESTS = "test_book_browser.py"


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
