"""The parasitic-thrust study on synthetic records: ΔE/ΔG/ΔPI, the angle-error
measures, the regimes where each claim holds, the generated sentence; the measured causes of
the conclusions that do not hold and their schema; the NMPC's aggressiveness (the Task B
protocol); bad input for the new options."""

import copy
import math

import numpy as np
import pytest
import scipy.linalg

from model import Platform
from ocp.nmpc.config import NMPCConfig
from ocp.registry import make_controller
from sim.metrics import angle_error_metrics
from sim.study import CampaignConfig
from sim.study.paper.claim_causes import add_causes
from sim.study.parasitic import study as ps
from sim.study.parasitic.report import plot_scatter, study_section
from sim.study.report import load_schema, schema_errors
from sim.tasks import get_task

CAMPAIGN = CampaignConfig(tasks=("A", "B")).resolved()


def _record(E, G, angle_deg=2.0, above=0.01, status="ok", cmd=5e3):
    return {"status": status, "error": None if status == "ok" else "controller reported 5 failed",
            "metrics": {"E_J": E, "G": G, "PI": E * G / 300.0**2, "angle_error_mean_deg": angle_deg,
                        "angle_error_above_30deg_fraction": above,
                        "thrust_command_on_bound_fraction": [0.0, 0.5, 1.0],
                        "max_commanded_thrust_N": cmd}}


def _synthetic(changes: dict, angle: dict | None = None) -> dict:
    """The study's section from ``changes``: regime -> controller -> (ΔE, ΔG) as fractions."""
    study = ps.ParasiticStudyConfig(regimes=tuple(changes))
    records, pairs_ = {}, []
    for p in ps.plan_pairs(study, CAMPAIGN):
        if p.controller not in changes[p.regime.name]:
            continue
        dE, dG = changes[p.regime.name][p.controller]
        a = (angle or {}).get((p.regime.name, p.controller), 2.0)
        records[p.off.key] = _record(1.0e7, 500.0, a)
        records[p.on.key] = _record(1.0e7 * (1 + dE), 500.0 * (1 + dG), a, above=a / 100.0)
        pairs_.append(p)
    return ps.collect(pairs_, records, study)


def test_angle_error_measures_against_a_direct_computation():
    rng = np.random.default_rng(3)
    U, X = np.zeros((500, 6)), np.zeros((500, 12))
    U[:, 3:6] = rng.uniform(0, 2 * np.pi, (500, 3))
    X[:, 9:12] = rng.uniform(-np.pi, 3 * np.pi, (500, 3))
    d = np.abs((U[:, 3:6] - X[:, 9:12] + np.pi) % (2 * np.pi) - np.pi)     # the shorter way
    m = angle_error_metrics(U, X)
    assert m["angle_error_mean_deg"] == pytest.approx(np.degrees(d).mean(), rel=1e-12)
    assert m["angle_error_above_30deg_fraction"] == pytest.approx((d > np.radians(30)).mean())
    U[:, 3:6] = X[:, 9:12] + 2 * np.pi                                        # a full turn: none
    assert angle_error_metrics(U, X)["angle_error_mean_deg"] == pytest.approx(0.0, abs=1e-9)


def test_changes_of_e_g_and_pi_are_on_against_off():
    sec = _synthetic({"B": {"mbpid": (-0.02, 0.01), "bs": (-0.10, 0.05), "lmpc": (0.01, 0.0)}})
    rows = {r["controller"]: r for r in sec["runs"]}
    assert rows["bs"]["dE_pct"] == pytest.approx(-10.0)
    assert rows["bs"]["dG_pct"] == pytest.approx(5.0)
    assert rows["bs"]["dPI_pct"] == pytest.approx(100 * (0.9 * 1.05 - 1))
    assert rows["lmpc"]["dE_pct"] == pytest.approx(1.0)
    assert rows["mbpid"]["angle_error_above_30deg_pct"] == pytest.approx(2.0)
    assert rows["mbpid"]["thrust_on_bound_pct"] == pytest.approx(50.0)
    assert schema_errors_of_section(sec) == []


def schema_errors_of_section(sec: dict) -> list:
    schema = load_schema()
    return schema_errors(sec, {"$ref": "#/$defs/parasiticStudy", "$defs": schema["$defs"]})


def test_regimes_where_each_claim_holds_and_the_sentence_follows_them():
    sec = _synthetic({
        "B": {"mbpid": (-0.001, 0.0), "bs": (0.0005, 0.0), "lmpc": (0.002, 0.0)},
        "B-rough": {"mbpid": (-0.02, 0.01), "bs": (-0.30, 0.2), "lmpc": (-0.06, -0.01)},
        "step": {"mbpid": (-0.08, 0.0), "bs": (-0.01, 0.0), "lmpc": (-0.02, 0.0)},
    }, angle={("B-rough", "bs"): 60.0})
    cl = sec["claims"]
    assert cl["every_controller_saves"] == ["B-rough", "step"]
    assert cl["bs_saves_most"] == ["B-rough"]
    assert cl["significant_saving"] == {"B-rough": ["bs", "lmpc"], "step": ["mbpid"]}
    assert cl["every_controller_significant"] == []
    assert sec["regimes"]["B"]["every_saves"] is False
    assert sec["regimes"]["step"]["largest_saving"] == {"controller": "mbpid",
                                                       "dE_pct": pytest.approx(-8.0)}
    s = sec["sentence"]
    assert "Every controller saves in: B-rough, step" in s
    assert "BS saves the most in: B-rough." in s
    assert "BS in B-rough (-30.00 %" in s and "60.0°" in s
    assert "B-rough (BS, MPC (Laguerre)); step (MB-PID)" in s
    # savings bought with accuracy: mbpid and bs in B-rough (G up); lmpc there improves G
    assert sec["accuracy"]["n_savings"] == 7 and sec["accuracy"]["n_savings_with_worse_G"] == 2


def test_no_saving_anywhere_is_said_so():
    sec = _synthetic({"B": {"mbpid": (0.01, 0.0), "bs": (0.02, 0.0), "lmpc": (0.0, 0.0)}})
    assert sec["claims"]["every_controller_saves"] == []
    assert "Every controller saves in: no regime" in sec["sentence"]
    assert "significant saving (≥ 5 % of E) in: no regime" in sec["sentence"]


def test_failed_run_pairs_have_no_change_and_say_why():
    study = ps.ParasiticStudyConfig(regimes=("B-bs-paper",))
    (p,) = ps.plan_pairs(study, CAMPAIGN)
    rec = _record(1e7, 500.0, status="solver_failures")
    e = ps.pair_entry(p, rec, None)
    assert e["status"] == "failed" and e["dE_pct"] is None and e["errors"]
    assert p.on.controller == "bs-paper" and p.on.t_final == CAMPAIGN.t_final


def test_table_section_and_scatter_render(tmp_path):
    sec = _synthetic({"B": {"mbpid": (-0.01, 0.0), "bs": (-0.02, 0.0), "lmpc": (0.01, 0.0)}})
    text = "\n".join(study_section(sec, "parasitic_study.png"))
    assert sec["sentence"] in text and "![ΔE against the angle error](parasitic_study.png)" in text
    assert text.count("| B | ") == 4               # one row per controller, one in the regimes
    fig = plot_scatter(sec, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 0
    assert len(fig.axes[0].collections) == 3        # one marker set per controller


def test_study_plan_shares_task_a_with_the_campaign_and_changes_only_its_regime():
    study = ps.ParasiticStudyConfig()
    pairs_ = {(p.regime.name, p.controller): p for p in ps.plan_pairs(study, CAMPAIGN)}
    a = pairs_[("A", "mbpid")]
    assert a.on.parasitic is None and a.off.parasitic is False and a.on.t_final is None
    assert dict(pairs_[("B-cutoff-1Hz", "bs")].on.sensor_config) == {"cutoff_hz": 1.0}
    assert pairs_[("B-unfiltered", "lmpc")].on.sensor == "ideal"
    assert dict(pairs_[("B-Hs-2m", "mbpid")].on.environment_config)["tp"] ** 2 * 9.81 \
        >= 15 * 2 * math.pi * 2.0 - 1e-6                         # a sea that does not break
    assert ("B-cutoff-1Hz", "lmpc+qp") not in pairs_ and ("B", "lmpc+qp") in pairs_
    assert pairs_[("step", "bs")].on.task == "step"
    assert {p.on.t_final for p in pairs_.values() if not p.regime.campaign_length} == {240.0}


@pytest.mark.parametrize("kw,fragment", [
    ({"regimes": ("B", "nope")}, "regime='nope'"),
    ({"regimes": ()}, "regimes=()"),
    ({"controllers": ("nmpc",)}, "controller='nmpc'"),
    ({"t_final": 0.0}, "t_final=0"),
    ({"significant_pct": 100.0}, "significant_pct=100"),
])
def test_bad_study_settings_name_the_value(kw, fragment):
    with pytest.raises(ValueError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        ps.ParasiticStudyConfig(**kw)


# bad options of `vereniki parasitic --study`: in test_campaign's test_bad_options_exit_2_with_one_line


# -- causes of what does not hold -------------------------------------------------------------

def _cell(E, G, PI, keys):
    return {"available": True, "E_J": E, "G": G, "PI": PI, "run_keys": keys,
            "angle_error_mean_deg": 2.0, "angle_error_above_30deg_fraction": 0.01}


def _metrics_for_causes() -> dict:
    k = iter(f"{i:016x}" for i in range(100))
    vals = {"mbpid": (2e7, 600.0, 4.0), "bs": (1.0e7, 900.0, 5.0), "lmpc": (3e7, 500.0, 6.0)}
    m = {"performance": {}, "parasitic": {}, "robustness": {}, "tuning": {
        "B": {"nmpc": {"target_d_max_m": 13.0, "matched": False, "aggressiveness": 0.02,
                       "d_max_m": 3.0, "message": "d_max saturates near 3.00 m",
                       "evaluations": [{"aggressiveness": 1.0, "d_max_m": 1.4},
                                       {"aggressiveness": 0.02, "d_max_m": 3.0}]}}}}
    for t in ("A", "B"):
        m["performance"][t] = {c: _cell(*v, [next(k)]) for c, v in vals.items()}
        m["parasitic"][t] = {c: {"applicable": True, "on": _cell(*v, [next(k)]),
                                 "off": _cell(v[0] * 0.99, *v[1:], [next(k)]),
                                 "relative_change_E": 0.01} for c, v in vals.items()}
        m["robustness"][t] = {c: {"0": _cell(*v, [next(k)])} for c, v in vals.items()}
    m["parasitic_study"] = _synthetic({
        "B": {"mbpid": (0.001, 0.0), "bs": (0.0, 0.0), "lmpc": (0.001, 0.0)},
        "B-rough": {"mbpid": (-0.01, 0.0), "bs": (-0.2, 0.1), "lmpc": (-0.01, 0.0)}})
    m["conclusions"] = [
        {"id": "mpc_lowest_pi_A", "claim": "x", "holds": False, "evidence": "e"},
        {"id": "bs_highest_e_B", "claim": "x", "holds": False, "evidence": "e"},
        {"id": "parasitic_lowers_e_B", "claim": "x", "holds": False, "evidence": "e"},
        {"id": "mbpid_lowest_e_B", "claim": "x", "holds": True, "evidence": "e"},
    ]
    return m


def test_every_conclusion_that_does_not_hold_gets_a_measured_cause_and_its_runs():
    m = _metrics_for_causes()
    add_causes(m)
    c = {x["id"]: x for x in m["conclusions"]}
    assert "cause" not in c["mbpid_lowest_e_B"]
    pi = c["mpc_lowest_pi_A"]
    assert "MPC (Laguerre) E 30 MJ" in pi["cause"] and "MB-PID 20 MJ" in pi["cause"]
    assert "decided by MPC (Laguerre)'s higher E" in pi["cause"]
    assert pi["cause_runs"] == (m["performance"]["A"]["lmpc"]["run_keys"]
                                + m["performance"]["A"]["mbpid"]["run_keys"])
    par = c["parasitic_lowers_e_B"]
    assert "holds in the study's regimes B-rough" in par["cause"]
    rough = [e for e in m["parasitic_study"]["runs"] if e["regime"] == "B-rough"]
    assert set(rough[0]["run_keys"].values()) <= set(par["cause_runs"])
    assert "BS E 10 MJ" in c["bs_highest_e_B"]["cause"]
    assert "did not reach d_max 13 m" in m["tuning"]["B"]["nmpc"]["cause"]
    assert "1 -> 1.40 m" in m["tuning"]["B"]["nmpc"]["cause"]


def _with_bs_paper(m: dict, E: float, dE: float = 0.0, bound=(1.0, 1.0, 1.0),
                   cmd: float = 1.4e8) -> dict:
    """``m`` with the study's Task B bs-paper pair added (E off ``E``, ΔE ``dE``, on the bound
    ``bound`` of the time per jet, commanding up to ``cmd``) and the study re-analysed."""
    study = ps.ParasiticStudyConfig(regimes=("B", "B-rough", "B-bs-paper"))
    (p,) = ps.plan_pairs(ps.ParasiticStudyConfig(regimes=("B-bs-paper",)), CAMPAIGN)
    on, off = _record(E * (1 + dE), 4000.0, cmd=cmd), _record(E, 4000.0, cmd=cmd)
    for r in (on, off):
        r["metrics"]["thrust_command_on_bound_fraction"] = list(bound)
    m["parasitic_study"] = ps.analyse(m["parasitic_study"]["runs"] + [ps.pair_entry(p, on, off)],
                                      study.to_dict())
    m["conclusions"].append({"id": "parasitic_most_bs_B", "claim": "x", "holds": False,
                             "evidence": "e"})
    return m


def test_bs_highest_energy_holds_with_the_saturated_paper_weights_and_says_so():
    m = _with_bs_paper(_metrics_for_causes(), E=478e6)
    add_causes(m)
    c = {x["id"]: x for x in m["conclusions"]}
    e = c["bs_highest_e_B"]
    assert e["cause"].startswith("holds with the paper's unit weights (bs-paper, Task B: "
                                 "E 478 MJ, G 4000 m s, thrust command up to 1.4e+08 N, on the "
                                 "20 kN bound 100.0 % of the time; MPC (Laguerre) 30 MJ)")
    assert "not with the shipped weighted Lyapunov function (Task B: BS E 10 MJ" in e["cause"]
    row = next(r for r in m["parasitic_study"]["runs"] if r["controller"] == "bs-paper")
    assert set(row["run_keys"].values()) <= set(e["cause_runs"])
    assert set(m["performance"]["B"]["bs"]["run_keys"]) <= set(e["cause_runs"])
    # the reduction cannot act on a saturated command: said from the numbers, ΔE ≈ 0
    most = c["parasitic_most_bs_B"]["cause"]
    assert ("the paper's setting cannot show it: BS (paper's unit weights) in B-bs-paper commands "
            "up to 1.4e+08 N and sits on the thrust bound 100.0 % of the time") in most
    assert "ΔE is +0.00 % (ΔG +0.00 %)" in most
    assert "sits on the thrust bound 100.0 %" in m["parasitic_study"]["sentence"]
    assert schema_errors_of_section(m["parasitic_study"]) == []


def test_bs_paper_below_the_others_does_not_hold_either_and_partial_saturation_is_not_said():
    m = _with_bs_paper(_metrics_for_causes(), E=5e6, dE=-0.03, bound=(0.5, 0.6, 0.7))
    add_causes(m)
    c = {x["id"]: x for x in m["conclusions"]}
    assert c["bs_highest_e_B"]["cause"].startswith(
        "does not hold with the paper's unit weights either (bs-paper, Task B: E 4.85 MJ")
    assert "on the 20 kN bound 60.0 % of the time" in c["bs_highest_e_B"]["cause"]
    assert "sits on the thrust bound" not in c["parasitic_most_bs_B"]["cause"]
    assert "sits on the thrust bound" not in m["parasitic_study"]["sentence"]


def test_schema_requires_a_cause_where_a_conclusion_does_not_hold():
    schema = load_schema()
    item = {"$ref": "#/$defs/x", "$defs": {"x": schema["properties"]["conclusions"]["items"]}}
    ok = {"id": "a", "claim": "c", "holds": False, "evidence": "e", "cause": "why",
          "cause_runs": ["0123456789abcdef"]}
    assert schema_errors(ok, item) == []
    assert schema_errors({**ok, "holds": True, "cause": "x"}, item) == []
    missing = copy.deepcopy(ok)
    del missing["cause"]
    assert any("cause" in e for e in schema_errors(missing, item))
    assert schema_errors({**ok, "cause_runs": ["not-a-key"]}, item)


# -- the paper's settings as a variant row, the NMPC's Task B protocol -------------------------

def test_bs_paper_is_the_paper_unit_weights_and_the_callers_settings_win():
    problem = get_task("B").problem()
    ctrl = make_controller("bs-paper", Platform(), problem)
    assert ctrl.config.scales_xy == (1.0, 1.0, 1.0, 1.0) == ctrl.config.scales_psi
    other = make_controller("bs-paper", Platform(), problem, scales_psi=(1.0, 0.1, 1e5, 1e4))
    assert other.config.scales_psi == (1.0, 0.1, 1e5, 1e4)
    assert make_controller("bs", Platform(), problem).config.scales_xy != (1.0,) * 4


def _lqr_frequency(q, p, r, m):
    """Natural frequency and damping of m x'' = u under q x^2 + p v^2 + r u^2 (independent)."""
    A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0 / m]])
    P = scipy.linalg.solve_continuous_are(A, B, np.diag([q, p]), np.array([[r]]))
    k1, k2 = (B.T @ P / r).ravel()
    w = math.sqrt(k1 / m)
    return w, k2 / m / (2 * w)


@pytest.mark.parametrize("s", [0.1, 0.3, 2.0])
def test_nmpc_aggressiveness_scales_its_bandwidth_like_a_pid(s):
    base, cfg = NMPCConfig(codegen=False), NMPCConfig(codegen=False).scaled(s)
    m, r = 6.6e5, 0.05e-6                      # the platform's surge mass, thrust weight per N^2
    w0, z0 = _lqr_frequency(base.q_eta[0], base.q_nu[0], r, m)
    w1, z1 = _lqr_frequency(cfg.q_eta[0], cfg.q_nu[0], r, m)
    assert w1 / w0 == pytest.approx(s, rel=1e-6) and z1 == pytest.approx(z0, rel=1e-6)
    rate = np.divide(cfg.ekf_disturbance_rate, base.ekf_disturbance_rate)
    assert rate == pytest.approx(np.full(3, min(s, 1.0) ** 2))   # never faster than shipped
    assert cfg.terminal_eta[0] / base.terminal_eta[0] == pytest.approx(s**4)


def test_nmpc_detuning_is_monotone_in_what_lets_the_platform_drift():
    scales = [0.1, 0.2, 0.5, 1.0, 2.0]
    cfgs = [NMPCConfig(codegen=False).scaled(s) for s in scales]
    for key in ("q_eta", "q_nu", "terminal_eta", "terminal_nu"):
        vals = [getattr(c, key)[0] for c in cfgs]
        assert vals == sorted(vals) and len(set(vals)) == len(vals), key
    rates = [c.ekf_disturbance_rate[0] for c in cfgs]
    assert rates == sorted(rates) and rates[-1] == rates[-2]
    with pytest.raises(ValueError, match="aggressiveness"):
        NMPCConfig(codegen=False).scaled(0.0)
