"""The closed loop of Vereniki: plant integration, environment (the sea's processes in
:mod:`sim.sea`), sensors, tasks, metrics, the disturbances' sizes and the small io helpers.

:func:`simulate` runs one task with one controller; :func:`closed_loop` is its step generator.
Imports ``model`` and ``ocp``; never ``sim.study`` or ``sim.cli`` (the layers and their import
arrows: ``docs/architecture.md``).
"""

from .simulate import SimulationResult, Step, closed_loop, simulate
from .tasks import TASKS, Task, get_task

__all__ = ["TASKS", "SimulationResult", "Step", "Task", "closed_loop", "get_task", "simulate"]
