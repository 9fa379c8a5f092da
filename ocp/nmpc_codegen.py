"""The NMPC's solvers generated to C: build (or load from the cache) and attach them.

The controller :class:`ocp.nmpc.NMPC` solves with the generated solvers by default
(``NMPCConfig.codegen``). For every solver the controller uses (``NMPC.solver_specs()``: the main
solver and, if set, a separate cold-start/rescue solver), the OCP Function — the nlpsol wrapped
with its own status outputs, :meth:`ocp.nmpc_ocp.NMPCProblem.function` — is given to
:func:`codegen.build`, which generates C, compiles it with the system compiler into a shared
library, caches it by content and loads it with ``casadi.external``; the loaded Function has the
same signature and replaces the in-memory solver through :meth:`ocp.nmpc.NMPC.use_function`.

Status without ``stats()``
--------------------------
A generated solver has no statistics. The NMPC then judges a returned plan by the Function's own
outputs ``max_violation`` (every bound and constraint) and ``kkt_inf`` (stationarity of the
Lagrangian), against ``accept_violation`` and ``max_kkt``; ``info["iterations"]`` is ``None``.
A generated fatrop that fails raises (the NMPC counts it as a failure); a generated sqpmethod
returns its last iterate, which those two outputs then reject or accept.

Fallbacks and errors
--------------------
* No working C compiler (none on ``PATH``, or it cannot build a shared library): one
  ``warnings.warn`` saying so, the in-memory solvers, ``NMPC.config.codegen`` set to ``False``
  and the reason in ``NMPC.codegen_status`` and in every step's ``info["codegen"]``.
* A compiler that fails (e.g. a bad flag in ``compile_flags``): :class:`codegen.CompilationError`
  with the compiler's stderr — a configuration error is not hidden behind a slow fallback.
"""

from __future__ import annotations

import dataclasses
import sys
import warnings

import codegen

__all__ = ["attach_generated", "build_solvers", "compile_options"]


def compile_options(config) -> codegen.CompileOptions:
    """The :class:`codegen.CompileOptions` of an :class:`NMPCConfig` (its ``compile_flags``)."""
    flags = tuple(config.compile_flags) or codegen.DEFAULT_FLAGS
    return codegen.CompileOptions(flags=flags)


def build_solvers(controller, solvers=None, *, force: bool = False, cache_dir=None,
                  options: codegen.CompileOptions | None = None, notify=None) -> dict:
    """Build (or reuse) the generated solvers of an NMPC controller.

    Parameters
    ----------
    controller : ocp.nmpc.NMPC
    solvers : sequence of str, optional
        Solver names; default every solver the controller uses (``solver_specs()``). A name it
        does not use is built with the config's settings for it (e.g. ``"ipopt"``).
    force : bool
        Rebuild even if the cache holds a valid entry.
    cache_dir : path-like, optional
        Cache root (default codegen's: ``$VERENIKI_CACHE_DIR`` or the user's cache).
    options : codegen.CompileOptions, optional
        Default :func:`compile_options` of the controller's config.
    notify : callable, optional
        Called with a one-line message before a solver is compiled (not when it is reused).

    Returns
    -------
    dict
        Solver name -> :class:`codegen.BuildResult`.

    Raises
    ------
    codegen.CompilerNotFoundError, codegen.CompilationError, codegen.CodegenUnsupportedError
    """
    options = options if options is not None else compile_options(controller.config)
    specs = controller.solver_specs()
    names = list(specs) if solvers is None else list(solvers)
    out = {}
    for name in names:
        fn, _meta = specs[name] if name in specs else controller.ocp.solver_function(name)
        if notify is not None and (force or not _cached(fn, options, cache_dir)):
            notify(f"NMPC: compiling the {name!r} solver to C (first use of this "
                   f"configuration, about a minute at -O2; cached for later runs) ...")
        # the plugin options are part of the serialised Function, hence of the key
        out[name] = codegen.build(fn, options=options, force=force, cache_dir=cache_dir)
    return out


def _cached(fn, options, cache_dir) -> bool:
    """Whether the cache already holds a valid entry for ``fn`` (no compile needed)."""
    from codegen import cache as _cache

    key = codegen.cache_key(fn, options=options)
    entry = _cache.entry_dir(_cache.entries_dir(cache_dir), key)
    return _cache.read_valid_manifest(entry, key) is not None


def _to_stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def attach_generated(controller) -> str:
    """Give ``controller`` its generated solvers; return a one-line status.

    Called by :class:`ocp.nmpc.NMPC` when ``config.codegen`` is true. Without a working C
    compiler it warns once, switches the controller's config to ``codegen=False`` and returns
    the reason; a failing compiler raises :class:`codegen.CompilationError`.
    """
    options = compile_options(controller.config)
    reason = None
    if not codegen.have_compiler(options):
        reason = f"no working C compiler ({options.compiler!r} not found or cannot build a " \
                 "shared library)"
    else:
        try:
            built = build_solvers(controller, options=options, notify=_to_stderr)
        except codegen.CompilerNotFoundError as exc:
            reason = str(exc).splitlines()[0]
    if reason is not None:
        warnings.warn(f"NMPC: {reason}; solving with the in-memory CasADi solvers instead of "
                      "generated C (same results, slower). Install gcc or clang, or set CC, "
                      "or set codegen=False to silence this.", RuntimeWarning, stacklevel=3)
        controller.config = dataclasses.replace(controller.config, codegen=False)
        return f"in-memory: {reason}"
    for name, res in built.items():
        controller.use_function(name, res.function)
    controller.codegen_builds = built
    return "generated: " + ", ".join(f"{n} {r.key[:16]}" for n, r in built.items())
