"""The controllers of stored analyses on one polar plot (``vereniki capability --compare``):
each controller drawn at its own limits, intact and worst failure, from analyses holding one
controller or several; analyses made under other conditions, a controller given twice and a
missing analysis are refused with one line."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from ocp.registry import label as controller_label
from sim.cli import main
from sim.study.capability import CASES, CapabilityConfig, CapabilityCurve, run_capability
from sim.study.capability.compare import stored_comparison, write_comparison
from sim.study.capability.figures import plot_direction
from sim.study.capability.figures_dynamic import plot_comparison
from sim.study.capability.result import curves_entry, dnv_label

DIRECTIONS = (0.0, 90.0, 180.0, 270.0)
#: Each controller's limits: the static limits times this factor, per case (hand-made).
FACTORS = {"mbpid": {"intact": 0.9, "jet_A_failed": 0.8, "jet_B_failed": 0.85, "jet_C_failed": 0.7},
           "lmpc": {"intact": 1.1, "jet_A_failed": 1.0, "jet_B_failed": 1.2, "jet_C_failed": 0.95},
           "nmpc": {"intact": 1.3, "jet_A_failed": 1.25, "jet_B_failed": 1.1, "jet_C_failed": 1.4}}


def _runner(config, static, out_dir, **kw):
    """A hand-made dynamic analysis: every case at FACTORS times the static limit."""
    rel = config.relation()
    out = {}
    for name in config.controllers:
        curves = {}
        for case in CASES:
            s = static.curves[case]
            v = tuple(FACTORS[name][case] * x for x in s.limit_wind_speed_m_s)
            curves[case] = CapabilityCurve(case, s.directions_deg, v,
                                           tuple(rel.beaufort(x) for x in v), s.utilisation)
        out[name] = {**curves_entry(curves), "runs": [], "footprint": config.footprint()}
    return out


@pytest.fixture(scope="module")
def analyses(tmp_path_factory):
    """Two stored analyses: MB-PID and the Laguerre MPC in one, the NMPC in the other."""
    root = tmp_path_factory.mktemp("compare")
    docs = {}
    for sub, ctrls in (("two", ("mbpid", "lmpc")), ("nmpc", ("nmpc",))):
        cfg = CapabilityConfig(directions_deg=DIRECTIONS, dynamic=True, controllers=ctrls)
        res = run_capability(cfg, root / sub, progress=False, dynamic_runner=_runner)
        docs[sub] = res.document
    return root, docs


def _radii(ax, label) -> dict:
    """Plotted angle [deg, rounded] -> radius of the line ``label``."""
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    th = np.degrees(np.asarray(line.get_xdata(), float))
    r = np.asarray(line.get_ydata(), float)
    ok = np.isfinite(th) & np.isfinite(r)
    return {round(float(np.mod(a, 360.0)), 6): float(v) for a, v in zip(th[ok], r[ok], strict=True)}


def _expected(docs, name, case) -> dict:
    """Angle -> the limit a controller should be drawn at: its factor times the static limit
    (the worst failure: the lowest failure per direction)."""
    st = docs["two"]["static"]["cases"]
    if case == "worst_failure":
        v = [min(FACTORS[name][c] * st[c]["limit_wind_speed_m_s"][i] for c in CASES[1:])
             for i in range(len(DIRECTIONS))]
    else:
        v = [FACTORS[name][case] * x for x in st[case]["limit_wind_speed_m_s"]]
    angles = plot_direction(DIRECTIONS, "marine")
    return {round(float(a), 6): x for a, x in zip(angles, v, strict=True)}


@pytest.mark.parametrize("case", ["intact", "worst_failure"])
def test_each_controller_is_drawn_at_its_own_limits(analyses, case):
    root, docs = analyses
    comp = stored_comparison([root / "two", root / "nmpc" / "capability.json"])
    assert list(comp.dynamic) == ["mbpid", "lmpc", "nmpc"]
    ax = plot_comparison(comp.static, comp.dynamic, comp.relation, case).axes[0]
    for name in FACTORS:
        got, want = _radii(ax, controller_label(name)), _expected(docs, name, case)
        assert got.keys() == want.keys()
        for a in want:
            assert got[a] == pytest.approx(want[a], rel=1e-9), (name, case, a)
    assert "Which controller holds the most weather" in ax.get_title()


def test_the_figures_are_written_for_intact_and_the_worst_failure(analyses, tmp_path):
    root, _ = analyses
    files = write_comparison(stored_comparison([root / "two", root / "nmpc"]), tmp_path)
    assert set(files) == {"intact", "worst_failure"}
    assert all(p.is_file() and p.stat().st_size > 0 for p in files.values())


def test_the_command_draws_and_prints_each_controllers_numbers(analyses, tmp_path):
    root, docs = analyses
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["capability", "--compare", str(root / "two"), str(root / "nmpc"),
                     "--out", str(tmp_path / "cmp")])
    assert code == 0
    assert (tmp_path / "cmp" / "figures" / "capability_controllers.png").is_file()
    text = out.getvalue()
    for name, sub in (("mbpid", "two"), ("lmpc", "two"), ("nmpc", "nmpc")):
        numbers = docs[sub]["dynamic"][name]["dnv_numbers"]
        assert f"{name}: {dnv_label(numbers, level=None)}" in text


def _mutated(root, tmp_path, key, value):
    doc = json.loads((root / "nmpc" / "capability.json").read_text())
    doc["settings"][key] = value
    p = tmp_path / "other.json"
    p.write_text(json.dumps(doc))
    return p


def _error(argv) -> tuple[int, list]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, err.getvalue().strip().splitlines()


def test_other_conditions_a_repeated_controller_and_a_missing_analysis_are_refused(analyses,
                                                                                   tmp_path):
    root, docs = analyses
    longer = {**docs["nmpc"]["settings"]["footprint"], "duration_s": 3600.0}
    cases = [
        ([str(root / "two"), str(_mutated(root, tmp_path, "footprint", longer))],
         "settings.footprint"),
        ([str(root / "two"), str(root / "two")], "controller 'mbpid' is in"),
        ([str(root / "two"), str(tmp_path / "none")], "cannot be read"),
    ]
    for paths, words in cases:
        code, lines = _error(["capability", "--compare", *paths, "--out", str(tmp_path / "o")])
        assert code == 2 and len(lines) == 1 and lines[0].startswith("vereniki: error: ")
        assert words in lines[0]
    code, lines = _error(["capability", "--compare", str(root / "two"), "--dynamic"])
    assert code == 2 and lines == ["vereniki: error: --compare draws finished analyses and runs "
                                   "nothing; drop --dynamic"]
    assert not (tmp_path / "o").exists()


def test_an_analysis_without_a_dynamic_part_is_refused(tmp_path):
    static_only = tmp_path / "static.json"
    static_only.write_text(json.dumps({"settings": {}, "static": {}, "dynamic": {}}))
    with pytest.raises(ValueError, match="holds no dynamic analysis"):
        stored_comparison([static_only])


def test_the_same_table_read_from_another_checkout_is_the_same_relation(analyses, tmp_path):
    root, docs = analyses
    moved = {**docs["nmpc"]["settings"]["relation"], "path": "/elsewhere/table.csv"}
    comp = stored_comparison([root / "two", _mutated(root, tmp_path, "relation", moved)])
    assert list(comp.dynamic) == ["mbpid", "lmpc", "nmpc"]
    other = {**moved, "rows": moved["rows"][:-1]}
    with pytest.raises(ValueError, match="settings.relation differs"):
        stored_comparison([root / "two", _mutated(root, tmp_path, "relation", other)])
