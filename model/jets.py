"""The water jets: first-order lags with the plant's hard limits (eq. 1) and the power curve.

The thrust -> shaft power curve has one source, a CSV table (``model/data/jet_power_curve.csv`` by
default, or a user's file), and two views: a linear interpolant for the energy metric E and a
smooth CasADi B-spline of the same table that an optimiser can differentiate.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from .params import VerenikiParams

DEFAULT_POWER_CURVE = "jet_power_curve.csv"


def wrap_to_pi(angle):
    """Wrap an angle (CasADi or NumPy) to (-pi, pi]: the shortest way between two jet angles."""
    if isinstance(angle, (ca.SX, ca.MX, ca.DM)):
        return ca.atan2(ca.sin(angle), ca.cos(angle))
    return np.arctan2(np.sin(angle), np.cos(angle))


def wrap_angle(angle: float) -> float:
    """:func:`wrap_to_pi` of one angle by the C library's ``atan2``, ``sin`` and ``cos``: what
    the exported C controller computes, to the bit. NumPy's vectorised ``arctan2`` (and its
    ``sin`` and ``cos``) may differ from them in the last place, and which of its kernels runs
    depends on the CPU, so a controller whose state passes through a wrap uses this one."""
    return math.atan2(math.sin(angle), math.cos(angle))


def jet_lag(J, phi, J_des, phi_des, p: VerenikiParams, limited: bool = True):
    """Right-hand side of the jet dynamics, eq. (1), as CasADi expressions.

    Parameters
    ----------
    J, phi : casadi.SX or casadi.MX
        Actual thrusts [N] and angles [rad] of the three jets, shape (3, 1).
    J_des, phi_des : casadi.SX or casadi.MX
        Commanded thrusts [N] and angles [rad], shape (3, 1).
    p : VerenikiParams
        Time constants and limits.
    limited : bool
        ``True`` (the plant): the commanded thrust is clipped to [J_min, J_max], the jet turns the
        shortest way to the commanded angle and its rate saturates at ``phi_rate_max``.
        ``False`` (for optimisers that impose the limits as constraints): the plain linear lags
        with unwrapped angles, smooth everywhere.

    Returns
    -------
    (J_dot, phi_dot) : tuple of casadi expressions, each (3, 1)
    """
    if not limited:
        return (J_des - J) / p.tau_J, (phi_des - phi) / p.tau_phi
    J_cmd = ca.fmin(ca.fmax(J_des, p.J_min), p.J_max)
    J_dot = (J_cmd - J) / p.tau_J
    rate = wrap_to_pi(phi_des - phi) / p.tau_phi
    phi_dot = ca.fmin(ca.fmax(rate, -p.phi_rate_max), p.phi_rate_max)
    return J_dot, phi_dot


class PowerCurve:
    """Jet thrust -> shaft power curve, loaded from a two-column CSV (thrust N, power W).

    Lines starting with ``#`` are comments; a header line ``thrust_N,power_W`` is required.

    Parameters
    ----------
    path : str or Path, optional
        The CSV file; default the curve shipped with the package.

    Raises
    ------
    ValueError
        If the file is missing, malformed, not strictly increasing in thrust, or has a negative
        power.

    Attributes
    ----------
    thrust_N, power_W : numpy.ndarray
        The table's columns.
    path : str
        Where the table was read from.
    """

    def __init__(self, path: str | Path | None = None):
        if path is None:
            ref = resources.files("model") / "data" / DEFAULT_POWER_CURVE
            text = ref.read_text()
            self.path = str(ref)
        else:
            p = Path(path)
            if not p.is_file():
                raise ValueError(f"power_curve={str(path)!r} does not exist; give a CSV file "
                                 "with columns thrust_N,power_W")
            try:
                text = p.read_text(encoding="utf-8")
            except UnicodeDecodeError as exc:
                raise ValueError(f"power_curve={str(path)!r} is not a text CSV file (byte "
                                 f"{exc.object[exc.start]:#04x} at offset {exc.start} is not "
                                 "UTF-8); give a CSV file with columns thrust_N,power_W") from None
            except OSError as exc:
                raise ValueError(f"power_curve={str(path)!r} cannot be read "
                                 f"({exc.strerror or exc}); give a readable CSV file") from None
            self.path = str(p)
        self.thrust_N, self.power_W = self._parse(text, self.path)
        self._smooth = None

    @staticmethod
    def _parse(text: str, where: str) -> tuple[np.ndarray, np.ndarray]:
        lines = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
        if not lines or lines[0].replace(" ", "") != "thrust_N,power_W":
            raise ValueError(f"power_curve={where!r}: the first non-comment line must be the "
                             "header 'thrust_N,power_W'")
        try:
            data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
        except ValueError:
            raise ValueError(f"power_curve={where!r}: every row must be two numbers") from None
        if data.ndim != 2 or data.shape[1] != 2 or data.shape[0] < 4:
            raise ValueError(f"power_curve={where!r}: at least 4 rows of two numbers are required")
        T, P = data[:, 0], data[:, 1]
        if not (np.all(np.isfinite(data)) and np.all(np.diff(T) > 0) and np.all(P >= 0)):
            raise ValueError(f"power_curve={where!r}: thrust must increase strictly and power "
                             "must be finite and >= 0")
        return T, P

    def power(self, J) -> np.ndarray:
        """Shaft power [W] at thrust ``J`` [N] by linear interpolation (the metric's view).

        Thrust outside the table is held at the table's ends.
        """
        return np.interp(np.asarray(J, dtype=float), self.thrust_N, self.power_W)

    def smooth(self) -> ca.Function:
        """Smooth CasADi view: cubic B-spline ``P(J)`` [N -> W] through the same table.

        Differentiable twice, for optimisers; evaluated outside the table it extrapolates.
        """
        if self._smooth is None:
            self._smooth = ca.interpolant("jet_power", "bspline", [self.thrust_N.tolist()],
                                          self.power_W.tolist())
        return self._smooth
