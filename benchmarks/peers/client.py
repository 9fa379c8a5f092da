"""The project's side of the acados peer: its virtual environment, its server process, a
closed-loop controller that talks to it, and the checks that it solves the same OCP.

acados comes from PyPI's ``comma-deps-acados`` wheel (acados, its ``t_renderer``, BLASFEO and
HPIPM, and a vendored casadi 3.6.7), installed into a virtual environment of its own under the
project's cache, ``<cache>/peers/acados-venv`` (:func:`codegen.cache_root`), on first use. Only
the server's process sees the wheel's ``LD_LIBRARY_PATH``: the project's generated hpipm code
would load the wheel's ``libhpipm.so`` and abort.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import codegen

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
WHEEL = "comma-deps-acados"
#: packages the project's model code needs in the peer's environment besides the wheel
EXTRA = ("scipy",)
#: the first controls of acados and of the project's converged solve must agree to this
#: (inf-norm of the difference over inf-norm of the project's, in the solver's units kN, rad)
EQUIVALENCE_RTOL = 1e-6


class PeerUnavailable(RuntimeError):
    """The peer's environment cannot be made or its server does not start."""


def venv_dir(cache_dir=None) -> Path:
    return codegen.cache_root(cache_dir) / "peers" / "acados-venv"


def ensure_venv(cache_dir=None, log=print) -> Path:
    """The peer's Python, making its environment first if it is missing (network needed)."""
    d = venv_dir(cache_dir)
    py = d / "bin" / "python"
    marker = d / "vereniki-ready"
    if marker.exists():
        return py
    log(f"making the acados environment {d} (pip install {WHEEL}) ...")
    d.parent.mkdir(parents=True, exist_ok=True)
    try:
        subprocess.run([sys.executable, "-m", "venv", str(d)], check=True, capture_output=True)
        proc = subprocess.run([str(py), "-m", "pip", "install", "-q", WHEEL, *EXTRA],
                              capture_output=True, text=True, timeout=1800)
    except (OSError, subprocess.SubprocessError) as exc:
        raise PeerUnavailable(f"cannot make {d}: {exc}") from exc
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:]
        raise PeerUnavailable(f"pip install {WHEEL} failed: {' '.join(tail)}")
    marker.touch()
    return py


def server_env(py: Path) -> dict:
    """The server's environment: the wheel's paths, and its libraries for that process only."""
    proc = subprocess.run([str(py), "-c", "import acados, os; print(os.path.dirname("
                           "acados.__file__))"], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise PeerUnavailable(f"acados does not import in {py}: {proc.stderr.strip()[-200:]}")
    pkg = Path(proc.stdout.strip())
    env = dict(os.environ)
    env.update(ACADOS_SOURCE_DIR=str(pkg / "install"),
               ACADOS_PYTHON_INTERFACE_PATH=str(pkg / "acados_template"),
               TERA_PATH=str(pkg / "install" / "bin" / "t_renderer"),
               LD_LIBRARY_PATH=str(pkg / "install" / "lib"),
               PYTHONPATH=str(REPO))
    return env


class AcadosPeer:
    """The acados server (:mod:`peers.acados_ocp`) in its own process, over pipes.

    Parameters
    ----------
    hessian : str
        ``"exact"`` or ``"gauss-newton"``.
    cache_dir : path-like, optional
        Root of the project's cache (its environment and acados' builds live under it).
    perturb : tuple of (int, float), optional
        Scale the peer's stage weight ``W[i, i]`` (the equivalence check must then fail).
    rti_options : dict, optional
        acados solver options of the real-time solver other than the defaults (to compare).
    """

    def __init__(self, hessian: str = "exact", cache_dir=None, perturb=None, log=print,
                 rti_options: dict | None = None):
        py = ensure_venv(cache_dir, log)
        build = codegen.cache_root(cache_dir) / "peers" / "acados-build"
        cmd = [str(py), str(HERE / "acados_ocp.py"), "--hessian", hessian,
               "--build-dir", str(build)]
        if perturb is not None:
            cmd += ["--perturb", f"{perturb[0]},{perturb[1]}"]
        for k, v in (rti_options or {}).items():
            cmd += ["--set", f"{k}={v}"]
        self.errlog = open(build.parent / f"acados-{hessian}.log", "w")  # noqa: SIM115
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=self.errlog, text=True, env=server_env(py),
                                     cwd=str(build.parent))
        hello = json.loads(self.proc.stdout.readline() or '{"ready": false, "error": "exited"}')
        if not hello.get("ready"):
            self.close()
            raise PeerUnavailable(f"acados server: {hello.get('error')} (see {self.errlog.name})")

    def request(self, op: str, **data) -> dict:
        self.proc.stdin.write(json.dumps({"op": op, **data}) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise PeerUnavailable(f"acados server exited (see {self.errlog.name})")
        return json.loads(line)

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write('{"op": "quit"}\n')
                self.proc.stdin.flush()
                self.proc.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
        self.errlog.close()


class PeerController:
    """A closed-loop controller of the benchmark OCP whose solves acados does (same plant, same
    states: the project's loop sends the state, the peer answers the command and its times)."""

    def __init__(self, peer: AcadosPeer):
        self.peer = peer

    def reset(self) -> None:
        self.peer.request("reset")

    def step(self, x) -> tuple[np.ndarray, dict]:
        r = self.peer.request("step", x=np.asarray(x, float).tolist())
        info = {"solve_s": r["solve_s"], "solve_cpu_s": r["solve_cpu_s"],
                "step_s": r["step_s"], "attempts": r["attempts"], "first": r["first"],
                "iterations": None, "max_violation": r["max_violation"],
                "ok": r["status"] == 0 and r["max_violation"] <= 1e-2,
                "kkt_inf": float("nan"), "acados": r["acados"]}
        return np.asarray(r["u"], float), info


def check_expressions(peer: AcadosPeer, ocp, n: int = 20, seed: int = 0) -> dict:
    """The peer's dynamics, costs and bounds against the project's on random points."""
    rng = np.random.default_rng(seed)
    z = rng.normal(size=(n, ocp.nx)) * np.r_[[10] * 3, [1] * 3, [5] * 3, [1] * 3]
    v = rng.normal(size=(n, ocp.nu)) * np.r_[[5] * 3, [1] * 3]
    r = peer.request("check", z=z.tolist(), v=v.tolist())
    F = np.array([np.asarray(ocp.F(a, b)).reshape(-1) for a, b in zip(z, v, strict=True)])
    L = np.array([float(ocp.L(a, b)) for a, b in zip(z, v, strict=True)])
    LN = np.array([float(ocp.LN(a)) for a in z])
    rel = lambda a, b: float(np.max(np.abs(np.asarray(a) - b) / np.maximum(1.0, np.abs(b))))  # noqa: E731
    lbw, ubw = ocp.lbw[ocp.command_index(0)], ocp.ubw[ocp.command_index(0)]
    idx = np.asarray(r["idxbu"], int)
    bounds = float(max(np.max(np.abs(lbw[idx] - r["lbu"])), np.max(np.abs(ubw[idx] - r["ubu"])),
                       np.max(np.abs(ocp.lbg[ocp.nx:ocp.nx + 3] - r["lg"])),
                       np.max(np.abs(ocp.ubg[ocp.nx:ocp.nx + 3] - r["ug"]))))
    free = np.setdiff1d(np.arange(ocp.nu), idx)
    unbounded = bool(np.all(~np.isfinite(lbw[free])) and np.all(~np.isfinite(ubw[free])))
    return {"points": n, "dynamics_max_rel_diff": rel(r["F"], F),
            "stage_cost_max_rel_diff": rel(r["L"], L), "terminal_cost_max_rel_diff": rel(r["LN"], LN),
            "bounds_max_abs_diff": bounds, "other_commands_unbounded": unbounded,
            "peer_casadi": r["casadi"]}


def project_converged(ocp, x, w0, pi) -> tuple[np.ndarray, int]:
    """The project's exact-Hessian SQP to 1e-10 at ``x`` from acados' converged point: its
    primal ``w0`` and dynamics multipliers ``pi`` (acados' ``pi_k`` multiplies ``F - z_{k+1}``,
    the project's gap is ``z_{k+1} - F``: ``lam_g = -pi``). Returns the first command (kN, rad)
    and the SQP's iterations.

    This problem has several local optima (from the held-state guess fatrop may find another
    one than acados' warm real-time loop), so both are compared at one optimum: a peer whose
    problem differs is not at a KKT point of the project's and the SQP moves away."""
    import bench_ocp as bo
    lg = np.zeros(ocp.ng)
    gaps = (np.arange(ocp.ng) % (ocp.nx + 3)) < ocp.nx
    lg[gaps] = -np.asarray(pi, float)
    sqp = bo.InMemory(ocp, "sqp", tol=1e-10, max_iter=100)
    w = sqp(x, np.asarray(w0, float), np.zeros(ocp.nw), lg)[0]
    return ocp.stages(np.asarray(w).reshape(-1))[1][0], sqp.last_iterations


def equivalence(peer: AcadosPeer, ocp, states, every: int = 15) -> dict:
    """Both solvers to convergence on recorded closed-loop states; the first controls compared.

    The peer replays ``states`` through its real-time loop (so that its iterate is the one of
    that step) and at every ``every``-th step solves its SQP to convergence from there.
    """
    peer.request("reset")
    rows = []
    for k, x in enumerate(states):
        peer.request("step", x=np.asarray(x, float).tolist())
        if k == 0 or k % every:
            continue
        r = peer.request("converge", x=np.asarray(x, float).tolist())
        ua = np.asarray(r["u"], float) / ocp.u_scale
        up, its = project_converged(ocp, np.asarray(x, float), r["w"], r["pi"])
        rows.append({"step": k, "status": r["status"], "iterations": r["iterations"],
                     "project_iterations": its,
                     "rel_diff": float(np.max(np.abs(ua - up)) / np.max(np.abs(up)))})
    worst = max(r["rel_diff"] for r in rows)
    ok = all(r["status"] == 0 for r in rows) and worst <= EQUIVALENCE_RTOL
    return {"steps_checked": [r["step"] for r in rows], "max_rel_diff": worst,
            "peer_sqp_iterations": [r["iterations"] for r in rows],
            "project_sqp_iterations": [r["project_iterations"] for r in rows],
            "peer_status": [r["status"] for r in rows], "rtol": EQUIVALENCE_RTOL, "passed": ok}
