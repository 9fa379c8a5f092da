"""The cache key of a generated Function: what it is a function of, hashed.

The key hashes ``fn.serialize()`` (cheap: a reuse needs no code generation), and the generated C
as well where the serialisation does not determine it (a Function that cannot be serialised,
or one that calls a plugin whose options the serialisation leaves out:
:data:`OPTIONS_NOT_SERIALIZED`), with the solver options, the CasADi version, the code
generator's options, the fix-ups, the compiler (path, real path, argv, version), the flags and
link flags and the platform.
"""

from __future__ import annotations

import hashlib
import json
import platform
import sys
from pathlib import Path

import casadi as ca

from . import fixups, toolchain
from .options import CompileOptions

#: Bumped when the layout of an entry or the meaning of a key part changes.
CACHE_FORMAT = 1

# Options of ca.CodeGenerator. No header: callers load the .so through ca.external, which only
# needs the symbols. Part of the key because they change the C.
_CODEGEN_OPTIONS: dict = {"with_header": False}

def sha256(data: str | bytes) -> str:
    return hashlib.sha256(data.encode() if isinstance(data, str) else data).hexdigest()


def _json_default(obj):  # numpy arrays/scalars without importing numpy
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    raise TypeError(type(obj).__name__)


def options_json(solver_options: dict | None) -> str:
    if solver_options is None:
        return "null"
    if not isinstance(solver_options, dict):
        raise ValueError(
            f"solver_options={solver_options!r} is not allowed; a dict or None is allowed"
        )
    try:
        return json.dumps(solver_options, sort_keys=True, default=_json_default)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"solver_options={solver_options!r} is not JSON-serialisable ({exc}); "
            "only dicts of str/number/bool/None/lists (and numpy arrays) are allowed"
        ) from None


def try_serialize(fn: ca.Function) -> str | None:
    """``fn.serialize()``, or None if this Function cannot be serialised."""
    try:
        return fn.serialize()
    except RuntimeError:
        return None


#: Classes of the Functions whose options CasADi 3.8.2 leaves out of ``Function.serialize()``:
#: the ``hpipm`` conic writes none of its ``hpipm`` settings (measured: ``res_m_max`` 1e-8 and
#: 1e-6 serialise to the same text, while a qrqp ``max_iter`` or a fatrop/ipopt option changes
#: it). A Function that calls one, at any depth, is keyed by its generated C as well, which
#: holds every option.
OPTIONS_NOT_SERIALIZED = ("HpipmInterface",)


def needs_c_key(fn: ca.Function, serialized: str | None) -> bool:
    """Whether the serialised text alone does not determine the generated C of ``fn``."""
    if serialized is None:
        return True
    inner = [fn, *fn.find_functions()]
    return any(f.class_name() in OPTIONS_NOT_SERIALIZED for f in inner)


def key_parts(
    fn: ca.Function,
    options: CompileOptions,
    solver_options: dict | None,
    info: toolchain.CompilerInfo,
    serialized: str | None,
    c_text: str | None,
) -> dict:
    if serialized is not None:
        # fn.serialize() is deterministic across processes (see the package docstring), holds
        # the plugin options (but see OPTIONS_NOT_SERIALIZED) and is cheap: a reuse then skips
        # code generation entirely.
        fn_digest = "serialize:" + sha256(serialized)
        if c_text is not None:
            fn_digest += " c-source:" + sha256(c_text)
    elif c_text is not None:
        # Not serialisable: fall back to the generated C, which is what gets compiled.
        fn_digest = "c-source:" + sha256(c_text)
    else:  # pragma: no cover - callers always pass one of them
        raise ValueError("either serialized or c_text is required")
    parts = {
        "format": CACHE_FORMAT,
        "name": fn.name(),
        "function": fn_digest,
        "solver_options": options_json(solver_options),
        "casadi_version": ca.__version__,
        "codegen_options": _CODEGEN_OPTIONS,
        "fixups": fixups.identity(options.fixup_settings),
        "compiler": info.path,
        "compiler_real_path": info.real_path,
        "compiler_argv": list(info.argv),
        "compiler_version": info.version,
        "flags": list(options.flags),
        "extra_link_flags": list(options.extra_link_flags),
        "link_casadi_libs": options.link_casadi_libs,
        # Baked into the rpath, so a different venv needs its own entry.
        "casadi_lib_dir": str(toolchain.casadi_lib_dir()) if options.link_casadi_libs else None,
        "platform": f"{sys.platform}-{platform.machine()}",
    }
    if options.host_blas:        # only then, so that the wheel's entries keep their keys
        parts["host_blas"] = {"dir": options.host_blas,
                              "manifest": sha256((Path(options.host_blas) / "manifest.json")
                                                 .read_text())}
    return parts


def digest_parts(parts: dict) -> str:
    return sha256(json.dumps(parts, sort_keys=True))
