"""The benchmark OCP (:mod:`bench_ocp`) solved by acados, as a server over pipes.

Runs in its own virtual environment (acados' wheel vendors casadi 3.6.7, which cannot read
Functions serialised by the project's casadi; :mod:`peers.client` creates that environment and
starts this module). The problem is built here, in that environment, from the project's own
code: :class:`bench_ocp.BenchOCP` on :class:`model.Platform` gives the RK4 step ``F`` (the
acados model's discrete dynamics), the stage and terminal costs ``L``, ``LN`` (every term a
square of a linear function: acados' linear least squares with ``W`` their constant Hessian,
checked equal to ``L`` at start-up), the command bounds and the linear angle-rate constraint
(its ``C``, ``D`` the Jacobians of the project's path Function). The client compares these with
its own on random points (``check`` request).

Solvers: ``rti`` — SQP-RTI, partial condensing HPIPM (``BALANCE``, classical Riccati
``qp_solver_ric_alg=0``, ``NO_REGULARIZE``: with the exact, indefinite Hessian acados' other
settings fail or are slower), exact Hessian or Gauss-Newton (``--hessian``); ``sqp`` — the same
with full SQP iterations to ``1e-10`` (exact Hessian), the converged reference of the
equivalence check; ``cold`` — SQP with merit backtracking and ``MIRROR`` regularisation to
``1e-6``, the first (cold) step and the fallback of an RTI step that fails or violates the
constraints by more than 1e-2 (the project's fatrop plays these parts).

Protocol: one JSON object per line on stdin, one answer per line on stdout (the compiler's and
acados' printout go to stderr). Requests: ``{"op": "check", "z": [...], "v": [...]}``,
``{"op": "reset"}``, ``{"op": "step", "x": [...]}`` (one closed-loop step from the SI state),
``{"op": "converge", "x": [...]}`` (the SQP from the RTI's present iterate), ``{"op": "quit"}``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import bench_ocp as bo  # noqa: E402

from model import NU, NX, Platform  # noqa: E402

RTI_TOL = 1e-2          # as the project's RTI: above this violation a step falls back
TIMERS = ("time_tot", "time_lin", "time_qp", "time_reg", "time_sim", "time_qp_solver_call")


def _hessian(fn: ca.Function, args) -> np.ndarray:
    y = ca.vertcat(*args)
    expr = fn(*args)
    return np.array(ca.evalf(ca.hessian(expr, y)[0]))


class AcadosBench:
    """The benchmark OCP in acados (module docstring).

    Parameters
    ----------
    hessian : str
        ``"exact"`` or ``"gauss-newton"`` (the cost's Hessian alone).
    build_dir : pathlib.Path
        Where acados generates and compiles its code (one directory per content hash).
    perturb : tuple of (int, float) or None
        Multiply the stage weight ``W[i, i]`` by a factor (to show the equivalence check fails).
    """

    def __init__(self, hessian: str, build_dir: Path, perturb=None, N: int = bo.N_DEFAULT,
                 rti_options: dict | None = None):
        if hessian not in ("exact", "gauss-newton"):
            raise ValueError(f"hessian={hessian!r} is not known; exact or gauss-newton")
        self.hessian, self.N = hessian, N
        self.rti_options = dict(rti_options or {})
        self.bench = bo.BenchOCP(Platform(), N)
        z, v = ca.SX.sym("z", NX), ca.SX.sym("v", NU)
        self.W = _hessian(self.bench.L, [z, v])
        self.W_e = _hessian(self.bench.LN, [z])
        self._check_least_squares()
        if perturb is not None:
            i, factor = perturb
            self.W[int(i), int(i)] *= float(factor)
        b = self.bench
        lbw, ubw = b.lbw[b.command_index(0)], b.ubw[b.command_index(0)]
        self.idxbu = np.flatnonzero(np.isfinite(lbw) | np.isfinite(ubw))
        self.lbu, self.ubu = lbw[self.idxbu], ubw[self.idxbu]
        path = b.stage_functions.path
        p = ca.SX.sym("p", 0)
        self.C = np.array(ca.evalf(ca.jacobian(path(z, v, p), z)))
        self.D = np.array(ca.evalf(ca.jacobian(path(z, v, p), v)))
        self.lg, self.ug = b.lbg[NX:NX + 3], b.ubg[NX:NX + 3]
        self.z_dyn, self.v_dyn = z, v
        self.rti = self._solver("rti", build_dir, perturb)
        self.sqp = self._solver("sqp", build_dir, perturb)
        self.cold = self._solver("cold", build_dir, perturb)
        self.have_warm = False

    def _check_least_squares(self) -> None:
        rng = np.random.default_rng(0)
        for _ in range(20):
            y = rng.normal(size=NX + NU)
            ls = 0.5 * y @ self.W @ y
            ref = float(self.bench.L(y[:NX], y[NX:]))
            if abs(ls - ref) > 1e-9 * max(1.0, abs(ref)):
                raise ValueError(f"the stage cost is not 0.5 y'Wy: {ls} against {ref}")

    def _solver(self, kind: str, build_dir: Path, perturb):
        from acados.acados_template import AcadosModel, AcadosOcp, AcadosOcpSolver
        gn = self.hessian == "gauss-newton" and kind == "rti"
        name = f"bench_{kind}_{'gn' if gn else 'exact'}"
        model = AcadosModel()
        model.name, model.x, model.u = name, self.z_dyn, self.v_dyn
        model.disc_dyn_expr = self.bench.F(self.z_dyn, self.v_dyn)
        ocp = AcadosOcp()
        ocp.model = model
        ocp.dims.N = self.N
        ny = NX + NU
        ocp.cost.cost_type = ocp.cost.cost_type_e = "LINEAR_LS"
        ocp.cost.Vx = np.vstack([np.eye(NX), np.zeros((NU, NX))])
        ocp.cost.Vu = np.vstack([np.zeros((NX, NU)), np.eye(NU)])
        ocp.cost.W, ocp.cost.yref = self.W, np.zeros(ny)
        ocp.cost.Vx_e, ocp.cost.W_e, ocp.cost.yref_e = np.eye(NX), self.W_e, np.zeros(NX)
        c = ocp.constraints
        c.x0 = bo.start_state(self.bench.platform) / bo.X_SCALE
        c.idxbu, c.lbu, c.ubu = self.idxbu, self.lbu, self.ubu
        c.C, c.D, c.lg, c.ug = self.C, self.D, self.lg, self.ug
        o = ocp.solver_options
        o.tf = self.N * bo.H
        o.integrator_type = "DISCRETE"
        o.qp_solver = "PARTIAL_CONDENSING_HPIPM"
        o.hpipm_mode = "BALANCE"
        o.qp_solver_ric_alg = 0
        o.regularize_method = "NO_REGULARIZE"
        o.hessian_approx = "GAUSS_NEWTON" if gn else "EXACT"
        o.nlp_solver_type = "SQP_RTI" if kind == "rti" else "SQP"
        o.print_level = 0
        if kind == "rti":               # other settings, to compare them (--set)
            for k, val in self.rti_options.items():
                setattr(o, k, val)
        if kind == "sqp":
            o.nlp_solver_max_iter = 100
            o.tol = 1e-10
            o.qp_tol = 1e-12
        if kind == "cold":            # the first step and the fallback: globalised, convexified
            o.globalization = "MERIT_BACKTRACKING"
            o.regularize_method = "MIRROR"
            o.nlp_solver_max_iter = 300
            o.tol = 1e-6
        key = hashlib.sha256(json.dumps([
            name, self.bench.F.serialize(), self.W.tolist(), self.W_e.tolist(),
            self.lbu.tolist(), self.ubu.tolist(), self.lg.tolist(), self.ug.tolist(),
            repr(perturb), sorted(self.rti_options.items()) if kind == "rti" else [],
            Path(__file__).read_text()]).encode()).hexdigest()[:16]
        d = build_dir / f"{name}_{key}"
        ocp.code_export_directory = str(d / "c_generated_code")
        json_file = str(d / f"{name}.json")
        done = d / "built"
        d.mkdir(parents=True, exist_ok=True)
        cwd = os.getcwd()
        os.chdir(d)                    # acados compiles relative to the working directory
        try:
            fresh = not done.exists()
            s = AcadosOcpSolver(ocp, json_file=json_file, build=fresh, generate=fresh,
                                verbose=False)
        finally:
            os.chdir(cwd)
        done.touch()
        return s

    # --- closed loop -------------------------------------------------------------------------
    def _set_x0(self, s, z0) -> None:
        s.set(0, "lbx", z0)
        s.set(0, "ubx", z0)

    def _initial_guess(self, s, z0) -> None:
        u0 = np.r_[z0[6:9], z0[9:12]]         # jets at their thrust [kN] and angle
        for k in range(self.N + 1):
            s.set(k, "x", z0)
            if k < self.N:
                s.set(k, "u", u0)
                s.set(k, "pi", np.zeros(NX))

    def _shift(self, s) -> None:
        """The shifted previous solution, primal and dynamics multipliers (as the project's
        warm start); the bound and path multipliers of stages 1..N-2 move one stage too."""
        N = self.N
        X = [s.get(k, "x") for k in range(N + 1)]
        U = [s.get(k, "u") for k in range(N)]
        P = [s.get(k, "pi") for k in range(N)]
        L = [s.get(k, "lam") for k in range(1, N)]
        for k in range(N):
            s.set(k, "x", X[k + 1])
            s.set(k, "u", U[min(k + 1, N - 1)])
            s.set(k, "pi", P[min(k + 1, N - 1)])
        s.set(N, "x", np.asarray(self.bench.F(X[N], U[N - 1])).reshape(-1))
        for k in range(1, N - 1):
            s.set(k, "lam", L[k])

    def _iterate(self, s) -> dict:
        return {f: [s.get(k, f) for k in range(self.N + (f == "x"))]
                for f in ("x", "u", "pi")} | {"lam": [s.get(k, "lam") for k in range(self.N + 1)]}

    def _load(self, s, it) -> None:
        for f, vals in it.items():
            for k, val in enumerate(vals):
                s.set(k, f, val)

    def _violation(self, s, x) -> float:
        w = self.bench.pack([s.get(k, "x") for k in range(self.N + 1)],
                            [s.get(k, "u") for k in range(self.N)], scaled=True)
        return self.bench.violation(w, x)

    def step(self, x) -> dict:
        """One closed-loop step from the SI state ``x``: data in, RTI solve, data out."""
        x = np.asarray(x, float)
        s = self.rti
        t0 = time.perf_counter()
        z0 = x / bo.X_SCALE
        self._set_x0(s, z0)
        first = not self.have_warm
        if first:
            self._initial_guess(s, z0)
        else:
            self._shift(s)
        t1, c1 = time.perf_counter(), time.process_time()
        status = s.solve() if not first else 1      # the cold first step goes to the SQP
        t2, c2 = time.perf_counter(), time.process_time()
        stats = {k: float(np.ravel(s.get_stats(k))[0]) for k in TIMERS}
        viol = self._violation(s, x) if not first else np.inf
        attempts, solve_s, solve_cpu_s = 1, t2 - t1, c2 - c1
        if status != 0 or viol > RTI_TOL:      # the fallback: the globalised SQP, same start
            it = self._iterate(s) if not first else None
            c = self.cold
            self._set_x0(c, z0)
            if first:
                self._initial_guess(c, z0)
            else:
                self._load(c, it)
            t3, c3 = time.perf_counter(), time.process_time()
            status = c.solve()
            solve_s = time.perf_counter() - t3 + (solve_s if not first else 0.0)
            solve_cpu_s = time.process_time() - c3 + (solve_cpu_s if not first else 0.0)
            self._load(s, self._iterate(c))
            viol = self._violation(s, x)
            attempts = 2
        u = s.get(0, "u") * bo.U_SCALE
        step_s = time.perf_counter() - t0
        self.have_warm = True
        return {"u": u.tolist(), "solve_s": solve_s, "solve_cpu_s": solve_cpu_s, "step_s": step_s,
                "status": int(status), "attempts": attempts, "first": first, "max_violation": float(viol),
                "acados": stats}

    def converge(self, x) -> dict:
        """The SQP to convergence at ``x``, warm-started from the RTI's present iterate."""
        z0 = np.asarray(x, float) / bo.X_SCALE
        it = self._iterate(self.rti)
        self._load(self.sqp, it)
        self._set_x0(self.sqp, z0)
        status = self.sqp.solve()
        w = self.bench.pack([self.sqp.get(k, "x") for k in range(self.N + 1)],
                            [self.sqp.get(k, "u") for k in range(self.N)], scaled=True)
        pi = np.concatenate([self.sqp.get(k, "pi") for k in range(self.N)])
        return {"u": (self.sqp.get(0, "u") * bo.U_SCALE).tolist(), "status": int(status),
                "w": w.tolist(), "pi": pi.tolist(),
                "iterations": int(np.ravel(self.sqp.get_stats("sqp_iter"))[0]),
                "residuals": np.ravel(self.sqp.get_stats("residuals")).tolist()}

    def check(self, z, v) -> dict:
        """The dynamics and costs this process uses, at the client's points."""
        F = [np.asarray(self.bench.F(zi, vi)).reshape(-1).tolist() for zi, vi in zip(z, v, strict=True)]
        L = [0.5 * float(np.r_[zi, vi] @ self.W @ np.r_[zi, vi]) for zi, vi in zip(z, v, strict=True)]
        LN = [0.5 * float(np.asarray(zi) @ self.W_e @ np.asarray(zi)) for zi in z]
        return {"F": F, "L": L, "LN": LN, "lbu": self.lbu.tolist(), "ubu": self.ubu.tolist(),
                "idxbu": self.idxbu.tolist(), "lg": self.lg.tolist(), "ug": self.ug.tolist(),
                "casadi": ca.__version__}


def serve(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hessian", default="exact")
    ap.add_argument("--build-dir", required=True)
    ap.add_argument("--perturb", default=None, help="i,factor: scale the stage weight W[i, i]")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="an acados solver option of the RTI solver (an int or a string)")
    args = ap.parse_args(argv)
    out = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)                      # acados' and the compiler's printout: stderr
    sys.stdout = sys.stderr
    perturb = tuple(float(s) for s in args.perturb.split(",")) if args.perturb else None
    try:
        opts = {k: int(v) if v.lstrip("-").isdigit() else v
                for k, v in (a.split("=", 1) for a in args.set)}
        peer = AcadosBench(args.hessian, Path(args.build_dir), perturb, rti_options=opts)
        answer = {"ready": True}
    except Exception as exc:          # the client prints it and skips the peer
        peer, answer = None, {"ready": False, "error": f"{type(exc).__name__}: {exc}"}
    out.write(json.dumps(answer) + "\n")
    out.flush()
    if peer is None:
        return 1
    for line in sys.stdin:
        req = json.loads(line)
        op = req["op"]
        if op == "quit":
            break
        if op == "reset":
            peer.have_warm, res = False, {}
        elif op == "step":
            res = peer.step(req["x"])
        elif op == "converge":
            res = peer.converge(req["x"])
        elif op == "check":
            res = peer.check(req["z"], req["v"])
        else:
            res = {"error": f"op={op!r} is not known"}
        out.write(json.dumps(res) + "\n")
        out.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(serve())
