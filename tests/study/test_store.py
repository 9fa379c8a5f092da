"""The study store's faults: a record write failing half-way leaves nothing of that run
on disk, the campaign goes on with the run in memory, and ``--resume`` runs only that run again
with the same metrics. (SIGKILL + ``--resume`` is in ``test_campaign.py``.)"""

import errno
import json
import warnings
from types import SimpleNamespace

import numpy as np
import pytest

from sim.study import CampaignConfig, RunStore, deterministic_view, run_campaign
from sim.study.engine import store as store_module
from sim.study.engine.spec import RunSpec
from sim.study.engine.store import StoreError
from sim.study.report import finalize_metrics

SMALL = dict(studies=("robustness",), tasks=("A",), controllers=("mbpid",), seeds=1,
             t_final=20.0, mass_increases=(0.0, 0.3), environment="current",
             environment_config={"speed": 0.3}, sensor="ideal")


def _spec(**kw) -> RunSpec:
    return RunSpec(**{"task": "A", "controller": "mbpid", "t_final": 20.0, **kw})


def _half_then_fail(monkeypatch, fail_on: set[int]):
    """The store's ``json.dump``, which on the calls numbered in ``fail_on`` (1-based) writes
    half of the record and then raises ``ENOSPC`` (a disk filling up mid-write)."""
    calls = []

    def dump(obj, f, **kw):
        calls.append(1)
        if len(calls) in fail_on:
            text = json.dumps(obj, **kw)
            f.write(text[: len(text) // 2])
            f.flush()
            raise OSError(errno.ENOSPC, "No space left on device (injected)")
        return json.dump(obj, f, **kw)

    monkeypatch.setattr(store_module, "json", SimpleNamespace(dump=dump, loads=json.loads))
    return calls


def _leftovers(runs_dir):
    return sorted(p.name for p in runs_dir.iterdir()) if runs_dir.exists() else []


def test_a_write_failing_half_way_leaves_no_partial_record(tmp_path, monkeypatch):
    store = RunStore(tmp_path)
    spec = _spec()
    _half_then_fail(monkeypatch, fail_on={1})
    series = {"t": np.arange(3.0)}
    with pytest.raises(StoreError, match=r"cannot write run .*ENOSPC|No space left"):
        store.save(spec, {"key": spec.key, "status": "ok"}, series)
    assert _leftovers(store.dir) == []       # no record, no temporary file, no orphan series
    assert store.load(spec) is None
    # the next write works and is complete
    store.save(spec, {"key": spec.key, "status": "ok", "format": 0}, series)
    assert json.loads(store.json_path(spec).read_text())["status"] == "ok"
    assert store.npz_path(spec).exists()


def test_a_store_that_cannot_be_created_raises_store_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    store = RunStore(blocker)
    with pytest.raises(StoreError, match="cannot write run"):
        store.save(_spec(), {"status": "ok"}, {"t": np.zeros(2)})


def test_the_campaign_goes_on_when_a_record_cannot_be_written(tmp_path, monkeypatch):
    ref = run_campaign(CampaignConfig(**SMALL), tmp_path / "ref", jobs=1, progress=False)
    out = tmp_path / "faulty"
    with monkeypatch.context() as mp:
        _half_then_fail(mp, fail_on={1})
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = run_campaign(CampaignConfig(**SMALL), out, jobs=1, progress=False)
    said = [str(w.message) for w in caught]
    assert any("No space left" in m and "goes on" in m for m in said), said
    assert any("1 finished run(s) could not be written" in m for m in said), said
    # every run is in the result, one fewer on disk, and nothing partial is left
    assert res.n_executed == len(ref.records) == 2 and len(res.records) == 2
    on_disk = _leftovers(out / "runs")
    assert len(on_disk) == 1 and on_disk[0].endswith(".json"), on_disk
    view = json.dumps(deterministic_view(finalize_metrics(res, "t")), sort_keys=True)
    assert view == json.dumps(deterministic_view(finalize_metrics(ref, "t")), sort_keys=True)
    # resuming runs only the lost run, and the metrics are the same
    again = run_campaign(CampaignConfig(**SMALL), out, jobs=1, progress=False, resume=True)
    assert (again.n_executed, again.n_reused) == (1, 1)
    view_again = json.dumps(deterministic_view(finalize_metrics(again, "t")), sort_keys=True)
    assert view_again == view
