"""The README and the documentation pages: the quick start is what CI runs, the images exist,
the Python example runs, and no page speaks of the project's history (tracker numbers, dates,
commit hashes)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()
PAGES = sorted((ROOT / "docs").rglob("*.md"))
HISTORY = {
    "tracker reference": re.compile(r"\bissues? +#?\d+", re.IGNORECASE),
    "date": re.compile(r"\b(19|20)\d\d-\d\d-\d\d\b"),
    "commit hash": re.compile(r"\bcommits? +`?[0-9a-f]{7,40}\b"),
}


def _block(text: str, heading: str, lang: str) -> str:
    """The first ``lang`` code block after ``heading``."""
    rest = text[text.index(heading):]
    m = re.search(rf"```{lang}\n(.*?)```", rest, re.DOTALL)
    assert m, f"no {lang} block after {heading!r}"
    return m.group(1)


def test_quick_start_is_what_ci_runs():
    commands = _block(README, "## Quick start", "bash").strip().splitlines()
    assert commands == ['python -m pip install -e ".[dev]" && vereniki reproduce', "python -m pytest"]
    ci = (ROOT / ".ci" / "run").read_text()
    assert 'python -m pip install -q -e ".[dev]"' in ci
    assert re.search(r"^python -m pytest$", ci, re.MULTILINE)


def test_readme_images_exist():
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README)
    assert images, "the README shows no image"
    for rel in images:
        assert (ROOT / rel).is_file(), rel


@pytest.mark.parametrize("path", [ROOT / "README.md", *PAGES], ids=lambda p: str(p.relative_to(ROOT)))
def test_page_has_no_history(path):
    text = path.read_text()
    found = [f"{what}: {m.group(0)!r}" for what, rx in HISTORY.items() for m in rx.finditer(text)]
    assert not found, f"{path.relative_to(ROOT)}: {found}"


def test_readme_python_example_runs(tmp_path, monkeypatch):
    """The README's API example, own controller included, as a user would paste it."""
    code = _block(README, "## Python API", "python")
    monkeypatch.chdir(tmp_path)                 # it saves into results/
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)
    mine = ns["res"]                            # the last run: the user's own controller
    assert mine.config["controller"] == "station-pd"
    assert mine.metrics["controller_failures"] == 0
    assert mine.metrics["in_target_at_end"]     # the PD settles in the 5 m circle
    assert (tmp_path / "results" / "taskA_station_pd.json").is_file()
