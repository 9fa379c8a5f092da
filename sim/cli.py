"""The ``vereniki`` command line.

Every error a user can cause (unknown task or controller, a non-numeric option, a non-physical
value) ends with exit code 2 and one line saying what is wrong and what is allowed.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ocp.registry import available_controllers

from .tasks import TASKS

EXIT_USAGE = 2


class UsageError(Exception):
    """A user error: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage dump
        raise UsageError(message)


def _float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def _setting(text: str):
    """``KEY=VALUE`` with VALUE a number, a comma list of numbers, true/false or a string."""
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"--set {text!r}: expected KEY=VALUE")
    key, raw = text.split("=", 1)
    low = raw.lower()
    if low in ("true", "false"):
        return key, low == "true"
    try:
        parts = [float(v) for v in raw.split(",")]
        return key, parts[0] if len(parts) == 1 else tuple(parts)
    except ValueError:
        return key, raw


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--task", default="A", help=f"task: {', '.join(TASKS)} (default A)")
    p.add_argument("--mass-factor", type=_float, default=1.0,
                   help="plant mass and inertia times F; the controllers keep the nominal model")
    _add_sea_options(p)
    p.add_argument("--t-final", type=_float, default=None, metavar="SECONDS",
                   help="simulated duration (default the task's 600 s)")
    p.add_argument("--power-curve", default=None, metavar="CSV",
                   help="thrust->power curve for the energy E (default the shipped one)")
    p.add_argument("--out", default=None, metavar="DIR", help="output directory")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="vereniki", description="Dynamic positioning test bench for Vereniki.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    run = sub.add_parser("run", help="simulate one task with one controller")
    _add_common(run)
    run.add_argument("--controller", default="mbpid",
                     help=f"controller: {', '.join(sorted(available_controllers()))}")
    run.add_argument("--no-parasitic", action="store_true",
                     help="switch the parasitic-thrust reduction of eq. (11) off")
    run.add_argument("--set", type=_setting, action="append", default=[], metavar="KEY=VALUE",
                     help="override a field of the controller's config (repeatable)")
    run.add_argument("--no-plots", action="store_true", help="skip the figures")
    # --- allocation choice (QP thrust allocation, issue 8) ---
    run.add_argument("--allocation", default=None, choices=("pinv", "qp"),
                     help="thrust allocation of an allocation-based controller: pinv "
                          "(pseudo-inverse, eqs. 9-11) or qp (OSQP); default the controller's")
    # --- end allocation choice ---
    sub.add_parser("list", help="list tasks and controllers")
    _add_disturbances_parser(sub)
    _add_codegen_parser(sub)     # generated NMPC solver block below
    _add_campaign_commands(sub)  # campaign block below
    return parser


# ---- sea and sensors (issue 3) ---------------------------------------------------------------
# `run` (and every command built on _add_common) simulates the realistic sea of
# sim.environment.SeaEnvironment and the GPS/compass sensor of sim.sensors by default:
#   --calm            calm water (no waves, wind or current) ...
#   --calm --current S  ... or a constant current S [m/s] alone (the behaviour of --current before
#                     the sea existed);
#   --current S       otherwise the *mean* current speed of the sea [m/s] (Gauss-Markov around it);
#   --hs, --tp, --wind  significant wave height [m], peak period [s], mean wind speed [m/s];
#   --frozen          current and wind held at their means (no gusts, no Gauss-Markov);
#   --seed N          seed of every random process (sea and sensor noise), default 0;
#   --sensor          gps (default: noise, Butterworth, differencing) or ideal (true state).
# Every disturbance pushes against the task (Task.disturbance_direction).
def _add_sea_options(p: argparse.ArgumentParser, with_sensor: bool = True) -> None:
    p.add_argument("--seed", type=int, default=0, metavar="N",
                   help="seed of the sea's and the sensor's random processes (default 0)")
    p.add_argument("--calm", action="store_true",
                   help="calm water instead of the realistic sea (with --current: that current only)")
    p.add_argument("--current", type=_float, default=None, metavar="SPEED",
                   help="mean current speed of the sea [m/s], 0 to 0.514 (default 0.4); with "
                        "--calm a constant current")
    p.add_argument("--hs", type=_float, default=None, metavar="M",
                   help="significant wave height [m], 0 to 2.5 (default 0.5, Douglas 2)")
    p.add_argument("--tp", type=_float, default=None, metavar="S",
                   help="peak wave period [s] (default 3.4)")
    p.add_argument("--wind", type=_float, default=None, metavar="SPEED",
                   help="mean wind speed [m/s], 0 to 7.9 (default 6)")
    p.add_argument("--frozen", action="store_true",
                   help="hold current and wind at their means (no gusts)")
    if with_sensor:
        p.add_argument("--sensor", default="gps",
                       help="gps (noisy GPS/compass, Butterworth, differencing; default) or ideal")


def _sea_config(args):
    from .environment import SeaConfig

    settings = {k: v for k, v in (("current_speed", args.current), ("hs", args.hs),
                                  ("tp", args.tp), ("wind_speed", args.wind)) if v is not None}
    if args.frozen:
        settings["frozen"] = True
    return SeaConfig(**settings)


def _environment(args, task):
    from .environment import CalmWater, ConstantCurrent, SeaEnvironment

    if args.calm:
        given = [o for o, v in (("--hs", args.hs), ("--tp", args.tp), ("--wind", args.wind),
                                ("--frozen", args.frozen or None)) if v is not None]
        if given:
            raise UsageError(f"{given[0]} does not go with --calm (calm water has no waves or wind)")
        if args.current is not None:
            return ConstantCurrent(args.current, task.disturbance_direction)
        return CalmWater()
    return SeaEnvironment(_sea_config(args), task=task)


def _sensor(args):
    from model import Platform

    from .sensors import make_sensor

    return make_sensor(args.sensor, Platform(), seed=args.seed)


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


def _add_disturbances_parser(sub) -> None:
    p = sub.add_parser("disturbances",
                       help="plot a sample of the sea's forces on the platform at rest (Fig. 3)")
    p.add_argument("--task", default="A", help=f"task: {', '.join(TASKS)} (default A)")
    _add_sea_options(p, with_sensor=False)
    p.add_argument("--duration", type=_float, default=600.0, metavar="SECONDS",
                   help="length of the sample (default 600 s)")
    p.add_argument("--out", default=None, metavar="DIR", help="output directory (default results)")


def cmd_disturbances(args) -> int:
    import json

    from model.validation import check_range

    from .disturbances import force_sizes, format_sizes, plot_disturbances, rest_forces
    from .tasks import get_task

    task = get_task(args.task)
    if args.calm:
        raise UsageError("--calm leaves no disturbances to plot; drop it")
    check_range("duration", args.duration, 0.0, 86400.0, " s", low_open=True)
    series = rest_forces(task, _sea_config(args), seed=args.seed, duration=args.duration)
    sizes = force_sizes(series)
    print(f"  sea forces on the platform at rest, task {task.name}, seed {args.seed}, "
          f"{args.duration:g} s (in {{B}} at the start pose):")
    print("\n".join("  " + line for line in format_sizes(sizes).splitlines()))
    out = Path(args.out or "results")
    out.mkdir(parents=True, exist_ok=True)
    stem = f"disturbances_task{task.name}_seed{args.seed}"
    plot_disturbances(series, out / f"{stem}.png")
    summary = {"task": task.name, "seed": args.seed, "duration_s": args.duration,
               "sizes": sizes, "environment": series["environment"].describe()}
    (out / f"{stem}.json").write_text(json.dumps(summary, indent=2, default=str))
    print(f"  written {out}/{stem}.png and .json")
    return 0
# ---- end of sea and sensors block -------------------------------------------------------------


# ---- generated NMPC solver (issue 7) ----------------------------------------------------------
# `vereniki codegen [--solver NAME] [--flags "..."] [--force] [--set KEY=VALUE ...]` builds (or
# reuses from the cache) the NMPC's solvers as C shared libraries and prints, per solver, the
# cache key, the C size, the compile time and the entry's path. --set configures the NMPC as
# `run --controller nmpc --set ...` does (same config -> same cache entry). A compiler failure
# (e.g. a bad --flags) is one line with the compiler's message and exit 2.
def _add_codegen_parser(sub) -> None:
    p = sub.add_parser("codegen", help="generate, compile and cache the NMPC's solver (C)")
    p.add_argument("--solver", default=None, choices=("sqp", "fatrop", "ipopt"),
                   help="one solver (default: every solver the NMPC uses, main and cold start)")
    p.add_argument("--flags", default=None, metavar='"FLAGS"',
                   help='compiler flags as one string, e.g. --flags="-O3 -march=native" '
                        "(default the config's compile_flags, else -O2)")
    p.add_argument("--force", action="store_true", help="rebuild even if cached")
    p.add_argument("--set", type=_setting, action="append", default=[], metavar="KEY=VALUE",
                   help="override a field of the NMPC's config (repeatable)")


def _compiler_message(exc) -> str:
    """The first line of the compiler's stderr that says what is wrong."""
    text = str(exc)
    tail = text.split("stderr:", 1)[1] if "stderr:" in text else text
    lines = [ln.strip() for ln in tail.splitlines() if ln.strip()]
    for ln in lines:
        if "error" in ln.lower():
            return ln
    return lines[0] if lines else text.splitlines()[0]


def cmd_codegen(args) -> int:
    import codegen
    from model import Platform
    from ocp.nmpc import make_nmpc
    from ocp.nmpc_codegen import build_solvers

    from .tasks import get_task

    settings = dict(args.set)
    settings["codegen"] = False              # build here, with these options, not in __init__
    if args.flags is not None:
        settings["compile_flags"] = args.flags
    ctrl = make_nmpc(Platform(), get_task("A").problem(), **settings)
    try:
        built = build_solvers(ctrl, None if args.solver is None else [args.solver],
                              force=args.force)
    except codegen.CompilationError as exc:
        raise UsageError(f"C compiler failed: {_compiler_message(exc)}") from None
    except (codegen.CompilerNotFoundError, codegen.CodegenUnsupportedError) as exc:
        raise UsageError(str(exc).splitlines()[0]) from None
    for name, res in built.items():
        print(f"  {name}: {codegen.describe(res)}")
        print(f"    key {res.key}")
        print(f"    C {res.c_size_bytes} bytes, library {res.so_path.stat().st_size} bytes, "
              f"compile time {res.compile_time_s:.2f} s, {'reused' if res.reused else 'built'}")
        print(f"    path {res.path}")
    return 0
# ---- end of generated NMPC solver block ---------------------------------------------------------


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
        ("controller time median/max [ms]",
         f"{m['solve_time_median_ms']:.3f} / {m['solve_time_max_ms']:.3f}"),
        ("wall time [s]", f"{m['wall_time_s']:.2f}"),
    ]
    w = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"  {k:<{w}}  {v}")


def cmd_run(args) -> int:
    from model import PowerCurve
    from ocp.registry import get_factory

    from .simulate import simulate
    from .study.figures import plot_jets, plot_path
    from .tasks import get_task

    task = get_task(args.task)
    get_factory(args.controller)          # unknown controller -> ValueError before any work
    settings = dict(args.set)
    if args.no_parasitic:
        settings["parasitic"] = False
    if args.allocation is not None:         # allocation choice (issue 8)
        settings["allocation"] = args.allocation
    env, sensor = _environment(args, task), _sensor(args)
    print(f"  conditions: {_conditions(args, env, sensor)}")
    result = simulate(task, args.controller, controller_settings=settings,
                      mass_factor=args.mass_factor, environment=env, sensor=sensor,
                      t_final=args.t_final, seed=args.seed,
                      power_curve=PowerCurve(args.power_curve) if args.power_curve else None)
    _print_metrics(result)
    out = Path(args.out or "results")
    stem = f"task{task.name}_{args.controller}"
    paths = result.save(out, stem)
    if not args.no_plots:
        plot_path(result, out / f"{stem}_path.png")
        plot_jets(result, out / f"{stem}_jets.png")
    print(f"  results written to {out}/{stem}.{{npz,json}}"
          + ("" if args.no_plots else " and _path.png, _jets.png"))
    return 0 if paths else 1


def cmd_list(args) -> int:
    print("tasks:", ", ".join(TASKS))
    for name, desc in sorted(available_controllers().items()):
        print(f"  {name:<18} {desc}")
    return 0


COMMANDS = {"run": cmd_run, "list": cmd_list, "disturbances": cmd_disturbances,
            "codegen": cmd_codegen}


# ============================================================================================
# >>> campaign commands (issue 9): compare, parasitic, robustness, reproduce
# Logic lives in sim/campaign.py (runs, scheduling, persistence) and sim/report.py (tables,
# conclusions, report.md, metrics.json); this block only parses and validates options.
# ============================================================================================

def _int_at_least(low: int):
    """An argparse type: an integer >= ``low``."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"{v} is not allowed; it must be an integer "
                                             f">= {low}")
        return v
    return parse


_positive_int = _int_at_least(1)
_nonneg_int = _int_at_least(0)


def _name_list(text: str) -> tuple:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"{text!r} names no controller")
    return names


def _float_list(text: str) -> tuple:
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma list of numbers") from None
    if not vals or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma list of finite numbers")
    return vals


def _ctrl_setting(text: str):
    """``CONTROLLER.KEY=VALUE``."""
    key, value = _setting(text)
    if "." not in key:
        raise argparse.ArgumentTypeError(f"--set {text!r}: expected CONTROLLER.KEY=VALUE")
    ctrl, field = key.split(".", 1)
    return ctrl, field, value


def _add_campaign_options(p: argparse.ArgumentParser, *, task_default: str, studies: str) -> None:
    from .campaign import PAPER_CONTROLLERS

    p.add_argument("--task", default=task_default,
                   help=f"task: A, B or all (default {task_default})")
    p.add_argument("--controllers", type=_name_list, default=PAPER_CONTROLLERS, metavar="LIST",
                   help="comma list of controllers, the table rows "
                        f"(default {','.join(PAPER_CONTROLLERS)}; unregistered ones are "
                        "reported as unavailable)")
    p.add_argument("--extra-controllers", type=_name_list, default=(), metavar="LIST",
                   help="further rows, e.g. lmpc+qp,lmpc-constrained")
    p.add_argument("--seeds", type=_positive_int, default=None, metavar="N",
                   help="disturbance seeds per scenario: mean ± std and share ending in target")
    p.add_argument("--seed", type=_nonneg_int, default=0, help="first seed (default 0)")
    p.add_argument("--t-final", type=_float, default=None, metavar="SECONDS",
                   help="duration of every run (default the tasks' 600 s)")
    p.add_argument("--match-dmax", type=_float, default=None, metavar="METRES",
                   help="Task B protocol: tune each controller's aggressiveness to this d_max")
    if studies in ("robustness", "all"):
        p.add_argument("--mass-increases", type=_float_list, default=None, metavar="LIST",
                       help="plant mass increases as fractions (default 0,0.1,0.3,0.5,0.7,0.9)")
    p.add_argument("--environment", default=None, metavar="KIND",
                   help="disturbance kind: calm, current or the realistic sea (default: the "
                        "realistic sea where available)")
    p.add_argument("--calm", action="store_true",
                   help="calm water instead of the realistic sea (with --current: that current "
                        "only)")
    p.add_argument("--current", type=_float, default=None, metavar="SPEED",
                   help="mean current speed of the sea [m/s]; with --calm a constant current "
                        "(as for `run`)")
    p.add_argument("--env-set", type=_setting, action="append", default=[], metavar="KEY=VALUE",
                   help="environment setting (repeatable)")
    p.add_argument("--sensor", default=None, metavar="KIND",
                   help="measurement model: ideal or the GPS/compass one (default: the "
                        "realistic one where available)")
    p.add_argument("--set", dest="ctrl_set", type=_ctrl_setting, action="append", default=[],
                   metavar="CONTROLLER.KEY=VALUE",
                   help="override a controller config field on all its runs (repeatable)")
    p.add_argument("--jobs", type=_positive_int, default=None, metavar="N",
                   help="worker processes (default every core)")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run on a Dask distributed scheduler (tcp://HOST:PORT) instead")
    p.add_argument("--resume", action="store_true",
                   help="reuse the finished runs found in the output directory")
    p.add_argument("--retry-failed", action="store_true",
                   help="with --resume, run the failed runs again")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default results/<command>)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def _add_campaign_commands(sub) -> None:
    p = sub.add_parser("compare", help="all controllers on the same seeded sea (Tables V/XV)")
    _add_campaign_options(p, task_default="all", studies="performance")
    p = sub.add_parser("parasitic", help="parasitic-thrust reduction on/off (Tables VI/XVI)")
    _add_campaign_options(p, task_default="all", studies="parasitic")
    p = sub.add_parser("robustness", help="plant mass +0..90 %% (Tables VII-IX/XVII-XIX)")
    _add_campaign_options(p, task_default="all", studies="robustness")
    p = sub.add_parser("reproduce", help="the paper's whole evaluation: report.md, metrics.json")
    _add_campaign_options(p, task_default="all", studies="all")
    p.add_argument("--quick", action="store_true",
                   help="shorter runs (T = 300 s), one seed, mass +0/50/90 %% (a smoke run)")
    p.add_argument("--no-match", action="store_true",
                   help="keep the shipped tunings in Task B (no same-d_max matching)")


_QUICK = {"t_final": 300.0, "seeds": 1, "mass_increases": (0.0, 0.5, 0.9),
          "match_tolerance": 0.5, "match_max_evals": 6}


def _campaign_config(args, command: str):
    from .campaign import MASS_INCREASES, PAPER_DMAX_B, STUDIES, CampaignConfig

    tasks = tuple(TASKS) if args.task == "all" else (args.task,)
    for t in tasks:
        if t not in TASKS:
            raise ValueError(f"task={args.task!r} is not known; choose one of "
                             f"{', '.join(TASKS)}, all")
    quick = getattr(args, "quick", False)
    studies = STUDIES if command == "reproduce" else (command if command != "compare"
                                                      else "performance",)
    match = args.match_dmax
    if command == "reproduce" and match is None and not args.no_match and "B" in tasks:
        match = PAPER_DMAX_B
    env, env_cfg = args.environment, dict(args.env_set)
    if args.calm:                        # as for `run`: calm water, or a constant current alone
        if env not in (None, "calm", "current"):
            raise UsageError(f"--calm and --environment {env} contradict each other")
        env = "calm" if args.current is None else "current"
        if args.current is not None:
            env_cfg["speed"] = args.current
    elif args.current is not None:       # the sea's mean current (a constant one without a sea)
        from .campaign import available_environments

        if env in (None, "sea") and "sea" in available_environments():
            env, env_cfg["current_speed"] = "sea", args.current
        elif env in (None, "current"):
            env, env_cfg["speed"] = "current", args.current
        else:
            raise UsageError(f"--current and --environment {env} contradict each other")
    settings: dict = {}
    for ctrl, field, value in args.ctrl_set:
        settings.setdefault(ctrl, {})[field] = value
    masses = getattr(args, "mass_increases", None)
    kw = dict(studies=studies, tasks=tasks, controllers=args.controllers,
              extra_controllers=args.extra_controllers,
              seeds=args.seeds if args.seeds is not None else (_QUICK["seeds"] if quick else 1),
              seed0=args.seed,
              t_final=args.t_final if args.t_final is not None else (
                  _QUICK["t_final"] if quick else None),
              mass_increases=masses if masses is not None else (
                  _QUICK["mass_increases"] if quick else MASS_INCREASES),
              match_dmax=match, environment=env, environment_config=env_cfg,
              sensor=args.sensor, settings=settings)
    if quick:
        kw.update(match_tolerance=_QUICK["match_tolerance"],
                  match_max_evals=_QUICK["match_max_evals"])
    return CampaignConfig(**kw)


def cmd_campaign(args) -> int:
    import warnings

    from .campaign import make_backend, run_campaign
    from .study.report import build_report, print_summary

    command = args.command
    cfg = _campaign_config(args, command)       # every option checked before any work
    if args.retry_failed and not args.resume:
        raise UsageError("--retry-failed needs --resume")
    name = command + ("-quick" if getattr(args, "quick", False) else "")
    out = Path(args.out or Path("results") / name)

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"vereniki: warning: {message}", file=sys.stderr)

    backend = make_backend(args.jobs, args.dask)   # an unreachable scheduler fails here
    with warnings.catch_warnings():
        warnings.showwarning = show
        warnings.simplefilter("always", UserWarning)
        result = run_campaign(cfg, out, resume=args.resume, retry_failed=args.retry_failed,
                              progress=not args.quiet, backend=backend)
    metrics = build_report(result, command, argv=sys.argv[1:] if sys.argv else None,
                           jobs=args.jobs, figures=not args.no_figures,
                           title={"reproduce": "the paper's evaluation (Sec. V)",
                                  "compare": "comparison (Tables V/XV)",
                                  "parasitic": "parasitic-thrust reduction (Tables VI/XVI)",
                                  "robustness": "mass robustness (Tables VII-IX, XVII-XIX)"}[command])
    print_summary(metrics)
    camp = metrics["campaign"]
    print(f"  {camp['n_runs']} runs ({camp['n_executed']} executed, {camp['n_reused']} reused, "
          f"{camp['n_failed']} failed) in {result.wall_time_s:.1f} s; "
          f"report: {out / 'report.md'}, metrics: {out / 'metrics.json'}")
    return 0


COMMANDS.update({"compare": cmd_campaign, "parasitic": cmd_campaign,
                 "robustness": cmd_campaign, "reproduce": cmd_campaign})
# <<< end of campaign commands
# ============================================================================================


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            raise UsageError(f"a command is required; choose one of {', '.join(COMMANDS)}")
        return COMMANDS[args.command](args)
    except (UsageError, ValueError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"vereniki: error: {msg}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("vereniki: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # `vereniki ... | head`: the reader left; silence the flush at exit, no traceback
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
