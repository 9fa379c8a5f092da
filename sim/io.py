"""Files and provenance, each written once: atomic writes, JSON conversion, software versions,
machine information and the source commit.

Everything the project writes to disk (a run's ``.npz``/``.json``, a study's records, reports,
benchmark tables) goes through :func:`atomic_write`, so a reader never sees a half-written file.
"""

from __future__ import annotations

import datetime as _dt
import functools
import importlib.metadata
import json
import math
import os
import platform as _pyplatform
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
import scipy


def _umask() -> int:
    """The process's umask, read without changing it where Linux shows it (``os.umask`` can
    only be read by setting it, which would race with other threads creating files)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, writer, binary: bool = False) -> None:
    """Write ``path`` through ``writer(file)`` into a temporary file beside it, then rename.

    The file gets the mode a plain ``open`` would give it (0666 less the user's umask: 0644
    under umask 022), not ``mkstemp``'s 0600, so that colleagues can read the results. On any
    failure (including ``KeyboardInterrupt``) the temporary file is removed and ``path`` is
    left as it was.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_umask())
        with os.fdopen(fd, "wb" if binary else "w") as f:
            writer(f)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_json(doc, path: str | Path) -> Path:
    """``doc`` as indented JSON at ``path``, its directory made, written atomically
    (:func:`atomic_write`: a run that stops leaves the old file or the new one). Returns the
    path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda f: f.write(json.dumps(doc, indent=2) + "\n"))
    return path


def save_figure(fig, path: str | Path | None, dpi: int = 110):
    """Write the matplotlib Figure ``fig`` to ``path`` atomically (:func:`atomic_write`), in the
    format of its suffix (PNG by default); nothing if ``path`` is ``None``. Returns ``fig``."""
    if path is not None:
        path = Path(path)
        fmt = path.suffix.lstrip(".").lower() or "png"
        atomic_write(path, lambda f: fig.savefig(f, format=fmt, dpi=dpi), binary=True)
    return fig


def check_writable_dir(path: str | Path, name: str = "out") -> Path:
    """``path`` as a directory that can be written, created if missing; checked before a run
    so that its result cannot be lost to a bad ``--out``.

    Raises
    ------
    ValueError
        When ``path`` is a file, or cannot be created or written (naming ``name`` and why).
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{name}={str(path)!r} is a file, not a directory; give a directory "
                         "(created if missing)")
    try:
        p.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=p, prefix=".vereniki-probe.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ValueError(f"{name}={str(path)!r} is not a writable directory "
                         f"({exc.strerror or type(exc).__name__}); give one you can write") from None
    return p


def fallback_dir() -> Path:
    """A fresh directory under the system's temporary directory (``$TMPDIR``, else ``/tmp``),
    where a result goes when its own directory fails to take it after the run."""
    return Path(tempfile.mkdtemp(prefix="vereniki-results-"))


def jsonable(obj):
    """``obj`` with NumPy scalars and arrays turned into JSON types; non-finite floats -> ``None``."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj


def software_versions() -> dict:
    """Versions that a simulated result depends on."""
    return {"python": _pyplatform.python_version(), "casadi": ca.__version__,
            "numpy": np.__version__, "scipy": scipy.__version__}


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the source tree this package runs from (``+dirty`` if modified), or
    ``None`` outside a git checkout. Recorded with every run: ``--resume`` warns when it reuses
    runs made by other sources."""
    here = Path(__file__).resolve().parent.parent
    try:
        rev = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5)
        if rev.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True, timeout=5)
        return rev.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def all_versions() -> dict:
    """:func:`software_versions` plus the optional packages, this package, the commit and the
    platform: what a report or a benchmark table records."""
    v = software_versions()
    for mod in ("osqp", "matplotlib", "dask", "distributed"):
        try:
            v[mod] = __import__(mod).__version__
        except Exception:  # optional
            continue
    try:
        v["vereniki-dp"] = importlib.metadata.version("vereniki-dp")
    except Exception:
        v["vereniki-dp"] = None
    v["git_commit"] = git_commit()
    v["platform"] = _pyplatform.platform()
    v["cpu_count"] = os.cpu_count()
    return v


def cpu_model() -> str:
    """The processor's model name (``/proc/cpuinfo``), else what :mod:`platform` knows."""
    cpu = _pyplatform.processor() or _pyplatform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return cpu


def loadavg() -> list | None:
    """The 1, 5 and 15 minute load averages, or ``None`` where ``/proc/loadavg`` is missing."""
    try:
        return [float(v) for v in Path("/proc/loadavg").read_text().split()[:3]]
    except OSError:
        return None


def simd_flags() -> list[str]:
    """The CPU's SIMD flags (``/proc/cpuinfo``: the ones a BLAS or a compiler may use), sorted;
    empty where the file or its flags line is missing."""
    try:
        with open("/proc/cpuinfo") as f:
            flags = next(ln.split(":", 1)[1].split() for ln in f if ln.startswith(("flags", "Features")))
    except (OSError, StopIteration):
        return []
    return sorted(f for f in flags if f.startswith(("sse", "avx", "fma", "neon", "asimd")))


def machine_info() -> dict:
    """What a benchmark table says of the machine it was measured on, SIMD flags included (no
    compiler: the caller adds the codegen toolchain it used)."""
    return {
        "cpu": cpu_model(), "cores": os.cpu_count(), "simd": simd_flags(),
        "cores_available": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
        else None,
        "casadi": ca.__version__, "numpy": np.__version__, "python": _pyplatform.python_version(),
        "loadavg_start": loadavg(),
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
