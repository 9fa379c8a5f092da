"""The registry's study settings: every study runs the NMPC in its real-time mode unless told
otherwise, and nothing else changes."""

import pytest

from ocp.registry import ControllerInfo, available_controllers, controller_info, study_settings
from sim.study import CampaignConfig
from sim.study.capability import CapabilityConfig
from sim.study.capability.dynamic import capability_spec
from sim.study.paper.scenarios import PaperPlan as _Plan


def test_only_the_nmpc_has_study_settings_and_they_are_its_real_time_mode():
    got = {n: dict(controller_info(n).study_settings) for n in available_controllers()}
    assert got.pop("nmpc") == {"mode": "rti"}
    assert got and all(v == {} for v in got.values())


def test_given_settings_win_and_unknown_names_get_only_theirs():
    assert study_settings("nmpc") == {"mode": "rti"}
    assert study_settings("nmpc", {"mode": "converged", "horizon": 20}) == \
        {"mode": "converged", "horizon": 20}
    assert study_settings("mbpid", {"aggressiveness": 0.5}) == {"aggressiveness": 0.5}
    assert study_settings("no-such-controller", {"a": 1}) == {"a": 1}


def test_a_campaigns_nmpc_runs_are_real_time_and_the_others_unchanged():
    cfg = CampaignConfig(studies=("performance",), controllers=("mbpid", "nmpc"),
                         settings={"mbpid": {"aggressiveness": 0.5}})
    assert dict(cfg.settings) == {"mbpid": (("aggressiveness", 0.5),),
                                  "nmpc": (("mode", "rti"),)}
    plan = _Plan(cfg, queue=None)          # base_spec needs no queue
    assert dict(plan.base_spec("A", "nmpc").settings) == {"mode": "rti"}
    assert dict(plan.base_spec("A", "mbpid").settings) == {"aggressiveness": 0.5}
    # the same config again (replace re-runs the checks) keeps the same settings
    assert CampaignConfig(**{**cfg.__dict__}).settings == cfg.settings
    user = CampaignConfig(studies=("performance",), controllers=("nmpc",),
                          settings={"nmpc": {"mode": "converged"}})
    assert dict(user.settings) == {"nmpc": (("mode", "converged"),)}


def test_the_capability_analysis_runs_the_nmpc_in_real_time_too():
    cfg = CapabilityConfig(directions_deg=(0.0,))
    nmpc = capability_spec(cfg, "nmpc", "jet_A_failed", 0.0, 5.0, {"jets_available": (False, True, True)})
    assert dict(nmpc.settings) == {"mode": "rti", "jets_available": (False, True, True)}
    assert dict(capability_spec(cfg, "mbpid", "intact", 0.0, 5.0).settings) == {}


@pytest.mark.parametrize("value", [5, "mode", (("mode",),)])
def test_study_settings_that_are_not_pairs_are_refused(value):
    with pytest.raises(ValueError, match="study_settings="):
        ControllerInfo("x", "a:b", study_settings=value)
