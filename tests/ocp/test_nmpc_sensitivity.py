"""The real-time QP's sensitivity gain and the predictor feedback (``rti_feedback="predictor"``):
the gain against finite differences of the QP itself, the predictor's command against the QP
solved at the measured state, the setting's checks, and the split's equality to the unsplit
step.

In memory (``codegen=False``: the real-time QP is qrqp's, an exact active set) on a short
horizon, as in tests/ocp/test_nmpc_rti.py.
"""

import dataclasses

import numpy as np
import pytest

from model import NX
from ocp.nmpc import NMPCConfig
from sim import simulate

from .test_nmpc_rti import Unprepared, _split_against_unsplit, controller, generated  # noqa: F401


def _prepared_after(t_final: float, **settings):
    """A predictor NMPC after ``t_final`` s of Task A (calm water, the true state), prepared for
    the next step, and that preparation."""
    ctrl = controller(mode="rti", codegen=False, rti_feedback="predictor", **settings)
    simulate("A", ctrl, t_final=t_final, seed=0)
    ctrl.prepare()
    prep = ctrl._prepared
    assert prep is not None and prep.predicted is not None
    return ctrl, prep


def _first_command(ctrl, prep, x0, d):
    return ctrl._feedback_qp(x0, d, prep)["u_plan"][:, 0]


#: Physical sizes of a change of each input of the gain: :data:`OFFSET` for the state, 50 N,
#: 50 N and 2 kN m for the disturbance estimate.
def _steps():
    return np.r_[np.abs(OFFSET), 50.0, 50.0, 2000.0]


@pytest.mark.parametrize("t_final", [3.0, 60.0])
def test_the_gain_equals_central_differences_of_the_qp(t_final):
    # at 3 s every jet idles at its thrust bound (active: held), at 60 s two push
    ctrl, prep = _prepared_after(t_final)
    pred = prep.predicted
    G = pred["gain"]
    assert G.shape == (6, NX + 3) and np.all(np.isfinite(G))
    steps = _steps()
    change, err = np.zeros((6, NX + 3)), np.zeros((6, NX + 3))
    for j in range(NX + 3):
        h = 1e-4 * steps[j]
        sides = []
        for s in (1.0, -1.0):
            x0, d = pred["x"].copy(), prep.d_hat.copy()
            if j < NX:
                x0[j] += s * h
            else:
                d[j - NX] += s * h
            sides.append(_first_command(ctrl, prep, x0, d))
        change[:, j] = (sides[0] - sides[1]) / (2 * h) * steps[j]
        err[:, j] = G[:, j] * steps[j] - change[:, j]
    # the command's change for each physical change of an input: the gain's within 0.01 N
    # and 1e-5 rad of the QP's own (measured 1e-4 N and 4e-8 rad; the responses are up to
    # 100 N and 0.05 rad, a jet held at its bound leaves O(1/rho) of a response)
    assert np.max(np.abs(err[:3])) < 0.01, np.abs(err[:3]).max()
    assert np.max(np.abs(err[3:])) < 1e-5, np.abs(err[3:]).max()
    assert np.max(np.abs(change[3:])) > 1e-3          # the angles do respond
    if t_final > 30:
        assert np.max(np.abs(change[:3])) > 10.0      # and the pushing jets' thrust


def _measured(m, x):
    return dataclasses.replace(m, eta=x[0:3].copy(), nu=x[3:6].copy(), J=x[6:9].copy(),
                               phi=x[9:12].copy())


def _pair_at(offset, t: float):
    """Two predictor NMPCs with the same history up to ``t`` s of Task A (calm water), the next
    measurement at their predicted state plus ``offset``: the first applies its predictor, the
    second (its prediction dropped) solves the prepared QP at the measured state, as
    ``rti_feedback="qp"`` does. Their commands, the uncorrected one and the first's info."""
    seen = []
    first = controller(mode="rti", codegen=False, rti_feedback="predictor")
    real = first.step
    first.step = lambda t, m: seen.append(m) or real(t, m)
    simulate("A", first, t_final=t, seed=0)
    pr = controller(mode="rti", codegen=False, rti_feedback="predictor")
    qp = controller(mode="rti", codegen=False, rti_feedback="predictor")
    for c in (pr, qp):
        c.reset(0.0, seen[0])
        for m in seen:
            c.step(m.t, m)
            c.prepare()
    pred = pr._prepared.predicted
    qp._prepared.predicted = None
    m = _measured(seen[-1], pred["x"] + offset)
    m = dataclasses.replace(m, t=seen[-1].t + 1.0)
    u_pr, info = pr.step(m.t, m)
    u_qp, info_qp = qp.step(m.t, m)
    assert "predictor_correction" not in info_qp
    u_zero = np.asarray(pred["out"]["u_plan"])[:, 0]
    assert info["reason"] == "real_time"
    return u_pr, u_qp, u_zero, info


#: A measurement off the prediction: 5 cm, 0.5 deg of heading, 1 cm/s, 0.02 deg/s, 50 N of
#: thrust, 0.2 deg of angle (a step's sensor noise and gust are about a tenth of it).
OFFSET = np.r_[0.05, -0.04, 0.009, 0.01, -0.008, 3e-4, 50.0, -40.0, 30.0, 0.0035, -0.003, 0.002]


def test_at_the_predicted_state_the_predictor_gives_the_qp_feedbacks_command_bit_for_bit():
    u_pr, u_qp, u_zero, info = _pair_at(np.zeros(NX), 40.0)
    np.testing.assert_array_equal(u_pr, u_qp)
    assert np.all(info["predictor_correction"] == 0)


def test_off_the_prediction_the_predictor_errs_at_second_order():
    # at 60 s of Task A (one SQP step accepted): measured at a tenth of OFFSET, the predictor's
    # error 0.15 of the uncorrected command's in thrust and 0.005 in angle, and 99 times
    # smaller again at a hundredth (a first-order error would shrink 10 times)
    errs = {}
    for scale in (0.1, 0.01):
        u_pr, u_qp, u_zero, info = _pair_at(scale * OFFSET, 60.0)
        assert info["iterations"] == 1
        errs[scale] = (np.abs(u_pr - u_qp), np.abs(u_zero - u_qp))
    (err, err_zero), (err_small, _) = errs[0.1], errs[0.01]
    thrust, angle = slice(0, 3), slice(3, 6)
    assert np.max(err[thrust]) < 0.3 * np.max(err_zero[thrust])
    assert np.max(err[angle]) < 0.05 * np.max(err_zero[angle])
    for part in (thrust, angle):
        assert np.max(err_small[part]) < np.max(err[part]) / 30.0


def test_the_predictor_split_gives_the_unsplit_commands_bit_for_bit_in_memory():
    res = _split_against_unsplit(codegen=False, rti_feedback="predictor")
    assert "real_time" in res.reasons


def test_the_predictor_split_gives_the_unsplit_commands_bit_for_bit_generated(generated):  # noqa: F811
    res = _split_against_unsplit(codegen=True, rti_feedback="predictor")
    assert "real_time" in res.reasons


@pytest.mark.parametrize("kwargs,match", [
    ({"rti_feedback": "sensitivity"}, r"rti_feedback='sensitivity' is not known.*qp, predictor"),
    ({"rti_feedback": "predictor", "mode": "converged"},
     r"rti_feedback='predictor' applies to mode='rti' only"),
])
def test_bad_rti_feedback_settings_name_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        NMPCConfig(**kwargs)
