"""What one run leaves behind: its health, its file stem and its files.

* Health (:func:`health`): a run is *unhealthy* when more than :data:`FAILED_FRACTION_LIMIT`
  of its steps failed (:func:`ocp.interface.is_failure`) or a setting of its controller is far
  outside its range. No controller config documents a range for its tunings (gains, weights,
  scales: only their sign and shape are checked), so "far outside" is measured against the
  shipped default: a finite number more than :data:`FAR_OUTSIDE_FACTOR` times the default's
  magnitude (element-wise; defaults of 0 and booleans have no scale and are never flagged).
* Stem (:func:`run_stem`): ``task<T>_<controller>_s<seed>_<hash>``, the hash over every other
  choice that changes the result.
* Files (:func:`save_run`): ``<stem>.json`` (summary), ``<stem>.npz`` (time series) and,
  on request, ``<stem>.csv`` (the time series with a header naming each column and its unit),
  each written atomically with the user's umask (:func:`sim.io.atomic_write`).
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import math
import re
from collections import Counter
from pathlib import Path

import numpy as np

from model import COMMAND_NAMES, STATE_NAMES
from ocp.interface import MEASUREMENT_ENTRIES, is_failure

from .io import atomic_write, jsonable

#: A run with more than this fraction of failed controller steps is unhealthy.
FAILED_FRACTION_LIMIT = 0.10
#: A setting more than this many times its default's magnitude is far outside its range.
FAR_OUTSIDE_FACTOR = 1e3
#: The formats :func:`save_run` writes: ``json`` and ``npz`` always, ``csv`` on request.
FORMATS = ("json", "npz", "csv")

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_STATE_UNITS = ("m", "m", "rad", "m/s", "m/s", "rad/s", "N", "N", "N", "rad", "rad", "rad")
_COMMAND_UNITS = ("N", "N", "N", "rad", "rad", "rad")
_WRENCH = (("X", "N"), ("Y", "N"), ("N", "N m"))
_AXES = {"eta": (("x", "m"), ("y", "m"), ("psi", "rad")),
         "nu": (("u", "m/s"), ("v", "m/s"), ("r", "rad/s")),
         "eta_dot": (("x", "m/s"), ("y", "m/s"), ("psi", "rad/s")),
         "eta_ddot": (("x", "m/s^2"), ("y", "m/s^2"), ("psi", "rad/s^2")),
         "J": (("A", "N"), ("B", "N"), ("C", "N")),
         "phi": (("A", "rad"), ("B", "rad"), ("C", "rad"))}


# -- health ----------------------------------------------------------------------------------
def failure_summary(status, reasons) -> dict:
    """The failed steps: ``controller_failures`` (count), ``failed_step_fraction`` and the
    commonest ``failure_reason`` (``"status (reason)"``, ``None`` without failures) with its
    ``failure_reason_count``."""
    reasons = list(reasons) or [""] * len(status)
    texts = [s + (f" ({r})" if r else "") for s, r in zip(status, reasons, strict=True)
             if is_failure(s)]
    # reasons that differ only in their numbers are one reason; the first is shown
    kinds = Counter(_NUMBER.sub("#", t) for t in texts)
    top = kinds.most_common(1)
    first = next((t for t in texts if _NUMBER.sub("#", t) == top[0][0]), None) if top else None
    return {"controller_failures": len(texts),
            "failed_step_fraction": len(texts) / len(status) if len(status) else 0.0,
            "failure_reason": first, "failure_reason_count": top[0][1] if top else 0}


def _flat(cfg) -> dict:
    if callable(getattr(cfg, "to_dict", None)):
        return dict(cfg.to_dict())
    return dataclasses.asdict(cfg)


def config_dict(cfg) -> dict:
    """A controller config's settings by their flat names, JSON-ready (``{}`` for none)."""
    if cfg is None or not dataclasses.is_dataclass(cfg):
        return {}
    return jsonable(_flat(cfg))


def _far(value, default) -> bool:
    if isinstance(value, bool) or isinstance(default, bool):
        return False
    if isinstance(value, (int, float)) and isinstance(default, (int, float)):
        return (math.isfinite(value) and default != 0
                and abs(value) > FAR_OUTSIDE_FACTOR * abs(default))
    if isinstance(value, (list, tuple)) and isinstance(default, (list, tuple)) \
            and len(value) == len(default):
        return any(_far(v, d) for v, d in zip(value, default, strict=True))
    return False


def _text(value) -> str:
    value = jsonable(value)
    if isinstance(value, (list, tuple)):
        return ",".join(_text(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def settings_far_outside(config) -> list[str]:
    """The settings of a controller ``config`` (a dataclass) that are far outside their range
    (module docstring), as ``"name=value (default d)"``; empty when there is no default to
    compare with."""
    if config is None or not dataclasses.is_dataclass(config):
        return []
    try:
        default = _flat(type(config)())
    except (TypeError, ValueError):
        return []
    out = []
    for name, value in _flat(config).items():
        if name in default and _far(value, default[name]):
            out.append(f"{name}={_text(value)} (default {_text(default[name])})")
    return out


def health(failures: dict, far_outside: list[str]) -> tuple[bool, list[str]]:
    """``(healthy, why not)`` from :func:`failure_summary` and :func:`settings_far_outside`."""
    why = []
    if failures["failed_step_fraction"] > FAILED_FRACTION_LIMIT:
        why.append(f"{100 * failures['failed_step_fraction']:.0f} % of the steps failed (more "
                   f"than {100 * FAILED_FRACTION_LIMIT:.0f} %); commonest: "
                   f"{failures['failure_reason']}")
    if far_outside:
        why.append("settings far outside their range (over "
                   f"{FAR_OUTSIDE_FACTOR:g} x the default): " + ", ".join(far_outside))
    return not why, why


# -- stem --------------------------------------------------------------------------------------
def choices_hash(choices: dict, n: int = 4) -> str:
    """The first ``n`` hex digits of the SHA-256 of ``choices`` as canonical JSON."""
    text = json.dumps(jsonable(choices), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:n]


def run_stem(task: str, controller: str, seed, choices: dict) -> str:
    """``task<T>_<controller>_s<seed>_<hash>``: what differs between runs, readable, and the
    rest (settings, environment, sensor, mass, duration, ...) in :func:`choices_hash`."""
    safe = "".join(ch if ch.isalnum() or ch in "-+" else "_" for ch in str(controller))
    return f"task{task}_{safe}_s{seed}_{choices_hash(choices)}"


# -- files -------------------------------------------------------------------------------------
def series_columns(result) -> list[tuple[str, str, np.ndarray]]:
    """``(name, unit, values (N,))`` of every column of a run's CSV, in order."""
    cols = [("t", "s", result.t)]
    cols += [(n, u, result.x[:, i]) for i, (n, u) in enumerate(zip(STATE_NAMES, _STATE_UNITS,
                                                                     strict=True))]
    cols += [(n, u, result.u[:, i]) for i, (n, u) in enumerate(zip(COMMAND_NAMES, _COMMAND_UNITS,
                                                                     strict=True))]
    cols += [(f"tau_des_{a}", u, result.tau_des[:, i]) for i, (a, u) in enumerate(_WRENCH)]
    if result.eta_ref is not None:
        cols += [(f"ref_{a}", u, result.eta_ref[:, i]) for i, (a, u) in enumerate(_AXES["eta"])]
    if result.measurement is not None:
        j = 0
        for entry in MEASUREMENT_ENTRIES:
            for a, u in _AXES[entry]:
                cols.append((f"meas_{entry}_{a}", u, result.measurement[:, j]))
                j += 1
    if result.tau_env is not None:
        cols += [(f"tau_env_{a}", u, result.tau_env[:, i]) for i, (a, u) in enumerate(_WRENCH)]
    cols.append(("solve_time", "s", result.solve_time_s))
    return cols


def write_csv(result, path: str | Path) -> None:
    """The run's time series as CSV: a header ``name [unit]`` per column, one row per step,
    the controller's status (and reason) last. NaN where a series has no value."""
    cols = series_columns(result)
    reasons = result.reasons or [""] * len(result.status)

    def write(f) -> None:
        w = csv.writer(f, lineterminator="\n")
        w.writerow([f"{n} [{u}]" for n, u, _ in cols] + ["status [-]", "reason [-]"])
        data = np.column_stack([v for _, _, v in cols])
        for row, s, r in zip(data, result.status, reasons, strict=True):
            w.writerow([repr(float(v)) for v in row] + [s, r])

    atomic_write(path, write)


def npz_arrays(result) -> dict:
    """The arrays of a run's ``.npz`` (:meth:`sim.simulate.SimulationResult.save`)."""
    arrays = dict(t=result.t, x=result.x, u=result.u, xdot=result.xdot, tau_des=result.tau_des,
                  solve_time_s=result.solve_time_s, status=np.array(result.status),
                  reasons=np.array(result.reasons or [""] * len(result.status)),
                  state_names=np.array(STATE_NAMES), command_names=np.array(COMMAND_NAMES))
    for name in ("eta_ref", "measurement", "tau_env"):
        if getattr(result, name) is not None:
            arrays[name] = getattr(result, name)
    if result.measurement is not None:
        arrays["measurement_names"] = np.array(
            [f"{e}_{a}" for e in MEASUREMENT_ENTRIES for a, _ in _AXES[e]])
    arrays.update({k: np.asarray(v) for k, v in result.extra.items()})
    return arrays


def save_run(result, out_dir: str | Path, stem: str, formats=("json", "npz")) -> dict[str, Path]:
    """Write ``<stem>.<format>`` for each of ``formats`` (:data:`FORMATS`; ``json`` and ``npz``
    always) into ``out_dir`` (created); format -> path."""
    unknown = [f for f in formats if f not in FORMATS]
    if unknown:
        raise ValueError(f"formats={unknown[0]!r} is not allowed; choose from {', '.join(FORMATS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wanted = [f for f in FORMATS if f in ("json", "npz") or f in formats]
    paths = {f: out / f"{stem}.{f}" for f in wanted}
    arrays = npz_arrays(result)
    atomic_write(paths["npz"], lambda f: np.savez_compressed(f, **arrays), binary=True)
    if "csv" in paths:
        write_csv(result, paths["csv"])
    atomic_write(paths["json"], lambda f: json.dump(jsonable(result.summary), f, indent=2))
    return paths


__all__ = ["FAILED_FRACTION_LIMIT", "FAR_OUTSIDE_FACTOR", "FORMATS", "choices_hash", "config_dict",
           "failure_summary", "health", "npz_arrays", "run_stem", "save_run", "series_columns",
           "settings_far_outside", "write_csv"]
