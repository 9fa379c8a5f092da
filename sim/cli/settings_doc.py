"""What ``vereniki list --settings CONTROLLER`` prints, read from the controller's settings
dataclass (:func:`ocp.registry.config_class`): every ``--set`` name with its default and the
first sentence of its entry in the numpydoc ``Attributes`` section of the class (or of the
section class that holds it), which carries the unit in brackets.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import sys

from model.validation import setting_fields
from ocp.registry import config_class, controller_info

#: A numpydoc entry's head: ``name : type`` or ``a, b : type``.
_HEAD = re.compile(r"^(\w+(?:\s*,\s*\w+)*)\s*:\s*(.+)$")


def _attributes(doc: str) -> dict[str, tuple[str, str]]:
    """``name -> (type, description)`` of the ``Attributes`` section of ``doc``."""
    lines = inspect.cleandoc(doc or "").splitlines()
    out: dict[str, tuple[str, str]] = {}
    try:
        start = next(i for i, ln in enumerate(lines[:-1])
                     if ln.strip() == "Attributes" and set(lines[i + 1].strip()) == {"-"}) + 2
    except StopIteration:
        return out
    names, kind, text = None, "", []
    for ln in lines[start:] + [""]:
        head = _HEAD.match(ln) if ln and not ln[0].isspace() else None
        if head or not ln.strip() or (ln and not ln[0].isspace()):
            if names:
                for n in names:
                    out[n] = (kind, " ".join(text))
            names, text = None, []
            if head:
                names, kind = [n.strip() for n in head.group(1).split(",")], head.group(2).strip()
            elif ln.strip():           # the next section starts
                break
            continue
        if names is not None:
            text.append(ln.strip())
    return out


def _default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def field_docs(cls) -> dict[str, tuple[str, str]]:
    """``name -> (type, description)`` for every documented field of the dataclass ``cls``,
    its bases and the dataclasses its fields hold (the NMPC's sections)."""
    docs: dict[str, tuple[str, str]] = {}
    for base in reversed(cls.__mro__):
        docs.update(_attributes(base.__doc__ or ""))
    names = vars(sys.modules[cls.__module__])
    for f in dataclasses.fields(cls):
        held = names.get(f.type) if isinstance(f.type, str) else f.type
        if isinstance(held, type) and dataclasses.is_dataclass(held):
            docs.update(field_docs(held))
    return docs


def _show(value) -> str:
    """A default as the ``--set`` value that gives it."""
    if isinstance(value, (tuple, list)):
        return ",".join(_show(v) for v in value)
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return str(value)
    try:
        return f"{float(value):.6g}"
    except (TypeError, ValueError):
        return repr(value)


def settings_table(controller: str) -> list[tuple[str, str, str]]:
    """``(name, default, meaning with its unit)`` of every setting of ``controller`` (the
    defaults of its config class, and a variant's fixed settings; a task's shipped tuning may
    set others, as the class's documentation says)."""
    cls = config_class(controller)
    if cls is None:
        raise ValueError(f"--settings {controller!r}: its registration names no settings class")
    docs = field_docs(cls)
    # a variant row (``bs-paper``) fixes some settings of its base controller
    fixed = dict(getattr(controller_info(controller).factory, "fixed", ()))
    rows = []
    for f in setting_fields(cls):
        kind, text = docs.get(f.name, ("", ""))
        meaning = text.rstrip(".") or f"({kind or 'undocumented'})"
        rows.append((f.name, _show(fixed.get(f.name, _default(f))), meaning))
    return rows


def axes_of(controller: str, name: str, size: int) -> str | None:
    """The ``(x, y, psi)``-like order the documentation of setting ``name`` gives its ``size``
    entries, or ``None``."""
    cls = config_class(controller)
    text = field_docs(cls).get(name, ("", ""))[1] if cls is not None else ""
    for group in re.findall(r"\(([^()]+)\)", text):
        if len([p for p in group.split(",") if p.strip()]) == size:
            return f"({group.strip()})"
    return None


#: The library's message for a vector setting of the wrong length.
_ENTRIES = re.compile(r"^(\w+) has \d+ entries; exactly (\d+) are required$")


def with_order(line: str, args) -> str:
    """``line`` with the order of the entries its setting takes (from the field's doc), when
    it is the wrong-length message of a setting of the controller ``args`` configures."""
    m = _ENTRIES.match(line)
    if m is None or args is None:
        return line
    name, size = m.group(1), int(m.group(2))
    a = vars(args)
    ctrls = ([a["controller"]] if isinstance(a.get("controller"), str) else
             ["nmpc"] if a.get("command") == "codegen" else
             [c for c, field, _ in a.get("ctrl_set") or () if field == name])
    for ctrl in ctrls:
        try:
            axes = axes_of(ctrl, name, size)
        except ValueError:
            continue
        if axes:
            return f"{line}, in the order {axes}"
    return line


__all__ = ["axes_of", "field_docs", "settings_table", "with_order"]
