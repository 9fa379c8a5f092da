"""The NMPC's real-time step in two phases: preparation and feedback (``mode="rti"``).

A real-time iteration linearises the OCP at a guess and solves one QP. Only the QP's
initial-state constraint depends on the new measurement, so the step splits in two:

* :meth:`RealTimePhases.prepare`, called after the previous command was applied and before the
  next measurement arrives: the warm start shifted by the intervals the next step will have
  elapsed, its initial state kept at the plan's own prediction; the QP of one SQP step at it
  (Hessian, Jacobian, gradient, bounds: one call of the generated preparation Function,
  :func:`ocp.nmpc.rti.prepare_function`) and the steady-state target;
* the feedback (:meth:`ocp.nmpc.NMPC.feedback`): the EKF update with the measurement, the QP
  with the measured initial state (one call of the feedback Function,
  :func:`ocp.nmpc.rti.feedback_function`), its judgement, any further SQP step or the rescue,
  the guard of the command and the command.

The disturbance estimate enters the linearisation (the dynamics and the steady-state target
depend on it), so the preparation takes the EKF's prediction of it (its value after the time
update with the previous command, before this step's measurement update), and every solve of
the step (a further SQP step, the converged rescue) uses that same value: one OCP per step.
The measurement update's estimate enters the OCP one step later, through the next prediction
(the estimate follows a steady push on a time scale of a minute: ``docs/nmpc.md``).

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

from model.numeric import NumericFunction

from . import multiple_shooting as ms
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
    time_s: float = 0.0


class RealTimePhases:
    """The preparation phase of :class:`ocp.nmpc.NMPC` (see the module docstring) and the calls
    of its solver Functions. Reads the controller's ``config``, ``ocp``, ``observer``,
    ``eta_ref``, ``_warm``, ``_age`` and ``_numeric``."""

    _prepared: Prepared | None = None

    def _token(self) -> tuple:
        return (self._age, id(self._warm.w))

    def _phase_function(self, name: str) -> NumericFunction:
        """The generated phase Function ``name`` if given, else the in-memory one."""
        fn = self._numeric.get(name)
        if fn is None:
            fn = NumericFunction(self.ocp.rti_split_functions()[name])
            self._numeric[name] = fn
        return fn

    def prepare(self) -> None:
        """Prepare the next step from what is known before its measurement (the module
        docstring). Cheap and harmless to call when there is nothing to prepare."""
        t0 = time.perf_counter()
        cfg, ocp, warm = self.config, self.ocp, self._warm
        d = self.observer.d if self.observer is not None else np.zeros(3)
        prep = Prepared(self._token(), warm.w, d)
        if cfg.mode == "rti" and not warm.empty:
            age = self._age + cfg.shift
            prep.w0 = ocp.shift_primal(warm.w, None, age)
            prep.lam_x, prep.lam_g = ocp.shift_dual(warm.lam_x, warm.lam_g, age)
            if np.all(np.isfinite(prep.w0)):
                try:
                    prep.qp, prep.J_target = self._phase_function("rti_prepare")(
                        self.eta_ref, d, prep.w0, prep.lam_g, ocp.pose_weights)
                except RuntimeError:        # the feedback then runs the unsplit step
                    prep.qp = prep.J_target = None
        prep.time_s = time.perf_counter() - t0
        self._prepared = prep

    def _take_prepared(self) -> Prepared:
        """The valid preparation of this step (made now if there is none), consumed."""
        prep = self._prepared
        if prep is None or prep.token != self._token() or prep.solution is not self._warm.w:
            self.prepare()
            prep = self._prepared
        self._prepared = None
        return prep

    def _feedback_qp(self, x0, prep: Prepared) -> dict:
        """The feedback Function on the prepared QP: the OCP Function's outputs by name
        (raises ``RuntimeError`` when its QP fails)."""
        ocp = self.ocp
        res = self._phase_function("rti_feedback")(
            x0, self.eta_ref, prep.d_hat, ocp.pose_weights, prep.J_target, prep.qp, prep.w0,
            prep.lam_x, prep.lam_g)
        out = ms.outputs_dict(res, FUNCTION_OUTPUTS)
        out["stats"] = None
        return out

    def _call_feedback(self, x0, prep: Prepared) -> dict:
        """:meth:`_feedback_qp` as :meth:`_call`'s output dict (a failure as its error)."""
        try:
            return self._feedback_qp(x0, prep)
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
