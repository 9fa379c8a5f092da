"""The exported NMPC (``vereniki export``) against the Python NMPC: the same commands and
statuses on recorded 600 s sea runs with faults, no Python or CasADi at run time, no
allocation in a step, and the library as a closed-loop controller (``nmpc-c``).

One build serves every test of this module (cached by content in the codegen cache);
skipped, with the reason printed, where no C compiler or make exists.
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from model import Platform
from ocp.nmpc.codegen import compiler_available, wheel_lib_dir
from ocp.nmpc.export import export_config
from ocp.nmpc.export.library import build_library
from sim import deploy
from sim.cli import main
from sim.environment import make_environment
from sim.sensors import make_sensor
from sim.simulate import simulate

# An LD_PRELOAD counter of the heap requests made while it is switched on.
COUNTER_C = r"""
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stddef.h>
static int on = 0;
static long n = 0;
static char boot[8192];
static size_t boot_used = 0;
static void* (*m_)(size_t);
static void* (*c_)(size_t, size_t);
static void* (*r_)(void*, size_t);
static int (*pm_)(void**, size_t, size_t);
static void* (*aa_)(size_t, size_t);
long vn_test_count_allocations(int enable) { on = enable; return n; }
void* malloc(size_t s) { if (!m_) m_ = dlsym(RTLD_NEXT, "malloc"); if (on) ++n; return m_(s); }
void* calloc(size_t a, size_t b) {
  if (!c_) {
    if (boot_used + a * b <= sizeof boot) {      /* dlsym's own calloc, before calloc is known */
      void* p = boot + boot_used;
      boot_used += (a * b + 15) / 16 * 16;
      return p;
    }
    c_ = dlsym(RTLD_NEXT, "calloc");
  }
  if (on) ++n; return c_(a, b);
}
void* realloc(void* p, size_t s) { if (!r_) r_ = dlsym(RTLD_NEXT, "realloc"); if (on) ++n; return r_(p, s); }
int posix_memalign(void** p, size_t a, size_t s) {
  if (!pm_) pm_ = dlsym(RTLD_NEXT, "posix_memalign");
  if (on) ++n;
  return pm_(p, a, s);
}
void* aligned_alloc(size_t a, size_t s) {
  if (!aa_) aa_ = dlsym(RTLD_NEXT, "aligned_alloc");
  if (on) ++n;
  return aa_(a, s);
}
"""

# A program that allocates once while counting: the counter's own check.
ALLOCATES_C = r"""
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
int main(void) {
  long (*count)(int) = (long (*)(int)) dlsym(RTLD_DEFAULT, "vn_test_count_allocations");
  void* volatile p;
  if (count == NULL) return 3;
  count(1); p = malloc(100); count(0); free(p);
  printf("%ld\n", count(0));
  return 0;
}
"""


def _skip_without_toolchain():
    why = None
    if shutil.which("make") is None:
        why = "no make on PATH: the exported C project is built with its Makefile"
    elif not compiler_available(export_config()):
        why = "no working C compiler (gcc or clang, or CC)"
    if why is not None:
        print(f"skipped: {why}")
        pytest.skip(why)


@pytest.fixture(scope="module")
def project():
    _skip_without_toolchain()
    return build_library()


@pytest.fixture(scope="module")
def runs(project, tmp_path_factory):
    work = tmp_path_factory.mktemp("replay")
    out = {}
    for task in ("A", "B"):
        rec = deploy.record(task, t_final=600.0, faults=deploy.VERIFY_FAULTS)
        out[task] = (rec, deploy.replay(project, rec, work))
    return out


@pytest.mark.parametrize("task", ["A", "B"])
def test_the_export_gives_the_python_commands_and_statuses(runs, task):
    rec, rep = runs[task]
    cmp = deploy.compare(rec, rep)
    assert cmp["steps"] == 601
    assert cmp["beyond_tolerance"] == [], f"steps beyond {cmp['rtol']:g}: {cmp}"
    assert cmp["status_differs"] == []
    assert rec.status.count("ok") > 550        # a real run, not a run of fallbacks
    print(f"Task {task}: {cmp['bitwise_equal_steps']} of {cmp['steps']} steps bit for bit, "
          f"largest relative difference {cmp['max_rel_diff']:.3g}")


@pytest.mark.parametrize("task", ["A", "B"])
def test_the_faults_give_the_same_statuses_and_reasons(runs, task):
    rec, rep = runs[task]
    f = deploy.VERIFY_FAULTS
    expected = {f.nan[0]: "nonfinite_measurement", f.implausible[0]: "implausible_measurement",
                f.solver[0]: "solver_failed", f.solver[1]: "fallback"}
    for k, status in expected.items():
        assert rep.status[k] == rec.status[k] == status, k
        assert rep.reasons[k] == rec.reasons[k], k
    assert rep.reasons[f.nan[0]] == "nu[1]=nan is not finite"
    assert rep.reasons[f.implausible[0]].startswith("eta_dot[0]=50 is outside the plausible")
    # the step after a failed one recovers in both
    assert rep.status[f.solver[1] + 1] == rec.status[f.solver[1] + 1] == "ok"


def test_the_comparison_sees_a_small_difference(runs):
    rec, rep = runs["A"]
    u = rep.u.copy()
    u[50, 0] *= 1 + 1e-8
    perturbed = deploy.Replay(u, rep.status, rep.reasons, rep.prepare_s, rep.feedback_s,
                              rep.iterations, rep.rescued, rep.summary, rep.stdout)
    assert deploy.compare(rec, perturbed)["beyond_tolerance"] == [50]


def test_the_library_and_the_example_need_no_python_or_casadi(project):
    ldd = shutil.which("ldd")
    if ldd is None:
        print("skipped: no ldd")
        pytest.skip("no ldd on PATH")
    for f in (project / "lib" / "libvereniki_nmpc.so", project / "examples" / "replay"):
        out = subprocess.run([ldd, str(f)], capture_output=True, text=True, check=True).stdout
        assert "not found" not in out, out
        assert "python" not in out.lower() and "casadi" not in out.lower(), out
        assert str(project / "lib") in out or "lib/../lib" in out or "/lib/libhpipm" in out
    # the same check on a library of the CasADi wheel finds it
    wheel = subprocess.run([ldd, str(wheel_lib_dir() / "libcasadi_nlpsol_fatrop.so")],
                           capture_output=True, text=True).stdout
    assert "casadi" in wheel.lower()


def test_no_allocation_after_create(project, runs, tmp_path):
    cc = shutil.which("gcc") or shutil.which("cc")
    counter, control = tmp_path / "libcount.so", tmp_path / "allocates"
    (tmp_path / "count.c").write_text(COUNTER_C)
    (tmp_path / "allocates.c").write_text(ALLOCATES_C)
    subprocess.run([cc, "-O2", "-shared", "-fPIC", str(tmp_path / "count.c"), "-o", str(counter),
                    "-ldl"], check=True)
    subprocess.run([cc, str(tmp_path / "allocates.c"), "-o", str(control), "-ldl"], check=True)
    env = {"LD_PRELOAD": str(counter)}
    seen = subprocess.run([str(control)], capture_output=True, text=True, env=env, check=True)
    assert seen.stdout.strip() == "1"                 # the counter counts
    rec, _ = runs["A"]                                 # rescues, fallbacks and faults included
    rep = deploy.replay(project, rec, tmp_path, env=env)
    assert rep.summary["allocations"] == 0, rep.stdout
    assert rep.summary["heap_fallbacks"] == 0, rep.stdout
    assert rep.rescued.any()                          # the rescue solver ran in a step


def test_nmpc_c_runs_the_closed_loop_as_the_python_nmpc(project):
    platform = Platform()

    def run(name):
        return simulate("B", name, controller_settings={"mode": "rti", "codegen": True},
                        t_final=300.0, seed=1,
                        environment=make_environment("sea", "B"),
                        sensor=make_sensor("gps", platform))

    py, c = run("nmpc"), run("nmpc-c")
    assert c.status == py.status
    rel = np.abs(c.u - py.u) / np.maximum(np.abs(py.u), 1.0)
    assert rel.max() <= deploy.RTOL
    assert c.metrics["G"] == pytest.approx(py.metrics["G"], rel=1e-9)
    assert np.all(np.isfinite(c.extra["feedback_time_s"]))


def test_vereniki_run_runs_nmpc_c(project, tmp_path, capsys):
    rc = main(["run", "--task", "A", "--controller", "nmpc-c", "--t-final", "30", "--no-plots",
               "--quiet", "--out", str(tmp_path)])
    assert rc == 0, capsys.readouterr().err
    summary = next(tmp_path.glob("*.json")).read_text()
    assert '"nmpc-c"' in summary
