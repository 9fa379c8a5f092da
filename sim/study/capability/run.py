"""The capability analysis as one call: :func:`run_capability` (``vereniki capability``) and
its static part :func:`static_capability`.

``run_capability`` computes the static capability (every case, every direction), runs the
dynamic analysis when ``config.dynamic`` (the runner is a parameter: the dynamic module plugs
in there), writes ``capability.json`` (validated), ``capability.md`` and ``figures/`` into the
output directory, checked writable before any work; if that directory fails after the work,
the results go to a fresh temporary directory (:func:`sim.io.fallback_dir`) instead of being
lost. ``resume`` reuses the static section of an existing ``capability.json`` made with the
same settings.
"""

from __future__ import annotations

import json
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from model import VerenikiParams

from ...io import atomic_write, check_writable_dir, fallback_dir
from ...progress import Progress
from .config import CapabilityConfig
from .dynamic import capability_runner
from .figures import DEFAULT_CONVENTION, plot_polar, plot_utilisation, series
from .loads import MeanLoads
from .relation import IntensityRelation
from .report import build_document, curves_from_document, render_markdown, settings_entry, static_entry
from .result import CASES, FAILURES, CapabilityCurve, dnv_label, worst_failure
from .static import StaticCapability

JSON_NAME = "capability.json"
MD_NAME = "capability.md"
FIGURES_DIR = "figures"


@dataclass(frozen=True)
class StaticResult:
    """The static capability.

    Attributes
    ----------
    curves : dict
        Case (:data:`~sim.study.capability.result.CASES`) -> :class:`CapabilityCurve`.
    worst : CapabilityCurve or None
        The worst single failure per direction (``case="worst_failure"``; ``None`` when no
        failure case was analysed).
    worst_case : tuple of str
        Which failure that is, per direction.
    relation : IntensityRelation
    cpu_time_s : float
        CPU time of the solves [s] (``time.process_time``).
    """

    curves: dict
    worst: CapabilityCurve
    worst_case: tuple
    relation: IntensityRelation
    cpu_time_s: float


@dataclass(frozen=True)
class CapabilityResult:
    """What :func:`run_capability` made.

    Attributes
    ----------
    config : CapabilityConfig
    static : StaticResult
    document : dict
        The content of ``capability.json``.
    out_dir : Path
        Where the files are (the fallback directory if the requested one failed).
    files : dict
        Name -> path of ``capability.json``, ``capability.md`` and each figure.
    reused_static : bool
        ``True`` when ``resume`` took the static section from an earlier ``capability.json``.
    """

    config: CapabilityConfig
    static: StaticResult
    document: dict
    out_dir: Path
    files: dict = field(default_factory=dict)
    reused_static: bool = False


def static_capability(config: CapabilityConfig, progress: bool = False,
                      loads: MeanLoads | None = None) -> StaticResult:
    """The static capability of every case over ``config.directions_deg``.

    Parameters
    ----------
    config : CapabilityConfig
    progress : bool
        Progress on stderr (:class:`sim.progress.Progress`: a bar on a terminal, else lines).
    loads : MeanLoads, optional
        The mean load model (default: the project's, on ``config``'s relation).
    """
    relation = config.relation()
    loads = loads if loads is not None else MeanLoads(relation, wave_spectrum=config.wave_spectrum)
    t0 = time.process_time()
    solver = StaticCapability(loads, config.wind_tolerance_m_s, config.thrust_loss)
    total = len(config.directions_deg) * len(config.cases)
    with Progress(total, "capability static", "case", enabled=progress) as bar:
        curves = solver.curves(config.directions_deg, config.utilisation_limit,
                               cases=config.cases, progress=bar)
    worst, which = _worst(curves)
    return StaticResult(curves, worst, which, relation, time.process_time() - t0)


def _worst(curves: dict) -> tuple[CapabilityCurve | None, tuple]:
    """:func:`worst_failure` of ``curves``, or ``(None, ())`` when they hold no failure."""
    if not any(c in curves for c in FAILURES):
        return None, ()
    return worst_failure(curves)


def _reuse_static(path: Path, settings: dict, relation: IntensityRelation):
    """The static result of an earlier ``capability.json`` made with the same settings."""
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    keys = ("relation", "current_speed_m_s", "utilisation_limit", "thrust_loss", "directions_deg",
            "wave_spectrum", "wind_tolerance_m_s", "J_max_N")
    old = doc.get("settings", {})
    if any(json.dumps(old.get(k), sort_keys=True) != json.dumps(settings.get(k), sort_keys=True)
           for k in keys) or "static" not in doc:
        return None
    curves = curves_from_document(doc)
    worst, which = _worst(curves)
    return StaticResult(curves, worst, which, relation, doc["static"].get("cpu_time_s", 0.0))


def write_outputs(document: dict, static: StaticResult, out: Path, utilisation_limit: float,
                  convention: str = DEFAULT_CONVENTION) -> dict:
    """Write ``capability.json``, the figures (their angles drawn as ``convention``,
    :mod:`sim.study.capability.figures`) and ``capability.md`` into ``out``."""
    figs = out / FIGURES_DIR
    figs.mkdir(parents=True, exist_ok=True)
    files = {"json": out / JSON_NAME, "markdown": out / MD_NAME,
             "polar": figs / "capability_polar.png",
             "utilisation": figs / "capability_utilisation.png"}
    atomic_write(files["json"], lambda f: json.dump(document, f, indent=1))
    items = [series(static.curves[c]) for c in CASES if c in static.curves]
    items += [series(static.worst)] if static.worst is not None else []
    numbers = document["static"].get("dnv_numbers")
    title = f"Static {dnv_label(numbers)}" if numbers else "DP capability (static)"
    plot_polar(items, static.relation, files["polar"], title=title, convention=convention,
               utilisation_limit=utilisation_limit)
    plot_utilisation(static.curves, utilisation_limit, files["utilisation"], convention=convention)
    rel = {k: str(v.relative_to(out)) for k, v in files.items() if k in ("polar", "utilisation")}
    for entry in document.get("dynamic", {}).values():   # the dynamic runner wrote its own
        rel.update(entry.get("figures", {}))
    atomic_write(files["markdown"], lambda f: f.write(render_markdown(document, rel)))
    return files


def run_capability(config: CapabilityConfig, out_dir: str | Path, *, jobs: int | None = None,
                   dask=None, resume: bool = False, progress: bool = True,
                   command: str = "capability", argv=None, dynamic_runner=None,
                   on_static=None) -> CapabilityResult:
    """The capability analysis with its files (module docstring).

    Parameters
    ----------
    config : CapabilityConfig
    out_dir : str or Path
        Output directory (created; checked writable before the work).
    jobs : int, optional
        Worker processes of the dynamic runs (default every core).
    dask : str or distributed.Client, optional
        A Dask scheduler for the dynamic runs.
    resume : bool
        Reuse finished work found in ``out_dir``.
    progress : bool
        Progress bars on stderr (only where stderr is a terminal).
    command, argv : str, list
        Recorded in ``capability.json``.
    dynamic_runner : callable, optional
        ``runner(config, static, out_dir, jobs=, dask=, resume=, progress=) -> dict`` of
        ``dynamic`` entries (controller -> entry); used when ``config.dynamic`` (default
        :func:`sim.study.capability.dynamic.capability_runner`, the time-domain analysis).
    on_static : callable, optional
        ``on_static(static, entry, reused)`` once the static capability is ready, before any
        dynamic run: ``entry`` is its ``capability.json`` section (the CLI prints its summary).
    """
    runner = None
    if config.dynamic:
        runner = dynamic_runner if dynamic_runner is not None else capability_runner
    out = check_writable_dir(out_dir, "out")
    relation = config.relation()
    settings = settings_entry(config, relation, VerenikiParams().J_max)
    static = _reuse_static(out / JSON_NAME, settings, relation) if resume else None
    reused = static is not None
    if static is None:
        static = static_capability(config, progress)
    entry = static_entry(static.curves, static.worst, static.worst_case, static.cpu_time_s)
    if on_static is not None:
        on_static(static, entry, reused)
    dynamic = {}
    if runner is not None:
        dynamic = runner(config, static, out, jobs=jobs, dask=dask, resume=resume,
                         progress=progress)
    document = build_document(settings, entry, dynamic, command, argv)
    try:
        files = write_outputs(document, static, out, config.utilisation_limit,
                              config.convention)
    except OSError as exc:
        spare = fallback_dir()
        warnings.warn(f"could not write to {out} ({exc.strerror or exc}); the results are in "
                      f"{spare}", stacklevel=2)
        out, files = spare, write_outputs(document, static, spare, config.utilisation_limit,
                                           config.convention)
    return CapabilityResult(config, static, document, out, files, reused)


__all__ = ["FIGURES_DIR", "JSON_NAME", "MD_NAME", "CapabilityResult", "StaticResult",
           "run_capability", "static_capability", "write_outputs"]
