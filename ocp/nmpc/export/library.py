"""The exported NMPC built and run from Python: the controller ``nmpc-c``.

:func:`build_library` writes the project (:func:`ocp.nmpc.export.write_project`), builds it
with its own ``Makefile`` and the system compiler and keeps the result in the codegen cache
under the hash of the project's content and the compiler (:func:`ocp.nmpc.codegen.cached_tree`),
so a second build of the same export is a lookup. :class:`ExportedNMPC` calls the library
through ``ctypes``: the closed loop, the studies and the capability analysis then run the
deployable artefact itself, its own driver, EKF and guard included.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from model import PowerCurve

from ...interface import STATUSES, ControlProblem, Measurement
from .. import codegen as nmpc_codegen
from .project import export_config, project_key, write_project

__all__ = ["ExportedNMPC", "build_library", "compiler_identity", "make_nmpc_c", "run_make"]

LIBRARY = "lib/libvereniki_nmpc.so"


class _Config(ctypes.Structure):
    _fields_ = [("eta_ref", ctypes.c_double * 3), ("position_radius", ctypes.c_double),
                ("speed_max", ctypes.c_double), ("yaw_rate_max", ctypes.c_double),
                ("acceleration_max", ctypes.c_double), ("yaw_acceleration_max", ctypes.c_double),
                ("angle_max", ctypes.c_double), ("thrust_margin", ctypes.c_double)]


class _Measurement(ctypes.Structure):
    _fields_ = [("t", ctypes.c_double), ("values", ctypes.c_double * 18)]


class _Command(ctypes.Structure):
    _fields_ = [("u", ctypes.c_double * 6), ("status", ctypes.c_int),
                ("reason", ctypes.c_char * 256), ("prepare_time_s", ctypes.c_double),
                ("feedback_time_s", ctypes.c_double), ("cost", ctypes.c_double),
                ("max_violation", ctypes.c_double), ("iterations", ctypes.c_int),
                ("rescued", ctypes.c_int), ("clipped", ctypes.c_int)]


def compiler_identity(config) -> str:
    """The compiler's command and ``--version`` (part of a build's key), as the generated
    solvers' keys resolve them (:func:`ocp.nmpc.codegen.compiler_info`)."""
    info = nmpc_codegen.compiler_info(config)
    return " ".join(info.argv) + "\n" + info.version


def run_make(project, hooks: bool = False, jobs: int = 2, compiler: str | None = None) -> None:
    """``make`` in the project (and ``make hooks``, the tests' build with the fault hook, with
    ``hooks``; ``CC=compiler``, default the codegen's: the compiler of the Python NMPC's
    solvers); ``RuntimeError`` with the compiler's last lines when it fails."""
    cc = compiler or " ".join(nmpc_codegen.compiler_argv(export_config()))
    cmd = ["make", "-C", str(project), f"-j{jobs}", f"CC={cc}", "all"] + (
        ["hooks"] if hooks else [])
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-15:])
        raise RuntimeError(f"building the exported NMPC failed ({' '.join(cmd)}):\n{tail}")


def build_library(settings: dict | None = None, params=None, power_curve=None, *,
                  cache_dir=None, notify=None) -> Path:
    """The built export of ``settings`` (a project directory with ``lib/libvereniki_nmpc.so``
    and ``examples/replay``, and the tests' build with the fault hook,
    ``lib/libvereniki_nmpc_hooks.so`` and ``examples/replay_hooks``: one compile of the
    generated C serves both), from the cache when it holds a build of the same content.
    ``notify`` is called with one line before a build (not for a cached one).
    """
    cfg = export_config(settings)
    with tempfile.TemporaryDirectory(prefix="vereniki-export-") as tmp:
        project = Path(tmp) / "project"
        write_project(project, settings, params, power_curve)
        key = project_key(project, compiler_identity(cfg))

        def make(directory: Path) -> str:
            if notify is not None:
                notify("NMPC export: building the C library (first use of this content, a few "
                       "minutes; cached for later runs) ...")
            shutil.copytree(project, directory, symlinks=True, dirs_exist_ok=True)
            run_make(directory, True, compiler=" ".join(nmpc_codegen.compiler_argv(cfg)))
            return LIBRARY

        return Path(nmpc_codegen.cached_tree("export-" + key, make, cache_dir))


class ExportedNMPC:
    """The exported NMPC (a built project) as a controller of :mod:`ocp.interface`.

    Parameters
    ----------
    project : path-like
        A built project (:func:`build_library`).
    problem : ControlProblem
        The task: its target pose is the controller's reference.
    dt : float
        The control period [s] of the export.
    name : str
        The controller's name.
    config : NMPCConfig, optional
        The exported NMPC's settings (kept for the caller: the library has them built in).
    """

    def __init__(self, project, problem: ControlProblem, dt: float, name: str = "nmpc-c",
                 config=None):
        self.name = name
        self.dt = float(dt)
        self.config = config
        self.project = Path(project)
        self.library = self.project / LIBRARY
        self._lib = lib = ctypes.CDLL(os.fspath(self.library))
        lib.vn_create.restype = ctypes.c_void_p
        lib.vn_create.argtypes = [ctypes.POINTER(_Config)]
        lib.vn_free.argtypes = [ctypes.c_void_p]
        lib.vn_reset.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.POINTER(_Measurement)]
        lib.vn_prepare.argtypes = [ctypes.c_void_p]
        lib.vn_feedback.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Measurement),
                                    ctypes.POINTER(_Command)]
        lib.vn_config_default.argtypes = [ctypes.POINTER(_Config)]
        cfg = _Config()
        lib.vn_config_default(ctypes.byref(cfg))
        cfg.eta_ref[:] = [float(v) for v in np.asarray(problem.eta_target, float)[:3]]
        self._handle = lib.vn_create(ctypes.byref(cfg))
        if not self._handle:
            raise RuntimeError(f"vn_create of {self.library} failed")
        self._cmd = _Command()
        self._m = _Measurement()

    def __del__(self):
        handle, self._handle = getattr(self, "_handle", None), None
        if handle:
            self._lib.vn_free(handle)

    def _measurement(self, m: Measurement) -> _Measurement:
        self._m.t = float(m.t)
        self._m.values[:] = m.stacked().tolist()
        return self._m

    def reset(self, t0: float, measurement: Measurement | None) -> None:
        m = None if measurement is None else ctypes.byref(self._measurement(measurement))
        self._lib.vn_reset(self._handle, float(t0), m)

    def prepare(self) -> None:
        """``vn_prepare``: the next step's work that needs no measurement."""
        self._lib.vn_prepare(self._handle)

    def step(self, t: float, measurement: Measurement) -> tuple[np.ndarray, dict]:
        c = self._cmd
        self._lib.vn_feedback(self._handle, ctypes.byref(self._measurement(measurement)),
                              ctypes.byref(c))
        u = np.array(c.u[:], float)
        info = {"status": STATUSES[c.status], "reason": c.reason.decode(),
                "prepare_time_s": c.prepare_time_s, "feedback_time_s": c.feedback_time_s,
                "solve_time_s": c.prepare_time_s + c.feedback_time_s, "cost": c.cost,
                "max_violation": c.max_violation, "iterations": c.iterations,
                "rescued": bool(c.rescued), "clipped": bool(c.clipped)}
        return u, info

    def safe_command(self, measurement: Measurement) -> np.ndarray:
        """The library's own answer to a measurement the Python guard rejected (its guard
        rejects it the same way and returns the shifted plan or the idle command)."""
        return self.step(float(measurement.t), measurement)[0]


def make_nmpc_c(platform, problem: ControlProblem, **settings) -> ExportedNMPC:
    """Registry factory of ``nmpc-c``: the export of the NMPC with ``settings``
    (``mode="rti"`` unless given), built or found in the cache, loaded through ``ctypes``.
    ``parasitic`` is accepted and ignored, as by the NMPC; ``power_curve`` a path or a
    :class:`model.PowerCurve`."""
    settings = dict(settings)
    settings.pop("parasitic", None)
    pc = settings.pop("power_curve", None)
    if pc is not None and not isinstance(pc, PowerCurve):
        pc = PowerCurve(pc)
    cfg = export_config(settings)
    project = build_library(settings, platform.params, pc,
                            notify=lambda msg: print(msg, flush=True, file=sys.stderr))
    return ExportedNMPC(project, problem, cfg.control_dt, config=cfg)
