"""Runtime services the analyses may use: the result cache, the executors, and one fan-out over them.

* :mod:`.cache` -- :func:`~.cache.cached_arrays`, on disk, keyed by the inputs and by the code;
* :mod:`.executors` -- where a grid of tasks runs: in this process, local processes, or dask;
* :mod:`.fanout` -- :func:`~.fanout.fan_out`, the one way to run independent calls (results in call order).

Nothing in this package imports from :mod:`shimmylib.models`, :mod:`shimmylib.analyses` or
:mod:`shimmylib.compendium`; it may import :mod:`shimmylib.engines` (``tests/test_layers.py`` checks it).
"""
