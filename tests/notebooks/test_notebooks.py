"""The notebooks: each runs top to bottom on a fresh kernel in quick mode (VERENIKI_QUICK=1), and
the committed files carry the outputs of a full run of their present code, without errors,
execution counts or volatile metadata (``notebooks/build.py`` makes and checks them)."""

import copy
import importlib.util
import os
from pathlib import Path

import nbformat
import pytest

NOTEBOOK_DIR = Path(__file__).resolve().parents[2] / "notebooks"


def _load_build():
    spec = importlib.util.spec_from_file_location("notebook_build", NOTEBOOK_DIR / "build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


build = _load_build()


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    """The codegen cache of the notebook kernels: the caller's (CI shares one), else a temporary
    one for this module (compiled solvers are then shared by the notebooks of one test run)."""
    return os.environ.get(build.CACHE_ENV) or str(tmp_path_factory.mktemp("vereniki-cache"))


def test_every_notebook_is_listed_and_present():
    on_disk = sorted(p.name for p in NOTEBOOK_DIR.glob("*.ipynb"))
    assert on_disk == sorted(build.NOTEBOOKS)


@pytest.mark.parametrize("name", build.NOTEBOOKS)
def test_committed_notebook_carries_full_outputs_and_nothing_stale(name):
    nb = nbformat.read(NOTEBOOK_DIR / name, as_version=4)
    assert build.problems(nb, mode="full") == []


@pytest.mark.parametrize("name", build.NOTEBOOKS)
def test_notebook_runs_top_to_bottom_in_quick_mode(name, tmp_path, cache_dir):
    nb = build.execute(NOTEBOOK_DIR / name, quick=True, cache_dir=cache_dir, timeout=900)
    # executed: outputs and figures, no error, stripped, stamped as a quick run
    assert build.problems(nb, mode="quick") == []
    nbformat.validate(nb)
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                   for o in c.outputs)
    assert "QUICK mode" in text


def _executed_like(nb):
    nb = copy.deepcopy(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.execution_count = 7
            cell.metadata["execution"] = {"iopub.status.busy": "2024-01-01T00:00:00"}
            cell.outputs = [nbformat.v4.new_output("display_data",
                                                   data={"image/png": "iVBORw0KGgo="}),
                            nbformat.v4.new_output("execute_result", data={"text/plain": "1"},
                                                   execution_count=7)]
    nb.metadata["language_info"] = {"name": "python", "version": "3.11.2"}
    return nb


def test_strip_removes_counts_and_volatile_metadata_and_check_sees_stale_notebooks():
    nb = nbformat.read(NOTEBOOK_DIR / build.NOTEBOOKS[0], as_version=4)
    raw = _executed_like(nb)
    issues = " ".join(build.problems(raw))
    assert "execution_count" in issues and "timing metadata" in issues
    assert "language_info" in issues
    clean = build.strip(raw, "full")
    assert build.problems(clean) == []
    assert build.problems(clean, mode="quick") == ["outputs are from a 'full' run, not a 'quick' run"]
    # the code changes after the outputs were made: stale
    stale = copy.deepcopy(clean)
    next(c for c in stale.cells if c.cell_type == "code").source += "\nprint('edited')"
    assert any("source hash differs" in p for p in build.problems(stale))
    # an error output, or a traceback printed to a stream
    bad = copy.deepcopy(clean)
    cell = next(c for c in bad.cells if c.cell_type == "code")
    cell.outputs.append(nbformat.v4.new_output("error", ename="ValueError", evalue="boom",
                                               traceback=[]))
    cell.outputs.append(nbformat.v4.new_output("stream", name="stderr",
                                               text="Traceback (most recent call last):\n"))
    issues = " ".join(build.problems(bad))
    assert "error output ValueError: boom" in issues and "traceback in its stderr" in issues
    # not executed at all
    empty = copy.deepcopy(clean)
    for c in empty.cells:
        if c.cell_type == "code":
            c.outputs = []
    assert "no outputs (not executed)" in build.problems(empty)
