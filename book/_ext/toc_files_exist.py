"""Sphinx extension: the build fails when ``_toc.yml`` names a file that is not there.

sphinx-external-toc only warns about such an entry ("toctree contains reference to nonexisting
document"), so ``jupyter-book build book/`` without ``-W`` would exit 0 and publish the book without
that chapter. This extension turns the warning into an error for every builder, before any page is
read. Enabled from ``_config.yml`` (``sphinx.local_extensions``).
"""

from __future__ import annotations

from sphinx.application import Sphinx
from sphinx.environment import BuildEnvironment
from sphinx.errors import ExtensionError


def missing_toc_documents(toc_names: list[str], found: set[str], suffixes: list[str]) -> list[str]:
    """The names in ``toc_names`` (with or without one of ``suffixes``) that are not in ``found``."""
    def bare(name: str) -> str:
        return next((name[: -len(s)] for s in suffixes if name.endswith(s)), name)

    return sorted(name for name in toc_names if bare(name) not in found)


def check_toc_files(app: Sphinx, env: BuildEnvironment, docnames: list[str]) -> None:
    """``env-before-read-docs`` handler: raise :class:`ExtensionError` naming each missing file."""
    site_map = getattr(app.config, "external_site_map", None)
    if site_map is None:  # not a Jupyter Book (no external toc): nothing to check
        return
    missing = missing_toc_documents(list(site_map), set(env.found_docs), list(app.config.source_suffix))
    if missing:
        raise ExtensionError(
            f"the table of contents ({app.config.external_toc_path}) names {len(missing)} file(s) that do "
            f"not exist or are excluded, under {app.srcdir}: {', '.join(missing)}")


def setup(app: Sphinx) -> dict:
    app.connect("env-before-read-docs", check_toc_files)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
