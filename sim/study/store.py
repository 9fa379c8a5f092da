"""Persistence of a study's runs: one JSON record (+ ``.npz`` time series) per finished run.

Each record is written atomically (temporary file, then rename) as soon as it arrives; a record
on disk is a finished run, so an interrupted campaign resumes where it stopped.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..io import atomic_write, jsonable
from .spec import RUN_FORMAT, RunSpec


class RunStore:
    """Finished runs under ``<root>/runs/<stem>.json`` (+ ``.npz`` time series)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.dir = self.root / "runs"

    def json_path(self, spec: RunSpec) -> Path:
        return self.dir / f"{spec.stem}.json"

    def npz_path(self, spec: RunSpec) -> Path:
        return self.dir / f"{spec.stem}.npz"

    def load(self, spec: RunSpec) -> dict | None:
        """The finished record of ``spec``, or ``None`` (absent, unreadable, or another spec)."""
        p = self.json_path(spec)
        if not p.exists():
            return None
        try:
            rec = json.loads(p.read_text())
        except (OSError, ValueError):
            return None
        if rec.get("key") != spec.key or rec.get("format") != RUN_FORMAT:
            return None
        if spec.wants_series and rec.get("metrics") is not None and not self.npz_path(spec).exists():
            return None
        return rec

    def save(self, spec: RunSpec, record: dict, series: dict | None) -> None:
        """Write the time series (if any), then the record: a record on disk is a finished run."""
        self.dir.mkdir(parents=True, exist_ok=True)
        if series is not None:
            atomic_write(self.npz_path(spec), lambda f: np.savez_compressed(f, **series),
                          binary=True)
        atomic_write(self.json_path(spec), lambda f: json.dump(jsonable(record), f, indent=1))

    def load_series(self, spec: RunSpec) -> dict | None:
        """The time series of ``spec``, or ``None``."""
        p = self.npz_path(spec)
        if not p.exists():
            return None
        with np.load(p) as z:
            return {k: z[k] for k in z.files}

    def records(self) -> list[dict]:
        """Every record on disk (any campaign that used this directory)."""
        out = []
        for p in sorted(self.dir.glob("*.json")):
            try:
                out.append(json.loads(p.read_text()))
            except (OSError, ValueError):
                continue
        return out
