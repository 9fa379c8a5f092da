"""Physical parameters of the platform Vereniki (Tsopelakos & Papadopoulos, TCST 2016, Sec. II).

Every value the paper gives is a field; quantities the paper implies are derived properties
(see ``docs/architecture.md``): the freeboard ``h`` from the paper's added mass ``m_a`` through
eq. (6), the diagonal of ``M`` (eq. 6), the jet positions and the Morison drag factor of eq. (2).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .validation import check_finite, check_positive, check_range


@dataclass(frozen=True)
class VerenikiParams:
    """Parameters of the platform, its hydrodynamics and its three water jets.

    Attributes
    ----------
    m : float
        Rigid-body mass [kg]; paper: 425e3.
    I_zz : float
        Rigid-body yaw moment of inertia about G [kg m^2]; paper: 1.8159e8.
    m_a_paper : float
        Added mass of one double cylinder [kg], negative by the paper's sign convention
        (eq. 6); paper: -7.791e4. Only used to derive the freeboard ``h``; the added mass
        used by the model is recomputed from the geometry (:attr:`m_a`).
    rho : float
        Water density [kg/m^3]; paper: 1025.
    C_a : float
        Added-mass coefficient [-]; paper: 0.55.
    C_d : float
        Drag coefficient [-]; paper: 0.8.
    R_uc, H_uc : float
        Radius and height of the upper cylinder section [m]; paper: 2.2, 6.3.
    R_lc, H_lc : float
        Radius and height of the lower cylinder section [m]; paper: 3.4, 3.0.
    d_AG : float
        Distance from the centroid G to corner A [m]; paper: 26.694.
    d_BD : float
        Half the base BC of the isosceles triangle [m]; paper: 18.241.
    tau_J : float
        Jet thrust time constant of eq. (1) [s]; paper: 2.
    tau_phi : float
        Jet angle time constant of eq. (1) [s]; paper: 1.
    J_max : float
        Upper thrust limit of one jet [N]; paper: 20 kN.
    J_min : float
        Lower thrust limit of one jet [N] (the paper: "thrust is never set to zero"; its
        Fig. 6 starts a jet at 10 N, which we take as the idle thrust).
    phi_rate_max : float
        Jet slew-rate limit [rad/s]; paper: 0.84.
    a_parasitic : float
        Exponent of the parasitic-thrust factor of eq. (11) [1/rad]; paper: 0.735.
    """

    m: float = 425e3
    I_zz: float = 1.8159e8
    m_a_paper: float = -7.791e4
    rho: float = 1025.0
    C_a: float = 0.55
    C_d: float = 0.8
    R_uc: float = 2.2
    H_uc: float = 6.3
    R_lc: float = 3.4
    H_lc: float = 3.0
    d_AG: float = 26.694
    d_BD: float = 18.241
    tau_J: float = 2.0
    tau_phi: float = 1.0
    J_max: float = 20e3
    J_min: float = 10.0
    phi_rate_max: float = 0.84
    a_parasitic: float = 0.735
    # Filled in __post_init__; not part of the constructor.
    _h: float = field(init=False, repr=False, compare=False, default=float("nan"))

    def __post_init__(self) -> None:
        for name in ("m", "I_zz", "rho", "C_a", "C_d", "R_uc", "H_uc", "R_lc", "H_lc",
                     "d_AG", "d_BD", "tau_J", "tau_phi", "J_max", "phi_rate_max"):
            check_positive(name, getattr(self, name))
        check_finite("a_parasitic", self.a_parasitic)
        if self.a_parasitic < 0:
            raise ValueError(f"a_parasitic={self.a_parasitic:g} is not allowed; it must be >= 0 1/rad")
        check_range("J_min", self.J_min, 0.0, self.J_max, " N", low_open=True, high_open=True)
        m_a = check_finite("m_a_paper", self.m_a_paper)
        if m_a >= 0:
            raise ValueError(f"m_a_paper={m_a:g} kg is not allowed; the paper's added mass is "
                             "negative (eq. 6), it must be < 0 kg")
        # eq. (6): m_a = -rho*pi*C_a*(R_uc^2 (H_uc - h) + R_lc^2 H_lc)  ->  solve for h
        vol_uc = -m_a / (self.rho * math.pi * self.C_a) - self.R_lc**2 * self.H_lc
        h = self.H_uc - vol_uc / self.R_uc**2
        if not 0.0 <= h < self.H_uc:
            # name what the user changed (C_a=1e9 is the culprit, not the default m_a_paper)
            given = [n for n in _FREEBOARD_INPUTS
                     if getattr(self, n) != _DEFAULTS[n]] or ["m_a_paper"]
            values = ", ".join(f"{n}={getattr(self, n):g}" for n in given)
            raise ValueError(f"{values} is not allowed: with eq. (6) it implies a freeboard "
                             f"h={h:g} m outside [0, H_uc={self.H_uc:g}) m; choose "
                             f"{', '.join(_FREEBOARD_INPUTS)} so that the upper cylinder is "
                             "partly submerged")
        object.__setattr__(self, "_h", h)

    # --- derived quantities (docs/architecture.md) -------------------------------------------------------
    @property
    def h(self) -> float:
        """Freeboard: height of the upper cylinder above water [m], implied by eq. (6)."""
        return self._h

    @property
    def submerged_volume_term(self) -> float:
        """R_uc^2 (H_uc - h) + R_lc^2 H_lc [m^3 / pi] of eqs. (2) and (6)."""
        return self.R_uc**2 * (self.H_uc - self.h) + self.R_lc**2 * self.H_lc

    @property
    def m_a(self) -> float:
        """Added mass of one double cylinder [kg] (negative, eq. 6), from the geometry."""
        return -self.rho * math.pi * self.C_a * self.submerged_volume_term

    @property
    def d_DG(self) -> float:
        """Distance from G to the midpoint D of the base BC [m]; G is the centroid."""
        return self.d_AG / 2.0

    @property
    def m11(self) -> float:
        """Surge and sway entry of M: m - 3 m_a [kg] (eq. 6)."""
        return self.m - 3.0 * self.m_a

    @property
    def m33(self) -> float:
        """Yaw entry of M: I_zz - (d_AG^2 + 2 d_BD^2 + 2 d_DG^2) m_a [kg m^2] (eq. 6)."""
        return self.I_zz - (self.d_AG**2 + 2 * self.d_BD**2 + 2 * self.d_DG**2) * self.m_a

    @property
    def M(self) -> np.ndarray:
        """Mass and added-mass matrix diag(m - 3 m_a, m - 3 m_a, m33) [kg, kg, kg m^2]."""
        return np.diag([self.m11, self.m11, self.m33])

    @property
    def drag_factor(self) -> float:
        """Morison drag factor C_d rho (R_uc (H_uc - h) + R_lc H_lc) [N s^2/m^2] per corner (eq. 2)."""
        return self.C_d * self.rho * (self.R_uc * (self.H_uc - self.h) + self.R_lc * self.H_lc)

    @property
    def inertia_factor(self) -> float:
        """C_a pi rho (R_uc^2 (H_uc - h) + R_lc^2 H_lc) = -m_a [kg] per corner (eq. 2)."""
        return -self.m_a

    @property
    def jet_positions(self) -> np.ndarray:
        """Body positions (x_i, y_i) of the jets A, B, C [m], shape (3, 2).

        A = (d_AG, 0), B = (-d_DG, d_BD), C = (-d_DG, -d_BD) (docs/architecture.md).
        """
        return np.array([[self.d_AG, 0.0], [-self.d_DG, self.d_BD], [-self.d_DG, -self.d_BD]])

    @property
    def jet_capacity(self) -> float:
        """Total thrust of the three jets at their upper limit [N]."""
        return 3.0 * self.J_max

    def with_mass_factor(self, factor: float) -> VerenikiParams:
        """Copy with the rigid-body mass and inertia scaled by ``factor`` (> 0).

        The hydrodynamic added mass is unchanged: a load carried on deck does not change the
        submerged geometry in this planar model. Used by the mass-robustness study (Tables VII-IX).
        """
        f = check_positive("mass_factor", factor)
        if not (math.isfinite(self.m * f) and math.isfinite(self.I_zz * f)):
            raise ValueError(f"mass_factor={f:g} is not allowed: the plant's mass and inertia "
                             "would not be finite numbers")
        return dataclasses.replace(self, m=self.m * f, I_zz=self.I_zz * f)

    def replace(self, **changes) -> VerenikiParams:
        """Validated copy with some fields changed.

        Raises
        ------
        ValueError
            For a name that is not a parameter (listing the parameters), or a value out of range.
        """
        names = [f.name for f in dataclasses.fields(self) if f.init]
        unknown = sorted(set(changes) - set(names))
        if unknown:
            raise ValueError(f"{unknown[0]!r} is not a parameter of VerenikiParams; allowed: "
                             f"{', '.join(names)}")
        return dataclasses.replace(self, **changes)


#: The fields eq. (6) derives the freeboard h from (named when h comes out impossible).
_FREEBOARD_INPUTS = ("m_a_paper", "rho", "C_a", "R_uc", "H_uc", "R_lc", "H_lc")
_DEFAULTS = {f.name: f.default for f in dataclasses.fields(VerenikiParams) if f.init}
