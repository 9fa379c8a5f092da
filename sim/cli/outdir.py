"""The output directory of a command: checked (and created) before the work, and removed again
when the command then fails before it wrote anything, so that a rejected command leaves no empty
directory behind."""

from __future__ import annotations

from pathlib import Path

from .lazy import load

#: The directories the current command created (the top-most new one of each ``--out``).
_CREATED: list[Path] = []


def prepare_out(path, name: str = "--out") -> Path:
    """``path`` checked as a writable directory (:func:`sim.io.check_writable_dir`), created if
    missing; what this creates is remembered for :func:`discard_created`."""
    p = Path(path).absolute()
    top = None
    for parent in (p, *p.parents):
        if parent.exists():
            break
        top = parent
    out = load("sim.io:check_writable_dir")(path, name)
    if top is not None:
        _CREATED.append(top)
    return out


def _remove_empty(root: Path) -> bool:
    """Remove ``root`` if it holds nothing but empty directories; whether it is gone."""
    if not root.is_dir() or root.is_symlink():
        return False
    empty = all(_remove_empty(c) for c in list(root.iterdir()))
    if empty:
        try:
            root.rmdir()
        except OSError:
            return False
    return empty


def discard_created() -> None:
    """Remove the directories :func:`prepare_out` created that are still empty (the command
    failed before it wrote)."""
    while _CREATED:
        _remove_empty(_CREATED.pop())


def keep_created() -> None:
    """Forget the created directories (the command finished: they hold its results)."""
    _CREATED.clear()


__all__ = ["discard_created", "keep_created", "prepare_out"]
