"""The docs' performance page is generated from results JSONs: a hand-made file of a known
benchmark gives its tailored table, any other file a generic one with its machine, and a known
benchmark without its file is stated, not an error."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def hook():
    path = ROOT / "docs" / "hooks" / "performance.py"
    spec = importlib.util.spec_from_file_location("performance_hook", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


MACHINE = {"cpu": "Test CPU 9000", "cores": 2, "simd": ["SSE42", "AVX2"], "python": "3.11.0",
           "numpy": "2.0.0", "casadi": "3.8.2", "date": "2000-01-02T03:04:05+00:00"}


def _table_rows(text: str) -> list[list[str]]:
    return [[c.strip() for c in line.strip().strip("|").split("|")]
            for line in text.splitlines() if line.startswith("|") and "---" not in line]


def _scripts(root: Path, *names: str) -> None:
    (root / "benchmarks").mkdir(parents=True, exist_ok=True)
    for name in names:
        (root / "benchmarks" / f"{name}.py").write_text("")


def test_known_benchmark_gets_its_table_and_machine(hook, tmp_path):
    doc = {"machine": MACHINE, "repeats": 3,
           "rows": [{"what": "part one", "cpu_s": 0.25, "wall_s": 0.5, "solves": 4,
                     "cpu_ms_per_solve": 62.5}]}
    (tmp_path / "capability_static.json").write_text(json.dumps(doc))
    _scripts(tmp_path, "solver_bench")
    text = hook.render_results(tmp_path, root=tmp_path)
    rows = _table_rows(text)
    assert ["part one", "0.25", "0.5", "4", "62.5"] in rows
    assert ["CPU", "Test CPU 9000"] in rows
    assert ["SIMD", "SSE42, AVX2"] in rows
    assert "Median of 3 repeats" in text
    assert "2000-01-02" not in text             # the page shows the machine, not a date
    # the other known benchmarks are stated as missing, with the command that writes them
    assert "no `benchmarks/results/solver_bench.json`" in text
    assert "`python benchmarks/solver_bench.py` writes it" in text


def _run_row(seed, full, short, p50):
    return {"seed": seed, "cpu_600s_s": full, "cpu_1s_s": short, "beyond_startup_s": full - short,
            "steps_ms": {"solve_time_median_ms": p50, "solve_time_p99_ms": 25.0,
                         "feedback_time_p50_ms": p50 / 2, "feedback_time_p99_ms": 24.0,
                         "feedback_time_max_ms": 300.0}}


def test_run_cpu_table_shows_both_interleaved_variants(hook, tmp_path):
    doc = {"machine": MACHINE, "command": "base", "repeats": 3, "runs": [_run_row(0, 5.0, 3.75, 1.3)],
           "beyond_startup_median_s": 1.25, "beyond_startup_max_s": 1.25,
           "compare": {"command": "host", "runs": [_run_row(0, 4.5, 3.625, 1.1)],
                       "beyond_startup_median_s": 0.875, "beyond_startup_max_s": 0.875}}
    (tmp_path / "nmpc_run_cpu.json").write_text(json.dumps(doc))
    text = hook.render_results(tmp_path, root=tmp_path)
    rows = _table_rows(text)
    assert ["`base`", "0", "5.000", "3.750", "1.250", "1.30 / 25.0", "0.65 / 24.0 / 300"] in rows
    assert ["`host`", "0", "4.500", "3.625", "0.875", "1.10 / 25.0", "0.55 / 24.0 / 300"] in rows
    assert "the least of 3 runs each, the two variants interleaved" in text
    assert "`host`: median 0.875 s" in text
    # without the repeats key, each seed's list of runs says how many there were
    del doc["repeats"], doc["compare"]
    doc["runs"][0]["all_600s_s"] = [5.0, 5.5]
    (tmp_path / "nmpc_run_cpu.json").write_text(json.dumps(doc))
    assert "the least of 2 runs each; beyond" in hook.render_results(tmp_path, root=tmp_path)


def test_run_cpu_table_shows_the_loops_own_cpu_where_the_file_has_it(hook, tmp_path):
    row = dict(_run_row(1, 5.0, 3.75, 1.3), loop_600s_s=1.125, loop_1s_s=0.125,
               loop_beyond_s=1.0)
    doc = {"machine": MACHINE, "command": "base", "repeats": 2, "runs": [row],
           "beyond_startup_median_s": 1.25, "beyond_startup_max_s": 1.25,
           "loop_beyond_median_s": 1.0, "loop_beyond_max_s": 1.0}
    (tmp_path / "nmpc_run_cpu.json").write_text(json.dumps(doc))
    text = hook.render_results(tmp_path, root=tmp_path)
    assert ["`base`", "1", "5.000", "3.750", "1.250", "1.000", "1.30 / 25.0",
            "0.65 / 24.0 / 300"] in _table_rows(text)
    assert "the loop's, beyond [s]" in text and "(the loop's 1.000 and 1.000 s)" in text


def test_unknown_file_is_rendered_generically(hook, tmp_path):
    doc = {"machine": MACHINE, "startup_ms": {"vereniki --help": 812.5, "vereniki list": 640.0},
           "runs": [{"command": "run", "median_ms": 1.5}, {"command": "list", "median_ms": 2.0}]}
    (tmp_path / "my_bench.json").write_text(json.dumps(doc))
    text = hook.render_results(tmp_path)
    assert "## my_bench" in text
    rows = _table_rows(text)
    assert ["startup_ms.vereniki --help", "812.5"] in rows
    assert ["list", "2"] in rows
    assert ["NumPy", "2.0.0"] in rows


def test_file_without_machine_or_of_another_shape_still_renders(hook, tmp_path):
    (tmp_path / "disturbance_sizes.json").write_text(json.dumps({"rows": "not a list"}))
    (tmp_path / "broken.json").write_text("{not json")
    text = hook.render_results(tmp_path)
    assert "The file records no machine" in text
    assert "broken.json could not be read" in text


def test_missing_files_are_stated_for_the_scripts_in_the_checkout(hook, tmp_path):
    _scripts(tmp_path, *hook.KNOWN)
    text = hook.render_results(tmp_path / "benchmarks" / "results")
    for stem in hook.KNOWN:
        assert f"no `benchmarks/results/{stem}.json`" in text
    # a benchmark whose script the checkout lacks is not announced
    (tmp_path / "benchmarks" / "solver_bench.py").unlink()
    assert "solver_bench" not in hook.render_results(tmp_path / "benchmarks" / "results")


def test_hook_fills_only_the_performance_page(hook, tmp_path):
    (tmp_path / "benchmarks" / "results").mkdir(parents=True)
    (tmp_path / "benchmarks" / "results" / "x.json").write_text(json.dumps({"a": 1.0}))
    config = {"config_file_path": str(tmp_path / "mkdocs.yml")}
    page = SimpleNamespace(file=SimpleNamespace(src_uri=hook.PAGE))
    filled = hook.on_page_markdown(f"# P\n\n{hook.MARKER}\n", page, config, None)
    assert hook.MARKER not in filled and ["a", "1"] in _table_rows(filled)
    other = SimpleNamespace(file=SimpleNamespace(src_uri="index.md"))
    assert hook.on_page_markdown(hook.MARKER, other, config, None) == hook.MARKER


def test_cli_startup_gets_a_column_per_tree_with_the_targets(hook, tmp_path):
    case = {"median_s": 0.062, "min_s": 0.05, "max_s": 0.07, "exit_code": 0, "last_line": ""}
    doc = {"benchmark": "cli_startup", "runs": 5, "trees": ["/x/new", "/x/old"],
           "tree_commits": {"/x/new": "abc1234", "/x/old": "def5678"},
           "targets_s": {"vereniki --help": 0.5},
           "results": {"/x/new": {"vereniki --help": case, "heavy modules on --help": []},
                       "/x/old": {"vereniki --help": {**case, "median_s": 1.381},
                                  "heavy modules on --help": ["casadi", "scipy"]}},
           "machine": MACHINE}
    (tmp_path / "cli_startup.json").write_text(json.dumps(doc))
    text = hook.render_results(tmp_path, root=tmp_path)
    rows = _table_rows(text)
    assert ["case", "this checkout abc1234 [s]", "compared def5678 [s]", "target [s]"] in rows
    assert ["vereniki --help", "0.062", "1.381", "0.5"] in rows
    assert "`def5678`: casadi, scipy" in text and "`abc1234`: none" in text


def _timed(command, controllers, wall_s=600.0):
    return {"command": command, "finished": True, "exit_code": 0, "wall_s": wall_s,
            "cpu_process_tree_s": 1080.0, "loadavg_before": [1.5, 1.0, 1.0],
            "loadavg_after": [2.5, 2.0, 2.0], "load_1min_mean_during": 2.25,
            "controllers": controllers, "machine": MACHINE}


def test_capability_nmpc_gets_its_timing_and_limits_per_direction(hook, tmp_path):
    nmpc = {"dnv_numbers": {"A": 6, "B": 5, "C": 3, "D": None}, "directions_deg": [0.0, 90.0],
            "limit_wind_speed_m_s": {"intact": [14.25, 12.5], "jet_A_failed": [9.0, 7.75]},
            "dp_number": {"intact": [6, 5], "jet_A_failed": [4, 3]},
            "searches": 4, "runs": 18, "runs_cpu_s": 540.0}
    doc = {"full": _timed("vereniki capability --dynamic --controller nmpc", {"nmpc": nmpc}),
           "machine": MACHINE}
    (tmp_path / "capability_nmpc.json").write_text(json.dumps(doc))
    rows = _table_rows(hook.render_results(tmp_path, root=tmp_path))
    assert ["full", "`vereniki capability --dynamic --controller nmpc`", "yes", "10", "18", "9",
            "18", "4", "0.4", "1.5 / 2.5 / 2.25", "nmpc (6,5,3,-)"] in rows
    assert ["direction [deg]", "intact", "jet_A_failed"] in rows
    assert ["90", "12.5 (5)", "7.75 (3)"] in rows


def test_capability_transient_puts_the_controllers_side_by_side(hook, tmp_path):
    def entry(name, k):
        lim = {f"jet_{j}_failed": [k * (i + 1) + n for i in range(2)]
               for n, j in enumerate("ABC")}
        return _timed(f"vereniki capability --controller {name}", {name: {
            "dnv_numbers": {}, "directions_deg": [0.0, 180.0], "limit_wind_speed_m_s": lim,
            "searches": 6, "runs": 30}})

    doc = {"nmpc/transient": entry("nmpc", 10.0), "lmpc/transient": entry("lmpc", 20.0)}
    (tmp_path / "capability_transient.json").write_text(json.dumps(doc))
    rows = _table_rows(hook.render_results(tmp_path, root=tmp_path))
    assert ["direction [deg]", "nmpc/transient: jet A / B / C failed [m/s]",
            "lmpc/transient: jet A / B / C failed [m/s]"] in rows
    assert ["180", "20 / 21 / 22", "40 / 41 / 42"] in rows


def test_acados_ratio_gets_the_spread_of_its_repeats(hook, tmp_path):
    spread = lambda a, b, c: {"min": a, "median": b, "max": c}  # noqa: E731
    doc = {"steps": 150, "repeats": 3, "machine": MACHINE, "runs": [],
           "summary": {"generated_rti_hpipm_host": {
               "ratio_to_acados": spread(1.41, 1.52, 1.60), "median_ms": spread(1.2, 1.25, 1.3),
               "p99_ratio_to_acados": spread(1.0, 1.7, 2.0), "fallbacks": 0}}}
    (tmp_path / "acados_ratio.json").write_text(json.dumps(doc))
    text = hook.render_results(tmp_path, root=tmp_path)
    row = next(r for r in _table_rows(text) if r[0] == "generated_rti_hpipm_host")
    assert row[1:] == ["1.200 / 1.250 / 1.300", "1.41 / 1.52 / 1.60", "1.7", "0"]
    assert "3 lockstep runs of 150 steps" in text


def test_nmpc_step_kinds_gets_a_row_per_kind_and_seed(hook, tmp_path):
    kinds = {"1 SQP step": {"steps": 580, "cpu_s": 0.7, "cpu_per_step_ms": 1.2},
             "rescue after a violation": {"steps": 8, "cpu_s": 0.8, "cpu_per_step_ms": 100.0}}
    doc = {"command": "vereniki run --task A", "machine": MACHINE, "settings": {},
           "runs": [{"seed": 1, "status": "ok", "run_cpu_s": 3.0, "feedback_cpu_s": 1.8,
                     "kinds": kinds, "slowest": [{"t": 53.0, "cpu_ms": 304, "kind": "r"}]}]}
    (tmp_path / "nmpc_step_kinds.json").write_text(json.dumps(doc))
    text = hook.render_results(tmp_path, root=tmp_path)
    rows = _table_rows(text)
    assert ["shipped", "1", "rescue after a violation", "8", "0.8", "100"] in rows
    assert "slowest steps at t = 53 s" in text
    # a second variant, interleaved: its rows beside the first's, named by its settings
    fewer = {"rescue after a violation": {"steps": 3, "cpu_s": 0.25, "cpu_per_step_ms": 83.3}}
    doc.update(repeats=2, compare={"settings": {"rti_last_violation": 0.01}, "runs": [
        dict(doc["runs"][0], kinds=fewer)]})
    (tmp_path / "nmpc_step_kinds.json").write_text(json.dumps(doc))
    text = hook.render_results(tmp_path, root=tmp_path)
    rows = _table_rows(text)
    assert ["rti_last_violation=0.01", "1", "rescue after a violation", "3", "0.25", "83.3"] in rows
    assert "the least of 2 runs per seed, the variants interleaved" in text


def test_nmpc_feedback_latency_gets_a_row_per_run_and_the_ratio_spread(hook, tmp_path):
    run = {"feedback": "predictor", "seed": 2, "status": "ok", "solve_time_median_ms": 2.5,
           "solve_time_p99_ms": 90.0, "prepare_time_p50_ms": 2.3, "prepare_time_p99_ms": 89.0,
           "feedback_time_p50_ms": 0.17, "feedback_time_p99_ms": 0.39, "ratio": 0.156,
           "E_J": 78.2e6, "G": 1095.0, "PI": 2.379e5, "run_cpu_s": 4.1}
    doc = {"command": "vereniki run --task A", "machine": MACHINE, "target_ratio": 1 / 3,
           "runs": [run], "summary": {"predictor": {"ratio_min": 0.15, "ratio_median": 0.156,
                                                    "ratio_max": 0.2, "runs": 3,
                                                    "meets_target": True}}}
    (tmp_path / "nmpc_feedback_latency.json").write_text(json.dumps(doc))
    text = hook.render_results(tmp_path, root=tmp_path)
    row = next(r for r in _table_rows(text) if r[0] == "predictor")
    assert row[1:6] == ["2", "2.50 / 90.0", "2.30 / 89.0", "0.17 / 0.39", "0.156"]
    assert "0.150 / 0.156 / 0.200 (min / median / max over 3 runs), every run within" in text


def test_nmpc_rti_match_gets_the_differences_and_the_energy_by_window(hook, tmp_path):
    def run(E, G, PI, windows):
        return {"status": "ok", "E_J": E, "G": G, "PI": PI, "E_windows_s": [0.0, 60.0, 600.0],
                "E_windows_J": windows}
    doc = {"machine": MACHINE, "t_final_s": 600.0, "environment": "sea", "sensor": "gps",
           "tolerance": 0.02, "b_aggressiveness": 0.25, "rti_settings": {"rti_feedback": "x"},
           "runs": {"A/0": {"converged": run(80e6, 1000.0, 2.0e5, [30e6, 50e6]),
                            "rti": run(76e6, 1010.0, 1.9e5, [30e6, 46e6])}},
           "comparison": {"relative": {"A/0": {"E_J": -0.05, "G": 0.01, "PI": -0.05}},
                          "max_abs_relative": {"E_J": 0.05, "G": 0.01, "PI": 0.05},
                          "within_tolerance": False}}
    (tmp_path / "nmpc_rti_match_rti_feedback_predictor.json").write_text(json.dumps(doc))
    text = hook.render_results(tmp_path, root=tmp_path)
    rows = _table_rows(text)
    assert ["A/0", "80.000 / 76.000", "1000 / 1010", "2e+05 / 1.9e+05", "-5.00 %", "+1.00 %",
            "-5.00 %"] in rows
    assert ["A/0", "30.00 / 30.00 (+0.0 %)", "50.00 / 46.00 (-8.0 %)"] in rows
    assert "with rti_feedback=x" in text and "(not within 2 %)" in text
    # a window without energy has no relative difference
    doc["runs"]["A/0"]["converged"]["E_windows_J"][0] = 0.0
    (tmp_path / "nmpc_rti_match_rti_feedback_predictor.json").write_text(json.dumps(doc))
    assert ["A/0", "0.00 / 30.00", "50.00 / 46.00 (-8.0 %)"] in _table_rows(
        hook.render_results(tmp_path, root=tmp_path))
    # a file without the windows still gets its differences
    for r in doc["runs"]["A/0"].values():
        del r["E_windows_s"], r["E_windows_J"]
    (tmp_path / "nmpc_rti_match_rti_feedback_predictor.json").write_text(json.dumps(doc))
    text = hook.render_results(tmp_path, root=tmp_path)
    assert "E 0-60 s" not in text and "-5.00 %" in text
