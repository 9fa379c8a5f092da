"""Value checks of the NMPC's settings (:class:`ocp.nmpc.config.NMPCConfig`) that the generic
ones of :mod:`model.validation` do not cover: weight and flag vectors, compiler flags, the
host-built libraries' directory, and the default of ``codegen`` from the environment."""

from __future__ import annotations

import os
import shlex

import numpy as np

from model.validation import check_vector


def check_weights(name: str, value, size: int) -> tuple:
    """A non-negative weight vector of exactly ``size`` entries (ValueError otherwise)."""
    return tuple(float(v) for v in check_vector(name, value, size, nonnegative=True))


def check_flag_vector(name: str, value, size: int) -> tuple:
    try:
        vals = tuple(value)
    except TypeError:
        raise ValueError(f"{name}={value!r} is not a sequence of {size} booleans") from None
    if len(vals) != size:
        raise ValueError(f"{name} has {len(vals)} entries; exactly {size} booleans are required")
    out = []
    for v in vals:
        if isinstance(v, (bool, np.bool_)):
            out.append(bool(v))
        elif isinstance(v, (int, float)) and v in (0, 1):
            out.append(bool(v))              # the CLI gives numbers: 1,1,0
        else:
            raise ValueError(f"{name}={list(vals)!r} must hold booleans (or 0/1)")
    return tuple(out)


def codegen_default() -> bool:
    """Default of ``NMPCConfig.codegen``: True unless ``VERENIKI_NMPC_CODEGEN`` is 0/false/no."""
    return os.environ.get("VERENIKI_NMPC_CODEGEN", "1").strip().lower() not in ("0", "false",
                                                                                "no", "off")


def check_compile_flags(value) -> tuple:
    if isinstance(value, str):
        try:
            value = shlex.split(value)
        except ValueError as exc:
            raise ValueError(f"compile_flags={value!r} cannot be split into words ({exc})") from None
    try:
        flags = tuple(value)
    except TypeError:
        raise ValueError(f"compile_flags={value!r} is not allowed; a sequence of compiler flags "
                         "(strings) or one string is allowed") from None
    for f in flags:
        if not isinstance(f, str) or not f.strip():
            raise ValueError(f"compile_flags={value!r} contains {f!r}; only non-empty strings "
                             "are allowed")
    return flags


def check_host_blas(value) -> str:
    """``""``, ``"auto"`` or the directory of a host build of BLASFEO/HPIPM (one with its
    ``manifest.json``, as ``benchmarks/host_blas.py`` writes it)."""
    if not isinstance(value, str):
        raise ValueError(f"host_blas={value!r} is not allowed; '', 'auto' or a directory")
    if value in ("", "auto") or os.path.isfile(os.path.join(value, "manifest.json")):
        return value
    raise ValueError(f"host_blas={value!r} is not allowed; '' (the CasADi wheel's libraries), "
                     "'auto' (this CPU's host build in the codegen cache) or the directory of a "
                     "host build (with its manifest.json, from benchmarks/host_blas.py)")
