"""``vereniki capability``: its options, their translation into a
:class:`~sim.study.capability.CapabilityConfig` (:func:`capability_config`, each option once)
and the handler :func:`cmd_capability`.

Every option is checked before any work: a bad value ends with exit code 2 and one line.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from ..limits import MAX_SEEDS
from ..study.capability import (
    CASES,
    DEFAULT_DIRECTIONS,
    DEFAULT_DURATION_S,
    DEFAULT_FOOTPRINT_RADIUS_M,
    DEFAULT_HEADING_TOLERANCE_DEG,
    DEFAULT_SETTLING_TIME_S,
    DEFAULT_UTILISATION,
    QUICK_DIRECTIONS,
    CapabilityConfig,
    directions_from_step,
    run_capability,
)
from ..study.capability.compare import stored_comparison, write_comparison
from ..study.capability.config import DEFAULT_THRUST_LOSS, QUICK_DURATION_S, QUICK_SETTLING_TIME_S
from ..study.capability.relation import DEFAULT_CURRENT_M_S, DEFAULT_RELATION_NAME, RELATIONS
from ..study.capability.report import summary_lines
from ..study.capability.result import PLOT_CONVENTIONS, dnv_label
from ..study.engine.executors import check_scheduler
from .options import (
    UsageError,
    _float,
    _float_list,
    _name_list,
    _nonneg_int,
    _positive_int,
    seed_count,
)
from .outdir import prepare_out

#: The controller of ``--dynamic`` without ``--controller``: the allocation-based Laguerre MPC.
DEFAULT_DYNAMIC_CONTROLLER = "lmpc"


#: How the work runs (never changes a number): flag -> ``add_argument`` keywords.
RUNNING_OPTIONS = (
    ("--jobs", {"type": _positive_int, "default": None, "metavar": "N",
                "help": "worker processes of the dynamic runs (default every core)"}),
    ("--dask", {"default": None, "metavar": "ADDRESS",
                "help": "run the dynamic runs on a Dask scheduler (tcp://HOST:PORT)"}),
    ("--resume", {"action": "store_true",
                  "help": "reuse the finished work found in the output directory"}),
    ("--out", {"default": None, "metavar": "DIR",
               "help": "output directory (default results/capability, or capability-quick)"}),
    ("--quiet", {"action": "store_true", "help": "no progress bar"}),
)


def capability_options(p: argparse.ArgumentParser) -> None:
    """The options of ``vereniki capability``."""
    g = p.add_argument_group("directions and environment")
    d = g.add_mutually_exclusive_group()
    d.add_argument("--directions", type=_float_list, default=None, metavar="LIST",
                   help="comma list of directions [deg] the environment goes towards, relative "
                        "to the heading, each in [0, 360) (default every 10 deg)")
    d.add_argument("--direction-step", type=_float, default=None, metavar="DEG",
                   help="directions 0, DEG, 2 DEG, ... below 360 (default 10)")
    g.add_argument("--quick", action="store_true",
                   help=f"{len(QUICK_DIRECTIONS)} directions (every 30 deg) and shorter dynamic "
                        f"runs ({QUICK_DURATION_S:g} s): a smoke run")
    g.add_argument("--relation", default=None, metavar="NAME|FILE",
                   help=f"wind-wave-current relation: {' or '.join(RELATIONS)} (default "
                        f"{DEFAULT_RELATION_NAME}: DNV-ST-0111 Table 2-1, sim/data/"
                        f"{RELATIONS['dnv']}; pm: WMO Beaufort winds with a fully developed "
                        "Pierson-Moskowitz sea, no current) or a CSV file "
                        "(beaufort,wind_speed_m_s,hs_m,tp_s[,current_m_s])")
    g.add_argument("--current", type=_float, default=None, metavar="SPEED",
                   help="a constant current [m/s] in [0, 1] (default: the relation's current "
                        f"per Beaufort number, or {DEFAULT_CURRENT_M_S:g} m/s = 1 kn, the paper's "
                        "bound, for a relation without one)")
    g.add_argument("--utilisation", type=_float, default=DEFAULT_UTILISATION, metavar="U",
                   help="largest thrust per jet as a fraction of its usable thrust, in (0, 1] "
                        "(default %(default)g: 20 %% kept for the dynamics, = 1/1.25, "
                        "DNV-ST-0111 Level 1's dynamic factor)")
    g.add_argument("--thrust-loss", type=_float, default=DEFAULT_THRUST_LOSS, metavar="F",
                   help="factor on each jet's thrust, in (0, 1] (default %(default)g: none; 0.9 "
                        "is Level 1's general 10 %% loss); static analysis only")
    g.add_argument("--wave-spectrum", default="pm", metavar="NAME",
                   help="sea spectrum: pm (fully developed, default) or jonswap")
    g.add_argument("--convention", default=PLOT_CONVENTIONS[0], metavar="NAME",
                   help="how the figures draw the directions: marine (default: bow up, "
                        "clockwise, where the environment comes from; IMCA M 140, DNV-ST-0111) "
                        "or math (0 deg right, counter-clockwise, where it goes towards)")
    g.add_argument("--cases", type=_name_list, default=None, metavar="LIST",
                   help=f"comma list of the cases analysed (default all: {','.join(CASES)}); "
                        "the worst single failure is over the failures among them")
    dy = p.add_argument_group("dynamic capability (time-domain runs)")
    dy.add_argument("--dynamic", action="store_true",
                    help="also search the limits in closed-loop runs in the realistic sea")
    dy.add_argument("--controller", type=_name_list, action="append", default=[],
                    metavar="NAME", help="controller of the dynamic runs (repeatable or a comma "
                                         f"list; default {DEFAULT_DYNAMIC_CONTROLLER})")
    dy.add_argument("--footprint-radius", type=_float, default=DEFAULT_FOOTPRINT_RADIUS_M,
                    metavar="METRES", help="a case passes inside this circle (default %(default)g)")
    dy.add_argument("--heading-tolerance", type=_float, default=DEFAULT_HEADING_TOLERANCE_DEG,
                    metavar="DEG", help="... and within this heading error (default %(default)g)")
    dy.add_argument("--settling-time", type=_float, default=None, metavar="SECONDS",
                    help=f"time not judged at the start (default {DEFAULT_SETTLING_TIME_S:g}; "
                         f"--quick {QUICK_SETTLING_TIME_S:g})")
    dy.add_argument("--duration", type=_float, default=None, metavar="SECONDS",
                    help=f"length of a run (default {DEFAULT_DURATION_S:g}; --quick "
                         f"{QUICK_DURATION_S:g})")
    dy.add_argument("--seed", type=_nonneg_int, default=0, help="first seed (default 0)")
    dy.add_argument("--seeds", type=seed_count, default=1, metavar="N",
                    help=f"seas run at every probe of the search, in [1, {MAX_SEEDS}] (default 1: "
                         "every direction in the sea of --seed; N >= 2: distinct seeds per "
                         "direction)")
    dy.add_argument("--seed-pass-fraction", type=_float, default=1.0, metavar="P",
                    help="a probe holds when at least this fraction of its seeds hold, in (0, 1] "
                         "(default 1: all)")
    dy.add_argument("--failure", default="from-start", metavar="MODE",
                    help="when a failure case's jet fails: from-start (default) or transient "
                         "(at the settling time, the controller told 1 s later)")
    dy.add_argument("--search-start", default="neighbour", metavar="FROM",
                    help="where each direction's search starts: neighbour (default: from the "
                         "direction before it, the directions in turn) or static (from the "
                         "static limit, every search at once: for many workers)")
    dy.add_argument("--compare", nargs="+", default=None, metavar="DIR",
                    help="run nothing: draw the controllers of these finished dynamic analyses "
                         "(directories or capability.json files, made under the same settings) "
                         "on one polar plot, intact and worst failure, into --out (default "
                         "results/capability-compare)")
    r = p.add_argument_group("running")
    for flag, kw in RUNNING_OPTIONS:
        r.add_argument(flag, **kw)

def capability_config(args) -> CapabilityConfig:
    """The :class:`CapabilityConfig` of the parsed options (raises ``ValueError`` or
    :class:`~sim.cli.options.UsageError` for a bad combination)."""
    if args.directions is not None:
        directions = args.directions
    elif args.direction_step is not None:
        directions = directions_from_step(args.direction_step)
    else:
        directions = QUICK_DIRECTIONS if args.quick else DEFAULT_DIRECTIONS
    controllers = tuple(dict.fromkeys(n for group in args.controller for n in group))
    if controllers and not args.dynamic:
        raise UsageError("--controller is only used with --dynamic; add --dynamic")
    if args.dynamic and not controllers:
        controllers = (DEFAULT_DYNAMIC_CONTROLLER,)
    duration = args.duration if args.duration is not None else (
        QUICK_DURATION_S if args.quick else DEFAULT_DURATION_S)
    settling = args.settling_time if args.settling_time is not None else (
        QUICK_SETTLING_TIME_S if args.quick else DEFAULT_SETTLING_TIME_S)
    return CapabilityConfig(
        directions_deg=tuple(directions), relation_file=args.relation,
        current_speed_m_s=args.current, utilisation_limit=args.utilisation,
        thrust_loss=args.thrust_loss,
        wave_spectrum=args.wave_spectrum, dynamic=args.dynamic, controllers=controllers,
        footprint_radius_m=args.footprint_radius, heading_tolerance_deg=args.heading_tolerance,
        settling_time_s=settling, duration_s=duration, seed0=args.seed, seeds=args.seeds,
        seed_pass_fraction=args.seed_pass_fraction,
        convention=args.convention,
        cases=CASES if args.cases is None else args.cases, failure_mode=args.failure,
        search_start=args.search_start)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"vereniki: warning: {message}", file=sys.stderr)


def cmd_compare(args) -> int:
    """``--compare``: the stored analyses' controllers on one polar plot; nothing runs."""
    given = [f for f in ("--dynamic", "--controller", "--resume", "--quick") if getattr(
        args, f[2:].replace("-", "_"))]
    if given:
        raise UsageError(f"--compare draws finished analyses and runs nothing; drop {given[0]}")
    comparison = stored_comparison(args.compare)    # every file is read before --out is made
    out = prepare_out(Path(args.out) if args.out else Path("results") / "capability-compare",
                      "--out")
    files = write_comparison(comparison, out, convention=args.convention)
    for name, numbers in comparison.dnv_numbers.items():
        print(f"{name}: {dnv_label(numbers, level=None)} (dynamic; A, B intact, C, D worst single "
              f"failure) from {comparison.sources[name]}")
    print("  figures: " + ", ".join(str(p) for p in files.values()))
    return 0


def cmd_capability(args) -> int:
    """Static (and with ``--dynamic`` dynamic) capability: ``capability.md``,
    ``capability.json`` and ``figures/`` (exit 1 if the results had to go elsewhere); with
    ``--compare`` only the comparison of stored analyses (:func:`cmd_compare`)."""
    if args.compare is not None:
        return cmd_compare(args)
    cfg = capability_config(args)
    relation = cfg.relation()                        # a malformed file fails before any work
    if args.dask is not None and cfg.dynamic:         # ... and so does an unreachable scheduler
        check_scheduler(args.dask)
    out = prepare_out(Path(args.out) if args.out else Path("results") / (
        "capability-quick" if args.quick else "capability"), "--out")

    def print_static(static, entry, reused) -> None:     # before any dynamic run starts
        print(f"static capability, {len(cfg.directions_deg)} directions, utilisation "
              f"{cfg.utilisation_limit:g}, thrust loss {cfg.thrust_loss:g}, "
              f"{relation.current_label()}"
              + (" (reused)" if reused else f" ({static.cpu_time_s:.1f} s CPU)") + ":")
        print(f"  {dnv_label(entry['dnv_numbers'])} (A, B intact: within +-30 deg of the bow, "
              "all round; C, D: the worst single failure)")
        for line in summary_lines(entry):
            print(" ", line.replace("**", ""))
        sys.stdout.flush()

    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        warnings.simplefilter("always", UserWarning)
        result = run_capability(cfg, out, jobs=args.jobs, dask=args.dask, resume=args.resume,
                                progress=not args.quiet, command="capability",
                                argv=sys.argv[1:] if sys.argv else None, on_static=print_static)
    for ctrl, entry in result.document.get("dynamic", {}).items():
        print(f"dynamic capability, {ctrl}: {len(entry['runs'])} runs ({entry['executed_runs']} "
              f"executed, {entry['reused_runs']} reused, {entry['runs_cpu_time_s']:.0f} s CPU "
              f"in the runs, {entry['wall_time_s']:.0f} s wall"
              + (f", {entry['unhealthy_runs']} unhealthy" if entry.get("unhealthy_runs") else "")
              + "):")
        for line in summary_lines(entry):
            print(" ", line.replace("**", ""))
        for case, why in entry.get("unavailable", {}).items():
            print(f"  - {case}: not run ({why})")
    print(f"  report: {result.files['markdown']}, data: {result.files['json']}, figures: "
          f"{result.files['polar'].parent}")
    return 0 if result.out_dir == out.resolve() or result.out_dir == out else 1


__all__ = ["DEFAULT_DYNAMIC_CONTROLLER", "capability_config", "capability_options",
           "cmd_capability", "cmd_compare"]
