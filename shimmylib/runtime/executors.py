"""Where a grid of independent computations runs: in-process, local processes, or a dask cluster.

Every grid in ``shimmylib`` (a papermill sweep, a map of absorber optima over ``(I_a, e)``) is a list
of independent tasks. :func:`get_executor` turns the user's choice into a
:class:`concurrent.futures.Executor`, so the calling code is the same for all three back ends:

==========================================  ===================================================
``get_executor(1)``                         :class:`SerialExecutor`: runs each task at submit
``get_executor(4)``                         a pool of 4 local processes (``kind="thread"``: threads)
``get_executor(scheduler="tcp://...")``     the workers of a ``dask.distributed`` scheduler
==========================================  ===================================================

With no ``scheduler`` argument, the address in ``$SHIMMYLIB_SCHEDULER`` (or dask's own
``scheduler-address`` setting) is used when configured; ``scheduler="local"`` forces local execution.
:func:`shimmylib.runtime.fanout.fan_out` runs independent calls through any of them and returns the
results in the order of the calls, so the outcome never depends on the back end or on timing.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
from typing import Any, Callable, Literal

__all__ = ["SCHEDULER_ENV", "SerialExecutor", "DaskExecutor", "configured_scheduler", "get_executor"]

#: Environment variable naming a dask.distributed scheduler address to use by default.
SCHEDULER_ENV = "SHIMMYLIB_SCHEDULER"


class SerialExecutor(cf.Executor):
    """Runs each task in the calling process as it is submitted (``jobs=1``; no pickling, no pool)."""

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> cf.Future:
        """Run ``fn`` on ``args`` and ``kwargs`` now; its result or exception is in the returned future."""
        future: cf.Future = cf.Future()
        future.set_running_or_notify_cancel()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:  # the caller sees it through future.result()
            future.set_exception(exc)
        return future


class DaskExecutor(cf.Executor):
    """A :class:`concurrent.futures.Executor` over a ``dask.distributed`` cluster.

    Parameters
    ----------
    scheduler
        A scheduler address (``"tcp://host:8786"``, or the ``inproc://`` address of an in-process
        ``LocalCluster``), a ``LocalCluster``-like object with a ``scheduler_address``, or an
        existing ``distributed.Client``. A client created here is closed by :meth:`shutdown`.

    Tasks are submitted with ``pure=False``: each submission runs, even with equal arguments.
    """

    def __init__(self, scheduler: Any):
        from distributed import Client

        if isinstance(scheduler, Client):
            self.client, self._owns_client = scheduler, False
        else:
            self.client, self._owns_client = Client(scheduler, set_as_default=False), True
        self._executor = self.client.get_executor(pure=False)

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> cf.Future:
        """Send ``fn`` with ``args`` and ``kwargs`` to the cluster; the returned future holds its result."""
        return self._executor.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._executor.shutdown(wait=wait and not cancel_futures)
        if self._owns_client:
            self.client.close()


def configured_scheduler() -> str | None:
    """The default scheduler address: ``$SHIMMYLIB_SCHEDULER``, else dask's ``scheduler-address``."""
    address = os.environ.get(SCHEDULER_ENV)
    if address:
        return address
    try:
        import dask
    except ImportError:  # dask is optional for local work
        return None
    return dask.config.get("scheduler-address", None) or None


def get_executor(jobs: int | None = None, scheduler: Any = None, *,
                 kind: Literal["process", "thread"] = "process") -> cf.Executor:
    """A :class:`concurrent.futures.Executor` for a grid of independent tasks.

    Parameters
    ----------
    jobs
        Number of local workers; ``None`` means ``os.cpu_count()``, ``1`` runs in-process
        (:class:`SerialExecutor`). Ignored when a scheduler is used (the cluster sizes itself).
    scheduler
        A dask.distributed scheduler (see :class:`DaskExecutor`); ``None`` uses
        :func:`configured_scheduler` if one is configured; ``"local"`` forces local execution.
    kind
        ``"process"`` (default; CPU-bound Python code) or ``"thread"`` (tasks that wait on
        subprocesses, such as notebook runs). Local process pools use the ``spawn`` start method, so
        tasks must be importable module-level functions.

    Returns
    -------
    concurrent.futures.Executor
        Use it as a context manager, or call ``shutdown()`` when done.
    """
    if kind not in ("process", "thread"):
        raise ValueError(f"kind must be 'process' or 'thread', got {kind!r}")
    if scheduler is None:
        scheduler = configured_scheduler()
    if scheduler is not None and scheduler != "local":
        return DaskExecutor(scheduler)
    if jobs is None:
        jobs = os.cpu_count() or 1
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    if jobs == 1:
        return SerialExecutor()
    if kind == "thread":
        return cf.ThreadPoolExecutor(max_workers=jobs)
    return cf.ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))
