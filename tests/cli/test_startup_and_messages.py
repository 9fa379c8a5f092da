"""The fast and helpful command line: ``--version``, suggestions for mistyped names, the flag
the user typed in a message, tasks in any case, a campaign's checks before any work (unknown
controllers, an unreachable Dask scheduler), no empty ``--out`` after a rejected command, and
``list --settings`` from the config dataclasses' field docs."""

from __future__ import annotations

import importlib.metadata
import json
import re
import socket
import sys
from pathlib import Path
from unittest import mock

import pytest

from model.validation import setting_fields
from ocp import registry
from ocp.classical.mbpid import MBPIDConfig
from ocp.nmpc.config import NMPCConfig
from ocp.registry import available_controllers, config_class
from sim.cli import build_parser, commands, main, version
from sim.cli.campaign import campaign_config, check_controller_names
from sim.cli.lazy import Lazy, load
from sim.cli.settings_doc import axes_of, field_docs, settings_table
from sim.study import CampaignConfig
from sim.study.capability import CASES, CapabilityConfig
from sim.study.capability.report import static_entry
from sim.study.capability.run import static_capability
from sim.study.engine import spec as engine_spec
from sim.tasks import TASKS, get_task

sys.path.insert(0, str(Path(__file__).parent))
import bad_input_matrix as matrix  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _error(argv, capsys) -> str:
    """The one error line of ``vereniki ARGV`` (exit 2 asserted)."""
    with mock.patch.object(commands, "simulate", matrix._sentinel), \
            mock.patch.object(commands, "run_campaign", matrix._sentinel):
        code = main(list(argv))
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert code == 2 and len(err) == 1 and err[0].startswith("vereniki: error: "), err
    return err[0]


# -- --version and the lazy loading ---------------------------------------------------------

def test_version_prints_the_distribution_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"vereniki {version.version()}"


def test_version_falls_back_to_pyproject(monkeypatch):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(version.importlib.metadata, "version", missing)
    expected = re.search(r'^version\s*=\s*"([^"]+)"', (ROOT / "pyproject.toml").read_text(),
                         re.MULTILINE).group(1)
    assert version.version() == expected
    monkeypatch.setattr(version, "PYPROJECT", ROOT / "no-such-file.toml")
    assert version.version() == "unknown"


def test_lazy_names_load_on_use():
    assert load("sim.tasks:TASKS") is TASKS
    f = Lazy("sim.tasks:get_task")
    assert f("A") is TASKS["A"] and "sim.tasks:get_task" in repr(f)
    with pytest.raises(ValueError, match="module:attribute"):
        Lazy("sim.tasks")


def test_the_help_lists_what_the_library_knows(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = capsys.readouterr().out
    for name in available_controllers():
        assert name in " ".join(out.split()).replace("- ", "-")
    assert all(t in out for t in TASKS)


# -- suggestions, flags, tasks in any case -----------------------------------------------------

@pytest.mark.parametrize("argv,suggestion", matrix.SUGGESTIONS, ids=lambda v: str(v))
def test_a_mistyped_name_gets_a_suggestion(argv, suggestion, capsys):
    assert suggestion in _error(argv, capsys)


@pytest.mark.parametrize("argv,flag,field", matrix.FLAG_NAMES, ids=lambda v: str(v))
def test_the_message_names_the_flag_typed(argv, flag, field, capsys):
    line = _error(argv, capsys)
    assert flag in line and field not in line


def test_tasks_in_any_case():
    assert get_task("a") is TASKS["A"] and get_task("STEP") is TASKS["step"]
    with pytest.raises(ValueError, match="did you mean B"):
        get_task("bb")
    cfg = campaign_config(build_parser().parse_args(["compare", "--task", "b"]), "compare")
    assert cfg.tasks == ("B",)


# -- a campaign checks before any work ----------------------------------------------------------

def test_an_unknown_campaign_controller_is_refused_before_any_work(tmp_path, capsys):
    out = tmp_path / "c"
    line = _error(["compare", "--task", "B", "--controllers", "mbpid,bogus", "--out", str(out)],
                  capsys)
    assert "'bogus'" in line and "--controllers" in line and not out.exists()


def test_resuming_a_recorded_controller_this_installation_lacks(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "x.json").write_text(json.dumps({"spec": {"controller": "ghost"}}))
    cfg = CampaignConfig(studies=("performance",), tasks=("B",), controllers=("mbpid", "ghost"))
    check_controller_names(cfg, tmp_path, resume=True)          # recorded: accepted
    with pytest.raises(ValueError, match="'ghost'"):
        check_controller_names(cfg, tmp_path, resume=False)
    typo = CampaignConfig(studies=("performance",), tasks=("B",), controllers=("mbpid", "mbpdi"))
    with pytest.raises(ValueError, match="did you mean mbpid"):
        check_controller_names(typo, tmp_path, resume=True)   # not recorded: still a typo


def test_resuming_warns_naming_the_missing_controller(tmp_path, capsys):
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "ghost.json").write_text(json.dumps({"spec": {"controller": "ghost"}}))
    argv = ["compare", "--task", "B", "--controllers", "mbpid,ghost", "--t-final", "2", "--calm",
            "--jobs", "1", "--no-figures", "--quiet", "--resume", "--out", str(tmp_path)]
    assert main(argv) == 0
    warned = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    assert any("'ghost'" in ln and "unavailable" in ln for ln in warned), warned
    line = _error([*argv[:4], "mbpid,ghots", *argv[5:]], capsys)
    assert "did you mean ghost?" in line                 # a typo of it is still refused


def _closed_port() -> int:
    """A loopback port nothing listens on (bound once, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_fails_before_any_compile(tmp_path, capsys, monkeypatch):
    def no_build(*args, **kwargs):
        raise AssertionError("a controller was built before the scheduler was reached")

    monkeypatch.setattr(CampaignConfig, "check", no_build)
    monkeypatch.setattr(engine_spec, "build_controller", no_build)
    out = tmp_path / "p"
    line = _error(["parasitic", "--task", "B", "--controllers", "nmpc", "--dask",
                   f"tcp://127.0.0.1:{_closed_port()}", "--dask-timeout", "5",
                   "--out", str(out)], capsys)
    assert "--dask" in line and ("refused" in line or "no answer" in line)
    assert not out.exists()


# -- no empty --out --------------------------------------------------------------------------

def test_a_rejected_run_leaves_no_empty_out(tmp_path, capsys):
    out = tmp_path / "new" / "sub"
    line = _error(["run", "--task", "B", "--controller", "mbpid", "--set", "kp=1,2",
                   "--out", str(out)], capsys)
    assert "kp" in line and not (tmp_path / "new").exists()
    kept = tmp_path / "kept"
    kept.mkdir()
    _error(["run", "--task", "B", "--set", "kp=1,2", "--out", str(kept)], capsys)
    assert kept.is_dir()                   # not made by the command: left alone


# -- list --settings and the order of a vector setting ----------------------------------------

# the shipped controllers: other test modules register fakes of their own (test-boom ...), and
# whether they are in available_controllers() at collection depends on the modules' order
@pytest.mark.parametrize("controller", sorted(registry._BUILTIN))
def test_every_setting_is_documented(controller):
    rows = settings_table(controller)
    names = [f.name for f in setting_fields(config_class(controller))]
    assert [r[0] for r in rows] == names
    assert not [r[0] for r in rows if r[2].startswith("(")], "settings without a field doc"


def test_list_settings_prints_default_and_doc(capsys):
    assert main(["list", "--settings", "mbpid"]) == 0
    out = capsys.readouterr().out
    docs = field_docs(MBPIDConfig)
    for f in setting_fields(MBPIDConfig):
        line = next(ln for ln in out.splitlines() if ln.split()[:1] == [f.name])
        assert docs[f.name][1].rstrip(".") in line
    assert "[1/s^2]" in docs["kp"][1]            # the unit is part of the doc printed
    assert field_docs(NMPCConfig)["r_angle"][1]   # the NMPC's sections are read too


def test_a_wrong_length_vector_setting_names_its_order(capsys):
    order = axes_of("mbpid", "kp", 3)
    assert order == "(x, y, psi)"
    line = _error(["run", "--task", "B", "--controller", "mbpid", "--set", "kp=1,2"], capsys)
    assert line.endswith(f"in the order {order}")
    line = _error(["compare", "--task", "B", "--controllers", "mbpid", "--set", "mbpid.kp=1,2"],
                  capsys)
    assert line.endswith(f"in the order {order}")


# -- capability --cases ----------------------------------------------------------------------

def test_capability_cases_are_a_checked_selection():
    assert CapabilityConfig().cases == CASES
    picked = CapabilityConfig(cases=("jet_B_failed", "intact", "intact"))
    assert picked.cases == ("intact", "jet_B_failed")           # in CASES' order, once
    with pytest.raises(ValueError, match="did you mean jet_A_failed"):
        CapabilityConfig(cases=("jet_A_faild",))


def test_capability_cases_reach_the_analysis():
    one = static_capability(CapabilityConfig(directions_deg=(0.0, 90.0), cases=("jet_B_failed",)))
    assert set(one.curves) == {"jet_B_failed"}
    # the envelope of one failure is that failure
    assert one.worst.limit_wind_speed_m_s == one.curves["jet_B_failed"].limit_wind_speed_m_s
    intact = static_capability(CapabilityConfig(directions_deg=(0.0, 90.0), cases=("intact",)))
    assert intact.worst is None
    assert "worst_failure" not in static_entry(intact.curves, intact.worst, intact.worst_case)
