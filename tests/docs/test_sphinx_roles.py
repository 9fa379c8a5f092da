"""The API pages' griffe extension turns the docstrings' Sphinx roles into inline code."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _module():
    spec = importlib.util.spec_from_file_location("sphinx_roles", ROOT / "docs" / "hooks" / "sphinx_roles.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_roles_become_inline_code():
    plain = _module().plain
    assert plain("A :class:`sim.tasks.Task` or :func:`~sim.simulate.simulate`.") == \
        "A `sim.tasks.Task` or `simulate`."
    assert plain(":py:meth:`Plant.period` and :mod:`sim.io`") == "`Plant.period` and `sim.io`"
    assert plain("no role: `x` and :math:`y`") == "no role: `x` and :math:`y`"
