"""The study commands' options as a :class:`sim.study.CampaignConfig` (:func:`campaign_config`,
every option checked before any run), and the code-generation failures a user causes."""

from __future__ import annotations

import dataclasses

import codegen
from ocp.registry import available_controllers

from ..study import FULL as FULL_PRESET
from ..study import PAPER_CONTROLLERS, PAPER_DMAX_B, QUICK, SINGLE, STUDIES, CampaignConfig
from ..study.engine.store import RunStore
from ..tasks import PAPER_TASKS
from .errors import UsageError, did_you_mean
from .options import environment_choice

#: Code-generation failures a user causes (bad flags, no compiler): one line, exit 2.
CODEGEN_ERRORS = (codegen.CompilationError, codegen.CompilerNotFoundError,
                  codegen.CodegenUnsupportedError)


def campaign_config(args, command: str) -> CampaignConfig:
    """The :class:`sim.study.CampaignConfig` of a study command's options (every option is
    checked here, before any run)."""
    task = args.task if args.task == "all" else next(
        (t for t in PAPER_TASKS if t.lower() == args.task.lower()), args.task)
    tasks = PAPER_TASKS if task == "all" else (task,)
    if task != "all" and task not in PAPER_TASKS:
        raise ValueError(f"task={args.task!r} is not allowed"
                         f"{did_you_mean(args.task, (*PAPER_TASKS, 'all'))}; choose one of "
                         f"{', '.join(PAPER_TASKS)}, all")
    studies = STUDIES if command == "reproduce" else (
        "performance" if command == "compare" else command,)
    if command == "parasitic" and args.study:
        studies += ("parasitic_study",)
    elif getattr(args, "regimes", None) is not None:
        raise UsageError("--regimes needs --study")
    match = args.match_dmax
    if command == "reproduce" and match is None and not args.no_match and "B" in tasks:
        match = PAPER_DMAX_B
    env, env_cfg = environment_choice(args, default=None)
    settings: dict = {}
    for ctrl, field, value in args.ctrl_set:
        settings.setdefault(ctrl, {})[field] = value
    preset = (QUICK if getattr(args, "quick", False) else
              FULL_PRESET if command == "reproduce" else SINGLE)
    regimes = getattr(args, "regimes", None)
    study = (None if regimes is None
             else dataclasses.replace(preset.parasitic_study, regimes=regimes))
    size = preset.settings(seeds=args.seeds, t_final=args.t_final,
                           mass_increases=getattr(args, "mass_increases", None),
                           parasitic_study=study)
    controllers = PAPER_CONTROLLERS if args.controllers is None else args.controllers
    return CampaignConfig(studies=studies, tasks=tasks, controllers=controllers,
                          extra_controllers=args.extra_controllers, seed0=args.seed,
                          match_dmax=match, environment=env, environment_config=env_cfg,
                          sensor=args.sensor, settings=settings, **size)


def recorded_controllers(out) -> set:
    """The controllers of the runs recorded under ``out`` (a campaign to resume)."""
    return {(r.get("spec") or {}).get("controller") for r in RunStore(out).records()}


def check_controller_names(cfg: CampaignConfig, out, resume: bool) -> None:
    """Every row's controller is registered: ``ValueError`` with a suggestion otherwise. With
    ``resume``, a controller of the campaign recorded in ``out`` that this installation lacks
    is accepted (the campaign reports it as unavailable and warns, naming it); a name that is
    neither registered nor recorded is refused."""
    known = available_controllers()
    recorded = recorded_controllers(out) if resume else set()
    for name in cfg.row_names:
        if name not in known and name not in recorded:
            raise ValueError(f"--controllers {name!r} is not known"
                             f"{did_you_mean(name, [*known, *sorted(recorded - {None})])}; "
                             "choose one of "
                             f"{', '.join(sorted(known))}")


__all__ = ["CODEGEN_ERRORS", "campaign_config", "check_controller_names", "recorded_controllers"]
