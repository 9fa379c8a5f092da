"""The multiple-shooting machinery shared by the NMPC's OCP and the benchmark OCP.

Both problems (:class:`ocp.nmpc.problem.NMPCProblem` and ``benchmarks/bench_ocp.py``) are multiple
shooting over ``N`` intervals with the variables stage by stage, in scaled units
``z = x / x_scale``, ``v = u / u_scale`` (fatrop's structure detection needs this order)::

    w = [z_0, v_0, z_1, v_1, ..., z_{N-1}, v_{N-1}, z_N]

and per interval a shooting gap (``nx`` equalities) followed by ``n_path`` path constraints.
``z_0`` is fixed to the measured state through equal bounds. What differs between the two is
only the dynamics and the cost; this module holds the rest, written once:

* :class:`StageLayout`: the layout (index, pack/unpack), the variable bounds with ``z_0``
  fixed (NumPy and MX), the ``equality`` flags of fatrop and the warm-start shift of a solution
  and of its multipliers;
* :func:`max_violation_mx` and :func:`lagrangian_gradient`: the two status indicators a
  generated solver without ``stats()`` is judged by (largest bound/constraint violation,
  stationarity of the Lagrangian);
* :func:`sqpmethod_options`, :func:`fatrop_options`, :func:`ipopt_options`: the nlpsol
  options of the three plugins (the shared qrqp settings :data:`QRQP_OPTIONS`);
* :class:`WarmStart` and :func:`solve_in_order`: the warm start kept between control steps and
  the try-solvers-in-order sequence (first acceptable result wins) of a controller step.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import casadi as ca
import numpy as np

__all__ = ["HPIPM_INF", "HPIPM_MODES", "QRQP_OPTIONS", "StageLayout", "WarmStart",
           "fatrop_options", "ipopt_options",
           "lagrangian_gradient", "max_violation_mx", "outputs_dict", "rti_conic",
           "rti_qp_data", "rti_step", "shift_stages", "solve_in_order", "sqpmethod_options"]

#: qrqp settings of every sqpmethod here. ``min_lam`` avoids a very long first QP after an
#: interior-point warm start.
QRQP_OPTIONS = {"print_iter": False, "print_header": False, "print_info": False,
                "error_on_fail": False, "min_lam": 1e-6}

#: hpipm's bound for "no bound": its default (1e8) boxes every free variable at +-1e8, and about
#: 25 % of the recorded benchmark QPs then hit the iteration limit; with 1e4 none of 30 did.
HPIPM_INF = 1e4
#: hpipm's exit tolerance on the complementarity (``res_m_max``; its default 1e-8, the only
#: exit test of ``speed_abs``). A real-time step's QP need not be solved to 1e-8: on the
#: benchmark OCP's 150-step closed loop 1e-6 cut the generated RTI's CPU per step from 2.07 to
#: 1.91 ms at the median and from 2.72 to 1.99 ms on average (the tight tolerance's long
#: tail), with the same final error (0.5475 m).
HPIPM_MU_TOL = 1e-6
#: hpipm modes (its ``mode`` option): ``speed_abs`` is the fastest, ``robust`` the safest.
HPIPM_MODES = ("speed_abs", "speed", "balance", "robust")


def shift_stages(X: np.ndarray, U: np.ndarray, m: int, step: Callable) -> tuple[np.ndarray,
                                                                             np.ndarray]:
    """Shift a trajectory ``X`` (N+1, nx), ``U`` (N, nu) by ``m`` intervals.

    The tail repeats the last command and propagates ``step(x, u) -> x_next`` (in the units of
    ``X`` and ``U``). ``m <= 0`` returns the arrays unchanged; ``m`` is capped at N.
    """
    N = U.shape[0]
    if m <= 0:
        return X, U
    m = min(m, N)
    U = np.vstack([U[m:], np.repeat(U[-1:], m, axis=0)])
    X = np.vstack([X[m:], np.zeros((m, X.shape[1]))])
    for k in range(N + 1 - m, N + 1):
        X[k] = np.asarray(step(X[k - 1], U[k - 1])).reshape(X.shape[1])
    return X, U


class StageLayout:
    """The stage-wise variable layout of a multiple-shooting OCP (the base of both OCPs).

    Parameters
    ----------
    N : int
        Number of intervals.
    x_scale, u_scale : array_like
        Scale of each state and command entry (``z = x / x_scale``, ``v = u / u_scale``).
    n_path : int
        Path constraints per interval after its ``nx`` gap constraints.

    Attributes
    ----------
    nx, nu, nw, ng : int
        State, command, variable and constraint counts.
    equality : list of bool
        fatrop's ``equality`` option: the gaps are equalities, the path constraints are not.
    """

    def __init__(self, N: int, x_scale, u_scale, n_path: int):
        self.N = int(N)
        self.x_scale = np.asarray(x_scale, float)
        self.u_scale = np.asarray(u_scale, float)
        self.nx, self.nu = self.x_scale.size, self.u_scale.size
        self.n_path = int(n_path)
        self.nw = self.N * (self.nx + self.nu) + self.nx
        self.ng = self.N * (self.nx + self.n_path)
        self.equality = ([True] * self.nx + [False] * self.n_path) * self.N

    def hpipm_options(self, mode: str = "speed_abs", max_iter: int | None = None,
                      error_on_fail: bool = False) -> dict:
        """Options of CasADi's ``hpipm`` conic for this layout's QP (its OCP structure).

        ``N``, ``nx``, ``nu`` and ``ng`` per stage (``nu`` and ``ng`` need N+1 entries, the
        last 0, not N as CasADi's documentation says: it asserts ``nu.size()==N_+1``); the gaps
        are detected as the dynamics, the ``n_path`` constraints are the stage's general ones.
        ``inf`` :data:`HPIPM_INF`; ``res_m_max`` :data:`HPIPM_MU_TOL`; ``comp_dual_sol_eq=1``:
        the multipliers of the dynamics, which the next warm start and the Hessian use.
        ``error_on_fail``: a QP that hpipm does not solve raises, in memory as in generated C
        (which raises whatever this option).
        """
        if mode not in HPIPM_MODES:
            raise ValueError(f"mode={mode!r} is not known; choose one of {HPIPM_MODES}")
        hp = {"mode": mode, "comp_dual_sol_eq": 1, "res_m_max": HPIPM_MU_TOL}
        if max_iter is not None:
            hp["iter_max"] = int(max_iter)
        return {"N": self.N, "nx": [self.nx] * (self.N + 1), "nu": [self.nu] * self.N + [0],
                "ng": [self.n_path] * self.N + [0], "inf": HPIPM_INF, "hpipm": hp,
                "error_on_fail": bool(error_on_fail), "print_problem": False}

    # --- index, pack, unpack ------------------------------------------------------------------
    def state_index(self, k: int) -> slice:
        """Slice of ``z_k`` in ``w``."""
        o = k * (self.nx + self.nu)
        return slice(o, o + self.nx)

    def command_index(self, k: int) -> slice:
        """Slice of ``v_k`` in ``w``."""
        o = k * (self.nx + self.nu) + self.nx
        return slice(o, o + self.nu)

    def split(self, w) -> tuple[list, list]:
        """``w`` (NumPy or MX) -> the lists ``[z_0..z_N]``, ``[v_0..v_{N-1}]`` (scaled)."""
        return ([w[self.state_index(k)] for k in range(self.N + 1)],
                [w[self.command_index(k)] for k in range(self.N)])

    def stages(self, w) -> tuple[np.ndarray, np.ndarray]:
        """``w`` (NumPy) -> (``z`` (N+1, nx), ``v`` (N, nu)), scaled: copies, by reshaping."""
        w = np.asarray(w, float).reshape(-1)
        body = w[:self.N * (self.nx + self.nu)].reshape(self.N, self.nx + self.nu)
        Z = np.vstack([body[:, :self.nx], w[None, self.N * (self.nx + self.nu):]])
        return Z, body[:, self.nx:].copy()

    def unpack(self, w) -> tuple[np.ndarray, np.ndarray]:
        """``w`` -> (states (N+1, nx), commands (N, nu)) in physical units."""
        Z, V = self.stages(w)
        return Z * self.x_scale, V * self.u_scale

    def pack(self, X, U, scaled: bool = False) -> np.ndarray:
        """Inverse of :meth:`unpack` (``scaled=True``: ``X``, ``U`` are already ``z``, ``v``)."""
        X = np.asarray(X, float).reshape(self.N + 1, self.nx)
        U = np.asarray(U, float).reshape(self.N, self.nu)
        if not scaled:
            X, U = X / self.x_scale, U / self.u_scale
        w = np.empty(self.nw)
        w[:self.N * (self.nx + self.nu)].reshape(self.N, self.nx + self.nu)[...] = \
            np.hstack([X[:self.N], U])
        w[self.N * (self.nx + self.nu):] = X[self.N]
        return w

    # --- bounds -------------------------------------------------------------------------------
    def command_bounds(self, u_lower, u_upper) -> tuple[np.ndarray, np.ndarray]:
        """Scaled variable bounds: ``u_lower <= u_k <= u_upper``, states free."""
        lbw = np.full(self.nw, -np.inf)
        ubw = np.full(self.nw, np.inf)
        for k in range(self.N):
            lbw[self.command_index(k)] = np.asarray(u_lower, float) / self.u_scale
            ubw[self.command_index(k)] = np.asarray(u_upper, float) / self.u_scale
        return lbw, ubw

    def fix_initial(self, lbw, ubw, x0) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the bounds with ``z_0`` fixed to the state ``x0`` (physical units)."""
        lbw, ubw = lbw.copy(), ubw.copy()
        lbw[:self.nx] = ubw[:self.nx] = np.asarray(x0, float).reshape(self.nx) / self.x_scale
        return lbw, ubw

    def fix_initial_mx(self, lbw, ubw, x0) -> tuple:
        """The same inside a Function: ``x0`` symbolic (MX)."""
        z0 = x0 / ca.DM(self.x_scale)
        return (ca.vertcat(z0, ca.DM(lbw[self.nx:])), ca.vertcat(z0, ca.DM(ubw[self.nx:])))

    # --- warm start ---------------------------------------------------------------------------
    def shift_solution(self, w, x0, m: int, step: Callable, scaled: bool = False
                       ) -> np.ndarray:
        """A solution ``w`` shifted by ``m`` intervals, ``z_0`` set to the new state ``x0``
        (``None``: kept, the solution's own prediction of it).

        The tail repeats the last command through ``step(x, u) -> x_next``: in physical units,
        or (``scaled=True``) in scaled units on ``z``, ``v`` directly.
        """
        if scaled:
            X, U = self.stages(w)
        else:
            X, U = self.unpack(w)
        X, U = shift_stages(X, U, m, step)
        if x0 is not None:
            X = X.copy()
            x0 = np.asarray(x0, float).reshape(self.nx)
            X[0] = x0 / self.x_scale if scaled else x0
        return self.pack(X, U, scaled=scaled)

    def shift_dual(self, lam_x, lam_g, m: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Multipliers shifted by ``m`` stages (the tail repeats the last stage's); those of the
        fixed ``z_0`` are zeroed."""
        lam_x = np.asarray(lam_x, float).reshape(-1)
        lam_g = np.asarray(lam_g, float).reshape(-1)
        if m <= 0:
            return lam_x.copy(), lam_g.copy()
        m = min(m, self.N)
        s = self.nx + self.nu
        body = lam_x[: self.N * s].reshape(self.N, s)
        body = np.vstack([body[m:], np.repeat(body[-1:], m, axis=0)])
        lx = np.concatenate([body.reshape(-1), lam_x[self.N * s:]])
        lx[:self.nx] = 0.0
        gb = lam_g.reshape(self.N, self.nx + self.n_path)
        lg = np.vstack([gb[m:], np.repeat(gb[-1:], m, axis=0)]).reshape(-1)
        return lx, lg


# --- status indicators ------------------------------------------------------------------------
def max_violation_mx(w, lbw, ubw, g, lbg, ubg):
    """Largest violation of any bound or constraint (0 when feasible), symbolic."""
    return ca.mmax(ca.vertcat(ca.DM.zeros(1, 1), lbw - w, w - ubw, ca.DM(lbg) - g,
                              g - ca.DM(ubg)))


def lagrangian_gradient(name: str, w, p, f, g, names: bool = True) -> ca.Function:
    """``(w[, p], lam_g) -> grad_w f + (dg/dw)^T lam_g`` of an NLP (``p=None``: no parameters).

    With ``names`` the inputs are called ``w``, ``p``, ``lam_g`` and the output ``grad_lag``.
    """
    lg = ca.MX.sym("lam_g" if names else "lam", g.size1())
    grad = ca.gradient(f, w) + ca.jtimes(g, w, lg, True)
    ins = [w, lg] if p is None else [w, p, lg]
    if not names:
        return ca.Function(name, ins, [grad])
    in_names = ["w", "lam_g"] if p is None else ["w", "p", "lam_g"]
    return ca.Function(name, ins, [grad], in_names, ["grad_lag"])


# --- one real-time iteration -----------------------------------------------------------------
def rti_qp_data(linearisation: ca.Function, w0, p, lam_g0) -> dict:
    """The QP of one SQP step at ``w0`` (symbolic) from the NLP's ``linearisation``
    (:func:`ocp.nmpc.stagewise.linearisation`: the values and sparsities of the sqpmethod's
    ``nlp_jac_fg`` and ``nlp_hess_l``, in one call).

    ``{"h", "g", "a", "g0"}``: the exact Lagrangian Hessian at the multipliers ``lam_g0``, the
    objective's gradient, the constraint Jacobian and the constraints at ``w0``; where
    sqpmethod with ``max_iter=1`` evaluates the Jacobian again at the new point to test
    convergence, this does not.
    """
    o = linearisation(x=w0, p=p, lam_f=1.0, lam_g=lam_g0)
    return {"h": o["hess_gamma_x_x"], "g": o["grad_f_x"], "a": o["jac_g_x"], "g0": o["g"]}


def rti_conic(name: str, qp: str, data: dict, options: dict) -> ca.Function:
    """The conic ``qp`` (``"qrqp"``, ``"hpipm"`` ...) for the sparsity of :func:`rti_qp_data`."""
    return ca.conic(name, qp, {"h": data["h"].sparsity(), "a": data["a"].sparsity()}, options)


def rti_step(conic: ca.Function, data: dict, w0, lbw, ubw, lbg, ubg, lam_x0, lam_g0) -> tuple:
    """One full SQP step: ``(w0 + dw, lam_x, lam_g)`` with the QP's multipliers (symbolic)."""
    q = conic(h=data["h"], g=data["g"], a=data["a"], lba=ca.DM(lbg) - data["g0"],
              uba=ca.DM(ubg) - data["g0"], lbx=lbw - w0, ubx=ubw - w0,
              x0=ca.DM.zeros(w0.size1()), lam_x0=lam_x0, lam_a0=lam_g0)
    return w0 + q["x"], q["lam_x"], q["lam_a"]


# --- solver options ---------------------------------------------------------------------------
def sqpmethod_options(max_iter: int, tol: float, *, rti: bool = False, verbose: bool = False,
                      qp_max_iter: int | None = None, min_step_size: float | None = None,
                      hpipm: dict | None = None) -> dict:
    """sqpmethod + qrqp (:data:`QRQP_OPTIONS`), or + hpipm with ``hpipm`` its options
    (:meth:`StageLayout.hpipm_options`); ``rti``: full steps, no line search."""
    if hpipm is not None:
        qpsol, qp = "hpipm", dict(hpipm)
    else:
        qpsol, qp = "qrqp", dict(QRQP_OPTIONS)
        if qp_max_iter is not None:
            qp["max_iter"] = int(qp_max_iter)
    opts = {"print_time": False, "error_on_fail": False, "qpsol": qpsol, "qpsol_options": qp,
            "print_header": verbose, "print_iteration": verbose, "print_status": verbose,
            "max_iter": int(max_iter), "tol_pr": tol, "tol_du": tol}
    if min_step_size is not None:
        opts["min_step_size"] = min_step_size
    if rti:
        opts["max_iter_ls"] = 0          # full steps: a real-time iteration
    return opts


def fatrop_options(equality, max_iter: int, tol: float, mu_init: float, *,
                   verbose: bool = False, debug: bool | None = None) -> dict:
    """fatrop with its structure detected from the stage-wise layout (``equality``)."""
    opts = {"print_time": False, "error_on_fail": False, "structure_detection": "auto",
            "equality": equality,
            "fatrop": {"print_level": 5 if verbose else 0, "max_iter": int(max_iter),
                       "tol": tol, "mu_init": mu_init}}
    if debug is not None:
        opts["debug"] = debug
    return opts


def ipopt_options(error_on_fail: bool | None = False, verbose: bool = False, **ipopt) -> dict:
    """IPOPT, quiet (``sb``); ``ipopt`` are its own options (``max_iter``, ``tol`` ...)."""
    opts = {"print_time": False,
            "ipopt": {"print_level": 5 if verbose else 0, "sb": "yes", **ipopt}}
    if error_on_fail is not None:
        opts["error_on_fail"] = error_on_fail
    return opts


# --- warm start and the step's solve sequence -------------------------------------------------
def outputs_dict(res, names, scalars=("cost", "max_violation", "kkt_inf"),
                 flatten: bool = False) -> dict:
    """A Function's outputs ``res`` as NumPy arrays by name, the ``scalars`` as floats."""
    out = {k: np.asarray(v, float) for k, v in zip(names, res, strict=True)}
    if flatten:
        out = {k: v.reshape(-1) for k, v in out.items()}
    for k in scalars:
        if k in out:
            out[k] = float(out[k].reshape(-1)[0])
    return out


class WarmStart:
    """The last accepted solution and its multipliers, for the next step's initial guess."""

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        """Forget the solution (the next step cold-starts)."""
        self.w = self.lam_x = self.lam_g = None

    @property
    def empty(self) -> bool:
        """``True`` before the first stored solution."""
        return self.w is None

    def store(self, w, lam_x, lam_g) -> None:
        """Keep a solution (flattened copies of the arrays' views)."""
        self.w = np.asarray(w, float).reshape(-1)
        self.lam_x = np.asarray(lam_x, float).reshape(-1)
        self.lam_g = np.asarray(lam_g, float).reshape(-1)


def solve_in_order(candidates: Iterable, attempt: Callable) -> list:
    """Try ``candidates`` in order until one is accepted.

    ``attempt(candidate) -> (out, ok, why)``. Returns the list of ``(candidate, out, ok, why)``
    of the attempts made; the last one is the accepted result when its ``ok`` is true.
    """
    tried = []
    for c in candidates:
        out, ok, why = attempt(c)
        tried.append((c, out, ok, why))
        if ok:
            break
    return tried
