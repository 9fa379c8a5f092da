"""The conclusions seed by seed: the count of seeds in which each holds, the mean of the quantity
it compares and its bootstrap interval, on hand-made runs; the report's line; what differs
between the seeds in a conclusion that holds in some only; ``--seeds`` refused with one line.
No closed-loop run: the records are written by hand."""

import numpy as np
import pytest

from sim.cli import main as cli_main
from sim.study import CampaignConfig, RunSpec
from sim.study.paper.aggregate import aggregate
from sim.study.paper.claim_causes import add_causes
from sim.study.paper.claims import evaluate_conclusions
from sim.study.paper.report import conclusions_table
from sim.study.paper.scenarios import Scenario
from sim.study.paper.seeds import (
    BOOTSTRAP_RESAMPLES,
    add_seed_statistics,
    bootstrap_mean,
    seed_views,
    seeds_text,
)

CONTROLLERS = ("mbpid", "bs", "lmpc", "nmpc")
SEEDS = (0, 1, 2)
#: (E [J], G [m s]) per controller and seed in Task A; PI = E G / T^2 with T = 600 s. The
#: Laguerre MPC has the lowest PI in seeds 0 and 1, MB-PID in seed 2 (MPC's G much larger).
RUNS = {
    "mbpid": [(1.0e7, 800.0), (1.0e7, 800.0), (1.0e7, 800.0)],
    "bs": [(3.0e7, 600.0), (3.0e7, 600.0), (3.0e7, 600.0)],
    "lmpc": [(1.0e7, 400.0), (1.0e7, 400.0), (1.0e7, 1200.0)],
    "nmpc": [(2.0e7, 500.0), (2.0e7, 500.0), (2.0e7, 500.0)],
}
T = 600.0


def _campaign():
    """The hand-made runs of a performance study in Task A as the campaign engine leaves them:
    its config, the scenarios and the run records (one per controller and seed)."""
    cfg = CampaignConfig(studies=("performance",), tasks=("A",), controllers=CONTROLLERS,
                         seeds=len(SEEDS))
    scenarios, records = [], {}
    for c, runs in RUNS.items():
        specs = [RunSpec("A", c, seed=s, t_final=T) for s in SEEDS]
        scenarios.append(Scenario("performance", "A", c, "", specs))
        for spec, (E, G) in zip(specs, runs, strict=True):
            records[spec.key] = {"key": spec.key, "spec": spec.to_dict(), "status": "ok",
                                 "metrics": {"E_J": E, "G": G, "PI": E * G / T**2,
                                             "healthy": True},
                                 "config": None, "error": None}
    return cfg, scenarios, records


@pytest.fixture(scope="module")
def judged():
    """The conclusions of the hand-made runs on the seed means, with their seed statistics
    and causes, and the seeds' views."""
    cfg, scenarios, records = _campaign()
    views = seed_views(cfg, scenarios, records, {}, {}, list(CONTROLLERS))
    # the means over the seeds: the same aggregation over all of a scenario's runs
    metrics = aggregate(cfg, scenarios, records, {}, {}, list(CONTROLLERS))
    metrics["conclusions"] = evaluate_conclusions(metrics)
    add_seed_statistics(metrics["conclusions"], views)
    add_causes(metrics, views)
    return {c["id"]: c for c in metrics["conclusions"]}, views, records


def test_each_seed_view_holds_that_seeds_runs_alone(judged):
    _, views, records = judged
    for s in SEEDS:
        cell = views[s]["performance"]["A"]["lmpc"]
        assert cell["seeds"] == [s] and cell["n_runs"] == 1
        assert cell["G"] == RUNS["lmpc"][s][1]
        assert records[cell["run_keys"][0]]["spec"]["seed"] == s


def test_the_count_of_holding_seeds_and_the_mean_ratio(judged):
    cons, _, _ = judged
    c = cons["mpc_lowest_pi_A"]
    # on the means: MPC PI (1e7 * 2000/3) / T^2 against MB-PID's 1e7 * 800 / T^2: holds
    assert c["holds"] is True
    assert (c["seeds_holding"], c["seeds_total"]) == (2, 3)
    assert [p["holds"] for p in c["per_seed"]] == [True, True, False]
    assert [p["against"] for p in c["per_seed"]] == ["mbpid"] * 3
    ratios = [400.0 / 800.0, 400.0 / 800.0, 1200.0 / 800.0]
    assert [p["value"] for p in c["per_seed"]] == pytest.approx(ratios)
    q = c["quantity"]
    assert q["name"] == "PI ratio" and q["holds_if"] == "< 1"
    assert q["value"] == pytest.approx((2000.0 / 3.0) / 800.0)      # the ratio of the means
    assert q["mean"] == pytest.approx(np.mean(ratios))              # the mean of the ratios
    assert q["n_seeds"] == 3 and q["resamples"] == BOOTSTRAP_RESAMPLES
    # resampling three seeds, two at 0.5 and one at 1.5: the resampled mean is 0.5 with
    # probability 8/27 and 1.5 with 1/27 (> 2.5 %), so the 95 % interval is [0.5, 1.5]
    assert q["ci95"] == pytest.approx([0.5, 1.5])


def test_a_conclusion_that_holds_everywhere_or_nowhere(judged):
    cons, _, _ = judged
    e = cons["bs_highest_e_A"]         # the paper's three: BS 3e7 J against 1e7 J in every seed
    assert e["holds"] is True and (e["seeds_holding"], e["seeds_total"]) == (3, 3)
    assert e["quantity"]["holds_if"] == "> 1"
    assert e["quantity"]["mean"] == pytest.approx(3.0)
    assert e["quantity"]["ci95"] == pytest.approx([3.0, 3.0])        # no spread, no width
    pair = cons["nmpc_e_below_mpc_A"]             # NMPC 2e7 J against MPC 1e7 J: never
    assert pair["holds"] is False and pair["seeds_holding"] == 0
    undecided = cons["mpc_lowest_pi_B"]           # no Task B: no seed can judge it
    assert undecided["holds"] is None and undecided["seeds_holding"] == 0
    assert "quantity" not in undecided and seeds_text(undecided) == ""


def test_bootstrap_interval_is_reproducible_and_follows_the_resampling_distribution():
    values = [0.0, 0.0, 0.0, 0.0, 1.0]
    mean, ci = bootstrap_mean(values)
    assert mean == pytest.approx(0.2)
    # resampled mean k/5 with k ~ Binomial(5, 0.2): P(k = 0) = 0.33 > 2.5 %, P(k <= 2) = 0.94
    # and P(k <= 3) = 0.993 around the 97.5 % quantile
    assert ci == pytest.approx([0.0, 0.6])
    assert bootstrap_mean(values) == (mean, ci)                       # fixed generator seed
    rng = np.random.default_rng(7)
    wide = rng.normal(1.0, 0.2, size=40)
    m, (lo, hi) = bootstrap_mean(wide)
    se = wide.std(ddof=1) / np.sqrt(wide.size)
    assert lo < m < hi and (hi - lo) == pytest.approx(2 * 1.96 * se, rel=0.15)
    assert bootstrap_mean([0.7]) == (0.7, None)                       # one seed: no interval
    assert bootstrap_mean([]) == (None, None)
    with pytest.raises(ValueError, match="values"):
        bootstrap_mean([1.0, float("nan")])
    with pytest.raises(ValueError, match="resamples"):
        bootstrap_mean([1.0, 2.0], resamples=0)


def _made(holds: list, mean=0.53, ci=(0.49, 0.57)) -> dict:
    return {"id": "mpc_lowest_pi_A", "claim": "MPC has the lowest PI in Task A", "kind": "paper",
            "source": "Sec. V-A", "holds": all(holds), "evidence": "e",
            "seeds_total": len(holds), "seeds_holding": sum(holds),
            "per_seed": [{"seed": s, "holds": h, "value": mean, "against": "mbpid", "at": None}
                         for s, h in enumerate(holds)],
            "quantity": {"name": "PI ratio", "unit": "", "value": mean, "mean": mean,
                         "ci95": list(ci), "holds_if": "< 1", "threshold": 1.0}}


def test_the_report_line():
    five = _made([True] * 5)
    assert seeds_text(five) == "holds in 5/5 seeds (PI ratio 0.53 [0.49, 0.57])"
    assert "holds in 5/5 seeds (PI ratio 0.53 [0.49, 0.57])" in conclusions_table([five])
    some = _made([True, False, True, False, True])
    assert seeds_text(some) == "holds in 3/5 seeds, not in seeds 1, 3 (PI ratio 0.53 [0.49, 0.57])"
    one = _made([True], ci=(0.53, 0.53))
    one["quantity"]["ci95"] = None
    assert seeds_text(one) == "holds in 1/1 seeds (PI ratio 0.53)"
    change = _made([False, False])
    change["quantity"].update(name="largest ΔE", unit="%", mean=0.1234, ci95=[-0.05, 0.3])
    assert seeds_text(change) == "holds in 0/2 seeds (largest ΔE +0.12 % [-0.05 %, +0.30 %])"


def test_a_conclusion_that_holds_in_some_seeds_says_what_differs(judged):
    cons, views, records = judged
    c = cons["mpc_lowest_pi_A"]
    assert "holds in seeds 0, 1" in c["cause"] and "does not hold in seed 2" in c["cause"]
    assert "(PI ratio 0.50;" in c["cause"] and "(PI ratio 1.50;" in c["cause"]
    assert "against MB-PID" in c["cause"]
    # the E and G behind the ratio: equal E, G -50 % where it holds and +50 % where it does not
    assert "E +0.0 %, G -50.0 %" in c["cause"] and "E +0.0 %, G +50.0 %" in c["cause"]
    # the mean 0.83 has the interval [0.5, 1.5], which holds 1: within the spread of the seeds
    assert "[0.50, 1.50] contains 1: " in c["cause"]
    assert c["cause_runs"] and {records[k]["spec"]["seed"] for k in c["cause_runs"]} == {2}
    assert "cause" not in cons["bs_highest_e_A"]                      # holds in every seed


@pytest.mark.parametrize("command", [["reproduce"], ["compare"], ["capability", "--dynamic"]])
@pytest.mark.parametrize("value", ["0", "-3", "1001"])
def test_bad_seed_counts_exit_2_with_one_line(command, value, capsys, tmp_path):
    rc = cli_main(command + ["--seeds", value, "--out", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1, err
    assert lines[0].startswith("vereniki: error:") and "--seeds" in lines[0], err
    assert "[1, 1000]" in lines[0], err                               # one range for all
    assert not (tmp_path / "runs").exists()
