"""The NMPC's real-time mode on the structured QP: its settings, generated against
in-memory on recorded steps, and the rescue when a QP fails.

Compile time is kept small as in tests/ocp/test_nmpc_codegen.py: a short horizon at -O0, one
cache for the module ($VERENIKI_CACHE_DIR when set, else a temporary directory).
"""

import os

import numpy as np
import pytest

import codegen
import ocp.nmpc.codegen as nc
from model import Platform
from ocp.nmpc import NMPCConfig, build_nmpc
from ocp.nmpc.codegen import build_solvers, solver_compile_options
from ocp.nmpc.config import RTI_ITERATIONS
from ocp.nmpc.rti import qp_plugin
from sim import TASKS, simulate
from sim.cli.commands import _solvers_text

PLATFORM = Platform()
SMALL = {"horizon": 8, "compile_flags": ("-O0",)}


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """Skip without a C compiler (printing why); one cache for the module: $VERENIKI_CACHE_DIR
    when set (CI), else a temporary one."""
    if not codegen.have_compiler():
        reason = f"no working C compiler (CC={os.environ.get('CC', '<unset>')!r})"
        print(f"SKIP: {reason}")
        pytest.skip(reason)
    mp = pytest.MonkeyPatch()
    mp.setenv("VERENIKI_CACHE_DIR", os.environ.get("VERENIKI_CACHE_DIR")
              or str(tmp_path_factory.mktemp("vereniki-cache")))
    yield
    mp.undo()


def controller(**settings):
    return build_nmpc(PLATFORM, TASKS["A"].problem(), NMPCConfig(**{**SMALL, **settings}))


def through_solve(ctrl):
    """``ctrl`` with its prepared real-time QP solved by ``ctrl.ocp.solve("sqp", ...)`` from
    the prepared guess (its ``z_0`` the measured state), so that a spy on ``ocp.solve`` sees
    every real-time QP of a step: the rescue logic's tests."""
    def feedback_qp(x0, d_hat, prep):
        w0 = prep.w0.copy()
        w0[:12] = np.asarray(x0, float) / ctrl.ocp.x_scale
        return ctrl.ocp.solve("sqp", x0, ctrl.eta_ref, d_hat, w0, prep.lam_x, prep.lam_g)

    ctrl._feedback_qp = feedback_qp
    return ctrl


# --- settings -----------------------------------------------------------------------------------
def test_mode_rti_sets_the_real_time_iteration_on_hpipm_with_the_converged_rescue():
    cfg = NMPCConfig(mode="rti", codegen=False)
    assert (cfg.solver, cfg.qp_solver, cfg.real_time_iterations, cfg.cold_start_solver) == \
        ("sqp", "hpipm", RTI_ITERATIONS, "fatrop")
    assert cfg.solver_plan() == {"sqp": {}, "fatrop": {"max_iter": cfg.cold_start_max_iter}}
    assert NMPCConfig(mode="rti", cold_start_solver="ipopt").cold_start_solver == "ipopt"
    # in memory, where CasADi cannot set square_root_alg=0, the QP is qrqp's
    assert qp_plugin(cfg) == "qrqp"
    assert qp_plugin(NMPCConfig(mode="rti", codegen=True)) == "hpipm"
    assert qp_plugin(NMPCConfig(mode="rti", codegen=False, hpipm_square_root_alg=1)) == "hpipm"
    default = NMPCConfig()
    assert (default.mode, default.solver, default.qp_solver) == ("rti", "sqp", "hpipm")
    conv = NMPCConfig(mode="converged")
    assert (conv.solver, conv.qp_solver, conv.real_time_iterations) == ("fatrop", "qrqp", 0)


@pytest.mark.parametrize("kwargs", [{"solver": "ipopt"}, {"solver": "fatrop"},
                                    {"solver": "sqp"}, {"qp_solver": "qrqp"}])
def test_a_converged_solver_without_the_mode_is_refused_not_replaced(kwargs):
    (key, value), = kwargs.items()
    with pytest.raises(ValueError, match=f"{key}='{value}'.*mode=converged"):
        NMPCConfig(**kwargs)
    assert getattr(NMPCConfig(mode="converged", **kwargs), key) == value
    if value != "sqp":
        with pytest.raises(ValueError, match=f"{key}='{value}'"):
            NMPCConfig(mode="rti", **kwargs)
    # with the mode named, the real-time mode's own solvers may be named too
    assert NMPCConfig(mode="rti", solver="sqp", qp_solver="hpipm").qp_solver == "hpipm"
    cfg = NMPCConfig(mode="rti")
    assert NMPCConfig(**cfg.to_dict()) == cfg                # a run record's settings rebuild


@pytest.mark.parametrize("kwargs,field", [
    ({"mode": "fast"}, "mode"), ({"mode": "converged", "qp_solver": "osqp"}, "qp_solver"),
    ({"hpipm_mode": "fastest"}, "hpipm_mode"), ({"hpipm_square_root_alg": 2},
                                                "hpipm_square_root_alg"),
    ({"mode": "rti", "cold_start_solver": "sqp"}, "cold_start_solver"),
    ({"mode": "rti", "real_time_iterations": 11}, "real_time_iterations"),
    ({"rti_accept_violation": 0.0}, "rti_accept_violation"),
    ({"rti_last_violation": -0.01}, "rti_last_violation")])
def test_bad_settings_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        NMPCConfig(**kwargs)


def test_hpipm_arg_goes_only_to_the_sqp_solver_on_hpipm():
    cfg = NMPCConfig(mode="rti", codegen=True)
    assert dict(solver_compile_options(cfg, "sqp").hpipm_arg) == {"square_root_alg": 0}
    assert solver_compile_options(cfg, "fatrop").hpipm_arg == ()
    # the in-memory real-time QP is qrqp's (rti.qp_plugin): its Functions have no hpipm to fix
    assert solver_compile_options(NMPCConfig(mode="rti", codegen=False), "sqp").hpipm_arg == ()
    assert solver_compile_options(NMPCConfig(mode="converged", codegen=False), "sqp").hpipm_arg == ()


def test_host_blas_goes_only_to_the_hpipm_solvers_and_auto_finds_this_cpus_build(tmp_path,
                                                                                  monkeypatch):
    (tmp_path / "manifest.json").write_text('{"target": "HASWELL", "libraries": []}')
    cfg = NMPCConfig(mode="rti", codegen=True, host_blas=str(tmp_path))
    assert solver_compile_options(cfg, "sqp").host_blas == str(tmp_path)
    assert solver_compile_options(cfg, "rti_feedback").host_blas == str(tmp_path)
    for other in ("fatrop", "rti_prepare"):
        assert solver_compile_options(cfg, other).host_blas == ""
    assert solver_compile_options(NMPCConfig(mode="rti", codegen=True), "sqp").host_blas == ""
    auto = NMPCConfig(mode="rti", codegen=True, host_blas="auto")
    monkeypatch.setattr(nc.hostblas, "find", lambda: None)
    assert solver_compile_options(auto, "sqp").host_blas == ""          # none: the wheel's
    monkeypatch.setattr(nc.hostblas, "find", lambda: tmp_path)
    assert solver_compile_options(auto, "sqp").host_blas == str(tmp_path)


@pytest.mark.parametrize("value", ["/no/such/build", 3, None])
def test_host_blas_must_name_a_host_build(value, tmp_path):
    with pytest.raises(ValueError, match="host_blas=.*is not allowed"):
        NMPCConfig(host_blas=value)
    with pytest.raises(ValueError, match="host_blas=.*is not allowed"):
        NMPCConfig(host_blas=str(tmp_path))              # a directory without a manifest


def test_host_blas_auto_without_a_build_runs_on_the_wheels_libraries_and_says_so(generated,
                                                                                   monkeypatch):
    monkeypatch.setattr(nc.hostblas, "find", lambda: None)
    ctrl = controller(mode="rti", codegen=True, host_blas="auto")
    assert "no host build for this CPU" in ctrl.codegen_status
    assert b"libhpipm_vereniki_" not in ctrl.codegen_builds["rti_feedback"].so_path.read_bytes()


def test_the_run_record_names_the_solvers_and_libraries_that_ran(generated, monkeypatch):
    monkeypatch.setattr(nc.hostblas, "find", lambda: None)
    ctrl = controller(mode="rti", codegen=True, host_blas="auto")
    res = simulate("A", ctrl, t_final=2.0, seed=0)
    said = res.config["controller_solvers"]
    assert said == ctrl.codegen_status
    for name, build in ctrl.codegen_builds.items():     # each build by its content key
        assert f"{name} {build.key[:16]}" in said
    assert "no host build for this CPU" in said
    # the command line prints it without the keys
    text = _solvers_text(said)
    assert not any(build.key[:16] in text for build in ctrl.codegen_builds.values())
    assert all(name in text for name in ctrl.codegen_builds) and "host_blas=auto" in text
    # a controller that reports no solvers gets no such key
    assert "controller_solvers" not in simulate("A", "mbpid", t_final=2.0).config


def test_host_blas_auto_links_the_host_build_and_keeps_the_closed_loop(generated):
    if nc.hostblas.find() is None:
        reason = "no host build of BLASFEO/HPIPM for this CPU (benchmarks/host_blas.py)"
        print(f"SKIP: {reason}")
        pytest.skip(reason)
    wheel = controller(mode="rti", codegen=True)
    host = controller(mode="rti", codegen=True, host_blas="auto")
    for name in ("sqp", "rti_feedback"):
        assert b"libhpipm_vereniki_" in host.codegen_builds[name].so_path.read_bytes()
        assert b"libhpipm_vereniki_" not in wheel.codegen_builds[name].so_path.read_bytes()
    assert "hpipm on the host build" in host.codegen_status
    assert "host build" not in wheel.codegen_status
    a = simulate("A", wheel, t_final=20.0, seed=0)
    b = simulate("A", host, t_final=20.0, seed=0)
    # the same QPs to hpipm's rounding: the closed loops stay together (measured: thrust
    # commands within 1e-9 N, positions within 1e-12 m over 20 s)
    assert set(b.reasons) <= {"real_time", "solved"}
    np.testing.assert_allclose(b.u[:, 0:3], a.u[:, 0:3], rtol=0, atol=1e-3)
    np.testing.assert_allclose(b.x[:, 0:3], a.x[:, 0:3], rtol=0, atol=1e-6)


# --- generated against in-memory ------------------------------------------------------------
def _recorded_steps(ctrl, t_final=12.0):
    """The inputs of the real-time steps of a short closed loop (in memory)."""
    calls = []
    real = ctrl.ocp.solve

    def spy(solver, x0, eta_ref, d_hat, w0, lam_x0=None, lam_g0=None, **kw):
        if solver == "sqp" and not kw:
            calls.append((np.array(x0), np.array(eta_ref), np.array(d_hat), np.array(w0),
                          np.array(lam_x0), np.array(lam_g0), ctrl.ocp.pose_weights.copy()))
        return real(solver, x0, eta_ref, d_hat, w0, lam_x0, lam_g0, **kw)

    ctrl.ocp.solve = spy
    simulate("A", through_solve(ctrl), t_final=t_final, seed=0)
    return calls


def test_generated_structured_qp_equals_in_memory_on_recorded_steps(generated):
    # hpipm as CasADi runs it in memory (square-root Riccati, CasADi's own options), on the
    # convex QPs of the Gauss-Newton Hessian, which it solves: the generated C, with the
    # codegen fix-up, must give the same steps
    same = {"mode": "rti", "hpipm_square_root_alg": 1, "hessian": "gauss-newton"}
    mem = controller(codegen=False, **same)
    steps = _recorded_steps(mem)
    fn, _ = mem.solver_specs()["sqp"]
    gen = build_solvers(mem, ["sqp"])["sqp"].function
    compared = 0
    for args in steps:
        try:
            a = fn(*args)
        except RuntimeError:          # hpipm did not solve this QP (raises in both)
            with pytest.raises(RuntimeError):
                gen(*args)
            continue
        b = gen(*args)
        for name, x, y in zip(fn.name_out(), a, b, strict=True):
            x, y = np.asarray(x, float), np.asarray(y, float)
            if name == "kkt_inf":
                continue
            np.testing.assert_allclose(y, x, rtol=1e-10, atol=1e-8, err_msg=name)
        compared += 1
    # hpipm solves most of them (measured 12 of 12): at least half, and enough to compare
    assert compared >= len(steps) // 2 and compared >= 3, (compared, len(steps))


# --- the rescue -------------------------------------------------------------------------------
def test_a_failed_qp_is_rescued_by_the_converged_solver_and_the_command_stays_in_bounds():
    ctrl = controller(mode="rti", codegen=False)
    real = ctrl.ocp.solve
    steps, failed = {}, []

    def failing(solver, x0, *args, **kw):
        # every real-time QP of every other step fails (the retry without multipliers too)
        k = steps.setdefault(np.asarray(x0).tobytes(), len(steps))
        if solver == "sqp" and not kw and k % 2 == 1:
            failed.append(k)
            raise RuntimeError("Error in Function::call for 'nmpc_ocp_sqp': Evaluation failed")
        return real(solver, x0, *args, **kw)

    ctrl.ocp.solve = failing
    res = simulate("A", through_solve(ctrl), t_final=20.0, seed=0)
    # every other real-time step fails (measured 10 steps), each tried twice
    assert len(set(failed)) >= 5 and len(failed) == 2 * len(set(failed))
    p = PLATFORM.params
    J = res.u[:-1, 0:3]
    # the paper's bounds, to round-off (measured within 1e-16 rad)
    assert np.all(J >= p.J_min - 1e-9) and np.all(J <= p.J_max + 1e-9)
    dphi = res.u[:-1, 3:6] - res.x[:-1, 9:12]       # the command against the jet's angle
    assert np.all(np.abs(dphi) <= p.phi_rate_max * p.tau_phi + 1e-6)
    # every step was solved: the failed real-time iterations by the rescue
    assert all(r in ("solved", "real_time") for r in res.reasons), set(res.reasons)
    assert "solved" in res.reasons[1:]


def test_a_failed_qp_is_tried_again_without_the_multipliers():
    ctrl = controller(mode="rti", codegen=False)
    real = ctrl.ocp.solve
    calls = []

    def failing(solver, x0, eta_ref, d_hat, w0, lam_x0=None, lam_g0=None, **kw):
        rti = solver == "sqp" and not kw
        if rti:
            calls.append(lam_g0 is None or not np.any(lam_g0))
            if not calls[-1]:         # the warm step (with multipliers) fails
                raise RuntimeError("Evaluation failed")
        return real(solver, x0, eta_ref, d_hat, w0, lam_x0, lam_g0, **kw)

    ctrl.ocp.solve = failing
    res = simulate("A", through_solve(ctrl), t_final=10.0, seed=0)
    # each failed step (measured 10: every warm one) was tried once more with zero
    # multipliers, and that plan applied
    assert calls.count(False) >= 5 and all(calls[i + 1] for i, c in enumerate(calls[:-1])
                                           if not c)
    assert set(res.reasons[1:]) == {"real_time"}


def test_when_the_rescue_fails_too_the_step_falls_back_to_the_shifted_plan():
    ctrl = controller(mode="rti", codegen=False)
    real = ctrl.ocp.solve
    state = {"k": 0}

    def failing(solver, *args, **kw):
        state["k"] += 1
        if state["k"] > 3:
            raise RuntimeError("Evaluation failed")
        return real(solver, *args, **kw)

    ctrl.ocp.solve = failing
    res = simulate("A", through_solve(ctrl), t_final=8.0, seed=0)
    p = PLATFORM.params
    assert np.all(res.u[:, 0:3] >= p.J_min - 1e-9) and np.all(res.u[:, 0:3] <= p.J_max + 1e-9)
    assert any("exception" in r for r in res.reasons)


def test_a_rescue_that_fails_from_the_shifted_guess_is_tried_again_from_the_cold_one():
    ctrl = controller(mode="rti", codegen=False)
    real = ctrl.ocp.solve
    starts = []

    def failing(solver, x0, eta_ref, d_hat, w0, *args, **kw):
        if solver == "sqp" and not kw:                  # every real-time QP fails
            raise RuntimeError("Evaluation failed")
        if solver == "fatrop":
            starts.append(np.array_equal(w0, ctrl.ocp.initial_guess(x0)))
            if not starts[-1]:                          # and the rescue from the shifted guess
                raise RuntimeError("Evaluation failed")
        return real(solver, x0, eta_ref, d_hat, w0, *args, **kw)

    ctrl.ocp.solve = failing
    feedback, infos = ctrl.feedback, []

    def recorded(t, m):
        u, info = feedback(t, m)
        infos.append(info)
        return u, info

    ctrl.feedback = recorded
    res = simulate("A", through_solve(ctrl), t_final=5.0, seed=0)
    # the first step from the cold guess, then per step the shifted guess and the cold one
    assert starts[0] and len(starts) == 1 + 2 * (len(res.reasons) - 1), starts
    assert starts[1::2] == [False] * (len(starts) // 2) and all(starts[2::2])
    assert set(res.reasons) == {"solved"}
    last = infos[-1]["attempts"]
    assert [a["solver"] for a in last] == ["sqp", "fatrop", "fatrop"]
    assert last[1]["status"] == "exception" and "start" not in last[1]
    assert last[2]["status"] == "solved" and last[2]["start"] == "cold guess"


# --- further iterations while the plan violates the constraints ---------------------------------
@pytest.mark.parametrize("iterations", [1, 3])
def test_a_violating_plan_gets_further_sqp_steps_from_the_last_then_the_rescue(iterations):
    ctrl = controller(mode="rti", codegen=False, real_time_iterations=iterations,
                      rti_accept_violation=1e-300,       # nothing is ever feasible enough
                      rti_last_violation=1e-300)
    real = ctrl.ocp.solve
    calls = []

    def spy(solver, x0, eta_ref, d_hat, w0, lam_x0=None, lam_g0=None, **kw):
        out = real(solver, x0, eta_ref, d_hat, w0, lam_x0, lam_g0, **kw)
        calls.append((solver if not kw else "rescue", np.array(w0), out["w"].copy()))
        return out

    ctrl.ocp.solve = spy
    res = simulate("A", through_solve(ctrl), t_final=6.0, seed=0)
    kinds = [c[0] for c in calls]
    # the first step is the rescue's; then per step `iterations` SQP steps and the rescue
    assert kinds == ["rescue"] + (["sqp"] * iterations + ["rescue"]) * (len(res.t) - 1)
    for (k1, _, w_out), (k2, w_in, _) in zip(calls, calls[1:], strict=False):
        if k1 == k2 == "sqp":                 # each further step starts from the last one
            np.testing.assert_array_equal(w_in, w_out)
    assert all(r == "solved" for r in res.reasons)


def solves_of(ctrl) -> tuple[list, object]:
    """A 6 s Task A run of ``ctrl`` (:func:`through_solve`) and the solves it made in order:
    ``"sqp"`` for a real-time step, ``"rescue"`` for a converged solve (it has overrides)."""
    real, kinds = ctrl.ocp.solve, []

    def spy(solver, *args, **kw):
        kinds.append(solver if not kw else "rescue")
        return real(solver, *args, **kw)

    ctrl.ocp.solve = spy
    return kinds, simulate("A", through_solve(ctrl), t_final=6.0, seed=0)


@pytest.mark.parametrize("iterations", [1, 3])
def test_a_last_iterate_within_its_violation_is_applied_but_not_twice_in_a_row(iterations):
    kinds, res = solves_of(controller(mode="rti", codegen=False, real_time_iterations=iterations,
                                      rti_accept_violation=1e-300, rti_last_violation=1e9))
    # every step takes all its SQP steps (none is within 1e-300) and applies the last one,
    # but not twice in a row: the step after one is rescued
    steps = len(res.t) - 1
    assert steps >= 4
    expected = ["rescue"]
    for k in range(1, steps + 1):
        expected += ["sqp"] * iterations + ([] if k % 2 else ["rescue"])
    assert kinds == expected
    assert res.reasons[1:] == ["real_time_last" if k % 2 else "solved"
                               for k in range(1, steps + 1)]
    assert res.metrics["controller_failures"] == 0


def test_a_plan_within_the_violation_needs_one_sqp_step():
    kinds, res = solves_of(controller(mode="rti", codegen=False, rti_accept_violation=1e9))
    assert kinds == ["rescue"] + ["sqp"] * (len(res.t) - 1)
    assert set(res.reasons[1:]) == {"real_time"}


# --- the loaded solvers are reused within a process ---------------------------------------------
def test_a_second_nmpc_of_the_same_config_reuses_the_loaded_solvers(generated, monkeypatch,
                                                                     tmp_path):
    first = controller(mode="rti", codegen=True)
    assert first.config.codegen, first.codegen_status
    built = []
    real = nc.build_functions
    monkeypatch.setattr(nc, "build_functions", lambda *a, **k: built.append(1) or real(*a, **k))
    again = controller(mode="rti", codegen=True)
    assert built == [] and again.functions["sqp"] is first.functions["sqp"]
    assert again.codegen_status == first.codegen_status
    controller(mode="rti", codegen=True, rti_accept_violation=0.5)   # another config: built
    assert built == [1]
    monkeypatch.setenv("VERENIKI_CACHE_DIR", str(tmp_path))   # another cache: built there
    controller(mode="rti", codegen=True)
    assert built == [1, 1]


# --- preparation and feedback -----------------------------------------------------------------
class Unprepared:
    """``ctrl`` without its ``prepare``: the closed loop calls ``step`` alone."""

    def __init__(self, ctrl):
        self._c = ctrl
        self.name, self.dt, self.config = ctrl.name, ctrl.dt, ctrl.config

    def reset(self, t0, m):
        self._c.reset(t0, m)

    def step(self, t, m):
        return self._c.step(t, m)

    def safe_command(self, m=None):
        return self._c.safe_command(m)


def _split_against_unsplit(**settings):
    prepared = simulate("A", controller(mode="rti", **settings), t_final=25.0, seed=0)
    unsplit = controller(mode="rti", **settings)
    calls = []
    real = unsplit.prepare
    unsplit.prepare = lambda: calls.append(1) or real()
    alone = simulate("A", Unprepared(unsplit), t_final=25.0, seed=0)
    # the loop prepared every step after the first itself; alone, each step prepared inside
    assert len(calls) == len(alone.t)
    np.testing.assert_array_equal(prepared.u, alone.u)
    np.testing.assert_array_equal(prepared.x, alone.x)
    assert prepared.reasons == alone.reasons and prepared.status == alone.status
    assert set(prepared.reasons[1:]) <= {"real_time", "solved"}
    ft, pt = prepared.extra["feedback_time_s"], prepared.extra["prepare_time_s"]
    assert np.all(ft > 0) and np.all(pt >= 0)
    np.testing.assert_allclose(prepared.solve_time_s, ft + pt)
    assert prepared.metrics["feedback_time_p99_ms"] >= prepared.metrics["feedback_time_p50_ms"]
    return prepared


def test_the_split_step_gives_the_unsplit_commands_bit_for_bit_in_memory():
    res = _split_against_unsplit(codegen=False)
    assert "real_time" in res.reasons


def test_the_split_step_gives_the_unsplit_commands_bit_for_bit_generated(generated):
    res = _split_against_unsplit(codegen=True)
    assert "real_time" in res.reasons


def test_the_feedback_uses_the_prepared_qp_and_a_stale_preparation_is_made_again():
    ctrl = controller(mode="rti", codegen=False)
    m = simulate_measurements(ctrl, 4)
    ctrl.reset(0.0, m[0])
    ctrl.step(0.0, m[0])
    fed = []
    real = ctrl._feedback_qp
    ctrl._feedback_qp = lambda x0, d, prep: fed.append(prep) or real(x0, d, prep)
    ctrl.prepare()
    prepared = ctrl._prepared
    assert prepared.qp is not None and not np.any(np.isnan(prepared.qp))   # free: +-inf
    # the guess's initial state is the plan's prediction, not a measurement
    np.testing.assert_array_equal(prepared.w0[:12], ctrl._warm.w[18:30])
    _, info = ctrl.step(1.0, m[1])
    assert fed == [prepared] and info["prepare_time_s"] == prepared.time_s
    ctrl.prepare()
    ctrl.safe_command(m[2])           # a guard's safe command in between: stale
    stale = ctrl._prepared
    ctrl.step(3.0, m[3])
    assert fed[-1] is not stale and fed[-1].token[0] == stale.token[0] + 1


def simulate_measurements(ctrl, n):
    """``n`` measurements of a short closed loop of another such controller."""
    seen = []
    other = Unprepared(controller(mode="rti", codegen=False))
    real = other.step
    other.step = lambda t, m: seen.append(m) or real(t, m)
    simulate("A", other, t_final=float(n - 1), seed=0)
    return seen


def _moved_plans(scale: float, **settings):
    """The first plans of a feedback prepared at the predicted disturbance ``d0`` and updated to
    ``d1 = d0 + scale [8 N, -5 N, 200 N m]`` (a measurement update's size at scale 1): prepared
    at ``d1`` (exact), at ``d0`` and not moved (stale), at ``d0`` and moved to ``d1``."""
    ctrl = controller(mode="rti", codegen=False, **settings)
    m = simulate_measurements(ctrl, 3)
    ctrl.reset(0.0, m[0])
    ctrl.step(0.0, m[0])
    ctrl.step(1.0, m[1])
    ocp, prep_fn = ctrl.ocp, ctrl._phase_function("rti_prepare")
    fb = ctrl._phase_function("rti_feedback")
    ctrl.prepare()
    p = ctrl._prepared
    x0 = np.asarray(m[2].x, float)
    d0 = p.d_hat
    d1 = d0 + scale * np.array([8.0, -5.0, 200.0])

    def plan(d_prep, d_new):
        J = ocp._target_num(ctrl.eta_ref, d_prep)
        qp = prep_fn(ctrl.eta_ref, d_prep, J, p.w0, p.lam_g, ocp.pose_weights)
        out = fb(x0, d_prep, d_new, ctrl.eta_ref, ocp.pose_weights, J, qp, p.w0, p.lam_x,
                 p.lam_g)
        return np.asarray(out[3])                       # u_plan

    exact, stale, moved = plan(d1, d1), plan(d0, d0), plan(d0, d1)
    return np.max(np.abs(moved - exact)), np.max(np.abs(stale - exact))


def test_the_feedback_moves_the_prepared_qp_with_the_updated_disturbance_to_first_order():
    # without the travel term the plan moves with the disturbance at first order, and the move
    # takes that part: far closer to the QP prepared at the update than the unmoved one
    # (measured 2.5 orders of magnitude)
    moved, stale = _moved_plans(1.0, w_travel=0.0)
    assert moved < 0.05 * stale


def test_the_moved_feedback_errs_at_second_order_with_the_travel_term():
    # the default's travel term holds the loaded angles (its rounded kink), so the plan hardly
    # moves at first order and the unmoved plan's error is mostly second order; the moved plan
    # is still the closer one and its error shrinks with the square of the change (measured
    # 96 times smaller at a tenth of it; a first-order error would shrink 10 times)
    moved, stale = _moved_plans(1.0)
    moved_small, _ = _moved_plans(0.1)
    assert moved < 0.5 * stale
    assert moved_small < moved / 30.0
