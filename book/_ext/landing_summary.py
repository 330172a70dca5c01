"""Sphinx extension: the landing page shows the reproduction tally and summary, as computed.

The reproduction notebook (``notebooks/reproduction.ipynb``) displays, in a removed cell tagged
``landing-summary``, the HTML of :meth:`ReproductionPage.landing_html`: the tally of the recorded
claims and the summary of the differences, its links pointing at the reproduction page. This
extension copies that committed output into the landing page in place of the line
:data:`MARKER`, so the counts are never typed and ``jupyter-book build book/`` (which executes
nothing) shows those of the last execution. A notebook without that output (not yet executed)
gives a sentence saying so. Enabled from ``_config.yml`` (``sphinx.local_extensions``).
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from sphinx.application import Sphinx

MARKER = "<!-- reproduction-summary -->"
TAG = "landing-summary"
NOTEBOOK = "notebooks/reproduction.ipynb"
_MISSING = ("*The tally appears here once the reproduction notebook has been executed "
            "(`make book`).*")


def summary_html(notebook: Path) -> str | None:
    """The ``text/html`` output of the cell tagged :data:`TAG` in ``notebook``, or None."""
    if not notebook.is_file():
        return None
    for cell in nbformat.read(notebook, as_version=4).cells:
        if TAG in cell.get("metadata", {}).get("tags", []):
            for output in cell.get("outputs", []):
                html = output.get("data", {}).get("text/html")
                if html:
                    return "".join(html) if isinstance(html, list) else html
    return None


def block(html: str | None) -> str:
    """The MyST text that replaces :data:`MARKER`: a raw HTML block, or the sentence for no output."""
    if html is None:
        return _MISSING
    return "```{raw} html\n" + html.strip() + "\n```"


def paste(app: Sphinx, docname: str, source: list[str]) -> None:
    """``source-read`` handler: replace :data:`MARKER` in the root document."""
    if docname != app.config.root_doc or MARKER not in source[0]:
        return
    source[0] = source[0].replace(MARKER, block(summary_html(Path(app.srcdir) / NOTEBOOK)))


def setup(app: Sphinx) -> dict:
    app.connect("source-read", paste)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
