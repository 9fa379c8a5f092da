"""The ranges the library accepts for a run's duration, its plant mass and a Dask wait, in a
module that imports nothing: the command line checks its options against them before it loads
the model (``vereniki --help`` and an option error stay fast)."""

#: Longest run [s]: one day. A run keeps its whole time series in memory (about 300 bytes per
#: control period, so 0.1 s periods make a day about 0.3 GB); longer durations would exhaust
#: memory deep into the run instead of failing here.
T_FINAL_MAX = 86400.0

#: Allowed plant mass factors [-]: the robustness study's +0..900 % and lighter plants down to
#: a tenth (lighter still and the RK4 plant step is no longer stable at its 0.05 s).
MASS_FACTOR_RANGE = (0.1, 10.0)

#: Longest accepted Dask timeout [s] (a day: anything longer is a typo, not a wait).
DASK_TIMEOUT_MAX = 86400.0

#: Most seeds of a study (a campaign's seeds per scenario, the capability's per probe) [-]:
#: beyond it, a typo rather than a wish.
MAX_SEEDS = 1000

__all__ = ["DASK_TIMEOUT_MAX", "MASS_FACTOR_RANGE", "MAX_SEEDS", "T_FINAL_MAX"]
