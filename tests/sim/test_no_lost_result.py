"""No lost result, no partial record: a write failing half-way leaves nothing
half-written; ``vereniki run`` then writes its result to a fresh fallback directory and says
where."""

import contextlib
import errno
import importlib
import io
import json
import tempfile

import pytest

from sim.cli import main
from sim.io import atomic_write
from sim.study.engine import store as store_module
from sim.study.engine.spec import RunSpec
from sim.study.engine.store import RunStore


def _half_then_fail(real):
    """A ``json.dump`` that writes half of the text, then fails as a full disk does."""
    def dump(obj, f, **kw):
        text = json.dumps(obj, **kw)
        f.write(text[: len(text) // 2])
        raise OSError(errno.ENOSPC, "No space left on device")
    return dump


def test_a_store_write_failing_half_way_leaves_no_record(tmp_path, monkeypatch):
    store = RunStore(tmp_path)
    spec = RunSpec(task="B", controller="mbpid", t_final=1.0)
    monkeypatch.setattr(store_module.json, "dump", _half_then_fail(json.dump))
    with pytest.raises(OSError):
        store.save(spec, {"key": spec.key, "status": "ok"}, None)
    assert not store.json_path(spec).exists()
    assert list(store.dir.iterdir()) == []          # no temporary file left either
    assert store.load(spec) is None                 # so a resume runs it again


def test_run_writes_to_a_fallback_directory_when_out_fails_after_the_run(tmp_path, monkeypatch):
    out = tmp_path / "out"
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "system_tmp"))
    (tmp_path / "system_tmp").mkdir()

    def flaky(path, writer, binary=False):
        if path.parent == out and path.suffix == ".json":   # the disk fills at the summary
            return atomic_write(path, lambda f: _half_then_fail(None)({"x": 1}, f), binary)
        return atomic_write(path, writer, binary)

    monkeypatch.setattr(importlib.import_module("sim.run_record"), "atomic_write", flaky)
    err, stdout = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(stdout):
        code = main(["run", "--task", "B", "--controller", "mbpid", "--t-final", "1",
                     "--no-plots", "--out", str(out), "--name", "taskB_mbpid", "--quiet"])
    assert code == 1
    assert not list(out.glob("*.json")) and not list(out.glob(".*.tmp"))
    fallbacks = list((tmp_path / "system_tmp").glob("vereniki-results-*"))
    assert len(fallbacks) == 1
    saved = json.loads((fallbacks[0] / "taskB_mbpid.json").read_text())
    assert saved["config"]["controller"] == "mbpid"
    assert (fallbacks[0] / "taskB_mbpid.npz").exists()
    warning = err.getvalue().strip().splitlines()
    assert len(warning) == 1 and str(fallbacks[0]) in warning[0] and "No space" in warning[0]
    assert str(fallbacks[0]) in stdout.getvalue()


def test_a_campaign_report_goes_to_a_fallback_directory(tmp_path, monkeypatch):
    out = tmp_path / "out"
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "system_tmp"))
    (tmp_path / "system_tmp").mkdir()
    report = importlib.import_module("sim.study.report")
    real = report.atomic_write

    def flaky(path, writer, binary=False):
        if path.parent == out:
            raise OSError(errno.EROFS, "Read-only file system")
        return real(path, writer, binary)

    monkeypatch.setattr(report, "atomic_write", flaky)
    err, stdout = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(stdout):
        code = main(["compare", "--task", "B", "--controllers", "mbpid", "--t-final", "1",
                     "--jobs", "1", "--calm", "--sensor", "ideal", "--no-figures", "--quiet",
                     "--out", str(out)])
    assert code == 1
    (fallback,) = (tmp_path / "system_tmp").glob("vereniki-results-*")
    metrics = json.loads((fallback / "metrics.json").read_text())
    assert metrics["campaign"]["n_runs"] == 1 and (fallback / "report.md").exists()
    assert len(list((out / "runs").glob("*.json"))) == 1     # the run itself was kept
    assert not (out / "metrics.json").exists()
    assert str(fallback) in err.getvalue() and "Read-only" in err.getvalue()
