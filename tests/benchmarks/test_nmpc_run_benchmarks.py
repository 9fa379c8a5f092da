"""The NMPC run benchmarks refuse bad input before any run, in one line with exit 2, and leave
no results file (``benchmarks/nmpc_step_kinds.py``, ``benchmarks/nmpc_feedback_latency.py``,
``benchmarks/fatrop_derivatives.py``, ``benchmarks/sea_plan.py``, ``benchmarks/nmpc_run_cpu.py``)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCH))

import fatrop_derivatives  # noqa: E402
import nmpc_feedback_latency  # noqa: E402
import nmpc_run_cpu  # noqa: E402
import nmpc_step_kinds  # noqa: E402
import sea_plan  # noqa: E402


@pytest.mark.parametrize("module,args,fragment", [
    (nmpc_step_kinds, ["--t-final", "inf"], "--t-final=inf is not finite"),
    (nmpc_step_kinds, ["--t-final", "1e9"], "outside the allowed range [2, 86400] s"),
    (nmpc_step_kinds, ["--set", "nonsense=1"], "'nonsense' is not known"),
    (nmpc_step_kinds, ["--compare", "rti_last_violation=-1"], "rti_last_violation"),
    (nmpc_step_kinds, ["--repeats", "0"], "--repeats=0 is not allowed"),
    (nmpc_step_kinds, ["--set", "mode=converged", "--set", "rti_feedback=predictor"],
     "applies to mode='rti' only"),
    (nmpc_feedback_latency, ["--t-final", "nan"], "--t-final=nan is not finite"),
    (nmpc_feedback_latency, ["--t-final", "1"], "outside the allowed range [2, 86400] s"),
    (nmpc_feedback_latency, ["--seeds", "a,b"], "comma-separated integers"),
    (fatrop_derivatives, ["--seeds", "0,x"], "comma-separated integers"),
    (fatrop_derivatives, ["--t-final", "inf"], "--t-final=inf is not finite"),
    (fatrop_derivatives, ["--rounds", "0"], "--rounds 0: at least 1"),
    (sea_plan, ["--repeats", "0"], "--repeats=0 is not allowed"),
    (nmpc_run_cpu, ["--repeats", "0"], "--repeats=0 is not allowed"),
    (nmpc_run_cpu, ["--seeds", "0,x"], "comma-separated integers"),
    (nmpc_run_cpu, ["--set", "nonsense=1"], "'nonsense' is not known"),
    (nmpc_run_cpu, ["--compare", "host_blas=/no/such/build"], "host_blas"),
])
def test_bad_input_gives_exit_2_one_line_and_no_file(module, args, fragment, tmp_path, capsys):
    out = tmp_path / "result.json"
    assert module.main([*args, "--out", str(out)]) == 2
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.strip()]
    assert len(lines) == 1 and fragment in lines[0], lines
    assert not out.exists()
