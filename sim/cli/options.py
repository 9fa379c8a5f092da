"""The options of every ``vereniki`` command, and their translation into library arguments,
each option once: :func:`environment_choice` (``--calm``, ``--current``, the sea's options,
``--environment``, ``--env-set``), :func:`run_settings` (``run``'s controller options) and
:func:`sim.cli.campaign.campaign_config` (the study commands).

Every error a user can cause ends with exit code 2 and one line saying what is wrong and what is
allowed: option types raise :class:`argparse.ArgumentTypeError`, contradictions
:class:`UsageError`, values the library rejects ``ValueError``, and a failing C compile one of
:data:`sim.cli.campaign.CODEGEN_ERRORS`; :func:`error_line` is the line printed.

This module loads nothing of the model: the ranges come from :mod:`sim.limits`, and a help text
that lists the library's names (controllers, tasks, regimes) is a function called only when the
help is shown (:mod:`sim.cli.lazy`).
"""

from __future__ import annotations

import argparse
import math

from ..limits import DASK_TIMEOUT_MAX, MASS_FACTOR_RANGE, MAX_SEEDS, T_FINAL_MAX
from .errors import Parser, UsageError, error_line
from .lazy import load


def _names(target: str) -> str:
    """The names of the table ``"module:attribute"`` (a dict, a tuple or a function that
    returns one) as a comma list, for a help text."""
    table = load(target)
    return ", ".join(table() if callable(table) else table)


# -- option types ----------------------------------------------------------------------------

def _float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def _float_in(low: float, high: float, unit: str = "", low_open: bool = False):
    """An argparse type: a finite number in [low, high] (``(low, high]`` if ``low_open``)."""
    def parse(text: str) -> float:
        v = _float(text)
        if (v <= low if low_open else v < low) or v > high:
            raise argparse.ArgumentTypeError(
                f"{text} is outside the allowed range {'(' if low_open else '['}{low:g}, "
                f"{high:g}]{unit}")
        return v
    return parse


_t_final = _float_in(0.0, T_FINAL_MAX, " s", low_open=True)


def _setting(text: str):
    """``KEY=VALUE`` with VALUE a number, a comma list of numbers, a boolean word or a string."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"--set {text!r}: expected KEY=VALUE")
    try:
        return key.strip(), load("ocp.interface:parse_setting_value")(raw)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--set {key.strip()}: {exc}") from None


def _ctrl_setting(text: str):
    """``CONTROLLER.KEY=VALUE``."""
    key, value = _setting(text)
    ctrl, dot, field = key.partition(".")
    if not dot or not ctrl or not field:
        raise argparse.ArgumentTypeError(f"--set {text!r}: expected CONTROLLER.KEY=VALUE")
    return ctrl, field, value


def _int_at_least(low: int, high: int | None = None):
    """An argparse type: an integer >= ``low`` (and <= ``high``)."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < low or (high is not None and v > high):
            allowed = f">= {low}" if high is None else f"in [{low}, {high}]"
            raise argparse.ArgumentTypeError(f"{v} is not allowed; it must be an integer "
                                             f"{allowed}")
        return v
    return parse


_positive_int = _int_at_least(1)
_nonneg_int = _int_at_least(0)
#: ``--seeds`` of every command that takes it (the studies, ``capability --dynamic``).
seed_count = _int_at_least(1, MAX_SEEDS)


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


def _choice_list(allowed: tuple, what: str):
    """An argparse type: a comma list of names out of ``allowed`` (in the order given)."""
    def parse(text: str) -> tuple:
        names = tuple(dict.fromkeys(n.strip().lower() for n in text.split(",") if n.strip()))
        bad = [n for n in names if n not in allowed]
        if not names or bad:
            raise argparse.ArgumentTypeError(f"{(bad or [text])[0]!r} is not a {what}; choose a "
                                             f"comma list of {', '.join(allowed)}")
        return names
    return parse


#: ``run --format``: what is written besides ``.json`` and ``.npz`` (always written).
RUN_FORMATS = ("json", "npz", "csv")
#: ``run --figure-format``: the run figures' formats (:func:`sim.io.save_figure`).
FIGURE_FORMATS = ("png", "pdf", "svg")


def _dask_seconds(text: str) -> float:
    """A Dask timeout: seconds in (0, DASK_TIMEOUT_MAX]."""
    v = _float(text)
    if not 0.0 < v <= DASK_TIMEOUT_MAX:
        raise argparse.ArgumentTypeError(f"{v:g} s is not allowed; it must be in "
                                         f"(0, {DASK_TIMEOUT_MAX:g}] s")
    return v


# -- option builders ---------------------------------------------------------------------------

def _task_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--task", default="A",
                   help=lambda: f"task: {_names('sim.tasks:TASKS')} (default A; any case)")


def sea_options(p: argparse.ArgumentParser, with_sensor: bool = True) -> None:
    """The realistic sea of :class:`sim.environment.SeaEnvironment` (every disturbance pushes
    against the task), calm water or a constant current, the seed and the sensor."""
    p.add_argument("--seed", type=_nonneg_int, default=0, metavar="N",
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


def run_options(p: argparse.ArgumentParser) -> None:
    """``vereniki run``."""
    _task_option(p)
    p.add_argument("--mass-factor", type=_float_in(*MASS_FACTOR_RANGE), default=1.0,
                   help=f"plant mass and inertia times F, {MASS_FACTOR_RANGE[0]:g} to "
                        f"{MASS_FACTOR_RANGE[1]:g}; the controllers keep the nominal model")
    sea_options(p)
    p.add_argument("--t-final", type=_t_final, default=None, metavar="SECONDS",
                   help="simulated duration, at most a day (default the task's 600 s)")
    p.add_argument("--power-curve", default=None, metavar="CSV",
                   help="thrust->power curve for the energy E (default the shipped one)")
    p.add_argument("--fail-jet", default=None, metavar="JET",
                   help="jet A, B or C fails (its thrust held at J_min); the controller "
                        "re-allocates (the NMPC, or allocation=qp)")
    p.add_argument("--fail-at", type=_float_in(0.0, T_FINAL_MAX, " s"), default=0.0,
                   metavar="SECONDS",
                   help="time of the --fail-jet failure (default 0: failed from the start; "
                        "later: the transient's metrics)")
    p.add_argument("--detect-after", type=_float_in(0.0, 3600.0, " s"), default=1.0,
                   metavar="SECONDS",
                   help="delay from the failure to the controller being told (default 1 s)")
    p.add_argument("--out", default=None, metavar="DIR", help="output directory")
    p.add_argument("--controller", default="mbpid",
                   help=lambda: "controller: "
                   + ", ".join(sorted(load("ocp.registry:available_controllers")())))
    p.add_argument("--no-parasitic", action="store_true",
                   help="switch the parasitic-thrust reduction of eq. (11) off")
    p.add_argument("--set", type=_setting, action="append", default=[], metavar="KEY=VALUE",
                   help="override a field of the controller's config (repeatable)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--name", default=None, metavar="STEM",
                   help="file stem of the results (default task<T>_<controller>_s<seed>_<hash "
                        "of the other choices>)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace results of the same stem (otherwise refused, exit 2)")
    p.add_argument("--format", type=_choice_list(RUN_FORMATS, "result format"),
                   default=("json", "npz"), metavar="LIST",
                   help="csv adds <stem>.csv (the time series, a unit per column) to the .json "
                        "and .npz always written")
    p.add_argument("--figure-format", type=_choice_list(FIGURE_FORMATS, "figure format"),
                   default=("png",), metavar="LIST",
                   help="comma list of the figures' formats: png, pdf, svg (default png)")
    p.add_argument("--quiet", action="store_true", help="no progress")
    p.add_argument("--allocation", default=None, choices=("pinv", "qp"),
                   help="thrust allocation of an allocation-based controller: pinv "
                        "(pseudo-inverse, eqs. 9-11) or qp (OSQP); default the controller's")


def list_options(p: argparse.ArgumentParser) -> None:
    """``vereniki list``."""
    p.add_argument("--settings", default=None, metavar="CONTROLLER",
                   help="every setting of CONTROLLER's config (--set KEY=VALUE) with its "
                        "default, unit and meaning")


def disturbances_options(p: argparse.ArgumentParser) -> None:
    """``vereniki disturbances``."""
    _task_option(p)
    sea_options(p, with_sensor=False)
    p.add_argument("--duration", type=_float, default=600.0, metavar="SECONDS",
                   help="length of the sample (default 600 s)")
    p.add_argument("--out", default=None, metavar="DIR", help="output directory (default results)")


def codegen_options(p: argparse.ArgumentParser) -> None:
    """``vereniki codegen``: --set configures the NMPC as ``run --controller nmpc --set ...``
    does (same config -> same cache entry)."""
    p.add_argument("--solver", default=None, choices=("sqp", "fatrop", "ipopt"),
                   help="one solver (default: every solver the NMPC uses, main and cold start)")
    p.add_argument("--flags", default=None, metavar='"FLAGS"',
                   help='compiler flags as one string, e.g. --flags="-O3 -march=native" '
                        "(default the config's compile_flags, else -O2)")
    p.add_argument("--force", action="store_true", help="rebuild even if cached")
    p.add_argument("--set", type=_setting, action="append", default=[], metavar="KEY=VALUE",
                   help="override a field of the NMPC's config (repeatable)")


def export_options(p: argparse.ArgumentParser) -> None:
    """``vereniki export``: --set configures the NMPC as ``run --controller nmpc --set ...``
    does, ``mode=rti`` unless given (the exported mode)."""
    p.add_argument("--controller", default="nmpc", choices=("nmpc",),
                   help="the controller to export (default nmpc, in mode=rti)")
    p.add_argument("--out", required=True, metavar="DIR", help="the C project's directory")
    p.add_argument("--set", type=_setting, action="append", default=[], metavar="KEY=VALUE",
                   help="override a field of the NMPC's config (repeatable)")
    p.add_argument("--verify", action="store_true",
                   help="build it, replay a recorded Python run of Tasks A and B (sea, GPS, "
                        "faults injected) and require the same commands and statuses")
    p.add_argument("--t-final", type=_t_final, default=600.0, metavar="SECONDS",
                   help="with --verify: the recorded runs' duration (default 600 s)")
    p.add_argument("--seed", type=_nonneg_int, default=0, help="with --verify: the sea's seed")


def campaign_options(p: argparse.ArgumentParser, studies: str) -> None:
    """The study commands (``compare``, ``parasitic``, ``robustness``, ``reproduce``)."""
    p.add_argument("--task", default="all", help="task: A, B or all (default all)")
    p.add_argument("--controllers", type=_name_list, default=None, metavar="LIST",
                   help=lambda: "comma list of controllers, the table rows (default "
                                f"{_names('sim.study:PAPER_CONTROLLERS').replace(', ', ',')})")
    p.add_argument("--extra-controllers", type=_name_list, default=(), metavar="LIST",
                   help="further rows, e.g. lmpc+qp,lmpc-constrained")
    p.add_argument("--seeds", type=seed_count, default=None, metavar="N",
                   help=lambda: "disturbance seeds per scenario, in [1, "
                                f"{MAX_SEEDS}]: mean ± std, the share ending in the target and "
                                "each conclusion judged per seed (default "
                                f"{load('sim.study:FULL').seeds} for reproduce, 1 for the "
                                "others and --quick)")
    p.add_argument("--seed", type=_nonneg_int, default=0, help="first seed (default 0)")
    p.add_argument("--t-final", type=_t_final, default=None, metavar="SECONDS",
                   help="duration of every run, at most a day (default the tasks' 600 s)")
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
    p.add_argument("--dask-timeout", type=_dask_seconds, default=None, metavar="SECONDS",
                   help=lambda: "give up reaching the Dask scheduler after this (default "
                                f"{load('sim.study.engine.executors:DaskTimeouts').connect:g} s)")
    p.add_argument("--dask-worker-timeout", type=_dask_seconds, default=None, metavar="SECONDS",
                   help=lambda: "give up when the Dask scheduler has no worker for this long "
                                f"(default {load('sim.study.engine.executors:DaskTimeouts').workers:g} s)")
    p.add_argument("--resume", action="store_true",
                   help="reuse the finished runs found in the output directory")
    p.add_argument("--retry-failed", action="store_true",
                   help="with --resume, run the failed runs again")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default results/<command>)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    if studies == "parasitic":
        p.add_argument("--study", action="store_true",
                       help="also run the parasitic-thrust study: the regimes in which the jets "
                            "keep turning (filter cutoff, sea state, aggressiveness, the paper's "
                            "unit-weight BS, force-reversing manoeuvres)")
        p.add_argument("--regimes", type=_name_list, default=None, metavar="LIST",
                       help=lambda: "with --study: comma list of its regimes (default all: "
                                    f"{_names('sim.study.parasitic.study:REGIMES')})")
    if studies in ("all", "parasitic"):
        p.add_argument("--quick", action="store_true",
                       help="shorter runs (T = 300 s), one seed, mass +0/50/90 %%, the parasitic "
                            "study reduced to three regimes of 60 s runs (a smoke run)")
        p.add_argument("--no-match", action="store_true",
                       help="keep the shipped tunings in Task B (no same-d_max matching)")


# -- translation into library arguments ------------------------------------------------------------

def environment_choice(args, default: str | None) -> tuple[str | None, dict]:
    """The environment options as :func:`sim.environment.make_environment`'s kind and settings.

    ``--calm`` is calm water, or with ``--current S`` a constant current S alone; otherwise
    ``--current`` is the realistic sea's mean current (or the speed of ``--environment
    current``), and ``--hs``, ``--tp``, ``--wind``, ``--frozen`` set the sea. ``default`` is the
    kind when no option names one (``None``: the campaign's default).
    """
    a = vars(args)
    kind, settings = a.get("environment"), dict(a.get("env_set") or ())
    sea_options_given = (("--hs", "hs", a.get("hs")), ("--tp", "tp", a.get("tp")),
                         ("--wind", "wind_speed", a.get("wind")),
                         ("--frozen", "frozen", a.get("frozen") or None))
    current = a.get("current")
    if a.get("calm"):
        given = [opt for opt, _, v in sea_options_given if v is not None]
        if given:
            raise UsageError(f"{given[0]} does not go with --calm (calm water has no waves or wind)")
        if kind not in (None, "calm", "current"):
            raise UsageError(f"--calm and --environment {kind} contradict each other")
        if current is None:
            return "calm", settings
        settings["speed"] = current
        return "current", settings
    if current is not None:
        if kind in (None, "sea"):
            kind, settings["current_speed"] = "sea", current
        elif kind == "current":
            settings["speed"] = current
        else:
            raise UsageError(f"--current and --environment {kind} contradict each other")
    settings.update({key: v for _, key, v in sea_options_given if v is not None})
    return (kind if kind is not None else default), settings


def run_settings(args) -> dict:
    """``run``'s controller options (``--set``, ``--no-parasitic``, ``--allocation``) as
    controller settings."""
    settings = dict(args.set)
    if args.no_parasitic:
        settings["parasitic"] = False
    if args.allocation is not None:
        settings["allocation"] = args.allocation
    return settings


def dask_timeouts(args):
    """``--dask-timeout`` and ``--dask-worker-timeout`` as a
    :class:`~sim.study.engine.executors.DaskTimeouts` (its defaults for those not given)."""
    given = {"connect": args.dask_timeout, "workers": args.dask_worker_timeout}
    return load("sim.study.engine.executors:DaskTimeouts")(
        **{k: v for k, v in given.items() if v is not None})


__all__ = ["Parser", "UsageError", "campaign_options", "codegen_options", "dask_timeouts",
           "disturbances_options", "environment_choice", "error_line", "export_options",
           "list_options",
           "run_options",
           "run_settings", "sea_options"]
