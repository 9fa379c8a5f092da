"""The handlers of the ``vereniki`` commands: ``handler(args) -> exit code``. Options reach the
library through :mod:`sim.cli.options`, each translated once."""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import codegen
from model import Platform, PowerCurve
from model.validation import check_range
from ocp.nmpc import make_nmpc
from ocp.nmpc.codegen import build_solvers
from ocp.registry import available_controllers, get_factory

from ..environment import SeaConfig, make_environment
from ..io import check_writable_dir, fallback_dir
from ..sea_forces import force_sizes, format_sizes, plot_disturbances, rest_forces
from ..sensors import make_sensor
from ..simulate import simulate
from ..study import make_workers, run_campaign
from ..study.engine.spec import build_controller
from ..study.report import build_report, print_summary
from ..study.run_figures import plot_jets, plot_paths
from ..tasks import T_FINAL_MAX, TASKS, get_task
from .options import (
    CODEGEN_ERRORS,
    UsageError,
    campaign_config,
    dask_timeouts,
    environment_choice,
    run_settings,
)

#: Report titles of the study commands.
TITLES = {"reproduce": "the paper's evaluation (Sec. V)",
          "compare": "comparison (Tables V/XV)",
          "parasitic": "parasitic-thrust reduction (Tables VI/XVI)",
          "robustness": "mass robustness (Tables VII-IX, XVII-XIX)"}


def _conditions(args, env, sensor) -> str:
    d = env.describe()
    if d["kind"] == "sea":
        c = d["config"]
        sea = (f"sea (current {c['current_speed']:g} m/s, Hs {c['hs']:g} m, Tp {c['tp']:g} s, "
               f"wind {c['wind_speed']:g} m/s{', frozen' if c['frozen'] else ''})")
    elif d["kind"] == "current":
        sea = f"constant current {d['speed_m_s']:g} m/s"
    else:
        sea = "calm water"
    return f"{sea}, sensor {sensor.name}, seed {args.seed}"


def _print_metrics(result) -> None:
    m = result.metrics
    rows = [
        ("task / controller", f"{result.config['task']['name']} / {result.config['controller']}"),
        ("energy E [MJ]", f"{m['E_J'] / 1e6:.3f}"),
        ("accuracy G [m s, psi in rad]", f"{m['G']:.1f}"),
        ("PI = (E/T)(G/T) [W m]", f"{m['PI']:.4g}"),
        ("d_max [m]", f"{m['d_max_m']:.2f}"),
        ("time to target [s]", "never" if m["time_to_target_s"] is None
         else f"{m['time_to_target_s']:.1f}"),
        ("in target at end", str(m["in_target_at_end"])),
        ("final position [m]", "({:.2f}, {:.2f})".format(*m["final_position_m"])),
        ("final heading [deg]", f"{m['final_heading_deg']:.2f}"),
        ("max thrust [kN]", f"{m['max_thrust_N'] / 1e3:.2f}"),
        ("max commanded thrust [kN]", f"{m['max_commanded_thrust_N'] / 1e3:.2f}"),
        ("max angle rate [rad/s]", f"{m['max_angle_rate_rad_s']:.3f}"),
        ("time on angle-rate bound [%]",
         " / ".join(f"{100 * v:.1f}" for v in m["angle_rate_on_bound_fraction"])),
        ("time thrust command >= J_max [%]",
         " / ".join(f"{100 * v:.1f}" for v in m["thrust_command_on_bound_fraction"])),
        ("controller time median/p99/max [ms]",
         f"{m['solve_time_median_ms']:.3f} / {m['solve_time_p99_ms']:.3f} / "
         f"{m['solve_time_max_ms']:.3f}"),
        *([("preparation / feedback p50/p99 [ms]",
             f"{m['prepare_time_p50_ms']:.3f}/{m['prepare_time_p99_ms']:.3f} / "
             f"{m['feedback_time_p50_ms']:.3f}/{m['feedback_time_p99_ms']:.3f}")]
          if m.get("feedback_time_p50_ms") is not None else []),
        ("steps longer than the period", f"{m['steps_over_period']}"
         + ("" if not (result.config.get("controller_config") or {}).get("deadline")
            else " (deadline enforced: results depend on this machine)")),
        ("wall time [s]", f"{m['wall_time_s']:.2f}"),
    ]
    w = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"  {k:<{w}}  {v}")


def _write_or_fallback(write, out: Path) -> tuple[Path, int]:
    """``write(out)``; if that fails now (after the work), ``write`` into a fresh
    :func:`sim.io.fallback_dir` instead, saying where on stderr: a result is never lost.
    Returns where it went and the exit code (1 after a fallback)."""
    try:
        write(out)
        return out, 0
    except OSError as exc:
        fallback = fallback_dir()
        print(f"vereniki: warning: writing to {out} failed ({exc.strerror or exc}); "
              f"the results go to {fallback} instead", file=sys.stderr)
        write(fallback)
        return fallback, 1


def _save_run(result, out: Path, stem: str, plots: bool) -> int:
    """Write the run's files (:func:`_write_or_fallback`)."""
    def write(where: Path) -> None:
        result.save(where, stem)
        if plots:
            plot_paths(result, where / f"{stem}_path.png")
            plot_jets(result, where / f"{stem}_jets.png")

    out, code = _write_or_fallback(write, out)
    print(f"  results written to {out}/{stem}.{{npz,json}}"
          + (" and _path.png, _jets.png" if plots else ""))
    return code


def cmd_run(args) -> int:
    """Simulate one task with one controller; metrics, ``.npz``/``.json`` and figures.

    Every option, the output directory and the controller (settings, compile) are checked
    before the run."""
    task = get_task(args.task)
    get_factory(args.controller)          # unknown controller -> ValueError before any work
    settings = run_settings(args)
    kind, env_settings = environment_choice(args, default="sea")
    env = make_environment(kind, task=task, **env_settings)
    sensor = make_sensor(args.sensor, Platform())      # simulate() seeds it with --seed
    curve = PowerCurve(args.power_curve) if args.power_curve else None
    out = check_writable_dir(args.out or "results", "--out")
    ctrl = build_controller(args.controller, task, settings)    # settings, compile: now
    print(f"  conditions: {_conditions(args, env, sensor)}")
    result = simulate(task, ctrl, mass_factor=args.mass_factor, environment=env, sensor=sensor,
                      t_final=args.t_final, seed=args.seed, power_curve=curve)
    _print_metrics(result)
    return _save_run(result, out, f"task{task.name}_{args.controller}", not args.no_plots)


def cmd_list(args) -> int:
    """Tasks and controllers."""
    print("tasks:", ", ".join(TASKS))
    for name, desc in sorted(available_controllers().items()):
        print(f"  {name:<18} {desc}")
    return 0


def cmd_disturbances(args) -> int:
    """A sample of the sea's forces on the platform at rest (Fig. 3): sizes, ``.png``, ``.json``."""
    task = get_task(args.task)
    if args.calm:
        raise UsageError("--calm leaves no disturbances to plot; drop it")
    check_range("--duration", args.duration, 0.0, T_FINAL_MAX, " s", low_open=True)
    _, sea = environment_choice(args, default="sea")
    out = check_writable_dir(args.out or "results", "--out")
    series = rest_forces(task, SeaConfig(**sea), seed=args.seed, duration=args.duration)
    sizes = force_sizes(series)
    print(f"  sea forces on the platform at rest, task {task.name}, seed {args.seed}, "
          f"{args.duration:g} s (in {{B}} at the start pose):")
    print("\n".join("  " + line for line in format_sizes(sizes).splitlines()))
    stem = f"disturbances_task{task.name}_seed{args.seed}"
    plot_disturbances(series, out / f"{stem}.png")
    summary = {"task": task.name, "seed": args.seed, "duration_s": args.duration,
               "sizes": sizes, "environment": series["environment"].describe()}
    (out / f"{stem}.json").write_text(json.dumps(summary, indent=2, default=str))
    print(f"  written {out}/{stem}.png and .json")
    return 0


def cmd_codegen(args) -> int:
    """Build (or reuse from the cache) the NMPC's solvers as C shared libraries; per solver the
    cache key, the C size, the compile time and the entry's path. A compiler failure is one line
    with the compiler's message and exit 2 (:func:`sim.cli.main`)."""
    settings = dict(args.set)
    settings["codegen"] = False              # build here, with these options, not in __init__
    if args.flags is not None:
        settings["compile_flags"] = args.flags
    ctrl = make_nmpc(Platform(), get_task("A").problem(), **settings)
    built = build_solvers(ctrl, None if args.solver is None else [args.solver], force=args.force)
    for name, res in built.items():
        print(f"  {name}: {codegen.describe(res)}")
        print(f"    key {res.key}")
        print(f"    C {res.c_size_bytes} bytes, library {res.so_path.stat().st_size} bytes, "
              f"compile time {res.compile_time_s:.2f} s, {'reused' if res.reused else 'built'}")
        print(f"    path {res.path}")
    return 0


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"vereniki: warning: {message}", file=sys.stderr)


def cmd_campaign(args) -> int:
    """A study command: plan and run the campaign, write ``report.md`` and ``metrics.json``."""
    command = args.command
    cfg = campaign_config(args, command)       # every option checked before any work
    if args.retry_failed and not args.resume:
        raise UsageError("--retry-failed needs --resume")
    name = command + ("-quick" if getattr(args, "quick", False) else "")
    out = check_writable_dir(args.out or Path("results") / name, "--out")
    cfg.resolved().check(fatal=CODEGEN_ERRORS)  # bad settings, compile errors: before any run
    # an unreachable scheduler, or one without workers, fails here (within --dask-timeout, ...)
    workers = make_workers(args.jobs, args.dask, dask_timeouts(args))
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        warnings.simplefilter("always", UserWarning)
        result = run_campaign(cfg, out, resume=args.resume, retry_failed=args.retry_failed,
                              progress=not args.quiet, workers=workers)
    report: dict = {}

    def write(where: Path) -> None:         # the runs are on disk already (the store)
        result.out_dir = where
        report["metrics"] = build_report(result, command, argv=sys.argv[1:] if sys.argv else None,
                                         jobs=args.jobs, figures=not args.no_figures,
                                         title=TITLES[command])

    out, code = _write_or_fallback(write, out)
    metrics = report["metrics"]
    print_summary(metrics)
    camp = metrics["campaign"]
    print(f"  {camp['n_runs']} runs ({camp['n_executed']} executed, {camp['n_reused']} reused, "
          f"{camp['n_failed']} failed) in {result.wall_time_s:.1f} s; "
          f"report: {out / 'report.md'}, metrics: {out / 'metrics.json'}")
    return code
