"""Runtime services the analyses may use: the result cache and the executors that run a grid of tasks.

Nothing in this package imports from :mod:`shimmylib.models`, :mod:`shimmylib.analyses` or
:mod:`shimmylib.compendium`; it may import :mod:`shimmylib.engines` (``tests/test_layers.py`` checks it).
"""
