"""Persistence of a study's runs: one JSON record (+ ``.npz`` time series) per finished run.

Each record is written atomically (temporary file, then rename) as soon as it arrives; a record
on disk is a finished run, so an interrupted campaign resumes where it stopped. A write that
fails (disk full, permissions, a writer raising half-way) leaves nothing of that run on disk
(no record, no temporary file, no time series without its record) and raises
:class:`StoreError`; the caller decides whether the campaign goes on.
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

import numpy as np

from ...io import atomic_write, jsonable
from .spec import RUN_FORMAT, RunSpec


class StoreError(OSError):
    """A finished run could not be written to the store (nothing of it is left on disk)."""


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
        """Write the time series (if any), then the record: a record on disk is a finished run.

        Raises
        ------
        StoreError
            When either write fails; the time series written before a failed record is removed,
            so the run is simply absent (``--resume`` runs it again).
        """
        npz = self.npz_path(spec)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            if series is not None:
                atomic_write(npz, lambda f: np.savez_compressed(f, **series), binary=True)
            atomic_write(self.json_path(spec), lambda f: json.dump(jsonable(record), f, indent=1))
        except Exception as exc:   # an OSError, or a writer that raised: the run is not stored
            if series is not None:
                with contextlib.suppress(OSError):
                    npz.unlink(missing_ok=True)
            raise StoreError(f"cannot write run {spec.stem} under {self.dir}: "
                             f"{type(exc).__name__}: {exc}") from exc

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
