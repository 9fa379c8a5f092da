"""Tests of codegen.fixups: the post-processing of generated C for known CasADi bugs.

The text-level tests need no compiler; the hpipm test compiles one tiny structured QP (N = 2)
and skips, printing why, only when no C compiler is available.
"""

from __future__ import annotations

import os
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import codegen
from codegen import builder, fixups

GENERATED = """#include <hpipm_d_ocp_qp_ipm.h>
int f(void) {
  struct casadi_hpipm_prob p;
  p.N = 2;
  p.hpipm_options.mu0 = 10.;
  p.hpipm_options.square_root_alg = 1;
  p.hpipm_options.mode = 3;
  p.hpipm_options.memsize = 0;
  p.inf = 10000;
}
"""
NEEDS = fixups.HPIPM_IPM_ARG_DEFAULTS.casadi_versions[0]


@pytest.fixture(autouse=True)
def tmp_cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("VERENIKI_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_the_hpipm_fixup_sets_every_default_before_the_generated_assignments():
    text, applied = fixups.apply_fixups(GENERATED, Path("x.c"), version=NEEDS)
    assert applied == ["hpipm-ipm-arg-defaults@1"]
    lines = text.splitlines()
    i = next(k for k, ln in enumerate(lines) if "d_ocp_qp_ipm_arg_set_default" in ln)
    assert "(enum hpipm_mode) (3), &p.hpipm_options" in lines[i]
    first = next(k for k, ln in enumerate(lines) if "p.hpipm_options.mu0" in ln)
    assert i < first
    # nothing else changed
    assert text.replace(lines[i] + "\n", "").replace(lines[i - 1] + "\n", "") == GENERATED


def test_the_fixup_is_applied_only_for_the_casadi_versions_that_need_it():
    text, applied = fixups.apply_fixups(GENERATED, Path("x.c"), version="3.6.7")
    assert (text, applied) == (GENERATED, [])
    assert fixups.identity(version="3.6.7") == []
    assert fixups.identity(version=NEEDS) == ["hpipm-ipm-arg-defaults@1"]
    # no trigger (no hpipm in the C): untouched
    plain = "int g(void) { return 0; }\n"
    assert fixups.apply_fixups(plain, Path("y.c"), version=NEEDS) == (plain, [])


@pytest.mark.parametrize("broken", [
    GENERATED.replace("p.hpipm_options.", "p.opts."),                    # no assignment
    GENERATED.replace("  p.hpipm_options.mode = 3;\n", ""),              # no mode
])
def test_the_fixup_fails_loudly_when_its_pattern_is_absent(broken):
    with pytest.raises(codegen.CodegenFixupError) as exc:
        fixups.apply_fixups(broken, Path("/tmp/solver.c"), version=NEEDS)
    msg = str(exc.value)
    assert "hpipm-ipm-arg-defaults" in msg and "/tmp/solver.c" in msg
    assert "hpipm_options.<field> = <value>" in msg


def test_hpipm_arg_replaces_or_adds_fields_and_needs_hpipm():
    settings = {"hpipm_arg": {"square_root_alg": 0, "t0_init": 2}}
    text, _ = fixups.apply_fixups(GENERATED, Path("x.c"), settings, version=NEEDS)
    assert "p.hpipm_options.square_root_alg = 1;" not in text
    assert "p.hpipm_options.square_root_alg = 0;" in text
    assert "p.hpipm_options.t0_init = 2;" in text
    # the added field comes after every generated assignment
    assert text.index("t0_init = 2") > text.index("memsize = 0")
    with pytest.raises(ValueError, match="hpipm_arg"):
        fixups.apply_fixups("int g;\n", Path("y.c"), settings, version=NEEDS)


@pytest.mark.parametrize("bad", [{"square_root_alg": "0"}, {"a b": 1}, {"x": True}, 5])
def test_compile_options_check_hpipm_arg(bad):
    with pytest.raises(ValueError, match="hpipm_arg"):
        codegen.CompileOptions(hpipm_arg=bad)


def _rosen() -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function("fixup_key_fn", [x], [ca.sumsqr(x)])


def test_the_fixups_identity_and_settings_are_part_of_the_cache_key(monkeypatch):
    if not codegen.have_compiler():
        print("no C compiler: the cache key needs its version")
        pytest.skip("no C compiler (the cache key includes its version)")
    fn = _rosen()
    k0 = codegen.cache_key(fn)
    k1 = codegen.cache_key(fn, options=codegen.CompileOptions(hpipm_arg={"square_root_alg": 0}))
    bumped = fixups.Fixup(**{**fixups.HPIPM_IPM_ARG_DEFAULTS.__dict__, "revision": 99})
    monkeypatch.setattr(fixups, "FIXUPS", (bumped,))
    k2 = codegen.cache_key(fn)
    assert len({k0, k1, k2}) == 3


def _tiny_ocp_qp():
    """A 2-stage OCP QP (nx = 2, nu = 1) in the stage-wise order [x0, u0, x1, u1, x2]."""
    N, nx, nu = 2, 2, 1
    n = N * (nx + nu) + nx
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.0], [0.1]])
    rows = []
    for k in range(N):
        r = np.zeros((nx, n))
        o = k * (nx + nu)
        # the gap x_{k+1} - A x_k - B u_k, as the project's OCPs write it
        r[:, o:o + nx], r[:, o + nx:o + nx + nu] = -A, -B
        r[:, o + nx + nu:o + 2 * nx + nu] = np.eye(nx)
        rows.append(r)
        g = np.zeros((1, n))
        g[0, o + nx] = 1.0                      # one general constraint per stage: |u| <= 0.5
        rows.append(g)
    Amat = ca.sparsify(ca.DM(np.vstack(rows)))
    H = ca.sparsify(ca.DM(np.diag([1.0, 1.0, 0.1] * N + [10.0, 10.0])))
    opts = {"N": N, "nx": [nx] * (N + 1), "nu": [nu] * N + [0], "ng": [1] * N + [0],
            "inf": 1e4, "hpipm": {"mode": "robust"}, "error_on_fail": False,
            "print_problem": False}
    qp = ca.conic("fixup_hpipm_qp", "hpipm", {"h": H.sparsity(), "a": Amat.sparsity()}, opts)
    lba = np.tile([0.0, 0.0, -0.5], N)
    uba = np.tile([0.0, 0.0, 0.5], N)
    x0 = np.array([1.0, -0.5])
    lbx = np.r_[x0, np.full(n - nx, -np.inf)]
    ubx = np.r_[x0, np.full(n - nx, np.inf)]
    args = {"h": H, "g": np.zeros(n), "a": Amat, "lba": lba, "uba": uba, "lbx": lbx, "ubx": ubx}
    return qp, args


def test_generated_hpipm_with_the_fixup_equals_in_memory():
    if not codegen.have_compiler():
        reason = f"no C compiler (CC={os.environ.get('CC', '<unset>')!r})"
        print(reason)
        pytest.skip(reason)
    if not fixups.HPIPM_IPM_ARG_DEFAULTS.needed():
        print(f"CasADi {ca.__version__} needs no hpipm fix-up; the generated QP is checked "
              "without it")
    qp, args = _tiny_ocp_qp()
    mem = qp(**args)
    res = codegen.build(qp, options=codegen.CompileOptions(flags=("-O0",)))
    assert "d_ocp_qp_ipm_arg_set_default" in res.c_path.read_text() \
        or not fixups.HPIPM_IPM_ARG_DEFAULTS.needed()
    gen = res.function(**args)
    for key in ("x", "lam_a", "lam_x", "cost"):
        np.testing.assert_allclose(np.asarray(gen[key]), np.asarray(mem[key]), atol=1e-8,
                                   rtol=0, err_msg=key)
    assert np.max(np.abs(np.asarray(mem["x"])[[2, 5]])) <= 0.5 + 1e-8   # the bound holds


def _qp_function(plugin: str, qp_options: dict) -> ca.Function:
    """A Function around a QP of ``plugin`` on the tiny OCP structure (``qp_options`` for the
    hpipm settings or qrqp's own)."""
    _, args = _tiny_ocp_qp()
    opts = {"error_on_fail": False}
    if plugin == "hpipm":
        opts.update({"N": 2, "nx": [2, 2, 2], "nu": [1, 1, 0], "ng": [1, 1, 0], "inf": 1e4,
                     "print_problem": False, "hpipm": {"mode": "speed_abs", **qp_options}})
    else:
        opts.update({"print_header": False, "print_iter": False, **qp_options})
    qp = ca.conic("key_qp", plugin, {"h": args["h"].sparsity(), "a": args["a"].sparsity()}, opts)
    g = ca.MX.sym("g", args["g"].size)
    x = qp(h=args["h"], g=g, a=args["a"], lba=args["lba"], uba=args["uba"], lbx=args["lbx"],
           ubx=args["ubx"])["x"]
    return ca.Function("key_fn", [g], [x])


def test_an_hpipm_option_that_serialisation_leaves_out_still_changes_the_cache_key(monkeypatch):
    if not codegen.have_compiler():
        print("no C compiler: the cache key needs its version")
        pytest.skip("no C compiler (the cache key includes its version)")
    tight, loose = _qp_function("hpipm", {"res_m_max": 1e-8}), \
        _qp_function("hpipm", {"res_m_max": 1e-6})
    # the fact the key works around (CasADi 3.8.2): the serialisations are the same
    assert tight.serialize() == loose.serialize()
    assert codegen.cache_key(tight) != codegen.cache_key(loose)
    assert codegen.cache_key(tight) == codegen.cache_key(_qp_function("hpipm",
                                                                      {"res_m_max": 1e-8}))
    # a plugin that serialises its options is keyed without generating any C
    qrqp = [_qp_function("qrqp", {"max_iter": n}) for n in (10, 20)]
    generated = []
    real = builder._generate
    monkeypatch.setattr(builder, "_generate", lambda *a: generated.append(1) or real(*a))
    assert codegen.cache_key(qrqp[0]) != codegen.cache_key(qrqp[1]) and generated == []
