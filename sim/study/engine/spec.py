"""One closed-loop run of a study: its specification, its content hash and its execution.

A :class:`RunSpec` is everything that decides one simulation (task, controller, settings,
parasitic switch, plant mass factor, seed, duration, environment, sensor). Its content hash
:attr:`RunSpec.key` names the run's files, so a campaign can be resumed and two studies that
need the same run (Task A performance = mass increase 0 = parasitic "on") share it.
:func:`execute` runs one spec and returns a JSON-ready *record*; it never raises for a failing
controller, so a campaign goes on.

The layers and their import arrows are described in ``docs/architecture.md``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
import traceback
from dataclasses import dataclass

import numpy as np

from model import Platform
from model.validation import check_choice, check_int, check_positive
from ocp.interface import is_failure
from ocp.registry import make_controller

from ...environment import make_environment
from ...faults import JetFailure, failed_controller, failure_run, jet_index
from ...io import git_commit, jsonable
from ...sensors import make_sensor
from ...simulate import simulate
from ...tasks import TASKS, get_task

#: Format of a run record; part of every run's hash.
RUN_FORMAT = "vereniki-run/1"
#: Metrics that measure compute time: the only ones that differ between repeated runs.
TIMING_KEYS = frozenset({"solve_time_median_ms", "solve_time_max_ms", "solve_time_p99_ms",
                         "steps_over_period", "wall_time_s", "cpu_time_s",
                         "sim_seconds_per_wall_second",
                         *(f"{phase}_time_{q}_ms" for phase in ("prepare", "feedback")
                           for q in ("p50", "p99", "max"))})


def freeze(value):
    """Canonical, hashable form of a JSON-like value (lists -> tuples, dicts -> sorted pairs)."""
    if isinstance(value, dict):
        return tuple(sorted((str(k), freeze(v)) for k, v in value.items()))
    if isinstance(value, (list, tuple, np.ndarray)):
        return tuple(freeze(v) for v in value)
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        return float(value)
    return value


def thaw_pairs(pairs) -> dict:
    """Inverse of :func:`pairs`: a dict of JSON-ready values (tuples -> lists)."""
    return {k: _thaw(v) for k, v in pairs}


def _thaw(value):
    if isinstance(value, tuple):
        return [_thaw(v) for v in value]
    return value


def pairs(value) -> tuple:
    """Settings given as dict or pairs -> sorted tuple of (key, frozen value)."""
    if value is None:
        return ()
    items = value.items() if isinstance(value, dict) else value
    return tuple(sorted((str(k), freeze(v)) for k, v in items))


def _safe(name: str) -> str:
    return "".join(c if (c.isalnum() or c in "+-._") else "_" for c in name)


@dataclass(frozen=True)
class RunSpec:
    """Everything that decides one closed-loop run.

    Attributes
    ----------
    task : str
        Task name (``"A"``, ``"B"``).
    controller : str
        Registry name of the controller.
    settings : tuple of (str, value) pairs
        Overrides of the controller's config fields (incl. ``aggressiveness``); a dict is
        accepted and stored as sorted pairs.
    parasitic : bool or None
        Parasitic-thrust reduction of eq. (11) on/off; ``None`` leaves the controller's default
        (and passes nothing, so controllers without an allocation accept the spec).
    mass_factor : float
        Plant mass and inertia factor [-] (> 0); the controller keeps the nominal model.
    seed : int
        Seed of the environment's and sensor's random processes (given once, to the closed
        loop, which reseeds both).
    t_final : float or None
        Duration [s]; ``None`` is the task's T (600 s).
    environment : str
        Environment kind (one of :data:`sim.environment.ENVIRONMENTS`).
    environment_config : tuple of pairs
        Keyword settings of the environment.
    sensor : str
        Sensor kind (one of :data:`sim.sensors.SENSORS`).
    sensor_config : tuple of pairs
        Keyword settings of the sensor.
    plant_dt : float
        RK4 step of the plant [s].
    failed_jet : str or None
        Jet out of service from t = 0 (``"A"``, ``"B"``, ``"C"``; :mod:`sim.faults`): held at
        ``J_min`` on the plant side, and the controller told (its settings must let it
        re-allocate: :func:`sim.faults.failure_settings`). ``None`` (default): intact, and the
        field is left out of :meth:`to_dict`, so the runs that existed before it keep their
        hashes.
    fail_at : float
        With ``failed_jet``: the time [s] the jet fails (``0``, default: from the start; later:
        the run is intact until then, :class:`sim.faults.JetFailure`). Left out of
        :meth:`to_dict` when 0.
    detect_after : float
        With ``fail_at > 0``: the delay [s] before the controller is told (default 1 s).
    """

    task: str
    controller: str
    settings: tuple = ()
    parasitic: bool | None = None
    mass_factor: float = 1.0
    seed: int = 0
    t_final: float | None = None
    environment: str = "calm"
    environment_config: tuple = ()
    sensor: str = "ideal"
    sensor_config: tuple = ()
    plant_dt: float = 0.05
    failed_jet: str | None = None
    fail_at: float = 0.0
    detect_after: float = 1.0

    def __post_init__(self) -> None:
        check_choice("task", self.task, TASKS)
        if not self.controller or not isinstance(self.controller, str):
            raise ValueError(f"controller={self.controller!r} is not a controller name")
        object.__setattr__(self, "settings", pairs(self.settings))
        object.__setattr__(self, "environment_config", pairs(self.environment_config))
        object.__setattr__(self, "sensor_config", pairs(self.sensor_config))
        if self.parasitic is not None:
            object.__setattr__(self, "parasitic", bool(self.parasitic))
        # rounded so that 1 + 0.3 and 1.3 name the same run
        object.__setattr__(self, "mass_factor",
                           round(check_positive("mass_factor", self.mass_factor), 12))
        object.__setattr__(self, "seed", check_int("seed", self.seed, low=0))
        if self.t_final is not None:
            object.__setattr__(self, "t_final", float(check_positive("t_final", self.t_final, " s")))
        object.__setattr__(self, "plant_dt", float(check_positive("plant_dt", self.plant_dt, " s")))
        if self.failed_jet is not None:
            jet_index(self.failed_jet)
        JetFailure(self.failed_jet or "A", at=self.fail_at, detected_after=self.detect_after)
        if self.fail_at > 0 and self.failed_jet is None:
            raise ValueError(f"fail_at={self.fail_at:g} s needs a failed_jet (A, B or C)")
        object.__setattr__(self, "fail_at", float(self.fail_at))
        object.__setattr__(self, "detect_after", float(self.detect_after))

    # -- identity ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-ready form (the hash is computed from it)."""
        out = {"task": self.task, "controller": self.controller,
                "settings": thaw_pairs(self.settings), "parasitic": self.parasitic,
                "mass_factor": self.mass_factor, "seed": self.seed, "t_final": self.t_final,
                "environment": self.environment,
                "environment_config": thaw_pairs(self.environment_config),
                "sensor": self.sensor, "sensor_config": thaw_pairs(self.sensor_config),
                "plant_dt": self.plant_dt}
        if self.failed_jet is not None:      # absent when intact: older runs keep their keys
            out["failed_jet"] = self.failed_jet
        if self.fail_at > 0:                 # absent from the start: those runs keep their keys
            out.update(fail_at=self.fail_at, detect_after=self.detect_after)
        return out

    @classmethod
    def from_dict(cls, d: dict) -> RunSpec:
        """The spec of :meth:`to_dict`'s output."""
        return cls(**d)

    @property
    def key(self) -> str:
        """Stable content hash (16 hex digits) of the spec and the run-record format."""
        text = json.dumps({"format": RUN_FORMAT, **self.to_dict()}, sort_keys=True,
                          separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def stem(self) -> str:
        """Readable file stem: task, controller, mass factor, seed and the hash."""
        failed = f"_f{self.failed_jet}" if self.failed_jet is not None else ""
        failed += f"t{self.fail_at:g}" if self.fail_at > 0 else ""
        return (f"{self.task}_{_safe(self.controller)}_m{self.mass_factor:g}_s{self.seed}"
                f"{failed}_{self.key}")

    @property
    def aggressiveness(self) -> float | None:
        """The ``aggressiveness`` setting, or ``None``."""
        return dict(self.settings).get("aggressiveness")

    def controller_settings(self) -> dict:
        """The settings passed to the controller factory."""
        s = thaw_pairs(self.settings)
        s = {k: tuple(v) if isinstance(v, list) else v for k, v in s.items()}
        if self.parasitic is not None:
            s["parasitic"] = self.parasitic
        return s

    def replace(self, **changes) -> RunSpec:
        """Copy with ``changes``."""
        return dataclasses.replace(self, **changes)

    @property
    def wants_series(self) -> bool:
        """Time series are kept for nominal-mass, default-parasitic runs (the figures' runs)."""
        return self.mass_factor == 1.0 and self.parasitic is None


def make_models(environment: str, environment_config, sensor: str, sensor_config, task):
    """The environment (pushing against ``task``) and the sensor of a run, from their kinds and
    settings (:func:`sim.environment.make_environment`, :func:`sim.sensors.make_sensor`). The
    seed is not given here: the closed loop reseeds both with the run's seed."""
    return (make_environment(environment, task=task, **dict(environment_config)),
            make_sensor(sensor, Platform.shared(), **dict(sensor_config)))


def build_controller(name: str, task, settings: dict):
    """The controller ``name`` built once for ``task`` on the nominal platform, its ``settings``
    checked against its config's field types (:func:`model.validation.check_settings`).

    Cheap next to a run; done before the first run so that an unknown key, a value such as
    ``parasitic=maybe`` or a failing C compile stops a campaign (or ``vereniki run``) at once
    instead of being recorded in every run.

    Raises
    ------
    ValueError
        For an unknown controller or setting, or a value its field does not take.
    codegen.CompilationError, codegen.CompilerNotFoundError
        When the NMPC's solvers do not compile (propagated for the caller to report).
    """
    return make_controller(name, Platform.shared(), task.problem(), **settings)


def execute(spec: RunSpec) -> tuple[dict, dict | None]:
    """Simulate ``spec``; return ``(record, series)``.

    ``record`` is JSON-ready: ``status`` is ``"ok"``, ``"solver_failures"`` (the run completed but
    the controller reported failed steps; metrics are kept) or ``"failed"`` (it raised; no
    metrics). ``series`` holds float32 time series for the figures (``t``, ``x``, ``u``, the
    jets' angle rates ``phi_rate`` and the controller's demanded wrench ``tau_des``) where
    :attr:`RunSpec.wants_series`, else ``None``. Only ``KeyboardInterrupt``/``SystemExit``
    propagate.
    """
    record = {"format": RUN_FORMAT, "key": spec.key, "spec": spec.to_dict(), "status": "failed",
              "error": None, "traceback": None, "metrics": None, "config": None,
              "failed_steps": None, "source": git_commit(),
              "host": os.uname().nodename if hasattr(os, "uname") else ""}
    t0, c0 = time.perf_counter(), time.thread_time()   # thread CPU: right for Dask threads too
    try:
        task = get_task(spec.task)
        environment, sensor = make_models(spec.environment, spec.environment_config,
                                          spec.sensor, spec.sensor_config, task)
        controller, settings, fault = spec.controller, spec.controller_settings(), None
        if spec.failed_jet is not None and spec.fail_at > 0:     # told during the run
            settings, fault = failure_run(controller, settings, spec.failed_jet, task.problem(),
                                          spec.fail_at, spec.detect_after)
        elif spec.failed_jet is not None:    # the controller told, the plant's jet held at J_min
            controller = failed_controller(controller, settings, spec.failed_jet, task.problem())
            settings, fault = None, JetFailure(spec.failed_jet)
        result = simulate(task, controller, controller_settings=settings,
                          mass_factor=spec.mass_factor, environment=environment, sensor=sensor,
                          plant_dt=spec.plant_dt, t_final=spec.t_final, seed=spec.seed,
                          fault=fault)
    except Exception as exc:  # recorded, the campaign goes on
        record["error"] = f"{type(exc).__name__}: {str(exc).strip().splitlines()[0] if str(exc) else ''}"
        record["traceback"] = "".join(traceback.format_exception(exc)[-6:])
        record["run_wall_time_s"] = time.perf_counter() - t0
        record["run_cpu_time_s"] = time.thread_time() - c0
        return record, None
    reasons = result.reasons or [""] * len(result.status)
    bad = [(float(t), s + (f" ({r})" if r else "")) for t, s, r
           in zip(result.t, result.status, reasons, strict=True) if is_failure(s)]
    record.update(status="ok" if not bad else "solver_failures", metrics=jsonable(result.metrics),
                  config=result.config, failed_steps=len(bad),
                  run_wall_time_s=time.perf_counter() - t0, run_cpu_time_s=time.thread_time() - c0)
    if bad:
        record["error"] = (f"controller reported {len(bad)} failed step(s) of {len(result.t)}; "
                           f"first at t={bad[0][0]:g} s: {bad[0][1]}")
    series = None
    if spec.wants_series:
        # what the figures need, in float32: ~0.4 MB per 600 s run (compressed)
        series = {"t": result.t.astype(np.float32), "x": result.x.astype(np.float32),
                  "u": result.u.astype(np.float32),
                  "phi_rate": result.xdot[:, 9:12].astype(np.float32),
                  "tau_des": result.tau_des.astype(np.float32)}
    return record, series


def failed_record(spec: RunSpec, error: str) -> dict:
    """The record of a run whose worker died (no metrics)."""
    return {"format": RUN_FORMAT, "key": spec.key, "spec": spec.to_dict(), "status": "failed",
            "metrics": None, "config": None, "error": error, "traceback": None}
