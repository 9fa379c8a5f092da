"""Controllers by name, with everything the rest of the project needs to know of each.

A factory has the signature ``factory(platform, problem, **settings) -> Controller`` where
``platform`` is the controller's (nominal) :class:`model.Platform`, ``problem`` an
:class:`ocp.interface.ControlProblem` and ``settings`` overrides of the controller's ``*Config``
fields. Built-in controllers are imported lazily so that asking for one does not build the others.

Each controller has one :class:`ControllerInfo`: its label in tables and legends, its colour in
every figure, whether it allocates a desired wrench to the jets (so that the parasitic-thrust
reduction of eq. (11) applies), a rough relative cost of a run (the study scheduler runs the
longest first) and what its ``aggressiveness`` setting scales. Reports, notebooks and the CLI
read these from here and nowhere else.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass

from model.validation import did_you_mean

from .guard import REQUEST_LIMIT_FACTOR, check_request_limit_factor, guard

#: Colour of a controller that has none registered.
DEFAULT_COLOR = "tab:gray"
#: Relative cost of a run of a controller that has no cost hint.
DEFAULT_COST_HINT = 2.0


@dataclass(frozen=True)
class ControllerInfo:
    """What the project knows of one controller.

    Attributes
    ----------
    name : str
        Registry name (``--controller NAME``).
    factory : str or callable
        ``"module:function"`` (imported on first use) or the factory itself.
    description : str
        One line for ``vereniki list``.
    label : str
        Name in tables, legends and generated sentences.
    color : str
        Matplotlib colour, the same in every figure.
    allocates : bool
        ``True`` when the controller computes a desired wrench and allocates it to the jets:
        the parasitic-thrust reduction (eq. 11) and the ``parasitic`` setting apply.
    cost_hint : float
        Rough CPU cost of a run relative to MB-PID (1) [-]; longest runs are scheduled first.
    aggressiveness : str or None
        What the ``aggressiveness`` setting scales (the controller's ``*Config.scaled``), or
        ``None`` when it has no such setting.
    request_limit_factor : float
        The command guard refuses a finite thrust request above this many ``J_max`` [-] as a
        broken command and holds the jets (:mod:`ocp.guard`). Default
        :data:`ocp.guard.REQUEST_LIMIT_FACTOR` (100): a shipped controller asks for at most
        about 1.5 J_max, so a request beyond is a bug, not a law. ``math.inf`` saturates every
        finite request to the bounds instead: only for a variant that reproduces a simulation
        that did so (``bs-paper``); non-finite requests are refused either way.
    study_settings : tuple of (str, value)
        Settings every study run of the controller (``sim.study``: campaigns, ``reproduce``,
        the capability analysis) gets unless the study's own settings say otherwise. The
        NMPC's is its real-time mode (``mode="rti"``): within 2 % of the converged NMPC's E, G
        and PI in the sea, at under a third of its CPU (``benchmarks/nmpc_rti_match.py``).
    config : str or None
        ``"module:Class"`` of the frozen dataclass the factory builds from the settings (what
        ``--set KEY=VALUE`` may name, each field documented in its docstring; ``vereniki list
        --settings``), or ``None`` when unknown.
    """

    name: str
    factory: str | Callable
    description: str = ""
    label: str = ""
    color: str = DEFAULT_COLOR
    allocates: bool = True
    cost_hint: float = DEFAULT_COST_HINT
    aggressiveness: str | None = None
    request_limit_factor: float = REQUEST_LIMIT_FACTOR
    study_settings: tuple = ()
    config: str | None = None

    def __post_init__(self) -> None:
        if not self.name or not isinstance(self.name, str):
            raise ValueError(f"name={self.name!r} is not a valid controller name; use a "
                             "non-empty string")
        if not (callable(self.factory) or (isinstance(self.factory, str) and ":" in self.factory)):
            raise ValueError(f"factory={self.factory!r} is not a callable or 'module:function'")
        if not self.label:
            object.__setattr__(self, "label", self.name)
        if not (isinstance(self.cost_hint, (int, float)) and self.cost_hint > 0):
            raise ValueError(f"cost_hint={self.cost_hint!r} is not allowed; use a number > 0")
        object.__setattr__(self, "request_limit_factor",
                           check_request_limit_factor(self.request_limit_factor))
        try:
            object.__setattr__(self, "study_settings",
                               tuple((str(k), v) for k, v in dict(self.study_settings).items()))
        except (TypeError, ValueError):
            raise ValueError(f"study_settings={self.study_settings!r} is not allowed; give "
                             "(name, value) pairs") from None

    def load_factory(self) -> Callable:
        """The factory, imported if it is given as ``"module:function"``."""
        if callable(self.factory):
            return self.factory
        mod, attr = self.factory.split(":")
        return getattr(importlib.import_module(mod), attr)


# The labels are those of the report's tables and conclusions (metrics.json keeps them).
_BUILTIN: dict[str, ControllerInfo] = {c.name: c for c in (
    ControllerInfo("mbpid", "ocp.classical.mbpid:make_mbpid",
                   "model-based PID of eq. (77) with pseudo-inverse allocation",
                   config="ocp.classical.mbpid:MBPIDConfig",
                   label="MB-PID", color="tab:green", cost_hint=1.0,
                   aggressiveness="the PID gains' bandwidth (MBPIDConfig.scaled)"),
    ControllerInfo("lmpc", "ocp.lmpc.controller:make_lmpc",
                   "Laguerre MPC of Sec. IV-B (eqs. 75-100) with pinv allocation",
                   config="ocp.lmpc.config:LaguerreMPCConfig",
                   label="MPC (Laguerre)", color="tab:blue", cost_hint=2.0,
                   aggressiveness="the design-model loop's time scale (LaguerreMPCConfig.scaled)"),
    ControllerInfo("lmpc+qp", "ocp.lmpc.constrained:make_lmpc_qp",
                   "Laguerre MPC with the OSQP thrust allocation",
                   config="ocp.lmpc.config:LaguerreMPCConfig",
                   label="lmpc+qp", color="tab:cyan", cost_hint=2.0,
                   aggressiveness="as for lmpc (LaguerreMPCConfig.scaled)"),
    ControllerInfo("lmpc-constrained", "ocp.lmpc.constrained:make_lmpc_constrained",
                   "Laguerre MPC with eta from an OSQP QP: jets' capacity and wrench-rate "
                   "constraints",
                   config="ocp.lmpc.constrained:ConstrainedLaguerreMPCConfig",
                   label="lmpc-constrained", color="tab:olive", cost_hint=2.0,
                   aggressiveness="as for lmpc (LaguerreMPCConfig.scaled)"),
    ControllerInfo("bs", "ocp.classical.backstepping:make_backstepping",
                   "backstepping of Sec. IV-A, AD derivatives, allocation",
                   config="ocp.classical.backstepping_law:BacksteppingConfig",
                   label="BS", color="tab:purple", cost_hint=2.0,
                   aggressiveness="the closed-loop error dynamics (74) (BacksteppingConfig.scaled)"),
    ControllerInfo("nmpc", "ocp.nmpc:make_nmpc",
                   "constrained NMPC: jet bounds in the OCP, power-optimal, EKF offset-free",
                   config="ocp.nmpc.config:NMPCConfig",
                   label="NMPC", color="tab:red", allocates=False, cost_hint=3.0,
                   aggressiveness="its bandwidth: pose weights s^4, velocity weights s^2, the "
                                  "disturbance estimate's rate s^2 below 1 (NMPCConfig.scaled)",
                   study_settings=(("mode", "rti"),)),
    ControllerInfo("nmpc-c", "ocp.nmpc.export.library:make_nmpc_c",
                   "the NMPC exported as a C library (vereniki export), run through ctypes",
                   config="ocp.nmpc.config:NMPCConfig",
                   label="NMPC (C export)", color="tab:brown", allocates=False, cost_hint=2.0,
                   aggressiveness="as for nmpc (NMPCConfig.scaled; a library per config)"),
)}
_REGISTERED: dict[str, ControllerInfo] = {}


@dataclass(frozen=True)
class Variant:
    """A registered controller with some settings fixed: the factory of a variant row.

    Attributes
    ----------
    base : str
        The controller it is a variant of.
    fixed : tuple of (str, value)
        Settings given to ``base``'s factory before the caller's (which win).
    """

    base: str
    fixed: tuple

    def __call__(self, platform, problem, **settings):
        return get_factory(self.base)(platform, problem, **{**dict(self.fixed), **settings})


#: Documented variants: the paper's settings where they differ from the shipped tuning, as
#: rows of their own (the shipped tuning stays the default).
#:
#: ``bs-paper`` has no request limit (``request_limit_factor=inf``): with unit weights its law
#: asks for up to about 1.4e8 N (7000 J_max), which the guard would refuse as broken from t = 0
#: and hold the jets idle; the paper's simulation saturated those requests at 20 kN, so this
#: variant does too. The shipped controllers keep the 100 J_max limit that catches a broken law.
_VARIANTS: dict[str, ControllerInfo] = {c.name: c for c in (
    ControllerInfo("bs-paper", Variant("bs", (("scales_xy", (1.0, 1.0, 1.0, 1.0)),
                                              ("scales_psi", (1.0, 1.0, 1.0, 1.0)))),
                   "backstepping with the paper's unit-weight Lyapunov function (scales 1)",
                   label="BS (paper's unit weights)", color="tab:pink", cost_hint=2.0,
                   aggressiveness="as for bs (BacksteppingConfig.scaled)",
                   request_limit_factor=math.inf,
                   config="ocp.classical.backstepping_law:BacksteppingConfig"),
)}
_BUILTIN.update(_VARIANTS)


def register_controller(name: str, factory: Callable, description: str = "", **info) -> None:
    """Add (or replace) a controller factory under ``name``.

    ``info`` may give any other :class:`ControllerInfo` field (``label``, ``color``,
    ``allocates``, ``cost_hint``, ``aggressiveness``, ``request_limit_factor``).
    """
    _REGISTERED[name] = ControllerInfo(name, factory, description, **info)


def unregister_controller(name: str) -> None:
    """Remove a controller added with :func:`register_controller` (built-ins stay)."""
    _REGISTERED.pop(name, None)


def available_controllers() -> dict[str, str]:
    """Names of every known controller and their descriptions."""
    out = {k: c.description for k, c in _BUILTIN.items()}
    out.update({k: c.description for k, c in _REGISTERED.items()})
    return out


def controller_info(name: str) -> ControllerInfo:
    """The :class:`ControllerInfo` of ``name``; ``ValueError`` naming the known ones otherwise."""
    if name in _REGISTERED:
        return _REGISTERED[name]
    if name in _BUILTIN:
        return _BUILTIN[name]
    known = sorted(available_controllers())
    raise ValueError(f"controller={name!r} is not known{did_you_mean(name, known)}; choose one "
                     f"of {', '.join(known)}")


def label(name: str) -> str:
    """Readable name of a controller; the name itself when it is not registered."""
    try:
        return controller_info(name).label
    except ValueError:
        return name


def color(name: str) -> str:
    """Colour of a controller in every figure (:data:`DEFAULT_COLOR` when not registered)."""
    try:
        return controller_info(name).color
    except ValueError:
        return DEFAULT_COLOR


def allocates(name: str) -> bool:
    """``True`` when ``name`` allocates a desired wrench to the jets, so that the
    parasitic-thrust reduction of eq. (11) applies; a name that is not registered counts as
    allocating."""
    try:
        return controller_info(name).allocates
    except ValueError:
        return True


def study_settings(name: str, given: dict | None = None) -> dict:
    """The settings of a study run of ``name``: its :attr:`ControllerInfo.study_settings`
    under ``given`` (which win); just ``given`` for a name not registered."""
    try:
        base = dict(controller_info(name).study_settings)
    except ValueError:
        base = {}
    return {**base, **(given or {})}


def cost_hint(name: str) -> float:
    """Rough relative cost of a run of ``name``; :data:`DEFAULT_COST_HINT` when it is not
    registered."""
    try:
        return controller_info(name).cost_hint
    except ValueError:
        return DEFAULT_COST_HINT


def config_class(name: str) -> type | None:
    """The settings dataclass of controller ``name`` (:attr:`ControllerInfo.config`), or
    ``None`` when its registration does not say."""
    target = controller_info(name).config
    if target is None:
        return None
    mod, attr = target.split(":")
    return getattr(importlib.import_module(mod), attr)


def get_factory(name: str) -> Callable:
    """The factory registered under ``name``; ``ValueError`` naming the known ones otherwise."""
    return controller_info(name).load_factory()


def make_controller(name: str, platform, problem, **settings):
    """Build the controller ``name`` for ``problem`` on ``platform`` with ``settings``.

    The controller comes behind the command guard (:class:`ocp.guard.GuardedController`, which
    keeps its attributes): no registered controller can return an unbounded command or act on
    a non-finite or implausible measurement. The guard's request limit is the controller's
    :attr:`ControllerInfo.request_limit_factor`.
    """
    info = controller_info(name)
    ctrl = info.load_factory()(platform, problem, **settings)
    return guard(ctrl, platform.params, problem.eta_target,
                 request_limit_factor=info.request_limit_factor)
