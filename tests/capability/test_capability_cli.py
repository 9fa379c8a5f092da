"""``vereniki capability``: a real quick run (files, schema, resume), and bad input."""

import contextlib
import io
import json

import jsonschema
import pytest

from sim.cli import main
from sim.study.capability import (
    CASES,
    QUICK_DIRECTIONS,
    CapabilityConfig,
    curves_entry,
    run_capability,
)
from sim.study.capability.report import SCHEMA_PATH, load_schema, validate


def _cli(*argv):
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cap") / "quick"
    code, stdout, stderr = _cli("capability", "--quick", "--quiet", "--out", str(out))
    return out, code, stdout, stderr


def test_quick_run_writes_report_json_and_figures(quick_run):
    out, code, stdout, stderr = quick_run
    assert code == 0, stderr
    for name in ("capability.json", "capability.md", "figures/capability_polar.png",
                 "figures/capability_utilisation.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert "worst single failure: DP number" in stdout
    md = (out / "capability.md").read_text()
    assert "| direction [deg] | intact | jet A failed |" in md
    assert md.count("\n| ") == len(QUICK_DIRECTIONS) + 1


def test_json_follows_the_schema_and_the_contract(quick_run):
    out = quick_run[0]
    doc = json.loads((out / "capability.json").read_text())
    jsonschema.Draft202012Validator(json.loads(SCHEMA_PATH.read_text())).validate(doc)
    st = doc["static"]
    assert st["directions_deg"] == list(QUICK_DIRECTIONS)
    assert list(st["cases"]) == list(CASES)
    for entry in [*st["cases"].values(), st["worst_failure"]]:
        assert len(entry["limit_wind_speed_m_s"]) == len(entry["dp_number"]) == 12
        assert all(len(row) == 3 for row in entry["utilisation"])
    s = doc["settings"]
    assert s["relation_file"].endswith("dnv_st_0111_table_2_1.csv")
    assert s["current_speed_m_s"] is None and s["current"] == "table"
    assert s["utilisation_limit"] == 0.8 and s["thrust_loss"] == 1.0
    assert [r["current_m_s"] for r in s["relation"]["rows"]][:3] == [0.25, 0.5, 0.75]
    # A, C: the environment from within +-30 deg of the bow, i.e. going towards 150..210 deg
    bow = [i for i, d in enumerate(st["directions_deg"]) if 150 <= d <= 210]
    intact, worst = st["cases"]["intact"]["dp_number"], st["worst_failure"]["dp_number"]
    assert st["dnv_numbers"] == {"A": min(intact[i] for i in bow), "B": min(intact),
                                 "C": min(worst[i] for i in bow), "D": min(worst)}
    assert s["footprint"]["radius_m"] == 5.0 and s["footprint"]["heading_tolerance_deg"] == 10.0
    assert doc["dynamic"] == {}


def test_schema_rejects_a_broken_document(quick_run):
    doc = json.loads((quick_run[0] / "capability.json").read_text())
    del doc["static"]["cases"]["jet_B_failed"]
    with pytest.raises(ValueError, match="jet_B_failed"):
        validate(doc)
    doc = json.loads((quick_run[0] / "capability.json").read_text())
    doc["static"]["cases"]["intact"]["dp_number"][0] = 1.5
    assert list(jsonschema.Draft202012Validator(load_schema()).iter_errors(doc))


def test_resume_reuses_the_static_result_only_with_the_same_settings(quick_run, tmp_path):
    out = quick_run[0]
    before = json.loads((out / "capability.json").read_text())["static"]
    again = run_capability(CapabilityConfig(directions_deg=QUICK_DIRECTIONS), out, resume=True,
                           progress=False)
    assert again.reused_static and again.document["static"]["cases"] == before["cases"]
    other = run_capability(CapabilityConfig(directions_deg=QUICK_DIRECTIONS,
                                            utilisation_limit=0.7), out, resume=True,
                           progress=False)
    assert not other.reused_static
    assert (other.document["static"]["cases"]["intact"]["limit_wind_speed_m_s"]
            < before["cases"]["intact"]["limit_wind_speed_m_s"])


def test_a_dynamic_runner_fills_the_documented_slot(tmp_path):
    def runner(config, static, out_dir, **kw):
        curves = {c: static.curves[c] for c in ("intact",)}
        return {ctrl: {**curves_entry(curves), "runs": [], "footprint": config.footprint()}
                for ctrl in config.controllers}

    cfg = CapabilityConfig(directions_deg=(0.0, 90.0), dynamic=True, controllers=("lmpc",))
    res = run_capability(cfg, tmp_path, progress=False, dynamic_runner=runner)
    assert list(res.document["dynamic"]) == ["lmpc"]
    assert "## Dynamic capability: lmpc" in (tmp_path / "capability.md").read_text()


BAD = [
    (("--directions", ""), "--directions"),
    (("--directions", "0,0"), "--directions"),
    (("--directions", "-10"), "--directions"),
    (("--direction-step", "0"), "--direction-step"),
    (("--utilisation", "0"), "--utilisation"),
    (("--utilisation", "1.01"), "--utilisation"),
    (("--current", "-0.1"), "--current"),
    (("--wave-spectrum", "storm"), "--wave-spectrum"),
    (("--dynamic", "--controller", "nope"), "controller"),
    (("--controller", "lmpc"), "--controller"),
    (("--dynamic", "--footprint-radius", "0"), "--footprint-radius"),
    (("--dynamic", "--heading-tolerance", "181"), "--heading-tolerance"),
    (("--dynamic", "--duration", "100", "--settling-time", "200"), "--settling-time"),
    (("--jobs", "0"), "--jobs"),
    (("--thrust-loss", "0"), "--thrust-loss"),
    (("--thrust-loss", "1.5"), "--thrust-loss"),
    (("--relation", "dvn"), "neither a shipped relation (dnv, pm)"),
    (("--current", "1.2"), "--current"),
]


@pytest.mark.parametrize("argv,name", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_is_one_line_exit_2(tmp_path, argv, name):
    code, stdout, stderr = _cli("capability", *argv, "--out", str(tmp_path / "o"))
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1, stderr
    assert lines[0].startswith("vereniki: error: ") and name in lines[0]
    assert not (tmp_path / "o" / "capability.json").exists()


@pytest.mark.parametrize("argv,path,current", [
    (("--relation", "pm"), "beaufort_wmo_pm.csv", "current 0.514 m/s (constant)"),
    (("--current", "0.3"), "dnv_st_0111_table_2_1.csv", "current 0.3 m/s (constant)"),
])
def test_pm_relation_and_an_explicit_constant_current(tmp_path, argv, path, current):
    code, stdout, stderr = _cli("capability", *argv, "--directions", "180", "--cases", "intact",
                                "--quiet", "--out", str(tmp_path / "o"))
    assert code == 0, stderr
    doc = json.loads((tmp_path / "o" / "capability.json").read_text())
    assert doc["settings"]["relation_file"].endswith(path) and current in stdout
    assert doc["settings"]["current"] == "constant"
    assert doc["static"]["dnv_numbers"]["A"] == doc["static"]["cases"]["intact"]["dp_number"][0]
    assert "DP capability-L1(" in stdout


def test_malformed_relation_file_is_one_line_naming_the_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("beaufort,wind_speed_m_s,hs_m,tp_s\n0,1,0,1\n1,-2,0,1\n")
    code, _, stderr = _cli("capability", "--relation", str(bad), "--out", str(tmp_path / "o"))
    assert code == 2 and stderr.count("\n") == 1
    assert "relation=" in stderr and "line 3" in stderr


def test_api_rejects_bad_settings():
    for kw, name in [({"directions_deg": ()}, "directions_deg"),
                     ({"utilisation_limit": 0.0}, "utilisation_limit"),
                     ({"current_speed_m_s": -1.0}, "current_speed_m_s"),
                     ({"controllers": ("nope",)}, "controller"),
                     ({"dynamic": True}, "controllers"),
                     ({"seed0": -1}, "seed0"),
                     ({"relation_file": "/no/such.csv"}, "relation")]:
        with pytest.raises(ValueError, match=name):
            CapabilityConfig(**kw).relation()
