"""The host-built BLASFEO/HPIPM (codegen.hostblas): the generated hpipm real-time iteration
linked to them gives the wheel's iterates, and the build and the option refuse bad input.

The iterate test needs a host build in the cache (``benchmarks/host_blas.py``) and a C
compiler; it is skipped with the reason otherwise.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import codegen
from codegen import hostblas
from model import Platform

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCH))

import bench_ocp as bo  # noqa: E402


@pytest.mark.parametrize("target", sorted(hostblas.TARGETS))
def test_the_host_build_gives_the_wheels_iterates(target):
    host = hostblas.find(target)
    if host is None or not codegen.have_compiler():
        reason = (f"no host build of BLASFEO/HPIPM for {target} (benchmarks/host_blas.py)"
                  if host is None else "no C compiler")
        print(reason)
        pytest.skip(reason)
    ocp = bo.BenchOCP(Platform(), N=4)
    rti = ocp.rti_function("hpipm", mode="speed_abs")
    arg = {"square_root_alg": 0}
    wheel_res = codegen.build(rti, options=codegen.CompileOptions(hpipm_arg=arg))
    wheel = wheel_res.function
    built = codegen.build(rti, options=codegen.CompileOptions(hpipm_arg=arg, host_blas=str(host)))
    # linked to the host build's own sonames, not the wheel's
    assert b"libhpipm_vereniki_" in built.so_path.read_bytes()
    assert b"libhpipm_vereniki_" not in wheel_res.so_path.read_bytes()
    x = bo.start_state(ocp.platform)
    w, lx, lg = ocp.initial_guess(x), np.zeros(ocp.nw), np.zeros(ocp.ng)
    for _ in range(3):                   # three iterations, each from the previous iterate
        a = [np.asarray(v).reshape(-1) for v in wheel(x, w, lx, lg)[:3]]
        b = [np.asarray(v).reshape(-1) for v in built.function(x, w, lx, lg)[:3]]
        for va, vb in zip(a, b, strict=True):
            assert np.max(np.abs(va - vb)) <= 1e-10 * max(1.0, np.max(np.abs(va)))
        assert np.max(np.abs(a[0] - w)) > 1e-6            # the iteration moves
        w, lx, lg = a


def test_the_host_build_refuses_bad_input(tmp_path):
    with pytest.raises(ValueError, match="target='PENTIUM'"):
        hostblas.build(tmp_path, tmp_path, "PENTIUM", cache_dir=tmp_path)
    target = hostblas.host_target()
    if target is not None:
        with pytest.raises(ValueError, match="blasfeo_src="):
            hostblas.build(tmp_path, tmp_path, target, cache_dir=tmp_path)
    with pytest.raises(ValueError, match="host_blas="):
        codegen.CompileOptions(host_blas=str(tmp_path))
    assert hostblas.find(cache_dir=tmp_path) is None
