"""What a study is to the engine: the :class:`Study` protocol and the registry of studies.

The engine (:mod:`sim.study.engine.campaign`) runs a campaign's studies without knowing any of
them. A study names the sections it provides (what ``CampaignConfig.studies`` selects, and the
keys it writes into ``metrics.json``), its options (a frozen dataclass whose fields become
keyword arguments of :class:`~sim.study.engine.campaign.CampaignConfig`), and how it plans
runs and collects their records. A package registers its study with :func:`register_study`
when it is imported; adding a study touches no engine file.

A study plans into the campaign's :class:`~sim.study.engine.schedule.RunQueue`: it may request
every run up front, or request one and decide from its record what to request next (the
``on_done`` callback of :meth:`RunQueue.request`), as the Task B ``d_max`` tuning does.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Study(Protocol):
    """A study of closed-loop runs that the campaign engine can run.

    Attributes
    ----------
    name : str
        The study's name (its package), unique among the registered studies.
    sections : tuple of str
        The names ``CampaignConfig.studies`` may select from this study, each also a key of
        ``metrics.json`` that :meth:`collect` fills.
    options : type or None
        A frozen dataclass of the study's options with defaults; its fields are keywords of
        ``CampaignConfig`` (and attributes of it), or ``None``.

    A study may also have ``by_default = False``: a campaign that names no ``studies`` then
    leaves it out (the capability analysis, which ``vereniki reproduce`` does not run); and the
    report hooks ``finalize(metrics, result)`` and ``figures(result, metrics, out_dir, jobs)``.
    """

    name: str
    sections: tuple
    options: type | None

    def check(self, config) -> None:
        """Raise ``ValueError`` for options that do not fit ``config`` (before any run)."""

    def extra_specs(self, config) -> list:
        """The run specs this study plans up front beyond the campaign's own rows (other
        environments, sensors, tasks or controllers): the engine builds their models and
        controllers once before the first run, so that a bad setting fails early."""

    def plan(self, config, queue, rows: list) -> Any:
        """Request the study's runs from ``queue`` for the registered controllers ``rows``;
        returns the plan, handed back to :meth:`expected` and :meth:`collect`."""

    def expected(self, plan) -> int:
        """Runs the plan will still request beyond those queued (for the progress total)."""

    def collect(self, config, plan, records: dict, rows: list, unavailable: dict) -> dict:
        """The study's sections of ``metrics.json`` from the finished runs' ``records`` (run
        key -> record); ``unavailable`` maps a controller that did not run to its reason."""


_STUDIES: dict[str, Study] = {}


def register_study(study: Study) -> Study:
    """Add (or replace) ``study`` under its name; returns it.

    Raises
    ------
    TypeError
        For an object that does not implement :class:`Study`.
    ValueError
        For a section that another registered study already provides.
    """
    if not isinstance(study, Study):
        raise TypeError(f"study={study!r} does not implement sim.study.engine.Study (name, "
                        "sections, options, check, extra_specs, plan, expected, collect)")
    for other in _STUDIES.values():
        clash = set(other.sections) & set(study.sections) if other.name != study.name else set()
        if clash:
            raise ValueError(f"section {sorted(clash)[0]!r} of study {study.name!r} is already "
                             f"provided by study {other.name!r}")
    _STUDIES[study.name] = study
    return study


def unregister_study(name: str) -> None:
    """Remove the study ``name`` (a test's own study, once it is done)."""
    _STUDIES.pop(name, None)


def registered_studies() -> list[Study]:
    """Every registered study, in registration order."""
    return list(_STUDIES.values())


def section_names() -> tuple:
    """Every section a campaign may select, in registration order."""
    return tuple(s for study in _STUDIES.values() for s in study.sections)


def default_sections() -> tuple:
    """The sections a campaign runs when it names none: those of every study not marked
    ``by_default = False``."""
    return tuple(s for study in _STUDIES.values() if getattr(study, "by_default", True)
                 for s in study.sections)


def selected_studies(sections) -> list[Study]:
    """The registered studies that provide any of ``sections``, in registration order."""
    wanted = set(sections)
    return [s for s in _STUDIES.values() if wanted & set(s.sections)]


__all__ = ["Study", "default_sections", "register_study", "registered_studies", "section_names",
           "selected_studies", "unregister_study"]
