"""The parasitic-thrust study: in which regimes does the reduction of eq. (11) save
energy, and what does it cost?

Eq. (11) lowers a jet's thrust while the jet is far from its commanded angle,
``c_i = exp(-a |phi_des,i - phi_i|)``. It can only save energy where the jets keep turning, so
the study sweeps the regimes in which they do, for the allocation-based controllers (MB-PID,
BS, Laguerre MPC; ``lmpc+qp`` for contrast in the baseline: its QP limits each angle change to
what the jets' rate allows, so it needs no factor and the reduction acts only on its
pseudo-inverse fallback), each with the reduction on and off on the same seeded sea
(:data:`REGIMES`):

* the sensor's Butterworth cutoff (the shipped 0.1 Hz, 0.3 Hz, 1 Hz, and unfiltered: the ideal
  sensor, i.e. the true state with the waves' motion in it);
* the sea state (H_s 0.5 and 2 m, the latter at the default sea's steepness; and 2 m
  unfiltered);
* the controllers' ``aggressiveness`` (0.5 and 2);
* the paper's unit-weight backstepping (the ``bs-paper`` variant);
* manoeuvres that reverse the required force (Task A's stop; the ``step`` task: the target
  20 m behind the platform).

Per run pair: ΔE, ΔG and ΔPI [%] (on against off) and the angle error that drives the saving
(:func:`sim.metrics.angle_error_metrics`: the mean ``|phi_des - phi|`` and the share of time
above 30 deg, of the run with the reduction on). :func:`analyse` finds the regimes in which each
of the paper's parasitic claims holds; :func:`study_sentence` says so from the numbers.

The runs go through the campaign's :class:`sim.study.engine.schedule.RunQueue` (parallel, resumable,
shared by content hash: Task A's regime is the campaign's own Task A on/off pair). The table
and the scatter plot are in :mod:`sim.study.parasitic.report`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from model.validation import check_choice, check_range
from ocp.registry import cost_hint, label

from ..engine.spec import RunSpec, pairs, thaw_pairs

#: The allocation-based controllers of the study (``lmpc+qp``: the OSQP allocation, for contrast).
STUDY_CONTROLLERS = ("mbpid", "bs", "lmpc", "lmpc+qp")
#: The paper's three: its claims are about them.
PAPER_THREE = ("mbpid", "bs", "lmpc")
#: A saving of at least this share of E [%] counts as "significant" (see ParasiticStudyConfig).
SIGNIFICANT_PCT = 5.0


def _steep_tp(hs: float) -> float:
    """Peak period [s] that keeps the default sea's steepness (H_s 0.5 m, T_p 3.4 s) at ``hs``."""
    return round(3.4 * math.sqrt(hs / 0.5), 3)


@dataclass(frozen=True)
class Regime:
    """One regime of the study: how its runs differ from the campaign's Task B runs.

    Attributes
    ----------
    name : str
        Key in ``metrics.json`` and the table.
    sweep : str
        The sweep it belongs to (``baseline``, ``filter``, ``sea``, ``aggressiveness``,
        ``weights``, ``manoeuvre``).
    description : str
        One line for the table.
    task : str
        Task name (``"B"``, ``"A"``, ``"step"``).
    settings : tuple of pairs
        Controller settings of every run (e.g. ``aggressiveness``).
    environment_config : tuple of pairs
        Sea settings over the campaign's.
    sensor : str or None
        Sensor kind instead of the campaign's (``"ideal"``: unfiltered); ``None`` keeps it.
    sensor_config : tuple of pairs
        Sensor settings over the campaign's (with the campaign's sensor).
    controllers : tuple of str or None
        The regime's controllers; ``None``: the paper's three (``lmpc+qp`` where ``contrast``).
    contrast : bool
        Also run ``lmpc+qp`` (where the study's controllers include it).
    campaign_length : bool
        Run for the campaign's duration (the Task A pair is then the campaign's own runs)
        rather than the study's ``t_final``.
    """

    name: str
    sweep: str
    description: str
    task: str = "B"
    settings: tuple = ()
    environment_config: tuple = ()
    sensor: str | None = None
    sensor_config: tuple = ()
    controllers: tuple | None = None
    contrast: bool = False
    campaign_length: bool = False

    def __post_init__(self) -> None:
        for name in ("settings", "environment_config", "sensor_config"):
            object.__setattr__(self, name, pairs(getattr(self, name)))


_UNFILTERED = {"sensor": "ideal"}
_HS2 = {"hs": 2.0, "tp": _steep_tp(2.0)}

#: Every regime of the study, in the table's order.
REGIMES: dict[str, Regime] = {r.name: r for r in (
    Regime("B", "baseline", "Task B as shipped (GPS/compass, 0.1 Hz Butterworth, H_s 0.5 m)",
           contrast=True),
    Regime("B-cutoff-0.3Hz", "filter", "Butterworth cutoff 0.3 Hz",
           sensor_config={"cutoff_hz": 0.3}),
    Regime("B-cutoff-1Hz", "filter", "Butterworth cutoff 1 Hz", sensor_config={"cutoff_hz": 1.0}),
    Regime("B-unfiltered", "filter", "unfiltered: the true state, the waves' motion in it",
           **_UNFILTERED),
    Regime("B-Hs-2m", "sea", f"H_s 2 m, T_p {_steep_tp(2.0):g} s", environment_config=_HS2),
    Regime("B-rough", "sea", "unfiltered and H_s 2 m (the jets turn most)",
           environment_config=_HS2, **_UNFILTERED),
    Regime("B-aggr-0.5", "aggressiveness", "aggressiveness 0.5",
           settings={"aggressiveness": 0.5}),
    Regime("B-aggr-2", "aggressiveness", "aggressiveness 2", settings={"aggressiveness": 2.0}),
    Regime("B-bs-paper", "weights", "BS with the paper's unit weights (bs-paper), Task B's "
           "duration", controllers=("bs-paper",), campaign_length=True),
    Regime("A", "manoeuvre", "Task A: approach and stop (the campaign's runs)", task="A",
           campaign_length=True),
    Regime("A-bs-paper", "weights", "Task A, BS with the paper's unit weights", task="A",
           controllers=("bs-paper",), campaign_length=True),
    Regime("step", "manoeuvre", "target stepped 20 m behind the platform (force reverses)",
           task="step"),
)}
#: A run pair whose thrust command is on the bound at least this share of the time [%] (with
#: the reduction on) is "saturated": the reduction cannot act there (:func:`saturation_text`).
SATURATED_PCT = 90.0
#: The reduced study of ``--quick``.
QUICK_REGIMES = ("B", "B-rough", "step")


@dataclass(frozen=True)
class ParasiticStudyConfig:
    """What the parasitic-thrust study runs.

    Attributes
    ----------
    regimes : tuple of str
        Names of :data:`REGIMES` (default all).
    controllers : tuple of str
        The allocation-based controllers (default :data:`STUDY_CONTROLLERS`); a regime runs
        those of them it names.
    t_final : float
        Duration of a run [s], in (0, 3600], except for the regimes that take the campaign's.
        240 s: the jets' regime (turning or settled) is established within the first minute
        (Task B's start transient is over by 60 s), and 240 s keeps the study within half of
        ``reproduce``'s time (measured: 300 s runs made it 1.7 times too long).
    significant_pct : float
        Saving of E [%], in (0, 100), from which it counts as the paper's "significant".
        5 %: no number is given by the paper (its tables are empty in our copy); a DP energy
        budget is reckoned to a few per cent, and 5 % is five times the largest change of E
        (1 %) that the reduction makes where the jets sit still (the shipped Task A and B).
    """

    regimes: tuple = tuple(REGIMES)
    controllers: tuple = STUDY_CONTROLLERS
    t_final: float = 240.0
    significant_pct: float = SIGNIFICANT_PCT

    def __post_init__(self) -> None:
        regimes = tuple(dict.fromkeys(check_choice("regime", r, REGIMES) for r in self.regimes))
        if not regimes:
            raise ValueError(f"regimes=() is not allowed; choose some of {', '.join(REGIMES)}")
        object.__setattr__(self, "regimes", regimes)
        ctrls = tuple(dict.fromkeys(check_choice("parasitic-study controller", c,
                                                 STUDY_CONTROLLERS) for c in self.controllers))
        if not ctrls:
            raise ValueError("controllers=() is not allowed; choose some of "
                             f"{', '.join(STUDY_CONTROLLERS)}")
        object.__setattr__(self, "controllers", ctrls)
        object.__setattr__(self, "t_final",
                           check_range("t_final", self.t_final, 0.0, 3600.0, " s", low_open=True))
        check_range("significant_pct", self.significant_pct, 0.0, 100.0, " %", low_open=True,
                    high_open=True)

    def regime_controllers(self, regime: Regime) -> tuple:
        """The controllers of ``regime`` in this study."""
        if regime.controllers is not None:
            return regime.controllers
        return tuple(c for c in self.controllers if c != "lmpc+qp" or regime.contrast)

    def to_dict(self) -> dict:
        return {"regimes": list(self.regimes), "controllers": list(self.controllers),
                "t_final_s": self.t_final, "significant_pct": self.significant_pct}


#: The study of ``--quick``: three regimes, the paper's three controllers, 60 s runs.
QUICK_STUDY = ParasiticStudyConfig(regimes=QUICK_REGIMES, controllers=PAPER_THREE, t_final=60.0)


@dataclass(frozen=True)
class StudyPair:
    """The two runs of one (regime, controller): reduction on (the default) and off."""

    regime: Regime
    controller: str
    on: RunSpec
    off: RunSpec


def plan_pairs(study: ParasiticStudyConfig, campaign) -> list[StudyPair]:
    """The run pairs of ``study`` on top of a resolved campaign configuration (its environment,
    sensor, seed, duration and plant step). "On" leaves the controller's default (on) so that
    Task A's pair is the campaign's own parasitic cell."""
    out = []
    for name in study.regimes:
        reg = REGIMES[name]
        sensor = reg.sensor or campaign.sensor
        sensor_cfg = () if reg.sensor else {**thaw_pairs(campaign.sensor_config),
                                            **thaw_pairs(reg.sensor_config)}
        env_cfg = {**thaw_pairs(campaign.environment_config), **thaw_pairs(reg.environment_config)}
        if campaign.environment != "sea":
            env_cfg = thaw_pairs(campaign.environment_config)   # calm water has no sea to change
        for c in study.regime_controllers(reg):
            user = thaw_pairs(dict(campaign.settings).get(c, ()))
            on = RunSpec(task=reg.task, controller=c, settings={**user, **thaw_pairs(reg.settings)},
                         seed=campaign.seed0,
                         t_final=campaign.t_final if reg.campaign_length else study.t_final,
                         environment=campaign.environment, environment_config=env_cfg,
                         sensor=sensor, sensor_config=sensor_cfg, plant_dt=campaign.plant_dt)
            out.append(StudyPair(reg, c, on, on.replace(parasitic=False)))
    return out


def request_pairs(pairs_: list[StudyPair], queue) -> None:
    """Queue every run of ``pairs_`` (longest first with the campaign's runs)."""
    for p in pairs_:
        for spec in (p.on, p.off):
            queue.request(spec, 1.0 / cost_hint(spec.controller))


# --------------------------------------------------------------------------------------------
# Analysis (on records alone, so that synthetic records test it)
# --------------------------------------------------------------------------------------------

def _pct(on, off):
    if on is None or off is None or not off:
        return None
    return 100.0 * (on - off) / off


def pair_entry(pair: StudyPair, rec_on: dict | None, rec_off: dict | None) -> dict:
    """One row of ``parasitic_study.runs``: ΔE, ΔG, ΔPI [%] and the angle errors."""
    m_on = (rec_on or {}).get("metrics") or {}
    m_off = (rec_off or {}).get("metrics") or {}
    errors = [r.get("error") for r in (rec_on, rec_off) if r and r.get("error")]
    statuses = [r.get("status", "missing") if r else "missing" for r in (rec_on, rec_off)]
    entry = {"regime": pair.regime.name, "sweep": pair.regime.sweep, "task": pair.regime.task,
             "controller": pair.controller, "label": label(pair.controller),
             "run_keys": {"on": pair.on.key, "off": pair.off.key},
             "status": "ok" if statuses == ["ok", "ok"] else
                       ("failed" if "failed" in statuses or "missing" in statuses
                        else "solver_failures"),
             "errors": errors[:2],
             # both runs produced metrics that say healthy (sim.run_record)
             "healthy": bool(m_on and m_off and m_on.get("healthy", True)
                             and m_off.get("healthy", True))}
    for k, name in (("E_J", "E"), ("G", "G"), ("PI", "PI")):
        entry[f"{name}_on"], entry[f"{name}_off"] = m_on.get(k), m_off.get(k)
        entry[f"d{name}_pct"] = _pct(m_on.get(k), m_off.get(k))
    for side, m in (("", m_on), ("_off", m_off)):
        entry[f"angle_error_mean_deg{side}"] = m.get("angle_error_mean_deg")
        frac = m.get("angle_error_above_30deg_fraction")
        entry[f"angle_error_above_30deg_pct{side}"] = None if frac is None else 100.0 * frac
    bound = m_on.get("thrust_command_on_bound_fraction")
    entry["thrust_on_bound_pct"] = None if bound is None else 100.0 * sum(bound) / len(bound)
    entry["max_commanded_thrust_N"] = m_on.get("max_commanded_thrust_N")
    return entry


def saturation_text(entry: dict) -> str:
    """What a run pair whose thrust command sits on the bound (:data:`SATURATED_PCT` of the time
    or more, with the reduction on) measured; ``""`` for any other.

    Eq. (11)'s factor scales the commanded thrust; a command far above J_max stays above it
    after scaling, so the applied thrust and E hardly change: ΔE ≈ 0 there says nothing about
    the angle error (``bs-paper``, which asks for up to about 1.4e8 N).
    """
    bound = entry.get("thrust_on_bound_pct")
    if entry.get("dE_pct") is None or bound is None or bound < SATURATED_PCT:
        return ""
    cmd = entry.get("max_commanded_thrust_N")
    asked = "" if cmd is None else f" commands up to {cmd:.3g} N and"
    return (f"{label(entry['controller'])} in {entry['regime']}{asked} sits on the thrust "
            f"bound {bound:.1f} % of the time: eq. (11)'s factor scales a command that stays "
            f"saturated, so ΔE is {entry['dE_pct']:+.2f} % (ΔG {_f(entry['dG_pct'], '+.2f')} %)")


def _regime_finding(rows: list, significant_pct: float) -> dict:
    """What holds in one regime: every paper controller saves, BS saves most, significant."""
    ok = {r["controller"]: r["dE_pct"] for r in rows if r["dE_pct"] is not None}
    three = {c: v for c, v in ok.items() if c in PAPER_THREE}
    complete = len(three) == len(PAPER_THREE)
    best = min(three, key=three.get) if three else None
    return {
        "every_saves": bool(complete and all(v < 0 for v in three.values())) if complete else None,
        "bs_saves_most": bool(best == "bs" and three["bs"] < 0) if complete else None,
        "largest_saving": None if best is None else {"controller": best, "dE_pct": three[best]},
        "significant": sorted(c for c, v in ok.items() if v <= -significant_pct),
        "every_significant": (bool(all(v <= -significant_pct for v in three.values()))
                              if complete else None),
    }


def analyse(entries: list, study: dict) -> dict:
    """The ``parasitic_study`` section of ``metrics.json`` from the run rows.

    Parameters
    ----------
    entries : list of dict
        :func:`pair_entry` rows.
    study : dict
        :meth:`ParasiticStudyConfig.to_dict` (the threshold and duration).

    Returns
    -------
    dict
        ``config``, ``runs``, ``regimes`` (per regime: its sweep, description and
        :func:`_regime_finding`), ``claims`` (the regimes where each parasitic claim holds),
        ``accuracy`` (savings that cost accuracy, PI that improved) and ``sentence``.
    """
    thr = float(study["significant_pct"])
    by_regime: dict = {}
    for e in entries:
        by_regime.setdefault(e["regime"], []).append(e)
    regimes = {}
    for name, rows in by_regime.items():
        reg = REGIMES.get(name)
        regimes[name] = {"sweep": rows[0]["sweep"], "task": rows[0]["task"],
                         "description": reg.description if reg else name,
                         **_regime_finding(rows, thr)}
    claims = {
        "every_controller_saves": [n for n, r in regimes.items() if r["every_saves"]],
        "bs_saves_most": [n for n, r in regimes.items() if r["bs_saves_most"]],
        "significant_saving": {n: r["significant"] for n, r in regimes.items() if r["significant"]},
        "every_controller_significant": [n for n, r in regimes.items() if r["every_significant"]],
    }
    savings = [e for e in entries if e["dE_pct"] is not None and e["dE_pct"] < 0]
    accuracy = {
        "n_savings": len(savings),
        "n_savings_with_worse_G": sum(1 for e in savings if (e["dG_pct"] or 0) > 0),
        "n_savings_with_better_PI": sum(1 for e in savings if (e["dPI_pct"] or 0) < 0),
        "median_dG_pct_of_savings": _median([e["dG_pct"] for e in savings]),
    }
    out = {"config": study, "threshold_significant_pct": thr, "runs": entries,
           "regimes": regimes, "claims": claims, "accuracy": accuracy}
    out["sentence"] = study_sentence(out)
    return out


def _median(values):
    v = sorted(x for x in values if x is not None)
    if not v:
        return None
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def _names(items) -> str:
    return ", ".join(items) if items else "no regime"


def study_sentence(section: dict) -> str:
    """Where the paper's parasitic claims hold, said from the numbers of ``section``."""
    thr = section["threshold_significant_pct"]
    runs = [e for e in section["runs"] if e["dE_pct"] is not None]
    if not runs:
        return "The parasitic-thrust study has no finished run pair."
    best = min(runs, key=lambda e: e["dE_pct"])
    cl, acc = section["claims"], section["accuracy"]
    sig = "; ".join(f"{n} ({', '.join(label(c) for c in cs)})"
                    for n, cs in cl["significant_saving"].items())
    corr = _correlation([e["angle_error_mean_deg"] for e in runs], [e["dE_pct"] for e in runs])
    text = (f"Over {len(runs)} run pairs the reduction changes E by "
            f"{min(e['dE_pct'] for e in runs):+.2f} % to {max(e['dE_pct'] for e in runs):+.2f} %; "
            f"the largest saving is {label(best['controller'])} in {best['regime']} "
            f"({best['dE_pct']:+.2f} % at a mean angle error of "
            f"{_f(best['angle_error_mean_deg'])}°, {_f(best['angle_error_above_30deg_pct'])} % of "
            f"the time above 30°). Every controller saves in: {_names(cl['every_controller_saves'])}"
            f". BS saves the most in: {_names(cl['bs_saves_most'])}. A significant saving "
            f"(≥ {thr:g} % of E) in: {sig or 'no regime'}")
    if corr is not None:
        text += f"; ΔE against the mean angle error: correlation {corr:+.2f}"
    text += (f". Of the {acc['n_savings']} savings, {acc['n_savings_with_worse_G']} cost accuracy "
             f"(G higher; median ΔG {_f(acc['median_dG_pct_of_savings'], '+.2f')} %) and "
             f"{acc['n_savings_with_better_PI']} improve PI.")
    saturated = [t for t in map(saturation_text, runs) if t]
    if saturated:
        text += " " + "; ".join(saturated) + "."
    return text


def _f(v, spec: str = ".1f") -> str:
    return "–" if v is None else format(v, spec)


def _correlation(x, y):
    pts = [(a, b) for a, b in zip(x, y, strict=True) if a is not None and b is not None]
    if len(pts) < 3:
        return None
    n = len(pts)
    mx, my = sum(a for a, _ in pts) / n, sum(b for _, b in pts) / n
    sxy = sum((a - mx) * (b - my) for a, b in pts)
    sxx = sum((a - mx) ** 2 for a, _ in pts)
    syy = sum((b - my) ** 2 for _, b in pts)
    return sxy / math.sqrt(sxx * syy) if sxx > 0 and syy > 0 else None


def collect(pairs_: list[StudyPair], records: dict, study: ParasiticStudyConfig) -> dict:
    """:func:`analyse` of the finished runs of ``pairs_`` (``records``: run key -> record)."""
    entries = [pair_entry(p, records.get(p.on.key), records.get(p.off.key)) for p in pairs_]
    return analyse(entries, study.to_dict())


__all__ = ["PAPER_THREE", "QUICK_STUDY", "REGIMES", "SIGNIFICANT_PCT", "STUDY_CONTROLLERS",
           "SATURATED_PCT", "ParasiticStudyConfig", "Regime", "StudyPair", "analyse", "collect",
           "pair_entry", "plan_pairs", "request_pairs", "saturation_text", "study_sentence"]
