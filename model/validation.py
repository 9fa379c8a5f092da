"""Small validators shared by every parameter and settings dataclass.

Every check raises :class:`ValueError` whose message names the field, the offending value and the
allowed range, so that a CLI can print it as its one-line error.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def _fmt(value) -> str:
    return repr(value) if not isinstance(value, float) else f"{value:g}"


def check_finite(name: str, value) -> float:
    """Return ``value`` as float; raise ``ValueError`` unless it is a finite real number."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a number; a finite real number is required") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}={_fmt(v)} is not finite; a finite real number is required")
    return v


def check_positive(name: str, value, unit: str = "") -> float:
    """Finite and strictly positive."""
    v = check_finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name}={_fmt(v)}{unit} is not allowed; it must be > 0{unit}")
    return v


def check_nonnegative(name: str, value, unit: str = "") -> float:
    """Finite and >= 0."""
    v = check_finite(name, value)
    if v < 0.0:
        raise ValueError(f"{name}={_fmt(v)}{unit} is not allowed; it must be >= 0{unit}")
    return v


def check_range(name: str, value, low: float, high: float, unit: str = "",
                low_open: bool = False, high_open: bool = False) -> float:
    """Finite and inside [low, high] (ends open where asked)."""
    v = check_finite(name, value)
    bad = (v <= low if low_open else v < low) or (v >= high if high_open else v > high)
    if bad:
        lb = "(" if low_open else "["
        rb = ")" if high_open else "]"
        raise ValueError(f"{name}={_fmt(v)}{unit} is outside the allowed range "
                         f"{lb}{low:g}, {high:g}{rb}{unit}")
    return v


def check_int(name: str, value, low: int = 1, high: int | None = None) -> int:
    """An integer in [low, high]."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise ValueError(f"{name}={value!r} is not an integer; an integer >= {low} is required")
    v = int(value)
    if v < low or (high is not None and v > high):
        allowed = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(f"{name}={v} is not allowed; it must be an integer {allowed}")
    return v


def check_vector(name: str, value, size: int, nonnegative: bool = False) -> np.ndarray:
    """A finite real vector of the given size (returned as a read-only float array)."""
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a numeric vector of length {size}") from None
    if arr.size != size:
        raise ValueError(f"{name} has {arr.size} entries; exactly {size} are required")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}={arr.tolist()} has non-finite entries; finite numbers are required")
    if nonnegative and np.any(arr < 0):
        raise ValueError(f"{name}={arr.tolist()} has negative entries; every entry must be >= 0")
    arr = arr.copy()
    arr.setflags(write=False)
    return arr


def check_choice(name: str, value, choices: Iterable[str]) -> str:
    """One of a fixed set of names."""
    choices = list(choices)
    if value not in choices:
        raise ValueError(f"{name}={value!r} is not known; choose one of {', '.join(map(str, choices))}")
    return value
