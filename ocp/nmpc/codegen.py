"""The NMPC's solvers generated to C: the factory side (build or load, then hand them over).

Code generation is one-way. :func:`ocp.nmpc.make_nmpc` builds the OCP
(:class:`ocp.nmpc.problem.NMPCProblem`) and calls :func:`generate`, which — when
``NMPCConfig.codegen`` is on — gives every solver the NMPC uses (``NMPCProblem.solver_specs()``:
the main solver and, if set, a separate cold-start/rescue solver; each the nlpsol wrapped with its
own status outputs, :meth:`ocp.nmpc.problem.NMPCProblem.function`) to :func:`codegen.build`, which
generates C, compiles it with the system compiler into a shared library, caches it by content and
loads it with ``casadi.external``. The loaded Functions have the same signature; the factory
passes them to :class:`ocp.nmpc.NMPC`, which only calls them. This module is the only place in
``ocp/`` that imports :mod:`codegen`; the studies and notebooks ask it (not codegen) what is
cached, what compiles and to build.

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
  ``warnings.warn`` saying so, the in-memory solvers, the NMPC's config with ``codegen=False``
  and the reason in ``NMPC.codegen_status`` and in every step's ``info["codegen"]``.
* A compiler that fails (e.g. a bad flag in ``compile_flags``): :class:`codegen.CompilationError`
  (a ``RuntimeError``) whose first line names the solver and the flags, followed by the
  compiler's command and stderr — a configuration error is not hidden behind a slow fallback.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import warnings
from dataclasses import dataclass

import codegen
from codegen import hostblas

from . import rti as nmpc_rti

__all__ = ["Generated", "build_functions", "build_solvers", "cache_root", "cached_tree",
           "compile_options", "compiler_argv", "compiler_available", "describe", "generate",
           "generate_sources",
           "missing_solvers", "solver_compile_options", "wheel_lib_dir", "wheel_libraries"]


@dataclass(frozen=True)
class Generated:
    """What :func:`generate` hands to the NMPC.

    Attributes
    ----------
    config : NMPCConfig
        The config the NMPC runs with (``codegen=False`` when it falls back to memory).
    functions : dict
        Solver name -> loaded generated Function (empty: in memory).
    builds : dict
        Solver name -> :class:`codegen.BuildResult`.
    status : str
        ``"generated: <solver> <key[:16]>, ..."`` or ``"in-memory: <why>"``.
    """

    config: object
    functions: dict
    builds: dict
    status: str


def compile_options(config) -> codegen.CompileOptions:
    """The :class:`codegen.CompileOptions` of an :class:`NMPCConfig` (its ``compile_flags``)."""
    flags = tuple(config.compile_flags) or codegen.DEFAULT_FLAGS
    return codegen.CompileOptions(flags=flags)


def solver_compile_options(config, solver: str,
                           options: codegen.CompileOptions | None = None
                           ) -> codegen.CompileOptions:
    """The compile options of one solver: those of the config (or ``options``), plus, for the
    sqp solver and the real-time feedback on hpipm, hpipm's ``square_root_alg`` when it is not
    CasADi's (1), which the codegen fix-up sets in the generated C
    (:attr:`NMPCConfig.hpipm_square_root_alg`), and the host-built BLASFEO/HPIPM of
    :attr:`NMPCConfig.host_blas` (:func:`host_blas_dir`)."""
    options = options if options is not None else compile_options(config)
    # where the QP is hpipm's (rti.qp_plugin: in memory the real-time QP is qrqp's)
    if solver in ("sqp", "rti_feedback") and nmpc_rti.qp_plugin(config) == "hpipm":
        if config.hpipm_square_root_alg != 1:
            options = dataclasses.replace(
                options, hpipm_arg={"square_root_alg": config.hpipm_square_root_alg})
        host = host_blas_dir(config)
        if host:
            options = dataclasses.replace(options, host_blas=host)
    return options


def host_blas_dir(config) -> str:
    """The host build that :attr:`NMPCConfig.host_blas` names: ``""`` (the wheel's
    libraries), its directory, or for ``"auto"`` this CPU's build in the codegen cache
    (:func:`codegen.hostblas.find`; ``""`` when there is none)."""
    if config.host_blas != "auto":
        return config.host_blas
    found = hostblas.find()
    return str(found) if found is not None else ""


def compiler_available(config) -> bool:
    """Whether the C compiler of ``config`` can build a shared library."""
    return codegen.have_compiler(compile_options(config))


def cache_root():
    """The codegen cache root (:func:`codegen.cache_root`)."""
    return codegen.cache_root()


def describe(build: codegen.BuildResult) -> str:
    """One line on a build (:func:`codegen.describe`)."""
    return codegen.describe(build)


def missing_solvers(ocp, options: codegen.CompileOptions | None = None, cache_dir=None) -> list:
    """The solvers of ``ocp`` (an :class:`NMPCProblem`) whose generated library is not in the
    cache (nothing is compiled); every solver when there is no compiler."""
    options = options if options is not None else compile_options(ocp.config)
    specs = ocp.solver_specs()
    try:
        return [s for s, (fn, _) in specs.items()
                if not codegen.is_cached(fn, cache_dir=cache_dir,
                                         options=solver_compile_options(ocp.config, s, options))]
    except codegen.CompilerNotFoundError:
        return list(specs)


def build_functions(ocp, solvers=None, *, force: bool = False, cache_dir=None,
                    options: codegen.CompileOptions | None = None, notify=None) -> dict:
    """Build (or reuse) the generated solvers of an NMPC's OCP.

    Parameters
    ----------
    ocp : ocp.nmpc.problem.NMPCProblem
    solvers : sequence of str, optional
        Solver names; default every solver the NMPC uses (``ocp.solver_specs()``). A name it
        does not use is built with the config's settings for it (e.g. ``"ipopt"``).
    force : bool
        Rebuild even if the cache holds a valid entry.
    cache_dir : path-like, optional
        Cache root (default codegen's: ``$VERENIKI_CACHE_DIR`` or the user's cache).
    options : codegen.CompileOptions, optional
        Default :func:`compile_options` of the OCP's config.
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
    options = options if options is not None else compile_options(ocp.config)
    specs = ocp.solver_specs()
    names = list(specs) if solvers is None else list(solvers)
    out = {}
    base = options
    for name in names:
        fn, _meta = specs[name] if name in specs else ocp.solver_function(name)
        options = solver_compile_options(ocp.config, name, base)
        # the cached build, found with one content hash (a Function's serialisation for its
        # key is most of what a run's start-up spends here)
        found = None if force else codegen.lookup(fn, options=options, cache_dir=cache_dir)
        if found is not None:
            out[name] = found
            continue
        if notify is not None:
            notify(f"NMPC: compiling {name!r} to C (first use of this configuration; its "
                   f"Functions take about a minute in all at -O2, cached for later runs) ...")
        # the plugin options are part of the key (the serialised Function, and its C where
        # the serialisation omits them: codegen.keys.OPTIONS_NOT_SERIALIZED)
        try:
            out[name] = codegen.build(fn, options=options, force=force, cache_dir=cache_dir)
        except codegen.CompilationError as exc:
            # first line: what failed, with which flags, and the compiler's first error (a
            # CLI prints that line alone); the full command and stderr follow
            said = next((ln.strip() for ln in str(exc).splitlines()[1:]
                         if "error" in ln.lower()), "")
            raise codegen.CompilationError(
                f"NMPC: compiling the {name!r} solver to C failed with compile_flags="
                f"{' '.join(options.flags)!r} (compiler {options.compiler!r})"
                f"{': ' + said if said else ''}\n{exc}") from None
    return out


def build_solvers(controller, solvers=None, **kwargs) -> dict:
    """:func:`build_functions` of an NMPC's OCP (``controller.ocp``); the same keywords."""
    return build_functions(controller.ocp, solvers, **kwargs)


#: The solvers this process has built or loaded, by what determines them (:func:`_memo_key`):
#: a campaign's worker runs many NMPC runs, and finding a solver in the cache costs 0.4 s (the
#: nlpsol built, the Function serialised for its content hash), a 600 s real-time run 2-3 s.
_LOADED: dict = {}


def _memo_key(ocp, options) -> tuple:
    """What an OCP's generated solvers are a function of, in this process: its config, the
    platform's parameters, the power curve's table, the compile options, the cache root and
    the host build ``host_blas="auto"`` finds there (the source code does not change within a
    process)."""
    pc = ocp.power_curve
    return (ocp.config, ocp.params, pc.thrust_N.tobytes(), pc.power_W.tobytes(), options,
            str(codegen.cache_root()), host_blas_dir(ocp.config))


def _to_stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def generate(ocp, notify=_to_stderr) -> Generated:
    """The generated solvers of ``ocp`` when its config asks for them (``codegen``).

    Without a working C compiler it warns once and returns the config with ``codegen=False``
    and the reason; a failing compiler raises :class:`codegen.CompilationError`.
    """
    config = ocp.config
    if not config.codegen:
        return Generated(config, {}, {}, "in-memory: codegen=False")
    options = compile_options(config)
    reason = None
    if not codegen.have_compiler(options):
        reason = f"no working C compiler ({options.compiler!r} not found or cannot build a " \
                 "shared library)"
    else:
        key = _memo_key(ocp, options)
        built = _LOADED.get(key)
        try:
            if built is None:
                built = build_functions(ocp, options=options, notify=notify)
                _LOADED[key] = built
        except codegen.CompilerNotFoundError as exc:
            reason = str(exc).splitlines()[0]
    if reason is not None:
        warnings.warn(f"NMPC: {reason}; solving with the in-memory CasADi solvers instead of "
                      "generated C (same results, slower). Install gcc or clang, or set CC, "
                      "or set codegen=False to silence this.", RuntimeWarning, stacklevel=4)
        return Generated(dataclasses.replace(config, codegen=False), {}, {},
                         f"in-memory: {reason}")
    status = "generated: " + ", ".join(f"{n} {r.key[:16]}" for n, r in built.items())
    if config.host_blas:        # which BLASFEO/HPIPM the hpipm solvers run on, in every info
        host = host_blas_dir(config)
        status += (f"; hpipm on the host build {os.path.basename(host)}" if host else
                   "; hpipm on the wheel's libraries (host_blas=auto: no host build for this "
                   "CPU in the cache)")
    return Generated(config, {n: r.function for n, r in built.items()}, built, status)


# --- for the exported controller (ocp.nmpc.export): codegen reached through this module -------
def generate_sources(config, functions: dict, directory) -> dict:
    """The C of ``functions`` (name -> Function) written into ``directory``, each as
    :func:`build_functions` would generate it for the solver of that name (its compile
    options' fix-ups: :func:`solver_compile_options`), so the same text as the cached solvers
    the Python NMPC loads. Returns name -> path of the ``.c`` file."""
    base = compile_options(config)
    return {name: codegen.generate_source(fn, directory, solver_compile_options(config, name, base))
            for name, fn in functions.items()}


def wheel_libraries(c_source: str) -> list:
    """The CasADi wheel's solver libraries a generated C links (:func:`codegen.wheel_libraries`)."""
    return codegen.wheel_libraries(c_source)


def wheel_lib_dir():
    """The CasADi wheel's library directory (its solver libraries, headers and licences)."""
    return codegen.casadi_lib_dir()


def compiler_argv(config) -> tuple:
    """The C compiler command of ``config`` split into words (``$CC`` or gcc)."""
    return compile_options(config).compiler_argv


def compiler_info(config):
    """The resolved compiler of ``config`` with its ``--version`` (:func:`codegen.compiler_info`,
    read once per compiler in a process); ``codegen.CompilerNotFoundError`` without one."""
    return codegen.compiler_info(compile_options(config))


def cached_tree(key: str, make, cache_dir=None):
    """A directory built once per content ``key`` in the codegen cache (:func:`codegen.cached_tree`)."""
    return codegen.cached_tree(key, make, cache_dir)
