"""``vereniki --version``: the installed distribution's version, else the source tree's
``pyproject.toml`` (a checkout run with ``python -m sim.cli``)."""

from __future__ import annotations

import argparse
import importlib.metadata
import re
from pathlib import Path

#: The distribution that installs the ``vereniki`` command.
DISTRIBUTION = "vereniki-dp"
PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"


def version() -> str:
    """The version of :data:`DISTRIBUTION`, or ``pyproject.toml``'s, or ``"unknown"``."""
    try:
        return importlib.metadata.version(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        pass
    try:
        text = PYPROJECT.read_text()
    except OSError:
        return "unknown"
    project = text.split("[project]", 1)[-1].split("\n[", 1)[0]
    m = re.search(r'^version\s*=\s*"([^"]+)"', project, re.MULTILINE)
    return m.group(1) if m else "unknown"


class VersionAction(argparse.Action):
    """``--version``: print ``vereniki VERSION`` and exit 0 (looked up only when asked)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="print the version and exit"):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"{parser.prog} {version()}")
        parser.exit()


__all__ = ["DISTRIBUTION", "VersionAction", "version"]
