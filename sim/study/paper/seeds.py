"""The paper's conclusions judged seed by seed: how many seeds each holds in, and the mean over
the seeds of the quantity it compares with a bootstrap interval.

A conclusion about controllers in a random sea is judged on the means over the seeds
(:func:`~sim.study.paper.claims.evaluate_conclusions` on ``metrics.json``); this module judges
it again on the runs of each seed alone (:func:`seed_views`: the campaign's cells aggregated
from one seed's runs) and adds to it (:func:`add_seed_statistics`):

* ``seeds_holding`` / ``seeds_total``: in how many of the campaign's seeds it holds;
* ``per_seed``: per seed whether it holds, the quantity and what decides it (the controller
  compared with, the mass increase);
* ``quantity.mean`` and ``quantity.ci95``: the mean over the seeds of the quantity the
  conclusion compares (e.g. the PI ratio of the Laguerre MPC to the best other controller) and
  its 95 % percentile-bootstrap interval (:func:`bootstrap_mean`: the seeds resampled with
  replacement :data:`BOOTSTRAP_RESAMPLES` times by a generator seeded with
  :data:`BOOTSTRAP_RNG_SEED`, so the report is reproducible).

The Task B tuning is searched on the first seed and shared by every seed (its scale is part of
each run's spec); the parasitic-thrust study runs on the first seed alone and is not judged per
seed.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .aggregate import aggregate
from .claims import evaluate_conclusions

#: Resamples of the bootstrap interval [-].
BOOTSTRAP_RESAMPLES = 10_000
#: Seed of the bootstrap's random generator (fixed: the same runs give the same interval).
BOOTSTRAP_RNG_SEED = 0
#: Coverage of the interval [-].
CONFIDENCE = 0.95


def bootstrap_mean(values, resamples: int = BOOTSTRAP_RESAMPLES, rng_seed: int = BOOTSTRAP_RNG_SEED,
                   confidence: float = CONFIDENCE) -> tuple[float | None, list | None]:
    """The mean of ``values`` and its percentile-bootstrap interval.

    Parameters
    ----------
    values : sequence of float
        One value per seed (non-finite values are refused).
    resamples : int
        Bootstrap resamples [-] (>= 1).
    rng_seed : int
        Seed of :func:`numpy.random.default_rng`.
    confidence : float
        Coverage of the interval, in (0, 1).

    Returns
    -------
    mean : float or None
        ``None`` without values.
    interval : [low, high] or None
        The ``(1 - confidence) / 2`` and ``(1 + confidence) / 2`` quantiles of the resampled
        means; ``None`` with fewer than two values (one seed has no spread to resample).
    """
    v = np.asarray(list(values), float)
    if v.size and not np.all(np.isfinite(v)):
        raise ValueError(f"values={v.tolist()!r} are not all finite")
    if int(resamples) < 1:
        raise ValueError(f"resamples={resamples!r} is not allowed; it must be an integer >= 1")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence={confidence!r} is not allowed; it must be in (0, 1)")
    if v.size == 0:
        return None, None
    mean = float(v.mean())
    if v.size < 2:
        return mean, None
    rng = np.random.default_rng(rng_seed)
    means = v[rng.integers(0, v.size, size=(int(resamples), v.size))].mean(axis=1)
    lo, hi = np.quantile(means, [(1.0 - confidence) / 2.0, (1.0 + confidence) / 2.0])
    return mean, [float(lo), float(hi)]


def seed_views(config, scenarios: list, records: dict, unavailable: dict, searches: dict,
               rows: list) -> dict[int, dict]:
    """Seed -> the studies' sections of ``metrics.json`` from that seed's runs alone
    (:func:`~sim.study.paper.aggregate.aggregate` on the scenarios cut to the seed)."""
    views = {}
    for seed in config.seed_list:
        cut = [dataclasses.replace(sc, specs=[s for s in sc.specs if s.seed == seed])
               for sc in scenarios]
        views[seed] = aggregate(config, cut, records, unavailable, searches, rows)
    return views


def _per_seed_entry(seed: int, judged: dict | None) -> dict:
    q = (judged or {}).get("quantity") or {}
    return {"seed": int(seed), "holds": None if judged is None else judged["holds"],
            "value": q.get("value"), "against": q.get("against"), "at": q.get("at")}


def add_seed_statistics(conclusions: list, views: dict[int, dict]) -> None:
    """Add ``seeds_holding``, ``seeds_total``, ``per_seed`` and the quantity's ``mean``,
    ``ci95`` and ``resamples`` to every conclusion of ``conclusions`` (in place), each judged
    again on every seed's metrics of ``views`` (seed -> metrics, e.g. :func:`seed_views`)."""
    judged = {seed: {c["id"]: c for c in evaluate_conclusions(view)}
              for seed, view in views.items()}
    for c in conclusions:
        per = [_per_seed_entry(seed, judged[seed].get(c.get("id"))) for seed in views]
        c["seeds_holding"] = sum(p["holds"] is True for p in per)
        c["seeds_total"] = len(per)
        c["per_seed"] = per
        values = [p["value"] for p in per if p["value"] is not None]
        mean, ci = bootstrap_mean(values)
        q = c.get("quantity")
        if q is None and values:      # not judged on the means, but on some seeds
            first = next(j for j in (judged[s].get(c["id"]) for s in views)
                         if j and j.get("quantity"))["quantity"]
            q = c["quantity"] = {**first, "value": None}
        if q is not None:
            q.update(mean=mean, ci95=ci, n_seeds=len(values), resamples=BOOTSTRAP_RESAMPLES)


def seed_settings() -> dict:
    """The bootstrap's settings, as ``metrics.json`` records them once."""
    return {"method": "percentile bootstrap of the mean over the seeds",
            "resamples": BOOTSTRAP_RESAMPLES, "rng_seed": BOOTSTRAP_RNG_SEED,
            "confidence": CONFIDENCE}


def split(c: dict) -> tuple[list, list, list]:
    """The seeds in which ``c`` holds, does not hold, and cannot be judged."""
    per = c.get("per_seed") or []
    return ([p["seed"] for p in per if p["holds"] is True],
            [p["seed"] for p in per if p["holds"] is False],
            [p["seed"] for p in per if p["holds"] is None])


def is_mixed(c: dict) -> bool:
    """Whether ``c`` holds in some seeds and not in others."""
    held, not_held, _ = split(c)
    return bool(held) and bool(not_held)


def fmt_quantity(q: dict, v: float | None) -> str:
    """A value of the quantity ``q`` as the report prints it: ratios to two decimals (three
    digits below 0.1), changes in % or percentage points to two decimals with their sign."""
    if v is None or not math.isfinite(v):
        return "—"
    unit = q.get("unit") or ""
    if unit:
        return f"{v:+.2f} {unit}"
    return f"{v:.2f}" if abs(v) >= 0.1 else f"{v:.3g}"


def seeds_text(c: dict) -> str:
    """``holds in 5/5 seeds (PI ratio 0.53 [0.49, 0.57])``; with the seeds in which it does
    not hold where it holds in some only; ``""`` without seed statistics or where no seed
    could judge it."""
    held, not_held, undecided = split(c)
    if "seeds_total" not in c or not (held or not_held):
        return ""
    text = f"holds in {len(held)}/{c['seeds_total']} seeds"
    if held and not_held:
        text += f", not in seed{'s' if len(not_held) > 1 else ''} {_seeds(not_held)}"
    if undecided:
        text += f", cannot be judged in seed{'s' if len(undecided) > 1 else ''} {_seeds(undecided)}"
    q = c.get("quantity")
    if q is not None and q.get("mean") is not None:
        ci = q.get("ci95")
        text += (f" ({q['name']} {fmt_quantity(q, q['mean'])}"
                 + (f" [{fmt_quantity(q, ci[0])}, {fmt_quantity(q, ci[1])}]" if ci else "") + ")")
    return text


def _seeds(seeds: list) -> str:
    return ", ".join(str(s) for s in seeds)


__all__ = ["BOOTSTRAP_RESAMPLES", "BOOTSTRAP_RNG_SEED", "CONFIDENCE", "add_seed_statistics",
           "bootstrap_mean", "fmt_quantity", "is_mixed", "seed_settings", "seed_views",
           "seeds_text", "split"]
