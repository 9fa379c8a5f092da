"""The shared controller interface: the one settings -> config conversion, the aggressiveness
mechanism, the value parsing of ``--set`` and the status vocabulary."""

from __future__ import annotations

import dataclasses

import pytest

from model import Platform
from ocp.interface import (
    STATUSES,
    Status,
    config_from_settings,
    is_failure,
    parse_setting_value,
)
from ocp.registry import (
    available_controllers,
    controller_info,
    make_controller,
    register_controller,
    unregister_controller,
)
from sim.tasks import TASKS

PLATFORM = Platform()
PROBLEM = TASKS["B"].problem()
#: The package's own controllers (registered as "module:function"; other test modules register
#: callables of their own, whose metadata is theirs to keep).
#: (nmpc-c, the NMPC's C export, builds a library per config: tests/sim/test_deploy.py)
PACKAGE = sorted(n for n in available_controllers()
                 if isinstance(controller_info(n).factory, str) and n != "nmpc-c")


@dataclasses.dataclass(frozen=True)
class _Plain:
    gain: float = 1.0


@dataclasses.dataclass(frozen=True)
class _Scalable:
    gain: float = 1.0
    other: float = 0.0

    def scaled(self, s: float) -> _Scalable:
        return dataclasses.replace(self, gain=self.gain * s)


def test_config_from_settings_applies_aggressiveness_after_the_overrides():
    cfg = config_from_settings(_Scalable, {"gain": 2.0, "aggressiveness": 3.0})
    assert cfg == _Scalable(gain=6.0)
    base = _Scalable(other=5.0)
    assert config_from_settings(_Scalable, {"aggressiveness": 2.0}, base=base) == \
        _Scalable(gain=2.0, other=5.0)
    settings = {"aggressiveness": 2.0}
    config_from_settings(_Scalable, settings)
    assert settings == {"aggressiveness": 2.0}          # the caller's dict is left alone


def test_config_without_scaled_rejects_aggressiveness_naming_the_config():
    with pytest.raises(ValueError, match=r"aggressiveness.*_Plain has no aggressiveness"):
        config_from_settings(_Plain, {"aggressiveness": 1.5})
    assert config_from_settings(_Plain, {"gain": 2.0}) == _Plain(2.0)


def test_unknown_setting_names_the_allowed_ones():
    with pytest.raises(ValueError,
                       match=r"'gian' is not known to _Plain \(did you mean gain\?\); allowed: gain"):
        config_from_settings(_Plain, {"gian": 2.0})


@pytest.mark.parametrize("name", PACKAGE)
def test_every_controller_with_an_aggressiveness_setting_scales_its_config(name):
    info = controller_info(name)
    assert info.aggressiveness is not None
    plain = make_controller(name, PLATFORM, PROBLEM)
    scaled = make_controller(name, PLATFORM, PROBLEM, aggressiveness=1.5)
    assert scaled.config == plain.config.scaled(1.5) != plain.config


def _plain_factory(platform, problem, **settings):
    cfg = config_from_settings(_Plain, settings)
    ctrl = make_controller("mbpid", platform, problem)
    ctrl.config = cfg
    return ctrl


def test_every_registered_controller_accepts_or_rejects_aggressiveness_as_registered():
    register_controller("plain-test", _plain_factory, "a controller without aggressiveness")
    try:
        for name in [*PACKAGE, "plain-test"]:
            if controller_info(name).aggressiveness is None:
                with pytest.raises(ValueError, match="no aggressiveness setting"):
                    make_controller(name, PLATFORM, PROBLEM, aggressiveness=1.2)
            else:
                make_controller(name, PLATFORM, PROBLEM, aggressiveness=1.2)
        assert controller_info("plain-test").aggressiveness is None
    finally:
        unregister_controller("plain-test")


@pytest.mark.parametrize("raw, value", [("true", True), ("FALSE", False), ("3", 3.0),
                                        ("-1e-5", -1e-5), ("1,2,3", (1.0, 2.0, 3.0)),
                                        ("pinv", "pinv"), ("1,x", "1,x"), ("", "")])
def test_parse_setting_value(raw, value):
    got = parse_setting_value(raw)
    assert got == value and type(got) is type(value)


def test_status_vocabulary():
    assert Status.OK in STATUSES and len(set(STATUSES)) == len(STATUSES)
    assert not is_failure(Status.OK)
    assert all(is_failure(s) for s in STATUSES if s != Status.OK)
