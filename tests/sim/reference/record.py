"""Trajectories of short closed-loop runs, which ``tests/sim/test_trajectory_reference.py``
requires to within the spread that rounding-level perturbations give them.

``closed_loop_sea.npz`` holds, per case ``<task>_<controller>_<environment>``, the plant states
``x``, the commands ``u``, what drove the plant ``applied``, the true derivatives ``xdot`` and
the measured pose ``eta_meas`` of a 30 s run with the GPS/compass sensor and seed 3.

``spread.json`` holds, per series and column, the largest relative deviation (to
``max(|ref|, 1)`` of the column) seen when the cases were re-run with NumPy's SIMD dispatch
lowered one group at a time and with the plant's mass moved by one unit of the last place
(the perturbations of ``tests/study/golden/record.py``); the test allows ten times it plus
1e-12.

Record (only when a change of behaviour is intended; say why in the commit), then measure the
spread anew::

    python tests/sim/reference/record.py
    python tests/sim/reference/record.py --spread [--openblas]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from model import Platform, VerenikiParams
from ocp.registry import make_controller
from sim.environment import make_environment
from sim.plant import Plant
from sim.sensors import make_sensor
from sim.simulate import closed_loop
from sim.tasks import get_task

HERE = Path(__file__).resolve().parent
FILE = HERE / "closed_loop_sea.npz"
SPREAD_FILE = HERE / "spread.json"
#: Tolerance = SAFETY x the spread + FLOOR, relative to max(|ref|, 1) of each column.
SAFETY = 10.0
FLOOR = 1e-12
#: (task, controller, environment): the classical loops the campaign runs, in the sea and calm.
CASES = (("A", "mbpid", "sea"), ("B", "lmpc", "sea"), ("B", "mbpid", "sea"), ("A", "lmpc", "calm"))
T_FINAL = 30.0
SEED = 3


def run_case(task_name: str, controller: str, environment: str, mass_factor: float = 1.0,
             settings: dict | None = None) -> dict[str, np.ndarray]:
    """The time series of one case, run through :func:`sim.simulate.closed_loop` (the plant's
    mass times ``mass_factor``, the controller's config fields overridden by ``settings``)."""
    task = get_task(task_name).with_duration(T_FINAL)
    params = VerenikiParams()
    nominal = Platform(params)
    ctrl = make_controller(controller, nominal, task.problem(), **(settings or {}))
    env = make_environment(environment, task=task)
    sensor = make_sensor("gps", nominal)
    plant_platform = nominal if mass_factor == 1.0 else Platform(params.with_mass_factor(mass_factor))
    plant = Plant(plant_platform, control_dt=ctrl.dt, plant_dt=0.05)
    rows = {"x": [], "u": [], "applied": [], "xdot": [], "eta_meas": []}
    for s in closed_loop(task, ctrl, plant, env, sensor, SEED):
        rows["x"].append(s.x)
        rows["u"].append(s.u)
        rows["applied"].append(s.applied)
        rows["xdot"].append(s.xdot)
        rows["eta_meas"].append(np.asarray(s.measurement.eta, float))
    return {k: np.array(v) for k, v in rows.items()}


def case_name(task: str, controller: str, environment: str) -> str:
    return f"{task}_{controller}_{environment}"


def run_all(mass_factor: float = 1.0) -> dict[str, np.ndarray]:
    """Every case's series, keyed ``<case>.<series>``."""
    arrays = {}
    for case in CASES:
        for key, value in run_case(*case, mass_factor=mass_factor).items():
            arrays[f"{case_name(*case)}.{key}"] = value
    return arrays


def column_deviation(new: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """max over time of |new - ref| / max(|ref|, 1), per column."""
    scale = np.maximum(np.abs(ref).max(axis=0), 1.0)
    return np.abs(new - ref).max(axis=0) / scale


def tolerance(name: str, spread: dict) -> np.ndarray | float:
    """The allowed column deviation of series ``name``."""
    s = spread.get(name)
    return FLOOR if s is None else SAFETY * np.asarray(s) + FLOOR


def load_spread() -> dict:
    return json.loads(SPREAD_FILE.read_text())["spread"] if SPREAD_FILE.exists() else {}


def _golden_record():
    spec = importlib.util.spec_from_file_location(
        "golden_record", HERE.parents[1] / "study" / "golden" / "record.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _perturbed(golden, p: dict, out: Path) -> dict[str, np.ndarray]:
    code = (f"import sys; sys.path.insert(0, {str(HERE)!r}); import numpy as np, record; "
            f"np.savez({str(out)!r}, **record.run_all({p.get('mass_factor', 1.0)!r}))")
    subprocess.run([sys.executable, "-c", code], check=True,
                   env=golden.environment(p.get("env"), p.get("unset", ())))
    with np.load(out) as data:
        return {k: data[k] for k in data.files}


def measure_spread(openblas: bool) -> dict:
    """Each series' largest column deviation under the golden checks' perturbations."""
    golden = _golden_record()
    base = run_all()
    spread = {k: np.zeros(v.shape[1]) for k, v in base.items()}
    with tempfile.TemporaryDirectory() as tmp:
        perturbations = golden.perturbations(openblas)
        for i, (label, p) in enumerate(perturbations.items()):
            print(label, flush=True)
            for k, v in _perturbed(golden, p, Path(tmp) / f"{i}.npz").items():
                spread[k] = np.maximum(spread[k], column_deviation(v, base[k]))
    with np.load(FILE) as data:
        excess = {k: float((column_deviation(base[k], data[k]) - SAFETY * s - FLOOR).max())
                  for k, s in spread.items()}
    outside = {k: v for k, v in excess.items() if v > 0}
    print(f"largest spread {max(float(s.max()) for s in spread.values()):.3g}; the recording "
          f"{'is within' if not outside else 'is NOT within'} the tolerances")
    return {"safety": SAFETY, "floor": FLOOR, "machine": golden.machine(),
            "perturbations": list(perturbations), "recording_outside": outside,
            "spread": {k: s.tolist() for k, s in sorted(spread.items())}}


def main() -> None:
    p = argparse.ArgumentParser(description="record the trajectory references or their spread")
    p.add_argument("--spread", action="store_true", help="measure the spread (spread.json)")
    p.add_argument("--openblas", action="store_true",
                   help="with --spread: one more run with another OpenBLAS kernel")
    a = p.parse_args()
    if a.spread:
        SPREAD_FILE.write_text(json.dumps(measure_spread(a.openblas), indent=1) + "\n")
        print(f"wrote {SPREAD_FILE}")
        return
    np.savez_compressed(FILE, **run_all())
    print(f"wrote {FILE} ({FILE.stat().st_size / 1e3:.0f} kB, {len(CASES)} cases)")


if __name__ == "__main__":
    main()
