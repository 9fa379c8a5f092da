"""What a run leaves: its health, its stem, its NPZ (reference, measurement, environment
wrench) and its CSV."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest

from model import Platform
from ocp.classical.mbpid import MBPIDConfig
from ocp.interface import Status
from ocp.registry import make_controller
from sim.environment import CalmWater, ConstantCurrent
from sim.run_record import (
    FAR_OUTSIDE_FACTOR,
    failure_summary,
    health,
    run_stem,
    save_run,
    series_columns,
    settings_far_outside,
)
from sim.simulate import simulate
from sim.tasks import get_task


def test_failure_summary_groups_reasons_that_differ_in_their_numbers():
    status = [Status.OK, Status.SOLVER_FAILED, Status.SOLVER_FAILED, Status.FALLBACK,
              Status.SOLVER_FAILED]
    reasons = ["", "command 1.5e+300 N too large", "command 2e+301 N too large", "qp 3",
               "command 7 N too large"]
    s = failure_summary(status, reasons)
    assert s["controller_failures"] == 4 and s["failed_step_fraction"] == pytest.approx(0.8)
    assert s["failure_reason"] == f"{Status.SOLVER_FAILED} (command 1.5e+300 N too large)"
    assert s["failure_reason_count"] == 3
    clean = failure_summary([Status.OK] * 3, [])
    assert clean["controller_failures"] == 0 and clean["failure_reason"] is None


def test_settings_far_outside_against_the_default():
    assert settings_far_outside(MBPIDConfig()) == []
    near = MBPIDConfig(kp=tuple(v * 0.9 * FAR_OUTSIDE_FACTOR for v in MBPIDConfig().kp))
    assert settings_far_outside(near) == []
    far = MBPIDConfig(kp=(1e300, 1e300, 1e300), ki=(0.0, 0.0, 0.0))
    (entry,) = settings_far_outside(far)          # ki = 0 is below, never "far outside"
    assert entry.startswith("kp=1e+300,1e+300,1e+300 (default ")
    assert settings_far_outside(None) == []


def test_the_paper_variants_are_not_far_outside():
    task = get_task("A")
    for name in ("bs-paper", "bs", "lmpc", "mbpid"):
        ctrl = make_controller(name, Platform.shared(), task.problem())
        assert settings_far_outside(ctrl.config) == [], name


def test_health():
    ok = failure_summary([Status.OK] * 9 + [Status.SOLVER_FAILED], [])
    assert health(ok, []) == (True, [])             # 10 % is not more than 10 %
    bad = failure_summary([Status.OK] * 8 + [Status.SOLVER_FAILED] * 2, [""] * 8 + ["x", "x"])
    healthy, why = health(bad, ["kp=1"])
    assert not healthy and "20 % of the steps failed" in why[0] and "kp=1" in why[1]


def test_stem_names_task_controller_seed_and_a_hash_of_the_rest():
    a = run_stem("A", "mbpid", 0, {"mass_factor": 1.0, "settings": {"kp": [1, 2, 3]}})
    assert a.startswith("taskA_mbpid_s0_") and len(a.rsplit("_", 1)[1]) == 4
    assert a == run_stem("A", "mbpid", 0, {"settings": {"kp": [1, 2, 3]}, "mass_factor": 1.0})
    assert a != run_stem("A", "mbpid", 0, {"mass_factor": 1.5, "settings": {"kp": [1, 2, 3]}})
    assert run_stem("B", "lmpc+qp", 3, {}).startswith("taskB_lmpc+qp_s3_")


@pytest.fixture(scope="module")
def current_run():
    env = ConstantCurrent(0.3, 0.5)
    return simulate("B", "mbpid", environment=env, t_final=5.0, seed=0)


def test_the_environment_wrench_is_the_waters_push(current_run):
    r = current_run
    assert r.tau_env.shape == (len(r.t), 3)
    # at rest at t = 0 the platform feels the current's Morison drag (model.Platform.morison)
    p = Platform.shared()
    c, s = np.cos(r.x[0, 2]), np.sin(r.x[0, 2])
    v_b = np.array([[c, s], [-s, c]]) @ (0.3 * np.array([np.cos(0.5), np.sin(0.5)]))
    tau, _ = p.morison(r.x[0, 3:6], np.tile(v_b[:, None], (1, 3)), np.zeros((2, 3)))
    np.testing.assert_allclose(r.tau_env[0], np.asarray(tau).ravel(), rtol=1e-9, atol=1e-6)
    calm = simulate("B", "mbpid", environment=CalmWater(), t_final=2.0, seed=0)
    assert np.abs(calm.tau_env).max() < 1e-6 * np.abs(r.tau_env).max()


def test_reference_and_measurement_are_what_the_controller_saw(current_run):
    r = current_run
    task = get_task("B")
    np.testing.assert_array_equal(r.eta_ref, np.tile(task.eta_target, (len(r.t), 1)))
    np.testing.assert_array_equal(r.measurement[:, :3], r.x[:, :3])    # the ideal sensor
    bs = simulate("A", "bs", t_final=3.0)
    assert not np.allclose(bs.eta_ref[0], bs.eta_ref[-1])             # its own trajectory
    assert not np.allclose(bs.eta_ref[-1], get_task("A").eta_target)


def test_npz_and_csv_hold_every_series(current_run, tmp_path):
    paths = save_run(current_run, tmp_path, "r", formats=("csv",))
    assert set(paths) == {"json", "npz", "csv"}
    z = np.load(paths["npz"])
    for key in ("eta_ref", "measurement", "tau_env", "measurement_names", "reasons"):
        assert key in z.files
    assert z["measurement"].shape == (len(current_run.t), 18)
    with open(paths["csv"]) as f:
        rows = list(csv.reader(f))
    header = rows[0]
    assert all(h.endswith("]") and " [" in h for h in header)
    assert header[0] == "t [s]" and "tau_env_X [N]" in header and "tau_env_N [N m]" in header
    assert "ref_psi [rad]" in header and "meas_eta_dot_x [m/s]" in header
    assert len(rows) == len(current_run.t) + 1
    cols = series_columns(current_run)
    i = header.index("tau_env_Y [N]")
    assert float(rows[3][i]) == current_run.tau_env[2, 1]
    assert rows[1][-2] == current_run.status[0]
    assert len(header) == len(cols) + 2
    with pytest.raises(ValueError, match="formats='xls'"):
        save_run(current_run, tmp_path, "r", formats=("xls",))


def test_an_absurd_gain_makes_an_unhealthy_run():
    r = simulate("B", "mbpid", controller_settings={"kp": (1e300, 1e300, 1e300)}, t_final=5.0)
    assert not r.healthy and r.summary["healthy"] is False
    assert r.metrics["controller_failures"] > 0.1 * len(r.t)
    assert len(r.summary["unhealthy_because"]) == 2
    ok = simulate("B", "mbpid", t_final=5.0)
    assert ok.healthy and ok.metrics["unhealthy_because"] == []
    assert dataclasses.is_dataclass(ok)
