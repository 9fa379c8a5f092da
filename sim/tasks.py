"""The tasks of Sec. V as data.

* Task A: start at (-20, -20) m, heading -20 deg; enter and stay in the 5 m circle around (0, 0)
  at 0 deg +- 10 deg.
* Task B: start at (0, 0) m, heading 5 deg; stay in the circle at 0 deg +- 10 deg under the
  disturbances. The paper's "psi_R = 5 deg" for Task B is read as the start heading (the target
  heading is 0 deg, as its text says twice).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from model.validation import check_choice, check_positive, check_vector
from ocp.interface import ControlProblem


@dataclass(frozen=True)
class Task:
    """One DP task.

    Attributes
    ----------
    name : str
        ``"A"`` or ``"B"`` (or a user's name).
    eta_start : tuple
        Start pose (x [m], y [m], psi [rad]).
    eta_target : tuple
        Target pose (x [m], y [m], psi [rad]).
    t_final : float
        Duration T [s].
    target_radius : float
        Radius of the target circle [m].
    heading_tolerance : float
        Heading tolerance [rad].
    disturbance_direction : float
        Default direction [rad, in {I}] *towards which* wind, waves and current push: for Task A
        from the target towards the start (against the motion), for Task B along -x (a fixed,
        documented choice).
    """

    name: str
    eta_start: tuple
    eta_target: tuple = (0.0, 0.0, 0.0)
    t_final: float = 600.0
    target_radius: float = 5.0
    heading_tolerance: float = math.radians(10.0)
    disturbance_direction: float = math.pi

    def __post_init__(self) -> None:
        object.__setattr__(self, "eta_start", tuple(check_vector("eta_start", self.eta_start, 3)))
        object.__setattr__(self, "eta_target",
                           tuple(check_vector("eta_target", self.eta_target, 3)))
        check_positive("t_final", self.t_final, " s")
        check_positive("target_radius", self.target_radius, " m")
        check_positive("heading_tolerance", self.heading_tolerance, " rad")

    def problem(self) -> ControlProblem:
        """The controller's view of the task."""
        return ControlProblem(self.name, np.array(self.eta_start), np.array(self.eta_target),
                              self.t_final, self.target_radius, self.heading_tolerance)

    def with_duration(self, t_final: float) -> Task:
        """Copy with another duration."""
        import dataclasses

        return dataclasses.replace(self, t_final=t_final)


def _towards(start, target) -> float:
    return math.atan2(start[1] - target[1], start[0] - target[0])


TASKS: dict[str, Task] = {
    "A": Task("A", (-20.0, -20.0, math.radians(-20.0)),
              disturbance_direction=_towards((-20.0, -20.0), (0.0, 0.0))),
    "B": Task("B", (0.0, 0.0, math.radians(5.0)), disturbance_direction=math.pi),
}


def get_task(name: str) -> Task:
    """Task by name; ``ValueError`` naming the known ones otherwise."""
    return TASKS[check_choice("task", name, TASKS)]
