"""The solver benchmark's rows and tables: a closed loop's record -> one JSON entry, the
Markdown summary and the targets of the codegen issue (used by ``solver_bench.py``).

Not a test: nothing is asserted.
"""

from __future__ import annotations

import bench_ocp as bo
import numpy as np

PROBLEMS = ("benchmark_ocp", "project_nmpc", "project_nmpc_sea")


TARGETS = {"generated_rti": 60.0, "generated_converged": 10.0,
           "generated_rti_hpipm": 30.0, "generated_converged_hpipm": 10.0}


def _stats(ms: np.ndarray, prefix: str = "") -> dict:
    keys = [f"{prefix}median_ms", f"{prefix}p90_ms", f"{prefix}max_ms"]
    if ms.size == 0:
        return dict.fromkeys(keys)
    return dict(zip(keys, (float(np.median(ms)), float(np.percentile(ms, 90)),
                           float(ms.max())), strict=True))


def _median_or_none(vals) -> float | None:
    vals = [v for v in vals if v is not None]
    return float(np.median(vals)) if vals else None


def describe_builds(results) -> dict:
    """Function name -> key, C size, library size, compile time of each build."""
    return {r.function.name(): {"key": r.key[:16], "c_size_bytes": r.c_size_bytes,
                                "so_size_bytes": r.so_path.stat().st_size,
                                "compile_time_s": r.compile_time_s, "reused": r.reused}
            for r in results}


def ocp_entry(ocp, variant, loop, build, names, twin) -> dict:
    infos, x, u = loop["infos"], loop["x"], loop["u"]
    ms = loop["times_s"][1:] * 1e3
    entry = {"variant": variant, "steps": len(infos), **_stats(ms),
             **_stats(loop["cpu_s"][1:] * 1e3, "cpu_"),
             "first_step_ms": float(loop["times_s"][0] * 1e3)}
    its = [i["iterations"] for i in infos[1:]]
    source = "solver stats"
    diff = None
    if twin is not None:
        # generated solvers have no stats(): replay the in-memory twin on the recorded inputs
        # of the steps the main solver answered alone (same inputs -> same iterates)
        T = bo.InMemory(ocp, twin[0], **twin[1])
        its, diff = [], 0.0
        for k, i in enumerate(infos[1:], start=1):
            if i["attempts"] != 1:
                continue
            out = T(x[k], i["w0"], i["lam_x0"], i["lam_g0"])
            its.append(T.last_iterations)
            w_mem = np.asarray(out[0]).reshape(-1)
            diff = max(diff, float(np.max(np.abs(w_mem - ctrl_w(loop, k)))))
        source = f"in-memory {twin[0]} replayed on the same inputs"
    elif "rti" in variant:
        its = [1 for i in infos[1:] if i["attempts"] == 1]
        source = "1 by construction (real-time iteration)"
    entry.update({
        "iterations_median": _median_or_none(its), "iterations_source": source,
        "twin_max_abs_diff": diff,
        "fallbacks": int(sum(i["attempts"] > 1 for i in infos[1:])),
        "not_ok_steps": int(sum(not i["ok"] for i in infos)),
        "final_error_m": float(np.hypot(x[-1, 0], x[-1, 1])),
        "final_heading_deg": float(np.degrees(x[-1, 2])),
        "max_bound_violation": float(max(bo.command_violation(ocp, x[k], u[k])
                                         for k in range(len(u)))),
        "max_ocp_violation": float(max(i["max_violation"] for i in infos)),
    })
    if names:
        entry["compiled"] = build.describe(names)
    return entry


def ctrl_w(loop, k) -> np.ndarray:
    return loop["infos"][k]["w_out"]


def nmpc_entry(ctrl, variant, loop, builds, settings: dict) -> dict:
    infos = loop["infos"]
    ms = loop["times_s"][1:] * 1e3
    p = ctrl.params
    entry = {"variant": variant, "steps": len(infos), **_stats(ms),
             **_stats(loop["cpu_s"][1:] * 1e3, "cpu_"),
             "first_step_ms": float(loop["times_s"][0] * 1e3),
             "settings": settings}
    its = [i.get("iterations") for i in infos[1:]]
    viol = 0.0
    for x, u in zip(loop["x"], loop["u"], strict=True):
        J, dphi = u[:3], u[3:6] - x[9:12]
        viol = max(viol, np.max(p.J_min - J) / 1e3, np.max(J - p.J_max) / 1e3,
                   np.max(np.abs(dphi)) - p.phi_rate_max * p.tau_phi)
    m = loop["metrics"]
    entry.update({
        "iterations_median": _median_or_none(its),
        "iterations_source": "solver stats" if not builds else
        "none: generated solvers have no stats()",
        "fallbacks": int(sum(len(i.get("attempts", [])) > 1 for i in infos[1:])),
        "not_ok_steps": int(sum(i.get("status") != "ok" for i in infos)),
        "final_error_m": float(m["final_error_m"]),
        "final_heading_deg": float(m["final_heading_deg"]),
        "max_bound_violation": float(max(viol, 0.0)),
        "max_ocp_violation": float(np.nanmax([i.get("max_violation", np.nan) for i in infos])),
        "solver_call_median_ms": _median_or_none(
            [None if i["solver_call_s"] is None else 1e3 * i["solver_call_s"]
             for i in infos[1:]]),
        "fraction_of_period_median": float(np.median(ms) / (ctrl.dt * 1e3)),
        "cpu_fraction_of_period_median": float(np.median(loop["cpu_s"][1:]) / ctrl.dt),
        "fraction_of_period_p90": float(np.percentile(ms, 90) / (ctrl.dt * 1e3)),
        "E_MJ": float(m["E_J"] / 1e6),
    })
    if builds:
        entry["compiled"] = describe_builds(builds)
    return entry


def _three(e, prefix) -> str:
    return " / ".join(fmt(e.get(f"{prefix}{k}_ms"), ".3f") for k in ("median", "p99", "max"))


def distributions(rows: dict) -> list[str]:
    """The distributions table: solve, whole step, feedback phase; ratios to IPOPT, acados."""
    lines = ["distributions (steps 2..N, wall ms, median / p99 / max): the solver call alone "
             "(on the NMPC the whole control step), the whole step as a Python user calls it "
             "(data in, solve, data out), the real-time NMPC's feedback phase alone", "",
             "| variant | solve | step | feedback | fallbacks | × IPOPT | "
             "× acados exact (solve / CPU / step / p99) |", "|---|---|---|---|---|---|---|"]
    for name, e in rows.items():
        lines.append(
            f"| {name} | {fmt(e['median_ms'], '.3f')} / {fmt(e.get('p99_ms'), '.3f')} / "
            f"{fmt(e['max_ms'], '.3f')} | {_three(e, 'step_')} | {_three(e, 'feedback_')} | "
            f"{e['fallbacks']} | {fmt(e.get('ratio_to_ipopt'), '.1f')} | "
            f"{fmt(e.get('ratio_to_acados'))} / {fmt(e.get('cpu_ratio_to_acados'))} / "
            f"{fmt(e.get('step_ratio_to_acados'))} / {fmt(e.get('p99_ratio_to_acados'))} |")
    return lines + [""]


def fmt(v, spec=".2f"):
    return "–" if v is None else format(v, spec)


def fmt_ms(v) -> str:
    """A profiled time [ms], or what happened instead (a string)."""
    return f"{v:.2f} ms" if isinstance(v, (int, float)) else ("–" if v is None else str(v))


def markdown(doc: dict) -> str:
    m = doc["machine"]
    lines = [f"Machine: {m['cpu']}, {m['cores']} cores, CasADi {m['casadi']}, "
             f"{m['compiler']}, flags `{' '.join(m['flags'])}`, load average at start "
             f"{m['loadavg_start']}, {m['date']}.", ""]
    for prob in PROBLEMS:
        rows = doc.get(prob)
        if not rows:
            continue
        lines += [f"**{prob}**", "",
                  "| variant | median ms | p90 ms | max ms | CPU median ms | iterations (median) "
                  "| × IPOPT (wall / CPU) | final error m | max bound violation | fallbacks | "
                  "1 core solves/s | 2 cores solves/s |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, e in rows.items():
            tc = e.get("two_cores") or {}
            lines.append(
                f"| {name} | {fmt(e['median_ms'])} | {fmt(e['p90_ms'])} | {fmt(e['max_ms'])} | "
                f"{fmt(e.get('cpu_median_ms'))} | {fmt(e['iterations_median'], 'g')} | "
                f"{fmt(e.get('ratio_to_ipopt'), '.1f')} / "
                f"{fmt(e.get('ratio_to_ipopt_cpu'), '.1f')} | "
                f"{fmt(e['final_error_m'], '.3g')} | {fmt(e['max_bound_violation'], '.1e')} | "
                f"{e['fallbacks']} | {fmt(tc.get('single_solves_per_s'), '.0f')} | "
                f"{fmt(tc.get('parallel_solves_per_s'), '.0f')} |")
        lines.append("")
        if any("p99_ms" in e for e in rows.values()):
            lines += distributions(rows)
    comp = {}
    for prob in PROBLEMS:
        for v, e in (doc.get(prob) or {}).items():
            for n, c in e.get("compiled", {}).items():
                comp.setdefault(c["key"], (prob, v, n, c))
    if comp:
        lines += ["**compiled solvers** (compile time of the build that made the cache entry)",
                  "", "| problem | first used by | Function | key | C kB | .so kB | compile s |",
                  "|---|---|---|---|---|---|---|"]
        for prob, v, n, c in comp.values():
            lines.append(f"| {prob} | {v} | {n} | {c['key']} | {c['c_size_bytes'] / 1e3:.0f} | "
                         f"{c['so_size_bytes'] / 1e3:.0f} | {c['compile_time_s']:.1f} |")
        lines.append("")
    if doc.get("profile"):
        pr = doc["profile"]
        lines += ["**profile of one generated RTI step (benchmark OCP, CPU time)**: "
                  f"nlp_jac_fg {pr['nlp_jac_fg_ms']:.2f} ms, nlp_hess_l "
                  f"{pr['nlp_hess_l_ms']:.2f} ms, QP (qrqp) {pr['qp_qrqp_ms']:.2f} ms, "
                  f"whole RTI Function {pr['rti_total_ms']:.2f} ms; structured QP (hpipm "
                  f"speed_abs, square_root_alg=0) {fmt_ms(pr.get('qp_hpipm_ms'))}, whole "
                  f"one-Jacobian hpipm RTI Function {fmt_ms(pr.get('rti_hpipm_total_ms'))}.", ""]
    if doc.get("targets"):
        lines += ["**targets**: " + "; ".join(f"{k}: {v}" for k, v in doc["targets"].items()),
                  ""]
    return "\n".join(lines)


def targets(doc) -> dict:
    """The issue's targets against this run (wall-time figures; CPU-time in brackets)."""
    out = {}
    ocp = doc.get("benchmark_ocp") or {}
    for v, need in TARGETS.items():
        e = ocp.get(v) or {}
        r, rc = e.get("ratio_to_ipopt"), e.get("ratio_to_ipopt_cpu")
        if r is not None:
            out[f"benchmark_ocp {v} >= {need:g}x IPOPT"] = (
                f"{r:.1f}x ({'met' if r >= need else 'missed'}; CPU time {fmt(rc, '.1f')}x)")
    nm = doc.get("project_nmpc") or {}
    for v in ("generated_converged", "generated_rti", "generated_rti_hpipm",
              "generated_converged_hpipm"):
        e = nm.get(v) or {}
        f, fc = e.get("fraction_of_period_median"), e.get("cpu_fraction_of_period_median")
        if f is not None:
            out[f"project_nmpc {v} < 2 % of the period (median step)"] = (
                f"{100 * f:.2f} % ({'met' if f < 0.02 else 'missed'}; CPU time "
                f"{fmt(None if fc is None else 100 * fc)} %)")
    return out


def _print_row(v, e) -> None:
    print(f"  {v:<20} median {fmt(e['median_ms']):>8} ms  p90 {fmt(e['p90_ms']):>8}  "
          f"max {fmt(e['max_ms']):>8}  first {e['first_step_ms']:8.1f}  it "
          f"{fmt(e['iterations_median'], 'g')}  fallbacks {e['fallbacks']}  "
          f"err {e['final_error_m']:.3g} m  viol {e['max_bound_violation']:.1e}  p99 "
          f"{fmt(e.get('p99_ms'), '.3f')}  step {fmt(e.get('step_median_ms'), '.3f')}", flush=True)
