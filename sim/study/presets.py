"""Named sets of campaign defaults: what ``vereniki reproduce`` runs (the paper's protocol over
five seeds), what the single-study commands (``compare``, ``parasitic``, ``robustness``) run,
and the ``--quick`` smoke run. An option the user gives wins over the preset."""

from __future__ import annotations

from dataclasses import dataclass, fields

from .paper.options import MASS_INCREASES
from .parasitic.study import QUICK_STUDY, ParasiticStudyConfig


@dataclass(frozen=True)
class Preset:
    """Defaults of a campaign's size.

    Attributes
    ----------
    name : str
    t_final : float or None
        Duration of every run [s]; ``None`` is the tasks' 600 s.
    seeds : int
        Disturbance seeds per scenario.
    mass_increases : tuple of float
        Plant mass increases of the robustness study [-, fraction].
    match_tolerance : float
        Accepted |d_max - match_dmax| of the Task B tuning search [m].
    match_max_evals : int
        Runs the search may spend per controller.
    parasitic_study : ParasiticStudyConfig
        The parasitic-thrust study's regimes, controllers and run length.
    """

    name: str
    t_final: float | None = None
    seeds: int = 1
    mass_increases: tuple = MASS_INCREASES
    match_tolerance: float = 0.25
    match_max_evals: int = 8
    parasitic_study: ParasiticStudyConfig = ParasiticStudyConfig()

    def settings(self, **given) -> dict:
        """:class:`sim.study.engine.CampaignConfig` arguments: the preset's values, each replaced
        by the one in ``given`` unless that is ``None`` (not given)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "name"}
        unknown = sorted(set(given) - set(out))
        if unknown:
            raise ValueError(f"setting {unknown[0]!r} is not a preset field; allowed: "
                             f"{', '.join(out)}")
        out.update({k: v for k, v in given.items() if v is not None})
        return out


#: Seeds of ``vereniki reproduce``: enough for each conclusion's count of seeds and its
#: bootstrap interval, within minutes on two cores.
REPRODUCE_SEEDS = 5
#: The paper's evaluation (``reproduce``): 600 s runs, five seeds, every mass increase.
FULL = Preset("full", seeds=REPRODUCE_SEEDS)
#: A single study (``compare``, ``parasitic``, ``robustness``): as :data:`FULL` on one seed.
SINGLE = Preset("single")
#: A smoke run: shorter runs (T = 300 s), one seed, mass +0/50/90 %, a looser d_max match, the
#: parasitic study reduced to three regimes of 60 s runs.
QUICK = Preset("quick", t_final=300.0, seeds=1, mass_increases=(0.0, 0.5, 0.9),
               match_tolerance=0.5, match_max_evals=6, parasitic_study=QUICK_STUDY)
