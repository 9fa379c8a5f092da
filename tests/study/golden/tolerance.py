"""Comparing ``metrics.json`` with its golden record: bit for bit, or within a measured spread.

A metric of a closed-loop run is a function of its inputs, but its last bits are not: NumPy's
``sin``, ``cos`` and ``exp`` take other SIMD paths on other processors, and BLAS kernels and libm
differ from one machine to the next. A rounding-level difference then grows along the run, by
an amount that depends on the metric and the cell (a controller that saturates, or the OSQP
allocation's adaptive steps, amplify it). So each value is given the tolerance its own spread
needs, measured by :mod:`spread` and stored beside the golden files (``spread.json``):

    tolerance(path) = SAFETY x spread(path) + FLOOR_REL x |value|

* numbers (int and float) by that tolerance; booleans, ``None`` and the structure exactly;
* a string by its text exactly and each number printed in it (a "number slot", ``path#i``) by
  its own spread plus one unit of its last printed digit, since a value that moves by a
  rounding error can still flip the digit it is rounded to;
* :data:`BOOKKEEPING_KEYS` (content hashes of run specs) not at all: a hash of a setting that
  is itself compared as a number (the matched Task B tuning) changes with its last bit.

Most values move by 1e-16 to 1e-11 relative. The chaotic cell is ``lmpc+qp`` in Task B of the
campaign: its OSQP allocation stops at a tolerance (1e-6) and polishes an active set, so a
last-bit change of the wrench becomes another ADMM iterate, and its peak thrust moves by 3e-5
relative, the std over seeds of its peak angle rate by 2e-2. Next come the NMPC's cells (up to
4e-9 relative on a final heading of 0.045 deg): its solvers, too, stop at tolerances.

:func:`differences` with ``exact=True`` is the bit-identical comparison, for refactors on one
machine (``record.py --check --exact``).

This module is written here on purpose rather than imported from the package, so that it
cannot move with the code it checks.
"""

from __future__ import annotations

import math
import re

#: Keys whose values measure compute time (or the campaign's bookkeeping), never behaviour.
TIMING_KEYS = frozenset({"solve_time_median_ms", "solve_time_max_ms", "solve_time_p99_ms",
                         "steps_over_period", "wall_time_s", "cpu_time_s",
                         "sim_seconds_per_wall_second", "campaign", "std_timing",
                         *(f"{phase}_time_{q}_ms" for phase in ("prepare", "feedback")
                           for q in ("p50", "p99", "max"))})
#: Content hashes of run specs: compared only by the exact comparison.
BOOKKEEPING_KEYS = frozenset({"run_keys", "cause_runs"})
#: Tolerance = SAFETY x the largest deviation seen among the perturbed runs.
SAFETY = 10.0
#: Relative floor for values that no perturbation moved (another machine's libm or BLAS can
#: still move them in the last bits); 1e-12 is about 4500 units of the last place.
FLOOR_REL = 1e-12

_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def deterministic(obj):
    """``obj`` without :data:`TIMING_KEYS`, recursively."""
    if isinstance(obj, dict):
        return {k: deterministic(v) for k, v in obj.items() if k not in TIMING_KEYS}
    if isinstance(obj, list):
        return [deterministic(v) for v in obj]
    return obj


def split_numbers(text: str) -> tuple[str, list[str]]:
    """The text with each printed number replaced by ``{}``, and the numbers' tokens."""
    tokens = _NUMBER.findall(text)
    return _NUMBER.sub("{}", text), tokens


def printed_unit(token: str) -> float:
    """One unit of the last printed digit of ``token`` (``"25.26"`` -> 0.01, ``"2.3e+06"`` ->
    1e5, ``"1454"`` -> 1)."""
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return 10.0 ** (int(exponent or 0) - decimals)


def is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def numeric_leaves(obj, path: str = "", out: dict | None = None) -> dict:
    """``path -> (value, printed unit)`` of every number of ``obj`` (unit 0) and of every
    number printed in a string (as ``path#i``), bookkeeping keys left out."""
    out = {} if out is None else out
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k not in BOOKKEEPING_KEYS:
                numeric_leaves(v, f"{path}.{k}", out)
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            numeric_leaves(v, f"{path}[{i}]", out)
    elif is_number(obj):
        out[path] = (float(obj), 0.0)
    elif isinstance(obj, str):
        for i, tok in enumerate(split_numbers(obj)[1]):
            out[f"{path}#{i}"] = (float(tok), printed_unit(tok))
    return out


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def allowed(path: str, a: float, spread: dict, extra: float = 0.0) -> float:
    """The tolerance of the value ``a`` at ``path``."""
    return SAFETY * spread.get(path, 0.0) + FLOOR_REL * abs(a) + extra


def differences(a, b, spread: dict | None = None, *, exact: bool = False, path: str = "",
                out: list | None = None) -> list[str]:
    """Paths at which ``b`` (new) differs from ``a`` (golden).

    ``exact``: every value bit for bit (bookkeeping included). Otherwise numbers within their
    tolerance (:func:`allowed`, from ``spread``: path -> measured deviation). A key only in
    ``b`` is not a difference: ``metrics.json`` may gain keys, never lose or rename one.
    """
    out = [] if out is None else out
    spread = {} if spread is None else spread
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(a):
            if not exact and k in BOOKKEEPING_KEYS:
                continue
            if k not in b:
                out.append(f"{path}.{k}: only in golden")
            else:
                differences(a[k], b[k], spread, exact=exact, path=f"{path}.{k}", out=out)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            differences(x, y, spread, exact=exact, path=f"{path}[{i}]", out=out)
    elif not exact and is_number(a) and is_number(b):
        if not _same(a, b) and not abs(b - a) <= allowed(path, a, spread):
            out.append(f"{path}: golden {a!r} != new {b!r} (|difference| {abs(b - a):.3g} > "
                       f"tolerance {allowed(path, a, spread):.3g})")
    elif not exact and isinstance(a, str) and isinstance(b, str) and a != b:
        _string_differences(a, b, spread, path, out)
    elif a != b or type(a) is not type(b):
        out.append(f"{path}: golden {a!r} != new {b!r}")
    return out


def _string_differences(a: str, b: str, spread: dict, path: str, out: list) -> None:
    text_a, nums_a = split_numbers(a)
    text_b, nums_b = split_numbers(b)
    if text_a != text_b or len(nums_a) != len(nums_b):
        out.append(f"{path}: golden {a!r} != new {b!r}")
        return
    for i, (x, y) in enumerate(zip(nums_a, nums_b, strict=True)):
        fx, fy, slot = float(x), float(y), f"{path}#{i}"
        tol = allowed(slot, fx, spread, printed_unit(x))
        if not _same(fx, fy) and not abs(fy - fx) <= tol * (1 + 1e-9):
            out.append(f"{path}: number {i} golden {x} != new {y} (tolerance {tol:.3g}) in "
                       f"{b!r}")


def spread_of(base, variants: list) -> tuple[dict, list[str]]:
    """The largest deviation of each numeric leaf of ``variants`` from ``base`` (for a number
    printed in a string: beyond one unit of its last digit), and the differences of structure
    or text between them, which no tolerance absorbs."""
    ref = numeric_leaves(base)
    spread = dict.fromkeys(ref, 0.0)
    unstable = []
    for v in variants:
        unstable += differences(base, v, dict.fromkeys(ref, math.inf))
        leaves = numeric_leaves(v)
        for p, (x, unit) in ref.items():
            y, unit_y = leaves.get(p, (x, 0.0))
            if not _same(x, y):
                spread[p] = max(spread[p], abs(y - x) - max(unit, unit_y), 0.0)
    return spread, unstable
