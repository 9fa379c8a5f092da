"""The command line's one lazy-loading mechanism: a ``"module:attribute"`` name that is imported
when it is first used. The command table names its handlers this way, and the option builders
their help texts that need the library, so that ``vereniki --help``, ``--version`` and an option
error load no model, solver or plotting module; the handler of the chosen command loads what it
needs (``docs/architecture.md``).
"""

from __future__ import annotations

import importlib


def load(target: str):
    """The object named ``"module:attribute"`` (or the module of ``"module"``), imported now."""
    module, _, attr = target.partition(":")
    obj = importlib.import_module(module)
    for part in attr.split(".") if attr else ():
        obj = getattr(obj, part)
    return obj


class Lazy:
    """A callable named ``"module:attribute"``, imported on its first call.

    Parameters
    ----------
    target : str
        ``"module:attribute"``.
    """

    def __init__(self, target: str):
        if ":" not in target:
            raise ValueError(f"target={target!r} is not 'module:attribute'")
        self.target = target

    def __call__(self, *args, **kwargs):
        return load(self.target)(*args, **kwargs)

    def __repr__(self) -> str:
        return f"Lazy({self.target!r})"


__all__ = ["Lazy", "load"]
