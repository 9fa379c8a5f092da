"""Closed-loop properties of the foundation: MB-PID reaches the target, runs are finite and saved.

What each controller commands against the jets' bounds is checked in
``tests/sim/test_commands.py`` (the plant clips thrust and angle rate itself, so its state
cannot show a controller's violation).
"""

import math

import numpy as np
import pytest

from sim import TASKS, simulate
from sim.environment import ConstantCurrent


@pytest.fixture(scope="module")
def task_a_calm():
    return simulate("A", "mbpid")


@pytest.fixture(scope="module")
def task_a_current():
    return simulate("A", "mbpid", environment=ConstantCurrent(0.5, TASKS["A"].disturbance_direction))


def assert_finite_run(res):
    """States and commands finite, every thrust command at least J_min, every step ``ok``."""
    assert np.all(np.isfinite(res.x)) and np.all(np.isfinite(res.u))
    assert res.u[:, 0:3].min() >= res.config["params"]["J_min"]
    assert set(res.status) == {"ok"} and res.metrics["controller_failures"] == 0


def test_task_a_calm_full_600s_ends_in_target(task_a_calm):
    r = task_a_calm
    assert r.t[-1] == pytest.approx(600.0)
    assert_finite_run(r)
    m = r.metrics
    assert m["in_target_at_end"] and m["time_to_target_s"] is not None
    # the task's 5 m target circle and 10 deg heading tolerance (sim/tasks.py)
    assert math.hypot(*m["final_position_m"]) < 5.0 and abs(m["final_heading_deg"]) < 10.0
    assert m["E_J"] > 0 and m["G"] > 0 and m["PI"] > 0


def test_task_a_with_head_current_ends_in_target(task_a_current, task_a_calm):
    r = task_a_current
    assert_finite_run(r)
    assert r.metrics["in_target_at_end"]
    # the integrator removes the current's steady push (measured 3.6 mm)
    assert math.hypot(*r.metrics["final_position_m"]) < 1.0
    # holding station against a current costs energy
    assert r.metrics["E_J"] > task_a_calm.metrics["E_J"]


def test_the_current_pushes_the_platform_towards_the_start(task_a_current, task_a_calm):
    # against the task: the path is delayed, so the accumulated error is larger
    assert task_a_current.metrics["G"] > task_a_calm.metrics["G"]


def test_task_b_holds_station_and_turns_to_zero():
    r = simulate("B", "mbpid", t_final=200.0,
                 environment=ConstantCurrent(0.3, TASKS["B"].disturbance_direction))
    assert_finite_run(r)
    # the task's 5 m target circle; measured 1.0 m
    assert r.metrics["in_target_at_end"] and r.metrics["d_max_m"] < 5.0


def test_heavier_plant_is_slower_with_the_same_controller():
    light = simulate("A", "mbpid", t_final=60.0)
    heavy = simulate("A", "mbpid", t_final=60.0, mass_factor=1.9)
    # same command law, 1.9 x the rigid-body mass: the heavier plant lags behind
    d_light = np.hypot(*light.x[-1, :2])
    d_heavy = np.hypot(*heavy.x[-1, :2])
    assert d_heavy > d_light
    assert heavy.config["mass_factor"] == 1.9


def test_parasitic_reduction_switch_reaches_the_allocator():
    on = simulate("A", "mbpid", t_final=30.0)
    off = simulate("A", "mbpid", t_final=30.0, controller_settings={"parasitic": False})
    assert off.config["controller_config"]["parasitic"] is False
    # at the start the jets point at 0 and must turn: with the reduction they push less meanwhile
    assert on.u[:20, :3].sum() < off.u[:20, :3].sum()


def test_results_are_saved_and_reloadable(tmp_path, task_a_calm):
    import json

    paths = task_a_calm.save(tmp_path, "run")
    summary = json.loads(paths["json"].read_text())
    for key in ("task", "controller", "seed", "metrics", "config"):
        assert key in summary
    for key in ("E_J", "G", "PI", "d_max_m", "time_to_target_s", "in_target_at_end",
                "final_position_m", "final_heading_deg", "max_thrust_N", "max_angle_rate_rad_s"):
        assert key in summary["metrics"]
    data = np.load(paths["npz"])
    np.testing.assert_array_equal(data["x"], task_a_calm.x)
    assert list(tmp_path.glob("*.tmp")) == []
