"""The runs of one campaign, each run once: asked for by spec (with a priority and, optionally,
a callback that wants its record), reused from disk when resuming, executed on
:class:`sim.study.engine.executors.Workers` (longest first) and saved as they finish.

On ``KeyboardInterrupt`` the runs already finished are saved, the workers are ended and the
exception propagates. A run that cannot be saved (:class:`sim.study.engine.store.StoreError`) is kept in
memory, so the campaign goes on and its report has it; a warning says how many runs are not on
disk (``--resume`` would run those again).
"""

from __future__ import annotations

import concurrent.futures as cf
import heapq
import sys
import warnings
from collections.abc import Callable

from ...progress import Progress
from .executors import Workers, harvest
from .spec import RunSpec, execute, failed_record
from .store import RunStore, StoreError


class RunQueue:
    """Requested runs, finished records and the callbacks waiting for them.

    Parameters
    ----------
    store : RunStore
        Where finished runs are saved (and found, with ``resume``).
    resume : bool
        Reuse finished runs found on disk (failed ones too, unless ``retry_failed``).
    retry_failed : bool
        With ``resume``, run again the runs recorded as failed.

    Attributes
    ----------
    specs : dict
        Run key -> :class:`RunSpec` of every requested run.
    records : dict
        Run key -> record of every finished (or reused) run.
    executed, reused, failed : int
        Runs executed now, found on disk, and failed among both.
    unsaved : list of str
        Keys of the runs finished now that could not be written to the store.
    """

    def __init__(self, store: RunStore, resume: bool = False, retry_failed: bool = False):
        self.store, self.resume, self.retry_failed = store, resume, retry_failed
        self.specs: dict[str, RunSpec] = {}
        self.records: dict[str, dict] = {}
        self.executed = self.reused = self.failed = 0
        self.unsaved: list[str] = []
        self._waiting: dict[str, list] = {}      # key -> callbacks(record)
        self._ready: list = []                   # heap of (priority, seq, key)
        self._queued: set = set()
        self._seq = 0
        self._deliveries: list = []

    @property
    def n_queued(self) -> int:
        """Runs requested and not finished."""
        return len(self._queued)

    def request(self, spec: RunSpec, priority: float,
                callback: Callable[[dict], None] | None = None) -> None:
        """Ask for the run of ``spec`` (lower ``priority`` runs first); ``callback(record)`` is
        called once it is finished (at the next :meth:`deliver`)."""
        k = spec.key
        self.specs.setdefault(k, spec)
        if callback is not None:
            self._waiting.setdefault(k, []).append(callback)
        if k in self.records:
            self._finished(k)
            return
        if k in self._queued:
            return
        rec = self.store.load(spec) if self.resume else None
        if rec is not None and not (self.retry_failed and rec.get("status") == "failed"):
            self.records[k] = rec
            self.reused += 1
            self.failed += rec.get("status") == "failed"
            self._finished(k)
            return
        self._queued.add(k)
        self._push(k, priority)

    def _push(self, k: str, priority: float) -> None:
        self._seq += 1
        heapq.heappush(self._ready, (priority, self._seq, k))

    def _finished(self, k: str) -> None:
        for cb in self._waiting.pop(k, []):
            self._deliveries.append((cb, self.records[k]))

    def deliver(self) -> None:
        """Call the callbacks of the finished runs (they may request further runs)."""
        while self._deliveries:
            cb, rec = self._deliveries.pop(0)
            cb(rec)

    def accept(self, k: str, rec: dict, series: dict | None) -> None:
        """Save the finished run ``k`` (kept in memory when the store cannot write it)."""
        try:
            self.store.save(self.specs[k], rec, series)
        except StoreError as exc:
            if not self.unsaved:     # the first failure says why; the end of run() counts them
                warnings.warn(f"{exc}; the campaign goes on with the run in memory", stacklevel=2)
            self.unsaved.append(k)
        self.records[k] = rec
        self._queued.discard(k)
        self.executed += 1
        self.failed += rec.get("status") == "failed"
        self._finished(k)

    def run(self, workers: Workers, expected_total: Callable[[], int],
            progress: bool = True, desc: str = "campaign") -> None:
        """Execute every requested run (and those their callbacks request) on ``workers``.

        A run whose worker died is tried once more, then recorded as failed. The progress
        (:class:`sim.progress.Progress` on stderr, named ``desc``: a bar on a terminal, else a
        line every 10 s or 5 %, each with ``expected_total()``, an ETA and the failures) is
        silent when ``progress`` is false.
        """
        inflight: dict = {}
        retries: dict[str, int] = {}
        bar = Progress(expected_total(), desc, "run", enabled=progress, initial=len(self.records))
        try:
            self._show(bar, expected_total)
            while self._ready or inflight:
                while self._ready and len(inflight) < workers.capacity:
                    _, _, k = heapq.heappop(self._ready)
                    inflight[workers.submit(execute, self.specs[k])] = k
                if not inflight:
                    break
                for future in _first_done(inflight, workers.stall):
                    k = inflight.pop(future)
                    value, died = workers.outcome(future)
                    if died is not None:
                        retries[k] = retries.get(k, 0) + 1
                        if retries[k] <= 1:
                            self._push(k, 0.5)
                            continue
                        value = (failed_record(self.specs[k], f"worker process died ({died})"),
                                 None)
                    self.accept(k, *value)
                self.deliver()
                self._show(bar, expected_total)
        except BaseException:
            # save what has finished; end the workers; the caller reports the interruption
            try:
                for future, (rec, series) in harvest(list(inflight)):
                    self.accept(inflight.pop(future), rec, series)
            finally:
                workers.close(abort=True)
                bar.close()
            # whatever ``progress`` says: the user must learn how to continue
            sys.stderr.write(f"\n[campaign] interrupted: {len(self.records)} finished run(s) "
                             f"are in {self.store.dir}; run again with --resume to finish\n")
            raise
        bar.close()
        workers.close()
        if self.unsaved:
            warnings.warn(f"{len(self.unsaved)} finished run(s) could not be written to "
                          f"{self.store.dir}: they are in this campaign's report but a --resume "
                          f"would run them again", stacklevel=2)

    def _show(self, bar: Progress, expected_total) -> None:
        bar.set(len(self.records), total=expected_total(), failed=self.failed,
                note=f"{self.reused} from disk")


def _first_done(futures, stall: Callable[[], None] | None = None) -> set:
    """The futures of ``futures`` that are done, waiting for the first one (and calling
    ``stall()`` every second meanwhile: it raises when they can never finish)."""
    while True:
        done, _ = cf.wait(list(futures), timeout=None if stall is None else 1.0,
                          return_when=cf.FIRST_COMPLETED)
        if done:
            return done
        stall()
