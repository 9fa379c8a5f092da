"""The controllers of finished dynamic capability analyses on one polar plot, read from their
stored ``capability.json`` files: nothing is run (``vereniki capability --compare DIR ...``).

Each analysis may hold one controller or several (``--controller mbpid,lmpc`` writes them into
one file); :func:`stored_comparison` gathers them. A comparison is only drawn for analyses made
under the same conditions (:data:`COMPARED_SETTINGS`: the relation, the current, the footprint
and run length, the spectrum, the failure mode, the seeds): a controller judged on shorter runs
or another table would look better or worse for a reason that is not the controller. The
directions may differ (the polar plot leaves an uncomputed sector empty). The static curves are
those of the first analysis (the static settings are among those compared, so every analysis has
the same static limits on its directions).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from .figures import DEFAULT_CONVENTION
from .figures_dynamic import plot_comparison
from .relation import IntensityRelation
from .report import curves_from_document
from .result import FAILURES, worst_failure

#: ``settings`` keys of ``capability.json`` that must agree between the analyses compared.
COMPARED_SETTINGS = ("relation", "current_speed_m_s", "current", "utilisation_limit", "thrust_loss",
                     "footprint", "wave_spectrum", "failure_mode", "seed0", "seeds",
                     "seed_pass_fraction")
#: The cases a comparison figure is drawn for (when the analyses hold them), and their files.
COMPARED_CASES = {"intact": "capability_controllers.png",
                  "worst_failure": "capability_controllers_worst_failure.png"}


@dataclass(frozen=True)
class StoredComparison:
    """The controllers of several stored analyses.

    Attributes
    ----------
    static : dict
        Case -> static :class:`~.result.CapabilityCurve` (of the first analysis).
    dynamic : dict
        Controller -> case -> dynamic curve, with ``"worst_failure"`` where a failure ran.
    dnv_numbers : dict
        Controller -> its ``{A, B, C, D}``.
    sources : dict
        Controller -> the ``capability.json`` it was read from.
    relation : IntensityRelation
        The intensity scale (its Beaufort rings on the plot).
    settings : dict
        The first analysis' ``settings``.
    """

    static: dict
    dynamic: dict
    dnv_numbers: dict
    sources: dict
    relation: IntensityRelation
    settings: dict


def document_path(path: str | Path) -> Path:
    """The ``capability.json`` of an analysis directory, or ``path`` itself if it is a file."""
    p = Path(path)
    return p / "capability.json" if p.is_dir() else p


def read_document(path: str | Path) -> dict:
    """The content of an analysis' ``capability.json`` (a directory or the file).

    Raises
    ------
    ValueError
        When the file is missing, is not JSON, or holds no dynamic analysis.
    """
    p = document_path(path)
    try:
        doc = json.loads(p.read_text())
    except OSError as exc:
        raise ValueError(f"compare={str(path)!r}: {p} cannot be read ({exc.strerror or exc}); "
                         "give the directory of a finished capability analysis") from None
    except ValueError as exc:
        raise ValueError(f"compare={str(path)!r}: {p} is not JSON ({exc})") from None
    if not isinstance(doc, dict) or not (doc.get("dynamic") or {}):
        raise ValueError(f"compare={str(path)!r}: {p} holds no dynamic analysis; run "
                         "`vereniki capability --dynamic` into it first")
    return doc


def relation_of(settings: dict) -> IntensityRelation:
    """The intensity scale recorded in a document's ``settings.relation``."""
    return IntensityRelation.from_description(settings["relation"])


def _comparable(key: str, value):
    """A setting as compared: a relation without where its file was read from (the same table
    read from another checkout is the same relation)."""
    if key == "relation" and isinstance(value, dict):
        return {k: v for k, v in value.items() if k != "path"}
    return value


def _differs(key: str, a, b) -> bool:
    return (json.dumps(_comparable(key, a), sort_keys=True)
            != json.dumps(_comparable(key, b), sort_keys=True))


def stored_comparison(paths) -> StoredComparison:
    """Gather the dynamic controllers of the analyses at ``paths`` (directories or files).

    Raises
    ------
    ValueError
        For no path, an unreadable analysis (:func:`read_document`), a setting of
        :data:`COMPARED_SETTINGS` that differs from the first analysis', or a controller found in
        two analyses.
    """
    paths = list(paths)
    if not paths:
        raise ValueError("compare=[] is empty; give at least one analysis directory")
    docs = [(document_path(p), read_document(p)) for p in paths]
    first_path, first = docs[0]
    settings = first.get("settings", {})
    dynamic, dnv, sources = {}, {}, {}
    for path, doc in docs:
        other = doc.get("settings", {})
        for key in COMPARED_SETTINGS:
            if _differs(key, other.get(key), settings.get(key)):
                shown = (f"={other.get(key)!r}, {first_path} {settings.get(key)!r}"
                         if key != "relation" else f" differs from {first_path}'s")
                raise ValueError(f"compare: {path} has settings.{key}{shown}; compare analyses "
                                 "made under the same conditions")
        for name, entry in doc["dynamic"].items():
            if name in sources:
                raise ValueError(f"compare: controller {name!r} is in {sources[name]} and {path}; "
                                 "give each controller's analysis once")
            if not entry.get("cases"):
                continue                      # every case unavailable: nothing to draw
            curves = curves_from_document(doc, name)
            if any(c in curves for c in FAILURES):
                curves["worst_failure"] = worst_failure(curves)[0]
            dynamic[name], dnv[name], sources[name] = curves, entry.get("dnv_numbers", {}), path
    if not dynamic:
        raise ValueError(f"compare: none of {', '.join(str(p) for p, _ in docs)} has a dynamic "
                         "case that ran")
    static = curves_from_document(first, "static")
    if "worst_failure" in first.get("static", {}):
        static["worst_failure"] = worst_failure(static)[0]
    return StoredComparison(static, dynamic, dnv, sources, relation_of(settings), settings)


def write_comparison(comparison: StoredComparison, out_dir: str | Path, *,
                     convention: str = DEFAULT_CONVENTION) -> dict:
    """The comparison figures under ``out_dir/figures`` (:data:`COMPARED_CASES` that some
    controller ran): case -> path."""
    figs = Path(out_dir) / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    out = {}
    for case, name in COMPARED_CASES.items():
        if any(case in curves for curves in comparison.dynamic.values()):
            out[case] = figs / name
            plot_comparison(comparison.static, comparison.dynamic, comparison.relation, case,
                            out[case], convention=convention,
                            utilisation_limit=comparison.settings.get("utilisation_limit"))
    return out


__all__ = ["COMPARED_CASES", "COMPARED_SETTINGS", "StoredComparison", "document_path",
           "read_document", "relation_of", "stored_comparison", "write_comparison"]
