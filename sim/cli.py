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
    p.add_argument("--current", type=_float, default=None, metavar="SPEED",
                   help="constant current [m/s] against the task (0 to 0.514)")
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
    return parser


def _environment(args, task):
    from .environment import CalmWater, ConstantCurrent

    if args.current is not None:
        return ConstantCurrent(args.current, task.disturbance_direction)
    return CalmWater()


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

    from .plots import plot_jets, plot_path
    from .simulate import simulate
    from .tasks import get_task

    task = get_task(args.task)
    get_factory(args.controller)          # unknown controller -> ValueError before any work
    settings = dict(args.set)
    if args.no_parasitic:
        settings["parasitic"] = False
    if args.allocation is not None:         # allocation choice (issue 8)
        settings["allocation"] = args.allocation
    result = simulate(task, args.controller, controller_settings=settings,
                      mass_factor=args.mass_factor, environment=_environment(args, task),
                      t_final=args.t_final,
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


COMMANDS = {"run": cmd_run, "list": cmd_list}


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


if __name__ == "__main__":
    sys.exit(main())
