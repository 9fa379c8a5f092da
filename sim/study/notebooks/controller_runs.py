"""Several controllers on one seeded sea, for the notebooks: the runs (:func:`run_controllers`,
:func:`run_one`), one row of numbers per run and their table (:func:`metrics_rows`,
:func:`metrics_table`), and the statistics of controller step times (:func:`step_time_stats`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from model import Platform, VerenikiParams
from model.validation import check_int, check_positive
from ocp.registry import available_controllers, label

from ...environment import make_environment
from ...sensors import make_sensor
from ...simulate import simulate
from ...tasks import get_task
from ..jet_demand import jet_summary
from ..tables import fmt, markdown_table


def available(controller: str) -> tuple[bool, str]:
    """Whether ``controller`` is registered, and if not, why (a sentence)."""
    known = available_controllers()
    if controller in known:
        return True, ""
    return False, (f"controller {controller!r} is not registered in ocp.registry on this "
                   f"installation (known: {', '.join(sorted(known))})")


@dataclass
class Comparison:
    """Runs of several controllers on one task, sea and seed (see :func:`run_controllers`).

    Attributes
    ----------
    task : str
    seed : int
    t_final : float
        Duration of every run [s].
    environment : dict
        ``describe()`` of the environment.
    results : dict
        Controller name -> :class:`sim.SimulationResult`, in the order asked for.
    unavailable : dict
        Controller name -> why it did not run.
    wall_time_s : dict
        Controller name -> wall time of its run [s].
    """

    task: str
    seed: int
    t_final: float
    environment: dict
    results: dict = field(default_factory=dict)
    unavailable: dict = field(default_factory=dict)
    wall_time_s: dict = field(default_factory=dict)


def run_controllers(task: str, controllers=("lmpc", "nmpc"), *, seed: int = 0,
                    t_final: float | None = None, environment: str = "sea",
                    environment_settings: dict | None = None, sensor: str = "gps",
                    sensor_settings: dict | None = None, controller_settings: dict | None = None,
                    mass_factor: float = 1.0) -> Comparison:
    """Simulate ``task`` with every controller on the same seeded environment and sensor seed.

    Each controller gets its own, freshly built environment and sensor of the same kind and
    ``seed``: the sea is bit-identical for all (:mod:`sim.environment` draws it from the seed
    alone), the sensor noise comes from the same stream (sampled at each controller's period).

    Parameters
    ----------
    task : str
        ``"A"`` or ``"B"``.
    controllers : sequence of str
        Registry names; one that is not registered is recorded in ``unavailable``.
    seed : int
        Seed of the environment's and the sensor's random processes.
    t_final : float, optional
        Duration [s] (default the task's T).
    environment, sensor : str
        Kinds for :func:`sim.environment.make_environment` / :func:`sim.sensors.make_sensor`.
    environment_settings, sensor_settings : dict, optional
        Their settings.
    controller_settings : dict, optional
        Controller name -> settings overrides.
    mass_factor : float
        The plant's mass factor (the controllers keep the nominal model).
    """
    t = get_task(task)
    seed = check_int("seed", seed, low=0)
    T = float(t.t_final if t_final is None else check_positive("t_final", t_final, " s"))
    probe = make_environment(environment, t, **(environment_settings or {}))
    comp = Comparison(task=t.name, seed=seed, t_final=T, environment=probe.describe())
    for name in controllers:
        ok, why = available(name)
        if not ok:
            comp.unavailable[name] = why
            continue
        w0 = time.perf_counter()
        comp.results[name] = run_one(
            t.name, name, seed=seed, t_final=T, environment=environment,
            environment_settings=environment_settings, sensor=sensor,
            sensor_settings=sensor_settings,
            controller_settings=(controller_settings or {}).get(name), mass_factor=mass_factor)
        comp.wall_time_s[name] = time.perf_counter() - w0
    if comp.results:      # as the runs saw it (seeded)
        comp.environment = next(iter(comp.results.values())).config.get("environment",
                                                                       comp.environment)
    return comp


def run_one(task, controller, *, seed: int = 0, t_final: float | None = None,
            environment: str = "sea", environment_settings: dict | None = None,
            sensor: str = "gps", sensor_settings: dict | None = None,
            controller_settings: dict | None = None, mass_factor: float = 1.0):
    """One run of a controller (name or object) on a freshly built environment and sensor of
    the given kinds, both seeded with ``seed``; returns the :class:`sim.SimulationResult`.

    Parameters are those of :func:`run_controllers` (``controller_settings`` are this
    controller's settings).
    """
    t = get_task(task)
    env = make_environment(environment, t, **(environment_settings or {}))
    sen = make_sensor(sensor, Platform(VerenikiParams()), **(sensor_settings or {}))
    return simulate(t, controller, controller_settings=controller_settings, environment=env,
                    sensor=sen, t_final=t_final, seed=seed, mass_factor=mass_factor)


def metrics_rows(comp: Comparison) -> list[dict]:
    """One dict per run of ``comp``: the paper's E, G, PI and what the jets were asked for.

    Keys: ``controller``, ``E_MJ``, ``G``, ``PI``, ``d_max_m``, ``time_to_target_s``,
    ``in_target_at_end``, ``final_error_m``, plus every key of :func:`jet_summary`, and
    ``solve_time_median_ms``, ``solve_time_max_ms``, ``dt_s``.
    """
    rows = []
    for name, r in comp.results.items():
        m = r.metrics
        row = {"controller": name, "E_MJ": m["E_J"] / 1e6, "G": m["G"], "PI": m["PI"],
               "d_max_m": m["d_max_m"], "time_to_target_s": m["time_to_target_s"],
               "in_target_at_end": m["in_target_at_end"], "final_error_m": m["final_error_m"],
               "solve_time_median_ms": m.get("solve_time_median_ms"),
               "solve_time_max_ms": m.get("solve_time_max_ms"),
               "controller_failures": m.get("controller_failures"),
               "dt_s": float(r.config["control_dt_s"])}
        row.update(jet_summary(r))
        rows.append(row)
    return rows


def metrics_table(comp: Comparison) -> str:
    """Markdown table of :func:`metrics_rows` (G in m s with the heading in rad, as the paper)."""
    header = ["controller", "E [MJ]", "G [m s]", "PI [W m]", "d_max [m]", "in target from [s]",
              "final error [m]", "peak J_des [kN]", "J_des > 20 kN [% steps]",
              "rate asked > 0.84 rad/s [% steps]", "parasitic [kN s]", "step time median [ms]"]
    body = []
    for r in metrics_rows(comp):
        body.append([label(r["controller"]), fmt(r["E_MJ"], ".2f"), fmt(r["G"], ".4g"),
                     fmt(r["PI"], ".3g"), fmt(r["d_max_m"], ".2f"),
                     fmt(r["time_to_target_s"], ".0f"), fmt(r["final_error_m"], ".2f"),
                     fmt(r["peak_thrust_command_N"] / 1e3, ".1f"),
                     fmt(r["thrust_over_bound_pct"], ".1f"), fmt(r["rate_over_bound_pct"], ".1f"),
                     fmt(r["parasitic_impulse_Ns"] / 1e3, ".1f"),
                     fmt(r["solve_time_median_ms"], ".3g")])
    return markdown_table(header, body)


def step_time_stats(step_times_s, period_s: float) -> dict:
    """Median, p90, max of controller step times and their share of the control period.

    Parameters
    ----------
    step_times_s : array
        Compute time per step [s] (non-finite entries ignored).
    period_s : float
        Control period [s].

    Returns
    -------
    dict
        ``n``, ``median_ms``, ``p90_ms``, ``max_ms``, ``first_ms`` (the first, cold-started
        step), ``median_pct_of_period``, ``max_pct_of_period``, ``over_period`` (steps longer
        than the period), ``period_s``.
    """
    st = np.asarray(step_times_s, float).reshape(-1)
    first = float(st[0] * 1e3) if st.size and np.isfinite(st[0]) else math.nan
    st = st[np.isfinite(st)]
    period_s = check_positive("period_s", period_s, " s")
    if st.size == 0:
        return {"n": 0, "median_ms": math.nan, "p90_ms": math.nan, "max_ms": math.nan,
                "first_ms": first, "median_pct_of_period": math.nan,
                "max_pct_of_period": math.nan, "over_period": 0, "period_s": period_s}
    med, p90, mx = (float(np.median(st)), float(np.percentile(st, 90)), float(st.max()))
    return {"n": int(st.size), "median_ms": 1e3 * med, "p90_ms": 1e3 * p90, "max_ms": 1e3 * mx,
            "first_ms": first, "median_pct_of_period": 100.0 * med / period_s,
            "max_pct_of_period": 100.0 * mx / period_s,
            "over_period": int(np.sum(st > period_s)), "period_s": period_s}


__all__ = ["Comparison", "available", "metrics_rows", "metrics_table", "run_controllers",
           "run_one", "step_time_stats"]
