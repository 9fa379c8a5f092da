"""What ``vereniki run`` and the studies write: stems, formats, file modes, health, progress."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import re
import stat

import pytest

from sim.cli import main

RUN = ("run", "--task", "B", "--controller", "mbpid", "--calm", "--t-final", "2")


def _main(*argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


@pytest.fixture
def umask():
    old = os.umask(0o022)
    yield os.umask
    os.umask(old)


def _modes(root) -> dict:
    return {str(p.relative_to(root)): stat.S_IMODE(p.stat().st_mode)
            for p in root.rglob("*") if p.is_file()}


def test_the_stem_names_what_differs_and_an_existing_one_is_refused(tmp_path):
    code, out, err = _main(*RUN, "--no-plots", "--out", str(tmp_path), "--quiet")
    assert code == 0, err
    (first,) = tmp_path.glob("*.json")
    assert first.name.startswith("taskB_mbpid_s0_") and len(first.stem.split("_")[-1]) == 4
    assert first.name in out
    # the same choices: refused before the run, nothing written
    before = _modes(tmp_path)
    code, out, err = _main(*RUN, "--no-plots", "--out", str(tmp_path), "--quiet")
    assert code == 2 and "exists" in err and "--name" in err and "--overwrite" in err
    assert len(err.strip().splitlines()) == 1 and "energy" not in out
    assert _modes(tmp_path) == before
    assert _main(*RUN, "--no-plots", "--out", str(tmp_path), "--quiet", "--overwrite")[0] == 0
    # another seed, another mass factor, another setting: other stems
    _main(*RUN, "--no-plots", "--out", str(tmp_path), "--quiet", "--seed", "1")
    _main(*RUN, "--no-plots", "--out", str(tmp_path), "--quiet", "--mass-factor", "1.2")
    _main(*RUN, "--no-plots", "--out", str(tmp_path), "--quiet", "--set", "kp=0.004,0.004,0.005")
    stems = sorted(p.stem for p in tmp_path.glob("*.json"))
    assert len(stems) == 4 and sum(s.startswith("taskB_mbpid_s1_") for s in stems) == 1
    assert len({s.rsplit("_", 1)[1] for s in stems if "_s0_" in s}) == 3
    code, _, err = _main(*RUN, "--no-plots", "--out", str(tmp_path), "--quiet", "--name", "mine")
    assert code == 0, err
    assert (tmp_path / "mine.npz").is_file()
    code, _, err = _main(*RUN, "--out", str(tmp_path), "--quiet", "--name", "../elsewhere")
    assert code == 2 and "--name" in err


def test_csv_and_figure_formats(tmp_path):
    code, out, err = _main(*RUN, "--out", str(tmp_path), "--quiet", "--name", "r",
                           "--format", "csv", "--figure-format", "png,pdf,svg")
    assert code == 0, err
    for name, magic in (("r_path.png", b"\x89PNG"), ("r_path.pdf", b"%PDF"),
                        ("r_jets.svg", b"<?xml"), ("r_jets.pdf", b"%PDF")):
        assert (tmp_path / name).read_bytes().startswith(magic), name
    with open(tmp_path / "r.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][:4] == ["t [s]", "x [m]", "y [m]", "psi [rad]"]
    assert len(rows) == 22                                # header + 21 steps of 0.1 s
    assert "r.csv" in out
    code, _, err = _main(*RUN, "--out", str(tmp_path), "--figure-format", "png,gif")
    assert code == 2 and "'gif'" in err and "png, pdf, svg" in err


def test_an_absurd_gain_is_no_success(tmp_path):
    code, out, err = _main("run", "--task", "B", "--controller", "mbpid", "--calm", "--t-final",
                           "20", "--set", "kp=1e300,1e300,1e300", "--no-plots", "--quiet",
                           "--out", str(tmp_path))
    assert code == 1, err
    failures = next(ln for ln in out.splitlines() if "controller failures" in ln)
    assert "201 of 201 steps" in failures and "commonest" in failures and "solver_failed" in failures
    warnings = [ln for ln in err.splitlines() if ln.startswith("vereniki: warning: unhealthy")]
    assert len(warnings) == 2 and "100 % of the steps failed" in warnings[0]
    assert "kp=1e+300" in warnings[1]


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


def test_an_nmpc_run_says_which_solvers_ran(tmp_path):
    code, out, err = _main("run", "--task", "A", "--controller", "nmpc", "--t-final", "2",
                           "--calm", "--no-plots", "--quiet", "--out", str(tmp_path), "--name",
                           "nmpc", "--set", "codegen=false", "--set", "horizon=8")
    assert code == 0, err
    assert re.search(r"^  solvers +in-memory: codegen=False$", out, re.M), out
    record = json.loads((tmp_path / "nmpc.json").read_text())
    assert record["config"]["controller_solvers"] == "in-memory: codegen=False"
    _main(*RUN, "--no-plots", "--quiet", "--out", str(tmp_path), "--name", "pid")
    assert "controller_solvers" not in json.loads((tmp_path / "pid.json").read_text())["config"]


def test_the_run_record_says_healthy(tmp_path):
    _main(*RUN, "--no-plots", "--quiet", "--out", str(tmp_path), "--name", "ok")
    assert json.loads((tmp_path / "ok.json").read_text())["healthy"] is True
    code, _, _ = _main(*RUN, "--no-plots", "--quiet", "--out", str(tmp_path), "--name", "bad",
                       "--set", "kp=1e300,1e300,1e300")
    bad = json.loads((tmp_path / "bad.json").read_text())
    assert code == 1 and bad["healthy"] is False and bad["metrics"]["healthy"] is False
    assert bad["metrics"]["failure_reason"].startswith("solver_failed")


def test_off_a_terminal_a_run_reports_progress_and_quiet_silences_it(tmp_path):
    code, _, err = _main("run", "--task", "B", "--controller", "mbpid", "--calm", "--t-final",
                         "60", "--no-plots", "--out", str(tmp_path))
    assert code == 0
    lines = [ln for ln in err.splitlines() if ln.startswith("[run] ")]
    assert len(lines) >= 10 and lines[-1].startswith("[run] 601/601 steps (100 %)")
    assert all("elapsed" in ln and "ETA" in ln and "0 failed" in ln for ln in lines)
    _, _, err = _main("run", "--task", "B", "--controller", "mbpid", "--calm", "--t-final", "60",
                      "--no-plots", "--out", str(tmp_path), "--quiet", "--overwrite")
    assert "[run]" not in err


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o027, 0o640)])
def test_every_file_gets_the_users_umask(tmp_path, umask, mask, mode):
    umask(mask)
    run = tmp_path / "run"
    code, _, err = _main(*RUN, "--out", str(run), "--quiet", "--format", "csv",
                         "--figure-format", "png,pdf,svg")
    assert code == 0, err
    camp = tmp_path / "campaign"
    code, _, err = _main("compare", "--task", "B", "--controllers", "mbpid", "--seeds", "1",
                         "--t-final", "5", "--calm", "--jobs", "1", "--quiet", "--out", str(camp))
    assert code == 0, err
    cap = tmp_path / "capability"
    code, _, err = _main("capability", "--directions", "0,90", "--quiet", "--out", str(cap))
    assert code == 0, err
    modes = {**_modes(run), **{f"campaign/{k}": v for k, v in _modes(camp).items()},
             **{f"capability/{k}": v for k, v in _modes(cap).items()}}
    for name in ("campaign/metrics.json", "campaign/report.md", "capability/capability.json",
                 "capability/capability.md", "capability/figures/capability_polar.png"):
        assert name in modes
    assert sum(k.endswith(".csv") for k in modes) == 1 and len(modes) >= 18
    assert {k: v for k, v in modes.items() if v != mode} == {}


def test_a_campaign_shows_the_flag_per_cell_and_run(tmp_path):
    code, out, err = _main("compare", "--task", "B", "--controllers", "mbpid", "--seeds", "1",
                           "--t-final", "5", "--calm", "--jobs", "1", "--quiet", "--no-figures",
                           "--set", "mbpid.kp=1e300,1e300,1e300", "--out", str(tmp_path))
    assert code == 0, err
    m = json.loads((tmp_path / "metrics.json").read_text())
    cell = m["performance"]["B"]["mbpid"]
    assert cell["healthy"] is False and cell["n_unhealthy"] == 1
    assert m["campaign"]["n_unhealthy"] == 1
    (failure,) = m["failures"]
    assert failure["healthy"] is False
    assert "unhealthy" in (tmp_path / "report.md").read_text()


def test_capability_dynamic_prints_the_static_summary_then_the_plan_then_progress(tmp_path):
    buf = io.StringIO()                  # stdout and stderr in one stream: their order shows
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        code = main(["capability", "--dynamic", "--directions", "0", "--duration", "10",
                     "--settling-time", "5", "--jobs", "1", "--out", str(tmp_path)])
    assert code == 0, buf.getvalue()
    lines = buf.getvalue().splitlines()
    first = {key: next(i for i, ln in enumerate(lines) if ln.startswith(key))
             for key in ("static capability,", "  - intact: DP number",
                         "[capability dynamic] plan: about ", "[capability dynamic] ",
                         "dynamic capability, lmpc")}
    plan = lines[first["[capability dynamic] plan: about "]]
    assert " runs of 10 s simulated (lmpc" in plan and "roughly " in plan
    progress = [ln for ln in lines if re.match(r"\[capability dynamic\] \d+/\d+ runs", ln)]
    assert progress and "ETA" in progress[-1] and "failed" in progress[-1]
    assert (first["static capability,"] < first["  - intact: DP number"]
            < first["[capability dynamic] plan: about "]
            < lines.index(progress[0]) < first["dynamic capability, lmpc"])
