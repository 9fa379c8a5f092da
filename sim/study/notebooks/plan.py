"""What the notebooks (``notebooks/``) run: the quick mode (``VERENIKI_QUICK``, read here and
nowhere else) and the durations and sweeps of a full or quick run (:class:`NotebookPlan`)."""

from __future__ import annotations

import os
from dataclasses import dataclass

from ...tasks import get_task

#: Environment variable of the notebooks' quick mode (``1``: short runs and sweeps).
QUICK_ENV = "VERENIKI_QUICK"


def quick_mode(environ=None) -> bool:
    """``True`` when ``VERENIKI_QUICK`` asks for the quick mode.

    Parameters
    ----------
    environ : mapping, optional
        Where to read the variable (default ``os.environ``).

    Raises
    ------
    ValueError
        For a value other than empty/``0``/``false``/``no``/``off`` or ``1``/``true``/``yes``/``on``.
    """
    env = os.environ if environ is None else environ
    v = str(env.get(QUICK_ENV, "")).strip().lower()
    if v in ("", "0", "false", "no", "off"):
        return False
    if v in ("1", "true", "yes", "on"):
        return True
    raise ValueError(f"{QUICK_ENV}={v!r} is not allowed; use 1 (quick mode) or 0 (full runs)")


@dataclass(frozen=True)
class NotebookPlan:
    """What the notebooks run, in full or quick mode (see :func:`notebook_plan`).

    Attributes
    ----------
    quick : bool
        Quick mode (``VERENIKI_QUICK=1``): short runs, small sweeps, for the tests.
    compare_t_final : float or None
        Duration of the LMPC-vs-NMPC runs [s]; ``None`` is the task's T (600 s).
    compare_seed : int
        Seed of the sea and the sensor noise of the comparison.
    timing_t_final : float or None
        Duration of the NMPC step-time runs (generated C versus in-memory) [s].
    sweep_tasks : tuple of str
        Tasks of the robustness sweeps.
    sweep_controllers : tuple of str
        Controllers of the robustness sweeps (the comparison's two and the paper's others).
    sweep_t_final : float or None
        Duration of every sweep run [s].
    mass_increases : tuple of float
        Plant mass increases of the mass sweep [-, fraction].
    mass_seeds : int
        Seeds per mass factor.
    seed_sweep_seeds : int
        Seeds of the seed sweep at the nominal mass (the first ``mass_seeds`` are shared).
    bench_steps : int or None
        Closed-loop steps of a solver benchmark run from a notebook (``None``: its default).
    """

    quick: bool
    compare_t_final: float | None
    compare_seed: int
    timing_t_final: float | None
    sweep_tasks: tuple
    sweep_controllers: tuple
    sweep_t_final: float | None
    mass_increases: tuple
    mass_seeds: int
    seed_sweep_seeds: int
    bench_steps: int | None

    def duration(self, t_final: float | None, task: str = "A") -> float:
        """A duration of this plan [s] (the task's T where it is ``None``)."""
        return float(t_final) if t_final is not None else float(get_task(task).t_final)

    def describe(self) -> str:
        """One sentence saying what this plan runs (printed at the top of every notebook)."""
        mode = ("QUICK mode (VERENIKI_QUICK=1): shortened runs and sweeps for the tests; the "
                "numbers illustrate the pipeline, they do not evaluate the controllers"
                if self.quick else "full mode: every run lasts the task's T")
        masses = ", ".join(f"+{100 * m:.0f} %" for m in self.mass_increases)
        return (f"{mode}. Comparison runs: {self.duration(self.compare_t_final):g} s, seed "
                f"{self.compare_seed}; sweeps: tasks {', '.join(self.sweep_tasks)}, "
                f"{self.duration(self.sweep_t_final):g} s per run, mass {masses} with "
                f"{self.mass_seeds} seed(s) each, {self.seed_sweep_seeds} seeds at nominal mass.")


def notebook_plan(quick: bool | None = None) -> NotebookPlan:
    """The plan of the notebooks: full (the tasks' 600 s, the paper's six mass factors) or quick.

    Parameters
    ----------
    quick : bool, optional
        Default :func:`quick_mode`.
    """
    quick = quick_mode() if quick is None else bool(quick)
    sweep_controllers = ("lmpc", "nmpc", "mbpid", "bs")
    if quick:
        return NotebookPlan(quick=True, compare_t_final=60.0, compare_seed=0,
                            timing_t_final=20.0, sweep_tasks=("A",),
                            sweep_controllers=sweep_controllers, sweep_t_final=20.0,
                            mass_increases=(0.0, 0.9), mass_seeds=2, seed_sweep_seeds=2,
                            bench_steps=5)
    return NotebookPlan(quick=False, compare_t_final=None, compare_seed=0, timing_t_final=None,
                        sweep_tasks=("A", "B"), sweep_controllers=sweep_controllers,
                        sweep_t_final=None, mass_increases=(0.0, 0.1, 0.3, 0.5, 0.7, 0.9),
                        mass_seeds=3, seed_sweep_seeds=6, bench_steps=None)


__all__ = ["QUICK_ENV", "NotebookPlan", "notebook_plan", "quick_mode"]
