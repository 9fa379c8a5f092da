"""Evaluation campaigns: many independent closed-loop runs, scheduled in parallel, persisted as
they finish, aggregated into the paper's studies (Sec. V).

Vocabulary
----------
* A :class:`RunSpec` is everything that decides one simulation (task, controller, settings,
  parasitic switch, plant mass factor, seed, duration, environment, sensor). Its content hash
  :attr:`RunSpec.key` names the run's files, so a campaign can be resumed and two studies that
  need the same run (Task A performance = mass increase 0 = parasitic "on") share it.
* :func:`execute` runs one spec and returns a JSON-ready *record* (metrics, configuration,
  status, error); it never raises for a failing controller, so a campaign goes on.
* :class:`RunStore` writes each record atomically (temporary file, then rename) under
  ``DIR/runs/`` as soon as it arrives; a record on disk is a finished run.
* Backends: inline (``jobs=1``), a process pool (``jobs>1``) or a Dask distributed cluster. Every
  run is deterministic given its spec, so results do not depend on the backend or ``jobs``
  (only the compute-time metrics in :data:`TIMING_KEYS` do).
* :func:`run_campaign` plans the studies of a :class:`CampaignConfig` (performance, parasitic
  on/off, mass robustness, over N seeds), runs the Task B same-``d_max`` tuning search
  (:class:`DmaxSearch`) and returns the aggregated ``metrics.json`` content
  (:func:`sim.report.build_report` writes it with the tables and figures).

Controllers are taken by name from :mod:`ocp.registry`; a name that is not registered is
recorded as unavailable, with the reason, instead of failing the campaign.
"""

from __future__ import annotations

import dataclasses
import hashlib
import heapq
import json
import math
import os
import sys
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from model.validation import (
    check_choice,
    check_int,
    check_nonnegative,
    check_positive,
)

from .io import atomic_write as _atomic_write
from .io import git_commit
from .io import jsonable as _jsonable
from .tasks import TASKS, get_task

#: The paper's three controllers and the constrained NMPC: the rows every report has.
PAPER_CONTROLLERS = ("mbpid", "bs", "lmpc", "nmpc")
#: Plant mass increases of Tables VII-IX / XVII-XIX (fractions; +0 % is the nominal plant).
MASS_INCREASES = (0.0, 0.1, 0.3, 0.5, 0.7, 0.9)
#: Controllers without a jet allocation: the parasitic-thrust reduction does not apply.
NO_ALLOCATION = frozenset({"nmpc"})
#: The paper's d_max for Task B [m] (Sec. V-B).
PAPER_DMAX_B = 13.0
STUDIES = ("performance", "parasitic", "robustness")
#: Metrics that measure compute time: the only ones that differ between repeated runs.
TIMING_KEYS = frozenset({"solve_time_median_ms", "solve_time_max_ms", "wall_time_s",
                         "sim_seconds_per_wall_second"})
RUN_FORMAT = "vereniki-run/1"
OK_STATUSES = ("ok", "solved")
# Rough relative cost of a run per controller: longest runs are scheduled first (LPT), which
# shortens the tail of a parallel campaign. Unknown names get 2.
_COST_HINT = {"nmpc": 20.0, "lmpc": 2.0, "bs": 2.0, "mbpid": 1.0}


# --------------------------------------------------------------------------------------------
# Run specification
# --------------------------------------------------------------------------------------------

def _freeze(value):
    """Canonical, hashable form of a JSON-like value (lists -> tuples, dicts -> sorted pairs)."""
    if isinstance(value, dict):
        return tuple(sorted((str(k), _freeze(v)) for k, v in value.items()))
    if isinstance(value, (list, tuple, np.ndarray)):
        return tuple(_freeze(v) for v in value)
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        return float(value)
    return value


def _thaw_pairs(pairs) -> dict:
    return {k: _thaw(v) for k, v in pairs}


def _thaw(value):
    if isinstance(value, tuple):
        return [_thaw(v) for v in value]
    return value


def _pairs(value) -> tuple:
    """Settings given as dict or pairs -> sorted tuple of (key, frozen value)."""
    if value is None:
        return ()
    items = value.items() if isinstance(value, dict) else value
    return tuple(sorted((str(k), _freeze(v)) for k, v in items))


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
        Seed of the environment's and sensor's random processes.
    t_final : float or None
        Duration [s]; ``None`` is the task's T (600 s).
    environment : str
        Environment kind (``"calm"``, ``"current"`` or a kind :mod:`sim.environment` builds).
    environment_config : tuple of pairs
        Keyword settings of the environment.
    sensor : str
        Sensor kind (``"ideal"`` or a kind :mod:`sim.sensors` builds).
    sensor_config : tuple of pairs
        Keyword settings of the sensor.
    plant_dt : float
        RK4 step of the plant [s].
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

    def __post_init__(self) -> None:
        check_choice("task", self.task, TASKS)
        if not self.controller or not isinstance(self.controller, str):
            raise ValueError(f"controller={self.controller!r} is not a controller name")
        object.__setattr__(self, "settings", _pairs(self.settings))
        object.__setattr__(self, "environment_config", _pairs(self.environment_config))
        object.__setattr__(self, "sensor_config", _pairs(self.sensor_config))
        if self.parasitic is not None:
            object.__setattr__(self, "parasitic", bool(self.parasitic))
        # rounded so that 1 + 0.3 and 1.3 name the same run
        object.__setattr__(self, "mass_factor",
                           round(check_positive("mass_factor", self.mass_factor), 12))
        object.__setattr__(self, "seed", check_int("seed", self.seed, low=0))
        if self.t_final is not None:
            object.__setattr__(self, "t_final", float(check_positive("t_final", self.t_final, " s")))
        object.__setattr__(self, "plant_dt", float(check_positive("plant_dt", self.plant_dt, " s")))

    # -- identity ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-ready form (the hash is computed from it)."""
        return {"task": self.task, "controller": self.controller,
                "settings": _thaw_pairs(self.settings), "parasitic": self.parasitic,
                "mass_factor": self.mass_factor, "seed": self.seed, "t_final": self.t_final,
                "environment": self.environment,
                "environment_config": _thaw_pairs(self.environment_config),
                "sensor": self.sensor, "sensor_config": _thaw_pairs(self.sensor_config),
                "plant_dt": self.plant_dt}

    @classmethod
    def from_dict(cls, d: dict) -> RunSpec:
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
        return (f"{self.task}_{_safe(self.controller)}_m{self.mass_factor:g}_s{self.seed}_"
                f"{self.key}")

    @property
    def aggressiveness(self) -> float | None:
        return dict(self.settings).get("aggressiveness")

    def controller_settings(self) -> dict:
        """The settings passed to the controller factory."""
        s = _thaw_pairs(self.settings)
        s = {k: tuple(v) if isinstance(v, list) else v for k, v in s.items()}
        if self.parasitic is not None:
            s["parasitic"] = self.parasitic
        return s

    def replace(self, **changes) -> RunSpec:
        return dataclasses.replace(self, **changes)

    @property
    def wants_series(self) -> bool:
        """Time series are kept for nominal-mass, default-parasitic runs (the figures' runs)."""
        return self.mass_factor == 1.0 and self.parasitic is None


# --------------------------------------------------------------------------------------------
# Environments and sensors by kind
# --------------------------------------------------------------------------------------------

def available_environments() -> tuple[str, ...]:
    """Kinds :func:`build_environment` knows on this installation."""
    from . import environment as env

    kinds = ["calm", "current"]
    kinds += [k for k in getattr(env, "ENVIRONMENTS", ()) if k not in kinds]
    return tuple(kinds)


def default_environment() -> tuple[str, dict]:
    """The campaign's default sea: the realistic one (``"sea"``, its default settings) where
    :mod:`sim.environment` has it, else a constant 0.25 m/s current against the task (with a
    warning)."""
    if "sea" in available_environments():
        return "sea", {}
    warnings.warn("sim.environment has no realistic sea on this installation; the campaign uses "
                  "a constant 0.25 m/s current against the task", stacklevel=2)
    return "current", {"speed": 0.25}


def build_environment(kind: str, config: dict, task):
    """Environment object of ``kind`` for ``task`` (disturbances pushing against the task), via
    :func:`sim.environment.make_environment` where it exists."""
    from . import environment as env

    factory = getattr(env, "make_environment", None)
    if factory is not None:
        return factory(kind, task=task, **dict(config))
    cfg = dict(config)
    if kind == "calm":
        return env.CalmWater()
    if kind == "current":
        return env.ConstantCurrent(cfg.pop("speed", 0.25),
                                   cfg.pop("direction", task.disturbance_direction))
    raise ValueError(f"environment={kind!r} is not known; choose one of "
                     f"{', '.join(available_environments())}")


def available_sensors() -> tuple[str, ...]:
    from . import sensors

    kinds = ["ideal"]
    kinds += [k for k in getattr(sensors, "SENSORS", ()) if k not in kinds]
    return tuple(kinds)


def default_sensor() -> str:
    """The GPS/compass sensor (noise, Butterworth filter, differenced rates) where
    :mod:`sim.sensors` has it, else the ideal one."""
    return "gps" if "gps" in available_sensors() else "ideal"


def build_sensor(kind: str, config: dict, platform, seed: int):
    """Sensor object of ``kind`` (``None`` for the simulator's default ideal sensor). The
    simulator reseeds a noisy sensor with the run's seed as well."""
    from . import sensors

    if kind == "ideal" and not config:
        return None
    factory = getattr(sensors, "make_sensor", None)
    if factory is None:
        raise ValueError(f"sensor={kind!r} is not known; choose one of "
                         f"{', '.join(available_sensors())}")
    return factory(kind, platform=platform, seed=seed, **dict(config))


# --------------------------------------------------------------------------------------------
# One run
# --------------------------------------------------------------------------------------------

def execute(spec: RunSpec) -> tuple[dict, dict | None]:
    """Simulate ``spec``; return ``(record, series)``.

    ``record`` is JSON-ready: ``status`` is ``"ok"``, ``"solver_failures"`` (the run completed but
    the controller reported failed steps; metrics are kept) or ``"failed"`` (it raised; no
    metrics). ``series`` holds float32 time series for the figures (``t``, ``x``, ``u`` and the
    jets' angle rates ``phi_rate``) where :attr:`RunSpec.wants_series`, else ``None``. Only
    ``KeyboardInterrupt``/``SystemExit`` propagate.
    """
    from model import Platform, VerenikiParams

    from .simulate import simulate

    record = {"format": RUN_FORMAT, "key": spec.key, "spec": spec.to_dict(), "status": "failed",
              "error": None, "traceback": None, "metrics": None, "config": None,
              "failed_steps": None, "source": git_commit(),
              "host": os.uname().nodename if hasattr(os, "uname") else ""}
    t0, c0 = time.perf_counter(), time.thread_time()   # thread CPU: right for Dask threads too
    try:
        task = get_task(spec.task)
        environment = build_environment(spec.environment, dict(spec.environment_config), task)
        sensor = build_sensor(spec.sensor, dict(spec.sensor_config), Platform(VerenikiParams()),
                              spec.seed)
        result = simulate(task, spec.controller, controller_settings=spec.controller_settings(),
                          mass_factor=spec.mass_factor, environment=environment, sensor=sensor,
                          plant_dt=spec.plant_dt, t_final=spec.t_final, seed=spec.seed)
    except Exception as exc:  # recorded, the campaign goes on
        record["error"] = f"{type(exc).__name__}: {str(exc).strip().splitlines()[0] if str(exc) else ''}"
        record["traceback"] = "".join(traceback.format_exception(exc)[-6:])
        record["run_wall_time_s"] = time.perf_counter() - t0
        record["run_cpu_time_s"] = time.thread_time() - c0
        return record, None
    bad = [(float(t), s) for t, s in zip(result.t, result.status, strict=True)
           if s not in OK_STATUSES]
    record.update(status="ok" if not bad else "solver_failures", metrics=_jsonable(result.metrics),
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
                  "phi_rate": result.xdot[:, 9:12].astype(np.float32)}
    return record, series


# --------------------------------------------------------------------------------------------
# Persistence
# --------------------------------------------------------------------------------------------

class RunStore:
    """Finished runs under ``<root>/runs/<stem>.json`` (+ ``.npz`` time series)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.dir = self.root / "runs"

    def json_path(self, spec: RunSpec) -> Path:
        return self.dir / f"{spec.stem}.json"

    def npz_path(self, spec: RunSpec) -> Path:
        return self.dir / f"{spec.stem}.npz"

    def load(self, spec: RunSpec) -> dict | None:
        """The finished record of ``spec``, or ``None`` (absent, unreadable, or another spec)."""
        p = self.json_path(spec)
        if not p.exists():
            return None
        try:
            rec = json.loads(p.read_text())
        except (OSError, ValueError):
            return None
        if rec.get("key") != spec.key or rec.get("format") != RUN_FORMAT:
            return None
        if spec.wants_series and rec.get("metrics") is not None and not self.npz_path(spec).exists():
            return None
        return rec

    def save(self, spec: RunSpec, record: dict, series: dict | None) -> None:
        """Write the time series (if any), then the record: a record on disk is a finished run."""
        self.dir.mkdir(parents=True, exist_ok=True)
        if series is not None:
            _atomic_write(self.npz_path(spec), lambda f: np.savez_compressed(f, **series),
                          binary=True)
        _atomic_write(self.json_path(spec), lambda f: json.dump(_jsonable(record), f, indent=1))

    def load_series(self, spec: RunSpec) -> dict | None:
        p = self.npz_path(spec)
        if not p.exists():
            return None
        with np.load(p) as z:
            return {k: z[k] for k in z.files}

    def records(self) -> list[dict]:
        """Every record on disk (any campaign that used this directory)."""
        out = []
        for p in sorted(self.dir.glob("*.json")):
            try:
                out.append(json.loads(p.read_text()))
            except (OSError, ValueError):
                continue
        return out


# --------------------------------------------------------------------------------------------
# Backends
# --------------------------------------------------------------------------------------------

def _worker_init() -> None:
    # The parent decides on Ctrl-C (it saves what finished and ends the workers).
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


class InlineBackend:
    """Runs one spec at a time in this process (``jobs=1``)."""

    name = "inline"
    capacity = 1

    def __init__(self):
        self._queue: list = []

    def submit(self, spec: RunSpec):
        handle = object()
        self._queue.append((handle, spec))
        return handle

    def wait(self, handles) -> list:
        handle, spec = self._queue.pop(0)
        rec, series = execute(spec)
        return [(handle, rec, series)]

    def harvest(self, handles) -> list:
        return []

    def close(self, abort: bool = False, handles=()) -> None:
        self._queue.clear()


class PoolBackend:
    """A process pool of ``jobs`` workers (fork start method where available, so controllers
    registered at run time by the parent are known to the workers)."""

    name = "processes"

    def __init__(self, jobs: int):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        self.capacity = check_int("jobs", jobs)
        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
        self._make = lambda: ProcessPoolExecutor(self.capacity, mp_context=ctx,
                                                 initializer=_worker_init)
        self.executor = self._make()
        self._owner: dict = {}

    def submit(self, spec: RunSpec):
        f = self.executor.submit(execute, spec)
        self._owner[f] = self.executor
        return f

    def wait(self, handles) -> list:
        from concurrent.futures import FIRST_COMPLETED
        from concurrent.futures import wait as fwait

        done, _ = fwait(list(handles), return_when=FIRST_COMPLETED)
        return [self._outcome(f) for f in done]

    def _outcome(self, f):
        from concurrent.futures.process import BrokenProcessPool

        owner = self._owner.pop(f, None)
        try:
            rec, series = f.result()
            return f, rec, series
        except BrokenProcessPool:
            # a worker died (e.g. a crash inside a native solver): that pool is unusable
            if owner is self.executor:
                self.executor.shutdown(wait=False, cancel_futures=True)
                self.executor = self._make()
            return f, None, "BrokenProcessPool"

    def harvest(self, handles) -> list:
        """Outcomes of the handles that are already done (used on Ctrl-C)."""
        out = []
        for f in handles:
            if f.done() and not f.cancelled() and f.exception() is None:
                rec, series = f.result()
                out.append((f, rec, series))
        return out

    def close(self, abort: bool = False, handles=()) -> None:
        if abort:
            procs = list(getattr(self.executor, "_processes", {}).values())
            self.executor.shutdown(wait=False, cancel_futures=True)
            for p in procs:          # our own workers, by their process objects
                if p.is_alive():
                    p.terminate()
        else:
            self.executor.shutdown(wait=True)


class DaskBackend:
    """A Dask distributed cluster at ``address`` (``tcp://HOST:PORT``, or a ``Client``).

    The workers need this package installed (and any controller the campaign names
    registered: built-ins always are). Records are written by this process as they arrive.
    """

    name = "dask"

    def __init__(self, address):
        try:
            from distributed import Client
        except ImportError:
            raise ValueError("--dask needs the 'distributed' package "
                             "(pip install 'dask[distributed]')") from None
        if isinstance(address, Client):
            self.client, self._own = address, False
        else:
            try:
                self.client = Client(address, set_as_default=False, timeout=15)
            except (OSError, TimeoutError) as exc:
                raise ValueError(f"dask={address!r}: cannot reach the scheduler "
                                 f"({type(exc).__name__}: {str(exc).splitlines()[0]})") from None
            self._own = True
        info = self.client.scheduler_info()
        self.capacity = max(1, sum(w.get("nthreads", 1) for w in info["workers"].values()))
        self.address = self.client.scheduler.address

    def submit(self, spec: RunSpec):
        return self.client.submit(execute, spec, pure=False)

    def wait(self, handles) -> list:
        # polling: distributed.wait() wants a default client, and runs last seconds anyway
        handles = list(handles)
        while True:
            done = [f for f in handles if f.done()]
            if done:
                break
            time.sleep(0.02)
        out = []
        for f in done:
            try:
                rec, series = f.result()
            except Exception as exc:  # worker lost, deserialisation... -> recorded below
                out.append((f, None, f"dask: {type(exc).__name__}: {exc}"))
                continue
            out.append((f, rec, series))
        return out

    def harvest(self, handles) -> list:
        out = []
        for f in handles:
            if f.status == "finished":
                rec, series = f.result()
                out.append((f, rec, series))
        return out

    def close(self, abort: bool = False, handles=()) -> None:
        if abort:
            for f in handles:
                f.cancel()
        if self._own:
            self.client.close()


def make_backend(jobs: int | None = None, dask=None):
    """Inline for one job, a process pool for more (default: every core), or Dask."""
    if dask is not None:
        return DaskBackend(dask)
    jobs = (os.cpu_count() or 1) if jobs is None else check_int("jobs", jobs)
    return InlineBackend() if jobs == 1 else PoolBackend(jobs)


# --------------------------------------------------------------------------------------------
# Progress
# --------------------------------------------------------------------------------------------

def _hms(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return f"{seconds // 60}:{seconds % 60:02d}"


class Progress:
    """``runs done/total (failed), elapsed, ETA`` on stderr: one rewritten line on a terminal,
    a new line every 10 % or 20 s otherwise."""

    def __init__(self, enabled: bool = True, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.perf_counter()
        self._last = -1e9
        self._last_frac = -1.0
        self._last_line: tuple = ()

    def update(self, done: int, total: int, failed: int, reused: int, final: bool = False):
        if not self.enabled:
            return
        now = time.perf_counter()
        el = now - self.t0
        ran = done - reused
        left = max(total - done, 0)
        eta = el / ran * left if ran > 0 else float("nan")
        frac = done / total if total else 1.0
        line = (f"[campaign] {done}/{total} runs ({failed} failed, {reused} from disk) "
                f"elapsed {_hms(el)} ETA {'?' if not math.isfinite(eta) else _hms(eta)}")
        if self.tty:
            self.stream.write("\r" + line.ljust(78) + ("\n" if final else ""))
            self.stream.flush()
        elif (done, total) != self._last_line and (final or now - self._last > 20
                                                   or frac - self._last_frac >= 0.1):
            self.stream.write(line + "\n")
            self.stream.flush()
            self._last, self._last_frac, self._last_line = now, frac, (done, total)


# --------------------------------------------------------------------------------------------
# Same-d_max tuning search
# --------------------------------------------------------------------------------------------

@dataclass
class DmaxSearch:
    """Find the ``aggressiveness`` scale that gives ``d_max = target`` (Task B protocol).

    ``d_max`` falls as the scale grows. The search brackets the root of
    ``f(s) = log(d_max(s) / target)`` in ``log s`` (geometric steps from ``s = 1``, sized by a
    power-law guess ``d_max ~ s^-1.5`` or the observed slope, overshooting by 15 % so that one
    step usually brackets) and then bisects the bracket; where the secant through the two
    evaluations closest to the target falls inside the bracket it replaces the midpoint
    (``d_max(s)`` is nearly a straight line in log-log coordinates), which cuts the number of
    600 s runs from ~7 to ~4. It stops when ``|d_max - target| <= tolerance``, after
    ``max_evals`` runs, or at the scale bounds; the closest evaluation is the result.

    Attributes
    ----------
    target : float
        Wanted d_max [m].
    tolerance : float
        Accepted |d_max - target| [m].
    max_evals : int
        Runs allowed.
    bounds : tuple of float
        Smallest and largest scale tried [-].
    """

    target: float
    tolerance: float = 0.25
    max_evals: int = 8
    bounds: tuple = (1.0 / 256.0, 256.0)
    evals: list = field(default_factory=list)
    done: bool = False
    matched: bool = False
    message: str = ""
    next_scale: float | None = 1.0

    def __post_init__(self) -> None:
        check_positive("target", self.target, " m")
        check_positive("tolerance", self.tolerance, " m")
        check_int("max_evals", self.max_evals)

    @property
    def best(self) -> tuple[float, float] | None:
        ok = [(s, d) for s, d in self.evals if d is not None]
        return min(ok, key=lambda e: abs(e[1] - self.target)) if ok else None

    def _finish(self, matched: bool, message: str) -> None:
        self.done, self.matched, self.message, self.next_scale = True, matched, message, None

    def update(self, scale: float, d_max: float | None, error: str | None = None) -> None:
        """Record the run at ``scale`` and choose the next scale (or finish)."""
        self.evals.append((scale, d_max))
        if d_max is None or not math.isfinite(d_max) or d_max <= 0:
            self._finish(False, f"run at aggressiveness {scale:g} failed: {error}")
            return
        if abs(d_max - self.target) <= self.tolerance:
            self._finish(True, f"d_max {d_max:.2f} m within {self.tolerance:g} m of "
                         f"{self.target:g} m after {len(self.evals)} run(s)")
            return
        if len(self.evals) >= self.max_evals:
            b = self.best
            self._finish(False, f"not within {self.tolerance:g} m after {self.max_evals} runs; "
                         f"closest d_max {b[1]:.2f} m at {b[0]:g}")
            return
        pts = [(math.log(s), math.log(d / self.target)) for s, d in self.evals if d]
        pos = [p for p in pts if p[1] > 0]        # scale too small (d_max too large)
        neg = [p for p in pts if p[1] < 0]        # scale too large
        lo, hi = (math.log(b) for b in self.bounds)
        if pos and neg:
            a = max(pos, key=lambda p: p[0])      # tightest bracket [a, b] in log s
            b = min(neg, key=lambda p: p[0])
            if b[0] - a[0] < 1e-4:
                bb = self.best
                self._finish(False, f"bracket collapsed at aggressiveness {bb[0]:g} "
                             f"(d_max not monotonic?); closest d_max {bb[1]:.2f} m")
                return
            # secant through the two evaluations closest to the target; bisection when it
            # leaves the bracket (log-log d_max(s) is close to a straight line)
            (x1, f1), (x2, f2) = sorted(pts, key=lambda p: abs(p[1]))[:2]
            x = x1 - f1 * (x2 - x1) / (f2 - f1) if f2 != f1 else math.nan
            w = b[0] - a[0]
            inside = math.isfinite(x) and a[0] + 0.02 * w < x < b[0] - 0.02 * w
            nxt = x if inside else 0.5 * (a[0] + b[0])
        else:
            # extrapolate along the observed (or assumed) log-log slope to a bracketing scale
            x0, f0 = (max(pos) if pos else min(neg))
            if pos:
                frontier = sorted(pts)[-3:]
            else:
                frontier = sorted(pts)[:3][::-1]          # from large to small scales
            slopes = [(fb - fa) / (xb - xa)
                      for (xa, fa), (xb, fb) in zip(frontier, frontier[1:], strict=False) if xb != xa]
            if len(slopes) >= 2 and all(sl > -0.3 for sl in slopes[-2:]) and \
                    slopes[-1] >= slopes[-2]:
                # two frontier steps on which d_max hardly moved, the latter not steeper: it
                # saturates, the target is out of reach of this scale
                bb = self.best
                self._finish(False, f"d_max saturates near {bb[1]:.2f} m as the aggressiveness "
                             f"goes to {'large' if pos else 'small'} values: {self.target:g} m is "
                             "out of reach of this controller's aggressiveness scale")
                return
            if slopes:
                raw = slopes[-1]
                slope = min(max(raw, -4.0), -0.3) if raw < 0 else -1.5
            else:
                slope = -1.5
            step = -f0 / slope
            step = math.copysign(min(max(abs(step) * 1.15, math.log(1.3)), math.log(8.0)), step)
            nxt = x0 + step
            if (nxt > hi and x0 >= hi - 1e-9) or (nxt < lo and x0 <= lo + 1e-9):
                bb = self.best
                self._finish(False, f"d_max {bb[1]:.2f} m cannot reach {self.target:g} m within "
                             f"aggressiveness bounds {self.bounds[0]:g}..{self.bounds[1]:g}")
                return
            nxt = min(max(nxt, lo), hi)
        # a float with few digits: readable file names and reproducible hashes
        self.next_scale = float(f"{math.exp(nxt):.6g}")
        if any(abs(self.next_scale - s) < 1e-12 for s, _ in self.evals):
            bb = self.best
            self._finish(False, f"search stalled at aggressiveness {self.next_scale:g}; "
                         f"closest d_max {bb[1]:.2f} m")

    def to_dict(self) -> dict:
        b = self.best
        return {"target_d_max_m": self.target, "tolerance_m": self.tolerance,
                "matched": self.matched, "aggressiveness": b[0] if b else None,
                "d_max_m": b[1] if b else None, "message": self.message,
                "evaluations": [{"aggressiveness": s, "d_max_m": d} for s, d in self.evals]}


# --------------------------------------------------------------------------------------------
# Campaign configuration, planning and scheduling
# --------------------------------------------------------------------------------------------

def mass_key(increase: float) -> str:
    """Mass increase as the key of ``robustness.<task>.<controller>``: 0.3 -> ``"0.3"``."""
    return f"{increase:g}"


@dataclass(frozen=True)
class CampaignConfig:
    """What a campaign runs.

    Attributes
    ----------
    studies : tuple of str
        Subset of ``("performance", "parasitic", "robustness")``.
    tasks : tuple of str
        ``"A"`` and/or ``"B"``.
    controllers : tuple of str
        Rows of every table (default the paper's three and the NMPC); names not registered are
        recorded as unavailable.
    extra_controllers : tuple of str
        Further rows (e.g. the OSQP variants ``lmpc+qp``, ``lmpc-constrained``).
    seeds : int
        Disturbance seeds per scenario (>= 1): ``seed0, seed0 + 1, ...``.
    seed0 : int
        First seed (>= 0).
    t_final : float or None
        Duration of every run [s]; ``None`` is the tasks' 600 s.
    mass_increases : tuple of float
        Plant mass increases of the robustness study [-, fraction], each >= 0.
    match_dmax : float or None
        Task B protocol: tune every controller's ``aggressiveness`` so that d_max equals this
        [m] (> 0) on the first seed; ``None`` keeps the shipped tunings.
    match_tolerance : float
        Accepted |d_max - match_dmax| [m].
    match_max_evals : int
        Runs the search may spend per controller.
    environment : str or None
        Environment kind (``None``: :func:`default_environment`).
    environment_config : tuple of pairs
        Environment settings.
    sensor : str or None
        Sensor kind (``None``: :func:`default_sensor`).
    sensor_config : tuple of pairs
        Sensor settings.
    settings : tuple of (controller, pairs)
        Per-controller overrides of config fields, on every run of that controller.
    plant_dt : float
        Plant RK4 step [s].
    """

    studies: tuple = STUDIES
    tasks: tuple = ("A", "B")
    controllers: tuple = PAPER_CONTROLLERS
    extra_controllers: tuple = ()
    seeds: int = 1
    seed0: int = 0
    t_final: float | None = None
    mass_increases: tuple = MASS_INCREASES
    match_dmax: float | None = None
    match_tolerance: float = 0.25
    match_max_evals: int = 8
    environment: str | None = None
    environment_config: tuple = ()
    sensor: str | None = None
    sensor_config: tuple = ()
    settings: tuple = ()
    plant_dt: float = 0.05

    def __post_init__(self) -> None:
        studies = tuple(check_choice("studies", s, STUDIES) for s in self.studies)
        if not studies:
            raise ValueError("studies=() is not allowed; choose at least one of "
                             f"{', '.join(STUDIES)}")
        object.__setattr__(self, "studies", studies)
        tasks = tuple(dict.fromkeys(check_choice("task", t, TASKS) for t in self.tasks))
        if not tasks:
            raise ValueError("tasks=() is not allowed; choose A and/or B")
        object.__setattr__(self, "tasks", tasks)
        object.__setattr__(self, "controllers", tuple(self.controllers))
        object.__setattr__(self, "extra_controllers", tuple(self.extra_controllers))
        if not self.row_names:
            raise ValueError("controllers=() is not allowed; name at least one controller")
        check_int("seeds", self.seeds)
        check_int("seed0", self.seed0, low=0)
        if self.t_final is not None:
            check_positive("t_final", self.t_final, " s")
        incs = tuple(float(check_nonnegative("mass increase", m)) for m in self.mass_increases)
        if "robustness" in studies and not incs:
            raise ValueError("mass_increases=() is not allowed for the robustness study")
        object.__setattr__(self, "mass_increases", tuple(dict.fromkeys(incs)))
        if self.match_dmax is not None:
            check_positive("match_dmax", self.match_dmax, " m")
            if "B" not in tasks:
                raise ValueError("match_dmax applies to Task B (the paper's protocol, Sec. V-B); "
                                 "Task A starts 28.3 m from its target")
        check_positive("match_tolerance", self.match_tolerance, " m")
        check_int("match_max_evals", self.match_max_evals)
        check_positive("plant_dt", self.plant_dt, " s")
        if self.environment is not None:
            check_choice("environment", self.environment, available_environments())
        if self.sensor is not None:
            check_choice("sensor", self.sensor, available_sensors())
        object.__setattr__(self, "environment_config", _pairs(self.environment_config))
        object.__setattr__(self, "sensor_config", _pairs(self.sensor_config))
        object.__setattr__(self, "settings", tuple(sorted(
            (str(c), _pairs(s)) for c, s in (self.settings.items() if isinstance(self.settings, dict)
                                             else self.settings))))

    @property
    def row_names(self) -> tuple:
        return tuple(dict.fromkeys(self.controllers + self.extra_controllers))

    @property
    def seed_list(self) -> list[int]:
        return [self.seed0 + i for i in range(self.seeds)]

    def resolved(self) -> CampaignConfig:
        """Copy with environment and sensor defaults filled in."""
        env, env_cfg = self.environment, self.environment_config
        if env is None:
            env, d = default_environment()
            env_cfg = env_cfg or _pairs(d)
        sensor = self.sensor if self.sensor is not None else default_sensor()
        return dataclasses.replace(self, environment=env, environment_config=env_cfg,
                                   sensor=sensor)

    def check_models(self) -> None:
        """Build the environment (per task) and the sensor once: their settings raise
        ``ValueError`` here rather than in every run."""
        from model import Platform, VerenikiParams

        cfg = self if self.environment is not None and self.sensor is not None else self.resolved()
        for t in cfg.tasks:
            build_environment(cfg.environment, dict(cfg.environment_config), get_task(t))
        build_sensor(cfg.sensor, dict(cfg.sensor_config), Platform(VerenikiParams()), cfg.seed0)

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["environment_config"] = _thaw_pairs(self.environment_config)
        d["sensor_config"] = _thaw_pairs(self.sensor_config)
        d["settings"] = {c: _thaw_pairs(s) for c, s in self.settings}
        d["seed_list"] = self.seed_list
        return _jsonable(d)


@dataclass
class _Scenario:
    """One cell of a study: (study, task, controller, variant) over the seeds."""

    study: str
    task: str
    controller: str
    variant: str
    specs: list


@dataclass
class CampaignResult:
    """What :func:`run_campaign` returns.

    Attributes
    ----------
    config : CampaignConfig
        The resolved configuration.
    metrics : dict
        The ``metrics.json`` content without its conclusions and ``campaign`` header details
        (:func:`sim.report.finalize_metrics` adds them).
    records : dict
        Run key -> record.
    specs : dict
        Run key -> :class:`RunSpec`.
    unavailable : dict
        Controller -> reason.
    searches : dict
        (task, controller) -> :class:`DmaxSearch`.
    out_dir : Path
    wall_time_s : float
    n_executed, n_reused : int
        Runs executed now, and found finished on disk (``resume``).
    backend : str
    """

    config: CampaignConfig
    metrics: dict
    records: dict
    specs: dict
    unavailable: dict
    searches: dict
    out_dir: Path
    wall_time_s: float
    n_executed: int
    n_reused: int
    backend: str
    store: RunStore


def _controller_rows(cfg: CampaignConfig) -> tuple[list[str], dict[str, str]]:
    from ocp.registry import available_controllers

    known = available_controllers()
    ok, unavailable = [], {}
    for name in cfg.row_names:
        if name in known:
            ok.append(name)
        else:
            unavailable[name] = (f"controller {name!r} is not registered in ocp.registry on this "
                                 f"installation (known: {', '.join(sorted(known))})")
    return ok, unavailable


def _scenarios(cfg: CampaignConfig, task: str, controller: str, base: RunSpec) -> list[_Scenario]:
    """The study cells of one (task, controller), given its (possibly tuned) base spec."""
    seeds = cfg.seed_list
    out = []
    per_seed = lambda **kw: [base.replace(seed=s, **kw) for s in seeds]
    if "performance" in cfg.studies:
        out.append(_Scenario("performance", task, controller, "", per_seed()))
    if "parasitic" in cfg.studies and controller not in NO_ALLOCATION:
        out.append(_Scenario("parasitic", task, controller, "on", per_seed()))
        out.append(_Scenario("parasitic", task, controller, "off", per_seed(parasitic=False)))
    if "robustness" in cfg.studies:
        for inc in cfg.mass_increases:
            out.append(_Scenario("robustness", task, controller, mass_key(inc),
                                 per_seed(mass_factor=1.0 + inc)))
    return out


def run_campaign(config: CampaignConfig, out_dir: str | Path, *, jobs: int | None = None,
                 dask=None, resume: bool = False, retry_failed: bool = False,
                 progress: bool = True, backend=None) -> CampaignResult:
    """Plan and run ``config``; every finished run is on disk under ``out_dir/runs``.

    Parameters
    ----------
    config : CampaignConfig
    out_dir : str or Path
    jobs : int, optional
        Worker processes (default every core; 1 runs inline).
    dask : str or distributed.Client, optional
        Scheduler address of a Dask cluster (overrides ``jobs``).
    resume : bool
        Reuse finished runs found on disk (failed ones too, unless ``retry_failed``).
    retry_failed : bool
        With ``resume``, run again the runs recorded as failed.
    progress : bool
        Progress line on stderr.
    backend : object, optional
        A ready backend (tests).

    Notes
    -----
    On ``KeyboardInterrupt`` the runs already finished are saved, the workers are ended and the
    exception propagates.
    """
    t_start = time.perf_counter()
    cfg = config.resolved()
    cfg.check_models()                    # bad environment/sensor settings fail before any run
    out = Path(out_dir)
    store = RunStore(out)
    rows, unavailable = _controller_rows(cfg)
    for why in unavailable.values():
        warnings.warn(f"{why}: recorded as unavailable", stacklevel=2)
    user_settings = dict(cfg.settings)

    def base_spec(task: str, controller: str, extra: dict | None = None) -> RunSpec:
        s = _thaw_pairs(user_settings.get(controller, ()))
        s.update(extra or {})
        return RunSpec(task=task, controller=controller, settings=s, seed=cfg.seed0,
                       t_final=cfg.t_final, environment=cfg.environment,
                       environment_config=cfg.environment_config, sensor=cfg.sensor,
                       sensor_config=cfg.sensor_config, plant_dt=cfg.plant_dt)

    scenarios: list[_Scenario] = []
    specs: dict[str, RunSpec] = {}
    records: dict[str, dict] = {}
    searches: dict[tuple, DmaxSearch] = {}
    waiting: dict[str, list] = {}          # key -> callbacks(record)
    ready: list = []                       # heap of (priority, seq, key)
    queued: set = set()
    seq = [0]
    counts = {"reused": 0, "executed": 0, "failed": 0}

    def request(spec: RunSpec, priority: float, callback=None) -> None:
        k = spec.key
        specs.setdefault(k, spec)
        if callback is not None:
            waiting.setdefault(k, []).append(callback)
        if k in records:
            _deliver(k)
            return
        if k in queued:
            return
        rec = store.load(spec) if resume else None
        if rec is not None and not (retry_failed and rec.get("status") == "failed"):
            records[k] = rec
            counts["reused"] += 1
            counts["failed"] += rec.get("status") == "failed"
            _deliver(k)
            return
        queued.add(k)
        seq[0] += 1
        heapq.heappush(ready, (priority, seq[0], k))

    deliveries: list = []

    def _deliver(k: str) -> None:
        for cb in waiting.pop(k, []):
            deliveries.append((cb, records[k]))

    def run_deliveries() -> None:
        while deliveries:
            cb, rec = deliveries.pop(0)
            cb(rec)

    def add_scenarios(task: str, controller: str, base: RunSpec) -> None:
        cost = _COST_HINT.get(controller, 2.0)
        for sc in _scenarios(cfg, task, controller, base):
            scenarios.append(sc)
            for spec in sc.specs:
                request(spec, 1.0 / cost)

    def start_search(task: str, controller: str) -> None:
        search = DmaxSearch(cfg.match_dmax, cfg.match_tolerance, cfg.match_max_evals)
        searches[(task, controller)] = search

        def step(rec: dict, scale: float) -> None:
            d = (rec.get("metrics") or {}).get("d_max_m")
            search.update(scale, d, rec.get("error"))
            if search.done:
                best = search.best
                if best is None:   # no run worked (e.g. no ``aggressiveness`` setting)
                    search.message += "; the shipped tuning is used instead"
                    add_scenarios(task, controller, base_spec(task, controller))
                else:
                    add_scenarios(task, controller,
                                  base_spec(task, controller, {"aggressiveness": best[0]}))
            else:
                ask(search.next_scale)

        def ask(scale: float) -> None:
            spec = base_spec(task, controller, {"aggressiveness": scale})
            request(spec, 0.0, lambda rec, s=scale: step(rec, s))

        ask(search.next_scale)

    for task in cfg.tasks:
        for controller in rows:
            if task == "B" and cfg.match_dmax is not None:
                start_search(task, controller)
            else:
                add_scenarios(task, controller, base_spec(task, controller))
    run_deliveries()

    be = backend if backend is not None else make_backend(jobs, dask)
    prog = Progress(progress)
    inflight: dict = {}
    retries: dict[str, int] = {}

    def expected_total() -> int:
        n = len(records) + len(queued)
        for (task, c), s in searches.items():
            if not s.done:  # about 3 more search runs, then the studies' distinct runs
                keys = {sp.key for sc in _scenarios(cfg, task, c, base_spec(task, c))
                        for sp in sc.specs}
                n += max(3 - len(s.evals), 1) + len(keys) - 1
        return n

    def accept(k: str, rec: dict, series) -> None:
        store.save(specs[k], rec, series)
        records[k] = rec
        queued.discard(k)
        counts["executed"] += 1
        counts["failed"] += rec.get("status") == "failed"
        _deliver(k)

    def show(final: bool = False) -> None:
        prog.update(len(records), expected_total(), counts["failed"], counts["reused"], final)

    try:
        show()
        while ready or inflight:
            while ready and len(inflight) < be.capacity:
                _, _, k = heapq.heappop(ready)
                inflight[be.submit(specs[k])] = k
            if not inflight:
                break
            for handle, rec, series in be.wait(inflight):
                k = inflight.pop(handle)
                if rec is None:                       # the worker died
                    retries[k] = retries.get(k, 0) + 1
                    if retries[k] <= 1:
                        seq[0] += 1
                        heapq.heappush(ready, (0.5, seq[0], k))
                        continue
                    rec = {"format": RUN_FORMAT, "key": k, "spec": specs[k].to_dict(),
                           "status": "failed", "metrics": None, "config": None,
                           "error": f"worker process died ({series})", "traceback": None}
                    series = None
                accept(k, rec, series)
            run_deliveries()
            show()
        show(final=True)
    except BaseException:
        # save what has finished; end the workers; the caller reports the interruption
        try:
            for handle, rec, series in be.harvest(list(inflight)):
                if rec is not None:
                    k = inflight.pop(handle)
                    accept(k, rec, series)
        finally:
            be.close(abort=True, handles=list(inflight))
        # whatever ``progress`` says: the user must learn how to continue
        sys.stderr.write(f"\n[campaign] interrupted: {len(records)} finished run(s) are in "
                         f"{store.dir}; run again with --resume to finish\n")
        raise
    be.close()
    here = git_commit()
    foreign = sum(1 for k in specs if k in records and records[k].get("source") != here)
    if resume and foreign:
        warnings.warn(f"{foreign} run(s) reused from {store.dir} were made by other sources "
                      f"than {here or 'this installation'}; use a fresh --out to rerun them",
                      stacklevel=2)
    wall = time.perf_counter() - t_start
    metrics = aggregate(cfg, scenarios, records, unavailable, searches, rows)
    return CampaignResult(cfg, metrics, records, specs, unavailable, searches, out, wall,
                          counts["executed"], counts["reused"],
                          getattr(be, "name", type(be).__name__), store)


# --------------------------------------------------------------------------------------------
# Aggregation over seeds
# --------------------------------------------------------------------------------------------

_SCALARS = ("E_J", "G", "PI", "d_max_m", "time_to_target_s", "final_heading_deg", "max_thrust_N",
            "max_commanded_thrust_N", "max_angle_rate_rad_s", "mean_power_W", "final_error_m",
            "solve_time_median_ms", "solve_time_max_ms", "wall_time_s",
            "sim_seconds_per_wall_second", "controller_failures")
_VECTORS = ("final_position_m", "thrust_command_on_bound_fraction", "angle_rate_on_bound_fraction")


def _mean_std(values: list) -> tuple:
    if not values:
        return None, None
    a = np.asarray(values, float)
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0


def aggregate_records(records: list[dict]) -> dict:
    """One table cell from the runs of a scenario (one per seed): mean and std of every metric
    over the runs that produced metrics, the share of runs ending in the target, counts."""
    with_m = [r for r in records if r.get("metrics") is not None]
    statuses = [r.get("status") for r in records]
    spec0 = records[0]["spec"] if records else {}
    entry: dict = {
        "available": True,
        "status": ("ok" if all(s == "ok" for s in statuses) else
                   "failed" if not with_m else "partial"),
        "n_runs": len(records), "n_ok": statuses.count("ok"),
        "n_solver_failures": statuses.count("solver_failures"), "n_failed": statuses.count("failed"),
        "seeds": [r["spec"]["seed"] for r in records],
        "settings": spec0.get("settings", {}),
        "aggressiveness": spec0.get("settings", {}).get("aggressiveness"),
        "parasitic": None, "run_keys": [r["key"] for r in records],
        "errors": list(dict.fromkeys(r["error"] for r in records if r.get("error")))[:5],
    }
    ms = [r["metrics"] for r in with_m]
    std = {}
    for k in _SCALARS:
        vals = [m[k] for m in ms if m.get(k) is not None]
        entry[k], std[k] = _mean_std(vals)
    for k in _VECTORS:
        vals = [m[k] for m in ms if m.get(k) is not None]
        entry[k] = np.mean(np.asarray(vals, float), axis=0).tolist() if vals else None
    ends = [bool(m.get("in_target_at_end")) for m in ms]
    entry["in_target_share"] = float(np.mean(ends)) if ends else None
    entry["in_target_at_end"] = bool(all(ends)) if ends else None
    entered = [m["time_to_target_s"] for m in ms if m.get("time_to_target_s") is not None]
    entry["time_to_target_s"] = _mean_std(entered)[0]
    std["time_to_target_s"] = _mean_std(entered)[1]
    for src, dst in (("thrust_command_on_bound_fraction", "thrust_on_bound_pct"),
                     ("angle_rate_on_bound_fraction", "angle_rate_on_bound_pct")):
        vals = [100.0 * float(np.mean(m[src])) for m in ms if m.get(src) is not None]
        entry[dst], std[dst] = _mean_std(vals)
    entry["std"] = std
    cfgs = [r.get("config") or {} for r in with_m]
    if cfgs:
        cc = cfgs[0].get("controller_config") or {}
        entry["parasitic"] = cc.get("parasitic")
    return entry


def unavailable_entry(reason: str) -> dict:
    return {"available": False, "reason": reason}


def aggregate(cfg: CampaignConfig, scenarios: list[_Scenario], records: dict,
              unavailable: dict, searches: dict, rows: list) -> dict:
    """The studies of ``metrics.json`` from the finished runs."""
    cells: dict = {}
    for sc in scenarios:
        recs = [records[s.key] for s in sc.specs if s.key in records]
        cells[(sc.study, sc.task, sc.controller, sc.variant)] = aggregate_records(recs)
    names = list(cfg.row_names)
    out: dict = {"performance": {}, "parasitic": {}, "robustness": {}, "tuning": {}}
    for task in cfg.tasks:
        if "performance" in cfg.studies:
            out["performance"][task] = {
                c: unavailable_entry(unavailable[c]) if c in unavailable
                else cells[("performance", task, c, "")] for c in names}
        if "parasitic" in cfg.studies:
            sec = {}
            for c in names:
                if c in unavailable:
                    u = unavailable_entry(unavailable[c])
                    sec[c] = {"applicable": None, "on": u, "off": u, "relative_change_E": None}
                elif c in NO_ALLOCATION:
                    u = unavailable_entry(f"{c} has no jet allocation: the parasitic-thrust "
                                          "reduction of eq. (11) does not apply")
                    sec[c] = {"applicable": False, "on": u, "off": u, "relative_change_E": None}
                else:
                    on, off = cells[("parasitic", task, c, "on")], cells[("parasitic", task, c, "off")]
                    rel = (None if on.get("E_J") is None or not off.get("E_J")
                           else (on["E_J"] - off["E_J"]) / off["E_J"])
                    sec[c] = {"applicable": True, "on": on, "off": off, "relative_change_E": rel}
            out["parasitic"][task] = sec
        if "robustness" in cfg.studies:
            sec = {}
            for c in names:
                if c in unavailable:
                    sec[c] = unavailable_entry(unavailable[c])
                else:
                    sec[c] = {mass_key(i): cells[("robustness", task, c, mass_key(i))]
                              for i in cfg.mass_increases}
            out["robustness"][task] = sec
    for (task, c), s in searches.items():
        out["tuning"].setdefault(task, {})[c] = s.to_dict()
    return out


def deterministic_view(obj):
    """``obj`` (e.g. ``metrics.json`` content) without compute-time metrics, the campaign
    header and run bookkeeping: what must not depend on ``jobs``, the backend or resuming."""
    if isinstance(obj, dict):
        return {k: deterministic_view(v) for k, v in obj.items()
                if k not in TIMING_KEYS and k not in ("campaign", "std_timing")}
    if isinstance(obj, list):
        return [deterministic_view(v) for v in obj]
    return obj
