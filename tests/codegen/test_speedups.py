"""Tests of codegen.speedups: the rewrites of CasADi's generated hpipm glue.

The text-level tests generate C without compiling it; the equality test compiles the same tiny
structured QP (N = 2) with and without the rewrites and skips, printing why, only when no C
compiler is available.
"""

from __future__ import annotations

import os
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import codegen
from codegen import fixups, speedups

from .test_fixups import GENERATED, _tiny_ocp_qp

NEEDS = speedups.HPIPM_GATHER_MAPS.casadi_versions[0]
NAMES = [f"{f.name}@{f.revision}" for f in fixups.FIXUPS]


@pytest.fixture(autouse=True)
def tmp_cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("VERENIKI_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _qp_call() -> ca.Function:
    """The tiny QP as a Function of its gradient and initial state (what the calls vary)."""
    qp, args = _tiny_ocp_qp()
    g = ca.MX.sym("g", args["g"].size)
    x0 = ca.MX.sym("x0", 2)
    lbx = ca.vertcat(x0, ca.DM(args["lbx"][2:]))
    ubx = ca.vertcat(x0, ca.DM(args["ubx"][2:]))
    sol = qp(h=args["h"], g=g, a=args["a"], lba=args["lba"], uba=args["uba"], lbx=lbx, ubx=ubx)
    return ca.Function("speedup_qp_fn", [g, x0], [sol["x"], sol["lam_a"], sol["lam_x"]])


def _generated_c(tmp_path) -> str:
    cg = ca.CodeGenerator("speedup_qp_fn", {"with_header": False})
    cg.add(_qp_call())
    return Path(cg.generate(str(tmp_path) + os.sep)).read_text()


@pytest.mark.skipif(not speedups.HPIPM_GATHER_MAPS.needed(),
                    reason=f"the rewrites are written for CasADi {NEEDS}'s generated C")
def test_the_rewrites_apply_to_casadis_hpipm_glue(tmp_path):
    text, applied = fixups.apply_fixups(_generated_c(tmp_path), tmp_path / "qp.c")
    assert applied == NAMES
    assert "casadi_project_map_of(sp_x, sp_y)" in text
    assert "CASADI_HPIPM_MEM(p)" in text
    # hpipm's objects are no longer created on the stack of every call
    assert "d_ocp_qp_ipm_ws_create(&dim, &myarg, &workspace, ipm_mem)" not in text
    assert "d_ocp_qp_ipm_solve(qp_p, qp_sol_p, myarg_p, workspace_p)" in text


def test_c_without_the_hpipm_glue_is_left_alone():
    # hpipm's options but not CasADi's solve glue: the bug fix-up alone
    text, applied = fixups.apply_fixups(GENERATED, Path("y.c"), version=NEEDS)
    assert applied == ["hpipm-ipm-arg-defaults@1"]
    assert "casadi_project_map" not in text and "CASADI_HPIPM_MEM" not in text


@pytest.mark.skipif(not speedups.HPIPM_GATHER_MAPS.needed(),
                    reason=f"the rewrites are written for CasADi {NEEDS}'s generated C")
@pytest.mark.parametrize("rewrite, piece", [
    (speedups.HPIPM_PERSISTENT_WORKSPACE, "    d_ocp_qp_sol_create(&dim, &qp_sol, qp_sol_mem);\n"),
    (speedups.HPIPM_GATHER_MAPS, "casadi_real* y, const casadi_int* sp_y, casadi_real* w) {"),
])
def test_a_rewrite_fails_loudly_when_the_glue_is_not_what_it_expects(tmp_path, rewrite, piece):
    text = _generated_c(tmp_path)
    assert piece in text
    broken = text.replace(piece, piece.replace(",", " ,", 1))
    with pytest.raises(codegen.CodegenFixupError) as exc:
        rewrite.apply(broken, Path("/tmp/solver.c"), {})
    assert rewrite.name in str(exc.value) and "/tmp/solver.c" in str(exc.value)


def test_the_rewrites_are_part_of_the_cache_key_and_can_be_left_out(monkeypatch):
    if not codegen.have_compiler():
        print("no C compiler: the cache key needs its version")
        pytest.skip("no C compiler (the cache key includes its version)")
    fn = _qp_call()
    with_them = codegen.cache_key(fn)
    without = codegen.cache_key(fn, options=codegen.CompileOptions(speedups=False))
    monkeypatch.setattr(fixups, "FIXUPS", (fixups.HPIPM_IPM_ARG_DEFAULTS,))
    assert len({with_them, without, codegen.cache_key(fn)}) == 3


@pytest.mark.parametrize("bad", ["yes", 1, None])
def test_compile_options_check_speedups(bad):
    with pytest.raises(ValueError, match="speedups"):
        codegen.CompileOptions(speedups=bad)


def test_generated_hpipm_gives_the_same_results_bit_for_bit_with_the_rewrites():
    if not codegen.have_compiler():
        reason = f"no C compiler (CC={os.environ.get('CC', '<unset>')!r})"
        print(reason)
        pytest.skip(reason)
    fn = _qp_call()
    fast = codegen.build(fn, options=codegen.CompileOptions(flags=("-O1",)))
    plain = codegen.build(fn, options=codegen.CompileOptions(flags=("-O1",), speedups=False))
    needed = speedups.HPIPM_GATHER_MAPS.needed()
    assert ("casadi_project_map_of" in fast.c_path.read_text()) == needed
    assert "casadi_project_map_of" not in plain.c_path.read_text()
    rng = np.random.default_rng(3)
    # one loaded Function called again and again: the kept workspace and maps are reused
    for _ in range(8):
        g, x0 = rng.normal(size=8), rng.normal(size=2)
        a, b = fast.function(g, x0), plain.function(g, x0)
        for u, v in zip(a, b, strict=True):
            assert np.array_equal(np.asarray(u), np.asarray(v))
        assert np.all(np.isfinite(np.asarray(a[0])))
