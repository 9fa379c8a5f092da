"""The C compiler and the solver libraries of the CasADi wheel."""

from __future__ import annotations

import functools
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from .errors import CompilationError, CompilerNotFoundError
from .options import CompileOptions

__all__ = [
    "CompilerInfo",
    "casadi_lib_dir",
    "compiler_info",
    "have_compiler",
    "link_flags_for",
    "wheel_libraries",
]

# Header prefix (as it appears in ``#include <...>`` of CasADi-generated C) -> (extra include
# sub-directories of <wheel>/include, libraries to link). Each row was checked on CasADi 3.8.2:
# the plugin's generated C compiles with these flags, loads with ca.external and matches the
# in-memory Function. fatrop's libfatrop depends on libblasfeo, and the generated C calls
# blasfeo directly, hence both.
_WHEEL_LIBS: tuple[tuple[str, tuple[str, ...], tuple[str, ...]], ...] = (
    ("fatrop/", (), ("fatrop", "blasfeo")),
    ("blasfeo", (), ("blasfeo",)),
    ("hpipm_", (), ("hpipm", "blasfeo")),
    ("coin-or/", (), ("ipopt",)),
    ("osqp/", (), ("osqp",)),
    ("interfaces/highs_c_api.h", ("highs",), ("highs",)),
    ("daqp/", (), ("daqp",)),
)

# Libraries a host build (codegen.hostblas) replaces.
_HOST_LIBS = ("hpipm", "blasfeo")

# Headers of the C standard library: their presence needs no flag.
_STD_HEADERS = frozenset(
    {
        "math.h", "stdio.h", "stdarg.h", "stdlib.h", "string.h", "stddef.h", "stdint.h",
        "float.h", "limits.h", "assert.h", "errno.h", "time.h", "stdbool.h", "inttypes.h",
    }
)

_INCLUDE_RE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', re.MULTILINE)


def casadi_lib_dir() -> Path:
    """Directory of the installed CasADi package, where its shared libraries live.

    Returns
    -------
    pathlib.Path
        ``Path(casadi.__file__).parent``, resolved.
    """
    return Path(ca.__file__).resolve().parent


@dataclass(frozen=True)
class CompilerInfo:
    """A resolved compiler.

    Parameters
    ----------
    argv : tuple of str
        Command to run, first word replaced by its absolute path.
    path : str
        Absolute path of the executable as found on ``PATH``.
    real_path : str
        ``path`` with symlinks resolved (part of the cache key).
    version : str
        Full output of ``<compiler> --version`` (part of the cache key).
    """

    argv: tuple[str, ...]
    path: str
    real_path: str
    version: str


@functools.lru_cache(maxsize=16)
def _compiler_info_cached(
    argv: tuple[str, ...], path: str, real_path: str, mtime_ns: int
) -> CompilerInfo:
    # Keyed on the executable's mtime so that an upgraded compiler is noticed in a long session.
    try:
        proc = subprocess.run(
            [path, *argv[1:], "--version"], capture_output=True, text=True, timeout=60
        )
    except OSError as exc:
        raise CompilerNotFoundError(f"C compiler {argv[0]!r} at {path} cannot run: {exc}") from exc
    if proc.returncode != 0:
        raise CompilerNotFoundError(
            f"C compiler {argv[0]!r} at {path} failed on --version "
            f"(exit {proc.returncode}): {proc.stderr.strip()}"
        )
    return CompilerInfo(
        argv=(path, *argv[1:]), path=path, real_path=real_path, version=proc.stdout.strip()
    )


def compiler_info(options: CompileOptions) -> CompilerInfo:
    """Resolve ``options.compiler`` on ``PATH`` and read its version.

    Parameters
    ----------
    options : CompileOptions
        Settings whose ``compiler`` is resolved.

    Returns
    -------
    CompilerInfo

    Raises
    ------
    CompilerNotFoundError
        If the compiler is not on ``PATH`` or ``--version`` fails.
    """
    argv = options.compiler_argv
    path = shutil.which(argv[0])
    if path is None:
        raise CompilerNotFoundError(
            f"C compiler {argv[0]!r} not found on PATH (set CC or CompileOptions.compiler; "
            "without a compiler use the in-memory CasADi Function instead)"
        )
    # Run the PATH entry itself (a ccache symlink must keep its name), but key on the real file.
    real = os.path.realpath(path)
    return _compiler_info_cached(argv, path, real, os.stat(real).st_mtime_ns)


@functools.lru_cache(maxsize=16)
def _can_build_shared(argv: tuple[str, ...]) -> bool:
    with tempfile.TemporaryDirectory(prefix="vereniki-cc-probe-") as tmp:
        src = Path(tmp, "probe.c")
        src.write_text("#include <math.h>\ndouble probe(double x) { return sin(x); }\n")
        cmd = [*argv, "-fPIC", "-shared", str(src), "-o", str(Path(tmp, "probe.so")), "-lm"]
        try:
            proc = subprocess.run(cmd, capture_output=True, timeout=120)
        except (OSError, subprocess.TimeoutExpired):
            return False
        return proc.returncode == 0


def have_compiler(options: CompileOptions | None = None) -> bool:
    """Whether a C compiler is available that can build a shared library.

    Besides finding the compiler, this compiles a three-line C file (once per process and
    compiler), so that a compiler without C headers or linker also counts as missing.

    Parameters
    ----------
    options : CompileOptions, optional
        Settings whose ``compiler`` is checked; default ``CompileOptions()``.

    Returns
    -------
    bool
    """
    options = options if options is not None else CompileOptions()
    try:
        info = compiler_info(options)
    except CompilerNotFoundError:
        return False
    return _can_build_shared(info.argv)


def wheel_headers(c_source: str) -> tuple[list[str], list[str]]:
    """Non-standard headers that ``c_source`` includes.

    Returns
    -------
    known : list of str
        Headers that map to a library of the CasADi wheel (see ``_WHEEL_LIBS``).
    unknown : list of str
        Other non-standard headers.
    """
    known: list[str] = []
    unknown: list[str] = []
    for header in _INCLUDE_RE.findall(c_source):
        if header in _STD_HEADERS:
            continue
        is_known = any(header.startswith(prefix) for prefix, _, _ in _WHEEL_LIBS)
        (known if is_known else unknown).append(header)
    return known, unknown


def wheel_libraries(c_source: str) -> list[str]:
    """The libraries of the CasADi wheel that ``c_source`` links (``["hpipm", "blasfeo"]``),
    in link order, from the headers it includes."""
    known, _ = wheel_headers(c_source)
    libs: list[str] = []
    for header in known:
        for prefix, _, names in _WHEEL_LIBS:
            if header.startswith(prefix):
                libs += [n for n in names if n not in libs]
    return libs


def link_flags_for(c_source: str, options: CompileOptions) -> tuple[list[str], list[str]]:
    """Flags needed to compile and link ``c_source`` against libraries of the CasADi wheel.

    Parameters
    ----------
    c_source : str
        Generated C text.
    options : CompileOptions
        If ``options.link_casadi_libs`` is false, no flag is returned.

    Returns
    -------
    pre : list of str
        Flags placed before the source file (``-I...``).
    post : list of str
        Flags placed after it (``-L...``, ``-Wl,-rpath,...``, ``-l...``).
    """
    if not options.link_casadi_libs:
        return [], []
    known, unknown = wheel_headers(c_source)
    headers = known + unknown
    if not headers:
        return [], []
    libdir = casadi_lib_dir()
    incdir = libdir / "include"
    pre = [f"-I{incdir}"]
    libs: list[str] = []
    for header in headers:
        for prefix, subdirs, names in _WHEEL_LIBS:
            if header.startswith(prefix):
                pre += [f"-I{incdir / s}" for s in subdirs if f"-I{incdir / s}" not in pre]
                libs += [n for n in names if n not in libs]
    # rpath so that the loaded .so finds libfatrop & co without LD_LIBRARY_PATH.
    post = [f"-L{libdir}", f"-Wl,-rpath,{libdir}"]
    if options.host_blas and any(n in libs for n in _HOST_LIBS):
        # the host build's headers first, its own sonames instead of the wheel's
        host = Path(options.host_blas)
        target = json.loads((host / "manifest.json").read_text())["target"]
        pre.insert(0, f"-I{host / 'include'}")
        post = [f"-L{host / 'lib'}", f"-Wl,-rpath,{host / 'lib'}", *post]
        libs = [f":lib{n}_vereniki_{target}.so" if n in _HOST_LIBS else n for n in libs]
    post += [f"-l{n}" for n in libs]
    return pre, post


def run_compiler(cmd: list[str], *, cwd: str | os.PathLike) -> float:
    """Run one compiler command; return its wall time in seconds.

    This is the only place that invokes the compiler; tests wrap it to count invocations.

    Raises
    ------
    CompilationError
        If the command exits non-zero; the message holds the command and stderr.
    CompilerNotFoundError
        If the executable cannot be started.
    """
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    except OSError as exc:
        raise CompilerNotFoundError(f"cannot run C compiler {cmd[0]!r}: {exc}") from exc
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        raise CompilationError(
            f"C compiler failed (exit {proc.returncode}).\n"
            f"command: {' '.join(cmd)}\n"
            f"stderr:\n{proc.stderr.strip()}"
        )
    return elapsed
