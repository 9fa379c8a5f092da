"""The back-end of ``notebooks/capability.ipynb``: what it runs in full and in quick mode
(:class:`CapabilityNotebookPlan`) and the sentences it prints from the numbers.

Full mode: the static capability over 36 directions, the dynamic one for MB-PID and the
Laguerre MPC, intact, over the four main directions (0, 90, 180, 270 deg), 600 s runs judged after
200 s (``vereniki capability --quick``'s runs; the failures and all 36 directions are
``vereniki capability --dynamic``'s, too long for a notebook). Quick mode
(``VERENIKI_QUICK=1``, the tests): two directions, MB-PID intact, 300 s runs judged after
150 s, at most three runs per direction: it shows the pipeline, not the capability (the start-up
transient needs about 150 s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocp.registry import label as controller_label

from ..notebooks.plan import quick_mode
from .config import QUICK_DURATION_S, QUICK_SETTLING_TIME_S, CapabilityConfig
from .dynamic import SearchSettings
from .figures import CASE_LABEL
from .result import DEFAULT_DIRECTIONS, QUICK_DIRECTIONS


@dataclass(frozen=True)
class CapabilityNotebookPlan:
    """What the capability notebook runs.

    Attributes
    ----------
    quick : bool
        Quick mode (``VERENIKI_QUICK=1``).
    static : CapabilityConfig
        The static analysis's settings.
    dynamic : CapabilityConfig
        The dynamic analysis's settings (its directions, controllers, footprint, runs).
    cases : tuple of str
        The cases of the dynamic analysis.
    search : SearchSettings
    """

    quick: bool
    static: CapabilityConfig
    dynamic: CapabilityConfig
    cases: tuple
    search: SearchSettings

    def describe(self) -> str:
        """One sentence saying what this plan runs."""
        mode = ("QUICK mode (VERENIKI_QUICK=1): two directions, short runs, at most three "
                "runs per direction; the numbers illustrate the pipeline, they are no capability"
                if self.quick else "full mode")
        d = self.dynamic
        return (f"{mode}. Static: {len(self.static.directions_deg)} directions; dynamic: "
                f"{', '.join(controller_label(c) for c in d.controllers)} on "
                f"{len(d.directions_deg)} directions, cases {', '.join(self.cases)}, "
                f"{d.duration_s:g} s runs judged after {d.settling_time_s:g} s.")


def notebook_plan(quick: bool | None = None) -> CapabilityNotebookPlan:
    """The plan of the notebook (``quick`` default: :func:`sim.study.notebooks.plan.quick_mode`)."""
    quick = quick_mode() if quick is None else quick
    if quick:
        dyn = CapabilityConfig(directions_deg=(0.0, 90.0), dynamic=True,
                               controllers=("mbpid",), duration_s=300.0, settling_time_s=150.0)
        return CapabilityNotebookPlan(True, CapabilityConfig(directions_deg=QUICK_DIRECTIONS),
                                      dyn, ("intact",), SearchSettings(max_evals=3))
    dyn = CapabilityConfig(directions_deg=(0.0, 90.0, 180.0, 270.0), dynamic=True,
                           controllers=("mbpid", "lmpc"), duration_s=QUICK_DURATION_S,
                           settling_time_s=QUICK_SETTLING_TIME_S)
    return CapabilityNotebookPlan(False, CapabilityConfig(directions_deg=DEFAULT_DIRECTIONS),
                                  dyn, ("intact",), SearchSettings())


def static_against_dynamic(static: dict, dynamic: dict, case: str = "intact") -> str:
    """One sentence per controller: how much the static limit over- or under-states what the
    controller holds (``static``: case -> curve; ``dynamic``: controller -> case -> curve),
    on the directions both have."""
    if case not in static:
        return f"No static {CASE_LABEL.get(case, case)} curve."
    s = static[case]
    lines = []
    for name, curves in dynamic.items():
        if case not in curves:
            lines.append(f"- {controller_label(name)}: {CASE_LABEL.get(case, case)} not run.")
            continue
        d = curves[case]
        st = np.array([s.limit_wind_speed_m_s[int(np.argmin(np.abs(np.asarray(s.directions_deg)
                                                                   - x)))]
                       for x in d.directions_deg])
        dy = np.asarray(d.limit_wind_speed_m_s)
        ratio = dy / np.where(st > 0, st, np.nan)
        word = "under" if np.nanmean(ratio) > 1 else "over"
        lines.append(f"- {controller_label(name)} ({CASE_LABEL.get(case, case)}): the dynamic "
                     f"limit is {np.nanmin(ratio):.2f} to {np.nanmax(ratio):.2f} times the static "
                     f"one (mean {np.nanmean(ratio):.2f}; lowest DP number {min(d.dp_number)} "
                     f"against {min(s.dp_number)} static): the quasi-static method {word}states "
                     "what it holds here.")
    return "\n".join(lines)


def most_weather(dynamic: dict, case: str = "intact") -> str:
    """Which controller holds the most weather: the mean limit over the directions."""
    means = {n: float(np.mean(c[case].limit_wind_speed_m_s)) for n, c in dynamic.items()
             if case in c}
    if not means:
        return "No controller ran this case."
    best = max(means, key=means.get)
    rest = ", ".join(f"{controller_label(n)} {v:.1f} m/s" for n, v in means.items())
    return (f"Mean limiting wind over the directions ({CASE_LABEL.get(case, case)}): {rest}; "
            f"{controller_label(best)} holds the most weather.")
