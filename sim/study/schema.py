"""The JSON Schema of ``metrics.json`` (``sim/data/metrics.schema.json``, Draft 2020-12), checked
with the ``jsonschema`` library: the schema, its violations as readable lines, validation."""

from __future__ import annotations

import json
from importlib import resources

import jsonschema

#: The schema's file, shipped with the package (``sim/data``).
SCHEMA_PATH = resources.files("sim.data") / "metrics.schema.json"
SCHEMA_VERSION = 1


def load_schema() -> dict:
    """The JSON Schema of ``metrics.json`` (``sim/data/metrics.schema.json``)."""
    return json.loads(SCHEMA_PATH.read_text())


def _short(text: str, n: int = 200) -> str:
    return text if len(text) <= n else text[:n - 3] + "..."


def schema_errors(instance, schema: dict | None = None) -> list[str]:
    """Every violation of ``schema`` (default :func:`load_schema`) by ``instance``, as
    ``"<json path>: <what>"`` strings; empty when valid.

    A failed ``oneOf``/``anyOf`` also names the closest alternative's first violation.
    """
    schema = load_schema() if schema is None else schema
    out = []
    for e in jsonschema.Draft202012Validator(schema).iter_errors(instance):
        text = f"{e.json_path}: {_short(e.message)}"
        if e.context:
            best = jsonschema.exceptions.best_match(e.context)
            text += f" — closest fails: {best.json_path}: {_short(best.message)}"
        out.append(text)
    return out


def validate(instance, schema: dict | None = None) -> None:
    """Raise ``ValueError`` listing (up to 5) violations of the schema."""
    errs = schema_errors(instance, schema)
    if errs:
        raise ValueError(f"metrics do not follow {SCHEMA_PATH.name}: " + "; ".join(errs[:5]))


__all__ = ["SCHEMA_PATH", "SCHEMA_VERSION", "load_schema", "schema_errors", "validate"]
