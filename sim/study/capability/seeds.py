"""Several seeds per probe of the dynamic capability: which seas a probe runs, and how their
judgements make one pass or fail with its excursion statistics.

A single run's largest excursion is one draw of a random maximum: its most probable value is
exceeded in about 63 % of the realisations (SINTEF's operational criteria for DP), so one seed
says little about how often a wind speed is held. With ``seeds = N`` each probe of a search
(:class:`~.dynamic_search.LimitSearch`) runs ``N`` seas and passes when at least a fraction
``p`` of them hold (``seed_pass_fraction``, default 1: all of them).

Seeds (:func:`probe_seeds`): with ``N = 1`` every direction runs ``seed0``: one gust history
for every direction, the runs of a single-seed analysis. With ``N >= 2`` seed ``k < N`` of
direction ``d`` [deg] is ``seed0 + N * round(100 d) + k``: the directions never share a gust
history (at the 0.01 deg resolution of any direction list), a direction's seeds do not depend
on which other directions are analysed (so ``--resume`` with another list reuses its runs), and
direction 0's first seed is ``seed0``.

Combining (:func:`combine`): the runs' excursion ratios sorted (a run that did not hold with a
ratio <= 1, e.g. non-finite states, or has none, e.g. it failed, counts as infinite), the
``m``-th smallest with ``m = ceil(p N)`` is the probe's ratio: the probe holds exactly when that
ratio is ``<= 1``, i.e. when ``m`` runs held, and the search predicts its next probe from it as
from one run's. The radius and heading error after settling are summarised by their P50, P90
and P99 over the judged samples of all the probe's runs (:func:`percentiles`).
"""

from __future__ import annotations

import math

import numpy as np

from model.validation import check_int

from ...limits import MAX_SEEDS

#: The percentiles reported of the radius and the heading error after settling [%].
PERCENTILES = (50, 90, 99)
#: Keys of those percentiles in a run's summary and, per direction, at a case's limit.
PERCENTILE_KEYS = tuple(f"radius_p{q}_m" for q in PERCENTILES) + tuple(
    f"heading_error_p{q}_deg" for q in PERCENTILES)


def check_seeds(seeds, seed_pass_fraction) -> tuple[int, float]:
    """``(seeds, seed_pass_fraction)`` checked: an integer in [1,
    :data:`~sim.limits.MAX_SEEDS`] and a fraction in (0, 1]; ``ValueError`` naming the
    parameter otherwise."""
    seeds = check_int("seeds", seeds, 1, MAX_SEEDS)      # the campaign's check too
    p = seed_pass_fraction
    if isinstance(p, bool) or not isinstance(p, (int, float)) or not (
            math.isfinite(p) and 0.0 < p <= 1.0):
        raise ValueError(f"seed_pass_fraction={p!r} is not allowed; it must be a fraction in "
                         "(0, 1]")
    return int(seeds), float(p)


def probe_seeds(seed0: int, seeds: int, direction_deg: float) -> tuple[int, ...]:
    """The seeds of every probe at ``direction_deg`` [deg] (see the module's docstring)."""
    if seeds == 1:
        return (int(seed0),)
    base = int(seed0) + seeds * int(round(100.0 * float(direction_deg)))
    return tuple(base + k for k in range(seeds))


def needed(seeds: int, seed_pass_fraction: float) -> int:
    """How many of ``seeds`` runs must hold: ``ceil(p N)`` (at least 1; rounding noise of
    ``p N`` ignored, so that 0.7 of 10 is 7)."""
    return max(1, math.ceil(seed_pass_fraction * seeds - 1e-9))


def percentiles(radius, heading_error) -> dict:
    """P50, P90 and P99 of the radius [m] and heading error [deg] samples (``None`` where
    there are none)."""
    out = {}
    for name, unit, v in (("radius", "m", radius), ("heading_error", "deg", heading_error)):
        v = np.asarray(v, float).ravel()
        for q in PERCENTILES:
            out[f"{name}_p{q}_{unit}"] = float(np.percentile(v, q)) if v.size else None
    return out


def _key(summary: dict) -> float:
    """A run's ratio for the ordering: ``inf`` where it has none or failed with ``q <= 1``."""
    q = summary.get("excursion_ratio")
    held = bool(summary.get("passed"))
    if q is None or not math.isfinite(q):
        return math.inf
    return float(q) if held or q > 1.0 else math.inf


def combine(summaries: list, seed_pass_fraction: float = 1.0, samples: list | None = None
            ) -> dict:
    """One probe's judgement from its runs' summaries (:func:`~.footprint.judge` plus the
    record's keys), one per seed.

    Parameters
    ----------
    summaries : list of dict
        Each with ``passed`` and ``excursion_ratio`` (``None`` for a run without a judgement),
        optionally ``max_radius_m``, ``max_heading_error_deg``, ``mean_utilisation``,
        ``max_utilisation``.
    seed_pass_fraction : float
        The probe holds when at least this fraction of the runs hold, in (0, 1].
    samples : list of (radius, heading_error) arrays, optional
        The runs' judged samples, pooled for the percentiles (else none are given).

    Returns
    -------
    dict
        With one summary, that summary with the percentiles added. Else ``passed``,
        ``excursion_ratio`` (the ``ceil(p N)``-th smallest run's; ``None`` when not finite),
        ``seeds``, ``held``, ``held_seeds``, ``held_fraction``, the largest ``max_radius_m`` and
        ``max_heading_error_deg``, the mean and largest utilisation per jet and the
        percentiles.
    """
    if not summaries:
        raise ValueError("summaries=[] is empty; a probe has at least one run")
    _, p = check_seeds(len(summaries), seed_pass_fraction)
    pooled = {}
    if samples is not None:
        good = [s for s in samples if s is not None]
        pooled = percentiles(np.concatenate([s[0] for s in good]) if good else [],
                             np.concatenate([s[1] for s in good]) if good else [])
    held = sum(bool(s.get("passed")) for s in summaries)
    if len(summaries) == 1:
        out = dict(summaries[0])
        for k in PERCENTILE_KEYS:
            out.setdefault(k, pooled.get(k))
        out.update(held=held, held_fraction=float(held))
        return out
    keys = sorted(_key(s) for s in summaries)
    m = needed(len(summaries), p)
    q = keys[m - 1]

    def most(name):
        vals = [s[name] for s in summaries if s.get(name) is not None]
        return max(vals) if vals else None

    def per_jet(name, reduce):
        vals = [s[name] for s in summaries if s.get(name)]
        return reduce(np.asarray(vals, float), axis=0).tolist() if vals else None

    out = {"passed": held >= m, "excursion_ratio": q if math.isfinite(q) else None,
           "seeds": [s.get("seed") for s in summaries], "held": held,
           "held_seeds": [s.get("seed") for s in summaries if s.get("passed")],
           "held_fraction": held / len(summaries), "needed": m,
           "max_radius_m": most("max_radius_m"),
           "max_heading_error_deg": most("max_heading_error_deg"),
           "mean_utilisation": per_jet("mean_utilisation", np.mean),
           "max_utilisation": per_jet("max_utilisation", np.max)}
    out.update({k: pooled.get(k) for k in PERCENTILE_KEYS})
    return out


__all__ = ["MAX_SEEDS", "PERCENTILES", "PERCENTILE_KEYS", "check_seeds", "combine", "needed",
           "percentiles", "probe_seeds"]
