"""Execute the notebooks on a fresh kernel, strip what changes from run to run, check them.

The notebooks are committed with the outputs of a full run so that a reader sees the figures
without running anything. This script is what makes those outputs, and what the tests use to
execute the notebooks in quick mode and to check the committed files::

    python notebooks/build.py                 # full run of every notebook, written in place
    python notebooks/build.py codegen.ipynb   # one notebook
    python notebooks/build.py --quick --out /tmp/nb   # quick mode (VERENIKI_QUICK=1), elsewhere
    python notebooks/build.py --check         # committed notebooks: outputs, no errors, stripped

What is stripped: execution counts (cells and results), per-cell execution metadata (timings),
transient display ids and the kernel's Python version. What is added: ``metadata.vereniki``
with the mode of the run (``full`` / ``quick``) and a sha256 of the code cells' sources, so that
``--check`` sees a notebook whose code was edited after its outputs were made.

The kernel is the Python running this script (a kernel spec written to a temporary directory
for ``sys.executable``), whatever kernels the user has registered.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import os
import sys
import tempfile
import time
from pathlib import Path

from sim.study.notebooks.plan import QUICK_ENV  # the variable quick_mode() reads

HERE = Path(__file__).resolve().parent
NOTEBOOKS = ("lmpc_vs_nmpc.ipynb", "robustness.ipynb", "codegen.ipynb", "capability.ipynb")
KERNEL_NAME = "vereniki-python"
#: What a committed notebook says it runs on (a reader's standard Python 3 kernel).
KERNELSPEC = {"display_name": "Python 3", "language": "python", "name": "python3"}
LANGUAGE_INFO = {"name": "python"}
CACHE_ENV = "VERENIKI_CACHE_DIR"  # where codegen keeps compiled solvers


def source_hash(nb) -> str:
    """sha256 of the code cells' sources (what the outputs were computed from)."""
    h = hashlib.sha256()
    for cell in nb.cells:
        if cell.cell_type == "code":
            h.update(cell.source.encode())
            h.update(b"\0")
    return h.hexdigest()


def strip(nb, mode: str):
    """Copy of ``nb`` without execution counts and volatile metadata, stamped with ``mode``."""
    nb = copy.deepcopy(nb)
    for cell in nb.cells:
        cell.metadata.pop("execution", None)
        cell.metadata.pop("ExecuteTime", None)
        cell.metadata.pop("collapsed", None)
        if cell.cell_type == "code":
            cell.execution_count = None
            for out in cell.outputs:
                if "execution_count" in out:
                    out["execution_count"] = None
                out.pop("transient", None)
                if "metadata" in out and not out["metadata"]:
                    out["metadata"] = {}
    md = nb.metadata
    md["kernelspec"] = dict(KERNELSPEC)
    md["language_info"] = dict(LANGUAGE_INFO)
    for k in ("widgets", "papermill", "toc"):
        md.pop(k, None)
    md["vereniki"] = {"mode": mode, "source_sha256": source_hash(nb)}
    return nb


def _kernel_manager(spec_dir: str):
    """A kernel manager for this interpreter, independent of the user's registered kernels."""
    from ipykernel.kernelspec import write_kernel_spec
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import KernelManager

    write_kernel_spec(os.path.join(spec_dir, KERNEL_NAME))
    ksm = KernelSpecManager(kernel_dirs=[spec_dir], ensure_native_kernel=False)
    # IPC sockets in the private directory: no TCP ports to race for on a shared machine
    return KernelManager(kernel_name=KERNEL_NAME, kernel_spec_manager=ksm, transport="ipc",
                         ip=os.path.join(spec_dir, "kernel-ipc"))


def kernel_env(quick: bool, cache_dir: str | None = None) -> dict:
    """Environment of the notebook kernel: quick mode or not, the Agg backend, the cache."""
    env = dict(os.environ)
    env[QUICK_ENV] = "1" if quick else "0"
    env["MPLBACKEND"] = "Agg"
    if cache_dir is not None:
        env[CACHE_ENV] = str(cache_dir)
    env.setdefault("PYTHONWARNINGS", "default")
    return env


def execute(path: str | Path, quick: bool, cache_dir: str | None = None,
            timeout: int = 3600):
    """Run the notebook at ``path`` top to bottom on a fresh kernel; return it executed and
    stripped. Any cell that raises makes this raise (``nbclient`` ``CellExecutionError``)."""
    import nbformat
    from nbclient import NotebookClient

    path = Path(path)
    nb = nbformat.read(path, as_version=4)
    with tempfile.TemporaryDirectory(prefix="vereniki-kernel-") as spec_dir:
        km = _kernel_manager(spec_dir)
        client = NotebookClient(nb, timeout=timeout, km=km, kernel_name=KERNEL_NAME,
                                allow_errors=False, record_timing=False,
                                resources={"metadata": {"path": str(path.parent)}})
        try:
            client.execute(env=kernel_env(quick, cache_dir))
        finally:
            # a kernel manager passed in is not shut down by nbclient: end the kernel here
            if getattr(client, "kc", None) is not None:
                client.kc.stop_channels()
            if km.has_kernel:
                km.shutdown_kernel(now=True)
    return strip(nb, "quick" if quick else "full")


def problems(nb, mode: str = "full") -> list[str]:
    """What is wrong with a committed notebook (empty when nothing): it must carry outputs of a
    ``mode`` run of its present code, no error outputs or tracebacks, no execution counts and
    no volatile metadata."""
    out = []
    code = [c for c in nb.cells if c.cell_type == "code" and c.source.strip()]
    if not code:
        out.append("no code cells")
    if not any(c.outputs for c in code):
        out.append("no outputs (not executed)")
    n_images = 0
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        if cell.execution_count is not None:
            out.append(f"cell {i}: execution_count {cell.execution_count}")
        if "execution" in cell.metadata or "ExecuteTime" in cell.metadata:
            out.append(f"cell {i}: execution timing metadata")
        for o in cell.outputs:
            if o.get("output_type") == "error":
                out.append(f"cell {i}: error output {o.get('ename')}: {o.get('evalue')}")
            if o.get("output_type") == "stream" and "Traceback (most recent call last)" in o.get(
                    "text", ""):
                out.append(f"cell {i}: a traceback in its {o.get('name')} output")
            if o.get("execution_count") is not None:
                out.append(f"cell {i}: output with execution_count")
            if "transient" in o:
                out.append(f"cell {i}: transient output metadata")
            n_images += "image/png" in o.get("data", {})
    md = nb.metadata
    if md.get("language_info", {}) != LANGUAGE_INFO:
        out.append(f"language_info {md.get('language_info')} carries volatile fields")
    if md.get("kernelspec") != KERNELSPEC:
        out.append(f"kernelspec {md.get('kernelspec')} is not {KERNELSPEC}")
    stamp = md.get("vereniki", {})
    if stamp.get("mode") != mode:
        out.append(f"outputs are from a {stamp.get('mode')!r} run, not a {mode!r} run")
    if stamp.get("source_sha256") != source_hash(nb):
        out.append("code changed after the outputs were made (source hash differs): rebuild")
    if n_images == 0:
        out.append("no figure in the outputs")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help=f"notebooks (default: {', '.join(NOTEBOOKS)})")
    ap.add_argument("--quick", action="store_true", help="quick mode (VERENIKI_QUICK=1)")
    ap.add_argument("--out", help="write the executed notebooks here (default: in place)")
    ap.add_argument("--check", action="store_true", help="only check the committed notebooks")
    ap.add_argument("--cache-dir", help=f"{CACHE_ENV} for the kernel (default: unchanged)")
    args = ap.parse_args(argv)
    import nbformat

    names = args.names or list(NOTEBOOKS)
    paths = [HERE / Path(n).name for n in names]
    if args.check:
        bad = 0
        for p in paths:
            issues = problems(nbformat.read(p, as_version=4))
            bad += bool(issues)
            print(f"{p.name}: " + ("ok" if not issues else "; ".join(issues)))
        return 1 if bad else 0
    out_dir = Path(args.out) if args.out else HERE
    out_dir.mkdir(parents=True, exist_ok=True)
    total = time.perf_counter()
    for p in paths:
        t0 = time.perf_counter()
        nb = execute(p, quick=args.quick, cache_dir=args.cache_dir)
        target = out_dir / p.name
        tmp = target.with_suffix(".ipynb.tmp")
        nbformat.write(nb, tmp)
        os.replace(tmp, target)
        print(f"{p.name}: executed ({'quick' if args.quick else 'full'}) in "
              f"{time.perf_counter() - t0:.0f} s -> {target}", flush=True)
    print(f"all: {time.perf_counter() - total:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
