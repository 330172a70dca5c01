"""Sphinx extension: figures numbered per chapter ("Fig. 3.2"), never like the paper's.

Sphinx numbers the figures of an unnumbered book straight through (1, 2, ..., 35), so book Fig. 10
would sit next to the paper's Fig. 10 and mean another figure. This extension renumbers every
numbered object (figures, tables, code blocks) of a chapter as ``(chapter, k)``: the chapter is the
number that starts the notebook's file name (``notebooks/03_nltva_tuning`` -> 3, the model page
``00_model`` -> 0), ``k`` counts its objects in the order Sphinx found them. Documents whose name
starts with no number (the landing page, the reproduction page) keep one count of their own,
prefixed by nothing. Captions and ``{numref}`` references both read the renumbered table, so the
text "Fig. 3.2" and every link to it agree. Enabled from ``_config.yml`` (``sphinx.local_extensions``).
"""

from __future__ import annotations

import re

from sphinx.application import Sphinx
from sphinx.environment import BuildEnvironment

_CHAPTER = re.compile(r"(?:^|/)(\d+)_[^/]*$")


def chapter_of(docname: str) -> int | None:
    """The chapter number at the start of a document's file name, or None (``notebooks/04_x`` -> 4)."""
    m = _CHAPTER.search(docname)
    return int(m[1]) if m else None


def per_chapter(numbers: dict[str, dict[str, dict[str, tuple[int, ...]]]]
                ) -> dict[str, dict[str, dict[str, tuple[int, ...]]]]:
    """Sphinx's ``toc_fignumbers`` (docname -> figtype -> id -> number) renumbered per chapter.

    Within a chapter document the objects of each type keep their order and become
    ``(chapter, 1)``, ``(chapter, 2)``, ...; documents without a chapter number are left as given.
    """
    out = {}
    for docname, types in numbers.items():
        chapter = chapter_of(docname)
        if chapter is None:
            out[docname] = types
            continue
        out[docname] = {figtype: {fig_id: (chapter, k) for k, fig_id in
                                  enumerate(sorted(ids, key=ids.__getitem__), start=1)}
                        for figtype, ids in types.items()}
    return out


def renumber(app: Sphinx, env: BuildEnvironment) -> list[str]:
    """``env-get-updated`` handler, run after Sphinx assigned its numbers: renumber per chapter."""
    renumbered = per_chapter(env.toc_fignumbers)
    changed = [doc for doc in renumbered if renumbered[doc] != env.toc_fignumbers.get(doc)]
    env.toc_fignumbers = renumbered
    return changed


def setup(app: Sphinx) -> dict:
    app.connect("env-get-updated", renumber, priority=900)  # Sphinx's own numbering runs at 500
    return {"parallel_read_safe": True, "parallel_write_safe": True}
