"""Files are written with the user's umask, as a plain ``open`` would, and figures through the
same atomic write."""

from __future__ import annotations

import json
import os
import stat

import pytest
from matplotlib.figure import Figure

from sim.io import atomic_write, save_figure, write_json


@pytest.fixture
def umask():
    def set_(mask):
        os.umask(mask)
    old = os.umask(0o022)
    yield set_
    os.umask(old)


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_atomic_write_applies_the_umask(tmp_path, umask, mask, mode):
    umask(mask)
    p = tmp_path / "result.json"
    atomic_write(p, lambda f: f.write("{}"))
    assert stat.S_IMODE(p.stat().st_mode) == mode
    plain = tmp_path / "plain.json"
    plain.write_text("{}")
    assert stat.S_IMODE(plain.stat().st_mode) == mode            # what open() gives


@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG"), (".pdf", b"%PDF"),
                                           (".svg", b"<?xml")])
def test_save_figure_writes_the_format_of_its_suffix(tmp_path, umask, suffix, magic):
    fig = Figure(figsize=(2, 2))
    fig.subplots().plot([0, 1], [1, 0])
    p = tmp_path / f"f{suffix}"
    assert save_figure(fig, p) is fig
    assert p.read_bytes().startswith(magic)
    assert stat.S_IMODE(p.stat().st_mode) == 0o644
    assert not [q for q in tmp_path.iterdir() if q.name.startswith(".")]   # no temporary left
    assert save_figure(fig, None) is fig


def test_machine_info_names_the_simd_flags(tmp_path, monkeypatch):
    import builtins

    from sim import io as sio

    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nflags\t\t: fpu avx2 sse4_2 fma ht avx512f\n")
    real_open = builtins.open
    monkeypatch.setattr(builtins, "open", lambda f, *a, **k: real_open(
        cpuinfo if f == "/proc/cpuinfo" else f, *a, **k))
    assert sio.simd_flags() == ["avx2", "avx512f", "fma", "sse4_2"]
    assert sio.machine_info()["simd"] == ["avx2", "avx512f", "fma", "sse4_2"]
    cpuinfo.write_text("processor\t: 0\n")
    assert sio.simd_flags() == []


def test_write_json_makes_the_directory_and_keeps_the_old_file_on_failure(tmp_path):
    path = write_json({"a": 1.5, "b": [1, 2]}, tmp_path / "new" / "r.json")
    assert json.loads(path.read_text()) == {"a": 1.5, "b": [1, 2]}
    with pytest.raises(TypeError):                  # not JSON: nothing half-written
        write_json({"a": object()}, path)
    assert json.loads(path.read_text()) == {"a": 1.5, "b": [1, 2]}
    assert [p.name for p in path.parent.iterdir()] == ["r.json"]
