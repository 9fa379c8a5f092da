"""The CLI's one table of subcommands and the translation of its options into library
arguments, each option once (in-process: no simulation runs here)."""

import pytest

from sim.cli import COMMANDS, build_parser, campaign_config
from sim.cli.options import UsageError, environment_choice, run_settings
from sim.study import FULL, QUICK, CampaignConfig
from sim.study.presets import REPRODUCE_SEEDS


def _args(*argv):
    return build_parser().parse_args(list(argv))


def test_every_command_of_the_table_is_a_subcommand():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert list(sub.choices) == list(COMMANDS)
    for name, command in COMMANDS.items():
        assert command.help and callable(command.handler), name


@pytest.mark.parametrize("argv,expected", [
    (("--calm",), ("calm", {})),
    (("--calm", "--current", "0.3"), ("current", {"speed": 0.3})),
    (("--current", "0.3"), ("sea", {"current_speed": 0.3})),
])
def test_calm_and_current_mean_the_same_for_run_and_for_a_campaign(argv, expected):
    run = environment_choice(_args("run", *argv), default="sea")
    campaign = environment_choice(_args("compare", *argv), default=None)
    assert run == campaign == expected
    cfg = campaign_config(_args("compare", *argv), "compare")
    assert (cfg.environment, dict(cfg.environment_config)) == expected


def test_the_sea_options_of_run_and_their_contradictions():
    kind, settings = environment_choice(_args("run", "--hs", "1", "--wind", "5", "--frozen",
                                              "--current", "0.2"), default="sea")
    assert kind == "sea" and settings == {"hs": 1.0, "wind_speed": 5.0, "frozen": True,
                                          "current_speed": 0.2}
    assert environment_choice(_args("run"), default="sea") == ("sea", {})
    assert environment_choice(_args("compare"), default=None) == (None, {})
    with pytest.raises(UsageError, match="--tp does not go with --calm"):
        environment_choice(_args("run", "--calm", "--tp", "4"), default="sea")
    with pytest.raises(UsageError, match="contradict"):
        environment_choice(_args("compare", "--environment", "calm", "--current", "0.1"),
                           default=None)
    assert environment_choice(_args("compare", "--environment", "current", "--current", "0.1",
                                    "--env-set", "direction=1"), default=None) == (
        "current", {"direction": 1.0, "speed": 0.1})


def test_run_settings():
    args = _args("run", "--set", "kp=1,2,3", "--set", "derivatives=difference",
                 "--no-parasitic", "--allocation", "qp")
    assert run_settings(args) == {"kp": (1.0, 2.0, 3.0), "derivatives": "difference",
                                  "parasitic": False, "allocation": "qp"}
    assert run_settings(_args("run")) == {}


def test_quick_preset_and_explicit_options():
    quick = campaign_config(_args("reproduce", "--quick"), "reproduce")
    assert (quick.t_final, quick.seeds, quick.mass_increases) == (300.0, 1, (0.0, 0.5, 0.9))
    assert (quick.match_tolerance, quick.match_max_evals, quick.match_dmax) == (0.5, 6, 13.0)
    mine = campaign_config(_args("reproduce", "--quick", "--t-final", "50", "--seeds", "3",
                                 "--mass-increases", "0,0.2", "--no-match"), "reproduce")
    assert (mine.t_final, mine.seeds, mine.mass_increases, mine.match_dmax) == (
        50.0, 3, (0.0, 0.2), None)
    full = campaign_config(_args("reproduce"), "reproduce")
    default = CampaignConfig()
    assert (full.t_final, full.mass_increases, full.match_tolerance,
            full.match_max_evals) == (default.t_final, default.mass_increases,
                                      default.match_tolerance, default.match_max_evals)
    assert full.seeds == REPRODUCE_SEEDS >= 5 and default.seeds == 1    # reproduce: over seeds
    assert campaign_config(_args("compare"), "compare").seeds == 1      # a single study: one
    assert FULL.settings() == {"t_final": None, "seeds": REPRODUCE_SEEDS,
                               "mass_increases": default.mass_increases,
                               "match_tolerance": 0.25, "match_max_evals": 8,
                               "parasitic_study": default.parasitic_study}
    assert quick.parasitic_study.t_final < full.parasitic_study.t_final       # a reduced study
    assert len(quick.parasitic_study.regimes) < len(full.parasitic_study.regimes)
    assert QUICK.settings(seeds=4)["seeds"] == 4 and QUICK.settings(seeds=None)["seeds"] == 1
    with pytest.raises(ValueError, match="'jobs' is not a preset field"):
        QUICK.settings(jobs=2)


def test_campaign_settings_per_controller():
    cfg = campaign_config(_args("compare", "--set", "mbpid.aggressiveness=0.5",
                                "--set", "bs.kp=1,2"), "compare")
    # the NMPC row runs in its real-time mode (the registry's study settings)
    assert dict(cfg.settings) == {"bs": (("kp", (1.0, 2.0)),), "mbpid": (("aggressiveness", 0.5),),
                                  "nmpc": (("mode", "rti"),)}
    assert cfg.studies == ("performance",) and cfg.tasks == ("A", "B")


def test_the_users_nmpc_mode_wins_over_the_study_setting():
    cfg = campaign_config(_args("compare", "--set", "nmpc.mode=converged"), "compare")
    assert dict(cfg.settings)["nmpc"] == (("mode", "converged"),)
