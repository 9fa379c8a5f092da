"""The bad-input matrix (tables in ``tests/cli/bad_input_matrix.py``): every case
gives exit code 2 and one stderr line naming the parameter (CLI, in-process), or a ValueError /
TypeError naming it (API); a handful again through a real subprocess."""

import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import bad_input_matrix as matrix  # noqa: E402

CASES = matrix.all_cases()


def test_the_matrix_is_large():
    assert len(CASES) >= 150
    assert sum(c.kind == "cli" for c in CASES) >= 100


@pytest.mark.parametrize("case", CASES, ids=[c.label for c in CASES])
def test_case_is_rejected_in_one_line_naming_the_parameter(case):
    outcome, detail = matrix.run_case(case)
    assert outcome == "ok", detail


def test_an_accepted_input_is_counted_as_accepted():
    # the matrix can fail: a valid command reaches the (sentinel) simulation
    case = matrix.Case("valid", ("x",), ("run", "--task", "B", "--controller", "mbpid",
                                         "--out", str(matrix.scratch() / "ok_out")))
    assert matrix.run_case(case)[0] == "accepted"
    api = matrix.Case("valid api", ("x",), call=lambda: None, kind="api")
    assert matrix.run_case(api)[0] == "accepted"


def _vereniki(*args, cwd):
    return subprocess.run([sys.executable, "-m", "sim.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=120)


@pytest.mark.parametrize("args,name", [
    (["run", "--task", "B", "--set", "parasitic=maybe"], "parasitic"),
    (["run", "--task", "B", "--t-final", "1e10"], "--t-final"),
    (["compare", "--task", "B", "--controllers", "mbpid", "--set", "zzz.kp=1"], "zzz"),
    (["robustness", "--task", "B", "--controllers", "mbpid", "--mass-increases", "0,0.00001"],
     "--mass-increases"),
    (["run", "--task", "B", "--out", "a_file.txt"], "--out"),
])
def test_subprocess_one_line_exit_2(args, name):
    cwd = matrix.scratch()
    r = _vereniki(*args, cwd=cwd)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith("vereniki: error: ") and name in lines[0]


def test_the_script_prints_the_summary_figure(monkeypatch, capsys):
    few = CASES[:3] + CASES[-3:]
    monkeypatch.setattr(matrix, "all_cases", lambda: few)
    assert matrix.main_script() == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith(f"{len(few) + 1} cases, 0 tracebacks, 0 hangs")
    assert last.endswith("0 silent acceptances, 0 lost results")
