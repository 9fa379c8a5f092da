"""Generate C for a CasADi Function, compile it, cache it and load it back."""

from __future__ import annotations

import datetime as _dt
import json
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from . import cache as _cache
from . import fixups, toolchain
from .errors import CodegenUnsupportedError, CompilationError
from .keys import (
    _CODEGEN_OPTIONS,
    CACHE_FORMAT,
    OPTIONS_NOT_SERIALIZED,  # noqa: F401 - re-exported: what the key treats specially
)
from .keys import digest_parts as _digest_parts
from .keys import key_parts as _key_parts
from .keys import needs_c_key as _needs_c_key
from .keys import options_json as _options_json
from .keys import sha256 as _sha256
from .keys import try_serialize as _try_serialize
from .options import CompileOptions

__all__ = ["BuildResult", "build", "cache_key", "describe", "generate_source"]

_UNSUPPORTED_RE = re.compile(r"#error\s+Code generation not supported for\s+(\w+)")
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True, eq=False)
class BuildResult:
    """A compiled Function and where it came from.

    ``eq=False`` because CasADi overloads ``==`` on Functions symbolically.

    Parameters
    ----------
    function : casadi.Function
        Loaded with ``ca.external(name, so_path)``; same name, input and output names and
        shapes as the Function given to :func:`build`.
    key : str
        Hex sha256 cache key.
    path : pathlib.Path
        Directory of the cache entry.
    c_path, so_path : pathlib.Path
        Generated C source and compiled shared library inside ``path``.
    c_size_bytes : int
        Size of the C source in bytes.
    compile_time_s : float
        Wall time of the compiler run that produced the entry, s (read from the manifest when
        the entry was reused).
    reused : bool
        True if this call did not run the compiler. False whenever it compiled, including the
        case where a concurrent builder installed the same key first and that entry is returned.
    """

    function: ca.Function
    key: str
    path: Path
    c_path: Path
    so_path: Path
    c_size_bytes: int
    compile_time_s: float
    reused: bool


def _check_inputs(fn, options) -> None:
    if not isinstance(fn, ca.Function):
        raise ValueError(f"fn={fn!r} is not allowed; a casadi.Function is allowed")
    if not _NAME_RE.match(fn.name()):
        raise ValueError(
            f"fn.name()={fn.name()!r} is not allowed; a C identifier ([A-Za-z_][A-Za-z0-9_]*) "
            "is allowed because it names the C symbol and the files"
        )
    if not isinstance(options, CompileOptions):
        raise ValueError(f"options={options!r} is not allowed; a CompileOptions is allowed")


def _signature(fn: ca.Function) -> dict:
    def one(sp: ca.Sparsity, name: str) -> list:
        return [name, sp.size1(), sp.size2(), sp.nnz()]

    return {
        "inputs": [one(fn.sparsity_in(i), fn.name_in(i)) for i in range(fn.n_in())],
        "outputs": [one(fn.sparsity_out(i), fn.name_out(i)) for i in range(fn.n_out())],
    }


def _generate(fn: ca.Function, directory: Path, options: CompileOptions) -> Path:
    # CodeGenerator rather than Function.generate(): the latter may reject an nlpsol's name.
    cg = ca.CodeGenerator(fn.name(), dict(_CODEGEN_OPTIONS))
    cg.add(fn)
    c_path = Path(cg.generate(str(directory) + os.sep))
    # known CasADi bugs fixed before anything else reads the C (codegen.fixups)
    text, _ = fixups.apply_fixups(c_path.read_text(), c_path, options.fixup_settings)
    c_path.write_text(text)
    missing = sorted(set(_UNSUPPORTED_RE.findall(text)))
    if missing:
        raise CodegenUnsupportedError(
            f"Function {fn.name()!r} cannot be generated to C: it is or calls "
            f"{', '.join(missing)}, which has no code generation in CasADi {ca.__version__} "
            "(use the in-memory Function, or a plugin that supports codegen such as "
            "sqpmethod+qrqp, fatrop or ipopt)"
        )
    return c_path


def generate_source(fn: ca.Function, directory: str | os.PathLike,
                    options: CompileOptions | None = None) -> Path:
    """The C of ``fn`` written into ``directory`` as :func:`build` generates it (the same
    CodeGenerator options and fix-ups, so the same text), without compiling it.

    Returns the path of ``<directory>/<fn.name()>.c``. Raises as :func:`build` does before
    it compiles (``ValueError``, :class:`CodegenUnsupportedError`, :class:`CodegenFixupError`).
    """
    options = options if options is not None else CompileOptions()
    _check_inputs(fn, options)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    return _generate(fn, directory, options)


def cache_key(
    fn: ca.Function,
    *,
    options: CompileOptions | None = None,
    solver_options: dict | None = None,
) -> str:
    """The cache key :func:`build` would use, without building anything.

    Parameters
    ----------
    fn : casadi.Function
    options : CompileOptions, optional
        Default ``CompileOptions()``.
    solver_options : dict, optional
        As in :func:`build`.

    Returns
    -------
    str
        Hex sha256 over the serialised Function (or its C when it cannot be serialised), the
        solver options (JSON, sorted keys), the CasADi version, the compiler path and
        ``--version`` output, the flags and link flags.

    Raises
    ------
    CompilerNotFoundError
        If the compiler is not available (its version is part of the key).
    """
    options = options if options is not None else CompileOptions()
    _check_inputs(fn, options)
    info = toolchain.compiler_info(options)
    serialized, c_text = _try_serialize(fn), None
    if _needs_c_key(fn, serialized):
        with tempfile.TemporaryDirectory(prefix="vereniki-codegen-") as tmp:
            c_text = _generate(fn, Path(tmp), options).read_text()
    return _digest_parts(_key_parts(fn, options, solver_options, info, serialized, c_text))


def _load(fn: ca.Function, entry: Path, manifest: dict) -> ca.Function:
    """Load the entry's library; raise RuntimeError if it does not load or does not match."""
    loaded = ca.external(fn.name(), str(entry / manifest["so_file"]))
    if _signature(loaded) != _signature(fn):
        raise RuntimeError(
            f"cache entry {entry} has signature {_signature(loaded)}, expected {_signature(fn)}"
        )
    return loaded


def _result(fn, entry: Path, manifest: dict, loaded, reused: bool) -> BuildResult:
    return BuildResult(
        function=loaded,
        key=manifest["key"],
        path=entry,
        c_path=entry / manifest["c_file"],
        so_path=entry / manifest["so_file"],
        c_size_bytes=int(manifest["c_size_bytes"]),
        compile_time_s=float(manifest["compile_time_s"]),
        reused=reused,
    )


def _compile_into(
    fn: ca.Function,
    tmp: Path,
    key: str,
    parts: dict,
    options: CompileOptions,
    info: toolchain.CompilerInfo,
    c_path: Path | None,
) -> None:
    """Generate (unless done), compile and write the manifest inside ``tmp``."""
    if c_path is None:
        c_path = _generate(fn, tmp, options)
    c_text = c_path.read_text()
    so_path = tmp / f"{fn.name()}.so"
    pre, post = toolchain.link_flags_for(c_text, options)
    cmd = [
        *info.argv, *options.flags, "-fPIC", "-shared", *pre,
        c_path.name, "-o", so_path.name,
        *options.extra_link_flags, *post, "-lm",
    ]
    try:
        compile_time = toolchain.run_compiler(cmd, cwd=tmp)
    except CompilationError as exc:
        known, unknown = toolchain.wheel_headers(c_text)
        if not options.link_casadi_libs and (known or unknown):
            raise CompilationError(
                f"{exc}\nhint: this C includes {', '.join(known + unknown)} from the CasADi "
                "wheel; use CompileOptions(link_casadi_libs=True)"
            ) from None
        if unknown:
            raise CompilationError(
                f"{exc}\nhint: the C includes {', '.join(unknown)}, for which codegen knows no "
                "library of the CasADi wheel; add it with CompileOptions(extra_link_flags=...)"
            ) from None
        raise
    manifest = {
        "format": CACHE_FORMAT,
        "key": key,
        "key_parts": parts,
        "name": fn.name(),
        "c_file": c_path.name,
        "so_file": so_path.name,
        "c_size_bytes": c_path.stat().st_size,
        "c_sha256": _sha256(c_text),
        "so_sha256": _cache.sha256_file(so_path),
        "built_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "compile_time_s": compile_time,
        "command": cmd,
        "signature": _signature(fn),
    }
    # Written last: an entry without a manifest is never considered valid.
    (tmp / _cache.MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True))


def build(
    fn: ca.Function,
    *,
    options: CompileOptions | None = None,
    solver_options: dict | None = None,
    force: bool = False,
    cache_dir: str | os.PathLike | None = None,
) -> BuildResult:
    """Generate C for ``fn``, compile it to a shared library, cache it and load it.

    Parameters
    ----------
    fn : casadi.Function
        Any Function whose graph supports code generation (SX/MX Functions, and e.g. nlpsol
        with sqpmethod+qrqp, fatrop or ipopt). Its name becomes the C symbol and file name.
    options : CompileOptions, optional
        Compiler settings; default ``CompileOptions()``.
    solver_options : dict, optional
        Options the caller used to create ``fn`` (e.g. the nlpsol options). Only used for the
        cache key and recorded in the manifest; they do not change the generated C (the
        serialised Function already carries them).
    force : bool
        Rebuild even if a valid entry exists; the old entry is replaced.
    cache_dir : str or path-like, optional
        Cache root (see :func:`codegen.cache_root`); entries go to ``<root>/codegen``.

    Returns
    -------
    BuildResult

    Raises
    ------
    ValueError
        On arguments of the wrong type.
    CompilerNotFoundError
        If the compiler is missing (check :func:`codegen.have_compiler` to fall back).
    CodegenUnsupportedError
        If ``fn`` is, or calls, a Function without code generation (e.g. cvodes, a Callback).
    CompilationError
        If the compiler fails; the message holds the command and its stderr.

    Notes
    -----
    A valid entry (manifest present, ``.so`` sha256 matching it, library loads) is reused without
    generating C or running the compiler. A corrupt one is discarded and rebuilt. Builds happen in
    a private temporary directory next to the entries and are moved into place with one atomic
    ``os.rename``. A builder holds the key's advisory lock while it compiles
    (:func:`codegen.cache.key_lock`), so a second process asking for the same key at once waits
    and loads the first one's entry (``reused=True``) instead of compiling it again; should the
    lock not be available, one rename wins and the other discards its copy and loads the
    winner's.
    """
    options = options if options is not None else CompileOptions()
    _check_inputs(fn, options)
    if not isinstance(force, bool):
        raise ValueError(f"force={force!r} is not allowed; True or False")
    _options_json(solver_options)  # validate early, before any work
    info = toolchain.compiler_info(options)
    entries = _cache.entries_dir(cache_dir)

    # Functions that serialisation does not determine are keyed by their C: generate it first.
    serialized = _try_serialize(fn)
    c_pre: Path | None = None
    tmp: Path | None = None
    if _needs_c_key(fn, serialized):
        tmp = _cache.new_tmp_dir(entries, "unserialisable")
        c_pre = _generate(fn, tmp, options)
    try:
        parts = _key_parts(fn, options, solver_options, info, serialized,
                           c_pre.read_text() if c_pre else None)
        key = _digest_parts(parts)
        entry = _cache.entry_dir(entries, key)

        for attempt in range(2):
            if not force:
                manifest = _cache.read_valid_manifest(entry, key)
                if manifest is not None:
                    try:
                        loaded = _load(fn, entry, manifest)
                    except RuntimeError:
                        # Hash matches but dlopen fails (e.g. the wheel that the rpath names
                        # is gone): treat as corrupt.
                        _cache.discard(entry)
                    else:
                        return _result(fn, entry, manifest, loaded, reused=True)
                elif entry.exists():
                    _cache.discard(entry)

            reused = False
            with _cache.key_lock(entries, key):
                # A concurrent builder may have installed the key while this one waited.
                manifest = None if force else _cache.read_valid_manifest(entry, key)
                if manifest is None:
                    if tmp is None:
                        _cache.sweep_stale(entries)
                        tmp = _cache.new_tmp_dir(entries, key)
                    _compile_into(fn, tmp, key, parts, options, info, c_pre)
                    if force:
                        _cache.discard(entry)
                    manifest, _installed = _cache.install(tmp, entry, key)
                    tmp = None  # moved into place, or deleted by install()
                else:
                    reused = True
            try:
                loaded = _load(fn, entry, manifest)
            except RuntimeError as exc:
                # Only if a concurrent process replaced the entry under us, or the freshly built
                # library does not load at all; retry once, then report.
                if attempt == 1:
                    raise RuntimeError(
                        f"the library compiled for {fn.name()!r} ({entry}) cannot be loaded "
                        f"with casadi.external: {exc}"
                    ) from exc
                force, c_pre = False, None
                continue
            return _result(fn, entry, manifest, loaded, reused=reused)
        raise AssertionError("unreachable")  # pragma: no cover
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _cached_entry(fn, options, solver_options, cache_dir) -> tuple[Path, dict | None]:
    key = cache_key(fn, options=options, solver_options=solver_options)
    entry = _cache.entry_dir(_cache.entries_dir(cache_dir), key)
    return entry, _cache.read_valid_manifest(entry, key)


def is_cached(
    fn: ca.Function,
    *,
    options: CompileOptions | None = None,
    solver_options: dict | None = None,
    cache_dir: str | os.PathLike | None = None,
) -> bool:
    """Whether the cache holds a valid entry for ``fn`` (:func:`build` would not compile).

    Parameters are those of :func:`build`. Nothing is generated, compiled or loaded (a
    Function that cannot be serialised is generated to C in a temporary directory for its key).

    Raises
    ------
    CompilerNotFoundError
        If the compiler is not available (its version is part of the key).
    """
    return _cached_entry(fn, options, solver_options, cache_dir)[1] is not None


def lookup(
    fn: ca.Function,
    *,
    options: CompileOptions | None = None,
    solver_options: dict | None = None,
    cache_dir: str | os.PathLike | None = None,
) -> BuildResult | None:
    """The cached build of ``fn``, loaded, or ``None`` when there is none (nothing is compiled).

    Parameters are those of :func:`build`. An entry whose library does not load counts as
    missing (:func:`build` would replace it).

    Raises
    ------
    CompilerNotFoundError
        If the compiler is not available (its version is part of the key).
    """
    entry, manifest = _cached_entry(fn, options, solver_options, cache_dir)
    if manifest is None:
        return None
    try:
        loaded = _load(fn, entry, manifest)
    except RuntimeError:
        return None
    return _result(fn, entry, manifest, loaded, reused=True)


def describe(result: BuildResult) -> str:
    """One-line summary of a build for a CLI.

    Parameters
    ----------
    result : BuildResult

    Returns
    -------
    str
        E.g. ``"nmpc: reused key 3f2a9c0d12ab45ef, C 96.1 kB, compiled in 0.94 s, /home/u/..."``.
    """
    how = "reused" if result.reused else "built"
    return (
        f"{result.function.name()}: {how} key {result.key[:16]}, "
        f"C {result.c_size_bytes / 1000:.1f} kB, compiled in {result.compile_time_s:.2f} s, "
        f"{result.path}"
    )
