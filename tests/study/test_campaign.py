"""Evaluation campaigns: identical results whatever the backend, resume after a kill,
failures recorded, metrics.json against its schema, the paper's conclusions from crafted numbers,
option errors. Runs are short (T = 20-30 s) so the file stays fast."""

import copy
import json
import math
import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

from ocp.classical.mbpid import make_mbpid
from ocp.registry import register_controller
from sim import simulate
from sim.cli import build_parser, campaign_config
from sim.cli import main as cli_main
from sim.environment import ENVIRONMENTS, ConstantCurrent
from sim.sensors import SENSORS
from sim.study import (
    TIMING_KEYS,
    CampaignConfig,
    DmaxSearch,
    InProcessExecutor,
    RunSpec,
    deterministic_view,
    make_workers,
    run_campaign,
)
from sim.study.paper.claims import evaluate_conclusions
from sim.study.paper.report import paper_lines, wear_table
from sim.study.report import build_report, finalize_metrics, load_schema, schema_errors
from sim.tasks import TASKS

# -- controllers for the tests (registered in this process; the fork pool and Dask threads see them)


def _soft_mbpid(platform, problem, **settings):
    settings.setdefault("aggressiveness", 0.6)
    return make_mbpid(platform, problem, **settings)


class _Boom:
    """MB-PID that raises after 5 s: a controller crashing inside a campaign."""

    def __init__(self, inner):
        self.inner, self.name, self.dt = inner, "test-boom", inner.dt

    def reset(self, t0, m):
        self.inner.reset(t0, m)

    def step(self, t, m):
        if t > 5.0:
            raise RuntimeError("solver exploded on purpose")
        return self.inner.step(t, m)


class _Flaky(_Boom):
    """MB-PID that reports a failed solve every 50th step (and still commands the jets)."""

    def step(self, t, m):
        u, info = self.inner.step(t, m)
        if round(t / self.dt) % 50 == 7:
            info["status"] = "max_iter_reached"
        return u, info


register_controller("test-soft-mbpid", _soft_mbpid, "MB-PID at 0.6 bandwidth (tests)")
register_controller("test-boom", lambda p, pr, **s: _Boom(make_mbpid(p, pr, **s)), "raises (tests)")
register_controller("test-flaky", lambda p, pr, **s: _Flaky(make_mbpid(p, pr, **s)), "fails (tests)")


def _no_aggressiveness(platform, problem, **settings):
    if "aggressiveness" in settings:
        raise ValueError("setting 'aggressiveness' is not known to this controller")
    return make_mbpid(platform, problem, **settings)


register_controller("test-noagg", _no_aggressiveness, "no aggressiveness setting (tests)")

_PARENT = os.getpid()


def _dies_in_a_worker(platform, problem, **settings):
    """A controller whose worker process dies (as on a crash inside a native solver)."""
    if os.getpid() != _PARENT:
        os._exit(3)
    raise RuntimeError("test-dies is only for worker processes")


register_controller("test-dies", _dies_in_a_worker, "kills its worker process (tests)")

# seed-dependent disturbances and sensor noise where the realistic sea exists, else a current
SEA = "sea" in ENVIRONMENTS
REDUCED = dict(studies=("performance", "robustness"), tasks=("A",),
               controllers=("mbpid", "test-soft-mbpid"), seeds=2, t_final=20.0,
               mass_increases=(0.0, 0.3), environment="sea" if SEA else "current",
               environment_config={} if SEA else {"speed": 0.3},
               sensor="gps" if "gps" in SENSORS else "ideal")


def _quiet_campaign(cfg, out, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return run_campaign(cfg, out, progress=False, **kw)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The reduced campaign with one job (inline), finalised."""
    out = tmp_path_factory.mktemp("ref")
    res = _quiet_campaign(CampaignConfig(**REDUCED), out, jobs=1)
    return res, finalize_metrics(res, "test")


def _same(a: dict, b: dict) -> None:
    da, db = deterministic_view(a), deterministic_view(b)
    assert json.dumps(da, sort_keys=True) == json.dumps(db, sort_keys=True)


# -- run specs -----------------------------------------------------------------------------------

def test_run_spec_hash_is_content_based():
    a = RunSpec("A", "mbpid", settings={"kp": (1.0, 2.0, 3.0), "aggressiveness": 0.5},
                mass_factor=1 + 0.3, seed=3)
    b = RunSpec("A", "mbpid", settings={"aggressiveness": 0.5, "kp": [1.0, 2.0, 3.0]},
                mass_factor=1.3, seed=3)
    assert a == b and a.key == b.key and a.stem == b.stem
    assert RunSpec.from_dict(json.loads(json.dumps(a.to_dict()))).key == a.key
    for other in (a.replace(seed=4), a.replace(mass_factor=1.5), a.replace(parasitic=False),
                  a.replace(environment="current"), a.replace(t_final=30.0)):
        assert other.key != a.key
    with pytest.raises(ValueError, match="mass_factor"):
        RunSpec("A", "mbpid", mass_factor=-1)


# -- same results on every backend ----------------------------------------------------------------

def test_two_jobs_give_the_same_metrics_as_one(reference, tmp_path):
    ref, ref_metrics = reference
    assert len(ref.records) == 8 and ref.n_executed == 8          # 2 ctrl x 2 masses x 2 seeds
    assert all(r["status"] == "ok" for r in ref.records.values())
    res = _quiet_campaign(CampaignConfig(**REDUCED), tmp_path, jobs=2)
    assert res.backend == "processes"
    _same(finalize_metrics(res, "test"), ref_metrics)
    # the two controllers and the two masses really differ (the comparison is not vacuous)
    perf = ref_metrics["performance"]["A"]
    assert perf["mbpid"]["E_J"] != perf["test-soft-mbpid"]["E_J"]
    rob = ref_metrics["robustness"]["A"]["mbpid"]
    assert rob["0"]["G"] != rob["0.3"]["G"]
    if SEA:                                        # and the seeds give different seas
        assert perf["mbpid"]["std"]["E_J"] > 0
    # mass increase 0 is the performance run itself (shared by hash)
    assert rob["0"]["run_keys"] == perf["mbpid"]["run_keys"]


# -- failures --------------------------------------------------------------------------------------

def test_raising_and_failing_controllers_are_recorded_and_the_rest_completes(tmp_path):
    cfg = CampaignConfig(studies=("performance",), tasks=("A",),
                         controllers=("mbpid", "test-boom", "test-flaky", "not-a-controller"),
                         seeds=2, t_final=20.0, environment="current", sensor="ideal")
    with pytest.warns(UserWarning, match="not-a-controller"):
        res = run_campaign(cfg, tmp_path, jobs=2, progress=False)
    perf = res.metrics["performance"]["A"]
    assert perf["mbpid"]["status"] == "ok" and perf["mbpid"]["n_ok"] == 2
    boom = perf["test-boom"]
    # the command guard catches the exception: every step after 5 s is a failed step with the
    # safe command, the run completes and says why
    assert boom["n_solver_failures"] == 2 and boom["E_J"] is not None
    assert "solver exploded on purpose" in boom["errors"][0] and "t=5.1 s" in boom["errors"][0]
    flaky = perf["test-flaky"]
    assert flaky["n_solver_failures"] == 2 and flaky["E_J"] is not None
    assert "max_iter_reached" in flaky["errors"][0]
    assert perf["not-a-controller"] == {"available": False,
                                        "reason": res.unavailable["not-a-controller"]}
    # every run is on disk with its status, and the report lists the failures
    on_disk = {json.loads(p.read_text())["status"] for p in (tmp_path / "runs").glob("*.json")}
    assert on_disk == {"ok", "solver_failures"}
    metrics = build_report(res, "compare", figures=False)
    assert {f["controller"] for f in metrics["failures"]} == {"test-boom", "test-flaky"}
    assert "solver exploded on purpose" in (tmp_path / "report.md").read_text()


# -- resume and Ctrl-C ---------------------------------------------------------------------------

CLI_ARGS = ["robustness", "--task", "all", "--controllers", "mbpid", "--mass-increases", "0,0.3",
            "--seeds", "2", "--t-final", "30", "--calm", "--current", "0.3", "--sensor", "ideal",
            "--no-figures"]


def _start_and_stop(out, sig, n_on_disk, jobs):
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    # SIGINT back to its default in the child: a shell without job control starts background
    # commands with SIGINT ignored, and Python then never raises KeyboardInterrupt
    proc = subprocess.Popen([sys.executable, "-m", "sim.cli", *CLI_ARGS, "--jobs", str(jobs),
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    runs = out / "runs"
    while time.time() < deadline and proc.poll() is None:
        if runs.exists() and len(list(runs.glob("*.json"))) >= n_on_disk:
            break
        time.sleep(0.05)
    assert proc.poll() is None, f"the campaign ended before it could be stopped: {proc.stderr.read()}"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


def _reference_cli(tmp_path):
    args = build_parser().parse_args(CLI_ARGS + ["--jobs", "1"])
    ref = _quiet_campaign(campaign_config(args, "robustness"), tmp_path / "ref", jobs=1)
    return ref, finalize_metrics(ref, "robustness")


def test_resume_after_a_kill_reruns_nothing_that_was_done(tmp_path, capsys):
    out = tmp_path / "killed"
    rc, _ = _start_and_stop(out, signal.SIGKILL, n_on_disk=2, jobs=1)
    assert rc == -signal.SIGKILL
    done = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in (out / "runs").glob("*.json")}
    assert 2 <= len(done) < 8
    assert cli_main(CLI_ARGS + ["--jobs", "1", "--out", str(out), "--resume", "--quiet"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["campaign"]["n_reused"] == len(done)
    assert metrics["campaign"]["n_executed"] == 8 - len(done)
    for name, (mtime, data) in done.items():        # the finished runs were not touched
        p = out / "runs" / name
        assert p.stat().st_mtime_ns == mtime and p.read_bytes() == data
    _, ref_metrics = _reference_cli(tmp_path)
    _same(metrics, ref_metrics)
    # a second resume runs nothing
    assert cli_main(CLI_ARGS + ["--jobs", "1", "--out", str(out), "--resume", "--quiet"]) == 0
    assert json.loads((out / "metrics.json").read_text())["campaign"]["n_executed"] == 0
    capsys.readouterr()


def test_ctrl_c_keeps_the_finished_runs(tmp_path):
    out = tmp_path / "interrupted"
    rc, err = _start_and_stop(out, signal.SIGINT, n_on_disk=1, jobs=2)
    assert rc == 130, err
    assert "interrupted" in err and "--resume" in err
    recs = [json.loads(p.read_text()) for p in (out / "runs").glob("*.json")]
    assert recs and all(r["status"] == "ok" and r["metrics"]["E_J"] > 0 for r in recs)
    assert not list((out / "runs").glob(".*.tmp"))


# -- executors -----------------------------------------------------------------------------------

def _fail(text):
    raise ValueError(text)


def test_in_process_executor_runs_at_submit_and_keeps_exceptions_in_the_future():
    ex = InProcessExecutor()
    f = ex.submit(os.getpid)
    assert f.done() and f.result() == os.getpid()
    g = ex.submit(_fail, "bad value")
    assert g.done() and isinstance(g.exception(), ValueError)
    w = make_workers(jobs=1)
    assert w.name == "inline" and w.capacity == 1
    assert w.outcome(w.submit(os.getpid)) == (os.getpid(), None)


def test_a_broken_pool_is_replaced_and_the_dead_run_recorded(tmp_path):
    w = make_workers(jobs=2)
    assert w.name == "processes" and w.capacity == 2
    first = w.executor
    value, died = w.outcome(w.submit(os._exit, 3))
    assert value is None and died == "BrokenProcessPool" and w.executor is not first
    value, died = w.outcome(w.submit(os.getpid))          # the fresh pool works
    assert died is None and value != os.getpid()
    w.close()
    cfg = CampaignConfig(studies=("performance",), tasks=("A",), controllers=("test-dies",),
                         t_final=5.0, environment="calm", sensor="ideal")
    res = _quiet_campaign(cfg, tmp_path, jobs=2)          # tried twice, then recorded
    (rec,) = res.records.values()
    assert rec["status"] == "failed" and rec["error"] == "worker process died (BrokenProcessPool)"
    assert res.metrics["performance"]["A"]["test-dies"]["n_failed"] == 1


# -- same-d_max tuning -------------------------------------------------------------------------------

@pytest.mark.parametrize("slope,scale", [(1.7, 1.3), (3.0, 0.5), (1.0, 40.0), (0.6, 4.0)])
def test_dmax_search_finds_the_scale_of_a_power_law(slope, scale):
    s = DmaxSearch(13.0, tolerance=0.2, max_evals=8)
    while not s.done:
        x = s.next_scale
        s.update(x, scale * x ** -slope * (1 + 0.05 * math.sin(3 * math.log(x))))
    assert s.matched, s.message
    assert abs(s.best[1] - 13.0) <= 0.2 and len(s.evals) <= 6


def test_dmax_search_reports_an_unreachable_target():
    s = DmaxSearch(13.0, max_evals=20)
    while not s.done:
        s.update(s.next_scale, 0.5 * s.next_scale ** -0.35)  # 3.5 m at the smallest scale
    assert not s.matched and "cannot reach" in s.message, s.message
    s = DmaxSearch(13.0, max_evals=20)
    while not s.done:                                         # saturates at 11.3 m
        x = s.next_scale
        s.update(x, 11.3 - 10.0 * min(x, 1.0) ** 0.7)
    assert not s.matched and "saturates" in s.message and len(s.evals) <= 6, s.message


def test_match_dmax_tunes_task_b_and_records_the_scale(tmp_path):
    d1 = simulate("B", "mbpid", t_final=30.0,
                  environment=ConstantCurrent(0.4, TASKS["B"].disturbance_direction)
                  ).metrics["d_max_m"]
    target = 1.6 * d1                     # reachable with a softer tuning
    cfg = CampaignConfig(studies=("performance",), tasks=("B",), controllers=("mbpid",),
                         t_final=30.0, environment="current", environment_config={"speed": 0.4},
                         sensor="ideal", match_dmax=target, match_tolerance=0.02 * target)
    res = _quiet_campaign(cfg, tmp_path, jobs=1)
    tun = res.metrics["tuning"]["B"]["mbpid"]
    perf = res.metrics["performance"]["B"]["mbpid"]
    assert tun["matched"], tun["message"]
    assert tun["aggressiveness"] < 1.0 and abs(tun["d_max_m"] - target) <= 0.02 * target
    assert perf["aggressiveness"] == tun["aggressiveness"] and perf["d_max_m"] == tun["d_max_m"]
    assert len(res.records) == len(tun["evaluations"])     # the chosen run is not run twice


def test_a_controller_that_cannot_be_tuned_keeps_its_shipped_tuning(tmp_path):
    cfg = CampaignConfig(studies=("performance",), tasks=("B",), controllers=("test-noagg",),
                         t_final=10.0, environment="current", sensor="ideal", match_dmax=5.0)
    res = _quiet_campaign(cfg, tmp_path, jobs=1)
    tun = res.metrics["tuning"]["B"]["test-noagg"]
    assert not tun["matched"] and "shipped tuning" in tun["message"]
    assert "aggressiveness" in tun["message"]
    perf = res.metrics["performance"]["B"]["test-noagg"]
    assert perf["status"] == "ok" and perf["aggressiveness"] is None


# -- metrics.json and its schema -----------------------------------------------------------------

def test_metrics_json_follows_the_schema(reference):
    _, metrics = reference
    assert schema_errors(metrics) == []
    for c in ("mbpid", "bs", "lmpc", "nmpc"):           # the paper's rows are always present
        assert c in metrics["performance"]["A"] and c in metrics["controllers"]
    broken = copy.deepcopy(metrics)
    del broken["performance"]["A"]["mbpid"]["E_J"]
    broken["conclusions"][0]["holds"] = "yes"
    broken["robustness"]["A"]["mbpid"]["-0.1"] = broken["robustness"]["A"]["mbpid"]["0"]
    del broken["performance"]["A"]["nmpc"]
    errs = "\n".join(schema_errors(broken))
    for fragment in ("performance.A.mbpid", "conclusions[0].holds", "-0.1", "'nmpc'"):
        assert fragment in errs, errs


def test_the_wear_table_sits_beside_the_performance_and_averages_the_runs(reference):
    res, metrics = reference
    cell = metrics["performance"]["A"]["mbpid"]
    runs = [res.records[k]["metrics"] for k in cell["run_keys"]]
    for key in ("azimuth_travel_total_deg_per_h", "azimuth_reversals_total_per_h",
                "thrust_variation_total_kN_per_h"):
        assert cell[key] == pytest.approx(np.mean([m[key] for m in runs]), rel=1e-12)
        assert cell["std"][key] == pytest.approx(np.std([m[key] for m in runs], ddof=1), rel=1e-9)
    np.testing.assert_allclose(cell["azimuth_travel_deg_per_h"],
                               np.mean([m["azimuth_travel_deg_per_h"] for m in runs], axis=0))
    assert cell["azimuth_travel_total_deg_per_h"] > 0
    text = "\n".join(paper_lines(metrics))
    perf, wear = text.index("### Performance (like Table V)"), text.index("### Jet wear")
    assert perf < wear < text.index("### Mass robustness")
    table = wear_table(metrics, "A")
    assert "azimuth travel [deg/h]" in table.splitlines()[0]
    assert f"| {cell['azimuth_travel_total_deg_per_h']:.0f} ± " in table
    broken = copy.deepcopy(metrics)
    broken["performance"]["A"]["mbpid"]["azimuth_travel_deg_per_h"] = [1.0, -1.0, 2.0]
    assert "performance.A.mbpid" in "\n".join(schema_errors(broken))      # negative: refused


def test_schema_file_is_valid_json_schema_and_agrees_with_jsonschema(reference):
    jsonschema = pytest.importorskip("jsonschema", reason="jsonschema (a dev dependency via "
                                     "nbformat) is not installed: cross-check skipped")
    schema = load_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    _, metrics = reference
    jsonschema.validate(metrics, schema, cls=jsonschema.Draft202012Validator)
    broken = copy.deepcopy(metrics)
    broken["parasitic"]["C"] = {}
    assert schema_errors(broken)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(broken, schema, cls=jsonschema.Draft202012Validator)


# -- conclusions from crafted numbers -------------------------------------------------------------

def _cell(E, G, PI):
    return {"available": True, "E_J": E, "G": G, "PI": PI, "errors": []}


def _crafted(paper_like: bool) -> dict:
    """Numbers that agree with every claim of the paper, or contradict every one."""
    #            E [J]   G     PI   (Task A and B alike)
    good = {"mbpid": (1.0e7, 900.0, 30.0), "bs": (3.0e7, 600.0, 50.0),
            "lmpc": (1.5e7, 700.0, 10.0), "nmpc": (1.2e7, 650.0, 8.0)}
    bad = {"mbpid": (4.0e7, 500.0, 5.0), "bs": (1.0e7, 900.0, 6.0),
           "lmpc": (2.0e7, 800.0, 50.0), "nmpc": (3.0e7, 900.0, 60.0)}
    vals = good if paper_like else bad
    # relative change of E with the reduction on: all savings, BS largest / or BS an increase
    rel = ({"mbpid": -0.05, "bs": -0.20, "lmpc": -0.03} if paper_like
           else {"mbpid": -0.10, "bs": +0.02, "lmpc": -0.01})
    m = {"performance": {}, "parasitic": {}, "robustness": {}}
    for task in ("A", "B"):
        m["performance"][task] = {c: _cell(*v) for c, v in vals.items()}
        m["parasitic"][task] = {
            c: {"applicable": True, "on": _cell(*vals[c]),
                "off": _cell(vals[c][0] / (1 + rel[c]), vals[c][1], vals[c][2]),
                "relative_change_E": rel[c]} for c in rel}
        m["parasitic"][task]["nmpc"] = {"applicable": False,
                                        "on": {"available": False, "reason": "no allocation"},
                                        "off": {"available": False, "reason": "no allocation"},
                                        "relative_change_E": None}
        m["robustness"][task] = {c: {mk: _cell(v[0] * (1 + f), v[1], v[2] * (1 + f))
                                     for mk, f in (("0", 0.0), ("0.5", 0.5), ("0.9", 0.9))}
                                 for c, v in vals.items()}
    return m


def test_conclusions_hold_on_numbers_that_agree_with_the_paper():
    cons = evaluate_conclusions(_crafted(True))
    assert len(cons) >= 12
    assert all(c["holds"] is True for c in cons), [c for c in cons if c["holds"] is not True]
    assert {c["kind"] for c in cons} == {"paper", "extra"}


def test_conclusions_do_not_hold_on_numbers_that_contradict_it():
    cons = evaluate_conclusions(_crafted(False))
    assert all(c["holds"] is False for c in cons), [c for c in cons if c["holds"] is not False]
    mpc = next(c for c in cons if c["id"] == "mpc_lowest_pi_A")
    assert "MB-PID" in mpc["evidence"] and "lowest is MB-PID" in mpc["evidence"]


def test_one_mass_where_mpc_is_not_best_breaks_the_sweep_claim():
    m = _crafted(True)
    m["robustness"]["B"]["bs"]["0.5"]["PI"] = 1.0
    cons = {c["id"]: c for c in evaluate_conclusions(m)}
    assert cons["mpc_lowest_pi_mass_A"]["holds"] is True
    assert cons["mpc_lowest_pi_mass_B"]["holds"] is False
    assert "+50 %" in cons["mpc_lowest_pi_mass_B"]["evidence"]


def test_a_missing_controller_leaves_its_claims_undecided():
    m = _crafted(True)
    why = "controller 'bs' is not registered"
    for study in ("performance", "robustness"):
        for task in ("A", "B"):
            m[study][task]["bs"] = {"available": False, "reason": why}
    for task in ("A", "B"):
        u = {"available": False, "reason": why}
        m["parasitic"][task]["bs"] = {"applicable": None, "on": u, "off": u,
                                      "relative_change_E": None}
    cons = evaluate_conclusions(m)
    with_bs = [c for c in cons if c["kind"] == "paper" or "mass" in c["id"]]
    assert all(c["holds"] is None and why in c["evidence"] for c in with_bs)
    nmpc_pair = [c for c in cons if c["id"].startswith(("nmpc_pi_below", "nmpc_e_below"))]
    assert all(c["holds"] is True for c in nmpc_pair)       # BS plays no part in those


# -- options ----------------------------------------------------------------------------------

@pytest.mark.parametrize("args,fragment", [
    (["compare", "--jobs", "0"], "--jobs"),
    (["reproduce", "--jobs", "-2"], "--jobs"),
    (["compare", "--task", "C"], "--task 'C'"),
    (["parasitic", "--task", "all,B"], "--task 'all,B'"),
    (["robustness", "--mass-increases", "0,-0.1"], "mass increase=-0.1"),
    (["reproduce", "--mass-increases", "abc"], "--mass-increases"),
    (["compare", "--task", "B", "--match-dmax", "0"], "--match-dmax 0"),
    (["reproduce", "--match-dmax", "-13"], "--match-dmax -13"),
    (["compare", "--task", "A", "--match-dmax", "13"], "Task B"),
    (["compare", "--seeds", "0"], "--seeds"),
    (["compare", "--retry-failed"], "--resume"),
    (["compare", "--environment", "lava"], "--environment 'lava'"),
    (["compare", "--environment", "calm", "--current", "0.3"], "contradict"),
    (["compare", "--calm", "--current", "0.9"], "--current 0.9"),
    (["parasitic", "--regimes", "B"], "--regimes needs --study"),
    (["parasitic", "--study", "--regimes", "B,lava"], "regime='lava'"),
    (["compare", "--task", "step"], "--task 'step'"),
])
def test_bad_options_exit_2_with_one_line(args, fragment, capsys, tmp_path):
    rc = cli_main(args + ["--out", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip() and "warning" not in ln]
    assert rc == 2, err
    assert len(lines) == 1 and fragment in lines[0], err
    assert not (tmp_path / "runs").exists()            # nothing ran


def test_bad_option_through_the_console_exits_2():
    r = subprocess.run([sys.executable, "-m", "sim.cli", "reproduce", "--jobs", "0"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr


# -- Dask (last: its threads outlive the cluster, and the fork pool above should not inherit them)

def test_dask_local_cluster_gives_the_same_metrics(reference, tmp_path):
    distributed = pytest.importorskip("distributed", reason="dask.distributed is not installed")
    ref, ref_metrics = reference
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        res = _quiet_campaign(CampaignConfig(**REDUCED), tmp_path,
                              dask=cluster.scheduler_address)
    assert res.backend == "dask" and res.n_executed == 8
    _same(finalize_metrics(res, "test"), ref_metrics)
    # the records are the same run by run, not only in aggregate
    for k, rec in ref.records.items():
        a = {kk: v for kk, v in rec["metrics"].items() if kk not in TIMING_KEYS}
        b = {kk: v for kk, v in res.records[k]["metrics"].items() if kk not in TIMING_KEYS}
        assert a == b


def test_one_job_runs_in_this_process(reference):
    ref, _ = reference
    assert ref.backend == "inline"
    assert np.isfinite(ref.metrics["performance"]["A"]["mbpid"]["E_J"])
