"""Property tests of the command guard: random plausible, huge and non-finite
measurements into every registered controller, and random garbage from a controller.

Whatever the measurement, the command that leaves ``step`` is a finite 6-vector with thrust in
[J_min, J_max], and the status is right: ``nonfinite_measurement`` when an entry is NaN or
infinite, ``implausible_measurement`` when a finite entry is outside the envelope, never ``ok``
for either. Each controller keeps its state from example to example (as in a run), so a bad
example must not poison the next ones. The NMPC runs in memory with a short horizon and an
iteration cap so that the file stays well under a minute.
"""

from __future__ import annotations

import functools
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from model import Platform, VerenikiParams
from ocp.guard import guard
from ocp.interface import STATUSES, Measurement, Status
from ocp.registry import available_controllers, controller_info, make_controller
from sim.tasks import TASKS

P = VerenikiParams()
PLATFORM = Platform(P)
PROBLEM = TASKS["A"].problem()
TARGET = PROBLEM.eta_target
ENTRIES = ("eta", "nu", "eta_dot", "eta_ddot", "J", "phi")
#: Well inside the shipped envelope (offset from the target / zero, half-width per component).
PLAUSIBLE = {"eta": (TARGET, [300.0, 300.0, 20.0]), "nu": (0.0, [2.0, 2.0, 0.2]),
             "eta_dot": (0.0, [2.0, 2.0, 0.2]), "eta_ddot": (0.0, [2.0, 2.0, 0.5]),
             "J": (P.J_max / 2, [P.J_max / 2] * 3), "phi": (0.0, [50.0] * 3)}
#: Finite values outside the envelope for every entry (a GPS fix kilometres away, 10 m/s ...).
ABSURD = st.sampled_from([1e300, -1e300, 1e20, -1e20, 1e6, -1e6, 5e4, -5e4])
NONFINITE = st.sampled_from([np.nan, np.inf, -np.inf])
#: Small settings that keep the NMPC's steps short (the guard, not the NMPC, is under test).
FAST_SETTINGS = {"nmpc": {"horizon": 8, "max_iter": 15}}
#: (nmpc-c, the NMPC's C export with the same guard in C: tests/sim/test_deploy.py)
CONTROLLERS = sorted(n for n in available_controllers()
                     if isinstance(controller_info(n).factory, str) and n != "nmpc-c")


@functools.cache
def controller(name: str):
    ctrl = make_controller(name, PLATFORM, PROBLEM, **FAST_SETTINGS.get(name, {}))
    ctrl.reset(0.0, Measurement(0.0, PROBLEM.eta_start, np.zeros(3), np.zeros(3), np.zeros(3),
                                np.full(3, P.J_min), np.zeros(3)))
    return ctrl


@st.composite
def measurements(draw):
    """``(kind, Measurement)``: kind ``plausible``, ``implausible`` or ``nonfinite``."""
    values = {}
    for name in ENTRIES:
        centre, half = PLAUSIBLE[name]
        unit = draw(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
        values[name] = np.asarray(centre, float) + np.asarray(half) * np.asarray(unit)
    kind = draw(st.sampled_from(["plausible", "implausible", "nonfinite", "nonfinite"]))
    if kind != "plausible":
        bad = draw(st.lists(st.tuples(st.sampled_from(ENTRIES), st.integers(0, 2)),
                            min_size=1, max_size=3))
        for name, i in bad:
            values[name][i] = draw(ABSURD if kind == "implausible" else NONFINITE)
    t = draw(st.floats(0.0, 600.0))
    return kind, Measurement(t, **values)


def check_command(u, info, kind):
    u = np.asarray(u)
    assert u.shape == (6,) and np.all(np.isfinite(u)), u
    assert np.all(u[:3] >= P.J_min) and np.all(u[:3] <= P.J_max), u
    assert info["status"] in STATUSES
    expected = {"nonfinite": Status.NONFINITE_MEASUREMENT,
                "implausible": Status.IMPLAUSIBLE_MEASUREMENT}
    if kind in expected:
        assert info["status"] == expected[kind], info.get("reason")
        assert info["reason"]
    else:
        assert info["status"] in (Status.OK, Status.FALLBACK, Status.SOLVER_FAILED)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_any_measurement_gives_a_bounded_command_and_the_right_status(name):
    ctrl = controller(name)
    examples = 12 if name == "nmpc" else 60

    @settings(max_examples=examples, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(measurements())
    def prop(case):
        kind, m = case
        u, info = ctrl.step(m.t, m)
        check_command(u, info, kind)

    prop()


garbage_commands = st.one_of(
    st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                       st.sampled_from([1e300, -1e300, 0.0, 2e4])), min_size=0, max_size=8)
    .map(np.array),
    st.just(None), st.just("abc"), st.builds(RuntimeError, st.text(max_size=5)))


def scripted(answer) -> SimpleNamespace:
    """A user's controller object that answers ``answer`` (raises it, if an exception)."""
    def step(t, measurement):
        if isinstance(answer, Exception):
            raise answer
        return answer, {"status": Status.OK}
    return SimpleNamespace(name="scripted", dt=0.1, reset=lambda t0, m: None, step=step)


@settings(max_examples=100, deadline=None, derandomize=True, database=None)
@given(garbage_commands)
def test_garbage_from_a_controller_never_leaves_the_guard(answer):
    ctrl = guard(scripted(answer), P, TARGET)
    m = Measurement(0.0, TARGET, np.zeros(3), np.zeros(3), np.zeros(3), np.full(3, 100.0),
                    np.zeros(3))
    u, info = ctrl.step(0.0, m)
    u = np.asarray(u)
    assert u.shape == (6,) and np.all(np.isfinite(u))
    assert np.all(u[:3] >= P.J_min) and np.all(u[:3] <= P.J_max)
    a = None if isinstance(answer, (Exception, str)) or answer is None else np.asarray(answer)
    usable = (a is not None and a.shape == (6,) and bool(np.all(np.isfinite(a)))
              and bool(np.all(np.abs(a[:3]) <= 100 * P.J_max)))
    assert (info["status"] == Status.OK) == usable, (answer, info)
    if usable:
        np.testing.assert_array_equal(u[3:], a[3:])
        np.testing.assert_array_equal(u[:3], np.clip(a[:3], P.J_min, P.J_max))
