"""Griffe extension for the API pages: the docstrings' Sphinx roles (``:class:`X```,
``:func:`~a.b.c```, ...) as inline code, since mkdocstrings renders numpydoc but not reST roles.

``~`` keeps the last dotted part, as Sphinx shows it. Listed under the mkdocstrings handler's
``extensions`` in ``mkdocs.yml``.
"""

from __future__ import annotations

import re

import griffe

#: ``:role:`target``` with an optional leading ``~``.
ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|data|obj|exc|const|ref):`(~?)([^`]+)`")


def plain(text: str) -> str:
    """``text`` with every Sphinx role as inline code."""
    def repl(m: re.Match) -> str:
        target = m.group(2)
        return f"`{target.rsplit('.', 1)[-1] if m.group(1) else target}`"
    return ROLE.sub(repl, text)


class SphinxRoles(griffe.Extension):
    """Rewrites the roles in every object's docstring as it is loaded."""

    def on_instance(self, *, obj, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = plain(obj.docstring.value)
