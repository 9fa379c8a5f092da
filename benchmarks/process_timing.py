"""What a benchmark that runs the command line in a child process measures around it: the
CPU time of the child's whole process tree and the machine's load while it runs (the machine
may be shared, and a wall time means little without the load it was measured at)."""

from __future__ import annotations

import os
import resource
import threading


def children_cpu() -> float:
    """User and system CPU time of the finished children of this process and of their own
    children (``RUSAGE_CHILDREN``) [s]: a difference around a ``subprocess`` run is the CPU of
    the command and its workers."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


class LoadSampler(threading.Thread):
    """The 1-minute load average every ``every`` seconds [s] until :meth:`stop`."""

    def __init__(self, every: float = 5.0):
        super().__init__(daemon=True)
        self.every, self.samples, self._done = every, [], threading.Event()

    def run(self) -> None:
        while not self._done.is_set():
            self.samples.append(os.getloadavg()[0])
            self._done.wait(self.every)

    def stop(self) -> dict:
        """Stop sampling: the mean and the largest sample and how many were taken."""
        self._done.set()
        self.join()
        s = self.samples or [os.getloadavg()[0]]
        return {"load_mean": sum(s) / len(s), "load_max": max(s), "load_samples": len(s)}
