"""The intensity scale of the capability analysis: one number, the wind speed, sets the wind, the
sea and the current together.

A relationship file (CSV, comments ``#``) lists per Beaufort number the wind speed [m/s] and the
significant wave height ``H_s`` [m] and peak period ``T_p`` [s] of the sea that goes with it; the
shipped default is ``sim/data/beaufort_wmo_pm.csv`` (WMO Beaufort upper wind limits with a fully
developed Pierson-Moskowitz sea; its header gives the source and why it is not DNV-ST-0111's
table, which has the same shape and can replace it). Between rows ``H_s`` and ``T_p`` are
interpolated linearly in the wind speed, so a limit may fall between Beaufort numbers. The
current is held constant (:data:`DEFAULT_CURRENT_M_S`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from model.validation import check_finite, check_range
from sim.sea import CURRENT_MAX

#: The shipped relationship file (in ``sim/data``).
DEFAULT_RELATION = "beaufort_wmo_pm.csv"

#: The constant current of every case [m/s]: 0.514 m/s = 1 kn, the paper's bound (Sec. II-A) and
#: the strongest current the project's sea models (:data:`sim.sea.CURRENT_MAX`), so that the
#: static and the dynamic analyses see the same current.
DEFAULT_CURRENT_M_S = CURRENT_MAX

_HEADER = ("beaufort", "wind_speed_m_s", "hs_m", "tp_s")


@dataclass(frozen=True)
class SeaState:
    """One point of the intensity scale: collinear wind, waves and current.

    Attributes
    ----------
    wind_speed_m_s : float
        Mean wind speed 10 m above the sea [m/s].
    hs_m : float
        Significant wave height [m].
    tp_s : float
        Peak period [s].
    current_speed_m_s : float
        Current speed [m/s].
    """

    wind_speed_m_s: float
    hs_m: float
    tp_s: float
    current_speed_m_s: float

    def __post_init__(self) -> None:
        for name in ("wind_speed_m_s", "hs_m", "tp_s", "current_speed_m_s"):
            v = check_finite(name, getattr(self, name))
            if v < 0:
                raise ValueError(f"{name}={v:g} is not allowed; it must be >= 0")
            object.__setattr__(self, name, v)


@dataclass(frozen=True)
class IntensityRelation:
    """Wind speed -> sea state, from a relationship file (see the module docstring).

    Attributes
    ----------
    beaufort_numbers : tuple of int
        Beaufort numbers of the rows (consecutive).
    wind_speed_m_s, hs_m, tp_s : tuple of float
        The rows' wind speed [m/s] (strictly increasing), ``H_s`` [m] and ``T_p`` [s].
    current_speed_m_s : float
        The constant current [m/s], in [0, 0.514] (the range the project's sea models).
    source : str
        The file's header comments (where the numbers come from).
    path : str
        Where the table was read from.
    """

    beaufort_numbers: tuple
    wind_speed_m_s: tuple
    hs_m: tuple
    tp_s: tuple
    current_speed_m_s: float = DEFAULT_CURRENT_M_S
    source: str = ""
    path: str = ""

    def __post_init__(self) -> None:
        check_range("current_speed_m_s", self.current_speed_m_s, 0.0, CURRENT_MAX, " m/s")
        n = len(self.beaufort_numbers)
        if n < 2 or not all(len(getattr(self, k)) == n for k in ("wind_speed_m_s", "hs_m", "tp_s")):
            raise ValueError(f"relation={self.path!r}: at least 2 rows with 4 columns are required")

    # --- construction ---------------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | Path, current_speed_m_s: float = DEFAULT_CURRENT_M_S
                  ) -> IntensityRelation:
        """Read a relationship file.

        Raises
        ------
        ValueError
            Naming the file, the line and what is wrong: missing or unreadable file, wrong header,
            a row that is not four numbers, non-consecutive Beaufort numbers, a wind speed that
            does not increase, a negative or non-finite value.
        """
        p = Path(path)
        if not p.is_file():
            raise ValueError(f"relation={str(path)!r} does not exist; give a CSV file with columns "
                             f"{','.join(_HEADER)}")
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"relation={str(path)!r} cannot be read as UTF-8 text "
                             f"({type(exc).__name__}); give a CSV file") from None
        return cls.parse(text, str(p), current_speed_m_s)

    @classmethod
    def default(cls, current_speed_m_s: float = DEFAULT_CURRENT_M_S) -> IntensityRelation:
        """The shipped relation (``sim/data/beaufort_wmo_pm.csv``)."""
        ref = resources.files("sim") / "data" / DEFAULT_RELATION
        return cls.parse(ref.read_text(encoding="utf-8"), str(ref), current_speed_m_s)

    @classmethod
    def parse(cls, text: str, where: str, current_speed_m_s: float = DEFAULT_CURRENT_M_S
              ) -> IntensityRelation:
        """The relation in ``text`` (the file's content; ``where`` names it in errors)."""
        comments, rows, header_seen = [], [], False
        for lineno, raw in enumerate(text.splitlines(), start=1):
            line = raw.strip()
            if not line:
                continue
            if line.startswith("#"):
                if not header_seen:
                    comments.append(line.lstrip("#").strip())
                continue
            if not header_seen:
                if tuple(c.strip() for c in line.split(",")) != _HEADER:
                    raise ValueError(f"relation={where!r} line {lineno}: the header must be "
                                     f"'{','.join(_HEADER)}', not {line[:60]!r}")
                header_seen = True
                continue
            rows.append((lineno, cls._row(line, where, lineno)))
        if not header_seen:
            raise ValueError(f"relation={where!r}: no header line '{','.join(_HEADER)}'")
        if len(rows) < 2:
            raise ValueError(f"relation={where!r}: at least 2 rows are required, found {len(rows)}")
        for (_, a), (lineno, b) in zip(rows, rows[1:], strict=False):
            if b[0] != a[0] + 1:
                raise ValueError(f"relation={where!r} line {lineno}: Beaufort number {b[0]} does "
                                 f"not follow {a[0]}; the numbers must be consecutive")
            if not b[1] > a[1]:
                raise ValueError(f"relation={where!r} line {lineno}: wind speed {b[1]:g} m/s "
                                 f"must be greater than the previous row's {a[1]:g} m/s")
        data = [r for _, r in rows]
        return cls(beaufort_numbers=tuple(r[0] for r in data), wind_speed_m_s=tuple(r[1] for r in data),
                   hs_m=tuple(r[2] for r in data), tp_s=tuple(r[3] for r in data),
                   current_speed_m_s=current_speed_m_s, source="\n".join(comments), path=where)

    @staticmethod
    def _row(line: str, where: str, lineno: int) -> tuple:
        cells = [c.strip() for c in line.split(",")]
        try:
            values = [float(c) for c in cells]
        except ValueError:
            values = []
        if len(cells) != 4 or len(values) != 4:
            raise ValueError(f"relation={where!r} line {lineno}: a row must be four numbers "
                             f"{','.join(_HEADER)}, not {line[:60]!r}")
        if not all(math.isfinite(v) and v >= 0 for v in values):
            raise ValueError(f"relation={where!r} line {lineno}: every value must be finite "
                             f"and >= 0, got {line[:60]!r}")
        if values[0] != int(values[0]):
            raise ValueError(f"relation={where!r} line {lineno}: the Beaufort number "
                             f"{values[0]:g} is not an integer")
        return int(values[0]), values[1], values[2], values[3]

    # --- queries ----------------------------------------------------------------------------------
    @property
    def max_wind_speed_m_s(self) -> float:
        """The strongest wind of the table [m/s] (the top of the intensity scale)."""
        return self.wind_speed_m_s[-1]

    def _check_speed(self, wind_speed_m_s) -> float:
        return check_range("wind_speed_m_s", wind_speed_m_s, 0.0, self.max_wind_speed_m_s, " m/s")

    def at(self, wind_speed_m_s: float) -> SeaState:
        """The sea state at a wind speed in [0, max_wind_speed_m_s] (H_s, T_p interpolated
        linearly; below the first row the first row's sea)."""
        v = self._check_speed(wind_speed_m_s)
        w = np.asarray(self.wind_speed_m_s)
        return SeaState(v, float(np.interp(v, w, self.hs_m)), float(np.interp(v, w, self.tp_s)),
                        self.current_speed_m_s)

    def beaufort(self, wind_speed_m_s: float) -> int:
        """The highest Beaufort number whose wind speed is <= ``wind_speed_m_s`` (the DP
        capability number of a limit); one less than the first row's below it (``-1`` for a
        table starting at 0: not even the calmest row is held)."""
        v = check_finite("wind_speed_m_s", wind_speed_m_s)
        held = [b for b, w in zip(self.beaufort_numbers, self.wind_speed_m_s, strict=True)
                if w <= v * (1 + 1e-9)]
        return held[-1] if held else self.beaufort_numbers[0] - 1

    def describe(self) -> dict:
        """The relation for ``capability.json``'s ``settings``."""
        return {"path": self.path, "current_speed_m_s": self.current_speed_m_s,
                "rows": [{"beaufort": b, "wind_speed_m_s": w, "hs_m": h, "tp_s": t}
                         for b, w, h, t in zip(self.beaufort_numbers, self.wind_speed_m_s,
                                               self.hs_m, self.tp_s, strict=True)],
                "source": self.source}


__all__ = ["DEFAULT_CURRENT_M_S", "DEFAULT_RELATION", "IntensityRelation", "SeaState"]
