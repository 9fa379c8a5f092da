"""sim.study.notebooks.nmpc_solvers and sim.study.notebooks.nmpc_bench: which solver the
notebooks' NMPC runs use, step times per solver, the codegen walk-through (build, cache, same
answers) and the solver benchmark's saved tables and sentences.

Compiling is kept to the small configuration QUICK_CODEGEN (10 intervals at -O0, seconds; the
same one tests/ocp/test_nmpc_codegen.py compiles, so a shared cache is reused) and skipped, with the
reason printed, only where no C compiler exists.
"""

import json
import math

import casadi as ca
import numpy as np
import pytest

import codegen
from sim.study.notebooks import nmpc_bench as nb
from sim.study.notebooks import nmpc_solvers as ns
from sim.study.notebooks import plots as nbp
from sim.study.notebooks.controller_runs import step_time_stats
from sim.study.notebooks.sentences import step_time_conclusions


def tiny_function(name="tiny", k=2.0):
    x = ca.SX.sym("x", 3)
    y = ca.SX.sym("y")
    return ca.Function(name, [x, y], [k * x * y, ca.sumsqr(x)], ["x", "y"], ["z", "n"])


def test_compare_functions_reports_the_largest_difference_per_output():
    args = [np.array([1.0, 2.0, 3.0]), 2.0]
    same = ns.compare_functions(tiny_function(), tiny_function("other"), args)
    assert same["max_abs_diff_all"] == 0.0
    assert same["max_abs_diff"] == {"z": 0.0, "n": 0.0}
    off = ns.compare_functions(tiny_function(), tiny_function("off", k=2.5), args)
    assert off["max_abs_diff"]["z"] == pytest.approx(0.5 * 3 * 2)
    assert off["max_abs_diff"]["n"] == 0.0
    assert off["reference_ms"] >= 0.0 and off["other_name"] == "off"


# --- which solver the runs use ------------------------------------------------------------------

def test_variant_of_reads_the_final_config():
    class R:
        config = {"controller_config": {"codegen": True}}

    assert ns.variant_of(R) == ns.GENERATED
    R.config = {"controller_config": {"codegen": False}}
    assert ns.variant_of(R) == ns.IN_MEMORY


def test_quick_mode_runs_the_nmpc_in_memory_when_its_solvers_are_not_compiled(tmp_path,
                                                                              monkeypatch):
    monkeypatch.setenv("VERENIKI_CACHE_DIR", str(tmp_path))          # an empty cache
    monkeypatch.setenv("VERENIKI_NMPC_CODEGEN", "1")                 # the project's default
    if not codegen.have_compiler():
        settings, notes = ns.run_settings(quick=True)
        assert settings == {"codegen": False} and "No C compiler" in notes[0]
        return
    settings, notes = ns.run_settings(quick=True)
    assert settings == {"codegen": False}
    assert "Quick mode" in notes[0] and "solve in memory" in notes[0]
    # the full mode keeps the default (it compiles, once)
    settings, notes = ns.run_settings(quick=False)
    assert settings == {} and "compiled once, by the first run" in notes[0]
    monkeypatch.setenv("VERENIKI_NMPC_CODEGEN", "0")
    settings, notes = ns.run_settings(quick=True)
    assert settings == {} and "VERENIKI_NMPC_CODEGEN=0" in notes[0]


def test_step_times_of_a_variant_that_cannot_run_and_of_a_reused_run():
    variants = {ns.GENERATED: "no compiler in this test", ns.IN_MEMORY: {"codegen": False}}
    st = ns.step_times("B", seed=1, t_final=3.0, variants=variants)
    assert st.stats[ns.GENERATED] == "no compiler in this test"
    assert st.reference == ns.IN_MEMORY
    r = st.results[ns.IN_MEMORY]
    assert st.period_s == r.config["control_dt_s"] == 1.0
    assert st.step_times[ns.IN_MEMORY].shape == (4,)
    assert st.stats[ns.IN_MEMORY]["n"] == 4
    # an NMPC run of the same task, seed and duration stands for its variant
    again = ns.step_times("B", seed=1, t_final=3.0, variants=variants, reuse=r)
    assert again.results[ns.IN_MEMORY] is r
    # ... not one of another duration or seed
    other = ns.step_times("B", seed=2, t_final=3.0, variants=variants, reuse=r)
    assert other.results[ns.IN_MEMORY] is not r


# --- the walk-through ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def compiler():
    if not codegen.have_compiler():
        reason = "no working C compiler: generated solvers cannot be built"
        print(f"SKIP: {reason}")
        pytest.skip(reason)


def test_quick_walkthrough_builds_the_small_nmpc_and_reuses_it(compiler, tmp_path, monkeypatch):
    monkeypatch.setenv("VERENIKI_CACHE_DIR", str(tmp_path))
    demo = ns.codegen_demo(quick=True)
    assert demo.controller.config.horizon == ns.QUICK_CODEGEN["horizon"]
    assert "Quick mode" in demo.note and not demo.controller.config.codegen
    assert set(ns.missing_solvers(demo.controller)) == set(demo.specs)
    builds, notes = ns.build_solvers(demo)
    assert set(builds) == set(demo.specs) and len(notes) == len(demo.specs)
    assert ns.missing_solvers(demo.controller) == []
    again, notes = ns.build_solvers(demo)
    assert all(b.reused for b, _ in again.values())
    assert all("loaded from the cache without compiling" in n for n in notes)
    info = ns.manifest_summary(next(iter(again.values()))[0])
    assert any(name.endswith(".so") for name in info["files"]) and "key" in info["manifest"]
    # the registry's factory finds the same entries and hands them to the NMPC
    ctrl, status = ns.generated_controller(demo)
    assert status.startswith("codegen_status: generated")
    assert all(ctrl.codegen_builds[s].reused for s in demo.specs)
    # and the generated solver answers as the in-memory one on the same inputs
    solver = next(iter(demo.specs))
    fn = demo.specs[solver][0]
    for warm in (False, True):
        cmp = ns.compare_functions(fn, again[solver][0].function,
                                   ns.nmpc_ocp_inputs(demo.controller, "A", warm, demo.specs),
                                   repeats=1)
        assert cmp["max_abs_diff_all"] <= 1e-8
    # the full walk-through is the project's configuration
    table = ns.functions_table(demo.specs)
    assert table.count("\n") == 1 + len(demo.specs) and "x0 (12)" in table


def test_walkthrough_uses_the_projects_nmpc_when_it_is_compiled(compiler, tmp_path, monkeypatch):
    monkeypatch.setenv("VERENIKI_CACHE_DIR", str(tmp_path))
    full = ns.codegen_demo(quick=False)
    assert full.controller.config.horizon == ns.make_nmpc(codegen=False).config.horizon
    # the converged mode: its in-memory solvers are the generated ones' own
    assert full.settings == {"mode": "converged"} and full.controller.config.mode == "converged"


# --- the benchmark's results --------------------------------------------------------------------

def bench(ratio_rti, ratio_conv, nmpc_ms):
    def entry(ms, ratio):
        return {"median_ms": ms, "p90_ms": 1.2 * ms, "max_ms": 2 * ms, "iterations_median": 3,
                "final_error_m": 0.01, "max_bound_violation": 0.0, "ratio_to_ipopt": ratio}

    ip = 100.0
    rti = entry(ip / ratio_rti, ratio_rti)
    rti["two_cores"] = {"single_solves_per_s": 100.0, "parallel_solves_per_s": 180.0}
    return {"machine": {"cpu": "Test CPU", "cores": 2, "casadi": "3.8.2", "flags": ["-O2"]},
            "benchmark_ocp": {"ipopt_inmemory": entry(ip, 1.0), "inmemory": entry(50.0, 2.0),
                              "generated_converged": entry(ip / ratio_conv, ratio_conv),
                              "generated_rti": rti},
            "project_nmpc": {"ipopt_inmemory": entry(300.0, 1.0),
                             "generated_converged": entry(nmpc_ms, 300.0 / nmpc_ms)}}


def test_solver_bench_sentences_hold_or_miss_the_targets_from_the_numbers():
    text = " ".join(nb.solver_bench_conclusions(bench(65.0, 12.0, 10.0)))
    assert "generated C, real-time iteration is 65.0 × faster than IPOPT" in text
    assert "meets the 60 × target" in text and "meets the 10 × target" in text
    assert "spends 1.00 % of its 1 s control period solving at the median step — meets the 2 %" in text
    assert "Test CPU (2 cores), CasADi 3.8.2, compiler flags -O2" in text
    assert "solve 180 times per second in total, against 100 for one loop alone (1.80 ×)" in text
    text = " ".join(nb.solver_bench_conclusions(bench(30.0, 5.0, 40.0)))
    assert "misses the 60 × target" in text and "misses the 10 × target" in text
    assert "spends 4.00 %" in text and "misses the 2 % target" in text
    table = nb.solver_bench_table(bench(65.0, 12.0, 10.0), "benchmark_ocp")
    assert len(table.splitlines()) == 6 and "| IPOPT in memory | 100 |" in table
    fig = nbp.plot_solver_bench(bench(65.0, 12.0, 10.0))
    assert len(fig.axes) == 2 and nbp.png_bytes(fig, dpi=30).startswith(b"\x89PNG")


def test_solver_bench_reads_saved_results(tmp_path):
    p = tmp_path / "solver_bench.json"
    p.write_text(json.dumps(bench(65.0, 12.0, 10.0)))
    res = nb.solver_bench(path=p)
    assert res.data == bench(65.0, 12.0, 10.0)
    assert "Saved results" in res.notes[0]


def test_solver_bench_without_results_says_how_to_produce_them_and_runs_nothing(tmp_path,
                                                                                monkeypatch):
    def no_run(*args, **kwargs):
        raise AssertionError("the study module ran a process")

    monkeypatch.setattr("subprocess.run", no_run)
    monkeypatch.setattr("subprocess.Popen", no_run)
    res = nb.solver_bench(path=tmp_path / "missing.json")
    assert res.data is None and len(res.notes) == 1
    assert "does not exist" in res.notes[0] and "python benchmarks/solver_bench.py" in res.notes[0]
    assert nb.solver_bench_path().parts[-3:] == ("benchmarks", "results", "solver_bench.json")
    assert ns.solver_bench is nb.solver_bench         # the notebooks' old entry point


def test_step_time_sentences_compare_with_the_in_memory_solver():
    fast = step_time_stats([0.01] * 10, period_s=1.0)
    slow = step_time_stats([0.04] * 10, period_s=1.0)
    text = " ".join(step_time_conclusions({ns.GENERATED: fast, ns.IN_MEMORY: slow},
                                             reference=ns.IN_MEMORY))
    assert f"{ns.GENERATED} is 4.0 × faster than {ns.IN_MEMORY}" in text
    assert math.isclose(fast["median_pct_of_period"], 1.0)
