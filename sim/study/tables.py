"""Markdown tables and the formatting of numbers in them, written once for every report and
notebook of the studies."""

from __future__ import annotations

import math


def _missing(v) -> bool:
    return v is None or (isinstance(v, float) and not math.isfinite(v))


def markdown_table(header: list, rows: list) -> str:
    """A Markdown table.

    Parameters
    ----------
    header : list of str
        Column titles.
    rows : list of list
        Cells, already formatted (each is turned into ``str``).
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def bullets(sentences) -> str:
    """Markdown bullet list of ``sentences``."""
    return "\n".join(f"- {s}" for s in sentences)


def fmt(v, spec: str) -> str:
    """``v`` formatted with ``spec``; ``"–"`` for a missing or non-finite value, ``"yes"``/``"no"``
    for a boolean."""
    if _missing(v):
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v, spec)


def num(v, digits: int = 4, scale: float = 1.0) -> str:
    """``v * scale`` with ``digits`` significant digits (scientific notation when very large or
    small); ``"—"`` for a missing or non-finite value."""
    if _missing(v):
        return "—"
    x = v * scale
    if abs(x) >= 1e5 or (0 < abs(x) < 1e-3):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def mean_std(cell: dict, key: str, scale: float = 1.0, digits: int = 4) -> str:
    """``cell[key]`` (a mean over seeds) with ``± cell["std"][key]`` where it has several runs."""
    v = cell.get(key)
    s = num(v, digits, scale)
    sd = (cell.get("std") or {}).get(key)
    if v is not None and cell.get("n_runs", 1) > 1 and sd is not None:
        s += f" ± {num(sd, 2, scale)}"
    return s


__all__ = ["bullets", "fmt", "markdown_table", "mean_std", "num"]
