"""The NMPC's generated solvers: same solutions and closed loop as in memory, the
`vereniki codegen` command, and the fallbacks.

Compile time is kept small: one short-horizon configuration (10 intervals) compiled at -O0
(the property "generated equals in memory" does not depend on the optimisation level), every
solver built once into one cache shared by the module ($VERENIKI_CACHE_DIR when set, as .ci/run
does, else a temporary directory) and reused by the closed-loop and CLI tests. The cache
mechanics themselves are tested in tests/codegen/test_codegen.py.
"""

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import codegen
from model import Platform
from ocp.nmpc import NMPC, NMPCConfig, build_nmpc
from ocp.nmpc.codegen import build_functions, build_solvers, missing_solvers
from sim import TASKS, simulate

PLATFORM = Platform()
FLAGS = ("-O0",)
SMALL = {"mode": "converged", "horizon": 10, "compile_flags": FLAGS}
OUTPUTS_EXACT = ("w", "lam_x", "lam_g", "u_plan", "x_plan", "max_violation", "kkt_inf",
                 "J_target")


def _no_compiler_reason() -> str | None:
    if codegen.have_compiler():
        return None
    return (f"no working C compiler (CC={os.environ.get('CC', '<unset>')!r}, tried "
            f"{codegen.CompileOptions().compiler!r}): generated solvers cannot be built")


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    """One cache for the module: $VERENIKI_CACHE_DIR if set (CI), else a temporary one."""
    old = os.environ.get("VERENIKI_CACHE_DIR")
    root = old or str(tmp_path_factory.mktemp("vereniki-cache"))
    os.environ["VERENIKI_CACHE_DIR"] = root
    yield Path(root)
    if old is None:
        os.environ.pop("VERENIKI_CACHE_DIR", None)


@pytest.fixture(scope="module")
def compiler():
    reason = _no_compiler_reason()
    if reason:
        print(f"SKIP: {reason}")
        pytest.skip(reason)


def controller(**settings) -> NMPC:
    """The NMPC as the registry's factory builds it (the factory generates, not the NMPC)."""
    cfg = NMPCConfig(**{**SMALL, **settings})
    return build_nmpc(PLATFORM, TASKS["A"].problem(), cfg)


@pytest.fixture(scope="module")
def warm_inputs():
    """Inputs of a warm-started step: a converged fatrop solution, the platform moved on."""
    ctrl = controller(codegen=False)
    ocp = ctrl.ocp
    x0 = PLATFORM.initial_state(TASKS["A"].eta_start)
    d_hat = np.array([3e3, -2e3, 4e4])        # exercises the steady-state target, too
    first = ocp.solve("fatrop", x0, ctrl.eta_ref, d_hat, ocp.initial_guess(x0), max_iter=300)
    assert first["stats"]["success"], first["stats"]["return_status"]
    x1 = np.asarray(first["x_plan"])[:, 1]
    w0 = ocp.shift_primal(first["w"], x1, 1)
    lx, lg = ocp.shift_dual(first["lam_x"], first["lam_g"], 1)
    return x1, ctrl.eta_ref, d_hat, w0, lx, lg, ocp.pose_weights


# settings of the NMPC -> the solvers it uses (sqp warm + fatrop cold start; the default fatrop;
# IPOPT every step; the real-time iteration's generated Function: tests/ocp/test_nmpc_rti.py)
SQP = {"solver": "sqp", "cold_start_solver": "fatrop"}
SOLVER_CHOICES = [(SQP, "sqp"), ({}, "fatrop"), ({"solver": "ipopt", "cold_start_solver": ""}, "ipopt")]


@pytest.mark.parametrize("settings,solver", SOLVER_CHOICES, ids=["sqp", "fatrop", "ipopt"])
def test_generated_solver_equals_in_memory_on_the_same_inputs(compiler, cache_dir, warm_inputs,
                                                              settings, solver):
    ctrl = controller(codegen=False, **settings)
    fn, _ = ctrl.solver_specs()[solver]
    res = build_solvers(ctrl, [solver])[solver]
    assert res.function.name() == fn.name() and res.function.name_in() == fn.name_in()
    mem = fn(*warm_inputs)
    gen = res.function(*warm_inputs)
    names = fn.name_out()
    out = {n: (np.asarray(a, float), np.asarray(b, float)) for n, a, b in zip(names, mem, gen,
                                                                            strict=True)}
    # a meaningful comparison: the solve did something sensible (measured at most 0.0076, the
    # single real-time iteration's)
    assert out["max_violation"][1].item() < 0.05
    for n in OUTPUTS_EXACT:
        a, b = out[n]
        assert np.all(np.isfinite(b)), n
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-8, err_msg=n)
    a, b = out["cost"]
    np.testing.assert_allclose(b, a, rtol=1e-10, atol=1e-8, err_msg="cost")


def test_the_ekf_runs_its_generated_updates_with_the_in_memory_results(compiler, cache_dir):
    gen = controller(codegen=True)
    mem = controller(codegen=False)
    ekf = gen.observer
    for name in ("ekf_predict", "ekf_update"):
        assert name in gen.codegen_builds and gen.functions[name] is not ekf.functions()[name]
    assert ekf._predict.function is gen.functions["ekf_predict"]
    assert ekf._update.function is gen.functions["ekf_update"]
    # a state away from rest, jets loaded and turned, a wide covariance
    rng = np.random.default_rng(3)
    x = PLATFORM.initial_state(TASKS["A"].eta_start) + 0.1 * rng.standard_normal(12)
    x[6:9] = [6e3, 9e3, 12e3]
    for e in (ekf, mem.observer):
        e.reset(x, d0=np.array([2e3, -1e3, 3e4]))
        e.predict(np.array([7e3, 8e3, 1e4, 0.3, -0.2, 1.1]))
        e.update(x + 0.05)
    # the same operations in C as in CasADi's virtual machine: rounding apart
    np.testing.assert_allclose(ekf.z, mem.observer.z, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(ekf.P, mem.observer.P, rtol=1e-12, atol=1e-12)
    assert not np.array_equal(ekf.z[12:], [2e3, -1e3, 3e4])      # the updates moved it
    with pytest.raises(ValueError, match="outputs"):
        ekf.use_function("ekf_update", gen.functions["fatrop"])
    with pytest.raises(ValueError, match="no EKF"):
        controller(codegen=False, observer="none").use_function("ekf_predict",
                                                                 gen.functions["ekf_predict"])


def test_one_generated_ekf_prediction_serves_every_process_noise(compiler, cache_dir):
    # the studies' tuning search scales the disturbance's rate: the prediction's generated C
    # is the same build, and each EKF adds its own noise
    slow = controller(codegen=True)
    fast = controller(codegen=True, ekf_disturbance_rate=(300.0, 300.0, 1.0e4))
    assert slow.codegen_builds["ekf_predict"].key == fast.codegen_builds["ekf_predict"].key
    assert fast.codegen_builds["ekf_predict"].reused
    q_slow, q_fast = slow.observer.q_diag, fast.observer.q_diag
    assert np.array_equal(q_slow[:12], q_fast[:12]) and np.all(q_fast[12:] > q_slow[12:])
    x = PLATFORM.initial_state(TASKS["A"].eta_start)
    for e in (slow.observer, fast.observer):
        e.reset(x, d0=np.array([2e3, -1e3, 3e4]))
        e.predict(np.array([7e3, 8e3, 1e4, 0.3, -0.2, 1.1]))
    np.testing.assert_array_equal(slow.observer.z, fast.observer.z)
    # P = A P A^T + diag(q): the two differ by the two noises' difference, rounding apart
    np.testing.assert_allclose(fast.observer.P - slow.observer.P, np.diag(q_fast - q_slow),
                               rtol=0, atol=1e-9 * np.max(np.abs(slow.observer.P)))


def test_closed_loop_with_generated_solvers_equals_in_memory(compiler, cache_dir):
    gen = controller(codegen=True)
    assert gen.codegen_status.startswith("generated"), gen.codegen_status
    assert set(gen.functions) == set(gen.solver_specs())
    mem = controller(codegen=False)
    infos = []
    step = gen.step

    def recording(t, m):
        u, info = step(t, m)
        infos.append(info)
        return u, info

    gen.step = recording
    r_gen = simulate("A", gen, t_final=20.0)
    r_mem = simulate("A", mem, t_final=20.0)
    assert r_gen.status == r_mem.status
    assert all(s == "ok" for s in r_gen.status)
    # measured identical; the tolerances leave room for the C compiler's rounding
    np.testing.assert_allclose(r_gen.u, r_mem.u, rtol=0, atol=1e-6)   # N and rad
    np.testing.assert_allclose(r_gen.x, r_mem.x, rtol=0, atol=1e-8)
    # the generated run reports its status from the Function's outputs, not from stats()
    assert all(i["codegen"].startswith("generated") for i in infos)
    assert all(i["iterations"] is None for i in infos)
    assert all(np.isfinite(i["max_violation"]) for i in infos)


def _vereniki(*args, env=None):
    exe = Path(sys.executable).with_name("vereniki")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "sim.cli"]
    return subprocess.run(cmd + list(args), capture_output=True, text=True, timeout=900,
                          env={**os.environ, **(env or {})})


def test_cli_codegen_prints_key_path_size_time_and_reuses(compiler, cache_dir):
    args = ["codegen", "--set", "mode=converged", "--set", "horizon=10", "--flags=-O0"]
    first = _vereniki(*args)
    assert first.returncode == 0, first.stderr
    second = _vereniki(*args)
    assert second.returncode == 0, second.stderr
    ctrl = controller(codegen=False)
    for solver, (fn, _) in ctrl.solver_specs().items():
        assert f"{solver}: {fn.name()}: reused key" in second.stdout, second.stdout
    n = len(ctrl.solver_specs())             # every solver the controller uses
    for out in (first.stdout, second.stdout):
        keys = [ln.split()[1] for ln in out.splitlines() if ln.strip().startswith("key ")]
        assert len(keys) == n and all(len(k) == 64 for k in keys), out
        paths = [ln.split(None, 1)[1] for ln in out.splitlines()
                 if ln.strip().startswith("path ")]
        assert len(paths) == n and all(Path(p).is_dir() for p in paths), out
        assert out.count("compile time") == n and out.count(" bytes, library ") == n, out
    # the same config and flags as the controller's -> the very entries the controller loads
    ctrl_keys = {r.key for r in build_solvers(ctrl).values()}
    assert ctrl_keys == set(keys)


def test_a_cached_configuration_is_found_with_one_content_key_per_solver(compiler, cache_dir,
                                                                         monkeypatch):
    ocp = controller(codegen=False).ocp
    build_functions(ocp)                        # built once (or by the tests above)
    keys, said = [], []
    real = codegen.builder._try_serialize          # the content key's costly part

    def counted(fn):
        keys.append(fn.name())
        return real(fn)

    monkeypatch.setattr(codegen.builder, "_try_serialize", counted)
    out = build_functions(ocp, notify=said.append)
    assert said == [] and out and all(r.reused for r in out.values())
    assert sorted(keys) == sorted(r.function.name() for r in out.values())   # once each


def test_cli_codegen_bad_flag_is_one_line_with_the_compilers_message(compiler, cache_dir):
    r = _vereniki("codegen", "--solver", "sqp", "--set", "mode=converged", "--set", "horizon=10",
                  "--flags=-O0 -fvereniki-no-such-flag")
    assert r.returncode == 2, r.stdout + r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("vereniki: error: C compiler failed:")
    assert "vereniki-no-such-flag" in lines[0] and "Traceback" not in r.stderr


def test_controller_raises_the_compiler_error(compiler, cache_dir):
    with pytest.raises(codegen.CompilationError, match="vereniki-no-such-flag") as err:
        controller(codegen=True, compile_flags=("-O0", "-fvereniki-no-such-flag"),
                   cold_start_solver="", max_iter=300)
    assert isinstance(err.value, RuntimeError)
    first, *rest = str(err.value).splitlines()
    # what failed and with which flags, on the line a CLI prints; the compiler's stderr after
    assert first.startswith("NMPC: compiling the 'fatrop' solver to C failed")
    assert "compile_flags='-O0 -fvereniki-no-such-flag'" in first
    assert first.count("vereniki-no-such-flag") == 2          # the flags, the compiler's error
    assert any("stderr" in ln for ln in rest)


def test_without_a_compiler_the_controller_warns_once_and_runs_in_memory(monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/vereniki-cc")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ctrl = controller(codegen=True)
    msgs = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert len(msgs) == 1 and "no working C compiler" in msgs[0] and "in-memory" in msgs[0]
    assert ctrl.config.codegen is False and not ctrl.functions
    assert ctrl.codegen_status.startswith("in-memory: no working C compiler")
    m = simulate("A", ctrl, t_final=2.0)
    assert all(s == "ok" for s in m.status)


def test_codegen_settings_are_validated_and_default_from_the_environment(monkeypatch):
    for bad in ({"codegen": "yes"}, {"compile_flags": (1, 2)}, {"compile_flags": ("",)}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            NMPCConfig(**bad)
    assert NMPCConfig(compile_flags="-O3 -march=native").compile_flags == ("-O3",
                                                                           "-march=native")
    monkeypatch.setenv("VERENIKI_NMPC_CODEGEN", "1")
    assert NMPCConfig().codegen is True
    monkeypatch.setenv("VERENIKI_NMPC_CODEGEN", "0")
    assert NMPCConfig().codegen is False
    assert NMPCConfig(codegen=True).codegen is True


def test_the_nmpc_never_generates_code_itself(compiler, cache_dir, monkeypatch):
    """One-way: NMPC(...) with codegen=True but no Functions solves in memory and says so; the
    factory's Functions are what it calls, and the cache lookup is codegen's public API."""
    def no_build(*args, **kwargs):
        raise AssertionError("NMPC called codegen.build")

    monkeypatch.setattr(codegen, "build", no_build)
    ctrl = NMPC(PLATFORM, TASKS["A"].problem(), NMPCConfig(**SMALL, codegen=True))
    assert ctrl.config.codegen is False and not ctrl.functions
    assert ctrl.codegen_status.startswith("in-memory: no generated solvers")
    monkeypatch.undo()
    built = build_functions(ctrl.ocp)
    assert missing_solvers(ctrl.ocp) == []
    for name, res in built.items():
        fn = ctrl.ocp.solver_specs()[name][0]
        assert codegen.is_cached(fn, options=res_options())
        found = codegen.lookup(fn, options=res_options())
        assert found is not None and found.key == res.key and found.reused
    gen = NMPC(PLATFORM, TASKS["A"].problem(), NMPCConfig(**SMALL, codegen=True),
               ocp=ctrl.ocp, functions={n: r.function for n, r in built.items()})
    assert gen.config.codegen is True and set(gen.functions) == set(built)


def res_options() -> codegen.CompileOptions:
    return codegen.CompileOptions(flags=FLAGS)
