"""DNV-ST-0111's DP capability-L1(A,B,C,D) numbers, the bow sector's direction convention and
the thrust loss factor of the static analysis."""

import numpy as np
import pytest

from sim.study.capability import (
    CASES,
    CapabilityConfig,
    dnv_label,
    dnv_numbers,
    in_bow_sector,
    static_capability,
)
from sim.study.capability.report import build_document, render_markdown, settings_entry, static_entry


@pytest.mark.parametrize("towards,inside", [
    (180.0, True), (150.0, True), (210.0, True),          # from the bow, and the sector's ends
    (149.9, False), (210.1, False), (0.0, False),          # just outside; from astern
    (90.0, False), (270.0, False), (359.0, False),
])
def test_bow_sector_is_the_environment_coming_from_within_30_deg_of_the_bow(towards, inside):
    # going towards d means coming from d + 180: from the bow (0 deg) is towards 180 deg
    assert in_bow_sector(towards) is inside


def _section(dirs, intact, failures):
    def entry(numbers):
        return {"dp_number": list(numbers), "limit_wind_speed_m_s": [0.0] * len(dirs),
                "utilisation": [[0.0] * 3] * len(dirs)}
    cases = {"intact": entry(intact)} if intact is not None else {}
    cases.update({c: entry(n) for c, n in failures.items()})
    return {"directions_deg": list(dirs), "cases": cases}


def test_numbers_of_a_hand_made_result_with_the_sector_boundary():
    dirs = np.arange(0.0, 360.0, 10.0)
    intact = np.full(36, 9)
    intact[14] = 4          # 140 deg: just outside the sector, lowest of all -> B only
    intact[15] = 7          # 150 deg: the sector's end -> A
    intact[18] = 8          # 180 deg: from dead ahead, but not the lowest in the sector
    a_failed, b_failed, c_failed = np.full(36, 6), np.full(36, 6), np.full(36, 6)
    a_failed[21] = 5        # 210 deg: the other end -> C (the worst failure there)
    b_failed[22] = 3        # 220 deg: outside -> D only
    c_failed[0] = 4         # astern: only counts all round, and 3 is lower
    sec = _section(dirs, intact, {"jet_A_failed": a_failed, "jet_B_failed": b_failed,
                                  "jet_C_failed": c_failed})
    assert dnv_numbers(sec) == {"A": 7, "B": 4, "C": 5, "D": 3}
    assert dnv_label(dnv_numbers(sec)) == "DP capability-L1(7,4,5,3)"


def test_missing_cases_and_a_sector_without_directions_give_none():
    sec = _section([0.0, 90.0, 270.0], [5, 4, 4], {})
    assert dnv_numbers(sec) == {"A": None, "B": 4, "C": None, "D": None}
    assert dnv_label(dnv_numbers(sec)) == "DP capability-L1(-,4,-,-)"
    sec = _section([180.0], None, {"jet_B_failed": [2]})
    assert dnv_numbers(sec) == {"A": None, "B": None, "C": 2, "D": 2}


@pytest.fixture(scope="module")
def loss_pair():
    dirs = (0.0, 90.0, 180.0)
    with_loss = static_capability(CapabilityConfig(directions_deg=dirs, cases=("intact",),
                                                   thrust_loss=0.9, utilisation_limit=0.8))
    scaled = static_capability(CapabilityConfig(directions_deg=dirs, cases=("intact",),
                                                utilisation_limit=0.72))
    return with_loss.curves["intact"], scaled.curves["intact"]


def test_thrust_loss_scales_the_usable_thrust(loss_pair):
    lossy, scaled = loss_pair
    # 0.9 of the thrust at 0.8 utilisation is 0.72 of J_max: the same limits
    np.testing.assert_allclose(lossy.limit_wind_speed_m_s, scaled.limit_wind_speed_m_s, rtol=1e-5)
    # utilisations are of the usable thrust: the largest is the limit 0.8, not 0.72
    u = np.asarray(lossy.utilisation)
    np.testing.assert_allclose(u.max(axis=1), 0.8, atol=1e-6)
    np.testing.assert_allclose(u * 0.9, np.asarray(scaled.utilisation), atol=1e-6)


def test_default_static_result_reports_its_dnv_numbers_in_the_markdown():
    cfg = CapabilityConfig(directions_deg=(0.0, 150.0, 180.0, 270.0))
    res = static_capability(cfg)
    entry = static_entry(res.curves, res.worst, res.worst_case)
    n = entry["dnv_numbers"]
    dp = {c: res.curves[c].dp_number for c in CASES}
    assert n["A"] == min(dp["intact"][1:3]) and n["B"] == min(dp["intact"])
    assert n["C"] == min(res.worst.dp_number[1:3]) and n["D"] == min(res.worst.dp_number)
    assert n["B"] <= n["A"] and n["D"] <= n["C"] and n["C"] <= n["A"]
    doc = build_document(settings_entry(cfg, res.relation, 20e3), entry)
    md = render_markdown(doc)
    assert f"**{dnv_label(n)}**" in md and "within ±30° of the bow" in md
    assert "current per Beaufort number" in md


def test_dynamic_entries_get_their_numbers_in_the_document():
    cfg = CapabilityConfig(directions_deg=(180.0, 270.0), cases=("intact", "jet_B_failed"))
    res = static_capability(cfg)
    entry = static_entry(res.curves, res.worst, res.worst_case)
    dyn = {"mbpid": {**_section([180.0, 270.0], [3, 2], {"jet_B_failed": [1, 0]}),
                     "runs": [], "footprint": cfg.footprint()}}
    doc = build_document(settings_entry(cfg, res.relation, 20e3), entry, dyn)   # schema-checked
    assert doc["dynamic"]["mbpid"]["dnv_numbers"] == {"A": 3, "B": 2, "C": 1, "D": 0}
    assert "Level 3 style (A,B,C,D) (3,2,1,0)" in render_markdown(doc)
