"""The computations behind the notebooks (``notebooks/``): what they run, what the jets were asked
for against what they could give, tables, and conclusion sentences generated from the numbers.

The notebooks only import this module (and :mod:`sim.notebook_plots`) and plot; everything they
compute is here, tested in ``tests/study/test_analysis.py``.

* :func:`quick_mode` reads ``VERENIKI_QUICK`` (the one place it is read) and
  :func:`notebook_plan` turns it into durations and sweeps (:class:`NotebookPlan`).
* :func:`run_controllers` runs several controllers on the same seeded sea (and sensor seed).
* :func:`jet_demand` and :func:`jet_summary`: commanded versus achieved thrust and angle rate,
  time beyond the jets' bounds, and the parasitic thrust of Sec. III — the component of a jet's
  thrust normal to its commanded direction, ``J_i |sin(phi_i - phi_des,i)|``.
* :func:`metrics_table`, :func:`comparison_conclusions`, :func:`step_time_stats`,
  :func:`step_time_conclusions`: the comparison's tables and sentences.
* :func:`mass_seed_sweep`, :func:`sweep_stats`, :func:`sweep_conclusions`: plant-mass and seed
  sweeps through the evaluation campaign (:mod:`sim.campaign`) where it exists.

Every sentence returned here is an f-string of computed numbers; none states a result that the
numbers do not show.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from model import Platform, VerenikiParams, wrap_to_pi
from model.validation import check_int, check_positive

from .tasks import get_task

#: Environment variable of the notebooks' quick mode (``1``: short runs and sweeps).
QUICK_ENV = "VERENIKI_QUICK"

#: Readable controller names for tables, legends and sentences.
LABELS = {"mbpid": "MB-PID", "bs": "backstepping", "lmpc": "Laguerre MPC", "nmpc": "NMPC",
          "lmpc+qp": "Laguerre MPC + QP allocation", "lmpc-constrained": "constrained Laguerre MPC"}

#: Relative tolerance when deciding that a value is beyond a bound (solver round-off is not).
BOUND_RTOL = 1e-6


def label(name: str) -> str:
    """Readable name of a controller (the registry name when it has no label)."""
    return LABELS.get(name, name)


# --------------------------------------------------------------------------------------------
# Quick mode and what the notebooks run
# --------------------------------------------------------------------------------------------

def quick_mode(environ=None) -> bool:
    """``True`` when ``VERENIKI_QUICK`` asks for the quick mode.

    Parameters
    ----------
    environ : mapping, optional
        Where to read the variable (default ``os.environ``).

    Raises
    ------
    ValueError
        For a value other than empty/``0``/``false``/``no``/``off`` or ``1``/``true``/``yes``/``on``.
    """
    env = os.environ if environ is None else environ
    v = str(env.get(QUICK_ENV, "")).strip().lower()
    if v in ("", "0", "false", "no", "off"):
        return False
    if v in ("1", "true", "yes", "on"):
        return True
    raise ValueError(f"{QUICK_ENV}={v!r} is not allowed; use 1 (quick mode) or 0 (full runs)")


@dataclass(frozen=True)
class NotebookPlan:
    """What the notebooks run, in full or quick mode (see :func:`notebook_plan`).

    Attributes
    ----------
    quick : bool
        Quick mode (``VERENIKI_QUICK=1``): short runs, small sweeps, for the tests.
    compare_t_final : float or None
        Duration of the LMPC-vs-NMPC runs [s]; ``None`` is the task's T (600 s).
    compare_seed : int
        Seed of the sea and the sensor noise of the comparison.
    timing_t_final : float or None
        Duration of the NMPC step-time runs (generated C versus in-memory) [s].
    sweep_tasks : tuple of str
        Tasks of the robustness sweeps.
    sweep_controllers : tuple of str
        Controllers of the robustness sweeps (the comparison's two and the paper's others).
    sweep_t_final : float or None
        Duration of every sweep run [s].
    mass_increases : tuple of float
        Plant mass increases of the mass sweep [-, fraction].
    mass_seeds : int
        Seeds per mass factor.
    seed_sweep_seeds : int
        Seeds of the seed sweep at the nominal mass (the first ``mass_seeds`` are shared).
    bench_steps : int or None
        Closed-loop steps of a solver benchmark run from a notebook (``None``: its default).
    """

    quick: bool
    compare_t_final: float | None
    compare_seed: int
    timing_t_final: float | None
    sweep_tasks: tuple
    sweep_controllers: tuple
    sweep_t_final: float | None
    mass_increases: tuple
    mass_seeds: int
    seed_sweep_seeds: int
    bench_steps: int | None

    def duration(self, t_final: float | None, task: str = "A") -> float:
        """A duration of this plan [s] (the task's T where it is ``None``)."""
        return float(t_final) if t_final is not None else float(get_task(task).t_final)

    def describe(self) -> str:
        """One sentence saying what this plan runs (printed at the top of every notebook)."""
        mode = ("QUICK mode (VERENIKI_QUICK=1): shortened runs and sweeps for the tests; the "
                "numbers illustrate the pipeline, they do not evaluate the controllers"
                if self.quick else "full mode: every run lasts the task's T")
        masses = ", ".join(f"+{100 * m:.0f} %" for m in self.mass_increases)
        return (f"{mode}. Comparison runs: {self.duration(self.compare_t_final):g} s, seed "
                f"{self.compare_seed}; sweeps: tasks {', '.join(self.sweep_tasks)}, "
                f"{self.duration(self.sweep_t_final):g} s per run, mass {masses} with "
                f"{self.mass_seeds} seed(s) each, {self.seed_sweep_seeds} seeds at nominal mass.")


def notebook_plan(quick: bool | None = None) -> NotebookPlan:
    """The plan of the notebooks: full (the tasks' 600 s, the paper's six mass factors) or quick.

    Parameters
    ----------
    quick : bool, optional
        Default :func:`quick_mode`.
    """
    quick = quick_mode() if quick is None else bool(quick)
    sweep_controllers = ("lmpc", "nmpc", "mbpid", "bs")
    if quick:
        return NotebookPlan(quick=True, compare_t_final=60.0, compare_seed=0,
                            timing_t_final=20.0, sweep_tasks=("A",),
                            sweep_controllers=sweep_controllers, sweep_t_final=20.0,
                            mass_increases=(0.0, 0.9), mass_seeds=2, seed_sweep_seeds=2,
                            bench_steps=5)
    return NotebookPlan(quick=False, compare_t_final=None, compare_seed=0, timing_t_final=None,
                        sweep_tasks=("A", "B"), sweep_controllers=sweep_controllers,
                        sweep_t_final=None, mass_increases=(0.0, 0.1, 0.3, 0.5, 0.7, 0.9),
                        mass_seeds=3, seed_sweep_seeds=6, bench_steps=None)


# --------------------------------------------------------------------------------------------
# Several controllers on one seeded sea
# --------------------------------------------------------------------------------------------

def available(controller: str) -> tuple[bool, str]:
    """Whether ``controller`` is registered, and if not, why (a sentence)."""
    from ocp.registry import available_controllers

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
    from .environment import make_environment
    from .sensors import make_sensor
    from .simulate import simulate

    t = get_task(task)
    seed = check_int("seed", seed, low=0)
    T = float(t.t_final if t_final is None else check_positive("t_final", t_final, " s"))
    platform = Platform(VerenikiParams())
    probe = make_environment(environment, t, **(environment_settings or {}))
    comp = Comparison(task=t.name, seed=seed, t_final=T, environment=probe.describe())
    for name in controllers:
        ok, why = available(name)
        if not ok:
            comp.unavailable[name] = why
            continue
        env = make_environment(environment, t, **(environment_settings or {}))
        sen = make_sensor(sensor, platform, seed, **(sensor_settings or {}))
        w0 = time.perf_counter()
        comp.results[name] = simulate(t, name, controller_settings=(controller_settings or {})
                                      .get(name), environment=env, sensor=sen, t_final=T,
                                      seed=seed, mass_factor=mass_factor)
        comp.wall_time_s[name] = time.perf_counter() - w0
    if comp.results:      # as the runs saw it (seeded)
        comp.environment = next(iter(comp.results.values())).config.get("environment",
                                                                       comp.environment)
    return comp


# --------------------------------------------------------------------------------------------
# What the jets were asked for, what they gave, parasitic thrust
# --------------------------------------------------------------------------------------------

@dataclass
class JetDemand:
    """Commanded versus achieved jet thrusts and angles of one run (all arrays (N, 3), per jet
    A, B, C, except ``t``).

    Attributes
    ----------
    t : (N,) array [s]
    thrust_command : commanded thrust ``J_des`` [N], as the controller sent it
    thrust_actual : the jet's thrust ``J`` [N] (first-order lag of the clipped command)
    angle_actual : the jet's angle, unwrapped over time [rad]
    angle_command : the commanded angle, placed within pi of ``angle_actual`` [rad] (the jet
        turns the shortest way, so this is the direction it is asked to turn to)
    rate_demand : ``wrap(phi_des - phi) / tau_phi`` [rad/s] — the angle rate the command asks
        for through the lag of eq. (1), before the jet's rate limit
    rate_actual : the jet's angle rate [rad/s] (saturated at ``phi_rate_max``)
    parasitic : ``J |sin(phi - phi_des)|`` [N] — the thrust normal to the commanded direction
        (Sec. III, Fig. 4a)
    along : ``J cos(phi - phi_des)`` [N] — the thrust along the commanded direction
    J_min, J_max, phi_rate_max, tau_phi : float — the plant's bounds [N], [N], [rad/s], [s]
    """

    t: np.ndarray
    thrust_command: np.ndarray
    thrust_actual: np.ndarray
    angle_command: np.ndarray
    angle_actual: np.ndarray
    rate_demand: np.ndarray
    rate_actual: np.ndarray
    parasitic: np.ndarray
    along: np.ndarray
    J_min: float
    J_max: float
    phi_rate_max: float
    tau_phi: float


def _params_of(result) -> dict:
    p = dict(result.config.get("params") or {})
    d = VerenikiParams()
    for k in ("J_min", "J_max", "phi_rate_max", "tau_phi"):
        p.setdefault(k, getattr(d, k))
    return p


def jet_demand(result) -> JetDemand:
    """Commanded versus achieved thrust, angle and angle rate, and the parasitic thrust of every
    jet of a :class:`sim.SimulationResult` (see :class:`JetDemand`)."""
    p = _params_of(result)
    x = np.asarray(result.x, float)
    u = np.asarray(result.u, float)
    xdot = np.asarray(result.xdot, float)
    phi = x[:, 9:12]
    err = wrap_to_pi(u[:, 3:6] - phi)             # the shortest way to the commanded angle
    phi_unwrapped = np.unwrap(phi, axis=0)
    J = x[:, 6:9]
    return JetDemand(
        t=np.asarray(result.t, float), thrust_command=u[:, 0:3].copy(), thrust_actual=J.copy(),
        angle_command=phi_unwrapped + err, angle_actual=phi_unwrapped,
        rate_demand=err / p["tau_phi"], rate_actual=xdot[:, 9:12].copy(),
        parasitic=J * np.abs(np.sin(err)), along=J * np.cos(err),
        J_min=float(p["J_min"]), J_max=float(p["J_max"]),
        phi_rate_max=float(p["phi_rate_max"]), tau_phi=float(p["tau_phi"]))


def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    y = np.asarray(y, float)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t))) if t.size > 1 else 0.0


def jet_summary(result) -> dict:
    """Numbers of :func:`jet_demand` for tables and sentences.

    Shares are of the control steps (a command is held over its period, so a share of steps is
    a share of time for one controller).

    Returns
    -------
    dict
        ``thrust_over_bound_pct`` (steps with any jet commanded above ``J_max``, %),
        ``thrust_over_bound_pct_per_jet`` (3), ``peak_thrust_command_N``, ``peak_thrust_N``,
        ``thrust_excess_impulse_Ns`` (``int sum max(J_des - J_max, 0) dt``: thrust asked for
        and not given), ``rate_over_bound_pct`` (steps with any jet asked for more than
        ``phi_rate_max``, %), ``rate_over_bound_pct_per_jet``, ``peak_rate_demand_rad_s``,
        ``rate_at_bound_pct`` (steps with any jet turning at its bound, %),
        ``peak_rate_rad_s``, ``parasitic_impulse_Ns`` (``int sum parasitic dt``),
        ``thrust_impulse_Ns`` (``int sum J dt``), ``parasitic_share_pct`` (their ratio, %),
        ``parasitic_peak_N``, ``parasitic_mean_N`` (time mean of the sum over the jets),
        ``parasitic_impulse_Ns_per_jet`` (3).
    """
    d = jet_demand(result)
    t = d.t
    over_J = d.thrust_command > d.J_max * (1.0 + BOUND_RTOL)
    over_r = np.abs(d.rate_demand) > d.phi_rate_max * (1.0 + BOUND_RTOL)
    at_r = np.abs(d.rate_actual) >= d.phi_rate_max * (1.0 - BOUND_RTOL)
    par_sum = d.parasitic.sum(axis=1)
    T = float(t[-1] - t[0]) if t.size > 1 else 0.0
    par_imp = _trapz(par_sum, t)
    thr_imp = _trapz(d.thrust_actual.sum(axis=1), t)
    return {
        "thrust_over_bound_pct": 100.0 * float(np.mean(over_J.any(axis=1))),
        "thrust_over_bound_pct_per_jet": (100.0 * over_J.mean(axis=0)).tolist(),
        "peak_thrust_command_N": float(d.thrust_command.max()),
        "peak_thrust_N": float(d.thrust_actual.max()),
        "thrust_excess_impulse_Ns": _trapz(np.clip(d.thrust_command - d.J_max, 0.0, None)
                                           .sum(axis=1), t),
        "rate_over_bound_pct": 100.0 * float(np.mean(over_r.any(axis=1))),
        "rate_over_bound_pct_per_jet": (100.0 * over_r.mean(axis=0)).tolist(),
        "peak_rate_demand_rad_s": float(np.abs(d.rate_demand).max()),
        "rate_at_bound_pct": 100.0 * float(np.mean(at_r.any(axis=1))),
        "peak_rate_rad_s": float(np.abs(d.rate_actual).max()),
        "parasitic_impulse_Ns": par_imp,
        "thrust_impulse_Ns": thr_imp,
        "parasitic_share_pct": 100.0 * par_imp / thr_imp if thr_imp > 0 else math.nan,
        "parasitic_peak_N": float(par_sum.max()),
        "parasitic_mean_N": par_imp / T if T > 0 else math.nan,
        "parasitic_impulse_Ns_per_jet": [_trapz(d.parasitic[:, i], t) for i in range(3)],
        "J_max": d.J_max, "phi_rate_max": d.phi_rate_max,
    }


# --------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------

def _fmt(v, spec: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v, spec)


def markdown_table(header: list, rows: list) -> str:
    """A Markdown table (strings already formatted)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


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
        body.append([label(r["controller"]), _fmt(r["E_MJ"], ".2f"), _fmt(r["G"], ".4g"),
                     _fmt(r["PI"], ".3g"), _fmt(r["d_max_m"], ".2f"),
                     _fmt(r["time_to_target_s"], ".0f"), _fmt(r["final_error_m"], ".2f"),
                     _fmt(r["peak_thrust_command_N"] / 1e3, ".1f"),
                     _fmt(r["thrust_over_bound_pct"], ".1f"), _fmt(r["rate_over_bound_pct"], ".1f"),
                     _fmt(r["parasitic_impulse_Ns"] / 1e3, ".1f"),
                     _fmt(r["solve_time_median_ms"], ".3g")])
    return markdown_table(header, body)


# --------------------------------------------------------------------------------------------
# Sentences generated from the numbers
# --------------------------------------------------------------------------------------------

def _rel(a: float, b: float) -> float:
    """Relative difference of ``a`` to ``b`` [%]."""
    return 100.0 * (a - b) / b if b else math.nan


_PHRASES = {
    "E": "{lo} uses {pct:.1f} % less energy than {hi}: E = {vlo:.3g} MJ against {vhi:.3g} MJ.",
    "G": ("{lo} is the more accurate: G = {vlo:.4g} m s against {vhi:.4g} m s for {hi} "
          "({pct:.1f} % lower; G integrates the distance to the target pose, heading in rad)."),
    "PI": ("{lo} has the better (lower) PI = (E/T)(G/T): {vlo:.3g} W m against {vhi:.3g} W m for "
           "{hi} ({pct:.1f} % lower)."),
}


def _compare_phrase(kind: str, a_name: str, a: float, b_name: str, b: float) -> str:
    """Which of two values of metric ``kind`` (``E``, ``G``, ``PI``) is lower, and by how much."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return f"{kind} could not be compared ({a_name}: {a}, {b_name}: {b})."
    if a == b:
        return f"{a_name} and {b_name} have the same {kind} ({a:.4g})."
    lo, hi = (a_name, b_name) if a < b else (b_name, a_name)
    vlo, vhi = min(a, b), max(a, b)
    pct = 100.0 * (vhi - vlo) / vhi if vhi else math.nan
    return _PHRASES[kind].format(lo=lo, hi=hi, vlo=vlo, vhi=vhi, pct=pct)


def bullets(sentences) -> str:
    """Markdown bullet list of ``sentences``."""
    return "\n".join(f"- {s}" for s in sentences)


def describe_environment(comp: Comparison) -> str:
    """One sentence on the sea of ``comp`` from its ``describe()``."""
    env = comp.environment or {}
    kind = env.get("kind", "?")
    if kind != "sea":
        return f"Environment: {kind} ({env})."
    c = env.get("config", {})
    dirs = env.get("directions_rad", {})
    towards = dirs.get("current")
    where = f", all pushing towards {math.degrees(towards):.0f}°" if towards is not None else ""
    return (f"Task {comp.task}, seed {comp.seed}: realistic sea — current {c.get('current_speed')}"
            f" m/s mean (Gauss-Markov, std {c.get('current_std')} m/s), {c.get('spectrum')} waves"
            f" H_s = {c.get('hs')} m, T_p = {c.get('tp')} s, wind {c.get('wind_speed')} m/s mean "
            f"with {c.get('wind_spectrum')} gusts{where}; the same realisation for every "
            "controller.")


def comparison_conclusions(comp: Comparison, a: str = "lmpc", b: str = "nmpc",
                           full_t_final: float | None = None) -> list[str]:
    """Sentences comparing controllers ``a`` and ``b`` of ``comp``, every number computed.

    Covers energy E, accuracy G, PI, the target, what each asked of the jets beyond their
    bounds, and the parasitic thrust. A controller that did not run is said so.
    """
    T_full = get_task(comp.task).t_final if full_t_final is None else full_t_final
    out = []
    if comp.t_final < T_full:
        out.append(f"These Task {comp.task} runs last {comp.t_final:g} s instead of "
                   f"{T_full:g} s (quick mode): the numbers exercise the pipeline and are not an "
                   "evaluation.")
    for name in (a, b):
        if name not in comp.results:
            out.append(f"{label(name)} did not run: {comp.unavailable.get(name, 'not requested')}.")
    if a not in comp.results or b not in comp.results:
        return out
    rows = {r["controller"]: r for r in metrics_rows(comp)}
    ra, rb = rows[a], rows[b]
    la, lb = label(a), label(b)
    out.append(f"Task {comp.task}, seed {comp.seed}, {comp.t_final:g} s: "
               + _compare_phrase("E", la, ra["E_MJ"], lb, rb["E_MJ"]))
    out.append(_compare_phrase("G", la, ra["G"], lb, rb["G"]))
    out.append(_compare_phrase("PI", la, ra["PI"], lb, rb["PI"]))
    for name, r in ((la, ra), (lb, rb)):
        if r["in_target_at_end"]:
            out.append(f"{name} ends inside the target (final error {r['final_error_m']:.2f} m) "
                       f"and stays there from t = {r['time_to_target_s']:.0f} s.")
        else:
            out.append(f"{name} does not end inside the target (final error "
                       f"{r['final_error_m']:.2f} m).")
    for name, r in ((la, ra), (lb, rb)):
        jmax = r["J_max"] / 1e3
        if r["thrust_over_bound_pct"] > 0:
            thrust = (f"commands more than {jmax:g} kN in {r['thrust_over_bound_pct']:.1f} % of "
                      f"its steps (peak {r['peak_thrust_command_N'] / 1e3:.1f} kN, "
                      f"{r['thrust_excess_impulse_Ns'] / 1e3:.1f} kN s asked for and not given)")
        else:
            thrust = (f"never commands more than {jmax:g} kN (peak "
                      f"{r['peak_thrust_command_N'] / 1e3:.1f} kN)")
        if r["rate_over_bound_pct"] > 0:
            rate = (f"asks for angle rates above {r['phi_rate_max']:g} rad/s in "
                    f"{r['rate_over_bound_pct']:.1f} % of its steps (peak "
                    f"{r['peak_rate_demand_rad_s']:.2f} rad/s)")
        else:
            rate = (f"never asks for an angle rate above {r['phi_rate_max']:g} rad/s (peak "
                    f"{r['peak_rate_demand_rad_s']:.2f} rad/s)")
        out.append(f"{name} {thrust} and {rate}; its jets turn at the rate bound in "
                   f"{r['rate_at_bound_pct']:.1f} % of its steps.")
    out.append(f"Parasitic thrust (normal to the commanded direction): {la} "
               f"{ra['parasitic_impulse_Ns'] / 1e3:.1f} kN s ({ra['parasitic_share_pct']:.2f} % of "
               f"its thrust impulse, peak {ra['parasitic_peak_N'] / 1e3:.2f} kN), {lb} "
               f"{rb['parasitic_impulse_Ns'] / 1e3:.1f} kN s ({rb['parasitic_share_pct']:.2f} %, "
               f"peak {rb['parasitic_peak_N'] / 1e3:.2f} kN).")
    return out


# --------------------------------------------------------------------------------------------
# Step times
# --------------------------------------------------------------------------------------------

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


def step_time_conclusions(stats: dict, reference: str | None = None) -> list[str]:
    """Sentences on step times: each variant's median/p90/max and share of the control period,
    and the speed-up of every variant over ``reference`` at the median.

    Parameters
    ----------
    stats : dict
        Variant name -> :func:`step_time_stats`, or -> a string saying why it did not run.
    reference : str, optional
        The variant the others are compared with (e.g. the in-memory solver).
    """
    out = []
    for name, s in stats.items():
        if isinstance(s, str):
            out.append(f"{name}: not run — {s.rstrip('.')}.")
            continue
        if not s["n"]:
            out.append(f"{name}: no step time was recorded.")
            continue
        over = (f"{s['over_period']} of {s['n']} steps took longer than the period"
                if s["over_period"] else "no step took longer than the period")
        out.append(f"{name}: median {s['median_ms']:.3g} ms, p90 {s['p90_ms']:.3g} ms, max "
                   f"{s['max_ms']:.3g} ms per step over {s['n']} steps — "
                   f"{s['median_pct_of_period']:.2f} % of the {s['period_s']:g} s control period "
                   f"at the median; {over}.")
    ref = stats.get(reference) if reference else None
    if isinstance(ref, dict) and ref["n"]:
        for name, s in stats.items():
            if name == reference or isinstance(s, str) or not s["n"]:
                continue
            ratio = ref["median_ms"] / s["median_ms"] if s["median_ms"] > 0 else math.inf
            word = "faster" if ratio >= 1 else "slower"
            factor = ratio if ratio >= 1 else 1.0 / ratio
            out.append(f"At the median, {name} is {factor:.1f} × {word} than {reference}.")
    return out


def run_one(task, controller, *, seed: int = 0, t_final: float | None = None,
            environment: str = "sea", sensor: str = "gps"):
    """One run of a controller (name or object) on the seeded sea and sensor of
    :func:`run_controllers`; returns the :class:`sim.SimulationResult`."""
    from .environment import make_environment
    from .sensors import make_sensor
    from .simulate import simulate

    t = get_task(task)
    return simulate(t, controller, environment=make_environment(environment, t),
                    sensor=make_sensor(sensor, Platform(VerenikiParams()), seed), seed=seed,
                    t_final=t_final)


# --------------------------------------------------------------------------------------------
# Mass and seed sweeps
# --------------------------------------------------------------------------------------------

SWEEP_KEYS = ("E_J", "G", "PI", "d_max_m", "final_error_m", "in_target_at_end")


@dataclass
class Sweep:
    """Per-run metrics of a mass/seed sweep (see :func:`mass_seed_sweep`).

    Attributes
    ----------
    rows : list of dict
        One per finished run: ``task``, ``controller``, ``mass_increase``, ``seed``,
        ``status`` and the metrics :data:`SWEEP_KEYS` (``None`` for a run that failed).
    unavailable : dict
        Controller -> why it did not run.
    wall_time_s : float
    backend : str
        How the runs were executed.
    """

    rows: list
    unavailable: dict
    wall_time_s: float
    backend: str

    def select(self, task: str, controller: str, mass_increase: float | None = None) -> list:
        """The rows of one task and controller (and mass increase)."""
        return [r for r in self.rows if r["task"] == task and r["controller"] == controller
                and (mass_increase is None or math.isclose(r["mass_increase"], mass_increase))]

    @property
    def controllers(self) -> list:
        return list(dict.fromkeys(r["controller"] for r in self.rows))

    @property
    def tasks(self) -> list:
        return list(dict.fromkeys(r["task"] for r in self.rows))


def _row(task, controller, mass_increase, seed, status, metrics) -> dict:
    row = {"task": task, "controller": controller, "mass_increase": float(mass_increase),
           "seed": int(seed), "status": status}
    for k in SWEEP_KEYS:
        row[k] = None if metrics is None else metrics.get(k)
    return row


def mass_seed_sweep(tasks=("A",), controllers=("lmpc", "nmpc"), mass_increases=(0.0, 0.9),
                    seeds: int = 2, t_final: float | None = None, *, out_dir=None,
                    jobs: int | None = None, environment: str | None = None,
                    sensor: str | None = None, settings: dict | None = None) -> Sweep:
    """Every (task, controller, plant mass increase, seed) run, on the campaign's default sea.

    With :mod:`sim.campaign` (the evaluation campaign) the runs go through
    :func:`sim.campaign.run_campaign` (its ``robustness`` study: process pool, each run
    persisted as it finishes, failed runs recorded); without it, a sequential loop over
    :func:`sim.simulate` on the realistic sea and the GPS sensor.

    Parameters
    ----------
    tasks, controllers : sequence of str
    mass_increases : sequence of float
        Plant mass increases [-] (0.3 is +30 %); the controllers keep the nominal model.
    seeds : int
        Seeds ``0 .. seeds-1`` per mass increase.
    t_final : float, optional
        Duration [s] (default the tasks' T).
    out_dir : path, optional
        Where the campaign keeps its runs (default a fresh temporary directory); runs already
        there are reused.
    jobs : int, optional
        Worker processes (default every core).
    environment, sensor : str, optional
        Kinds (default the campaign's: the realistic sea and the GPS sensor).
    settings : dict, optional
        Controller name -> settings overrides, on every run of that controller.
    """
    seeds = check_int("seeds", seeds, low=1)
    settings = {c: dict(v) for c, v in (settings or {}).items() if v}
    incs = tuple(float(m) for m in mass_increases)
    wall = time.perf_counter()
    try:
        from . import study as campaign
    except ImportError:
        campaign = None
    if campaign is not None:
        cfg = campaign.CampaignConfig(studies=("robustness",), tasks=tuple(tasks),
                                      controllers=tuple(controllers), seeds=seeds,
                                      t_final=t_final, mass_increases=incs,
                                      environment=environment, sensor=sensor,
                                      settings=settings)
        out = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="sweep-"))
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")       # unavailable controllers are reported below
            res = campaign.run_campaign(cfg, out, jobs=jobs, resume=True, progress=False)
        rows = []
        for key, spec in res.specs.items():
            rec = res.records.get(key)
            if rec is None:
                continue
            rows.append(_row(spec.task, spec.controller, round(spec.mass_factor - 1.0, 9),
                             spec.seed, rec.get("status"), rec.get("metrics")))
        rows.sort(key=lambda r: (r["task"], r["controller"], r["mass_increase"], r["seed"]))
        return Sweep(rows, dict(res.unavailable), time.perf_counter() - wall,
                     f"sim.campaign ({res.backend})")
    return _sequential_sweep(tasks, controllers, incs, seeds, t_final, environment, sensor, wall,
                             settings)


def _sequential_sweep(tasks, controllers, incs, seeds, t_final, environment, sensor, wall,
                      settings):
    rows, unavailable = [], {}
    for c in controllers:
        ok, why = available(c)
        if not ok:
            unavailable[c] = why
    for task in tasks:
        for c in controllers:
            if c in unavailable:
                continue
            for inc in incs:
                for s in range(seeds):
                    try:
                        comp = run_controllers(task, (c,), seed=s, t_final=t_final,
                                               environment=environment or "sea",
                                               sensor=sensor or "gps", mass_factor=1.0 + inc,
                                               controller_settings=settings)
                        m, status = comp.results[c].metrics, "ok"
                    except Exception as exc:  # recorded like the campaign does
                        m, status = None, f"failed: {type(exc).__name__}: {exc}"
                    rows.append(_row(task, c, inc, s, status, m))
    return Sweep(rows, unavailable, time.perf_counter() - wall, "sequential")


def sweep_stats(sweep: Sweep, task: str, controller: str, key: str) -> dict:
    """Per mass increase of one task and controller: mean, std (ddof 1), min, max of ``key``
    over the seeds, and the number of runs with a value.

    Returns
    -------
    dict
        ``mass_increase``, ``mean``, ``std``, ``min``, ``max`` (arrays, sorted by mass),
        ``n`` (int array), ``values`` (list of per-seed arrays).
    """
    incs = sorted({r["mass_increase"] for r in sweep.select(task, controller)})
    out = {"mass_increase": np.array(incs), "mean": [], "std": [], "min": [], "max": [], "n": [],
           "values": []}
    for inc in incs:
        v = np.array([float(r[key]) for r in sweep.select(task, controller, inc)
                      if r[key] is not None], float)
        out["values"].append(v)
        out["n"].append(v.size)
        out["mean"].append(v.mean() if v.size else math.nan)
        out["std"].append(v.std(ddof=1) if v.size > 1 else (0.0 if v.size else math.nan))
        out["min"].append(v.min() if v.size else math.nan)
        out["max"].append(v.max() if v.size else math.nan)
    for k in ("mean", "std", "min", "max"):
        out[k] = np.array(out[k], float)
    out["n"] = np.array(out["n"], int)
    return out


def sweep_table(sweep: Sweep, task: str, key: str = "PI", scale: float = 1.0,
                digits: str = ".3g") -> str:
    """Markdown table: one row per controller, one column per mass increase, ``mean ± std``."""
    incs = sorted({r["mass_increase"] for r in sweep.rows if r["task"] == task})
    header = ["controller"] + [f"+{100 * m:.0f} %" for m in incs]
    body = []
    for c in sweep.controllers:
        st = sweep_stats(sweep, task, c, key)
        cells = []
        for inc in incs:
            idx = np.flatnonzero(np.isclose(st["mass_increase"], inc))
            if not idx.size or not st["n"][idx[0]]:
                cells.append("–")
                continue
            i = idx[0]
            cells.append(f"{st['mean'][i] * scale:{digits}} ± {st['std'][i] * scale:{digits}}")
        body.append([label(c)] + cells)
    return markdown_table(header, body)


def sweep_conclusions(sweep: Sweep, focus=("lmpc", "nmpc")) -> list[str]:
    """Sentences from a sweep, per task: which controller has the lowest mean E, G and PI at
    every mass increase (or where that changes); per controller how much PI changes from the
    lightest to the heaviest plant, the spread over seeds, the share of runs ending in the
    target; and at how many mass factors ``focus[1]`` has a lower mean PI than ``focus[0]``."""
    out = []
    for c, why in sweep.unavailable.items():
        out.append(f"{label(c)} is missing from the sweep: {why}.")
    for task in sweep.tasks:
        ctrls = [c for c in sweep.controllers if sweep.select(task, c)]
        incs = sorted({r["mass_increase"] for r in sweep.rows if r["task"] == task})
        n_seeds = len({r["seed"] for r in sweep.rows if r["task"] == task})
        where = (f"at every plant mass tested (+{100 * incs[0]:.0f} % to +{100 * incs[-1]:.0f} %, "
                 f"{n_seeds} seed(s) each)" if len(incs) > 1 else
                 f"at +{100 * incs[0]:.0f} % mass over {n_seeds} seed(s)")
        stats = {(c, k): sweep_stats(sweep, task, c, k) for c in ctrls for k in ("PI", "E_J", "G")}

        def mean_at(c, key, inc, stats=stats):
            st = stats[(c, key)]
            i = np.flatnonzero(np.isclose(st["mass_increase"], inc))
            return st["mean"][i[0]] if i.size else math.nan

        for key, name in (("PI", "PI"), ("E_J", "energy E"), ("G", "accuracy integral G")):
            winners = []
            for inc in incs:
                vals = [(mean_at(c, key, inc), c) for c in ctrls]
                vals = [v for v in vals if math.isfinite(v[0])]
                winners.append(min(vals)[1] if vals else None)
            uniq = [w for w in dict.fromkeys(winners) if w is not None]
            if len(uniq) == 1 and None not in winners:
                out.append(f"Task {task}: {label(uniq[0])} has the lowest mean {name} {where}.")
            elif uniq:
                parts = ", ".join(f"+{100 * m:.0f} %: {label(w) if w else '–'}"
                                  for m, w in zip(incs, winners, strict=True))
                out.append(f"Task {task}: the lowest mean {name} changes with the mass ({parts}).")
        for c in ctrls:
            st = stats[(c, "PI")]
            ok = np.isfinite(st["mean"]) & (st["mean"] != 0)
            m, inc = st["mean"][ok], st["mass_increase"][ok]
            spread = ""
            if np.any(st["n"][ok] > 1):
                cv = float(np.max(st["std"][ok] / np.abs(m)))
                spread = f"its spread over seeds (std/mean of PI) is at most {100 * cv:.1f} %"
            if m.size >= 2:
                out.append(f"Task {task}, {label(c)}: PI changes by {_rel(m[-1], m[0]):+.1f} % from "
                           f"+{100 * inc[0]:.0f} % to +{100 * inc[-1]:.0f} % mass"
                           + (f"; {spread}." if spread else "."))
            elif spread:
                out.append(f"Task {task}, {label(c)}: {spread}.")
            ends = [r["in_target_at_end"] for r in sweep.select(task, c)
                    if r["in_target_at_end"] is not None]
            failed = [r for r in sweep.select(task, c) if r["E_J"] is None]
            if ends or failed:
                out.append(f"Task {task}, {label(c)}: {sum(ends)} of {len(ends) + len(failed)} runs "
                           "end inside the target"
                           + (f"; {len(failed)} run(s) failed" if failed else "") + ".")
        a, b = focus
        if a in ctrls and b in ctrls:
            both = [(mean_at(a, "PI", i), mean_at(b, "PI", i)) for i in incs]
            both = [(va, vb) for va, vb in both if math.isfinite(va) and math.isfinite(vb)]
            better = sum(vb < va for va, vb in both)
            out.append(f"Task {task}: {label(b)} has a lower mean PI than {label(a)} at "
                       f"{better} of {len(both)} mass factor(s).")
    return out
