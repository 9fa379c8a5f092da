"""One rewrite of generated C: what it applies to and its place in the cache key.

A :class:`Fixup` is selected by the generated source (a ``trigger`` pattern: the plugin's code
is in the C) and by the CasADi version (only the versions whose code it was written for); it
rewrites the C before it is compiled. :mod:`codegen.fixups` holds the fixes of known CasADi
code-generation bugs and applies them with the rewrites of :mod:`codegen.speedups`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

__all__ = ["Fixup"]


@dataclass(frozen=True)
class Fixup:
    """One known code-generation bug and its fix.

    Parameters
    ----------
    name : str
        Identifier (part of the cache key with ``revision``).
    revision : int
        Bumped whenever ``apply`` changes what it writes.
    casadi_versions : tuple of str
        The CasADi versions that generate the bug (``casadi.__version__``).
    trigger : str
        Regular expression: the fix-up applies to generated C that contains it.
    apply : callable
        ``apply(text, path, settings) -> text``; raises :class:`CodegenFixupError` when its
        pattern is absent.
    """

    name: str
    revision: int
    casadi_versions: tuple[str, ...]
    trigger: str
    apply: Callable[[str, Path, Mapping], str]

    def needed(self, version: str | None = None) -> bool:
        """Whether CasADi ``version`` (default the running one) has the bug."""
        return (version or ca.__version__) in self.casadi_versions
