"""Where a study's runs execute, through the one :mod:`concurrent.futures` interface.

* ``jobs=1``: :class:`InProcessExecutor`, every run in this process (controllers registered at
  run time, e.g. by a test, are known);
* ``jobs>1``: a :class:`concurrent.futures.ProcessPoolExecutor` (fork start method where
  available, so that controllers registered by the parent are known to the workers too);
* ``dask=ADDRESS``: the executor of a Dask ``distributed`` client
  (:meth:`distributed.Client.get_executor`), whose futures are :class:`concurrent.futures.Future`
  as well. The workers need this package installed. ``distributed`` is an optional dependency,
  imported only when a Dask scheduler is asked for.

Every run is deterministic given its spec, so results do not depend on the executor or ``jobs``
(only the compute-time metrics in :data:`sim.study.spec.TIMING_KEYS` do). :class:`Workers`
holds the executor with the few things the scheduler needs: how many runs to keep in flight,
a fresh pool after a worker died, and how to end the workers on Ctrl-C.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import signal
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field

from model.validation import check_int


class InProcessExecutor(cf.Executor):
    """A :class:`concurrent.futures.Executor` that runs each call in this process when it is
    submitted and returns its finished future (``jobs=1``). ``KeyboardInterrupt`` propagates
    from :meth:`submit`."""

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:
        future: cf.Future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:
            future.set_exception(exc)
        return future


def _ignore_sigint() -> None:
    # The parent decides on Ctrl-C (it saves what finished and ends the workers).
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def process_pool(jobs: int) -> cf.ProcessPoolExecutor:
    """A pool of ``jobs`` worker processes that ignore Ctrl-C (the parent handles it)."""
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    return cf.ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_ignore_sigint)


@dataclass
class Workers:
    """A :class:`concurrent.futures.Executor` and what a campaign needs to know of it.

    Attributes
    ----------
    name : str
        ``"inline"``, ``"processes"`` or ``"dask"`` (``metrics.json``'s backend).
    capacity : int
        Runs kept in flight.
    executor : concurrent.futures.Executor
    renew : callable or None
        Makes a fresh executor when the current one broke (a process pool whose worker died).
    client : distributed.Client or None
        The Dask client this campaign opened (closed at the end).
    """

    name: str
    capacity: int
    executor: cf.Executor
    renew: Callable[[], cf.Executor] | None = None
    client: object = None
    _owner: dict = field(default_factory=dict, repr=False)

    def submit(self, fn, *args) -> cf.Future:
        """``fn(*args)`` on a worker."""
        future = self.executor.submit(fn, *args)
        self._owner[future] = self.executor
        return future

    def outcome(self, future: cf.Future) -> tuple[object, str | None]:
        """``(value, None)`` of a finished future, or ``(None, reason)`` when its worker died
        (a broken pool is replaced by a fresh one)."""
        owner = self._owner.pop(future, None)
        try:
            return future.result(), None
        except BrokenProcessPool:
            # a worker died (e.g. a crash inside a native solver): that pool is unusable
            if owner is self.executor and self.renew is not None:
                self.executor.shutdown(wait=False, cancel_futures=True)
                self.executor = self.renew()
            return None, "BrokenProcessPool"
        except Exception as exc:   # worker lost, deserialisation... -> recorded by the caller
            return None, f"{self.name}: {type(exc).__name__}: {exc}"

    def close(self, abort: bool = False) -> None:
        """End the workers: wait for them, or (``abort``) cancel what is pending and end them."""
        if abort:
            procs = list((getattr(self.executor, "_processes", None) or {}).values())
            for f in self._owner:    # pending runs are cancelled, on every executor
                f.cancel()
            self.executor.shutdown(wait=False)
            for p in procs:          # our own workers, by their process objects
                if p.is_alive():
                    p.terminate()
        else:
            self.executor.shutdown(wait=True)
        if self.client is not None:
            self.client.close()


def harvest(futures) -> list[tuple[cf.Future, object]]:
    """``(future, value)`` of the futures that finished without an error (used on Ctrl-C)."""
    return [(f, f.result()) for f in futures
            if f.done() and not f.cancelled() and f.exception() is None]


def dask_workers(address) -> Workers:
    """The executor of the Dask scheduler at ``address`` (``tcp://HOST:PORT``) or of a
    ``distributed.Client``; ``ValueError`` when ``distributed`` is missing or the scheduler
    cannot be reached."""
    try:
        from distributed import Client  # optional dependency
    except ImportError:
        raise ValueError("--dask needs the 'distributed' package "
                         "(pip install 'dask[distributed]')") from None
    own = None
    if isinstance(address, Client):
        client = address
    else:
        try:
            client = own = Client(address, set_as_default=False, timeout=15)
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"dask={address!r}: cannot reach the scheduler "
                             f"({type(exc).__name__}: {str(exc).splitlines()[0]})") from None
    info = client.scheduler_info()
    capacity = max(1, sum(w.get("nthreads", 1) for w in info["workers"].values()))
    return Workers("dask", capacity, client.get_executor(pure=False), client=own)


def make_workers(jobs: int | None = None, dask=None) -> Workers:
    """In this process for one job, a process pool for more (default: every core), or the
    Dask scheduler ``dask``."""
    if dask is not None:
        return dask_workers(dask)
    jobs = (os.cpu_count() or 1) if jobs is None else check_int("jobs", jobs)
    if jobs == 1:
        return Workers("inline", 1, InProcessExecutor())
    return Workers("processes", jobs, process_pool(jobs), renew=lambda: process_pool(jobs))
