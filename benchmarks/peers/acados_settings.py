"""acados' SQP-RTI (exact Hessian) on the benchmark OCP under other settings than the peer's
defaults: the fallbacks and the solve time per setting, one closed loop each.

    python benchmarks/peers/acados_settings.py [--steps 150]

Prints one line per setting; not a test, nothing is saved.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent.parent), str(HERE.parent), str(HERE)]

import bench_ocp as bo  # noqa: E402
import client  # noqa: E402

from model import Platform  # noqa: E402

SETTINGS = ({}, {"qp_solver_ric_alg": 1}, {"regularize_method": "MIRROR"},
            {"hpipm_mode": "SPEED_ABS"}, {"hpipm_mode": "SPEED"}, {"hpipm_mode": "ROBUST"})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--cache-dir", default=None)
    args = ap.parse_args(argv)
    ocp = bo.BenchOCP(Platform())
    for opts in SETTINGS:
        try:
            peer = client.AcadosPeer("exact", args.cache_dir, rti_options=opts)
        except client.PeerUnavailable as exc:
            print(f"acados peer unavailable: {exc}")
            return 1
        try:
            ctrl = client.PeerController(peer)
            ctrl.reset()
            res: dict = {}
            for _ in bo.closed_loop_steps(ocp, ctrl.step, args.steps, res):
                pass
        finally:
            peer.close()
        infos = res["infos"][1:]
        warm = [i["acados"]["time_tot"] for i in infos if i["attempts"] == 1]
        print(f"{opts or 'defaults'}: fallbacks {sum(i['attempts'] > 1 for i in infos)} of "
              f"{len(infos)}, solve median {1e3 * np.median([i['solve_s'] for i in infos]):.3f} ms, "
              f"acados time_tot median (steps without fallback) "
              f"{1e3 * np.median(warm) if warm else float('nan'):.3f} ms, final error "
              f"{np.hypot(*res['x'][-1][:2]):.3f} m", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
