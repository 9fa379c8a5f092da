"""Turn a CasADi Function into C, compile it, cache it, load it with ``casadi.external``.

This package knows nothing about the platform: it takes :class:`casadi.Function` objects built
elsewhere (``ocp/``) and imports nothing but CasADi.

Usage
-----
>>> import codegen
>>> if codegen.have_compiler():
...     res = codegen.build(solver, solver_options=opts)   # doctest: +SKIP
...     print(codegen.describe(res))                       # doctest: +SKIP
...     solver = res.function                              # same signature as before

Public API
----------
``CompileOptions``, ``build``, ``BuildResult``, ``cache_key``, ``is_cached``, ``lookup`` (the
cached build, loaded, or ``None``: nothing compiled), ``describe``, ``have_compiler``,
``compiler_info`` (path and ``--version`` of the compiler), ``cache_root``, ``clear_cache``,
``casadi_lib_dir``, ``generate_source`` (the C of a Function as ``build`` writes it, not
compiled), ``wheel_libraries`` (the wheel's libraries a generated C links), ``cached_tree`` (a
directory built once per key, the same protocol) and the errors
``CodegenUnsupportedError``, ``CompilationError``, ``CompilerNotFoundError``,
``CodegenFixupError`` (all ``RuntimeError``). Nothing outside this package uses its private
modules' functions.

Cache
-----
Root ``$VERENIKI_CACHE_DIR``, else ``$XDG_CACHE_HOME/vereniki``, else ``~/.cache/vereniki``;
entries at ``<root>/codegen/<key[:16]>/`` with ``<name>.c``, ``<name>.so`` and
``manifest.json``. The key is a sha256 over ``fn.serialize()``, the solver options (JSON, sorted
keys), ``casadi.__version__``, the compiler's path and ``--version``, the flags and link flags
(and the wheel directory when linking wheel libraries, since it is baked into the rpath).
See :mod:`codegen.cache` for validation and the concurrency protocol.

Findings (CasADi 3.8.2, gcc 12.2, 2-core x86-64, checked while writing this package)
-------------------------------------------------------------------------------------
- ``fn.serialize()`` is deterministic: two separate processes building the same expression
  graph (an SX Function, and MX multiple-shooting nlpsols with sqpmethod, fatrop and ipopt),
  one of them after creating 100 unrelated symbols, give byte-identical serialisations, and so
  does the generated C. It also changes with any plugin option (``max_iter``, nested
  ``qpsol_options``) and with the Function name. So the key hashes the serialisation and a
  reuse needs neither code generation nor the compiler. The C is hashed too for Functions that
  cannot be serialised, and for those that use a plugin whose options the serialisation leaves
  out: the ``hpipm`` conic (its ``res_m_max`` does not change the serialisation, so without the
  C in the key a changed option would reuse the old library; ``keys.OPTIONS_NOT_SERIALIZED``). Their
  key then costs one code generation (0.3 s for the NMPC's real-time Function).
- Build the NLP in MX calling an SX stage Function per interval. On a 20-interval, 6-state
  RK4 (4 sub-steps) problem with sqpmethod + qrqp: MX + SX stage gives 0.96 MB of C, 7.1 s
  at -O2 and a 1.8 ms solve; the same problem written entirely in SX gives 5.5 MB of C, 56 s
  at -O2 and a 2.5 ms solve. (Single runs on a shared 2-core machine, so the timings are
  noisy; ``benchmarks/codegen_flags.py --forms mx,sx`` reproduces them.)
- -O2 is the default: -O3 had the same solve time (1.9 ms) and compiles slower, and
  -march=native gave no speedup; -O1 compiles in about 60 % of the time for a solve about 15 %
  slower.
- ``sqpmethod`` + ``qrqp`` generates self-contained C: the ``.so`` needs only libm/libc.
- ``fatrop`` generates C that includes ``<fatrop/ocp/OCPCInterface.h>`` and calls fatrop and
  blasfeo directly. It needs ``-I<wheel>/include -L<wheel> -Wl,-rpath,<wheel> -lfatrop
  -lblasfeo`` (the wheel ships libfatrop.so.1.1.8, libblasfeo.so.0 and the headers);
  ``CompileOptions(link_casadi_libs=True)``, the default, adds exactly these.
  ``structure_detection='auto'`` needs the ``equality`` option, and the constraint vector has
  to start with a gap-closing constraint ``x1 - F(x0, u0)``, followed by the stage-0 path
  constraints (initial-state constraint included), then the next gap, and so on.
- ``ipopt`` supports code generation in 3.8.2: the C
  includes ``<coin-or/IpStdCInterface.h>`` and links with ``-lipopt`` from the wheel (which pulls
  in its own MUMPS, METIS, gfortran and OpenBLAS). ``CodegenUnsupportedError`` is raised for
  plugins that write ``#error Code generation not supported for <Class>``: seen for cvodes, idas,
  the ``rk`` integrator, kinsol, the ``newton`` rootfinder, bonmin, blocksqp and Python
  Callbacks. The qpsols osqp, highs and daqp also generate C that links against the wheel.
- Generated and in-memory results agree exactly (difference 0.0) on all of these for the test
  problems; tests require ≤ 1e-8.
- A generated solver has no statistics: ``stats()`` of the loaded Function returns ``{}``.
  Failure signalling differs by plugin: a generated fatrop with ``error_on_fail=True`` makes the
  call raise ("Evaluation failed"), whereas a generated sqpmethod with ``error_on_fail=True``
  returns its last iterate without any error. Check the solution (e.g. constraint violation)
  instead of relying on stats.
- ``dlopen`` of a truncated ``.so`` kills the process with SIGBUS instead of raising, so the
  sha256 in the manifest is checked before every load.
- The ``hpipm`` conic generates C that includes ``<hpipm_d_ocp_qp_ipm.h>`` and links with
  ``-lhpipm -lblasfeo`` from the wheel. CasADi 3.8.2 leaves part of its options struct
  uninitialised; :mod:`codegen.fixups` repairs the C before it is compiled (and sets fields
  CasADi does not expose: ``CompileOptions.hpipm_arg``). A generated hpipm whose QP fails makes
  the call raise ("Evaluation failed") whatever its ``error_on_fail``.
"""

from __future__ import annotations

from .builder import BuildResult, build, cache_key, describe, generate_source, is_cached, lookup
from .cache import cache_root, cached_tree, clear_cache
from .errors import (
    CodegenFixupError,
    CodegenUnsupportedError,
    CompilationError,
    CompilerNotFoundError,
)
from .options import DEFAULT_FLAGS, DEFAULT_LINK_FLAGS, CompileOptions
from .toolchain import CompilerInfo, casadi_lib_dir, compiler_info, have_compiler, wheel_libraries

__all__ = [
    "BuildResult",
    "CodegenFixupError",
    "CodegenUnsupportedError",
    "CompilationError",
    "CompileOptions",
    "CompilerInfo",
    "CompilerNotFoundError",
    "DEFAULT_FLAGS",
    "DEFAULT_LINK_FLAGS",
    "build",
    "cache_key",
    "cache_root",
    "cached_tree",
    "casadi_lib_dir",
    "clear_cache",
    "compiler_info",
    "describe",
    "generate_source",
    "have_compiler",
    "is_cached",
    "lookup",
    "wheel_libraries",
]
