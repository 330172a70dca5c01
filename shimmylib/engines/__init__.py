"""Generic engines: they take any dynamical system and know nothing of wheels, papers or notebooks.

Nothing in this package imports from :mod:`shimmylib.runtime`, :mod:`shimmylib.models`,
:mod:`shimmylib.analyses` or :mod:`shimmylib.compendium` (``tests/test_layers.py`` checks it).
"""
