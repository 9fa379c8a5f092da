"""The mean environmental wrench on Vereniki at rest, along the intensity scale:
what a quasi-static (Level 1/2 style) capability analysis balances with the jets.

Everything comes from the project's own load models, none is written again here:

* **wind** — :class:`model.wind.WindLoad` (Fossen 2011, eq. 8.22) at the relation's mean wind
  speed, the platform at rest at heading 0 (so the relative wind is the wind);
* **current and waves** — the Morison expression of eq. (2)-(3) (:attr:`model.Platform.morison`)
  with the platform at rest (``nu = 0``), fed with the water's velocity at the corners: the
  relation's current (constant, or the table's at that wind speed) plus the waves'
  draft-averaged orbital velocity of the project's own sea (:class:`sim.sea.IrregularWaves`:
  the relation's ``H_s`` and ``T_p``, its spectrum, band and depth weighting).

What first-order (linear, Airy) Morison waves contribute to the mean
---------------------------------------------------------------------
The orbital velocity ``u_w`` and acceleration ``a_w`` at a cylinder are zero-mean Gaussian
processes (a sum of many harmonics with independent random phases). Of eq. (2):

* the **inertia** term is linear in ``a_w``: its mean is exactly **zero**;
* the **drag** term ``k |U_c + u_w| (U_c + u_w)`` is quadratic: its mean is *not* the current's
  ``k U_c^2``. For collinear waves and current ``E[|X| X]`` with ``X ~ N(U_c, sigma_u^2)`` is
  ``(U_c^2 + sigma_u^2)(2 Phi(U_c/sigma_u) - 1) + 2 U_c sigma_u phi(U_c/sigma_u)``: without a
  current it is zero (the waves push as much back as forth), with a current it grows with the
  wave velocity's standard deviation ``sigma_u`` (about ``2 sqrt(2/pi) U_c sigma_u`` once
  ``sigma_u >> U_c``): **waves raise the mean current drag**, and that is the only mean load the
  model's first-order waves give.

The mean is computed on the model's own force: :attr:`model.Platform.morison` evaluated at the
nodes of a Gauss-Hermite rule in the wave velocity (``U_c + sigma_u xi``, ``xi ~ N(0, 1)``) and
weighted; ``sigma_u`` is the velocity's standard deviation at a cylinder, integrated over the
synthesised band of the sea's spectrum with the sea's depth weights
(:meth:`sim.sea.IrregularWaves.depth_factors`). Every corner sees the same distribution (only
the phase differs), so the three corners' mean forces are equal and, G being their centroid,
give no mean yaw moment. ``tests/capability`` checks the rule against the closed form above and
against the time average of the model's force on a sampled sea.

Mean wave drift (second-order) is **not** included: the project's wave model is first-order and
we have no citable drift coefficients for Vereniki's cylinders; a quasi-static analysis without
it overstates the capability in steep seas, which the README says.
"""

from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np

from model import Platform, VerenikiParams
from model.wind import WindageParams, WindLoad
from sim.sea import GRAVITY, IrregularWaves, SeaConfig

from .relation import IntensityRelation

#: Gauss-Hermite nodes of the wave-velocity average (the kink of |v| v at v = 0 limits the rule
#: to algebraic convergence; 64 nodes agree with the closed form to < 0.1 %).
N_NODES = 64
#: Sub-intervals per relation row of the wind-speed grid on which sigma_u is tabulated.
GRID_PER_ROW = 12
#: Frequencies per band in the sigma_u integral.
N_OMEGA = 801


def wave_kinematics_std(hs: float, tp: float, spectrum: str = "pm",
                        params: VerenikiParams | None = None) -> tuple[float, float]:
    """Standard deviations of the draft-averaged wave velocity [m/s] and acceleration [m/s^2]
    at a cylinder, for the project's sea (:class:`sim.sea.IrregularWaves`) with ``H_s = hs``
    [m] and ``T_p = tp`` [s] over its synthesised band.

    The sea's spectrum scales with ``H_s^2``, so it is built at a reference height that
    :class:`sim.sea.SeaConfig` accepts (the paper's sea is capped at 2.5 m) and scaled.
    """
    params = params if params is not None else VerenikiParams()
    if hs <= 0.0:
        return 0.0, 0.0
    # a non-breaking reference height (steepness <= 1/15, as SeaConfig demands) within its cap
    h_ref = min(1.0, 0.9 * GRAVITY * tp**2 / (15.0 * 2.0 * math.pi))
    waves = IrregularWaves(SeaConfig(hs=h_ref, tp=tp, spectrum=spectrum), 0.0, params)
    omega = np.linspace(waves.edges[0], waves.edges[-1], N_OMEGA)
    s = waves.spectrum(omega)
    fv, fa = waves.depth_factors(omega**2 / GRAVITY)
    scale = hs / h_ref
    sigma_u = math.sqrt(np.trapezoid(s * (omega * fv) ** 2, omega)) * scale
    sigma_a = math.sqrt(np.trapezoid(s * (omega**2 * fa) ** 2, omega)) * scale
    return sigma_u, sigma_a


@functools.lru_cache(maxsize=8)
def _sigma_table(relation: IntensityRelation, spectrum: str, params: VerenikiParams):
    """Wind speeds (0 and a fine grid through the rows) and sigma_u there."""
    rows = np.asarray(relation.wind_speed_m_s)
    grid = [np.linspace(a, b, GRID_PER_ROW, endpoint=False) for a, b in zip(rows[:-1], rows[1:],
                                                                            strict=True)]
    V = np.unique(np.concatenate([[0.0], *grid, rows[-1:]]))
    sig = [wave_kinematics_std(s.hs_m, s.tp_s, spectrum, params)[0]
           for s in map(relation.at, V)]
    return V, np.asarray(sig)


class MeanLoads:
    """The mean environmental wrench on the platform at rest, heading 0, in {B}.

    Parameters
    ----------
    relation : IntensityRelation
        The intensity scale (wind speed -> ``H_s``, ``T_p`` and the current).
    platform : model.Platform, optional
        The model whose Morison expression gives the current and wave loads.
    windage : model.wind.WindageParams, optional
        The wind load's aerodynamic assumptions.
    wave_spectrum : str
        ``"pm"`` or ``"jonswap"`` (:class:`sim.sea.SeaConfig`).

    Attributes
    ----------
    function : casadi.Function
        ``mean_load(V, beta) -> (tau, tau_wind, tau_water)``: the total mean wrench and its wind
        and water (current + waves) parts [N, N, N m] for the wind speed ``V`` [m/s] in
        [0, max] and the direction the environment goes towards, ``beta`` [rad] in {B}.
    sigma_u : casadi.Function
        ``V -> sigma_u`` [m/s]: the waves' velocity standard deviation at a cylinder (linear
        between the tabulated wind speeds).
    current : casadi.Function
        ``V -> U_c`` [m/s]: the current at that wind speed (the relation's, exact: every row is
        a node of the grid).
    """

    def __init__(self, relation: IntensityRelation, platform: Platform | None = None,
                 windage: WindageParams | None = None, wave_spectrum: str = "pm"):
        self.relation = relation
        self.platform = platform if platform is not None else Platform()
        self.wind_load = WindLoad(self.platform.params, windage)
        self.wave_spectrum = wave_spectrum
        grid, sig = _sigma_table(relation, wave_spectrum, self.platform.params)
        self.sigma_u = ca.interpolant("sigma_u", "linear", [grid.tolist()], sig.tolist())
        self.current = ca.interpolant("current", "linear", [grid.tolist()],
                                      np.atleast_1d(relation.current_at(grid)).tolist())
        xi, w = np.polynomial.hermite_e.hermegauss(N_NODES)
        self._nodes, self._weights = xi, w / w.sum()

        V = ca.SX.sym("V")
        beta = ca.SX.sym("beta")
        tau_wind = self.wind_load.function(0.0, ca.DM.zeros(3), V, beta)[0]
        tau_water = self._water_expr(self.sigma_u(V), self.current(V), beta)
        self.function = ca.Function("mean_load", [V, beta],
                                    [tau_wind + tau_water, tau_wind, tau_water],
                                    ["V", "beta"], ["tau", "tau_wind", "tau_water"])

    def _water_expr(self, sigma, uc, beta):
        """Mean of the model's Morison wrench at rest over the Gaussian wave velocity about the
        current ``uc`` [m/s]."""
        e = ca.vertcat(ca.cos(beta), ca.sin(beta))
        zero_nu, zero_a = ca.DM.zeros(3), ca.DM.zeros(2, 3)
        tau = 0
        # the inertia term is linear in the acceleration, whose mean is zero: a = 0 at every node
        for x, w in zip(self._nodes, self._weights, strict=True):
            vb = ca.repmat((uc + sigma * x) * e, 1, 3)
            tau += w * self.platform.morison(zero_nu, vb, zero_a)[0]
        return tau

    def __call__(self, wind_speed_m_s: float, beta: float) -> np.ndarray:
        """The total mean wrench [X, Y, N] in {B} (NumPy, shape (3,))."""
        return np.asarray(self.function(wind_speed_m_s, beta)[0]).reshape(3)

    def parts(self, wind_speed_m_s: float, beta: float) -> dict:
        """The mean wrench and its parts [N, N, N m]: ``wind``, ``current`` (the current's
        drag without waves), ``waves`` (what the waves add to the drag's mean) and ``total``;
        ``sigma_u_m_s`` the waves' velocity standard deviation."""
        tau, tau_wind, tau_water = (np.asarray(t).reshape(3)
                                    for t in self.function(wind_speed_m_s, beta))
        uc = self.current(wind_speed_m_s)
        current = np.asarray(self._water_expr(ca.DM(0.0), uc, float(beta))).reshape(3)
        return {"total": tau, "wind": tau_wind, "current": current,
                "waves": tau_water - current,
                "sigma_u_m_s": float(self.sigma_u(wind_speed_m_s)), "current_m_s": float(uc)}


__all__ = ["N_NODES", "MeanLoads", "wave_kinematics_std"]
