"""What each registered controller *commands* (before the plant clips), over a short sea run.

The plant clips the thrust to [J_min, J_max] and the jets' angle rate itself, so checking the
plant's state says nothing of a controller. These tests check the command ``u`` a controller
returns at every step against what it promises:

* every controller: a finite 6-vector, thrust commands >= J_min, a status of the shared
  vocabulary;
* a controller that commands the jets itself (``ControllerInfo.allocates`` False: the NMPC, with
  the bounds in its OCP) or allocates with the QP (:class:`ocp.allocation.QPAllocator`): thrust
  commands within [J_min, J_max];
* a pseudo-inverse allocation (the plant clips its command, as in the paper): ``info["saturated"]``
  is set exactly where a commanded thrust exceeds J_max.

A deliberately bad controller shows that the checks catch a broken promise.
"""

from __future__ import annotations

import numpy as np
import pytest

from model import Platform, VerenikiParams
from ocp.allocation import QPAllocator
from ocp.interface import STATUSES
from ocp.registry import available_controllers, controller_info, make_controller
from sim.environment import make_environment
from sim.plant import Plant
from sim.sensors import make_sensor
from sim.simulate import closed_loop, simulate
from sim.tasks import TASKS

P = VerenikiParams()
PLATFORM = Platform(P)
TASK = TASKS["A"].with_duration(40.0)
#: Aggressiveness that drives the pinv controllers' commands above J_max within 40 s of Task A.
HARD = 3.0
#: The NMPC's settings in the studies (ocp.registry.study_settings), generated to C.
STUDY_NMPC = {"mode": "rti", "codegen": True}


def promises_bounds(name: str, ctrl) -> bool:
    """Whether ``ctrl`` promises thrust commands within [J_min, J_max] (module docstring)."""
    try:
        info = controller_info(name)
    except ValueError:
        return False
    return not info.allocates or isinstance(getattr(ctrl, "allocator", None), QPAllocator)


def command_violations(steps, bounded: bool) -> list[str]:
    """Every broken promise of a run's commands, as readable lines (empty: all kept)."""
    out = []
    for s in steps:
        u = np.asarray(s.u, float)
        J = u[:3]
        if u.shape != (6,) or not np.all(np.isfinite(u)):
            out.append(f"t={s.t:g}: command {u} is not a finite 6-vector")
            continue
        if J.min() < P.J_min * (1 - 1e-6):
            out.append(f"t={s.t:g}: thrust command {J.min():g} N < J_min")
        if s.info.get("status") not in STATUSES:
            out.append(f"t={s.t:g}: status {s.info.get('status')!r} is not in the vocabulary")
        if bounded and J.max() > P.J_max * (1 + 1e-6):
            out.append(f"t={s.t:g}: thrust command {J.max():g} N > J_max")
        if not bounded:
            flag = np.asarray(s.info.get("saturated", np.zeros(3, bool)), bool)
            if not np.array_equal(flag, J > P.J_max):
                out.append(f"t={s.t:g}: saturated={flag} but commanded thrust {J}")
    return out


def run(ctrl, seed: int = 1):
    plant = Plant(PLATFORM, control_dt=ctrl.dt, plant_dt=0.05)
    return list(closed_loop(TASK, ctrl, plant, make_environment("sea", TASK),
                            make_sensor("gps", PLATFORM), seed))


def cases():
    # the package's own controllers (other test modules register callables of their own)
    # (nmpc-c, the NMPC's C export, builds a library per config: tests/sim/test_deploy.py)
    for name in sorted(n for n in available_controllers()
                       if isinstance(controller_info(n).factory, str) and n != "nmpc-c"):
        # the NMPC as the studies run it (generated real-time iteration), and in memory
        base = STUDY_NMPC if name == "nmpc" else {}
        yield pytest.param(name, base, id=name)
        if name == "nmpc":
            yield pytest.param(name, {"codegen": False}, id="nmpc-in-memory")
        if controller_info(name).aggressiveness is not None:
            yield pytest.param(name, {**base, "aggressiveness": HARD}, id=f"{name}-aggressive")
    yield pytest.param("mbpid", {"allocation": "qp", "aggressiveness": HARD}, id="mbpid-qp")


@pytest.mark.parametrize("name, settings", list(cases()))
def test_every_controller_commands_what_it_promises(name, settings):
    ctrl = make_controller(name, PLATFORM, TASK.problem(), **settings)
    bounded = promises_bounds(name, ctrl)
    steps = run(ctrl)
    assert command_violations(steps, bounded) == []
    J = np.array([s.u[:3] for s in steps])
    if settings.get("aggressiveness") == HARD:
        # the run is hard enough to test the promise: the demand reaches the paper's 20 kN
        # limit (measured on it for the bounded controllers, 1.1 to 86 J_max for the others)
        assert J.max() >= P.J_max * (1 - 1e-3)


def test_the_pinv_controllers_are_driven_past_the_limit():
    """Their promise (``saturated``) is exercised, not vacuous, in the aggressive runs."""
    steps = run(make_controller("lmpc", PLATFORM, TASK.problem(), aggressiveness=HARD))
    assert any(np.any(s.info["saturated"]) for s in steps)


class _Overdriven:
    """A controller that wraps another and breaks one promise."""

    def __init__(self, inner, mode: str):
        self.inner, self.mode = inner, mode
        self.name, self.dt = inner.name, inner.dt

    def reset(self, t0, m):
        self.inner.reset(t0, m)

    def step(self, t, m):
        u, info = self.inner.step(t, m)
        u = np.array(u, float)
        info = dict(info)
        if self.mode == "over" and t >= 5.0:
            u[0] = 1.5 * P.J_max                   # above the bound, and not flagged
        elif self.mode == "nan" and t >= 5.0:
            u[3] = np.nan
        elif self.mode == "status":
            info["status"] = "solved"              # a status outside the vocabulary
        return u, info


@pytest.mark.parametrize("bounded", [True, False])
def test_a_controller_that_breaks_its_promise_is_caught(bounded):
    inner = make_controller("mbpid", PLATFORM, TASK.problem(),
                            allocation="qp" if bounded else "pinv")
    assert promises_bounds("mbpid", inner) is bounded
    steps = run(_Overdriven(inner, "over"))
    assert command_violations(steps, bounded)
    assert command_violations(run(inner), bounded) == []      # the same run, unbroken


@pytest.mark.parametrize("mode", ["nan", "status"])
def test_a_non_finite_command_or_unknown_status_is_stopped_by_the_guard(mode):
    """The closed loop guards every controller (:mod:`ocp.guard`): a NaN angle or a status
    outside the vocabulary never reaches the plant nor the record; the step says so."""
    steps = run(_Overdriven(make_controller("mbpid", PLATFORM, TASK.problem()), mode))
    broken = [s for s in steps if mode == "status" or s.t >= 5.0]
    assert broken and all(s.info["status"] == "solver_failed" and s.info["reason"]
                          for s in broken)
    for s in steps:
        assert np.all(np.isfinite(s.u)) and np.all(np.isfinite(s.applied))
        assert P.J_min <= s.applied[:3].min() and s.applied[:3].max() <= P.J_max


def test_the_plant_clips_what_a_controller_overcommands():
    """The reason the checks look at ``u``: the plant's thrust never leaves its bounds."""
    r = simulate(TASK, _Overdriven(make_controller("mbpid", PLATFORM, TASK.problem()), "over"))
    assert r.u[:, 0].max() == pytest.approx(1.5 * P.J_max)
    assert r.x[:, 6:9].max() <= P.J_max + 1e-9
