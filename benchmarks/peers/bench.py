"""The acados peer's rows of ``solver_bench.py --peers acados`` on the benchmark OCP.

Each acados variant is a :class:`peers.client.PeerController` in the same lockstep as the
project's variants: the project's process runs the plant and sends the state, the peer answers
the command and its times. Per step two times: ``solve`` (acados' ``solve()`` alone, as ours is
the generated Function's call alone) and ``step`` (the whole step as a Python user calls it:
the state and the shifted warm start in, the solve, the command out; ours the same around the
controller's step).
"""

from __future__ import annotations

import time

import numpy as np

from . import client

#: variant name -> acados' Hessian
VARIANTS = {"acados_sqp_rti_exact": "exact", "acados_sqp_rti_gn": "gauss-newton"}
TIMERS = ("time_tot", "time_lin", "time_qp", "time_qp_solver_call", "time_reg", "time_sim")


def start(cache_dir=None) -> dict:
    """variant -> :class:`client.AcadosPeer` (empty, with the reason printed, when the wheel
    cannot be installed)."""
    peers = {}
    for v, hess in VARIANTS.items():
        try:
            peers[v] = client.AcadosPeer(hess, cache_dir)
        except client.PeerUnavailable as exc:
            print(f"acados peer unavailable: {exc}", flush=True)
            for p in peers.values():
                p.close()
            return {}
    return peers


def timed(step):
    """``step`` with the wall time of the whole call in ``info["step_s"]`` (unless it has one)."""
    def call(x):
        t0 = time.perf_counter()
        u, info = step(x)
        info.setdefault("step_s", time.perf_counter() - t0)
        return u, info
    return call


def _dist(ms: np.ndarray, prefix: str) -> dict:
    if ms.size == 0:
        return {}
    return {f"{prefix}median_ms": float(np.median(ms)), f"{prefix}p99_ms": float(np.percentile(ms, 99)),
            f"{prefix}max_ms": float(ms.max())}


def extras(loop: dict) -> dict:
    """Distributions of one loop (steps 2..N): solve p99 and the whole step's median, p99, max."""
    infos = loop["infos"][1:]
    out = {"p99_ms": float(np.percentile(loop["times_s"][1:] * 1e3, 99)) if infos else None}
    if infos and "step_s" in infos[0]:
        out.update(_dist(np.array([i["step_s"] for i in infos]) * 1e3, "step_"))
    if infos and infos[0].get("feedback_time_s") is not None:     # the NMPC's split RTI step
        out.update(_dist(np.array([i["feedback_time_s"] for i in infos]) * 1e3, "feedback_"))
    if infos and "acados" in infos[0]:
        warm = [i for i in infos if i["attempts"] == 1]
        out["acados_timers_median_ms"] = {
            k: float(np.median([i["acados"][k] for i in warm]) * 1e3) for k in TIMERS} if warm else {}
    return out


def checks(peers: dict, ocp, loops: dict) -> dict:
    """The expression check and the equivalence check (on the exact variant's recorded states)."""
    v = "acados_sqp_rti_exact"
    if v not in peers:
        return {}
    out = {"expressions": client.check_expressions(peers[v], ocp)}
    out["equivalence"] = client.equivalence(peers[v], ocp, loops[v]["x"][:-1], every=15)
    return out


def ratios(rows: dict) -> None:
    """``ratio_to_acados`` (acados SQP-RTI exact's median / this one's), of the solve and of the
    whole step."""
    ref = rows.get("acados_sqp_rti_exact")
    if not ref:
        return
    for e in rows.values():
        e["ratio_to_acados"] = ref["median_ms"] / e["median_ms"] if e.get("median_ms") else None
        e["step_ratio_to_acados"] = (ref["step_median_ms"] / e["step_median_ms"]
                                     if e.get("step_median_ms") else None)
        e["p99_ratio_to_acados"] = ref["p99_ms"] / e["p99_ms"] if e.get("p99_ms") else None
        e["cpu_ratio_to_acados"] = (ref["cpu_median_ms"] / e["cpu_median_ms"]
                                    if e.get("cpu_median_ms") else None)


def phases(doc: dict) -> str:
    """One line: acados' own timers (medians of its warm steps) against the pieces of our
    real-time iteration (``--profile``), where both are present."""
    e = (doc.get("benchmark_ocp") or {}).get("acados_sqp_rti_exact") or {}
    t, pr = e.get("acados_timers_median_ms"), doc.get("profile")
    if not t:
        return ""
    line = ("acados SQP-RTI exact, its timers (median ms): total {time_tot:.3f}, linearisation "
            "{time_lin:.3f} (integrator {time_sim:.3f}), QP {time_qp:.3f} (HPIPM call "
            "{time_qp_solver_call:.3f}), regularisation {time_reg:.3f}").format(**t)
    if pr:
        fmt = lambda v: f"{v:.3f}" if isinstance(v, (int, float)) else str(v)  # noqa: E731
        line += (f"; ours (profile, CPU ms): jac_fg {fmt(pr['nlp_jac_fg_ms'])}, hess_l "
                 f"{fmt(pr['nlp_hess_l_ms'])}, QP hpipm {fmt(pr.get('qp_hpipm_ms'))}, whole "
                 f"hpipm RTI {fmt(pr.get('rti_hpipm_total_ms'))}")
        if pr.get("qp_hpipm_host_ms") is not None:
            line += (f"; on the host-built libraries ({pr['host_blas_target']}): QP hpipm "
                     f"{fmt(pr['qp_hpipm_host_ms'])}, whole hpipm RTI "
                     f"{fmt(pr['rti_hpipm_host_total_ms'])}")
    return line


def close(peers: dict) -> None:
    for p in peers.values():
        p.close()
