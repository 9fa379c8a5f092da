"""Post-processing of generated C for known CasADi code-generation bugs.

A fix-up is selected by the generated source (a ``trigger`` pattern: the plugin's code is in the
C) and by the CasADi version (only the versions known to need it); it rewrites the C before it is
compiled. Each fix-up has a name and a revision; the names and revisions of the fix-ups active
for the running CasADi version are part of the cache key (:func:`identity`), so that changing a
fix-up rebuilds what it touched. A fix-up whose trigger is in the C but whose pattern is not
raises :class:`codegen.CodegenFixupError` naming the pattern and the file: a CasADi that
generates other code must not silently compile the bug.

Known bugs
----------
``hpipm-ipm-arg-defaults`` (CasADi 3.8.2). The C that CasADi generates for the ``hpipm`` conic
assigns the options of ``struct d_ocp_qp_ipm_arg`` one by one to a struct on the stack
(``p.hpipm_options.mu0 = ...;`` ...), but not every field: ``dual_gap_max``, ``lam0_min``,
``t0_min``, ``t0_init`` and ``update_fact_exit`` stay uninitialised (the in-memory interface gets
them from ``d_ocp_qp_ipm_arg_set_default``). The generated QP then runs to its iteration limit
and the call fails where the same QP converges in memory. The fix-up inserts
``d_ocp_qp_ipm_arg_set_default(<mode>, &p.hpipm_options);`` before the first generated
assignment, with the mode of the generated ``mode`` assignment; the assignments that follow set
what CasADi sets, so generated and in-memory results are then identical (checked:
``tests/codegen/test_fixups.py``). Upstream: no CasADi issue for it was found
(searched for hpipm codegen and uninitialised ``d_ocp_qp_ipm_arg`` options); the nearest is
casadi/casadi#3921 "HPIPM problems in Opti case" (open, no details).

The same fix-up can set fields that CasADi's ``hpipm`` options do not expose
(``hpipm_arg``, e.g. ``{"square_root_alg": 0}``: the classical Riccati recursion, which
factorises an indefinite reduced Hessian where the square-root one fails): the generated
assignment of each such field is replaced, or one is added after the last assignment.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from .errors import CodegenFixupError

__all__ = ["FIXUPS", "Fixup", "active", "apply_fixups", "identity"]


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


# --- hpipm: d_ocp_qp_ipm_arg left partly uninitialised -------------------------------------------
_HPIPM_ASSIGN = re.compile(r"^(?P<indent>[ \t]*)(?P<obj>[A-Za-z_]\w*)\.hpipm_options\."
                           r"(?P<field>\w+) = (?P<value>[^;\n]+);[ \t]*$", re.MULTILINE)
_HPIPM_PATTERN = "<p>.hpipm_options.<field> = <value>; (with a 'mode' assignment)"


def _hpipm_arg_defaults(text: str, path: Path, settings: Mapping) -> str:
    overrides = dict(settings.get("hpipm_arg") or {})   # checked by CompileOptions
    matches = list(_HPIPM_ASSIGN.finditer(text))
    modes = [m for m in matches if m["field"] == "mode"]
    if not matches or not modes:
        raise CodegenFixupError(
            f"codegen fix-up 'hpipm-ipm-arg-defaults' (CasADi {ca.__version__}): the pattern "
            f"{_HPIPM_PATTERN!r} is not in {path}; this CasADi generates other hpipm code, so "
            "the fix-up needs revisiting (see codegen/fixups.py)")
    objs = {m["obj"] for m in matches}
    out, pos = [], 0
    for obj in sorted(objs, key=lambda o: next(m.start() for m in matches if m["obj"] == o)):
        mine = [m for m in matches if m["obj"] == obj]
        mode = next((m["value"] for m in mine if m["field"] == "mode"), None)
        if mode is None:
            raise CodegenFixupError(
                f"codegen fix-up 'hpipm-ipm-arg-defaults': {obj}.hpipm_options has no 'mode' "
                f"assignment in {path} (pattern {_HPIPM_PATTERN!r})")
        first, last = mine[0], mine[-1]
        out.append(text[pos:first.start()])
        out.append(f"{first['indent']}/* codegen fix-up hpipm-ipm-arg-defaults: every field "
                   f"first */\n{first['indent']}d_ocp_qp_ipm_arg_set_default("
                   f"(enum hpipm_mode) ({mode}), &{obj}.hpipm_options);\n")
        seen = set()
        chunk_pos = first.start()
        for m in mine:
            out.append(text[chunk_pos:m.start()])
            if m["field"] in overrides:
                seen.add(m["field"])
                out.append(f"{m['indent']}{obj}.hpipm_options.{m['field']} = "
                           f"{overrides[m['field']]!r}; /* codegen fix-up: hpipm_arg */")
            else:
                out.append(m.group(0))
            chunk_pos = m.end()
        extra = "".join(f"\n{last['indent']}{obj}.hpipm_options.{f} = {v!r}; "
                        "/* codegen fix-up: hpipm_arg */"
                        for f, v in overrides.items() if f not in seen)
        out.append(extra)
        pos = last.end()
    out.append(text[pos:])
    return "".join(out)


HPIPM_IPM_ARG_DEFAULTS = Fixup(
    name="hpipm-ipm-arg-defaults", revision=1, casadi_versions=("3.8.2",),
    trigger=r"#include <hpipm_d_ocp_qp_ipm\.h>", apply=_hpipm_arg_defaults)

#: Every known fix-up, in the order they are applied.
FIXUPS: tuple[Fixup, ...] = (HPIPM_IPM_ARG_DEFAULTS,)


def active(version: str | None = None) -> tuple[Fixup, ...]:
    """The fix-ups CasADi ``version`` (default the running one) needs."""
    return tuple(f for f in FIXUPS if f.needed(version))


def identity(settings: Mapping | None = None, version: str | None = None) -> list:
    """What of the fix-ups goes into the cache key: ``name@revision`` of each active one, and
    the ``settings`` they are given (e.g. ``hpipm_arg``)."""
    ids = [f"{f.name}@{f.revision}" for f in active(version)]
    return [ids, dict(sorted((settings or {}).items()))] if settings else ids


def apply_fixups(text: str, path: Path, settings: Mapping | None = None,
                 version: str | None = None) -> tuple[str, list[str]]:
    """Apply the active fix-ups whose trigger is in ``text``.

    Parameters
    ----------
    text : str
        Generated C.
    path : pathlib.Path
        Its file (named in errors).
    settings : mapping, optional
        Settings of the fix-ups (``hpipm_arg``: fields of ``d_ocp_qp_ipm_arg`` to set).
    version : str, optional
        CasADi version (default the running one).

    Returns
    -------
    text : str
        The fixed C.
    applied : list of str
        ``name@revision`` of the fix-ups applied.

    Raises
    ------
    CodegenFixupError
        When a fix-up's trigger is in the C but its pattern is not.
    ValueError
        When ``settings`` ask for something the C has no place for: ``hpipm_arg`` for C
        without hpipm, or for a CasADi version without the fix-up.
    """
    settings = dict(settings or {})
    applied = []
    for f in active(version):
        if re.search(f.trigger, text):
            text = f.apply(text, path, settings)
            applied.append(f"{f.name}@{f.revision}")
    if settings.get("hpipm_arg") and f"{HPIPM_IPM_ARG_DEFAULTS.name}@" \
            f"{HPIPM_IPM_ARG_DEFAULTS.revision}" not in applied:
        raise ValueError(f"hpipm_arg={settings['hpipm_arg']!r} is not allowed here: {path} has "
                         "no hpipm solver or CasADi "
                         f"{version or ca.__version__} needs no hpipm fix-up")
    return text, applied
