"""The closed loop of Vereniki: plant integration, environment (the sea's processes in
:mod:`sim.sea`), sensors, tasks, metrics, the disturbances' sizes and the small io helpers.

:func:`simulate` runs one task with one controller; :func:`closed_loop` is its step generator.
Imports ``model`` and ``ocp``; never ``sim.study`` or ``sim.cli`` (the layers and their import
arrows: ``docs/architecture.md``).

The names below load their module on first use, so that ``import sim.cli`` (the ``vereniki``
command's ``--help``) does not load the model.
"""

import importlib
import sys
import types

#: Name -> the submodule that defines it.
_EXPORTS = {"SimulationResult": "simulate", "Step": "simulate", "closed_loop": "simulate",
            "simulate": "simulate", "TASKS": "tasks", "Task": "tasks", "get_task": "tasks"}


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'sim' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))


class _Package(types.ModuleType):
    """Keeps ``sim.simulate`` the function: importing the submodule ``sim.simulate`` would
    otherwise bind the package's attribute to the module."""

    def __setattr__(self, name, value):
        if name in _EXPORTS and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


__all__ = ["TASKS", "SimulationResult", "Step", "Task", "closed_loop", "get_task", "simulate"]
