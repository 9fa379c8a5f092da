"""The per-direction search of the dynamic capability: the largest wind speed of the intensity
scale at which the platform stays inside its footprint (:mod:`.footprint`).

:class:`LimitSearch` starts from the static limit and uses how close each run came: the
*excursion ratio* ``q`` (largest radius over the footprint's, or heading error over its tolerance,
whichever is larger; ``q <= 1`` passes). While the jets have thrust to spare the excursion
follows the load, which grows as the wind speed squared (the wind load is quadratic and the
current is constant; measured with MB-PID at 0 deg: 2.5, 3.6, 4.3 and 4.7 m at 10, 12, 13.2 and
13.5 m/s, i.e. ``q`` ~ ``U^2``), so ``q(U)`` is close to a straight line in ``U^2``:

1. the first probe is given (clamped to the scale): the static limit of the same case and
   direction, or the neighbouring direction's dynamic limit scaled by the ratio of the two
   static limits (:class:`~.config.CapabilityConfig`'s ``search_start``);
2. until a pass lies below a fail, the next probe is where that line through the origin reaches
   ``q = 1``, ``U sqrt(1/q)``, kept within a factor ``grow`` (1.5) of the last probe (a
   saturated run's ``q`` is far above the line, and is capped at 2);
3. once bracketed, regula falsi on ``q - 1`` in ``U^2`` between the largest pass and the smallest
   fail (``q`` capped at 2, where the platform has drifted off), kept inside the middle 60 % of the
   bracket so that it shrinks by at least a fifth per run (bisection where the same end moved
   twice in a row: regula falsi's one-sided stall), until the bracket is at most
   ``tolerance`` wide (default 0.5 m/s: a sixth of the ~3 m/s between the Beaufort rows around
   the limits).

Typically four to five runs per case and direction from the static limit (bisection from a
fixed bracket needs five or six at the same tolerance), about three from the neighbour's limit
(``benchmarks/capability_nmpc.py`` measures both on the NMPC's full analysis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from model.validation import check_finite, check_int, check_range


@dataclass
class LimitSearch:
    """The limiting wind speed of one (case, direction).

    Attributes
    ----------
    start : float
        First probe [m/s] (the static limit, or the neighbour's), clamped to ``[floor, top]``.
    floor, top : float
        The scale's lowest and highest wind speed [m/s].
    tolerance : float
        Bracket width at which the search stops [m/s], > 0.
    grow : float
        Factor of the bracketing steps [-], > 1.
    max_evals : int
        Most runs of this search.
    evals : list of (float, bool, dict)
        Wind speed, passed, and the run's summary, in the order run.
    next_speed : float or None
        The next probe [m/s]; ``None`` once done.
    """

    start: float
    floor: float
    top: float
    tolerance: float = 0.5
    grow: float = 1.5
    max_evals: int = 10
    evals: list = field(default_factory=list)
    next_speed: float | None = None
    message: str = ""
    _bracketed_at: int | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        check_finite("start", self.start)
        check_range("floor", self.floor, 0.0, self.top, " m/s")
        check_range("tolerance", self.tolerance, 0.0, 100.0, " m/s", low_open=True)
        check_range("grow", self.grow, 1.0, 10.0, low_open=True)
        check_int("max_evals", self.max_evals, 1, 100)
        self.next_speed = min(max(float(self.start), self.floor), self.top)

    @property
    def done(self) -> bool:
        return self.next_speed is None

    @property
    def passed_speeds(self) -> list:
        return [v for v, ok, _ in self.evals if ok]

    @property
    def failed_speeds(self) -> list:
        return [v for v, ok, _ in self.evals if not ok]

    @property
    def limit(self) -> float:
        """The largest wind speed held [m/s]: the largest pass below the smallest fail (0 where
        not even the scale's floor is held)."""
        fails = self.failed_speeds
        cap = min(fails) if fails else float("inf")
        held = [v for v in self.passed_speeds if v < cap]
        return max(held) if held else 0.0

    @property
    def limit_run(self) -> dict | None:
        """The summary of the run at :attr:`limit` (``None`` where nothing passed)."""
        for v, ok, summary in self.evals:
            if ok and v == self.limit:
                return summary
        return None

    def update(self, speed: float, passed: bool, summary: dict) -> None:
        """Record the probe at ``speed`` and choose the next one."""
        self.evals.append((float(speed), bool(passed), summary))
        lo, fails = self.limit, self.failed_speeds
        hi = min(fails) if fails else None
        if len(self.evals) >= self.max_evals:
            self._finish(f"stopped after {self.max_evals} runs")
        elif hi is None:                                     # every probe held: grow
            if lo >= self.top:
                self._finish("held at the top of the intensity scale")
            else:
                self.next_speed = min(self._predict(speed, summary, 1.0, self.grow), self.top)
        elif lo == 0.0 and not self.passed_speeds:           # every probe failed: shrink
            if hi <= self.floor:
                self._finish("not held at the scale's lowest wind speed")
            else:
                self.next_speed = max(self._predict(speed, summary, 1.0 / self.grow, 1.0),
                                      self.floor)
        elif hi - lo <= self.tolerance:
            self._finish(f"bracket [{lo:.2f}, {hi:.2f}] m/s")
        else:
            self.next_speed = self._regula_falsi(lo, hi)

    @staticmethod
    def _ratio(summary: dict) -> float | None:
        q = (summary or {}).get("excursion_ratio")
        return min(float(q), 2.0) if q is not None and q > 0 and math.isfinite(q) else None

    def _predict(self, speed: float, summary: dict, low: float, high: float) -> float:
        """``speed sqrt(1/q)`` (``q ~ U^2``), within [low, high] times ``speed`` (the factor's
        bound itself where the run has no ratio, e.g. it failed)."""
        q = self._ratio(summary)
        factor = math.sqrt(1.0 / q) if q is not None else (high if high > 1.0 else low)
        # never the same speed again: at least a tenth of the tolerance away
        factor = min(max(factor, low), high)
        step = max(abs(factor - 1.0) * speed, 0.1 * self.tolerance)
        return speed + step if high > 1.0 else speed - step

    def _regula_falsi(self, lo: float, hi: float) -> float:
        """The zero of ``q - 1`` on the line in ``U^2`` between the bracket's ends, kept in the
        middle 60 % of the bracket (bisection where a ratio is missing)."""
        q_lo = self._ratio(self._summary_at(lo, True))
        q_hi = self._ratio(self._summary_at(hi, False))
        w = hi - lo
        if self._bracketed_at is None:
            self._bracketed_at = len(self.evals)
        last = [ok for _, ok, _ in self.evals[self._bracketed_at:][-2:]]
        if q_lo is None or q_hi is None or q_hi <= q_lo or (len(last) == 2 and last[0] == last[1]):
            return 0.5 * (lo + hi)        # no line, or the same end moved twice: bisect
        u2 = lo**2 + (1.0 - q_lo) * (hi**2 - lo**2) / (q_hi - q_lo)
        return min(max(math.sqrt(max(u2, 0.0)), lo + 0.2 * w), hi - 0.2 * w)

    def _summary_at(self, speed: float, passed: bool) -> dict:
        for v, ok, summary in self.evals:
            if v == speed and ok == passed:
                return summary
        return {}

    def _finish(self, message: str) -> None:
        self.next_speed, self.message = None, message

    def expected_remaining(self) -> int:
        """About how many runs this search still asks for (for the progress bar)."""
        return 0 if self.done else max(1, 5 - len(self.evals))
