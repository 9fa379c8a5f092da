"""The paper evaluation's options (Sec. V): the plant-mass sweep of the robustness study and the
Task B same-``d_max`` tuning protocol, keyword arguments of
:class:`sim.study.engine.CampaignConfig` through its flattening of study options."""

from __future__ import annotations

from dataclasses import dataclass

from model.validation import check_finite, check_int, check_positive

from ...simulate import MASS_FACTOR_RANGE
from ..engine.campaign import DEFAULT_CONTROLLERS

#: The paper's three controllers and the constrained NMPC: the rows every report has.
PAPER_CONTROLLERS = DEFAULT_CONTROLLERS
#: Plant mass increases of Tables VII-IX / XVII-XIX (fractions; +0 % is the nominal plant).
MASS_INCREASES = (0.0, 0.1, 0.3, 0.5, 0.7, 0.9)
#: The paper's d_max for Task B [m] (Sec. V-B).
PAPER_DMAX_B = 13.0
#: The sections of the paper evaluation.
SECTIONS = ("performance", "parasitic", "robustness")


def mass_key(increase: float) -> str:
    """Mass increase as the key of ``robustness.<task>.<controller>``: 0.3 -> ``"0.3"``."""
    return f"{increase:g}"


#: Largest plant mass increase [-]: a plant of 10 times the nominal mass (the upper end of
#: :data:`sim.simulate.MASS_FACTOR_RANGE`).
MASS_INCREASE_MAX = MASS_FACTOR_RANGE[1] - 1.0


def check_mass_increase(value) -> float:
    """A mass increase in [0, :data:`MASS_INCREASE_MAX`] with at most three decimals (steps of
    0.1 %): ``metrics.json`` keys the robustness cells by ``f"{increase:g}"``, which its schema
    requires to be a plain decimal, and two increases must never share a key.

    Raises
    ------
    ValueError
        Naming the value and what is allowed.
    """
    v = check_finite("mass increase", value)
    if (not 0.0 <= v <= MASS_INCREASE_MAX or abs(v * 1000 - round(v * 1000)) > 1e-9
            or float(mass_key(v)) != v):
        raise ValueError(f"mass increase={v:g} is not allowed; mass_increases takes fractions in "
                         f"[0, {MASS_INCREASE_MAX:g}] with at most three decimals (steps of "
                         "0.1 %), e.g. 0.3 for +30 %")
    return v


@dataclass(frozen=True)
class PaperOptions:
    """Options of the paper evaluation.

    Attributes
    ----------
    mass_increases : tuple of float
        Plant mass increases of the robustness study [-, fraction], each in [0, 9].
    match_dmax : float or None
        Task B protocol: tune every controller's ``aggressiveness`` so that d_max equals this
        [m] (> 0) on the first seed; ``None`` keeps the shipped tunings.
    match_tolerance : float
        Accepted |d_max - match_dmax| [m].
    match_max_evals : int
        Runs the search may spend per controller [-].
    """

    mass_increases: tuple = MASS_INCREASES
    match_dmax: float | None = None
    match_tolerance: float = 0.25
    match_max_evals: int = 8

    def __post_init__(self) -> None:
        incs = tuple(check_mass_increase(m) for m in self.mass_increases)
        object.__setattr__(self, "mass_increases", tuple(dict.fromkeys(incs)))
        if self.match_dmax is not None:
            check_positive("match_dmax", self.match_dmax, " m")
        check_positive("match_tolerance", self.match_tolerance, " m")
        check_int("match_max_evals", self.match_max_evals)

    def check(self, config) -> None:
        """Raise ``ValueError`` where these options do not fit the campaign ``config``."""
        if "robustness" in config.studies and not self.mass_increases:
            raise ValueError("mass_increases=() is not allowed for the robustness study")
        if self.match_dmax is not None and "B" not in config.tasks:
            raise ValueError("match_dmax applies to Task B (the paper's protocol, Sec. V-B); "
                             "Task A starts 28.3 m from its target")
