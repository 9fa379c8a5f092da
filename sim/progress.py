"""Progress of long jobs on stderr, on a terminal or not: one :class:`Progress` for the campaign
runner, the capability analysis and ``vereniki run``.

On a terminal it is a tqdm bar. Elsewhere (a log file, CI, a pipe) it writes plain lines, at
least every :data:`INTERVAL_S` seconds or every :data:`STEP_FRACTION` of the total, whichever
comes first, each with done/total, the elapsed time, an ETA and the failures so far::

    [campaign] 12/40 runs (30 %), elapsed 1m05s, ETA 2m32s, 0 failed

The clock is wall-clock (``time.monotonic``, a parameter for tests) and only decides when a
line is written: it never reaches a result.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable

from tqdm import tqdm

#: Off a terminal, a line at least this often [s] ...
INTERVAL_S = 10.0
#: ... or at every this fraction of the total, whichever comes first.
STEP_FRACTION = 0.05


def format_duration(seconds: float | None) -> str:
    """``seconds`` as ``1h02m``, ``3m05s`` or ``12s`` (``?`` when unknown)."""
    if seconds is None or not math.isfinite(seconds):
        return "?"
    s = int(round(max(seconds, 0.0)))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


class Progress:
    """A progress report of ``total`` units of work.

    Parameters
    ----------
    total : int
        Units expected (may grow: :meth:`set` takes a new total).
    desc : str
        Name shown in brackets, e.g. ``"campaign"``.
    unit : str
        What a unit is (``"run"``, ``"step"``, ``"case"``).
    enabled : bool
        ``False``: silent (``--quiet``).
    file : text stream, optional
        Where it goes (default ``sys.stderr``).
    tty : bool, optional
        Whether ``file`` is a terminal (default ``file.isatty()``): a tqdm bar if so, else lines.
    clock : callable
        Seconds, monotonic (default ``time.monotonic``).
    initial : int
        Units already done (e.g. reused from disk); the ETA counts only those done here.
    """

    def __init__(self, total: int, desc: str, unit: str = "run", *, enabled: bool = True,
                 file=None, tty: bool | None = None, clock: Callable[[], float] = time.monotonic,
                 initial: int = 0):
        self.file = file if file is not None else sys.stderr
        self.desc, self.unit, self.enabled = desc, unit, enabled
        self.total, self.done, self.failed, self.note = int(total), int(initial), 0, ""
        self._initial = int(initial)
        self._clock = clock
        self._t0 = clock()
        self._last_t, self._last_done = self._t0, self.done
        if tty is None:
            tty = bool(getattr(self.file, "isatty", lambda: False)())
        self._bar = (tqdm(total=self.total, initial=self.done, desc=f"[{desc}]", unit=unit,
                          file=self.file) if enabled and tty else None)

    # -- state ---------------------------------------------------------------------------------
    def update(self, n: int = 1, failed: int = 0) -> None:
        """``n`` more units done, ``failed`` of them failed."""
        self.set(self.done + n, failed=self.failed + failed)

    def set(self, done: int, total: int | None = None, failed: int | None = None,
            note: str | None = None) -> None:
        """The state as a whole: units done, the total, failures so far and a short note."""
        self.done = int(done)
        if total is not None:
            self.total = int(total)
        if failed is not None:
            self.failed = int(failed)
        if note is not None:
            self.note = note
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.total, self._bar.n = self.total, self.done
            self._bar.set_postfix_str(self._postfix(), refresh=False)
            self._bar.refresh()
            return
        now = self._clock()
        step = max(1, math.ceil(STEP_FRACTION * self.total)) if self.total > 0 else 1
        if (now - self._last_t >= INTERVAL_S or self.done - self._last_done >= step
                or (self.done >= self.total > self._last_done)):
            self._line(now)

    def elapsed(self) -> float:
        """Seconds since the start."""
        return self._clock() - self._t0

    def eta(self) -> float | None:
        """Seconds left at the rate of the units done here, ``None`` before the first."""
        here = self.done - self._initial
        if here <= 0:
            return None
        return max(self.total - self.done, 0) * self.elapsed() / here

    def _postfix(self) -> str:
        return f"{self.failed} failed" + (f", {self.note}" if self.note else "")

    def line(self) -> str:
        """The plain line of the present state."""
        pct = f" ({100 * self.done / self.total:.0f} %)" if self.total > 0 else ""
        units = self.unit + ("s" if self.total != 1 else "")
        return (f"[{self.desc}] {self.done}/{self.total} {units}{pct}, elapsed "
                f"{format_duration(self.elapsed())}, ETA {format_duration(self.eta())}, "
                f"{self._postfix()}")

    def _line(self, now: float) -> None:
        self._last_t, self._last_done = now, self.done
        self.file.write(self.line() + "\n")
        self.file.flush()

    def close(self) -> None:
        """End the report: the bar closed, or a last line if the last state was not written."""
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.done != self._last_done:
            self._line(self._clock())
        self.enabled = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


__all__ = ["INTERVAL_S", "STEP_FRACTION", "Progress", "format_duration"]
