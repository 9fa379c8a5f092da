"""The ``vereniki`` command line: one table of subcommands, :data:`COMMANDS` (name -> help,
options builder, handler). The options are in :mod:`sim.cli.options` (with their translation
into library arguments), the handlers in :mod:`sim.cli.commands` and :mod:`sim.cli.capability`.

The table names its builders and handlers as ``"module:function"`` (:class:`sim.cli.lazy.Lazy`):
``vereniki --help``, ``--version`` and an option error load nothing of the model, and only the
chosen command's options are built. Every error a user can cause (unknown task or controller, a
non-numeric option, a non-physical value) ends with exit code 2 and one line saying what is
wrong and what is allowed, with a suggestion for a mistyped name.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from .errors import Parser, UsageError, did_you_mean, error_line, given_flags, user_errors, with_flags
from .lazy import Lazy, load
from .outdir import discard_created, keep_created
from .version import VersionAction

EXIT_USAGE = 2


@dataclass(frozen=True)
class Command:
    """One subcommand.

    Attributes
    ----------
    help : str
        One line for ``vereniki --help``.
    options : callable or None
        Adds the command's options to its parser.
    handler : callable
        ``handler(args) -> exit code``.
    """

    help: str
    options: Callable[[argparse.ArgumentParser], None] | None
    handler: Callable[[argparse.Namespace], int]


_CAMPAIGN_OPTIONS = Lazy("sim.cli.options:campaign_options")
_CAMPAIGN = Lazy("sim.cli.commands:cmd_campaign")

COMMANDS: dict[str, Command] = {
    "run": Command("simulate one task with one controller", Lazy("sim.cli.options:run_options"),
                   Lazy("sim.cli.commands:cmd_run")),
    "list": Command("list tasks and controllers (--settings NAME: a controller's settings)",
                    Lazy("sim.cli.options:list_options"), Lazy("sim.cli.commands:cmd_list")),
    "disturbances": Command("plot a sample of the sea's forces on the platform at rest (Fig. 3)",
                            Lazy("sim.cli.options:disturbances_options"),
                            Lazy("sim.cli.commands:cmd_disturbances")),
    "codegen": Command("generate, compile and cache the NMPC's solver (C)",
                       Lazy("sim.cli.options:codegen_options"), Lazy("sim.cli.commands:cmd_codegen")),
    "export": Command("write the NMPC as a standalone C library (--verify: against Python)",
                      Lazy("sim.cli.options:export_options"), Lazy("sim.cli.export:cmd_export")),
    "compare": Command("all controllers on the same seeded sea (Tables V/XV)",
                       partial(_CAMPAIGN_OPTIONS, studies="performance"), _CAMPAIGN),
    "parasitic": Command("parasitic-thrust reduction on/off (Tables VI/XVI)",
                         partial(_CAMPAIGN_OPTIONS, studies="parasitic"), _CAMPAIGN),
    "robustness": Command("plant mass +0..90 %% (Tables VII-IX/XVII-XIX)",
                          partial(_CAMPAIGN_OPTIONS, studies="robustness"), _CAMPAIGN),
    "reproduce": Command("the paper's whole evaluation: report.md, metrics.json",
                         partial(_CAMPAIGN_OPTIONS, studies="all"), _CAMPAIGN),
    "capability": Command("DP capability: polar plots, intact and single jet failures",
                          Lazy("sim.cli.capability:capability_options"),
                          Lazy("sim.cli.capability:cmd_capability")),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command in :data:`COMMANDS`, or with ``command`` the parser whose
    subcommand ``command`` alone has its options (what :func:`main` parses with)."""
    parser = Parser(prog="vereniki", description="Dynamic positioning test bench for Vereniki.")
    parser.add_argument("--version", action=VersionAction)
    sub = parser.add_subparsers(dest="command", parser_class=Parser)
    for name, cmd in COMMANDS.items():
        p = sub.add_parser(name, help=cmd.help)
        if cmd.options is not None and command in (None, name):
            cmd.options(p)
    return parser


def _command_of(argv: list[str]) -> str | None:
    """The subcommand ``argv`` names (its first word: ``vereniki`` itself has only flags)."""
    word = next((a for a in argv if not a.startswith("-")), None)
    return word if word in COMMANDS else None


def main(argv=None) -> int:
    """Run ``vereniki ARGV``; the exit code (2 for a user error, 130 on Ctrl-C)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = None
    try:
        try:
            args = build_parser(_command_of(argv) or "").parse_args(argv)
            if args.command is None:
                raise UsageError(f"a command is required; choose one of {', '.join(COMMANDS)}")
            return COMMANDS[args.command].handler(args)
        except BaseException:
            discard_created()       # a failed command leaves no empty --out behind
            raise
        finally:
            keep_created()
    except KeyboardInterrupt:
        print("vereniki: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # `vereniki ... | head`: the reader left; silence the flush at exit, no traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except Exception as exc:
        if not isinstance(exc, user_errors()):
            raise
        line = with_flags(error_line(exc), given_flags(args))
        if " entries; exactly " in line:      # a vector setting: say its order
            line = load("sim.cli.settings_doc:with_order")(line, args)
        print(f"vereniki: error: {line}", file=sys.stderr)
        return EXIT_USAGE


#: Names that load their module on first use (the library behind them is heavy).
_LAZY = {"CODEGEN_ERRORS": "sim.cli.campaign:CODEGEN_ERRORS",
         "campaign_config": "sim.cli.campaign:campaign_config"}


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'sim.cli' has no attribute {name!r}")
    return load(_LAZY[name])


__all__ = ["CODEGEN_ERRORS", "COMMANDS", "EXIT_USAGE", "Command", "UsageError", "build_parser",
           "campaign_config", "did_you_mean", "error_line", "main"]
