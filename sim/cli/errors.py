"""How the ``vereniki`` command says what is wrong: one line ``vereniki: error: ...``, exit code
2, with a suggestion for a mistyped name (``did you mean ...?``) and the flag the user typed
rather than the library's field. Imports nothing of the model, so that an option error is
reported before any of it loads.
"""

from __future__ import annotations

import argparse
import copy
import difflib
import re
import sys


class UsageError(Exception):
    """A user error: printed as one line, exit code 2."""


def did_you_mean(word: str, choices) -> str:
    """``" (did you mean X?)"`` for the closest of ``choices`` to ``word`` (any case), else
    ``""``."""
    names = [str(c) for c in choices]
    lower = {n.lower(): n for n in names}
    close = difflib.get_close_matches(str(word).lower(), list(lower), n=1, cutoff=0.6)
    return f" (did you mean {lower[close[0]]}?)" if close else ""


def _codegen_errors() -> tuple:
    """The code-generation failures a user causes (bad flags, no compiler), once ``codegen`` is
    loaded (before, none can have been raised)."""
    cg = sys.modules.get("codegen")
    if cg is None:
        return ()
    return (cg.CompilationError, cg.CompilerNotFoundError, cg.CodegenUnsupportedError)


def user_errors() -> tuple:
    """The exception types that are a user's error: one line and exit 2."""
    return (UsageError, ValueError, *_codegen_errors())


def _compiler_message(exc) -> str:
    """The first line of the compiler's stderr that says what is wrong."""
    text = str(exc)
    tail = text.split("stderr:", 1)[1] if "stderr:" in text else text
    lines = [ln.strip() for ln in tail.splitlines() if ln.strip()]
    for ln in lines:
        if "error" in ln.lower():
            return ln
    return lines[0] if lines else text.splitlines()[0]


def error_line(exc: BaseException) -> str:
    """The one line ``vereniki: error: ...`` says for an expected failure."""
    cg = sys.modules.get("codegen")
    if cg is not None and isinstance(exc, cg.CompilationError):
        return f"C compiler failed: {_compiler_message(exc)}"
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def with_flags(message: str, flags: dict[str, str]) -> str:
    """``message`` with each library field of ``flags`` (field -> flag) written as the flag the
    user typed: ``current_speed_m_s=1 is not allowed`` -> ``--current 1 is not allowed``."""
    for field in sorted(flags, key=len, reverse=True):
        message = re.sub(rf"(?<![\w.-]){re.escape(field)}=", flags[field] + " ", message)
        if "_" in field:          # a distinctive name: also where the message says it bare
            message = re.sub(rf"(?<![\w.-]){re.escape(field)}\b", flags[field], message)
    return message


class HelpFormatter(argparse.HelpFormatter):
    """Help text that may be a function: called only when the help is shown (a text that needs
    the library, such as the list of controllers, loads it then and not for every command)."""

    def _format_action(self, action):
        if callable(action.help):
            action = copy.copy(action)
            action.help = action.help()
        return super()._format_action(action)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage dump) with a suggestion for a
    mistyped command, option or choice."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise UsageError(message)

    def _check_value(self, action, value):
        if action.choices is not None and value not in action.choices:
            choices = list(action.choices)
            raise argparse.ArgumentError(
                action, f"{value!r} is not known{did_you_mean(value, choices)}; choose one of "
                        f"{', '.join(map(str, choices))}")

    def parse_args(self, args=None, namespace=None):
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            self.error(self._unrecognized(ns, extras))
        return ns

    def _unrecognized(self, ns, extras) -> str:
        parser = self
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                parser = action.choices.get(getattr(ns, action.dest, None), self)
        options = [s for a in parser._actions for s in a.option_strings]
        for token in extras:
            if token.startswith("-"):
                name = token.split("=", 1)[0]
                return f"unrecognized option {name}{did_you_mean(name, options)}"
        return f"unrecognized argument {extras[0]!r}"




#: The library's field behind each flag: (field, flag, the option's ``dest``). A message about
#: the field is written with the flag when the user gave that option.
FIELD_FLAGS = (
    ("task", "--task", "task"), ("sensor", "--sensor", "sensor"),
    ("environment", "--environment", "environment"),
    ("controller", "--controller", "controller"), ("controller", "--settings", "settings"),
    ("t_final", "--t-final", "t_final"), ("mass_factor", "--mass-factor", "mass_factor"),
    ("power_curve", "--power-curve", "power_curve"), ("match_dmax", "--match-dmax", "match_dmax"),
    ("mass_increases", "--mass-increases", "mass_increases"), ("seeds", "--seeds", "seeds"),
    ("current_speed", "--current", "current"), ("speed", "--current", "current"),
    ("current", "--current", "current"),
    ("hs", "--hs", "hs"), ("tp", "--tp", "tp"), ("wind_speed", "--wind", "wind"),
    ("dask timeout connect", "--dask-timeout", "dask_timeout"),
    ("dask timeout workers", "--dask-worker-timeout", "dask_worker_timeout"),
    ("dask", "--dask", "dask"), ("jobs", "--jobs", "jobs"),
    # capability (CapabilityConfig)
    ("directions_deg", "--directions", "directions"),
    ("direction_step_deg", "--direction-step", "direction_step"),
    ("current_speed_m_s", "--current", "current"),
    ("utilisation_limit", "--utilisation", "utilisation"),
    ("thrust_loss", "--thrust-loss", "thrust_loss"),
    ("wave_spectrum", "--wave-spectrum", "wave_spectrum"),
    ("relation_file", "--relation", "relation"),
    ("footprint_radius_m", "--footprint-radius", "footprint_radius"),
    ("heading_tolerance_deg", "--heading-tolerance", "heading_tolerance"),
    ("settling_time_s", "--settling-time", "settling_time"),
    ("duration_s", "--duration", "duration"), ("seed0", "--seed", "seed"),
    ("cases", "--cases", "cases"), ("failure_mode", "--failure", "failure"),
    ("search_start", "--search-start", "search_start"),
)


def given_flags(args) -> dict[str, str]:
    """Field -> flag of :data:`FIELD_FLAGS` for the options ``args`` gave (``None``: none)."""
    if args is None:
        return {}
    a = vars(args)
    return {field: flag for field, flag, dest in FIELD_FLAGS
            if a.get(dest) is not None and a.get(dest) is not False}


__all__ = ["FIELD_FLAGS", "HelpFormatter", "Parser", "UsageError", "did_you_mean", "error_line",
           "given_flags", "user_errors", "with_flags"]
