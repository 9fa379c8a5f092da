"""The handlers of the ``vereniki`` commands: ``handler(args) -> exit code``. Options reach the
library through :mod:`sim.cli.options`, each translated once."""

from __future__ import annotations

import json
import re
import sys
import warnings
from pathlib import Path

import codegen
from model import JETS, Platform, PowerCurve
from model.validation import check_range
from ocp.nmpc import unbuilt_nmpc
from ocp.nmpc.codegen import build_solvers
from ocp.registry import available_controllers, controller_info, get_factory

from ..environment import SeaConfig, make_environment
from ..faults import failure_run, prepare_failed
from ..io import atomic_write, fallback_dir, save_figure
from ..progress import Progress
from ..run_record import config_dict, run_stem
from ..sea_forces import force_sizes, format_sizes, plot_disturbances, rest_forces
from ..sensors import make_sensor
from ..simulate import simulate
from ..study import make_workers, run_campaign
from ..study.engine.executors import check_scheduler
from ..study.engine.spec import build_controller
from ..study.report import build_report, print_summary
from ..study.run_figures import plot_jets, plot_paths
from ..study.transient_figure import plot_transient
from ..tasks import T_FINAL_MAX, TASKS, get_task
from .campaign import CODEGEN_ERRORS, campaign_config, check_controller_names
from .errors import did_you_mean
from .options import UsageError, dask_timeouts, environment_choice, run_settings
from .outdir import prepare_out
from .settings_doc import settings_table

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


def _failures_text(m: dict, n_steps: int) -> str:
    n = m.get("controller_failures", 0)
    if not n:
        return f"0 of {n_steps} steps"
    return (f"{n} of {n_steps} steps ({100 * n / n_steps:.1f} %); commonest "
            f"({m['failure_reason_count']}x): {m['failure_reason']}")


def _wear_rows(m: dict) -> list[tuple[str, str]]:
    """The jets' wear lines of the summary: per jet and summed (:func:`sim.metrics.wear_metrics`)."""
    def jets(key: str, total: str) -> str:
        return " / ".join(f"{v:.0f}" for v in m[key]) + f"  (sum {m[total]:.0f})"

    return [("azimuth travel [deg/h]", jets("azimuth_travel_deg_per_h",
                                            "azimuth_travel_total_deg_per_h")),
            ("azimuth reversals [1/h]", jets("azimuth_reversals_per_h",
                                             "azimuth_reversals_total_per_h")),
            ("thrust variation [kN/h]", jets("thrust_variation_kN_per_h",
                                             "thrust_variation_total_kN_per_h"))]


def _transient_rows(m: dict) -> list[tuple[str, str]]:
    """The failure transient's rows (:mod:`sim.transient`), where the run had one."""
    if m.get("failure_at_s") is None:
        return []
    back = m["time_to_recover_s"]
    return [("jet failure at / told at [s]",
             f"{m['failure_at_s']:.1f} / {m['failure_detected_at_s']:.1f}"),
            ("after it: peak radius [m] / heading error [deg]",
             f"{m['peak_radius_after_failure_m']:.2f} / "
             f"{m['peak_heading_error_after_failure_deg']:.2f}"),
            ("time to recover [s]", "never" if back is None else f"{back:.1f}"),
            ("target held after the failure", str(m["footprint_held_after_failure"]))]


def _solvers_text(status: str) -> str:
    """The controller's solver status (``config["controller_solvers"]``) without the generated
    builds' content keys: which solvers ran and on which libraries."""
    return re.sub(r" [0-9a-f]{16}\b", "", status)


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
        *_wear_rows(m),
        *_transient_rows(m),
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
        *([("solvers", _solvers_text(result.config["controller_solvers"]))]
          if result.config.get("controller_solvers") else []),
        ("wall / CPU time of the loop [s]", f"{m['wall_time_s']:.2f} / {m['cpu_time_s']:.2f}"),
        ("controller failures", _failures_text(m, len(result.t))),
        ("healthy", "yes" if result.healthy else "NO (see the warning)"),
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


def _run_files(stem: str, formats, figure_formats, plots: bool,
               transient: bool = False) -> list[str]:
    """The names of the files a run writes (``transient``: a jet fails during it)."""
    names = [f"{stem}.{f}" for f in ("json", "npz", "csv") if f in ("json", "npz") or f in formats]
    if plots:
        figs = ("path", "jets", "transient") if transient else ("path", "jets")
        names += [f"{stem}_{fig}.{ext}" for fig in figs for ext in figure_formats]
    return names


def _save_run(result, out: Path, stem: str, plots: bool, formats=("json", "npz"),
              figure_formats=("png",)) -> int:
    """Write the run's files (:func:`_write_or_fallback`)."""
    transient = result.metrics.get("failure_at_s") is not None

    def write(where: Path) -> None:
        result.save(where, stem, formats)
        if plots:
            figs = [("path", plot_paths(result)), ("jets", plot_jets(result))]
            if transient:
                figs.append(("transient", plot_transient(result)))
            for name, fig in figs:
                for ext in figure_formats:
                    save_figure(fig, where / f"{stem}_{name}.{ext}")

    out, code = _write_or_fallback(write, out)
    print(f"  results written to {out}/: "
          + ", ".join(_run_files(stem, formats, figure_formats, plots, transient)))
    return code


def _stem(args, task, ctrl, env_choice, fault=None) -> str:
    """``--name``, else :func:`sim.run_record.run_stem` of the choices that change the result."""
    if args.name is not None:
        if not args.name.strip() or any(c in args.name for c in "/\\\0") or args.name[0] == ".":
            raise UsageError(f"--name {args.name!r} is not a file stem; give a name without "
                             "path separators that does not start with a dot")
        return args.name
    choices = {"controller_config": config_dict(getattr(ctrl, "config", None)),
               "environment": env_choice, "sensor": args.sensor,
               "mass_factor": args.mass_factor,
               "t_final_s": args.t_final if args.t_final is not None else task.t_final,
               "power_curve": args.power_curve}
    if fault is not None:
        choices["fault"] = fault.describe()
    return run_stem(task.name, args.controller, args.seed, choices)


def _run_fault(args, task, settings: dict) -> tuple[dict, object]:
    """``--fail-jet``/``--fail-at``/``--detect-after``: the run's settings and its fault (or
    ``None``), checked before any work."""
    if args.fail_jet is None:
        if args.fail_at or args.detect_after != 1.0:
            raise UsageError("--fail-at and --detect-after need --fail-jet A, B or C")
        return settings, None
    jet = args.fail_jet.upper()
    if jet not in JETS:
        raise UsageError(f"--fail-jet {args.fail_jet!r} is not a jet; choose one of "
                         f"{', '.join(JETS)}{did_you_mean(args.fail_jet, JETS)}")
    t_end = args.t_final if args.t_final is not None else task.t_final
    if args.fail_at >= t_end:
        raise UsageError(f"--fail-at {args.fail_at:g} s is not before the run's end "
                         f"({t_end:g} s); give a smaller --fail-at or a longer --t-final")
    return failure_run(args.controller, settings, jet, task.problem(), args.fail_at,
                       args.detect_after)


def cmd_run(args) -> int:
    """Simulate one task with one controller; metrics, ``.npz``/``.json`` (``.csv``) and
    figures.

    Every option, the output directory, the file stem (an existing one is refused unless
    ``--overwrite``) and the controller (settings, compile) are checked before the run. Exit 0
    for a healthy run, 1 for an unhealthy one (too many failed steps, a setting far outside
    its range: :mod:`sim.run_record`) or results that went to a fallback directory."""
    task = get_task(args.task)
    get_factory(args.controller)          # unknown controller -> ValueError before any work
    settings, fault = _run_fault(args, task, run_settings(args))
    kind, env_settings = environment_choice(args, default="sea")
    env = make_environment(kind, task=task, **env_settings)
    sensor = make_sensor(args.sensor, Platform())      # simulate() seeds it with --seed
    curve = PowerCurve(args.power_curve) if args.power_curve else None
    out = prepare_out(args.out or "results", "--out")
    ctrl = build_controller(args.controller, task, settings)    # settings, compile: now
    if fault is not None and not fault.transient:
        prepare_failed(ctrl, fault.jet)
    stem = _stem(args, task, ctrl, {"kind": kind, **env_settings}, fault)
    plots = not args.no_plots
    existing = [n for n in _run_files(stem, args.format, args.figure_format, plots,
                                      fault is not None and fault.transient)
                if (out / n).exists()]
    if existing and not args.overwrite:
        raise UsageError(f"{out / existing[0]} exists; give --name STEM for another stem or "
                         "--overwrite to replace it")
    print(f"  conditions: {_conditions(args, env, sensor)}")
    bar: list = []

    def progress(k: int, n: int, failed: int) -> None:     # step k of 0..n done
        if not bar:
            bar.append(Progress(n + 1, "run", "step", enabled=not args.quiet))
        bar[0].set(k + 1, failed=failed)

    try:
        result = simulate(task, ctrl, mass_factor=args.mass_factor, environment=env,
                          sensor=sensor, t_final=args.t_final, seed=args.seed,
                          power_curve=curve, progress=progress, fault=fault)
    finally:
        for b in bar:
            b.close()
    _print_metrics(result)
    code = _save_run(result, out, stem, plots, args.format, args.figure_format)
    if not result.healthy:
        for why in result.metrics["unhealthy_because"]:
            print(f"vereniki: warning: unhealthy run: {why}", file=sys.stderr)
        code = max(code, 1)
    return code


def cmd_list(args) -> int:
    """Tasks and controllers; with ``--settings NAME`` every setting of that controller."""
    if args.settings is not None:
        info = controller_info(args.settings)
        rows = settings_table(info.name)
        print(f"settings of {info.name} (--set KEY=VALUE; the config's default, meaning [unit]; "
              "a task's shipped tuning may differ):")
        w = max(len(r[0]) for r in rows)
        d = min(24, max(len(r[1]) for r in rows))
        for name, default, meaning in rows:
            print(f"  {name:<{w}}  {default:<{d}}  {meaning}")
        return 0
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
    out = prepare_out(args.out or "results", "--out")
    series = rest_forces(task, SeaConfig(**sea), seed=args.seed, duration=args.duration)
    sizes = force_sizes(series)
    print(f"  sea forces on the platform at rest, task {task.name}, seed {args.seed}, "
          f"{args.duration:g} s (in {{B}} at the start pose):")
    print("\n".join("  " + line for line in format_sizes(sizes).splitlines()))
    stem = f"disturbances_task{task.name}_seed{args.seed}"
    plot_disturbances(series, out / f"{stem}.png")
    summary = {"task": task.name, "seed": args.seed, "duration_s": args.duration,
               "sizes": sizes, "environment": series["environment"].describe()}
    atomic_write(out / f"{stem}.json", lambda f: json.dump(summary, f, indent=2, default=str))
    print(f"  written {out}/{stem}.png and .json")
    return 0


def cmd_codegen(args) -> int:
    """Build (or reuse from the cache) the NMPC's solvers as C shared libraries; per solver the
    cache key, the C size, the compile time and the entry's path. A compiler failure is one line
    with the compiler's message and exit 2 (:func:`sim.cli.main`)."""
    settings = dict(args.set)
    if args.flags is not None:
        settings["compile_flags"] = args.flags
    # the solvers a generated controller loads, built below with these options
    ctrl = unbuilt_nmpc(Platform(), get_task("A").problem(), **settings)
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
    out_path = Path(args.out) if args.out else Path("results") / name
    check_controller_names(cfg, out_path, args.resume)
    if args.dask is not None:               # reach the scheduler first: no compile for nothing
        check_scheduler(args.dask, dask_timeouts(args))
    out = prepare_out(out_path, "--out")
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
