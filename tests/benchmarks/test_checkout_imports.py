"""Every benchmark measures the checkout it is run from, not the copy that is installed.

``pip install -e .`` maps ``model``, ``ocp``, ``sim`` and ``codegen`` to one checkout; a
benchmark run from another (a second clone, a git worktree) would otherwise import that one's
code and time it, silently. Each script puts its own checkout first on ``sys.path``. The check
shadows the four packages with stand-ins that refuse to import and imports every script (its
``__main__`` block not run) as ``python benchmarks/<script>.py`` would.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("model", "ocp", "sim", "codegen")

CHECK = textwrap.dedent("""
    import json, runpy, sys
    from pathlib import Path
    packages, scripts = json.loads(sys.argv[1])
    base, failed = list(sys.path), {}
    for script in scripts:
        for name in [m for m in sys.modules if m.split(".")[0] in packages]:
            del sys.modules[name]
        sys.path[:] = [str(Path(script).parent)] + base     # as `python script.py` starts
        try:
            runpy.run_path(script, run_name="checkout_check")
        except ImportError as exc:
            failed[Path(script).name] = str(exc)
    print(json.dumps(failed))
""")


def test_every_benchmark_imports_the_checkout_it_is_run_from(tmp_path):
    for name in PACKAGES:        # an installed copy that says so when it is imported
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text(
            f"raise ImportError('the installed {name} was imported, not the checkout\\'s')\n")
    scripts = sorted(str(p) for p in (ROOT / "benchmarks").glob("*.py"))
    assert len(scripts) > 20
    out = subprocess.run([sys.executable, "-c", CHECK, json.dumps([PACKAGES, scripts])],
                         cwd=tmp_path, env={"PYTHONPATH": str(tmp_path), "MPLBACKEND": "Agg",
                                            "PATH": "/usr/bin:/bin"},
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    failed = json.loads(out.stdout.strip().splitlines()[-1])
    assert not failed, failed
