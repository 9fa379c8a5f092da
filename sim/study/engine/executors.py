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
(only the compute-time metrics in :data:`sim.study.engine.spec.TIMING_KEYS` do). :class:`Workers`
holds the executor with the few things the scheduler needs: how many runs to keep in flight,
a fresh pool after a worker died, and how to end the workers on Ctrl-C.
"""

from __future__ import annotations

import asyncio
import atexit
import concurrent.futures as cf
import contextlib
import logging
import multiprocessing as mp
import os
import signal
import socket
import time
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field

from model.validation import check_int, check_range

from ...limits import DASK_TIMEOUT_MAX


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
    stall : callable or None
        Called while the queue waits; raises ``ValueError`` when the runs can never finish
        (every Dask worker left and none came back in time).
    close_timeout : float
        Seconds :meth:`close` waits for the Dask client to close [s].
    """

    name: str
    capacity: int
    executor: cf.Executor
    renew: Callable[[], cf.Executor] | None = None
    client: object = None
    stall: Callable[[], None] | None = None
    close_timeout: float = 10.0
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
            results = getattr(self.executor, "_result_queue", None)
            for f in self._owner:    # pending runs are cancelled, on every executor
                f.cancel()
            self.executor.shutdown(wait=False)
            for p in procs:          # our own workers, by their process objects
                if p.is_alive():
                    p.terminate()
            for p in procs:
                p.join()
            if procs and results is not None:
                # a worker ended while sending a run's result leaves half a message in the
                # pipe, and the pool's thread waits for the rest, which would hold the
                # process at exit: with the workers gone, closing the parent's writing end
                # turns that wait into an end of file
                results._writer.close()
        else:
            self.executor.shutdown(wait=True)
        if self.client is not None:
            _close_client(self.client, self.close_timeout)

    def __enter__(self) -> Workers:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        # after RunQueue.run closed them this is a no-op; on an early error it ends them
        self.close(abort=exc_type is not None)


def harvest(futures) -> list[tuple[cf.Future, object]]:
    """``(future, value)`` of the futures that finished without an error (used on Ctrl-C)."""
    return [(f, f.result()) for f in futures
            if f.done() and not f.cancelled() and f.exception() is None]


@dataclass(frozen=True)
class DaskTimeouts:
    """How long a campaign waits for a Dask scheduler before it gives up with a clear error.

    Attributes
    ----------
    connect : float
        Reaching the scheduler: the TCP connection, Dask's handshake and its identity reply [s]
        (> 0). A scheduler on a LAN answers in milliseconds; 10 s leaves room for a loaded
        machine and fails fast on a closed port, a wrong host or a listener that is not Dask.
    workers : float
        Waiting for the first worker, at the start and whenever every worker has left during the
        campaign [s] (> 0). 30 s covers workers started together with the scheduler (they
        register within seconds) without leaving a campaign hanging at 0 runs.
    """

    connect: float = 10.0
    workers: float = 30.0

    def __post_init__(self):
        for name in ("connect", "workers"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TypeError(f"dask timeout {name}={value!r} must be a number of seconds")
            check_range(f"dask timeout {name}", value, 0.0, DASK_TIMEOUT_MAX, " s",
                        low_open=True)


def _dask_address(address) -> tuple[str, str, int | None]:
    """``address`` checked for the shape ``SCHEME://HOST:PORT`` (``tcp://`` by default):
    ``(address, host, port)``; an in-process scheduler's ``inproc://...`` has no port."""
    from distributed.comm.addressing import get_address_host_port, parse_address  # optional dep
    if not isinstance(address, str):
        raise TypeError(f"dask={address!r}: a scheduler address (tcp://HOST:PORT) or a "
                        f"distributed.Client is required")
    try:
        scheme, loc = parse_address(address)
        if scheme == "inproc":    # LocalCluster(processes=False): in this process
            return address, loc, None
        host, port = get_address_host_port(address)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"dask={address!r} is not a scheduler address: {exc} "
                         f"(expected tcp://HOST:PORT)") from None
    if not 0 < port < 65536:
        raise ValueError(f"dask={address!r}: port {port} is outside [1, 65535]")
    return (address if "://" in address else f"{scheme}://{address}"), host, port


def _listening(address: str, host: str, port: int, timeout: float) -> None:
    """``ValueError`` unless something accepts a TCP connection at ``host:port`` (a refused or
    unroutable address fails at once, not after Dask's retries)."""
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except ConnectionRefusedError:
        raise ValueError(f"dask={address!r}: nothing listens there (connection "
                         f"refused)") from None
    except TimeoutError:
        raise ValueError(f"dask={address!r}: no answer within {timeout:g} s (see "
                         f"--dask-timeout)") from None
    except OSError as exc:        # unknown host, network unreachable, ...
        raise ValueError(f"dask={address!r}: cannot connect ({type(exc).__name__}: "
                         f"{exc.strerror or exc})") from None


async def _identity(address: str, timeout: float) -> dict:
    """The identity reply of the Dask server at ``address`` (connection and handshake included)."""
    from distributed.comm import connect  # optional dependency
    comm = await connect(address, timeout=timeout)
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def _probe(address: str, timeout: float) -> dict:
    """The identity of the server at ``address`` within ``timeout`` seconds; ``ValueError``
    naming what went wrong otherwise (nothing listening, a listener that is not Dask, ...)."""
    def ask():
        return asyncio.run(asyncio.wait_for(_identity(address, timeout), timeout))

    # a thread of its own: the caller may already run an event loop (a notebook)
    with cf.ThreadPoolExecutor(1) as pool, _quiet_distributed():
        try:
            reply = pool.submit(ask).result()
        except (TimeoutError, asyncio.TimeoutError):
            raise ValueError(f"dask={address!r}: something listens there but no Dask scheduler "
                             f"answered within {timeout:g} s (is it the scheduler's address? "
                             f"see --dask-timeout)") from None
        except Exception as exc:   # refused, reset, not Dask's protocol (garbage frame sizes)
            why = str(exc).splitlines()[0] if str(exc) else ""
            raise ValueError(f"dask={address!r}: cannot reach a Dask scheduler "
                             f"({type(exc).__name__}{': ' + why if why else ''})") from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        kind = reply.get("type") if isinstance(reply, dict) else type(reply).__name__
        raise ValueError(f"dask={address!r} is not a Dask scheduler (it answered as {kind})")
    return reply


@contextlib.contextmanager
def _quiet_distributed():
    """``distributed``'s loggers silenced: its failures are reported by us, in one line."""
    log = logging.getLogger("distributed")
    level = log.level
    log.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        log.setLevel(level)


def _close_client(client, timeout: float) -> None:
    """Close ``client`` within ``timeout`` seconds, quietly (the scheduler may be gone)."""
    with _quiet_distributed(), contextlib.suppress(Exception):
        client.close(timeout=timeout)


def _wait_for_a_worker(client, address, timeout: float) -> None:
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, asyncio.TimeoutError):
        raise ValueError(f"dask={address!r}: the scheduler has no worker after {timeout:g} s "
                         f"(start one with `dask worker {address}`; see "
                         f"--dask-worker-timeout)") from None


def check_scheduler(address, timeouts: DaskTimeouts | None = None) -> None:
    """``ValueError`` unless a Dask scheduler answers at ``address`` within
    ``timeouts.connect`` (no client is opened): what a campaign checks before it builds its
    controllers, so that a wrong address fails at once and not after the compiles. A
    ``distributed.Client`` is accepted as it is."""
    timeouts = DaskTimeouts() if timeouts is None else timeouts
    try:
        from distributed import Client  # optional dependency
    except ImportError:
        raise ValueError("--dask needs the 'distributed' package "
                         "(pip install 'dask[distributed]')") from None
    if isinstance(address, Client):
        return
    address, host, port = _dask_address(address)
    if address.startswith(("tcp://", "tls://")):
        _listening(address, host, port, timeouts.connect)
    if port is not None:
        _probe(address, timeouts.connect)


def dask_workers(address, timeouts: DaskTimeouts | None = None) -> Workers:
    """The executor of the Dask scheduler at ``address`` (``tcp://HOST:PORT``) or of a
    ``distributed.Client``, once it has at least one worker.

    Parameters
    ----------
    address : str or distributed.Client
    timeouts : DaskTimeouts, optional
        Connecting (and the scheduler's reply) and waiting for a worker; default
        :class:`DaskTimeouts` ``()`` (10 s, 30 s).

    Raises
    ------
    ValueError
        ``distributed`` is missing, ``address`` is malformed, nothing answers there within
        ``timeouts.connect``, what answers is not a Dask scheduler, or no worker joined within
        ``timeouts.workers``. The client opened here is closed before.
    """
    timeouts = DaskTimeouts() if timeouts is None else timeouts
    if not isinstance(timeouts, DaskTimeouts):
        raise TypeError(f"timeouts={timeouts!r} must be a DaskTimeouts")
    try:
        from distributed import Client  # optional dependency
    except ImportError:
        raise ValueError("--dask needs the 'distributed' package "
                         "(pip install 'dask[distributed]')") from None
    own = None
    if isinstance(address, Client):
        client = address
    else:
        address, host, port = _dask_address(address)
        if address.startswith(("tcp://", "tls://")):
            _listening(address, host, port, timeouts.connect)
        if port is not None:     # before any Client: a failed one would leak threads
            _probe(address, timeouts.connect)
        try:
            with _quiet_distributed():
                client = own = Client(address, set_as_default=False, timeout=timeouts.connect)
        except Exception as exc:
            raise ValueError(f"dask={address!r}: cannot connect a client ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
        # closed at exit even when the caller fails before Workers.close (no teardown noise)
        atexit.register(_close_client, own, timeouts.connect)
    try:
        _wait_for_a_worker(client, address, timeouts.workers)
        info = client.scheduler_info()
    except BaseException:
        if own is not None:
            _close_client(own, timeouts.connect)
        raise
    capacity = max(1, sum(w.get("nthreads", 1) for w in info["workers"].values()))
    return Workers("dask", capacity, client.get_executor(pure=False), client=own,
                   stall=_worker_watch(client, address, timeouts.workers),
                   close_timeout=timeouts.connect)


def _worker_watch(client, address, timeout: float) -> Callable[[], None]:
    """A check for the queue: ``ValueError`` once the scheduler had no worker for ``timeout`` s
    (every worker left mid-campaign: the pending runs would wait forever)."""
    since = [None]

    def check() -> None:
        try:
            n = len(client.scheduler_info()["workers"])
        except Exception:     # the scheduler itself is gone: its futures will fail on their own
            return
        if n:
            since[0] = None
            return
        since[0] = since[0] or time.monotonic()
        if time.monotonic() - since[0] > timeout:
            raise ValueError(f"dask={address!r}: every worker left and none joined within "
                             f"{timeout:g} s")
    return check


def make_workers(jobs: int | None = None, dask=None,
                 dask_timeouts: DaskTimeouts | None = None) -> Workers:
    """In this process for one job, a process pool for more (default: every core), or the
    Dask scheduler ``dask`` (see :func:`dask_workers` and its ``timeouts``)."""
    if dask is not None:
        return dask_workers(dask, dask_timeouts)
    jobs = (os.cpu_count() or 1) if jobs is None else check_int("jobs", jobs)
    if jobs == 1:
        return Workers("inline", 1, InProcessExecutor())
    return Workers("processes", jobs, process_pool(jobs), renew=lambda: process_pool(jobs))
