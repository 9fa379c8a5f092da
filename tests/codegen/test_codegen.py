"""Tests of codegen/: generated C against in-memory CasADi, and the content-addressed cache.

Every test runs against a temporary cache (``VERENIKI_CACHE_DIR`` is set per test), never the
user's. Tests that need a C compiler skip, with the reason, only when none is available.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import codegen
from codegen import builder, toolchain

# ---------------------------------------------------------------------------------------------
# fixtures


@pytest.fixture(autouse=True)
def tmp_cache(tmp_path, monkeypatch) -> Path:
    """Point the cache at a fresh directory for every test."""
    root = tmp_path / "cache"
    monkeypatch.setenv("VERENIKI_CACHE_DIR", str(root))
    return root


@pytest.fixture
def cc():
    """Skip (printing why) when there is no usable C compiler."""
    if not codegen.have_compiler():
        reason = (
            f"no C compiler able to build a shared library "
            f"(CC={os.environ.get('CC', '<unset>')!r}, tried {codegen.CompileOptions().compiler!r})"
        )
        print(reason)
        pytest.skip(reason)


@pytest.fixture
def compiler_calls(monkeypatch) -> list:
    """Record every compiler invocation made through the codegen hook."""
    calls: list = []
    real = toolchain.run_compiler

    def counting(cmd, *, cwd):
        calls.append(list(cmd))
        return real(cmd, cwd=cwd)

    monkeypatch.setattr(toolchain, "run_compiler", counting)
    return calls


# ---------------------------------------------------------------------------------------------
# tiny Functions


def rosenbrock_grad() -> ca.Function:
    x = ca.SX.sym("x", 2)
    f = (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2
    return ca.Function(
        "rosen_grad", [x], [ca.gradient(f, x), f], ["x"], ["g", "f"]
    )


SQP_OPTS = {
    "qpsol": "qrqp",
    "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
    "print_iteration": False,
    "print_header": False,
    "print_status": False,
    "print_time": False,
}


def tiny_nlp() -> dict:
    """min (w0 - p0)^2 + (w1 - p1)^2 + (w0 w1)^2   s.t.  w0^2 + w1 <= 2, bounds on w."""
    w = ca.SX.sym("w", 2)
    p = ca.SX.sym("p", 2)
    f = (w[0] - p[0]) ** 2 + (w[1] - p[1]) ** 2 + (w[0] * w[1]) ** 2
    return {"x": w, "p": p, "f": f, "g": w[0] ** 2 + w[1]}


def sqp_solver(name: str = "tiny_sqp", **extra) -> ca.Function:
    return ca.nlpsol(name, "sqpmethod", tiny_nlp(), {**SQP_OPTS, **extra})


def wrap_solver(solver: ca.Function, name: str) -> ca.Function:
    """MX wrapper with the inputs an NMPC would pass: x0, p, lbx, ubx."""
    x0 = ca.MX.sym("x0", 2)
    p = ca.MX.sym("p", 2)
    lbx = ca.MX.sym("lbx", 2)
    ubx = ca.MX.sym("ubx", 2)
    sol = solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=-ca.inf, ubg=2)
    return ca.Function(
        name,
        [x0, p, lbx, ubx],
        [sol["x"], sol["f"], sol["lam_x"], sol["lam_g"]],
        ["x0", "p", "lbx", "ubx"],
        ["x", "f", "lam_x", "lam_g"],
    )


def tiny_ocp(N: int = 3):
    """Double-integrator multiple shooting in MX with an SX stage Function (fatrop layout).

    The constraint vector starts with the gap x1 - F(x0, u0), then the stage-0 path
    constraints (initial state, input bound), then the next gap, ...
    """
    dt = 0.2
    xs = ca.SX.sym("x", 2)
    us = ca.SX.sym("u", 1)
    F = ca.Function("F", [xs, us], [ca.vertcat(xs[0] + dt * xs[1], xs[1] + dt * us[0])])
    X = [ca.MX.sym(f"X{k}", 2) for k in range(N + 1)]
    U = [ca.MX.sym(f"U{k}", 1) for k in range(N)]
    P = ca.MX.sym("p", 2)
    w, g, eq, lbg, ubg = [], [], [], [], []
    J = 0
    for k in range(N):
        w += [X[k], U[k]]
        g.append(X[k + 1] - F(X[k], U[k]))
        eq += [True] * 2
        lbg += [0, 0]
        ubg += [0, 0]
        if k == 0:
            g.append(X[0] - P)
            eq += [True] * 2
            lbg += [0, 0]
            ubg += [0, 0]
        g.append(U[k])
        eq += [False]
        lbg += [-1]
        ubg += [1]
        J += ca.sumsqr(X[k]) + 0.1 * ca.sumsqr(U[k])
    w.append(X[N])
    J += 10 * ca.sumsqr(X[N])
    nlp = {"x": ca.vertcat(*w), "p": P, "f": J, "g": ca.vertcat(*g)}
    nw = nlp["x"].numel()
    args = {
        "x0": np.zeros(nw),
        "lbx": -np.inf * np.ones(nw),
        "ubx": np.inf * np.ones(nw),
        "lbg": np.array(lbg, dtype=float),
        "ubg": np.array(ubg, dtype=float),
    }
    return nlp, eq, args


def max_abs_diff(a: dict, b: dict) -> float:
    return max(float(np.max(np.abs(a[k].full() - b[k].full()), initial=0.0)) for k in a)


def assert_same_signature(f: ca.Function, g: ca.Function) -> None:
    assert f.name() == g.name()
    assert f.name_in() == g.name_in()
    assert f.name_out() == g.name_out()
    for i in range(f.n_in()):
        assert f.size_in(i) == g.size_in(i)
    for i in range(f.n_out()):
        assert f.size_out(i) == g.size_out(i)


def entry_dirs(root: Path) -> list[Path]:
    d = root / "codegen"
    return sorted(p for p in d.iterdir() if not p.name.startswith(".")) if d.is_dir() else []


def leftovers(root: Path) -> list[Path]:
    d = root / "codegen"
    # the key locks (.lock-*, empty files) stay by design; build or trash directories must not
    return sorted(p for p in d.iterdir() if p.name.startswith(".")
                  and not p.name.startswith(".lock-")) if d.is_dir() else []


# ---------------------------------------------------------------------------------------------
# generated C == in-memory


def test_sx_function_matches_in_memory(cc, tmp_cache):
    fn = rosenbrock_grad()
    res = codegen.build(fn)
    assert_same_signature(fn, res.function)
    assert res.so_path.is_file() and res.c_path.is_file()
    assert res.c_size_bytes == res.c_path.stat().st_size > 0
    assert res.path.parent == tmp_cache / "codegen"
    assert res.path.name == res.key[:16] and len(res.key) == 64
    rng = np.random.default_rng(0)
    for x in rng.uniform(-2, 2, size=(20, 2)):
        ref = fn(x)
        out = res.function(x)
        for r, o in zip(ref, out, strict=True):
            assert np.max(np.abs(r.full() - o.full())) <= 1e-8


def test_sqpmethod_qrqp_matches_in_memory(cc):
    fn = wrap_solver(sqp_solver(), "tiny_sqp_wrap")
    res = codegen.build(fn, solver_options=SQP_OPTS)
    assert_same_signature(fn, res.function)
    cases = [
        ([0, 0], [0.5, 0.5], [-1, -1], [1, 1]),
        ([0, 0], [3.0, -0.5], [-1, -1], [1, 1]),  # w0 at its upper bound
        ([0.2, 0.1], [1.0, 3.0], [-2, -2], [2, 2]),  # nonlinear constraint active
    ]
    some_active = False
    for x0, p, lbx, ubx in cases:
        args = {"x0": x0, "p": p, "lbx": lbx, "ubx": ubx}
        ref = fn(**args)
        out = res.function(**args)
        assert max_abs_diff(ref, out) <= 1e-8
        some_active |= bool(np.any(np.abs(ref["lam_x"].full()) > 1e-6))
    assert some_active, "test problem should exercise an active bound"
    # The generated solver has no statistics (probe finding).
    assert res.function.stats() == {}
    # The self-contained solver needs no wheel library.
    manifest = json.loads((res.path / "manifest.json").read_text())
    assert not any(a.startswith("-l") and a != "-lm" for a in manifest["command"])


def test_fatrop_matches_in_memory(cc):
    if not ca.has_nlpsol("fatrop"):
        pytest.skip("this CasADi build has no fatrop plugin")
    nlp, eq, args = tiny_ocp()
    opts = {"structure_detection": "auto", "equality": eq, "print_time": False,
            "fatrop": {"print_level": 0}}
    fn = ca.nlpsol("tiny_fatrop", "fatrop", nlp, opts)
    res = codegen.build(fn, solver_options=opts)
    assert_same_signature(fn, res.function)
    manifest = json.loads((res.path / "manifest.json").read_text())
    assert "-lfatrop" in manifest["command"] and "-lblasfeo" in manifest["command"]
    for p in ([1.0, 0.0], [-0.5, 2.0]):
        ref = fn(p=p, **args)
        assert fn.stats()["success"]
        out = res.function(p=p, **args)
        assert max_abs_diff(ref, out) <= 1e-8


def test_fatrop_without_wheel_libs_fails_with_hint(cc):
    if not ca.has_nlpsol("fatrop"):
        pytest.skip("this CasADi build has no fatrop plugin")
    nlp, eq, _ = tiny_ocp(N=2)
    fn = ca.nlpsol("tiny_fatrop_nolib", "fatrop", nlp,
                   {"structure_detection": "auto", "equality": eq, "print_time": False})
    with pytest.raises(codegen.CompilationError, match="link_casadi_libs=True"):
        codegen.build(fn, options=codegen.CompileOptions(link_casadi_libs=False))


def test_ipopt_generates_and_matches(cc):
    # Contrary to the first probe, ipopt supports codegen in CasADi 3.8 (links -lipopt).
    if not ca.has_nlpsol("ipopt"):
        pytest.skip("this CasADi build has no ipopt plugin")
    opts = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}}
    fn = ca.nlpsol("tiny_ipopt", "ipopt", tiny_nlp(), opts)
    res = codegen.build(fn, solver_options=opts)
    args = {"x0": [0, 0], "p": [3.0, -0.5], "lbx": [-1, -1], "ubx": [1, 1], "ubg": 2}
    assert max_abs_diff(fn(**args), res.function(**args)) <= 1e-8


# ---------------------------------------------------------------------------------------------
# cache behaviour


def test_second_build_reuses_without_compiling(cc, compiler_calls, tmp_cache):
    fn = rosenbrock_grad()
    first = codegen.build(fn)
    assert not first.reused and len(compiler_calls) == 1
    second = codegen.build(rosenbrock_grad())  # rebuilt graph, same key
    assert second.reused and len(compiler_calls) == 1
    assert second.key == first.key and second.so_path == first.so_path
    assert second.compile_time_s == pytest.approx(first.compile_time_s)
    assert float(second.function([0.3, 0.4])[1]) == pytest.approx(float(fn([0.3, 0.4])[1]))
    assert len(entry_dirs(tmp_cache)) == 1 and not leftovers(tmp_cache)
    line = codegen.describe(second)
    assert first.key[:16] in line and str(second.path) in line and "reused" in line


def test_lookup_and_is_cached_never_compile(cc, compiler_calls, tmp_path, tmp_cache):
    fn = rosenbrock_grad()
    assert codegen.is_cached(fn) is False and codegen.lookup(fn) is None
    assert not compiler_calls and not entry_dirs(tmp_cache)
    first = codegen.build(fn)
    assert codegen.is_cached(rosenbrock_grad())
    found = codegen.lookup(rosenbrock_grad())
    assert found is not None and found.reused and found.key == first.key
    assert float(found.function([0.3, 0.4])[1]) == pytest.approx(float(fn([0.3, 0.4])[1]))
    assert len(compiler_calls) == 1
    assert not codegen.is_cached(fn, options=codegen.CompileOptions(flags=("-O1",)))
    assert codegen.lookup(fn, cache_dir=tmp_path / "empty") is None
    assert len(compiler_calls) == 1


def test_force_rebuilds(cc, compiler_calls):
    fn = rosenbrock_grad()
    codegen.build(fn)
    res = codegen.build(fn, force=True)
    assert not res.reused and len(compiler_calls) == 2
    assert float(res.function([1, 1])[1]) == 0.0


def test_key_changes_with_flags_and_solver_options(cc, compiler_calls, tmp_cache):
    fn = rosenbrock_grad()
    o1 = codegen.CompileOptions(flags=("-O1",))
    o2 = codegen.CompileOptions(flags=("-O2",))
    assert codegen.cache_key(fn, options=o1) == codegen.cache_key(rosenbrock_grad(), options=o1)
    assert codegen.cache_key(fn, options=o1) != codegen.cache_key(fn, options=o2)
    assert codegen.cache_key(fn, options=o1) != codegen.cache_key(
        fn, options=codegen.CompileOptions(flags=("-O1",), extra_link_flags=())
    )
    # solver_options alone change the key ...
    assert codegen.cache_key(fn, solver_options={"max_iter": 5}) != codegen.cache_key(
        fn, solver_options={"max_iter": 6}
    )
    # ... key order does not ...
    assert codegen.cache_key(fn, solver_options={"a": 1, "b": 2}) == codegen.cache_key(
        fn, solver_options={"b": 2, "a": 1}
    )
    # ... and a solver built with another option serialises differently.
    assert codegen.cache_key(sqp_solver(max_iter=5)) != codegen.cache_key(sqp_solver(max_iter=6))
    assert codegen.cache_key(sqp_solver(max_iter=5)) == codegen.cache_key(sqp_solver(max_iter=5))
    # A changed flag really builds a separate entry.
    a = codegen.build(fn, options=o1)
    b = codegen.build(fn, options=o2)
    assert a.key != b.key and not b.reused and len(compiler_calls) == 2
    assert len(entry_dirs(tmp_cache)) == 2


def corrupt_entry_copy(fn, tmp_path, tmp_cache) -> Path:
    """Build ``fn`` in a side cache and copy its entry into the test cache; return the copy.

    The copy is never loaded by this process. Corrupting a library that the process has
    mapped (the original) would SIGBUS it, which is not the situation under test: a process
    finding a damaged entry left by someone else.
    """
    src = codegen.build(fn, cache_dir=tmp_path / "side")
    dst = tmp_cache / "codegen" / src.path.name
    shutil.copytree(src.path, dst)
    return dst


def test_truncated_so_is_rebuilt(cc, compiler_calls, tmp_path, tmp_cache):
    fn = rosenbrock_grad()
    entry = corrupt_entry_copy(fn, tmp_path, tmp_cache)
    so = entry / "rosen_grad.so"
    size = so.stat().st_size
    with open(so, "r+b") as f:  # dlopen of this would SIGBUS: it must never be loaded
        f.truncate(size // 2)
    again = codegen.build(fn)
    assert again.path == entry
    assert not again.reused and len(compiler_calls) == 2
    assert again.so_path.stat().st_size == size
    assert np.allclose(again.function([0.3, 0.4])[0].full(), fn([0.3, 0.4])[0].full())
    assert len(entry_dirs(tmp_cache)) == 1 and not leftovers(tmp_cache)


def test_unloadable_so_is_rebuilt(cc, compiler_calls, tmp_path, tmp_cache):
    # Hash matches the manifest but the library cannot be loaded -> rebuilt.
    fn = rosenbrock_grad()
    entry = corrupt_entry_copy(fn, tmp_path, tmp_cache)
    so = entry / "rosen_grad.so"
    so.write_bytes(b"this is not an ELF file")
    manifest = json.loads((entry / "manifest.json").read_text())
    manifest["so_sha256"] = codegen.cache.sha256_file(so)
    (entry / "manifest.json").write_text(json.dumps(manifest))
    again = codegen.build(fn)
    assert not again.reused and len(compiler_calls) == 2
    assert float(again.function([1, 1])[1]) == 0.0


def test_corrupt_manifest_is_rebuilt(cc, compiler_calls, tmp_path, tmp_cache):
    fn = rosenbrock_grad()
    entry = corrupt_entry_copy(fn, tmp_path, tmp_cache)
    (entry / "manifest.json").write_text("{ truncated")
    again = codegen.build(fn)
    assert not again.reused and len(compiler_calls) == 2
    assert json.loads((again.path / "manifest.json").read_text())["key"] == again.key


def test_unserialisable_function_is_keyed_by_its_c(cc, compiler_calls, monkeypatch):
    # No plugin at hand fails fn.serialize(); simulate one to exercise the C-source fallback.
    monkeypatch.setattr(builder, "_try_serialize", lambda fn: None)
    fn = rosenbrock_grad()
    first = codegen.build(fn)
    parts = json.loads((first.path / "manifest.json").read_text())["key_parts"]
    assert parts["function"].startswith("c-source:")
    second = codegen.build(fn)
    assert second.reused and len(compiler_calls) == 1
    assert codegen.cache_key(fn) == first.key
    assert float(second.function([1, 1])[1]) == 0.0


def test_stale_build_dirs_are_swept(cc, tmp_cache):
    d = tmp_cache / "codegen"
    d.mkdir(parents=True)
    old, fresh = d / ".tmp-dead-1-abc", d / ".tmp-live-2-def"
    old.mkdir()
    fresh.mkdir()
    os.utime(old, (0, 0))
    codegen.build(rosenbrock_grad())
    assert not old.exists() and fresh.exists()


_CHILD = textwrap.dedent(
    """
    import json, pathlib, sys, time
    import casadi as ca
    import codegen
    from codegen import toolchain

    sync, me, mode = pathlib.Path(sys.argv[1]), sys.argv[2], sys.argv[3]
    calls = []
    real = toolchain.run_compiler
    if mode == "race":
        # Without the key lock (a platform with no flock, or a waiter that timed out): the
        # atomic rename alone must keep the cache consistent.
        import contextlib
        codegen.cache.key_lock = lambda *a, **k: contextlib.nullcontext(False)

    def wait_for(prefix):
        deadline = time.time() + 60
        while len(list(sync.glob(prefix + "-*"))) < 2:
            if time.time() > deadline:
                raise SystemExit("timeout waiting for " + prefix)
            time.sleep(0.01)

    def compile_then_wait(cmd, *, cwd):
        t = real(cmd, cwd=cwd)
        calls.append(1)
        if mode == "race":
            # Neither process installs before both have compiled: the rename race is certain.
            (sync / f"compiled-{me}").touch()
            wait_for("compiled")
        else:
            time.sleep(1.0)     # a slow compile: the other process asks for the key meanwhile
        return t

    toolchain.run_compiler = compile_then_wait
    x = ca.SX.sym("x", 2)
    fn = ca.Function("conc", [x], [ca.sin(x) * x[0]], ["x"], ["y"])
    (sync / f"ready-{me}").touch()
    wait_for("ready")
    res = codegen.build(fn)
    y = res.function([0.5, 2.0]).full().ravel().tolist()
    print(json.dumps({"key": res.key, "path": str(res.path), "reused": res.reused,
                      "calls": len(calls), "y": y}))
    """
)


def _two_builders(mode: str, tmp_path, tmp_cache) -> list[dict]:
    """Two processes building the same key at once (``mode``: "lock" or "race")."""
    sync = tmp_path / "sync"
    sync.mkdir()
    env = dict(os.environ, VERENIKI_CACHE_DIR=str(tmp_cache))
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _CHILD, str(sync), str(i), mode],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        )
        for i in range(2)
    ]
    outs = []
    for p in procs:
        stdout, stderr = p.communicate(timeout=120)
        assert p.returncode == 0, stderr
        outs.append(json.loads(stdout.strip().splitlines()[-1]))
    return outs


def test_concurrent_builds_of_one_key_compile_once(cc, tmp_path, tmp_cache):
    """The key lock: the second process waits for the first's entry instead of compiling."""
    outs = _two_builders("lock", tmp_path, tmp_cache)
    assert sorted(o["calls"] for o in outs) == [0, 1]
    assert sorted(o["reused"] for o in outs) == [False, True]
    _assert_one_valid_entry(outs, tmp_cache)


def test_concurrent_builds_of_one_key_without_the_lock(cc, tmp_path, tmp_cache):
    """Both compile, one rename wins, both load the winner's complete entry."""
    outs = _two_builders("race", tmp_path, tmp_cache)
    assert [o["calls"] for o in outs] == [1, 1]  # both really compiled
    _assert_one_valid_entry(outs, tmp_cache)


def test_a_build_in_progress_is_never_seen_as_an_entry(cc, tmp_cache):
    """While a key is being compiled (lock held, files half-written in .tmp-*) a reader finds
    no entry; it never loads the partial files."""
    fn = rosenbrock_grad()
    key = codegen.cache_key(fn)
    entries = tmp_cache / "codegen"
    with codegen.cache.key_lock(entries, key) as held:
        assert held
        tmp = codegen.cache.new_tmp_dir(entries, key)
        (tmp / f"{fn.name()}.so").write_bytes(b"\x7fELF half")
        (tmp / "manifest.json").write_text("{")
        assert codegen.lookup(fn) is None and not codegen.is_cached(fn)
    res = codegen.build(fn)
    np.testing.assert_allclose(res.function([1.0, 1.0])[0].full().ravel(), [0.0, 0.0],
                               atol=1e-12)


def _assert_one_valid_entry(outs, tmp_cache):
    assert outs[0]["key"] == outs[1]["key"] and outs[0]["path"] == outs[1]["path"]
    expected = (np.sin([0.5, 2.0]) * 0.5).tolist()
    for o in outs:
        assert np.allclose(o["y"], expected, rtol=0, atol=1e-12)
    entries = entry_dirs(tmp_cache)
    assert len(entries) == 1 and not leftovers(tmp_cache)
    assert codegen.cache.read_valid_manifest(entries[0], outs[0]["key"]) is not None
    assert sorted(p.name for p in entries[0].iterdir()) == ["conc.c", "conc.so", "manifest.json"]


def test_link_flags_detected_from_includes():
    on, off = codegen.CompileOptions(), codegen.CompileOptions(link_casadi_libs=False)
    plain = "#include <math.h>\n#include <stdio.h>\n"
    assert toolchain.link_flags_for(plain, on) == ([], [])
    fat = plain + "#include <fatrop/ocp/OCPCInterface.h>\n"
    pre, post = toolchain.link_flags_for(fat, on)
    libdir = codegen.casadi_lib_dir()
    assert pre == [f"-I{libdir / 'include'}"]
    assert post == [f"-L{libdir}", f"-Wl,-rpath,{libdir}", "-lfatrop", "-lblasfeo"]
    assert toolchain.link_flags_for(fat, off) == ([], [])
    assert toolchain.wheel_headers(fat + "#include <foo/bar.h>\n") == (
        ["fatrop/ocp/OCPCInterface.h"], ["foo/bar.h"]
    )


# ---------------------------------------------------------------------------------------------
# errors


def test_bad_flag_raises_compilation_error_with_compiler_message(cc, tmp_cache):
    opts = codegen.CompileOptions(flags=("-O2", "-fno-such-flag-xyz"))
    with pytest.raises(codegen.CompilationError) as err:
        codegen.build(rosenbrock_grad(), options=opts)
    msg = str(err.value)
    assert "-fno-such-flag-xyz" in msg and "command:" in msg
    if "gcc" in codegen.CompileOptions().compiler:
        assert "unrecognized command-line option" in msg  # gcc's own words
    assert entry_dirs(tmp_cache) == [] and leftovers(tmp_cache) == []


def test_unsupported_plugin_raises(cc, compiler_calls, tmp_cache):
    x = ca.SX.sym("x")
    p = ca.SX.sym("p")
    if not ca.has_integrator("cvodes"):
        pytest.skip("this CasADi build has no cvodes plugin")
    integ = ca.integrator("decay", "cvodes", {"x": x, "p": p, "ode": -p * x}, 0, 1)
    xm = ca.MX.sym("x")
    pm = ca.MX.sym("p")
    wrapper = ca.Function("decay_wrap", [xm, pm], [integ(x0=xm, p=pm)["xf"]])
    with pytest.raises(codegen.CodegenUnsupportedError) as err:
        codegen.build(wrapper)
    assert "decay_wrap" in str(err.value) and "CvodesInterface" in str(err.value)
    assert isinstance(err.value, RuntimeError)
    assert compiler_calls == []
    assert entry_dirs(tmp_cache) == [] and leftovers(tmp_cache) == []


def test_missing_compiler():
    opts = codegen.CompileOptions(compiler="no-such-cc-xyz")
    assert codegen.have_compiler(opts) is False
    with pytest.raises(codegen.CompilerNotFoundError, match="no-such-cc-xyz"):
        codegen.build(rosenbrock_grad(), options=opts)


def test_compiler_defaults_to_env_cc(monkeypatch):
    monkeypatch.setenv("CC", "clang")
    assert codegen.CompileOptions().compiler == "clang"
    monkeypatch.delenv("CC")
    assert codegen.CompileOptions().compiler == "gcc"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"compiler": ""}, "compiler"),
        ({"compiler": 3}, "compiler"),
        ({"flags": "-O2"}, "flags"),
        ({"flags": ("-O2", "")}, "flags"),
        ({"extra_link_flags": [1]}, "extra_link_flags"),
        ({"link_casadi_libs": "yes"}, "link_casadi_libs"),
    ],
)
def test_compile_options_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        codegen.CompileOptions(**kwargs)


def test_compile_options_normalises_lists_and_is_frozen():
    o = codegen.CompileOptions(flags=["-O1"], extra_link_flags=[])
    assert o.flags == ("-O1",) and o.extra_link_flags == ()
    with pytest.raises(AttributeError):
        o.flags = ("-O3",)


def test_build_rejects_bad_arguments(cc):
    with pytest.raises(ValueError, match="fn="):
        codegen.build("not a function")
    with pytest.raises(ValueError, match="solver_options"):
        codegen.build(rosenbrock_grad(), solver_options={"f": object()})
    with pytest.raises(ValueError, match="options="):
        codegen.build(rosenbrock_grad(), options={"flags": ("-O2",)})


def test_cache_root_precedence(monkeypatch, tmp_path):
    monkeypatch.setenv("VERENIKI_CACHE_DIR", str(tmp_path / "v"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert codegen.cache_root() == tmp_path / "v"
    assert codegen.cache_root(tmp_path / "explicit") == tmp_path / "explicit"
    monkeypatch.delenv("VERENIKI_CACHE_DIR")
    assert codegen.cache_root() == tmp_path / "xdg" / "vereniki"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert codegen.cache_root() == Path.home() / ".cache" / "vereniki"


def test_clear_cache(cc, tmp_cache):
    codegen.build(rosenbrock_grad())
    assert len(entry_dirs(tmp_cache)) == 1
    assert codegen.clear_cache() == 1
    assert not (tmp_cache / "codegen").exists()
    assert codegen.clear_cache() == 0


def test_explicit_cache_dir(cc, tmp_path, tmp_cache):
    res = codegen.build(rosenbrock_grad(), cache_dir=tmp_path / "elsewhere")
    assert res.path.parent == tmp_path / "elsewhere" / "codegen"
    assert entry_dirs(tmp_cache) == []
