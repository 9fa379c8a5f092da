"""The generated ``README.md`` of an exported NMPC project."""

from __future__ import annotations

__all__ = ["readme_text"]

_API = """```c
vn_config cfg;
vn_config_default(&cfg);            /* the plausibility envelope */
cfg.eta_ref[0] = x_r; cfg.eta_ref[1] = y_r; cfg.eta_ref[2] = psi_r;   /* target pose */
vn_controller* c = vn_create(&cfg); /* allocates everything */
vn_reset(c, 0.0, &first_measurement);
for (;;) {                           /* once per control period */
    vn_feedback(c, &measurement, &command);   /* command.u: thrusts [N], angles [rad] */
    /* apply command.u, then, before the next measurement: */
    vn_prepare(c);
}
vn_free(c);
```
"""


def readme_text(info, cflags: str) -> str:
    """The README of the project that :func:`ocp.nmpc.export.write_project` wrote (``info``,
    an :class:`ocp.nmpc.export.ExportInfo`), built with ``cflags``."""
    cfg = info.config
    libs = ", ".join(info.libraries) or "none"
    fns = "\n".join(f"| `{role}` | `{path}` |" for role, path in info.functions.items())
    return f"""# Vereniki DP: the NMPC as a C library

Written by `vereniki export`. The constrained NMPC of the Vereniki DP test bench in its
real-time mode (`mode={cfg.mode}`: one SQP step per control period on hpipm's structured QP,
further steps while the plan violates the constraints by more than
{cfg.rti_accept_violation:g}, up to {cfg.real_time_iterations}; the converged
`{cfg.cold_solver}` solver for the first step and as the rescue), with its disturbance EKF,
its steady-state target, the warm-start shift, the fallback to the shifted plan and the
command guard. No Python and no CasADi are needed to build or run it.

Horizon {cfg.horizon} x {cfg.interval:g} s, control period {cfg.control_dt:g} s, jets in
service {list(cfg.jets_available)}.

## Build

    make                 # lib/libvereniki_nmpc.so and examples/replay ({cflags})
    cmake -S . -B build && cmake --build build    # the same with CMake

The library's run path is `$ORIGIN`: keep it beside the solver libraries of `lib/`
({libs}), or install them together.

## API (`include/vereniki_nmpc.h`)

{_API}
`command.status` is one of `VN_OK`, `VN_FALLBACK` (a solver failed or was not accepted:
the shifted last plan), `VN_SOLVER_FAILED` (no plan: the jets idle at J_min at their present
angles), `VN_NONFINITE_MEASUREMENT`, `VN_IMPLAUSIBLE_MEASUREMENT` (the measurement never
reached the law); `command.reason` says why. `command.prepare_time_s` and
`command.feedback_time_s` time the two phases. The command is always finite, its thrusts in
[J_min, J_max] and its angles within one period's turn of the measured ones.

## Units and frames

SI units, angles in radians. Inertial frame {{I}}: pose `eta = [x, y, psi]`; body frame {{B}}:
`nu = [u, v, r]`. A measurement holds `eta`, `nu`, the inertial velocity and acceleration,
the jets' thrusts `J` [N] and angles `phi` [rad] (jets A, B, C); the command is
`[Jdes_A, Jdes_B, Jdes_C, phides_A, phides_B, phides_C]`. The controller keeps the jet angles
and the heading continuous (unwrapped) across steps.

## Replay

    examples/replay measurements.csv commands.csv [x_r y_r psi_r]

reads measurements (a `reset` row, then `step` rows), writes the commands, statuses, reasons
and phase times, and prints the p50, p99 and max of `vn_prepare`, `vn_feedback` and the whole
step and the peak memory.

## Memory

`vn_create` allocates the controller, every Function's work arrays and an
8 MB pool; the generated hpipm interface asks for its QP workspace on every solve, and
those requests are served from the pool (`src/vn_pool.h`, `vn_heap_fallbacks` counts any
that did not fit). The converged rescue solver's library (fatrop, C++) manages its own
memory.

## Files

| role | generated C |
| --- | --- |
{fns}

`src/vereniki_nmpc.c` is the driver, `src/vn_generated.h` the export's sizes and constants.

## Licences

The generated C is CasADi's output for this project's problem (CasADi's licence,
`licenses/casadi`, does not cover generated code). The solver libraries in `lib/` and their
headers in `third_party/include/` are copied from the CasADi wheel under their own licences
(`licenses/`: {libs}, BSD-2-Clause for BLASFEO and HPIPM, LGPL-3.0 for fatrop).
"""
