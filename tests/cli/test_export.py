"""``vereniki export``: bad input is one line and exit 2 with nothing written; an export
writes the whole C project (the build and the check against Python: tests/sim/test_deploy.py)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from model import ND, NX
from ocp.guard import ANGLE_WRAP_RAD
from ocp.nmpc.controller import STATE_RANGE
from ocp.nmpc.layout import NJ, NPW


def vereniki(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "sim.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


@pytest.mark.parametrize("args,fragment", [
    (["--set", "nonsense=1"], "nonsense"),
    (["--set", "mode=converged"], "mode"),
    (["--set", "deadline=true"], "deadline"),
    (["--set", "rti_feedback=predictor"], "rti_feedback"),
    (["--set", "host_blas=auto"], "host_blas"),
    (["--controller", "mbpid"], "--controller"),
    (["--t-final", "-5"], "--t-final"),
])
def test_bad_input_gives_exit_2_one_line_and_no_files(tmp_path, args, fragment):
    out = tmp_path / "exported"
    r = vereniki("export", "--out", str(out), *args)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("vereniki: error:"), r.stderr
    assert fragment in lines[0]
    assert not out.exists()


def test_export_writes_the_project(tmp_path):
    out = tmp_path / "exported"
    r = vereniki("export", "--out", str(out), "--set", "jets_available=1,1,0")
    assert r.returncode == 0, r.stderr
    assert "mode=rti" in r.stdout and "make -C" in r.stdout
    for rel in ("include/vereniki_nmpc.h", "src/vereniki_nmpc.c", "src/vn_generated.h",
                "src/nmpc_rti_prepare.c", "src/nmpc_rti_feedback.c", "src/nmpc_ocp_sqp.c",
                "src/nmpc_ocp_fatrop.c", "src/ekf_predict.c", "src/ekf_update.c",
                "src/nmpc_target_thrust.c", "examples/replay.c", "Makefile", "CMakeLists.txt",
                "README.md", "licenses/hpipm", "licenses/blasfeo", "licenses/fatrop"):
        assert (out / rel).exists(), rel
    header = (out / "include" / "vereniki_nmpc.h").read_text()
    for name in ("vn_create", "vn_reset", "vn_prepare", "vn_feedback", "vn_free", "VN_FALLBACK",
                 "VN_SOLVER_FAILED", "VN_NONFINITE_MEASUREMENT", "VN_IMPLAUSIBLE_MEASUREMENT"):
        assert name in header
    assert {p.name for p in (out / "lib").iterdir()} >= {"libhpipm.so", "libblasfeo.so",
                                                         "libfatrop.so"}
    # the jet out of service is the export's: its thrust bound is J_min
    generated = (out / "src" / "vn_generated.h").read_text()
    upper = next(ln for ln in generated.splitlines() if "VN_U_UPPER" in ln)
    assert upper.count("20000.0") == 2
    # the sizes the driver copies the runtime weights by are the weights' own: the guess check
    # builds the OCP's parameter vector from them (state, reference, estimate, target, weights)
    defines = dict(ln.split()[1:3] for ln in generated.splitlines()
                   if ln.startswith("#define VN_") and len(ln.split()) == 3)
    weights = next(ln for ln in generated.splitlines() if "VN_POSE_WEIGHTS[" in ln)
    n_weights = int(weights.split("[")[1].split("]")[0])
    assert n_weights == len(weights.split("{")[1].split("}")[0].split(","))
    assert int(defines["VN_NPW"]) == n_weights
    assert int(defines["VN_NP"]) == int(defines["VN_NX"]) + 3 + int(defines["VN_ND"]) \
        + int(defines["VN_NJ"]) + n_weights
    # and the sizes and limits the Python controller reads, from the same constants
    assert (int(defines["VN_NX"]), int(defines["VN_ND"]), int(defines["VN_NJ"])) == (NX, ND, NJ)
    assert int(defines["VN_NZ"]) == NX + ND and n_weights == NPW
    assert float(defines["VN_STATE_RANGE"]) == STATE_RANGE
    assert float(defines["VN_ANGLE_WRAP_RAD"]) == ANGLE_WRAP_RAD
    readme = (out / "README.md").read_text()
    assert "vn_feedback" in readme and "make" in readme and "Licences" in readme
