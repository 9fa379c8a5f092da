"""The tasks of Sec. V as data.

* Task A: start at (-20, -20) m, heading -20 deg; enter and stay in the 5 m circle around (0, 0)
  at 0 deg +- 10 deg.
* Task B: start at (0, 0) m, heading 5 deg; stay in the circle at 0 deg +- 10 deg under the
  disturbances. The paper's "psi_R = 5 deg" for Task B is read as the start heading (the target
  heading is 0 deg, as its text says twice).
* ``step`` (not the paper's; the parasitic-thrust study, :mod:`sim.study.parasitic.study`):
  Task B's station with the target stepped 20 m behind the platform, so that the required
  force reverses (back towards the target, then braking, then holding against the sea).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from model.validation import check_choice, check_finite, check_range
from ocp.interface import ControlProblem

from .limits import T_FINAL_MAX


@dataclass(frozen=True, init=False, eq=False)
class Task:
    """One DP task: the controller's :class:`ocp.interface.ControlProblem` plus what only the
    simulator needs.

    Parameters
    ----------
    name : str
        ``"A"`` or ``"B"`` (or a user's name).
    eta_start : sequence of 3 float
        Start pose (x [m], y [m], psi [rad]).
    eta_target : sequence of 3 float
        Target pose (x [m], y [m], psi [rad]); default the origin at heading 0.
    disturbance_direction : float
        Default direction [rad, in {I}] *towards which* wind, waves and current push: for Task A
        from the target towards the start (against the motion), for Task B along -x (a fixed,
        documented choice).
    **problem
        ``t_final`` [s], ``target_radius`` [m], ``heading_tolerance`` [rad]: the other fields of
        the :class:`~ocp.interface.ControlProblem` (its defaults and validation).

    Attributes
    ----------
    control : ocp.interface.ControlProblem
        The controller's view of the task; ``name``, ``eta_start``, ``eta_target``,
        ``t_final``, ``target_radius`` and ``heading_tolerance`` read from it (the poses as
        tuples of float).
    disturbance_direction : float
        As above [rad].
    """

    control: ControlProblem
    disturbance_direction: float

    def __init__(self, name: str, eta_start, eta_target=(0.0, 0.0, 0.0), *,
                 disturbance_direction: float = math.pi, **problem):
        object.__setattr__(self, "control", ControlProblem(name, eta_start, eta_target, **problem))
        object.__setattr__(self, "disturbance_direction",
                           check_finite("disturbance_direction", disturbance_direction))

    @classmethod
    def from_problem(cls, problem: ControlProblem, disturbance_direction: float = math.pi) -> Task:
        """The task of ``problem`` with the disturbances pushing towards ``disturbance_direction``."""
        return cls(problem.name, problem.eta_start, problem.eta_target,
                   disturbance_direction=disturbance_direction, t_final=problem.t_final,
                   target_radius=problem.target_radius, heading_tolerance=problem.heading_tolerance)

    name = property(lambda self: self.control.name, doc="Task name.")
    eta_start = property(lambda self: tuple(float(v) for v in self.control.eta_start),
                         doc="Start pose (x [m], y [m], psi [rad]).")
    eta_target = property(lambda self: tuple(float(v) for v in self.control.eta_target),
                          doc="Target pose (x [m], y [m], psi [rad]).")
    t_final = property(lambda self: self.control.t_final, doc="Duration T [s].")
    target_radius = property(lambda self: self.control.target_radius,
                             doc="Radius of the target circle [m].")
    heading_tolerance = property(lambda self: self.control.heading_tolerance,
                                 doc="Heading tolerance [rad].")

    def _key(self) -> tuple:
        return (self.name, self.eta_start, self.eta_target, self.t_final, self.target_radius,
                self.heading_tolerance, self.disturbance_direction)

    def __eq__(self, other) -> bool:
        return isinstance(other, Task) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        return (f"Task(name={self.name!r}, eta_start={self.eta_start}, eta_target="
                f"{self.eta_target}, t_final={self.t_final}, target_radius={self.target_radius}, "
                f"heading_tolerance={self.heading_tolerance}, "
                f"disturbance_direction={self.disturbance_direction})")

    def problem(self) -> ControlProblem:
        """The controller's view of the task (:attr:`control`)."""
        return self.control

    def with_duration(self, t_final: float) -> Task:
        """Copy with another duration, in (0, :data:`T_FINAL_MAX`] s."""
        t_final = check_range("t_final", t_final, 0.0, T_FINAL_MAX, " s", low_open=True)
        return Task.from_problem(dataclasses.replace(self.control, t_final=t_final),
                                 self.disturbance_direction)


def _towards(start, target) -> float:
    return math.atan2(start[1] - target[1], start[0] - target[0])


TASKS: dict[str, Task] = {
    "A": Task("A", (-20.0, -20.0, math.radians(-20.0)),
              disturbance_direction=_towards((-20.0, -20.0), (0.0, 0.0))),
    "B": Task("B", (0.0, 0.0, math.radians(5.0)), disturbance_direction=math.pi),
    # the target 20 m behind (-x of the body at heading 0); the sea pushes along -x as in B
    "step": Task("step", (0.0, 0.0, 0.0), (-20.0, 0.0, 0.0), disturbance_direction=math.pi),
}
#: The paper's tasks: the campaigns' and reports' (``--task all``); the others are studies'.
PAPER_TASKS = ("A", "B")


def get_task(name: str) -> Task:
    """Task by name, in any case (``"a"`` is Task A); ``ValueError`` naming the known ones (and
    the closest) otherwise."""
    if isinstance(name, str):
        name = {k.lower(): k for k in TASKS}.get(name.lower(), name)
    return TASKS[check_choice("task", name, TASKS)]
