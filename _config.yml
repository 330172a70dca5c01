# Jupyter Book 1 configuration (found by walking up from book/).
title: "Towed-wheel shimmy and the NLTVA: an open reproduction"
author: shimmy-nltva developers
copyright: "2026"
only_build_toc_files: true
# The chapters are the committed notebooks, through the link book/notebooks -> ../notebooks; their
# side files (results, build folders, checkpoints) are never pages.
exclude_patterns: [_build, "**/_build", "**.ipynb_checkpoints", "notebooks/results", "notebooks/results/**",
                   "**/__pycache__", "_ext"]

execute:
  execute_notebooks: "off"   # the book shows the committed outputs; `make book` refreshes them first

parse:
  myst_enable_extensions: [dollarmath, amsmath, colon_fence, deflist]

sphinx:
  extra_extensions: [sphinx-mathjax-offline, autoapi.extension, sphinx.ext.napoleon]   # mathjax's name has hyphens
  local_extensions:
    toc_files_exist: book/_ext   # a chapter missing from book/ fails the build (relative to this file)
    api_references: book/_ext    # unresolved names in the generated API pages stay text
    chapter_figures: book/_ext   # figures numbered per chapter (Fig. 3.2), never like the paper's
    landing_summary: book/_ext   # the landing page's tally, copied from the reproduction notebook's output
  config:
    html_show_copyright: false
    html_domain_indices: false   # no Python module index page: the API reference is the index
    # the API reference, generated from the docstrings (numpydoc format, read by napoleon)
    autoapi_dirs: ["../shimmylib"]
    autoapi_root: api
    autoapi_add_toctree_entry: false
    autoapi_keep_files: false
    autoapi_options: [members, show-inheritance, show-module-summary]
    autoapi_ignore: ["*/__main__.py"]
    napoleon_google_docstring: false
    napoleon_numpy_docstring: true
    napoleon_use_param: false   # types stay text ("ndarray, shape (n,)"), not cross-references
    napoleon_use_rtype: false
    napoleon_use_ivar: true    # Attributes as fields: no second description of a documented property
    suppress_warnings: ["mystnb.unknown_mime_type", "etoc.toctree"]   # autoapi pages carry their own toctrees
    nitpick_ignore_regex: [["py:class", "(numpy|scipy|sympy|matplotlib|pandas|xarray|numba)\\..*"]]   # no intersphinx offline
    nb_merge_streams: true
    nb_render_markdown_format: myst   # Markdown outputs (tables, glued text) render $math$
    nb_output_stderr: remove   # progress bars and kernel chatter stay out of the book

    html_theme_options:   # Sphinx's own, replacing Jupyter Book's html: section
      collapse_navbar: true   # a page's sidebar opens only its own branch, not all 123 pages (half the build)
      home_page_in_toc: true
      use_repository_button: false
      use_issues_button: false
