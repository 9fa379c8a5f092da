"""Compiler settings for :func:`codegen.build`."""

from __future__ import annotations

import os
import shlex
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field

__all__ = ["CompileOptions", "DEFAULT_FLAGS", "DEFAULT_LINK_FLAGS"]

#: Optimisation flags used unless told otherwise. Measured on the 2-core dev machine (gcc 12) on
#: a 20-interval, 6-state RK4 multiple-shooting NLP (sqpmethod + qrqp, 0.96 MB of C):
#: -O1 compiles in 4.4 s and solves in 2.1 ms, -O2 in 7.1 s / 1.8 ms, -O3 in 7.4 s / 1.9 ms,
#: -O2 -march=native in 6.6 s / 1.9 ms. -O3 and -march=native buy nothing; -march=native would
#: also make cache entries non-portable across CPUs and changes results in the last bit (FMA
#: contraction), so it is not a default.
DEFAULT_FLAGS: tuple[str, ...] = ("-O2",)

#: Extra linker flags used unless told otherwise. On Linux ``--no-undefined`` turns a missing
#: library (e.g. fatrop without ``-lfatrop``) into a link error with the symbol's name, instead of
#: a shared library that only fails when it is loaded.
DEFAULT_LINK_FLAGS: tuple[str, ...] = (
    ("-Wl,--no-undefined",) if sys.platform.startswith("linux") else ()
)


def _default_compiler() -> str:
    # Read at construction time, not import time, so that tests and CLIs may set CC late.
    cc = os.environ.get("CC", "").strip()
    return cc or "gcc"


def _as_str_tuple(name: str, value) -> tuple[str, ...]:
    """Return ``value`` as a tuple of non-empty strings or raise ``ValueError`` naming ``name``."""
    if isinstance(value, str):
        raise ValueError(
            f"{name}={value!r} is a single string; a sequence of strings is allowed, "
            f"e.g. {name}=({value!r},)"
        )
    if not isinstance(value, Sequence):
        raise ValueError(f"{name}={value!r} is not allowed; a sequence of strings is allowed")
    out = tuple(value)
    for item in out:
        if not isinstance(item, str) or not item.strip():
            raise ValueError(
                f"{name}={value!r} contains {item!r}; only non-empty strings are allowed"
            )
    return out


@dataclass(frozen=True)
class CompileOptions:
    """How generated C is compiled into a shared library.

    Every field is part of the cache key: changing any of them builds a new entry.

    Parameters
    ----------
    compiler : str
        C compiler command, default ``$CC`` or ``"gcc"``. May carry arguments
        (``"ccache gcc"``); it is split with :func:`shlex.split` and the first word is looked
        up on ``PATH``.
    flags : tuple of str
        Compiler flags, default :data:`DEFAULT_FLAGS` (``("-O2",)``). ``-fPIC -shared`` are
        always added, they are not optional for a shared library.
    extra_link_flags : tuple of str
        Flags placed after the source file, default :data:`DEFAULT_LINK_FLAGS`
        (``-Wl,--no-undefined`` on Linux). ``-lm`` is always appended last.
    link_casadi_libs : bool
        If true (default), the generated C is scanned for headers of solver libraries shipped in
        the CasADi wheel (fatrop, blasfeo, Ipopt, OSQP, HiGHS, DAQP); when any is found,
        ``-I<wheel>/include``, ``-L<wheel>``, ``-Wl,-rpath,<wheel>`` and the matching ``-l``
        flags are added. Self-contained C (e.g. sqpmethod + qrqp) gets no extra flag. If false,
        nothing is added and C that needs such a library fails to compile. When true, the
        wheel's directory is part of the cache key because it is baked into the rpath.
    hpipm_arg : mapping or tuple of (str, number) pairs
        Fields of hpipm's ``d_ocp_qp_ipm_arg`` that CasADi's ``hpipm`` options do not expose,
        set in the generated C by the fix-up of :mod:`codegen.fixups` (e.g.
        ``{"square_root_alg": 0}``); empty (default) leaves CasADi's values. Stored as sorted
        pairs. Only for C with an hpipm solver, on a CasADi version that needs the fix-up.
    host_blas : str
        Directory of a host build of BLASFEO and HPIPM (:func:`codegen.hostblas.build`); empty
        (default) links the wheel's. When set, C that calls hpipm or blasfeo is compiled with
        that build's headers and linked to its ``libhpipm_vereniki_<target>.so`` and
        ``libblasfeo_vereniki_<target>.so`` (fatrop keeps the wheel's libraries).

    Raises
    ------
    ValueError
        If a field has the wrong type or is empty; the message names the field and the value.
    """

    compiler: str = field(default_factory=_default_compiler)
    flags: tuple[str, ...] = DEFAULT_FLAGS
    extra_link_flags: tuple[str, ...] = DEFAULT_LINK_FLAGS
    link_casadi_libs: bool = True
    hpipm_arg: tuple = ()
    host_blas: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.compiler, str) or not self.compiler.strip():
            raise ValueError(
                f"compiler={self.compiler!r} is not allowed; a non-empty command string "
                "such as 'gcc' or 'clang' is allowed"
            )
        try:
            argv = shlex.split(self.compiler)
        except ValueError as exc:
            raise ValueError(
                f"compiler={self.compiler!r} cannot be split into words ({exc}); "
                "a shell-quoted command string is allowed"
            ) from None
        if not argv:
            raise ValueError(f"compiler={self.compiler!r} is empty; a command is allowed")
        # Frozen dataclass: normalise lists to tuples through object.__setattr__.
        object.__setattr__(self, "flags", _as_str_tuple("flags", self.flags))
        object.__setattr__(
            self, "extra_link_flags", _as_str_tuple("extra_link_flags", self.extra_link_flags)
        )
        pairs = self.hpipm_arg.items() if isinstance(self.hpipm_arg, dict) else self.hpipm_arg
        try:
            pairs = tuple(sorted((str(k), v) for k, v in pairs))
        except (TypeError, ValueError):
            raise ValueError(f"hpipm_arg={self.hpipm_arg!r} is not allowed; a mapping of "
                             "d_ocp_qp_ipm_arg field names to numbers is allowed") from None
        for k, v in pairs:
            if not k.isidentifier() or isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f"hpipm_arg={self.hpipm_arg!r} is not allowed; field names "
                                 "of d_ocp_qp_ipm_arg mapped to numbers are allowed")
        object.__setattr__(self, "hpipm_arg", pairs)
        if not isinstance(self.host_blas, str) or (
                self.host_blas and not os.path.isfile(os.path.join(self.host_blas, "manifest.json"))):
            raise ValueError(f"host_blas={self.host_blas!r} is not allowed; empty or the "
                             "directory of a host build (codegen.hostblas.build)")
        if not isinstance(self.link_casadi_libs, bool):
            raise ValueError(
                f"link_casadi_libs={self.link_casadi_libs!r} is not allowed; True or False"
            )

    @property
    def fixup_settings(self) -> dict:
        """The settings of :func:`codegen.fixups.apply_fixups` (empty without any)."""
        return {"hpipm_arg": dict(self.hpipm_arg)} if self.hpipm_arg else {}

    @property
    def compiler_argv(self) -> tuple[str, ...]:
        """The compiler command split into words."""
        return tuple(shlex.split(self.compiler))
