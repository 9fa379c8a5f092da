"""Single jet failures in the closed loop, on both sides of the loop.

* **Plant side** — :class:`JetFailure`: the failed jet's thrust command is held at ``J_min``
  from ``at`` (default ``t = 0``) between the command guard and the plant
  (:func:`sim.simulate.closed_loop`'s ``fault``). From ``t = 0`` the plant starts with every
  jet idling at ``J_min`` (``Platform.initial_state``), so the failed jet's thrust is ``J_min``
  throughout; from ``at > 0`` (a failure transient) its thrust decays from what it was to
  ``J_min`` through the plant's own first-order thrust lag. Its angle still follows its command
  (an idle jet's angle moves the wrench by only ``J_min``, i.e. nothing).
* **Controller side** — the controller is told, so that it re-allocates to the other two jets:
  the NMPC through its bounds (``NMPCConfig.jets_available``: the jet's thrust bound is
  ``J_min`` over the horizon and the steady-state target leaves it out), an allocation-based
  controller only through the QP allocation (``allocation="qp"``, that jet's thrust bound at
  ``J_min``: :meth:`ocp.allocation.QPAllocator.fail_jet`). A controller with neither (the
  pseudo-inverse allocation knows no bounds) cannot run a failure case:
  :func:`failure_settings` raises :class:`FailureUnsupported` and the capability study reports
  it instead of running it. With ``at = 0`` the caller builds the controller so from the start
  (:func:`failed_controller`); with ``at > 0`` the closed loop tells the running controller
  ``detected_after`` seconds after the failure (:func:`reconfigure`): an allocation-based
  controller gets its QP bound in place, the NMPC (whose bounds are part of its built
  solvers) is replaced by one built before the run with the jet unavailable
  (:func:`replacement`), which keeps the running one's disturbance estimate (its EKF) and
  starts its solver cold.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from model import JETS, Platform, VerenikiParams
from model.validation import check_choice, check_nonnegative, check_positive, setting_fields
from ocp.registry import make_controller


def jet_index(jet: str) -> int:
    """Index (0, 1, 2) of jet ``"A"``, ``"B"`` or ``"C"``; ``ValueError`` otherwise."""
    return JETS.index(check_choice("failed_jet", jet, JETS))


class FailureUnsupported(ValueError):
    """The controller cannot be told of a failed jet (it would not re-allocate around it)."""


@dataclass(frozen=True)
class JetFailure:
    """One jet out of service from ``at``: its thrust command held at ``J_min``.

    Attributes
    ----------
    jet : str
        ``"A"``, ``"B"`` or ``"C"``.
    J_min : float
        The plant's idle thrust [N] (the least a jet can be told; default the paper's).
    at : float
        Time of the failure [s]; ``0`` fails the jet from the start (the controller is then
        configured by the caller, :func:`failed_controller`).
    detected_after : float
        Delay [s] from the failure to the controller being told (only for ``at > 0``).
    """

    jet: str
    J_min: float = VerenikiParams().J_min
    at: float = 0.0
    detected_after: float = 1.0

    def __post_init__(self) -> None:
        jet_index(self.jet)
        check_positive("J_min", self.J_min, " N")
        check_nonnegative("at", self.at, " s")
        check_nonnegative("detected_after", self.detected_after, " s")

    @property
    def transient(self) -> bool:
        """Whether the jet fails during the run (``at > 0``) rather than from the start."""
        return self.at > 0

    @property
    def detected_at(self) -> float | None:
        """Time [s] at which the controller is told (``None`` for a failure from the start)."""
        return self.at + self.detected_after if self.transient else None

    def active(self, t: float) -> bool:
        """Whether the jet has failed at time ``t`` [s] (half a microsecond of slack for the
        control grid's rounding)."""
        return t >= self.at - 5e-7

    @property
    def index(self) -> int:
        """The jet's index in the command (0, 1, 2)."""
        return jet_index(self.jet)

    def apply(self, u) -> np.ndarray:
        """The command the plant gets: ``u`` (6,) with the failed jet's thrust at ``J_min``."""
        out = np.array(u, dtype=float).reshape(6)
        out[self.index] = self.J_min
        return out

    def describe(self) -> dict:
        return {"kind": "jet_failure", **dataclasses.asdict(self)}


def _config_fields(ctrl) -> set:
    cfg = getattr(ctrl, "config", None)
    return {f.name for f in setting_fields(type(cfg))} if dataclasses.is_dataclass(cfg) else set()


def prepare_failed(ctrl, jet: str):
    """Tell the built controller ``ctrl`` that ``jet`` is out of service; returns ``ctrl``.

    The NMPC must have been built with that jet unavailable (:func:`failure_settings`); an
    allocation-based controller with the QP allocation gets the jet's bound at ``J_min``.

    Raises
    ------
    FailureUnsupported
        When the controller has neither (e.g. the pseudo-inverse allocation).
    """
    i = jet_index(jet)
    available = getattr(getattr(ctrl, "config", None), "jets_available", None)
    if available is not None:
        if available[i]:
            raise FailureUnsupported(
                f"failed_jet={jet!r}: the controller {getattr(ctrl, 'name', ctrl)!r} was built "
                f"with jets_available={tuple(available)}, which keeps jet {jet} in service")
        return ctrl
    allocator = getattr(ctrl, "allocator", None)
    if callable(getattr(allocator, "fail_jet", None)):
        allocator.fail_jet(i)
        return ctrl
    kind = getattr(allocator, "name", None) or type(allocator).__name__
    raise FailureUnsupported(
        f"failed_jet={jet!r}: the controller {getattr(ctrl, 'name', ctrl)!r} cannot re-allocate "
        f"around a failed jet (its allocation {kind!r} has no thrust bounds); only the NMPC "
        "and controllers with allocation='qp' can run a failure case")


def failure_settings(controller: str, settings: dict | None, jet: str, problem) -> dict:
    """The settings with which ``controller`` runs with ``jet`` out of service.

    The NMPC (a config with ``jets_available``) gets that jet unavailable; a controller with an
    ``allocation`` setting gets ``allocation="qp"`` (the QP bound is set on the built
    controller by :func:`prepare_failed`). The controller is built once with them to check.

    Raises
    ------
    FailureUnsupported
        When the controller has neither setting, or its QP allocation has no failure bound.
    ValueError
        For an unknown controller or setting.
    """
    jet_index(jet)
    settings = dict(settings or {})
    fields = _config_fields(make_controller(controller, Platform(), problem, **settings))
    if "jets_available" in fields:
        settings["jets_available"] = tuple(j != jet for j in JETS)
    elif "allocation" in fields:
        settings["allocation"] = "qp"
    else:
        raise FailureUnsupported(
            f"failed_jet={jet!r}: the controller {controller!r} has neither the NMPC's "
            "jets_available bounds nor an allocation setting, so it cannot re-allocate around "
            "a failed jet")
    prepare_failed(make_controller(controller, Platform(), problem, **settings), jet)
    return settings


def failure_run(controller: str, settings: dict | None, jet: str, problem, at: float = 0.0,
                detected_after: float = 1.0) -> tuple[dict, JetFailure]:
    """The settings and the fault of a run of ``controller`` in which ``jet`` fails at ``at``.

    From the start (``at = 0``) the settings of :func:`failure_settings` (the built controller
    still needs :func:`prepare_failed`); during the run the same, but the NMPC keeps the jet in
    service until the closed loop tells it (:func:`reconfigure`).
    """
    fault = JetFailure(jet, at=at, detected_after=detected_after)
    failed = failure_settings(controller, settings, jet, problem)
    if fault.transient and "jets_available" in failed:
        failed["jets_available"] = dict(settings or {}).get("jets_available", (True,) * len(JETS))
    return failed, fault


def failed_controller(controller: str, settings: dict | None, jet: str, problem):
    """``controller`` built with ``settings`` for ``problem`` and told that ``jet`` failed."""
    return prepare_failed(make_controller(controller, Platform.shared(), problem,
                                          **(settings or {})),
                          jet)


def replacement(ctrl, jet: str):
    """The controller that takes over from the (unguarded) ``ctrl`` once it is told that
    ``jet`` failed, built ahead so that no build or compile falls inside the run's loop.

    ``None`` for a controller told in place (the QP allocation's bound); a controller with
    ``jets_available`` in its config (the NMPC, whose bounds and steady-state target are part
    of its built solvers) is rebuilt with the jet unavailable.

    Raises
    ------
    FailureUnsupported
        When the controller can be told neither way (e.g. the pseudo-inverse allocation).
    """
    i = jet_index(jet)
    cfg = getattr(ctrl, "config", None)
    available = getattr(cfg, "jets_available", None)
    if available is None or not available[i]:
        allocator = getattr(ctrl, "allocator", None)
        if available is None and not callable(getattr(allocator, "fail_jet", None)):
            prepare_failed(ctrl, jet)          # raises FailureUnsupported, saying why
        return None
    settings = cfg.to_dict() if callable(getattr(cfg, "to_dict", None)) else dataclasses.asdict(cfg)
    settings["jets_available"] = tuple(a and k != i for k, a in enumerate(available))
    return make_controller(ctrl.name, ctrl.platform, ctrl.problem, **settings)


def reconfigure(ctrl, jet: str, t: float, measurement, spare=None):
    """The running (unguarded) controller ``ctrl`` told at ``t`` [s] that ``jet`` failed.

    With a ``spare`` (:func:`replacement`, built if not given): the spare, reset with
    ``measurement`` and handed the running controller's disturbance observer, so that its
    estimate carries over (its solver starts cold). Without: ``ctrl`` with the jet's bound
    set in place (:func:`prepare_failed`).

    Raises
    ------
    FailureUnsupported
        When the controller has neither (e.g. the pseudo-inverse allocation).
    """
    new = spare if spare is not None else replacement(ctrl, jet)
    if new is None:
        return prepare_failed(ctrl, jet)
    new.reset(t, measurement)
    if getattr(ctrl, "observer", None) is not None:
        new.observer = ctrl.observer
    return new
