"""The command line, run as a user would: in a subprocess."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest


def vereniki(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "sim.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


@pytest.mark.parametrize("args,fragment", [
    (["run", "--task", "C"], "--task 'C'"),
    (["run", "--controller", "nope"], "--controller 'nope'"),
    (["run", "--mass-factor", "abc"], "--mass-factor"),
    (["run", "--mass-factor", "-1"], "--mass-factor"),
    (["run", "--current", "2"], "current"),
    (["run", "--t-final", "nan"], "--t-final"),
    (["run", "--set", "kp=-1,1,1"], "kp"),
    (["run", "--set", "nonsense=1"], "nonsense"),
    (["frobnicate"], "frobnicate"),
    ([], "command"),
])
def test_bad_input_gives_exit_2_and_one_line(args, fragment):
    r = vereniki(*args)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr and fragment in lines[0]


def test_run_writes_results_and_prints_metrics(tmp_path):
    r = vereniki("run", "--task", "B", "--controller", "mbpid", "--t-final", "20",
                 "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "energy E" in r.stdout and "PI" in r.stdout
    (path,) = tmp_path.glob("taskB_mbpid_s0_*.json")
    summary = json.loads(path.read_text())
    assert summary["task"] == "B" and summary["controller"] == "mbpid"
    assert summary["healthy"] is True
    for suffix in (".npz", "_path.png", "_jets.png"):
        assert (tmp_path / f"{path.stem}{suffix}").stat().st_size > 0


def test_run_prints_the_jets_wear_as_its_record_holds_it(tmp_path):
    r = vereniki("run", "--task", "A", "--controller", "mbpid", "--t-final", "30", "--no-plots",
                 "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    (path,) = tmp_path.glob("taskA_mbpid_s0_*.json")
    m = json.loads(path.read_text())["metrics"]
    lines = {ln.split("  ")[1].strip(): ln for ln in r.stdout.splitlines() if "  " in ln.strip()}
    for label, key in (("azimuth travel [deg/h]", "azimuth_travel"),
                       ("azimuth reversals [1/h]", "azimuth_reversals"),
                       ("thrust variation [kN/h]", "thrust_variation")):
        (total,) = [k for k in m if k.startswith(key) and "_total_" in k]
        assert label in lines, r.stdout
        assert lines[label].rstrip().endswith(f"(sum {m[total]:.0f})")
    assert m["azimuth_travel_total_deg_per_h"] > 0 and m["wear_from_s"] == 0.0


def test_console_script_is_installed():
    # the script sits beside the interpreter of the environment it was installed into
    exe = shutil.which("vereniki", path=str(Path(sys.executable).parent)) or shutil.which("vereniki")
    assert exe is not None, "the console script 'vereniki' is not on PATH"
    r = subprocess.run([exe, "list"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "mbpid" in r.stdout
