"""The exported NMPC checked against the Python NMPC (``vereniki export --verify``).

:func:`record` runs the Python NMPC in closed loop (by default a 600 s sea run with the GPS
sensor) and keeps what the controller was given (the reset's measurement, then every step's)
and what it answered; faults can be injected on the way (:class:`Faults`: a NaN entry, an
implausible entry, every solver call of a step failing). :func:`replay` feeds the same
measurements, and the same solver failures through the library's test hook, to the export's
``examples/replay``; :func:`compare` requires the commands to agree to a relative tolerance
on every step and the statuses to be the same.
"""

from __future__ import annotations

import csv
import math
import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from model import Platform, VerenikiParams
from ocp.interface import Measurement
from ocp.registry import make_controller

from .environment import make_environment
from .sensors import make_sensor
from .simulate import simulate
from .tasks import get_task

__all__ = ["Faults", "Recording", "Replay", "compare", "record", "replay", "write_measurements"]

#: The agreement required of every command entry: |u_C - u_Python| <= RTOL max(|u_Python|, 1).
RTOL = 1e-9


@dataclass(frozen=True)
class Faults:
    """Faults injected into a recorded run, by step index.

    Attributes
    ----------
    nan : tuple of int
        Steps whose measurement has ``nu[1]`` NaN [-].
    implausible : tuple of int
        Steps whose measurement has ``eta_dot[0]`` = 50 m/s, outside the envelope [-].
    solver : tuple of int
        Steps at which every solver call of the feedback fails (as a QP hpipm does not solve) [-].
    """

    nan: tuple = ()
    implausible: tuple = ()
    solver: tuple = ()


#: The faults of a verification run: a failed first step (no plan: solver_failed), a NaN and
#: an implausible measurement, a failed step with a plan (fallback).
VERIFY_FAULTS = Faults(nan=(100,), implausible=(200,), solver=(0, 300))


@dataclass
class Recording:
    """A Python NMPC run: the controller's inputs and answers.

    Attributes
    ----------
    task : str
    eta_ref : (3,) array
        The task's target pose [m, m, rad].
    rows : list of (str, float, (18,) array, bool)
        ``(kind, t, measurement, solver_fails)``: the ``reset`` row, then one ``step`` row per
        step.
    u : (n, 6) array
        The commands (after the guard) [N, rad].
    status, reasons : list of str
    prepare_s, feedback_s : (n,) array
        The Python controller's phase times [s].
    """

    task: str
    eta_ref: np.ndarray
    rows: list = field(default_factory=list)
    u: np.ndarray | None = None
    status: list = field(default_factory=list)
    reasons: list = field(default_factory=list)
    prepare_s: np.ndarray | None = None
    feedback_s: np.ndarray | None = None


class _Failing:
    """A solver Function that raises while ``flag[0]`` (the injected solver failure)."""

    def __init__(self, fn, flag):
        self.fn, self.flag = fn, flag

    def __call__(self, *args):
        if self.flag[0]:
            raise RuntimeError("injected solver failure")
        return self.fn(*args)


class _RecordingSensor:
    """A sensor that records (and alters, for the faults) what it gives the controller."""

    def __init__(self, sensor, recording: Recording, faults: Faults, flag):
        self.sensor, self.recording, self.faults, self.flag = sensor, recording, faults, flag
        self.uses_xdot = getattr(sensor, "uses_xdot", True)

    def reseed(self, seed):
        if hasattr(self.sensor, "reseed"):
            self.sensor.reseed(seed)

    def reset(self, t0, x, xdot):
        self.sensor.reset(t0, x, xdot)

    def measure(self, t, x, xdot):
        m = self.sensor.measure(t, x, xdot)
        k = len(self.recording.rows) - 1          # -1: the reset's measurement
        v = np.array(m.stacked(), float)
        if k in self.faults.nan:
            v[4] = math.nan
        if k in self.faults.implausible:
            v[6] = 50.0
        self.flag[0] = k in self.faults.solver
        self.recording.rows.append(("reset" if k < 0 else "step", float(t), v, self.flag[0]))
        return Measurement.from_values(t, v)


def record(task: str = "A", settings: dict | None = None, t_final: float = 600.0, seed: int = 0,
           faults: Faults = Faults(), environment: str = "sea", sensor: str = "gps") -> Recording:
    """A closed-loop run of the Python NMPC (``mode="rti"`` on its generated solvers, as the
    export, unless ``settings`` say otherwise) with its inputs and answers recorded (see the
    module docstring)."""
    settings = {"mode": "rti", "codegen": True, **(settings or {})}
    t = get_task(task)
    platform = Platform.shared(VerenikiParams())
    ctrl = make_controller("nmpc", platform, t.problem(), **settings)
    flag = [False]
    inner = ctrl.inner
    for name in ("rti_feedback", "sqp", inner.config.cold_solver):
        if name in inner._numeric:
            inner._numeric[name] = _Failing(inner._numeric[name], flag)
    rec = Recording(task, np.asarray(t.eta_target, float))
    sens = _RecordingSensor(make_sensor(sensor, platform), rec, faults, flag)
    env = make_environment(environment, t)
    res = simulate(t, ctrl, environment=env, sensor=sens, t_final=t_final, seed=seed)
    rec.u = np.asarray(res.u, float)
    rec.status, rec.reasons = list(res.status), list(res.reasons)
    rec.prepare_s = np.asarray(res.extra.get("prepare_time_s"), float)
    rec.feedback_s = np.asarray(res.extra.get("feedback_time_s"), float)
    return rec


def write_measurements(rec: Recording, path) -> None:
    """The measurements CSV of ``examples/replay`` (``kind,t,`` 18 entries ``,fail``)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["kind", "t", *[f"m{i}" for i in range(18)], "fail"])
        for kind, t, v, fail in rec.rows:
            w.writerow([kind, repr(t), *[repr(float(x)) for x in v], int(fail)])


@dataclass
class Replay:
    """What ``examples/replay`` wrote: commands, statuses, reasons, phase times [s], SQP steps,
    whether the rescue solver gave the plan, and the printed summary."""

    u: np.ndarray
    status: list
    reasons: list
    prepare_s: np.ndarray
    feedback_s: np.ndarray
    iterations: np.ndarray
    rescued: np.ndarray
    summary: dict
    stdout: str


_SUMMARY = re.compile(r"^(vn_prepare|vn_feedback|step)\s+\[ms\]: p50 (\S+) p99 (\S+) max (\S+)$")


def replay(project, rec: Recording, workdir, env: dict | None = None) -> Replay:
    """``examples/replay`` of the built ``project`` on the measurements of ``rec``."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    meas, cmds = workdir / f"measurements_{rec.task}.csv", workdir / f"commands_{rec.task}.csv"
    write_measurements(rec, meas)
    faulty = any(fail for *_, fail in rec.rows)     # the solver faults need the test hook
    exe = Path(project) / "examples" / ("replay_hooks" if faulty else "replay")
    proc = subprocess.run([str(exe), str(meas), str(cmds), *[repr(float(v)) for v in rec.eta_ref]],
                          capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"{exe} failed (exit {proc.returncode}): {proc.stderr.strip()}")
    with open(cmds, newline="") as f:
        rows = list(csv.DictReader(f))
    summary = {}
    for line in proc.stdout.splitlines():
        m = _SUMMARY.match(line.strip())
        if m:
            summary[m[1]] = {"p50_ms": float(m[2]), "p99_ms": float(m[3]), "max_ms": float(m[4])}
        elif line.startswith("peak memory [kB]:"):
            summary["peak_memory_kB"] = int(line.split(":")[1])
        elif line.startswith("peak memory after vn_create [kB]:"):
            summary["memory_after_create_kB"] = int(line.split(":")[1])
        elif line.startswith("controller memory allocated by vn_create:"):
            summary["allocated_bytes"] = int(line.split(":")[1].split()[0])
        elif line.startswith("allocations in vn_prepare and vn_feedback:"):
            summary["allocations"] = int(line.split(":")[1])
        elif line.startswith("heap fallbacks"):
            summary["heap_fallbacks"] = int(line.split(":")[1])
    return Replay(np.array([[float(r[f"u{i}"]) for i in range(6)] for r in rows]),
                  [r["status"] for r in rows], [r["reason"] for r in rows],
                  np.array([float(r["prepare_s"]) for r in rows]),
                  np.array([float(r["feedback_s"]) for r in rows]),
                  np.array([int(r["iterations"]) for r in rows]),
                  np.array([r["rescued"] == "1" for r in rows]), summary, proc.stdout)


def compare(rec: Recording, rep: Replay, rtol: float = RTOL) -> dict:
    """How the export's answers agree with the Python NMPC's: the largest relative difference
    of a command entry (``|u_C - u_Py| / max(|u_Py|, 1)``), the steps beyond ``rtol``, those
    whose status or reason differs, and whether every command is bit for bit the same."""
    if rep.u.shape != rec.u.shape:
        raise ValueError(f"the replay has {rep.u.shape[0]} steps, the run {rec.u.shape[0]}")
    rel = np.abs(rep.u - rec.u) / np.maximum(np.abs(rec.u), 1.0)
    worst = rel.max(axis=1)
    return {"steps": int(rec.u.shape[0]), "max_rel_diff": float(worst.max()),
            "bitwise_equal_steps": int(np.sum(np.all(rep.u == rec.u, axis=1))),
            "beyond_tolerance": [int(k) for k in np.flatnonzero(worst > rtol)],
            "status_differs": [int(k) for k, (a, b) in enumerate(zip(rec.status, rep.status,
                                                                     strict=True)) if a != b],
            "reason_differs": [int(k) for k, (a, b) in enumerate(zip(rec.reasons, rep.reasons,
                                                                     strict=True)) if a != b],
            "statuses": sorted(set(rec.status)), "rtol": rtol}
