"""Closed-loop simulation of one task with one controller, and its result.

The loop, per control period ``dt``: measure the plant (sensor), ask the controller for a command,
sample the disturbance on the plant's sub-step grid, advance the plant by one Function call.
:func:`closed_loop` is that loop as a generator, one :class:`Step` per control period;
:func:`simulate` drains it and computes the metrics, and benchmarks and notebooks that need to
time, interleave or inspect single steps iterate it themselves instead of copying the loop.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from model import Platform, PowerCurve, VerenikiParams
from model.validation import check_int, check_positive, check_range
from ocp.guard import guard
from ocp.interface import Preparable, Status, is_failure
from ocp.registry import make_controller

from .environment import CalmWater
from .faults import reconfigure, replacement
from .io import jsonable, software_versions
from .limits import MASS_FACTOR_RANGE
from .metrics import compute_metrics
from .plant import Plant
from .run_record import failure_summary, health, save_run, settings_far_outside
from .sensors import IdealSensor
from .tasks import Task, get_task
from .transient import transient_metrics


@dataclass
class SimulationResult:
    """Time series and metrics of one run.

    Attributes
    ----------
    t : (N,) array  — sample times [s]
    x : (N, 12) array — plant states (layout :data:`model.STATE_NAMES`)
    u : (N, 6) array — commands applied from each sample on
    xdot : (N, 12) array — true state derivatives
    tau_des : (N, 3) array — the controller's desired wrench where it reports one (else NaN)
    solve_time_s : (N,) array — controller compute time per step [s] (a preparing controller's:
      its preparation and its feedback, ``extra["prepare_time_s"]``, ``extra["feedback_time_s"]``)
    status : list of str — controller status per step
    metrics : dict — see :func:`sim.metrics.compute_metrics`
    config : dict — full configuration of the run
    extra : dict — further time series saved with the run
    reasons : list of str — the controller's ``info["reason"]`` per step ("" where none)
    eta_ref : (N, 3) array — the pose the controller steered to: its reference where it reports
        one (``info["eta_ref"]``, the backstepping's trajectory), else the task's target [m, m, rad]
    measurement : (N, 18) array — what the controller was given (the entries of
        :meth:`ocp.interface.Measurement.stacked`: eta, nu, eta_dot, eta_ddot, J, phi)
    tau_env : (N, 3) array — the environment's wrench on the platform in {B} about G [N, N, N m]
        (current, waves and wind: what the water and air add to the calm-water drag)
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    xdot: np.ndarray
    tau_des: np.ndarray
    solve_time_s: np.ndarray
    status: list
    metrics: dict
    config: dict
    extra: dict = field(default_factory=dict)
    reasons: list = field(default_factory=list)
    eta_ref: np.ndarray | None = None
    measurement: np.ndarray | None = None
    tau_env: np.ndarray | None = None

    @property
    def healthy(self) -> bool:
        """``False`` when too many steps failed or a setting is far outside its range
        (:mod:`sim.run_record`); the metrics' ``healthy``."""
        return bool(self.metrics.get("healthy", True))

    @property
    def summary(self) -> dict:
        """JSON-ready summary: task, controller, seed, ``healthy`` (and why not), metrics and the
        configuration."""
        return {"task": self.config["task"]["name"], "controller": self.config["controller"],
                "seed": self.config.get("seed"), "healthy": self.healthy,
                "unhealthy_because": self.metrics.get("unhealthy_because", []),
                "metrics": self.metrics, "config": self.config}

    def save(self, out_dir: str | Path, stem: str | None = None,
             formats=("json", "npz")) -> dict[str, Path]:
        """Write ``<stem>.npz`` (time series), ``<stem>.json`` (summary) and, with ``"csv"`` in
        ``formats``, ``<stem>.csv`` atomically (:func:`sim.run_record.save_run`)."""
        stem = stem or f"task{self.config['task']['name']}_{self.config['controller']}"
        return save_run(self, out_dir, stem, formats)


@dataclass
class Step:
    """One control period of :func:`closed_loop`.

    Attributes
    ----------
    k : int — index of the period (0 ... n)
    t : float — its start time [s]
    x : (12,) array — plant state at ``t``
    measurement : ocp.interface.Measurement — what the controller was given
    u : (6,) array — the command the controller asked for (its own, before the command guard
      bounds it: what the "commanded thrust" metrics judge); the guard's safe command where
      the controller's answer was not used
    info : dict — the controller's info dict of this step
    xdot : (12,) array — true state derivative at ``t`` under ``applied``
    applied : (6,) array — what left the guard and drove the plant over the period (thrust in
      [J_min, J_max]; the plant clips to the same interval, so its motion is that of ``u``)
    """

    k: int
    t: float
    x: np.ndarray
    measurement: object
    u: np.ndarray
    info: dict
    xdot: np.ndarray
    applied: np.ndarray | None = None


def closed_loop(task: Task, ctrl, plant: Plant, environment, sensor, seed: int | None = 0,
                fault=None) -> Iterator[Step]:
    """The closed loop of one run as a generator: one :class:`Step` per control period.

    ``n + 1`` steps for ``n = round(task.t_final / ctrl.dt)``: the plant advances after every
    step but the last. The environment and sensor are reset with ``seed``, the controller with
    the first measurement, before the first step. :func:`simulate` is this loop drained.

    A controller with a preparation phase (:class:`ocp.interface.Preparable`, the real-time
    NMPC) has its ``prepare()`` called after each command was applied (after the step is
    yielded), before the next measurement.

    A controller that is not yet behind the command guard (:mod:`ocp.guard`: a user's own
    object) is wrapped here, so that no command of any controller reaches the plant unbounded.
    A ``fault`` (:class:`sim.faults.JetFailure`) acts on the command between the guard and
    the plant from its time ``at`` on (``Step.applied`` is what it leaves); a failure during
    the run (``at > 0``) is told to the controller at the first step at or after
    ``fault.detected_at`` (:func:`sim.faults.reconfigure`, before that step's command; a
    controller replaced then is built before the first step, :func:`sim.faults.replacement`).
    """
    ctrl = guard(ctrl, plant.platform.params, task.eta_target)
    n = int(round(task.t_final / ctrl.dt))
    environment.reset(seed)
    grid = plant.substep_grid(ctrl.dt * np.arange(n + 1))  # row k: plant.substep_times(k dt)
    if hasattr(environment, "plan"):      # it may precompute what depends on time alone
        environment.plan(grid)
    if hasattr(sensor, "reseed"):                       # a noisy sensor draws from the run's seed
        sensor.reseed(seed)
    x = plant.platform.initial_state(task.eta_start)
    u_prev = np.concatenate([x[6:9], x[9:12]])          # jets hold what they do at t = 0
    W = environment.sample(grid[0], x)
    xdot = plant.xdot(x, u_prev, W[:, 0])
    sensor.reset(0.0, x, xdot)
    ctrl.reset(0.0, sensor.measure(0.0, x, xdot))
    uses_xdot = getattr(sensor, "uses_xdot", True)     # the GPS sensor differences its pose
    prepare = ctrl.prepare if isinstance(ctrl, Preparable) else None
    detect = getattr(fault, "detected_at", None)
    spare = None if detect is None else replacement(ctrl.inner, fault.jet)    # built now
    active = getattr(fault, "active", lambda t: True)   # a fault with apply() alone: always
    dt = ctrl.dt
    for k in range(n + 1):
        tk = dt * k
        if k > 0:
            W = environment.sample(grid[k], x)
            # the body acceleration does not depend on the command, only on x and w
            xdot = plant.xdot(x, u_prev, W[:, 0]) if uses_xdot else None
        m = sensor.measure(tk, x, xdot)
        if detect is not None and tk >= detect - 5e-7:
            detect, ctrl = None, _told(ctrl, fault, tk, m, plant.platform.params, task, spare)
            prepare = ctrl.prepare if isinstance(ctrl, Preparable) else None
        u, info = ctrl.step(tk, m)
        u = np.asarray(u, float).reshape(6)
        if fault is not None and active(tk):
            u = fault.apply(u)
        asked = np.asarray(info.get("command_requested", u), float)
        xdot_u, x_next = plant.period(x, u, W)          # xdot under u and the period's end
        yield Step(k, tk, x, m, asked, info, xdot_u, u)
        if k < n:
            x = x_next
            if prepare is not None:     # the next step's work that needs no measurement
                prepare()
        u_prev = u


def _told(ctrl, fault, t: float, m, params, task, spare):
    """The guarded controller once told of ``fault`` at ``t`` (:func:`sim.faults.reconfigure`
    with the ``spare`` built before the run); a replaced controller gets a guard of its own."""
    new = reconfigure(ctrl.inner, fault.jet, t, m, spare)
    return ctrl if new is ctrl.inner else guard(new, params, task.eta_target)


def simulate(task: Task | str, controller="mbpid", *, controller_settings: dict | None = None,
             params: VerenikiParams | None = None, mass_factor: float = 1.0,
             environment=None, sensor=None, plant_dt: float = 0.05,
             t_final: float | None = None, seed: int | None = 0,
             power_curve: PowerCurve | None = None, progress=None,
             fault=None) -> SimulationResult:
    """Simulate ``task`` in closed loop with ``controller``.

    Parameters
    ----------
    task : Task or str
        A :class:`sim.tasks.Task` or its name (``"A"``, ``"B"``).
    controller : str or Controller
        A registry name (built for the nominal platform and this task) or a controller object.
    controller_settings : dict, optional
        Overrides of the controller's ``*Config`` fields.
    params : VerenikiParams, optional
        Nominal parameters (default the paper's); the controller always gets these.
    mass_factor : float
        The *plant's* mass and inertia are ``mass_factor`` times the nominal ones.
    environment : object, optional
        Disturbance source (default calm water), see :mod:`sim.environment`.
    sensor : object, optional
        Measurement model (default the ideal sensor), see :mod:`sim.sensors`.
    plant_dt : float
        RK4 step of the plant [s].
    t_final : float, optional
        Duration [s]; default the task's T.
    seed : int, optional
        Seed of the environment's and sensor's random processes.
    power_curve : model.PowerCurve, str or Path, optional
        Curve for the energy metric, or its CSV file (read before the run; default the shipped
        curve).
    progress : callable, optional
        Called as ``progress(k, n, failures)`` every 10 steps and at the last: step ``k`` of
        ``n``, the controller's failed steps so far (e.g. :meth:`sim.progress.Progress.set`).
    fault : sim.faults.JetFailure, optional
        A jet out of service on the plant side (see :func:`closed_loop`); one that fails during
        the run (``at > 0``, before its end) adds the transient's metrics
        (:func:`sim.transient.transient_metrics` on the task's target circle and heading
        tolerance).

    Raises
    ------
    TypeError
        For an argument of the wrong kind (a task that is not a Task or name, a controller
        that is neither a name nor a Controller, an environment or sensor without its methods).
    ValueError
        For a value out of range (``mass_factor`` in [0.1, 10], ``t_final`` in (0, 86400] s,
        ``seed`` >= 0), an unknown name, or an unreadable power curve -- all before any step.
    """
    # every argument is checked here, before any work: a bad one fails now, not after the run
    task, power_curve = _checked_arguments(task, controller, controller_settings, params,
                                           mass_factor, environment, sensor, plant_dt,
                                           seed, power_curve, progress)
    if fault is not None and not _has_methods(fault, "apply"):
        raise TypeError(f"fault={fault!r} is not a fault (an object with apply); use "
                        "sim.faults.JetFailure")
    if t_final is not None:
        task = task.with_duration(t_final)
    if getattr(fault, "transient", False) and fault.at >= task.t_final:
        raise ValueError(f"fault.at={fault.at:g} s is not allowed; the jet must fail before "
                         f"the run's end ({task.t_final:g} s)")
    params = params if params is not None else VerenikiParams()
    nominal = Platform.shared(params)
    plant_platform = (nominal if mass_factor == 1.0
                      else Platform.shared(params.with_mass_factor(mass_factor)))
    problem = task.problem()
    if isinstance(controller, str):
        ctrl = make_controller(controller, nominal, problem, **(controller_settings or {}))
    else:
        ctrl = controller
    environment = environment if environment is not None else CalmWater()
    sensor = sensor if sensor is not None else IdealSensor(nominal)
    plant = Plant(plant_platform, control_dt=ctrl.dt, plant_dt=plant_dt)

    n = int(round(task.t_final / ctrl.dt))
    t = ctrl.dt * np.arange(n + 1)
    X = np.zeros((n + 1, 12))
    Xd = np.zeros((n + 1, 12))
    U = np.zeros((n + 1, 6))
    TAU = np.full((n + 1, 3), np.nan)
    ST = np.zeros(n + 1)
    REF = np.tile(np.asarray(task.eta_target, float), (n + 1, 1))
    MEAS = np.full((n + 1, 18), np.nan)
    PT, FT = np.full(n + 1, np.nan), np.full(n + 1, np.nan)    # the two phases, where reported
    status, reasons = [], []
    n_failed = 0
    solvers = None          # the controller's account of its solvers (the NMPC's codegen status)
    wall0, cpu0 = time.perf_counter(), time.thread_time()
    for s in closed_loop(task, ctrl, plant, environment, sensor, seed, fault):
        k, info = s.k, s.info
        if solvers is None and info.get("codegen") is not None:
            solvers = str(info["codegen"])
        X[k], U[k], Xd[k] = s.x, s.u, s.xdot
        if "tau_des" in info:
            TAU[k] = info["tau_des"]
        if "eta_ref" in info:
            REF[k] = info["eta_ref"]
        if callable(getattr(s.measurement, "stacked", None)):
            MEAS[k] = s.measurement.stacked()
        ST[k] = info.get("solve_time_s", np.nan)
        PT[k] = info.get("prepare_time_s", np.nan)
        FT[k] = info.get("feedback_time_s", np.nan)
        status.append(str(info.get("status", Status.OK)))
        reasons.append(str(info.get("reason", "")))
        n_failed += is_failure(status[-1])
        if progress is not None and (k % 10 == 0 or k == n):
            progress(k, n, n_failed)
    wall, cpu = time.perf_counter() - wall0, time.thread_time() - cpu0
    metrics = compute_metrics(t, X, U, Xd, power_curve, task.eta_target, task.target_radius,
                              task.heading_tolerance, params.J_max, params.phi_rate_max)
    if getattr(fault, "transient", False):
        metrics.update(transient_metrics(t, X, task.eta_target, task.target_radius,
                                         task.heading_tolerance, fault.at, fault.detected_at))
    finite_st = ST[np.isfinite(ST)]
    st_median, st_p99, st_max = _ms_stats(ST)
    metrics.update({
        "solve_time_median_ms": st_median,
        "solve_time_max_ms": st_max,
        "solve_time_p99_ms": st_p99,
        # real-time capability, measured and not acted on (unless the controller's deadline is)
        "steps_over_period": int(np.sum(finite_st > ctrl.dt)),
        "wall_time_s": wall,
        # the loop's CPU (this thread's, as the campaigns' run records count it: a threaded
        # executor runs several runs in one process): what the simulated time cost, without
        # the start-up, the report or the figures
        "cpu_time_s": cpu,
        "sim_seconds_per_wall_second": task.t_final / wall if wall > 0 else None,
    })
    failures = failure_summary(status, reasons)
    far = settings_far_outside(getattr(ctrl, "config", None))
    healthy, why = health(failures, far)
    metrics.update(failures, settings_far_outside=far, healthy=healthy, unhealthy_because=why)
    extra = {}
    if np.any(np.isfinite(FT)):     # a controller that reports its preparation and feedback
        metrics.update(_phase_metrics(PT, FT))
        extra = {"prepare_time_s": PT, "feedback_time_s": FT}
    config = {
        "task": {"name": task.name, "eta_start": list(task.eta_start),
                 "eta_target": list(task.eta_target), "t_final": task.t_final,
                 "target_radius_m": task.target_radius,
                 "heading_tolerance_rad": task.heading_tolerance},
        "controller": getattr(ctrl, "name", str(controller)),
        "controller_config": _config_dict(ctrl),
        "mass_factor": mass_factor,
        "params": {k: getattr(params, k) for k in params.__dataclass_fields__ if k != "_h"},
        "environment": environment.describe() if hasattr(environment, "describe") else {},
        "sensor": sensor.describe() if hasattr(sensor, "describe") else {},
        "control_dt_s": ctrl.dt, "plant_dt_s": plant.plant_dt, "seed": seed,
        "power_curve": power_curve.path, "software": software_versions(),
    }
    if solvers is not None:     # which generated builds (content keys) or in-memory solvers ran
        config["controller_solvers"] = solvers
    if fault is not None:
        config["fault"] = fault.describe()
    return SimulationResult(t, X, U, Xd, TAU, ST, status, metrics, jsonable(config),
                            reasons=reasons, eta_ref=REF, measurement=MEAS,
                            tau_env=environment_wrench(plant_platform, X, Xd),
                            extra=extra)


def _ms_stats(seconds: np.ndarray) -> tuple:
    """Median, p99 and largest of the finite times in ``seconds``, in ms (``None`` each when
    there is none)."""
    v = seconds[np.isfinite(seconds)]
    if not v.size:
        return None, None, None
    return (float(np.median(v) * 1e3), float(np.percentile(v, 99) * 1e3),
            float(np.max(v) * 1e3))


def _phase_metrics(prepare_s: np.ndarray, feedback_s: np.ndarray) -> dict:
    """Median, p99 and largest time [ms] of the preparation and the feedback phase."""
    out = {}
    for name, v in (("prepare", prepare_s), ("feedback", feedback_s)):
        p50, p99, largest = _ms_stats(v)
        out.update({f"{name}_time_p50_ms": p50, f"{name}_time_p99_ms": p99,
                    f"{name}_time_max_ms": largest})
    return out


def environment_wrench(platform: Platform, X: np.ndarray, Xd: np.ndarray) -> np.ndarray:
    """The environment's wrench (N, 3) in {B} about G [N, N, N m] at each step, read off the
    plant's own derivative: eq. (6)'s balance ``M nu_dot = tau_h + tau_wind + tau_jets`` less
    the jets (``Platform.jet_wrench``) and the calm-water drag of the platform's own motion
    (``Platform.q``), so nothing of the environment is sampled or integrated again."""
    n = X.shape[0]
    jets = np.asarray(platform.jet_wrench.map(n)(X[:, 6:9].T, X[:, 9:12].T)).T
    calm = np.asarray(platform.q.map(n)(X[:, 3:6].T)).T
    return Xd[:, 3:6] @ np.asarray(platform.M).T - jets - calm


def _has_methods(obj, *names) -> bool:
    return all(callable(getattr(obj, n, None)) for n in names)


def _checked_arguments(task, controller, controller_settings, params, mass_factor,
                       environment, sensor, plant_dt, seed, power_curve, progress):
    """:func:`simulate`'s arguments checked (``TypeError``/``ValueError`` naming the argument);
    the task and the power curve (read now when given as a path)."""
    if isinstance(task, str):
        task = get_task(task)
    elif not isinstance(task, Task):
        raise TypeError(f"task={task!r} is not a Task or a task name; choose one of A, B")
    if not isinstance(controller, str) and not (_has_methods(controller, "step", "reset")
                                                and hasattr(controller, "dt")):
        raise TypeError(f"controller={controller!r} is not a controller name or a Controller "
                        "(an object with step, reset and dt)")
    if controller_settings is not None and not isinstance(controller_settings, dict):
        raise TypeError(f"controller_settings={controller_settings!r} is not a dict of "
                        "config fields")
    if params is not None and not isinstance(params, VerenikiParams):
        raise TypeError(f"params={params!r} is not a model.VerenikiParams")
    check_range("mass_factor", mass_factor, *MASS_FACTOR_RANGE)
    if environment is not None and not _has_methods(environment, "reset", "sample"):
        raise TypeError(f"environment={environment!r} is not an environment (an object with "
                        "reset and sample); build one with sim.environment.make_environment")
    if sensor is not None and not _has_methods(sensor, "reset", "measure"):
        raise TypeError(f"sensor={sensor!r} is not a sensor (an object with reset and measure); "
                        "build one with sim.sensors.make_sensor")
    check_positive("plant_dt", plant_dt, " s")
    if seed is not None:
        check_int("seed", seed, low=0)
    if progress is not None and not callable(progress):
        raise TypeError(f"progress={progress!r} is not callable")
    if power_curve is None:
        power_curve = PowerCurve()
    elif isinstance(power_curve, (str, Path)):
        power_curve = PowerCurve(power_curve)
    elif not _has_methods(power_curve, "power"):
        raise TypeError(f"power_curve={power_curve!r} is not a model.PowerCurve or a CSV path")
    return task, power_curve


def _config_dict(ctrl) -> dict:
    cfg = getattr(ctrl, "config", None)
    if cfg is None or not hasattr(cfg, "__dataclass_fields__"):
        return {}
    # the flat settings of a config by sections (ocp.nmpc.NMPCConfig), else its fields
    return jsonable(cfg.to_dict() if callable(getattr(cfg, "to_dict", None))
                    else dataclasses.asdict(cfg))
