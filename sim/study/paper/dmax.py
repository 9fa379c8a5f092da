"""The Task B protocol's same-``d_max`` tuning search (Sec. V-B): one controller's
``aggressiveness`` scale that gives a wanted maximum distance from the target."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from model.validation import check_int, check_positive


@dataclass
class DmaxSearch:
    """Find the ``aggressiveness`` scale that gives ``d_max = target`` (Task B protocol).

    ``d_max`` falls as the scale grows. The search brackets the root of
    ``f(s) = log(d_max(s) / target)`` in ``log s`` (geometric steps from ``s = 1``, sized by a
    power-law guess ``d_max ~ s^-1.5`` or the observed slope, overshooting by 15 % so that one
    step usually brackets) and then bisects the bracket; where the secant through the two
    evaluations closest to the target falls inside the bracket it replaces the midpoint
    (``d_max(s)`` is nearly a straight line in log-log coordinates), which cuts the number of
    600 s runs from ~7 to ~4. It stops when ``|d_max - target| <= tolerance``, after
    ``max_evals`` runs, or at the scale bounds; the closest evaluation is the result.

    Attributes
    ----------
    target : float
        Wanted d_max [m].
    tolerance : float
        Accepted |d_max - target| [m].
    max_evals : int
        Runs allowed.
    bounds : tuple of float
        Smallest and largest scale tried [-].
    """

    target: float
    tolerance: float = 0.25
    max_evals: int = 8
    bounds: tuple = (1.0 / 256.0, 256.0)
    evals: list = field(default_factory=list)
    done: bool = False
    matched: bool = False
    message: str = ""
    next_scale: float | None = 1.0

    def __post_init__(self) -> None:
        check_positive("target", self.target, " m")
        check_positive("tolerance", self.tolerance, " m")
        check_int("max_evals", self.max_evals)

    @property
    def best(self) -> tuple[float, float] | None:
        ok = [(s, d) for s, d in self.evals if d is not None]
        return min(ok, key=lambda e: abs(e[1] - self.target)) if ok else None

    def _finish(self, matched: bool, message: str) -> None:
        self.done, self.matched, self.message, self.next_scale = True, matched, message, None

    def update(self, scale: float, d_max: float | None, error: str | None = None) -> None:
        """Record the run at ``scale`` and choose the next scale (or finish)."""
        self.evals.append((scale, d_max))
        if d_max is None or not math.isfinite(d_max) or d_max <= 0:
            self._finish(False, f"run at aggressiveness {scale:g} failed: {error}")
            return
        if abs(d_max - self.target) <= self.tolerance:
            self._finish(True, f"d_max {d_max:.2f} m within {self.tolerance:g} m of "
                         f"{self.target:g} m after {len(self.evals)} run(s)")
            return
        if len(self.evals) >= self.max_evals:
            b = self.best
            self._finish(False, f"not within {self.tolerance:g} m after {self.max_evals} runs; "
                         f"closest d_max {b[1]:.2f} m at {b[0]:g}")
            return
        pts = [(math.log(s), math.log(d / self.target)) for s, d in self.evals if d]
        pos = [p for p in pts if p[1] > 0]        # scale too small (d_max too large)
        neg = [p for p in pts if p[1] < 0]        # scale too large
        lo, hi = (math.log(b) for b in self.bounds)
        if pos and neg:
            a = max(pos, key=lambda p: p[0])      # tightest bracket [a, b] in log s
            b = min(neg, key=lambda p: p[0])
            if b[0] - a[0] < 1e-4:
                bb = self.best
                self._finish(False, f"bracket collapsed at aggressiveness {bb[0]:g} "
                             f"(d_max not monotonic?); closest d_max {bb[1]:.2f} m")
                return
            # secant through the two evaluations closest to the target; bisection when it
            # leaves the bracket (log-log d_max(s) is close to a straight line)
            (x1, f1), (x2, f2) = sorted(pts, key=lambda p: abs(p[1]))[:2]
            x = x1 - f1 * (x2 - x1) / (f2 - f1) if f2 != f1 else math.nan
            w = b[0] - a[0]
            inside = math.isfinite(x) and a[0] + 0.02 * w < x < b[0] - 0.02 * w
            nxt = x if inside else 0.5 * (a[0] + b[0])
        else:
            # extrapolate along the observed (or assumed) log-log slope to a bracketing scale
            x0, f0 = (max(pos) if pos else min(neg))
            if pos:
                frontier = sorted(pts)[-3:]
            else:
                frontier = sorted(pts)[:3][::-1]          # from large to small scales
            slopes = [(fb - fa) / (xb - xa)
                      for (xa, fa), (xb, fb) in zip(frontier, frontier[1:], strict=False) if xb != xa]
            if len(slopes) >= 2 and all(sl > -0.3 for sl in slopes[-2:]) and \
                    slopes[-1] >= slopes[-2]:
                # two frontier steps on which d_max hardly moved, the latter not steeper: it
                # saturates, the target is out of reach of this scale
                bb = self.best
                self._finish(False, f"d_max saturates near {bb[1]:.2f} m as the aggressiveness "
                             f"goes to {'large' if pos else 'small'} values: {self.target:g} m is "
                             "out of reach of this controller's aggressiveness scale")
                return
            if slopes:
                raw = slopes[-1]
                slope = min(max(raw, -4.0), -0.3) if raw < 0 else -1.5
            else:
                slope = -1.5
            step = -f0 / slope
            step = math.copysign(min(max(abs(step) * 1.15, math.log(1.3)), math.log(8.0)), step)
            nxt = x0 + step
            if (nxt > hi and x0 >= hi - 1e-9) or (nxt < lo and x0 <= lo + 1e-9):
                bb = self.best
                self._finish(False, f"d_max {bb[1]:.2f} m cannot reach {self.target:g} m within "
                             f"aggressiveness bounds {self.bounds[0]:g}..{self.bounds[1]:g}")
                return
            nxt = min(max(nxt, lo), hi)
        # a float with few digits: readable file names and reproducible hashes
        self.next_scale = float(f"{math.exp(nxt):.6g}")
        if any(abs(self.next_scale - s) < 1e-12 for s, _ in self.evals):
            bb = self.best
            self._finish(False, f"search stalled at aggressiveness {self.next_scale:g}; "
                         f"closest d_max {bb[1]:.2f} m")

    def to_dict(self) -> dict:
        b = self.best
        return {"target_d_max_m": self.target, "tolerance_m": self.tolerance,
                "matched": self.matched, "aggressiveness": b[0] if b else None,
                "d_max_m": b[1] if b else None, "message": self.message,
                "evaluations": [{"aggressiveness": s, "d_max_m": d} for s, d in self.evals]}
