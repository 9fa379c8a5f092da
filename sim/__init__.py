"""Closed-loop simulation of Vereniki: plant integration, environment, sensors, tasks, metrics,
results, plots and the ``vereniki`` command line. Imports ``model`` and ``ocp``.
"""

from .simulate import SimulationResult, simulate
from .tasks import TASKS, Task, get_task

__all__ = ["TASKS", "SimulationResult", "Task", "get_task", "simulate"]
