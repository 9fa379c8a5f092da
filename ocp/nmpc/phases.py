"""The NMPC's real-time step in two phases: preparation and feedback (``mode="rti"``).

A real-time iteration linearises the OCP at a guess and solves one QP. Only the QP's
initial-state constraint and the disturbance estimate depend on the new measurement, so the
step splits in two:

* :meth:`RealTimePhases.prepare`, called after the previous command was applied and before the
  next measurement arrives: the EKF's time update with that command, the warm start shifted
  by the intervals the next step will have elapsed, its initial state kept at the plan's own
  prediction; the QP of one SQP step at it (Hessian, Jacobian, gradient, bounds, and their
  sensitivities to the disturbance estimate: one call of the generated preparation Function,
  :func:`ocp.nmpc.rti.prepare_function`) and the steady-state target;
* the feedback (:meth:`ocp.nmpc.NMPC.feedback`): the EKF update with the measurement, the QP
  with the measured initial state (one call of the feedback Function,
  :func:`ocp.nmpc.rti.feedback_function`), its judgement, any further SQP step or the rescue,
  the bounds of the command and the command.

With ``rti_feedback="predictor"`` the preparation also solves the step at the EKF's predicted
state (the QP, its judgement, any further step or the rescue) and takes the QP's sensitivity
gain (:mod:`ocp.nmpc.sensitivity`); the feedback then corrects the planned first command by the
gain times the measured state's and the updated estimate's difference from the prediction
(:meth:`RealTimePhases._predicted_step`), and solves at the measured state only where the
predicted solve or its gain failed.

The disturbance estimate enters the linearisation (the dynamics and the steady-state target
depend on it), so the preparation takes the EKF's prediction of it (its value after the time
update with the previous command, before this step's measurement update) and also returns
the constraints' sensitivity to it. The feedback takes the estimate after the measurement
update: it and its steady-state target move the QP's constraint bounds and gradient to first
order (the Jacobian and the Hessian stay at the prediction), and the further SQP steps and the
rescue solve the OCP at it, as the unsplit step did. Why not the prediction alone: delaying the estimate by
one step that way moved Task B's G in the sea by +8 % (seed 0, 600 s: 6238 against the
converged 5756 m s, where the unsplit step was within 2 %).

``step(t, m)`` is ``prepare()`` then ``feedback(t, m)`` whenever no valid preparation is at
hand, so a caller that never prepares gets the same commands. A preparation is valid for the
state it was made from: the controller's plan age and its stored solution; a step, a
:meth:`safe_command` or a reset in between makes it stale and the feedback prepares again.
In the converged mode the preparation does nothing and the feedback is the whole step.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from model import NX
from model.numeric import NumericFunction

from . import multiple_shooting as ms
from . import sensitivity as nmpc_sensitivity
from .layout import FUNCTION_OUTPUTS

__all__ = ["Prepared", "RealTimePhases"]


@dataclass
class Prepared:
    """What :meth:`RealTimePhases.prepare` computed for the next step.

    Attributes
    ----------
    token : tuple
        The controller's plan age and the identity of its stored solution when prepared.
    solution : object
        The stored solution itself (so that its identity is not reused while this lives).
    d_hat : (3,) array
        The disturbance estimate of the step's OCP [N, N, N m] (the EKF's prediction).
    w0, lam_x, lam_g : array or None
        The shifted guess (``z_0`` the plan's prediction) and multipliers; ``None`` without a
        stored solution.
    qp, J_target : array or None
        The packed QP at ``w0`` and the steady-state target; ``None`` where the step has no
        prepared QP (converged mode, no solution yet, or the preparation failed).
    predicted : dict or None
        With ``rti_feedback="predictor"``: the step solved at the predicted state, ``{"out",
        "reason", "info", "x", "gain"}`` (the accepted solution, why it was accepted, the
        step's solver fields of ``info``, the predicted state [SI] and the gain ``G`` of
        :func:`ocp.nmpc.sensitivity.gain_function`); ``None`` otherwise or where that solve
        or its gain failed (the feedback then solves at the measured state).
    time_s : float
        Wall time of the preparation [s].
    """

    token: tuple
    solution: object
    d_hat: np.ndarray
    w0: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    lam_g: np.ndarray | None = None
    qp: np.ndarray | None = None
    J_target: np.ndarray | None = None
    predicted: dict | None = None
    time_s: float = 0.0


class RealTimePhases:
    """The preparation phase of :class:`ocp.nmpc.NMPC` (see the module docstring) and the calls
    of its solver Functions. Reads the controller's ``config``, ``ocp``, ``observer``,
    ``eta_ref``, ``_warm``, ``_age`` and ``_numeric``."""

    _prepared: Prepared | None = None
    _applied: np.ndarray | None = None
    _last_target: tuple | None = None

    def _token(self) -> tuple:
        return (self._age, id(self._warm.w))

    def _phase_function(self, name: str) -> NumericFunction:
        """The generated phase Function ``name`` if given, else the in-memory one."""
        fn = self._numeric.get(name)
        if fn is None:
            fn = NumericFunction(self.ocp.rti_split_functions()[name])
            self._numeric[name] = fn
        return fn

    def _time_update(self) -> None:
        """The EKF's time update with the last applied command, once (the first thing a
        preparation, or a safe command, does)."""
        if self._applied is not None and self.observer is not None:
            self.observer.predict(self._applied)
        self._applied = None

    def prepare(self) -> None:
        """Prepare the next step from what is known before its measurement (the module
        docstring): the EKF's time update with the command just applied, and in the real-time
        mode the shifted guess and its QP. Harmless to call when there is nothing to prepare."""
        t0 = time.perf_counter()
        self._time_update()
        cfg, ocp, warm = self.config, self.ocp, self._warm
        d = self.observer.d if self.observer is not None else np.zeros(3)
        prep = Prepared(self._token(), warm.w, d)
        if cfg.mode == "rti" and not warm.empty:
            age = self._age + cfg.shift
            prep.w0 = ocp.shift_primal(warm.w, None, age)
            prep.lam_x, prep.lam_g = ocp.shift_dual(warm.lam_x, warm.lam_g, age)
            if np.all(np.isfinite(prep.w0)):
                prep.J_target = self._target_of(d)
                try:
                    prep.qp = self._phase_function("rti_prepare")(
                        self.eta_ref, d, prep.J_target, prep.w0, prep.lam_g, ocp.pose_weights)
                except RuntimeError:        # the feedback then runs the unsplit step
                    prep.qp = prep.J_target = None
            if prep.qp is not None and cfg.rti_feedback == "predictor":
                prep.predicted = self._solve_predicted(prep)
        prep.time_s = time.perf_counter() - t0
        self._prepared = prep

    def _solve_predicted(self, prep: Prepared) -> dict | None:
        """The step solved at the predicted state, with the sensitivity gain of its QP
        (``rti_feedback="predictor"``), or ``None`` where either fails. The predicted state is
        the EKF's (its time update is done), without an EKF the shifted plan's own."""
        ocp = self.ocp
        if self.observer is not None:
            x_pred = np.asarray(self.observer.x, float).copy()
        else:
            x_pred = prep.w0[:NX] * ocp.x_scale
        info = {"attempts": [], "budget_exceeded": False}
        out, reason = self._solve(x_pred, prep.d_hat, info, prep)
        if out is None:
            return None
        w, lam_x, lam_g = (np.asarray(out[k], float).reshape(-1)
                           for k in ("w", "lam_x", "lam_g"))
        if out.get("iterations") == 1 and info["attempts"][0]["solver"] == "sqp":
            qp, dw = prep.qp, w - prep.w0           # the prepared QP's own step
        else:   # a further step or the rescue: the QP at the accepted point
            try:
                qp = self._phase_function("rti_prepare")(
                    self.eta_ref, prep.d_hat, prep.J_target, w, lam_g, ocp.pose_weights)
            except RuntimeError:
                return None
            dw = np.zeros(ocp.nw)
        try:
            gain = self._phase_function("rti_gain")(qp, dw, lam_x, lam_g, self.eta_ref,
                                                    prep.d_hat)
        except RuntimeError:
            return None
        if not np.all(np.isfinite(gain)):
            return None
        return {"out": out, "reason": reason, "info": info, "x": x_pred, "gain": gain}

    def _predicted_step(self, prep, x0, d_hat, info) -> tuple[dict, str, np.ndarray]:
        """The step prepared at the predicted state (``rti_feedback="predictor"``), its first
        command moved by the QP's sensitivity to the measured state and the updated estimate
        (:func:`ocp.nmpc.sensitivity.predicted_command`): ``(out, reason, d_hat it was solved
        at)``."""
        pred = prep.predicted
        info.update(pred["info"])
        out = dict(pred["out"])
        u_plan = np.array(out["u_plan"], float)
        dx = np.asarray(x0, float).reshape(NX) - pred["x"]
        u_plan[:, 0] = nmpc_sensitivity.predicted_command(u_plan[:, 0], pred["gain"], dx,
                                                          np.asarray(d_hat) - prep.d_hat)
        out["u_plan"] = u_plan
        info["predictor_correction"] = u_plan[:, 0] - np.asarray(pred["out"]["u_plan"])[:, 0]
        return out, pred["reason"], prep.d_hat

    def _target_of(self, d) -> np.ndarray:
        """The steady-state target of the estimate ``d``: the last step's (every solve returns
        the target of its estimate, and the EKF's time update leaves the estimate as it is, a
        random walk), else solved now."""
        last = self._last_target
        if last is not None and np.array_equal(last[0], d):
            return last[1]
        return self.ocp._target_num(self.eta_ref, d).reshape(-1)

    def _take_prepared(self) -> Prepared:
        """The valid preparation of this step (made now if there is none), consumed."""
        prep = self._prepared
        if prep is None or prep.token != self._token() or prep.solution is not self._warm.w:
            self.prepare()
            prep = self._prepared
        self._prepared = None
        return prep

    def _feedback_qp(self, x0, d_hat, prep: Prepared) -> dict:
        """The feedback Function on the prepared QP with the measured state ``x0`` and the
        updated estimate ``d_hat``: the OCP Function's outputs by name (raises
        ``RuntimeError`` when its QP fails)."""
        ocp = self.ocp
        res = self._phase_function("rti_feedback")(
            x0, prep.d_hat, d_hat, self.eta_ref, ocp.pose_weights, prep.J_target, prep.qp,
            prep.w0, prep.lam_x, prep.lam_g)
        out = ms.outputs_dict(res, FUNCTION_OUTPUTS)
        out["stats"] = None
        return out

    def _call_feedback(self, x0, d_hat, prep: Prepared) -> dict:
        """:meth:`_feedback_qp` as :meth:`_call`'s output dict (a failure as its error)."""
        try:
            return self._feedback_qp(x0, d_hat, prep)
        except RuntimeError as exc:
            return self._failed_call(exc)

    def _call(self, solver, x0, d_hat, w0, lx, lg, overrides) -> dict:
        ocp = self.ocp
        lx = np.zeros(ocp.nw) if lx is None else lx
        lg = np.zeros(ocp.ng) if lg is None else lg
        fn = self._numeric.get(solver)
        try:
            if fn is not None:
                res = fn(x0, self.eta_ref, d_hat, w0, lx, lg, ocp.pose_weights)
                out = ms.outputs_dict(res, FUNCTION_OUTPUTS)
                out["stats"] = None
            else:
                # ipopt alone has a time option (one value: its nlpsol is built once); not
                # without a plan to fall back on, where a late plan is still applied
                limit = ({"cpu_time": self.config.time_budget}
                         if solver == "ipopt" and self.config.deadline and self._has_plan()
                         else {})
                out = ocp.solve(solver, x0, self.eta_ref, d_hat, w0, lx, lg, **overrides,
                                **limit)
        except RuntimeError as exc:         # a solver that raises counts as a failure
            out = self._failed_call(exc)
        st = out.get("stats")
        if st:
            out["iterations"] = int(st.get("iter_count", -1))
            out["return_status"] = str(st.get("return_status"))
        return out

    def _failed_call(self, exc) -> dict:
        ocp = self.ocp
        return {"w": np.full(ocp.nw, np.nan), "u_plan": np.full((6, ocp.N), np.nan),
                "cost": np.nan, "max_violation": np.nan, "kkt_inf": np.nan, "stats": None,
                "error": str(exc).splitlines()[0] if str(exc) else "RuntimeError"}
