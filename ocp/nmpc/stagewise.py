"""The derivatives of a multiple-shooting OCP, stage by stage.

The NLPs of :mod:`ocp.nmpc.multiple_shooting` (the NMPC's and the benchmark OCP's) are MX graphs
that call one SX stage Function per interval. CasADi differentiates such a graph as a whole: the
constraint Jacobian by seeding every column colour through all N calls, the Lagrangian Hessian by
forward-over-reverse sweeps, again through all N calls, although each call only ever sees its own
stage's 18 variables. Measured on the NMPC's OCP (N = 40, generated C at -O2, 300 recorded
real-time steps): sqpmethod's own ``nlp_hess_l`` 1.32 ms and ``nlp_jac_fg`` 0.42 ms per call,
i.e. two thirds of a real-time step. The same derivatives from one SX Function per stage (the
stage's Lagrangian differentiated twice in SX, where the expression graph of one interval is
small) take 0.26 ms for the Hessian: same sparsity, same values to rounding (1.4e-14 on entries
up to 1.6e4). fatrop, the NMPC's converged solver and real-time rescue, takes the same
derivatives (:func:`fatrop_functions`).

:class:`StageFunctions` describes the OCP once, interval by interval; :func:`nlp` builds the
NLP's ``f`` and ``g`` from it, :func:`derivatives` its ``nlp_jac_fg`` and ``nlp_hess_l`` in
sqpmethod's signatures (so that they can be its ``jac_fg`` and ``hess_lag`` options) and
:func:`linearisation` both at one point in one Function, which feeds the real-time step
(:func:`ocp.nmpc.multiple_shooting.rti_qp_data`). Derivatives still come from
CasADi's automatic differentiation; only the graph they are taken on is smaller. The tests check
them against CasADi's whole-graph derivatives and against finite differences.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

__all__ = ["StageFunctions", "derivatives", "fatrop_functions", "hess_lag_approximation",
           "linearisation", "nlp"]


@dataclass(frozen=True)
class StageFunctions:
    """A multiple-shooting OCP, one interval at a time (SX Functions of one stage's scaled
    variables ``z`` (``nx``), ``v`` (``nu``) and the NLP's whole parameter vector ``p``).

    Per interval ``k`` the constraints are the gap ``z_{k+1} - dynamics(z_k, v_k, p)`` followed
    by ``path(z_k, v_k, p)``; the objective is ``sum_k cost(z_k, v_k, p) + terminal(z_N, p)``.

    Attributes
    ----------
    dynamics : casadi.Function
        ``(z, v, p) -> z_next`` (scaled).
    path : casadi.Function
        ``(z, v, p) -> c`` (``n_path`` values).
    cost : casadi.Function
        ``(z, v, p) -> l`` (scalar).
    terminal : casadi.Function
        ``(z, p) -> l_N`` (scalar).
    """

    dynamics: ca.Function
    path: ca.Function
    cost: ca.Function
    terminal: ca.Function

    def __post_init__(self):
        for name, n_in in (("dynamics", 3), ("path", 3), ("cost", 3), ("terminal", 2)):
            fn = getattr(self, name)
            if not isinstance(fn, ca.Function) or fn.n_in() != n_in or fn.n_out() != 1:
                raise ValueError(f"{name}={fn!r} is not allowed; it must be a casadi.Function "
                                 f"with {n_in} inputs and one output")

    @property
    def nx(self) -> int:
        return self.dynamics.size1_in(0)

    @property
    def nu(self) -> int:
        return self.dynamics.size1_in(1)

    @property
    def n_path(self) -> int:
        return self.path.size1_out(0)

    @property
    def n_p(self) -> int:
        return self.dynamics.size1_in(2)


def _check(layout, stages: StageFunctions) -> None:
    if (stages.nx, stages.nu, stages.n_path) != (layout.nx, layout.nu, layout.n_path):
        raise ValueError(f"stages=(nx={stages.nx}, nu={stages.nu}, n_path={stages.n_path}) is "
                         f"not allowed; the layout has nx={layout.nx}, nu={layout.nu}, "
                         f"n_path={layout.n_path}")


def nlp(layout, stages: StageFunctions, w, p) -> tuple:
    """The NLP's objective and constraints ``(f, g)`` (MX) at the variables ``w`` and the
    parameters ``p`` of a :class:`ocp.nmpc.multiple_shooting.StageLayout`."""
    _check(layout, stages)
    Z, V = layout.split(w)
    g, f = [], 0
    for k in range(layout.N):
        g.append(Z[k + 1] - stages.dynamics(Z[k], V[k], p))
        g.append(stages.path(Z[k], V[k], p))
        f += stages.cost(Z[k], V[k], p)
    f += stages.terminal(Z[layout.N], p)
    return f, ca.vertcat(*g)


# an OCP takes both derivatives (sqpmethod) and the linearisation (the real-time step) of
# the same stages: their SX derivatives are built once (a few tens of ms at start-up)
@functools.lru_cache(maxsize=8)
def _stage_sx(stages: StageFunctions, name: str, curvature: tuple | None = None) -> dict:
    """One interval's first and second derivatives and the terminal's, in SX, as Functions:
    ``first``/``second`` (the first and second apart: an MX call's outputs all depend on all
    its inputs, so sqpmethod's Jacobian would otherwise pay for the Hessian), ``both`` (all of
    them from one shared forward sweep, for a step that needs both at one point) and the
    terminal's ``last``, ``last2`` and ``last_both``. ``curvature``: the indices of
    ``(z, v)`` in which the Hessian keeps the dynamics' curvature (:func:`linearisation`);
    ``None``: all."""
    nx, nu, npath = stages.nx, stages.nu, stages.n_path
    z, v = ca.SX.sym("z", nx), ca.SX.sym("v", nu)
    p = ca.SX.sym("p", stages.n_p)
    zv = ca.vertcat(z, v)
    F, c, l = stages.dynamics(z, v, p), stages.path(z, v, p), stages.cost(z, v, p)
    jac = [l, ca.gradient(l, zv), F, ca.jacobian(F, zv), c, ca.jacobian(c, zv)]
    lam_f = ca.SX.sym("lam_f")
    lam = ca.SX.sym("lam", nx + npath)
    # the gap is z_{k+1} - F: linear in z_{k+1}, so the interval's curvature is in (z_k, v_k)
    if curvature is None:
        hess = ca.hessian(lam_f * l - ca.dot(lam[:nx], F) + ca.dot(lam[nx:], c), zv)[0]
    else:   # the cost's and the path's whole, the dynamics' in the variables `curvature`
        kept = ca.vertcat(*[zv[i] for i in curvature])
        select = ca.SX(ca.Sparsity.triplet(nx + nu, len(curvature), list(curvature),
                                           list(range(len(curvature)))), 1.0)
        hess = (ca.hessian(lam_f * l + ca.dot(lam[nx:], c), zv)[0]
                + ca.mtimes([select, ca.hessian(-ca.dot(lam[:nx], F), kept)[0], select.T]))
    lN = stages.terminal(z, p)
    jac_N, hess_N = [lN, ca.gradient(lN, z)], ca.hessian(lam_f * lN, z)[0]
    return {
        "first": ca.Function(f"{name}_stage_jac", [z, v, p], jac),
        "second": ca.Function(f"{name}_stage_hess", [z, v, p, lam_f, lam], [hess]),
        "both": ca.Function(f"{name}_stage_lin", [z, v, p, lam_f, lam], [*jac, hess]),
        "last": ca.Function(f"{name}_terminal_jac", [z, p], jac_N),
        "last2": ca.Function(f"{name}_terminal_hess", [z, p, lam_f], [hess_N]),
        "last_both": ca.Function(f"{name}_terminal_lin", [z, p, lam_f], [*jac_N, hess_N]),
    }


def _stage_terms(layout, stages: StageFunctions, name: str, combined: bool,
                 curvature: tuple | None = None) -> tuple:
    """The symbols ``(x, p, lam_f, lam_g)`` and the NLP's ``f``, gradient, ``g``, Jacobian
    and Lagrangian Hessian (MX) assembled from one stage call per interval: ``first`` and
    ``second`` apart, or ``both`` (``combined``); ``curvature`` as :func:`linearisation`'s."""
    _check(layout, stages)
    N, nx, nu, npath = layout.N, layout.nx, layout.nu, layout.n_path
    sx = _stage_sx(stages, name, curvature)
    x = ca.MX.sym("x", layout.nw)
    p = ca.MX.sym("p", stages.n_p)
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", layout.ng)
    Z, V = layout.split(x)
    nr, ns = nx + npath, nx + nu
    f, grad, g, rows, hess = 0, [], [], [], []
    gap_next = ca.vertcat(ca.MX.eye(nx), ca.MX(npath, nx))
    for k in range(N):
        lam_k = lam_g[k * nr:(k + 1) * nr]
        if combined:
            l, gl, F, JF, c, Jc, H = sx["both"](Z[k], V[k], p, lam_f, lam_k)
        else:
            l, gl, F, JF, c, Jc = sx["first"](Z[k], V[k], p)
            H = sx["second"](Z[k], V[k], p, lam_f, lam_k)
        f += l
        grad.append(gl)
        g += [Z[k + 1] - F, c]
        after = layout.nw - (k + 1) * ns - nx
        rows.append(ca.horzcat(ca.MX(nr, k * ns), ca.vertcat(-JF, Jc), gap_next,
                               ca.MX(nr, after)))
        hess.append(H)
    if combined:
        lN, glN, HN = sx["last_both"](Z[N], p, lam_f)
    else:
        (lN, glN), HN = sx["last"](Z[N], p), sx["last2"](Z[N], p, lam_f)
    f += lN
    grad.append(glN)
    hess.append(HN)
    return ((x, p, lam_f, lam_g),
            (f, ca.vertcat(*grad), ca.vertcat(*g), ca.vertcat(*rows), ca.diagcat(*hess)))


def derivatives(layout, stages: StageFunctions, name: str = "ocp") -> tuple[ca.Function,
                                                                            ca.Function]:
    """``(nlp_jac_fg, nlp_hess_l)`` of the NLP of :func:`nlp`, computed stage by stage.

    ``nlp_jac_fg: (x, p) -> (f, grad_f_x, g, jac_g_x)`` and ``nlp_hess_l: (x, p, lam_f,
    lam_g) -> hess_gamma_x_x`` (the whole symmetric matrix), sqpmethod's signatures: its
    ``jac_fg`` and ``hess_lag`` options. ``name`` prefixes the Functions' names.
    """
    (x, p, lam_f, lam_g), (f, grad, g, jac, hess) = _stage_terms(layout, stages, name, False)
    jac_fg = ca.Function(f"{name}_nlp_jac_fg", [x, p], [f, grad, g, jac],
                         ["x", "p"], ["f", "grad_f_x", "g", "jac_g_x"])
    hess_l = ca.Function(f"{name}_nlp_hess_l", [x, p, lam_f, lam_g], [hess],
                         ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    return jac_fg, hess_l


def _curvature(layout, curvature) -> tuple:
    """``curvature`` as a sorted tuple of distinct stage-variable indices, checked."""
    n = layout.nx + layout.nu
    try:
        idx = tuple(sorted({int(i) for i in curvature}))
    except (TypeError, ValueError):
        idx = None
    if not idx or idx[0] < 0 or idx[-1] >= n:
        raise ValueError(f"curvature={curvature!r} is not allowed; it must name stage variables "
                         f"by index, 0 to {n - 1} (z then v), or be None for all")
    return idx


def linearisation(layout, stages: StageFunctions, name: str = "ocp",
                  curvature=None) -> ca.Function:
    """The NLP's linearisation at one point, for a real-time step: ``(x, p, lam_f, lam_g) ->
    (f, grad_f_x, g, jac_g_x, hess_gamma_x_x)``, the outputs of :func:`derivatives`' two
    Functions (the same values, bit for bit, and sparsities), with one stage call per
    interval that shares the dynamics' forward sweep between the Jacobian and the Hessian.
    Measured (``python benchmarks/linearisation.py``: generated C at -O2, the two builds timed
    alternately): 4-5 % less time per call than the two Functions on the benchmark OCP, the
    same within 1 % on the project NMPC's.

    ``curvature`` (indices into one stage's ``(z, v)``, or ``None`` for all): a Hessian that
    keeps the dynamics' curvature in those variables only (the cost's and the path
    constraints' stay whole). Their block is the exact Hessian's to rounding; the dynamics'
    second derivatives in the other variables, and across, are dropped. On the benchmark
    OCP (``benchmarks/bench_ocp.py``) the jets' variables, thrusts and angles as states and
    commands, carry the curvature that its real-time step needs.
    """
    if curvature is not None:
        curvature = _curvature(layout, curvature)
    ins, outs = _stage_terms(layout, stages, name, True, curvature)
    return ca.Function(f"{name}_nlp_lin", list(ins), list(outs),
                       ["x", "p", "lam_f", "lam_g"],
                       ["f", "grad_f_x", "g", "jac_g_x", "hess_gamma_x_x"])


def fatrop_functions(jac_fg: ca.Function, lin: ca.Function) -> dict:
    """fatrop's constraint Jacobian and Lagrangian Hessian, stage by stage, for nlpsol's
    ``cache`` option: ``{"nlp_jac_g": (x, p) -> (g, jac_g_x), "nlp_hess_l": (x, p, lam_f,
    lam_g) -> (grad_gamma_x, hess_gamma_x_x)}``, the signatures fatrop's CasADi interface asks
    for. It has no option for its derivatives (sqpmethod's ``jac_fg``/``hess_lag``); it takes
    a Function of the name it would build from the cache instead, so these replace the
    whole-graph derivatives (the objective's gradient stays CasADi's own: one reverse sweep).
    The Hessian and the Lagrangian's gradient come from ``lin`` (:func:`linearisation`: one
    stage call per interval), the Jacobian from ``jac_fg`` (:func:`derivatives`' first), both
    of the same OCP, as its other solvers already have them.
    """
    x, p = ca.MX.sym("x", jac_fg.sparsity_in("x")), ca.MX.sym("p", jac_fg.sparsity_in("p"))
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", lin.sparsity_in("lam_g"))
    jo = jac_fg(x=x, p=p)
    lo = lin(x=x, p=p, lam_f=lam_f, lam_g=lam_g)
    grad_gamma = lam_f * lo["grad_f_x"] + ca.mtimes(lo["jac_g_x"].T, lam_g)
    return {
        "nlp_jac_g": ca.Function("nlp_jac_g", [x, p], [jo["g"], jo["jac_g_x"]],
                                 ["x", "p"], ["g", "jac_g_x"]),
        "nlp_hess_l": ca.Function("nlp_hess_l", [x, p, lam_f, lam_g],
                                  [grad_gamma, lo["hess_gamma_x_x"]],
                                  ["x", "p", "lam_f", "lam_g"],
                                  ["grad_gamma_x", "hess_gamma_x_x"]),
    }


def hess_lag_approximation(plugin: str, nlp: dict, H) -> ca.Function:
    """``nlp_hess_l`` of the Hessian approximation ``lam_f * H`` (no constraint curvature,
    e.g. Gauss-Newton; ``H`` an MX expression of the NLP's ``x`` and ``p``) in the signature
    the nlpsol ``plugin`` expects: its upper triangle for ``"ipopt"``, with the Lagrangian's
    gradient for ``"fatrop"``, the whole matrix otherwise (sqpmethod)."""
    w = nlp["x"]
    p = nlp.get("p", ca.MX.sym("p", 0))
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", nlp["g"].size1())
    ins, names = [w, p, lam_f, lam_g], ["x", "p", "lam_f", "lam_g"]
    Hl = lam_f * H
    if plugin == "ipopt":
        return ca.Function("nlp_hess_l", ins, [ca.triu(Hl)], names, ["triu_hess_gamma_x_x"])
    if plugin == "fatrop":
        grad = lam_f * ca.gradient(nlp["f"], w) + ca.jtimes(nlp["g"], w, lam_g, True)
        return ca.Function("nlp_hess_l", ins, [grad, Hl], names,
                           ["grad_gamma_x", "hess_gamma_x_x"])
    return ca.Function("nlp_hess_l", ins, [Hl], names, ["hess_gamma_x_x"])
