"""One way to run independent calls of one function: :func:`fan_out`, in the order given, on any executor.

Every grid of the library (a LIM grid's chunks, the sweeps of several ``k_nl``, a papermill-free grid
of a library function) is a list of independent calls. :func:`fan_out` runs them in this process, on
local processes or on a dask cluster (:func:`shimmylib.runtime.executors.get_executor`) and returns
the results in the order of the calls, so the outcome never depends on the back end, the number of
workers or the order in which they finish. :func:`with_warnings` wraps a call so that the warnings it
raises come back with its result (a worker process would otherwise lose them).
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import warnings
from typing import Any, Callable, Literal, Mapping, Sequence

from tqdm import tqdm

from .executors import get_executor

__all__ = ["fan_out", "with_warnings"]


def _call(fn: Callable[..., Any], call: Mapping[str, Any] | tuple) -> Any:
    """``fn(**call)`` for a mapping, ``fn(*call)`` for a tuple (a module-level function, so it pickles)."""
    return fn(**call) if isinstance(call, Mapping) else fn(*call)


def with_warnings(fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> tuple[Any, list[str]]:
    """``(fn(*args, **kwargs), warnings)``: the result and the distinct warnings the call raised.

    Each warning is ``"Category: message"``, in the order first raised, duplicates dropped. Wrap a
    task as ``functools.partial(with_warnings, fn)`` to see the warnings of calls run in workers.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = fn(*args, **kwargs)
    return result, list(dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in caught))


def fan_out(fn: Callable[..., Any], calls: Sequence[Mapping[str, Any] | tuple], *, jobs: int | None = 1,
            scheduler: Any = None, executor: cf.Executor | None = None,
            kind: Literal["process", "thread"] = "process", desc: str | None = None,
            return_exceptions: bool = False, progress: bool = False) -> list:
    """``[fn(**call) for call in calls]`` (``fn(*call)`` for a tuple), spread over workers, in order.

    Parameters
    ----------
    fn : callable
        The function; for process pools and clusters an importable (module-level) function, and its
        arguments picklable.
    calls : sequence of mapping or tuple
        One entry per call: keyword arguments (a mapping) or positional arguments (a tuple).
    jobs : int or None
        Local workers; ``None`` means ``os.cpu_count()``; never more than there are calls; ``1``
        runs every call in this process (nothing is pickled). Ignored when ``executor`` is given.
    scheduler, kind
        As :func:`shimmylib.runtime.executors.get_executor`: a dask scheduler, process or thread pool.
    executor : concurrent.futures.Executor, optional
        An open executor to use instead (left open), e.g. one pool shared by several grids.
    desc, progress
        The progress bar's label, and whether it is shown (default not).
    return_exceptions : bool
        If True a failing call's exception takes its place in the result list and the others go on;
        if False (default) the first failure cancels the pending calls and is raised (in this
        process, the calls after it do not run). A broken pool (a worker killed, or a script without
        an ``if __name__ == "__main__"`` guard under the spawn start method) is always raised.

    Returns
    -------
    list
        One result per call, in the order of ``calls``, whatever the back end or the number of jobs.

    Raises
    ------
    TypeError
        If ``fn`` is not callable or an entry of ``calls`` is neither a mapping nor a tuple.
    ValueError
        If ``jobs`` is not a positive integer or None.
    """
    if not callable(fn):
        raise TypeError(f"fn must be callable, got {fn!r}")
    calls = list(calls)
    bad = [c for c in calls if not isinstance(c, (Mapping, tuple))]
    if bad:
        raise TypeError(f"calls must be mappings (keyword arguments) or tuples (positional ones), got {bad[0]!r}")
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ValueError(f"jobs must be a positive integer or None, got {jobs!r}")
    own = executor is None
    if own:
        executor = get_executor(min(jobs or (os.cpu_count() or 1), max(len(calls), 1)), scheduler, kind=kind)
    results: list = [None] * len(calls)
    bar = tqdm(total=len(calls), desc=desc, disable=not progress)
    futures: dict[cf.Future, int] = {}
    try:
        for i, call in enumerate(calls):
            future = executor.submit(_call, fn, call)
            future.add_done_callback(lambda _: bar.update())
            futures[future] = i
            if not return_exceptions and future.done() and future.exception() is not None:
                break  # a serial run stops at the first failure instead of finishing the grid
        for future in cf.as_completed(futures):
            try:
                results[futures[future]] = future.result()
            except Exception as exc:
                if not return_exceptions or isinstance(exc, cf.BrokenExecutor):
                    raise  # a dead pool is not the failure of one call
                results[futures[future]] = exc
    finally:
        for future in futures:
            future.cancel()
        bar.close()
        if own:
            executor.shutdown(wait=True, cancel_futures=True)
    return results
