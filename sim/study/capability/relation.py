"""The intensity scale of the capability analysis: one number, the wind speed, sets the wind, the
sea and the current together.

A relationship file (CSV, comments ``#``) lists per Beaufort number the wind speed [m/s], the
significant wave height ``H_s`` [m] and peak period ``T_p`` [s] of the sea that goes with it and,
optionally, the current [m/s]. Two are shipped (:data:`RELATIONS`, by short name):

* ``dnv`` (default), ``sim/data/dnv_st_0111_table_2_1.csv``: DNV-ST-0111 (2021) Table 2-1, the
  standard's environment per DP capability number, with its current;
* ``pm``, ``sim/data/beaufort_wmo_pm.csv``: WMO Beaufort upper wind limits with a fully developed
  Pierson-Moskowitz sea, without a current.

Between rows ``H_s``, ``T_p`` and the current are interpolated linearly in the wind speed, so a
limit may fall between Beaufort numbers. The current follows the table's column; a relation
without one, or an explicit current, holds it constant (:data:`DEFAULT_CURRENT_M_S` by default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from model.validation import check_finite, check_range
from sim.sea import CURRENT_MAX, CURRENT_MAX_LIMIT

#: The shipped relationship files (in ``sim/data``) by their short names (``--relation NAME``).
RELATIONS = {"dnv": "dnv_st_0111_table_2_1.csv", "pm": "beaufort_wmo_pm.csv"}
#: The default relation: DNV-ST-0111's Table 2-1.
DEFAULT_RELATION_NAME = "dnv"
DEFAULT_RELATION = RELATIONS[DEFAULT_RELATION_NAME]

#: The constant current of a relation without a current column [m/s]: 0.514 m/s = 1 kn, the
#: paper's bound (Sec. II-A, :data:`sim.sea.CURRENT_MAX`).
DEFAULT_CURRENT_M_S = CURRENT_MAX
#: The strongest current a capability analysis accepts [m/s] (:data:`sim.sea.CURRENT_MAX_LIMIT`).
CURRENT_LIMIT_M_S = CURRENT_MAX_LIMIT

_HEADER = ("beaufort", "wind_speed_m_s", "hs_m", "tp_s")
#: The header of a relation with a current column.
_HEADER_CURRENT = (*_HEADER, "current_m_s")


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
    current_speed_m_s : float or None
        The constant current [m/s], in [0, 1]; ``None``: the current follows ``current_m_s``
        (a relation without that column then holds :data:`DEFAULT_CURRENT_M_S`).
    current_m_s : tuple of float
        The rows' current [m/s], each in [0, 1]; empty for a relation without a current column.
    source : str
        The file's header comments (where the numbers come from).
    path : str
        Where the table was read from.
    """

    beaufort_numbers: tuple
    wind_speed_m_s: tuple
    hs_m: tuple
    tp_s: tuple
    current_speed_m_s: float | None = None
    source: str = ""
    path: str = ""
    current_m_s: tuple = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "current_m_s", tuple(float(c) for c in self.current_m_s))
        if self.current_speed_m_s is None and not self.current_m_s:
            object.__setattr__(self, "current_speed_m_s", DEFAULT_CURRENT_M_S)
        if self.current_speed_m_s is not None:
            check_range("current_speed_m_s", self.current_speed_m_s, 0.0, CURRENT_LIMIT_M_S, " m/s")
        n = len(self.beaufort_numbers)
        if n < 2 or not all(len(getattr(self, k)) == n for k in ("wind_speed_m_s", "hs_m", "tp_s")):
            raise ValueError(f"relation={self.path!r}: at least 2 rows with 4 columns are required")
        if self.current_m_s and len(self.current_m_s) != n:
            raise ValueError(f"relation={self.path!r}: {len(self.current_m_s)} currents for {n} rows")
        for c in self.current_m_s:
            check_range("current_m_s", c, 0.0, CURRENT_LIMIT_M_S, " m/s")

    # --- construction ---------------------------------------------------------------------------
    @classmethod
    def named(cls, name_or_path: str | Path | None, current_speed_m_s: float | None = None
              ) -> IntensityRelation:
        """A shipped relation by its short name (:data:`RELATIONS`), or a file; ``None``: the
        default (DNV-ST-0111 Table 2-1).

        Raises
        ------
        ValueError
            For a name that is neither a shipped relation nor an existing file, and as
            :meth:`from_file`.
        """
        name = DEFAULT_RELATION_NAME if name_or_path is None else str(name_or_path)
        if name in RELATIONS:
            return cls.shipped(RELATIONS[name], current_speed_m_s)
        if not Path(name).is_file():
            raise ValueError(f"relation={name!r} is neither a shipped relation "
                             f"({', '.join(RELATIONS)}) nor an existing CSV file")
        return cls.from_file(name, current_speed_m_s)

    @classmethod
    def from_file(cls, path: str | Path, current_speed_m_s: float | None = None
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
    def default(cls, current_speed_m_s: float | None = None) -> IntensityRelation:
        """The default relation (``sim/data/dnv_st_0111_table_2_1.csv``)."""
        return cls.shipped(DEFAULT_RELATION, current_speed_m_s)

    @classmethod
    def shipped(cls, filename: str, current_speed_m_s: float | None = None) -> IntensityRelation:
        """A relation shipped in ``sim/data`` by its file name (named ``sim/data/<file>``, the
        same wherever the package is installed, so that a result does not carry the install's
        path)."""
        ref = resources.files("sim") / "data" / filename
        return cls.parse(ref.read_text(encoding="utf-8"), f"sim/data/{filename}",
                         current_speed_m_s)

    @classmethod
    def parse(cls, text: str, where: str, current_speed_m_s: float | None = None
              ) -> IntensityRelation:
        """The relation in ``text`` (the file's content; ``where`` names it in errors)."""
        comments, rows, header = [], [], None
        for lineno, raw in enumerate(text.splitlines(), start=1):
            line = raw.strip()
            if not line:
                continue
            if line.startswith("#"):
                if header is None:
                    comments.append(line.lstrip("#").strip())
                continue
            if header is None:
                header = tuple(c.strip() for c in line.split(","))
                if header not in (_HEADER, _HEADER_CURRENT):
                    raise ValueError(f"relation={where!r} line {lineno}: the header must be "
                                     f"'{','.join(_HEADER)}' or '{','.join(_HEADER_CURRENT)}', "
                                     f"not {line[:60]!r}")
                continue
            rows.append((lineno, cls._row(line, where, lineno, header)))
        if header is None:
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
                   current_speed_m_s=current_speed_m_s, source="\n".join(comments), path=where,
                   current_m_s=tuple(r[4] for r in data) if len(header) == 5 else ())

    @staticmethod
    def _row(line: str, where: str, lineno: int, header: tuple = _HEADER) -> tuple:
        cells = [c.strip() for c in line.split(",")]
        try:
            values = [float(c) for c in cells]
        except ValueError:
            values = []
        n = len(header)
        if len(cells) != n or len(values) != n:
            raise ValueError(f"relation={where!r} line {lineno}: a row must be "
                             f"{'four' if n == 4 else 'five'} numbers "
                             f"{','.join(header)}, not {line[:60]!r}")
        if not all(math.isfinite(v) and v >= 0 for v in values):
            raise ValueError(f"relation={where!r} line {lineno}: every value must be finite "
                             f"and >= 0, got {line[:60]!r}")
        if values[0] != int(values[0]):
            raise ValueError(f"relation={where!r} line {lineno}: the Beaufort number "
                             f"{values[0]:g} is not an integer")
        if n == 5 and values[4] > CURRENT_LIMIT_M_S:
            raise ValueError(f"relation={where!r} line {lineno}: the current {values[4]:g} m/s "
                             f"is above the {CURRENT_LIMIT_M_S:g} m/s the sea models")
        return (int(values[0]), *values[1:])

    # --- queries ----------------------------------------------------------------------------------
    @property
    def max_wind_speed_m_s(self) -> float:
        """The strongest wind of the table [m/s] (the top of the intensity scale)."""
        return self.wind_speed_m_s[-1]

    def _check_speed(self, wind_speed_m_s) -> float:
        return check_range("wind_speed_m_s", wind_speed_m_s, 0.0, self.max_wind_speed_m_s, " m/s")

    @property
    def current_follows_table(self) -> bool:
        """``True`` when the current follows the table's column (no constant current given)."""
        return self.current_speed_m_s is None

    def current_at(self, wind_speed_m_s):
        """The current [m/s] at wind speeds in [0, max_wind_speed_m_s] (the constant, or the
        column interpolated linearly; below the first row the first row's)."""
        if not self.current_follows_table:
            return np.full(np.shape(wind_speed_m_s), self.current_speed_m_s)[()]
        return np.interp(wind_speed_m_s, self.wind_speed_m_s, self.current_m_s)

    def at(self, wind_speed_m_s: float) -> SeaState:
        """The sea state at a wind speed in [0, max_wind_speed_m_s] (H_s, T_p and a tabulated
        current interpolated linearly; below the first row the first row's)."""
        v = self._check_speed(wind_speed_m_s)
        w = np.asarray(self.wind_speed_m_s)
        return SeaState(v, float(np.interp(v, w, self.hs_m)), float(np.interp(v, w, self.tp_s)),
                        float(self.current_at(v)))

    def current_label(self) -> str:
        """The current in words, for reports and titles."""
        if not self.current_follows_table:
            return f"current {self.current_speed_m_s:g} m/s (constant)"
        lo, hi = min(self.current_m_s), max(self.current_m_s)
        return f"current {lo:g}-{hi:g} m/s (the table's)"

    def beaufort(self, wind_speed_m_s: float) -> int:
        """The highest Beaufort number whose wind speed is <= ``wind_speed_m_s`` (the DP
        capability number of a limit); one less than the first row's below it (``-1`` for a
        table starting at 0: not even the calmest row is held)."""
        v = check_finite("wind_speed_m_s", wind_speed_m_s)
        held = [b for b, w in zip(self.beaufort_numbers, self.wind_speed_m_s, strict=True)
                if w <= v * (1 + 1e-9)]
        return held[-1] if held else self.beaufort_numbers[0] - 1

    @classmethod
    def from_description(cls, described: dict) -> IntensityRelation:
        """The relation :meth:`describe` wrote (a stored ``capability.json``'s
        ``settings.relation``)."""
        rows = described["rows"]
        return cls(tuple(r["beaufort"] for r in rows), tuple(r["wind_speed_m_s"] for r in rows),
                   tuple(r["hs_m"] for r in rows), tuple(r["tp_s"] for r in rows),
                   current_speed_m_s=described.get("current_speed_m_s"),
                   source=described.get("source", ""), path=described.get("path", ""),
                   current_m_s=(tuple(r["current_m_s"] for r in rows)
                                if "current_m_s" in rows[0] else ()))

    def describe(self) -> dict:
        """The relation for ``capability.json``'s ``settings`` (read back by
        :meth:`from_description`)."""
        rows = [{"beaufort": b, "wind_speed_m_s": w, "hs_m": h, "tp_s": t}
                for b, w, h, t in zip(self.beaufort_numbers, self.wind_speed_m_s, self.hs_m,
                                      self.tp_s, strict=True)]
        for row, c in zip(rows, self.current_m_s, strict=False):
            row["current_m_s"] = c
        return {"path": self.path, "current_speed_m_s": self.current_speed_m_s,
                "current": "table" if self.current_follows_table else "constant",
                "rows": rows, "source": self.source}


__all__ = ["CURRENT_LIMIT_M_S", "DEFAULT_CURRENT_M_S", "DEFAULT_RELATION", "DEFAULT_RELATION_NAME",
           "RELATIONS", "IntensityRelation", "SeaState"]
