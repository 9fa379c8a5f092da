"""Small validators shared by every parameter and settings dataclass.

Every check raises :class:`ValueError` whose message names the field, the offending value and the
allowed range, so that a CLI can print it as its one-line error.
"""

from __future__ import annotations

import dataclasses
import difflib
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


def did_you_mean(word, choices: Iterable[str]) -> str:
    """``" (did you mean X?)"`` for the closest of ``choices`` to ``word`` (any case), else
    ``""``: the suggestion a message about a mistyped name ends its first part with."""
    lower = {str(c).lower(): str(c) for c in choices}
    close = difflib.get_close_matches(str(word).lower(), list(lower), n=1, cutoff=0.6)
    return f" (did you mean {lower[close[0]]}?)" if close else ""


def check_choice(name: str, value, choices: Iterable[str]) -> str:
    """One of a fixed set of names (a mistyped one gets a suggestion)."""
    choices = list(choices)
    if value not in choices:
        raise ValueError(f"{name}={value!r} is not known{did_you_mean(value, choices)}; choose "
                         f"one of {', '.join(map(str, choices))}")
    return value


#: The one table of boolean words (any case): what a ``--set``/``--env-set`` value or a
#: settings dict may give a boolean field. Anything else is rejected, so that a typo such as
#: ``parasitic=maybe`` cannot silently count as true.
BOOL_WORDS: dict[str, bool] = {"true": True, "1": True, "yes": True, "on": True,
                               "false": False, "0": False, "no": False, "off": False}


def parse_bool(name: str, value) -> bool:
    """``value`` as a bool: a bool, the numbers 0/1, or a word of :data:`BOOL_WORDS`.

    Raises
    ------
    ValueError
        For anything else, naming ``name``, the value and the allowed words.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, float, np.integer, np.floating)) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in BOOL_WORDS:
        return BOOL_WORDS[value.strip().lower()]
    raise ValueError(f"{name}={value!r} is not a boolean; use one of "
                     f"{'/'.join(BOOL_WORDS)} (any case)")


def group_settings(owner: str, settings: dict, sections: dict) -> dict:
    """Flat ``settings`` (name -> value) grouped by the section each belongs to: the one
    flattening of configs made of sections (:class:`ocp.nmpc.NMPCConfig`, the campaign's study
    options). ``sections`` maps each flat name to its section.

    Raises
    ------
    TypeError
        For a name that no section has, as a constructor does (``owner`` names it).
    """
    unknown = sorted(set(settings) - set(sections))
    if unknown:
        raise TypeError(f"{owner}() got an unexpected keyword argument {unknown[0]!r}")
    grouped: dict = {}
    for k, v in settings.items():
        grouped.setdefault(sections[k], {})[k] = v
    return grouped


def setting_fields(cls) -> tuple:
    """The settings of the config dataclass ``cls`` as :class:`dataclasses.Field`: its own
    ``setting_fields()`` where it flattens sections into one set of names (e.g.
    :class:`ocp.nmpc.NMPCConfig`), else its init fields."""
    own = getattr(cls, "setting_fields", None)
    if callable(own):
        return tuple(own())
    return tuple(f for f in dataclasses.fields(cls) if f.init)


def _field_kind(cls, name: str) -> str | None:
    """``"bool"``, ``"number"`` or ``None`` (anything else) for the setting ``name`` of ``cls``."""
    for f in setting_fields(cls):
        if f.name == name:
            # annotations are strings under ``from __future__ import annotations``
            t = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
            t = t.replace(" ", "")
            if t == "bool":
                return "bool"
            if t in ("float", "int"):
                return "number"
            return None
    return None


def coerce_setting(cls, name: str, value):
    """``value`` checked (and converted) for the field ``name`` of the dataclass ``cls``.

    A boolean field takes what :func:`parse_bool` takes and gets a bool; a plain ``float`` or
    ``int`` field refuses text and booleans; any other field gets ``value`` unchanged (its
    config's own checks apply).

    Raises
    ------
    ValueError
        Naming the setting, the value and what is allowed.
    """
    kind = _field_kind(cls, name)
    if kind == "bool":
        return parse_bool(name, value)
    if kind == "number" and (isinstance(value, (str, bool)) or value is None):
        raise ValueError(f"{name}={value!r} is not a number; {cls.__name__}.{name} takes a "
                         "finite real number")
    return value


def check_settings(cls, settings: dict) -> dict:
    """Every ``settings`` value through :func:`coerce_setting` (keys that are not fields of
    ``cls`` are left for :func:`ocp.interface.config_from_settings` to reject)."""
    return {k: coerce_setting(cls, k, v) for k, v in settings.items()}
