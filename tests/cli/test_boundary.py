"""Validation at the boundary: what the checks let through behaves as asked, and
compile errors are one line in ``run`` and in campaigns (before the first run)."""

import contextlib
import io
import json
import os
import shutil
import subprocess
import sys

import pytest

from sim.cli import main


def _main(*argv):
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("word,value", [("no", False), ("OFF", False), ("0", False),
                                        ("yes", True), ("On", True), ("1", True)])
def test_boolean_words_reach_the_config(tmp_path, word, value):
    code, _, err = _main("run", "--task", "B", "--controller", "mbpid", "--t-final", "1",
                         "--no-plots", "--calm", "--out", str(tmp_path), "--set",
                         f"parasitic={word}")
    assert code == 0, err
    (summary,) = tmp_path.glob("taskB_mbpid_s0_*.json")
    cfg = json.loads(summary.read_text())["config"]
    assert cfg["controller_config"]["parasitic"] is value


def test_a_campaign_with_a_bad_setting_writes_no_run(tmp_path):
    code, _, err = _main("compare", "--task", "B", "--controllers", "mbpid", "--jobs", "1",
                         "--set", "mbpid.bogus=1", "--out", str(tmp_path), "--quiet")
    assert code == 2 and "bogus" in err
    assert not (tmp_path / "runs").exists()


needs_cc = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                              reason="no C compiler")


@needs_cc
@pytest.mark.parametrize("argv", [
    ["run", "--task", "B", "--controller", "nmpc", "--t-final", "1", "--no-plots", "--set",
     "compile_flags=-O0 -fbogus-flag"],
    ["compare", "--task", "B", "--controllers", "nmpc,mbpid", "--jobs", "1", "--quiet",
     "--t-final", "1", "--set", "nmpc.compile_flags=-O0 -fbogus-flag"],
], ids=["run", "campaign"])
def test_a_compile_error_is_one_line_and_exit_2(tmp_path, argv):
    env = dict(os.environ, VERENIKI_NMPC_CODEGEN="1", VERENIKI_CACHE_DIR=str(tmp_path / "c"))
    r = subprocess.run([sys.executable, "-m", "sim.cli", *argv, "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("vereniki: error:")]
    assert errors == [ln for ln in r.stderr.splitlines() if ln.strip()
                      and not ln.startswith("NMPC: compiling")], r.stderr
    assert len(errors) == 1 and "C compiler failed" in errors[0] and "-fbogus-flag" in errors[0]
    assert not (tmp_path / "o" / "runs").exists()     # stopped before the first run
