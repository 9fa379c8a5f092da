"""The NMPC run benchmarks refuse bad input before any run, in one line with exit 2, and leave
no results file (``benchmarks/nmpc_step_kinds.py``, ``benchmarks/nmpc_feedback_latency.py``,
``benchmarks/fatrop_derivatives.py``, ``benchmarks/sea_plan.py``, ``benchmarks/nmpc_run_cpu.py``,
``benchmarks/nmpc_horizon.py``)."""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCH))

import fatrop_derivatives  # noqa: E402
import nmpc_feedback_latency  # noqa: E402
import nmpc_horizon  # noqa: E402
import nmpc_run_cpu  # noqa: E402
import nmpc_step_kinds  # noqa: E402
import sea_plan  # noqa: E402


@pytest.mark.parametrize("module,args,fragment", [
    (nmpc_step_kinds, ["--t-final", "inf"], "--t-final=inf is not finite"),
    (nmpc_step_kinds, ["--t-final", "1e9"], "outside the allowed range [2, 86400] s"),
    (nmpc_step_kinds, ["--set", "nonsense=1"], "'nonsense' is not known"),
    (nmpc_step_kinds, ["--compare", "rti_last_violation=-1"], "rti_last_violation"),
    (nmpc_step_kinds, ["--repeats", "0"], "--repeats=0 is not allowed"),
    (nmpc_step_kinds, ["--set", "mode=converged", "--set", "rti_feedback=predictor"],
     "applies to mode='rti' only"),
    (nmpc_feedback_latency, ["--t-final", "nan"], "--t-final=nan is not finite"),
    (nmpc_feedback_latency, ["--t-final", "1"], "outside the allowed range [2, 86400] s"),
    (nmpc_feedback_latency, ["--seeds", "a,b"], "comma-separated integers"),
    (fatrop_derivatives, ["--seeds", "0,x"], "comma-separated integers"),
    (fatrop_derivatives, ["--t-final", "inf"], "--t-final=inf is not finite"),
    (fatrop_derivatives, ["--rounds", "0"], "--rounds 0: at least 1"),
    (sea_plan, ["--repeats", "0"], "--repeats=0 is not allowed"),
    (nmpc_run_cpu, ["--repeats", "0"], "--repeats=0 is not allowed"),
    (nmpc_run_cpu, ["--seeds", "0,x"], "comma-separated integers"),
    (nmpc_run_cpu, ["--set", "nonsense=1"], "'nonsense' is not known"),
    (nmpc_run_cpu, ["--compare", "host_blas=/no/such/build"], "host_blas"),
    (nmpc_horizon, ["--horizons", "40,x"], "comma-separated integers"),
    (nmpc_horizon, ["--horizons", "40,0"], "horizon=0 is not allowed"),
    (nmpc_horizon, ["--horizons", "30,30"], "each horizon once"),
    (nmpc_horizon, ["--seeds", "0"], "--seeds=0 is not allowed"),
    (nmpc_horizon, ["--t-final", "nan"], "outside the allowed range [2, 86400] s"),
    (nmpc_run_cpu, ["--compare-controller", "lmpc"], "--compare-controller 'lmpc' is not allowed"),
    # the export reproduces the QP feedback alone: refused before the build, not after it
    (nmpc_run_cpu, ["--compare-controller", "nmpc-c", "--set", "rti_feedback=predictor"],
     "rti_feedback='predictor' is not allowed in an export"),
])
def test_bad_input_gives_exit_2_one_line_and_no_file(module, args, fragment, tmp_path, capsys):
    out = tmp_path / "result.json"
    assert module.main([*args, "--out", str(out)]) == 2
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.strip()]
    assert len(lines) == 1 and fragment in lines[0], lines
    assert not out.exists()


def test_the_run_cpu_benchmark_reports_progress_off_a_terminal_pair_by_pair(monkeypatch, capsys):
    # its runs are child processes of minutes in all: stubbed here, the order and the lines kept
    calls = []

    def run_cpu(t_final, seed, variant, out_dir):
        calls.append((t_final, seed, variant[0], tuple(variant[1])))
        return 4.0 + t_final / 600.0, 0.05 + t_final / 600.0 + 0.01 * len(calls), {}

    monkeypatch.setattr(nmpc_run_cpu, "run_cpu", run_cpu)
    rows = nmpc_run_cpu.measure([0, 1], 2, [("nmpc", []), ("nmpc-c", [])], "unused")
    err = capsys.readouterr().err.splitlines()
    # two compiles, then per seed and repeat both variants (a 600 s run and its 1 s run each)
    assert len(calls) == 2 + 2 * 2 * 2 * 2
    # each variant's controller runs its own runs, the order alternating from repeat to repeat
    assert [c[2] for c in calls[:2]] == ["nmpc", "nmpc-c"]
    assert [c[2] for c in calls[2:10:2]] == ["nmpc", "nmpc-c", "nmpc-c", "nmpc"]
    assert [c[0] for c in calls[2:6]] == [600.0, 1.0, 600.0, 1.0]
    assert err[-1].startswith("[nmpc_run_cpu] 10/10 pairs (100 %)") and "0 failed" in err[-1]
    # the figure is the 600 s run's CPU less the 1 s run's, per seed and variant, and the same of
    # their loops (the least of each over the repeats)
    assert [r["beyond_startup_s"] for r in rows[0]] == pytest.approx([1.0 - 1.0 / 600.0] * 2)
    for r in rows[0] + rows[1]:
        assert r["loop_600s_s"] == min(r["all_loop_600s_s"]) and len(r["all_loop_1s_s"]) == 2
        assert r["loop_beyond_s"] == pytest.approx(r["loop_600s_s"] - r["loop_1s_s"])
    s = nmpc_run_cpu.summary(rows[0])
    assert s["loop_beyond_median_s"] == statistics.median(r["loop_beyond_s"] for r in rows[0])


def test_the_horizon_benchmark_alternates_the_horizons_and_compares_with_the_first(monkeypatch,
                                                                                   tmp_path):
    # its runs are 600 s closed loops: stubbed, each horizon's E 1 % lower per interval less
    calls = []

    def run(task, aggressiveness, horizon, seed, t_final):
        calls.append((task, aggressiveness, horizon, seed, t_final))
        e = 1e8 * (1.0 - 0.01 * (40 - horizon)) + seed
        # d_max falls with the scale as s^-1.5; a shorter horizon needs a larger scale
        d_max = 13.0 * (0.19 * 40 / horizon / aggressiveness) ** 1.5
        return {"status": "ok", "failed_steps": seed, "cpu_s": horizon / 40.0 + seed,
                "E_J": e, "G": 100.0, "PI": e * 1e-6, "d_max_m": d_max}

    monkeypatch.setattr(nmpc_horizon, "run", run)
    out = tmp_path / "h.json"
    assert nmpc_horizon.main(["--horizons", "40,30", "--seeds", "2", "--out", str(out)]) == 0
    # one 1 s compile run per horizon, then per case and seed both horizons, the order turned
    assert [(c[2], c[4]) for c in calls[:2]] == [(40, 1.0), (30, 1.0)]
    fixed = calls[2:2 + len(nmpc_horizon.CASES) * 2 * 2]
    assert [c[2] for c in fixed[:4]] == [40, 30, 30, 40] and {c[4] for c in fixed} == {600.0}
    assert {(c[0], c[1]) for c in fixed} == {(t, a) for _, t, a in nmpc_horizon.CASES}
    doc = json.loads(out.read_text())
    # the protocol's case: each horizon searched on seed 0, then every seed at its own scale
    for n, want in ((40, 0.19), (30, 0.19 * 40 / 30)):
        found = doc["searches"][str(n)]
        assert found["matched"] and found["aggressiveness"] == pytest.approx(want, rel=0.05)
    matched = [r for r in doc["runs"] if r["case"] == nmpc_horizon.MATCHED]
    assert len(matched) == 4 and {r["horizon"] for r in matched} == {40, 30}
    for r in matched:
        assert r["aggressiveness"] == doc["searches"][str(r["horizon"])]["aggressiveness"]
    assert set(doc["summary"]) == {c[0] for c in nmpc_horizon.CASES} | {nmpc_horizon.MATCHED}
    for label, *_ in nmpc_horizon.CASES:
        short, ref = doc["summary"][label]["30"], doc["summary"][label]["40"]
        assert ref["relative"]["E_J"] == 0.0
        assert short["relative"]["E_J"] == pytest.approx(-0.1, rel=1e-6)
        assert short["cpu_least_s"] == 0.75 and short["cpu_median_s"] == pytest.approx(1.25)
        assert short["failed_steps"] == 1 and short["seeds"] == 2


def test_solver_bench_keeps_the_other_problems_sections_of_as_many_steps():
    import solver_bench

    old = {"machine": {"date": "then"}, "steps": 150, "benchmark_ocp": {"acados": {}},
           "acados_checks": {"equivalence": True}, "profile": {"rti_total_ms": 1.0},
           "project_nmpc": {"old": {}}, "project_nmpc_sea": {"old": {}}}
    kept = solver_bench.kept_sections(old, ["project_nmpc", "project_nmpc_sea"], 150)
    assert kept == {"benchmark_ocp": {"acados": {}}, "acados_checks": {"equivalence": True},
                    "profile": {"rti_total_ms": 1.0},
                    "kept": {"problems": ["benchmark_ocp"], "from": "then"}}
    # the project NMPC's kept, the benchmark OCP's run now: no acados checks of another run
    kept = solver_bench.kept_sections(old, ["benchmark_ocp"], 150)
    assert set(kept) == {"project_nmpc", "project_nmpc_sea", "kept"}
    # another number of steps: nothing is kept
    assert solver_bench.kept_sections(old, ["project_nmpc"], 20) == {}


def test_solver_bench_keep_refuses_a_run_that_would_lose_the_saved_sections(tmp_path, capsys):
    import solver_bench

    saved = tmp_path / "solver_bench.json"
    text = json.dumps({"machine": {}, "steps": 150, "benchmark_ocp": {"acados": {}}})
    saved.write_text(text)
    assert solver_bench.main(["--problems", "project_nmpc", "--keep", "--quick",
                              "--out", str(tmp_path)]) == 2
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.strip()]
    assert len(lines) == 1 and "has benchmark_ocp of 150 steps and this run 20" in lines[0], lines
    assert saved.read_text() == text
