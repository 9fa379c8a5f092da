"""BLASFEO and HPIPM built on this machine for its SIMD level (optional).

The CasADi wheel's ``libblasfeo`` is built for a generic x86-64 (no AVX kernels), and its
``libhpipm`` links it. :func:`build` compiles both from source trees the user names (it never
downloads) for one BLASFEO target, ``HASWELL`` (AVX2, FMA) or ``SKYLAKE_X`` (AVX-512), into the
project's cache::

    <root>/hostblas/<target>-<key>/lib/libblasfeo_vereniki_<target>.so
                                  /lib/libhpipm_vereniki_<target>.so
                                  /include/               (both libraries' headers)
                                  /manifest.json

Their sonames are their own, so they cannot clash with the wheel's ``libblasfeo.so.0`` that
CasADi's fatrop loads into the same process. Generated solvers link them with
``CompileOptions(host_blas=<that directory>)``; the wheel's build stays the default.
``<key>`` hashes the CPU's flags that the target needs, the sources' versions and the compiler,
so that another machine or another source tree gets its own entry.

Use the versions the wheel links: BLASFEO 0.1.4.2 and the HPIPM of its date (see
``docs/nmpc.md``, "Host-built BLASFEO and HPIPM").
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from .cache import cache_root

__all__ = ["BLASFEO_TAG", "HPIPM_REVISION", "TARGETS", "build", "cpu_flags", "find", "host_target"]

#: The sources CasADi 3.8.2's wheel links: BLASFEO's release tag, and the HPIPM revision whose API
#: matches the wheel's libhpipm (the wheel records none; this one gives its iterates to 1e-10).
BLASFEO_TAG = "0.1.4.2"
HPIPM_REVISION = "57c5dba"

#: target -> (BLASFEO's TARGET, HPIPM's TARGET, CPU flags it needs)
TARGETS = {
    "HASWELL": ("X64_INTEL_HASWELL", "AVX", ("avx", "avx2", "fma")),
    "SKYLAKE_X": ("X64_INTEL_SKYLAKE_X", "AVX512", ("avx", "avx2", "fma", "avx512f", "avx512vl",
                                                     "avx512dq", "avx512bw")),
}
#: further BLASFEO make settings per target: 0.1.4.2's SKYLAKE_X lacks single-precision
#: kernels that its column-major BLAS API calls (spotrf), and hpipm needs only BLASFEO's own API
BLASFEO_MAKE = {"SKYLAKE_X": ("BLAS_API=0",)}
#: HPIPM archive members left out per target: the mixed-precision QP (``m_*``, unused by
#: CasADi) calls conversions that 0.1.4.2's SKYLAKE_X build does not have
HPIPM_DROP = {"SKYLAKE_X": "m_"}
MANIFEST = "manifest.json"


def cpu_flags() -> frozenset:
    """The CPU's feature flags (``/proc/cpuinfo``; empty where there is none)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


def host_target() -> str | None:
    """The best target of :data:`TARGETS` this CPU runs, or ``None``."""
    flags = cpu_flags()
    for name in ("SKYLAKE_X", "HASWELL"):
        if set(TARGETS[name][2]) <= flags:
            return name
    return None


def _check_target(target: str) -> None:
    if target not in TARGETS:
        raise ValueError(f"target={target!r} is not known; one of {sorted(TARGETS)}")
    missing = set(TARGETS[target][2]) - cpu_flags()
    if missing:
        raise ValueError(f"target={target!r} needs the CPU features {sorted(missing)}, "
                         "which this CPU lacks")


def _version(src: Path) -> str:
    try:
        out = subprocess.run(["git", "-C", str(src), "describe", "--tags", "--always"],
                             capture_output=True, text=True, check=True)
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _key(target: str, blasfeo: Path, hpipm: Path, cc: str) -> str:
    cc_version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
    flags = sorted(set(TARGETS[target][2]) & cpu_flags())
    data = [target, flags, _version(blasfeo), _version(hpipm), cc_version]
    if target in BLASFEO_MAKE:      # only then, so that the other targets keep their keys
        data += [list(BLASFEO_MAKE[target]), HPIPM_DROP.get(target)]
    return hashlib.sha256(json.dumps(data).encode()).hexdigest()[:12]


def _make(cwd: Path, *args: str) -> None:
    proc = subprocess.run(["make", *args], cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"make {' '.join(args)} in {cwd} failed: {proc.stderr[-2000:]}")


def find(target: str | None = None, cache_dir=None) -> Path | None:
    """The directory of a complete host build for ``target`` (default :func:`host_target`)."""
    target = target or host_target()
    root = cache_root(cache_dir) / "hostblas"
    if target is None or not root.is_dir():
        return None
    for d in sorted(root.glob(f"{target}-*")):
        try:
            manifest = json.loads((d / MANIFEST).read_text())
        except (OSError, ValueError):
            continue
        if manifest.get("target") == target and all((d / "lib" / n).exists()
                                                     for n in manifest["libraries"]):
            return d
    return None


def build(blasfeo_src, hpipm_src, target: str | None = None, cache_dir=None,
          cc: str = "gcc", jobs: int = 2, log=print) -> Path:
    """Build BLASFEO and HPIPM for ``target`` from the named source trees into the cache.

    Parameters
    ----------
    blasfeo_src, hpipm_src : path-like
        Source trees (copied; they are not modified).
    target : str, optional
        ``"HASWELL"`` or ``"SKYLAKE_X"``; default the best this CPU runs.
    cache_dir : path-like, optional
        Root of the project's cache (:func:`codegen.cache_root`).

    Returns
    -------
    pathlib.Path
        The build's directory (``lib/``, ``include/``, ``manifest.json``).

    Raises
    ------
    ValueError
        If a source tree is missing or the CPU lacks the target's features.
    RuntimeError
        If a build step fails (the message holds make's error output).
    """
    target = target or host_target()
    if target is None:
        raise ValueError(f"target=None: this CPU has none of the targets {sorted(TARGETS)}")
    _check_target(target)
    srcs = {"blasfeo_src": Path(blasfeo_src), "hpipm_src": Path(hpipm_src)}
    for name, p in srcs.items():
        marker = "blasfeo_target.h.in" if name == "blasfeo_src" else "ocp_qp"
        if not (p / marker).exists():
            raise ValueError(f"{name}={str(p)!r} is not a {name[:-4]} source tree "
                             f"(no {marker} in it)")
    b_target, h_target, _ = TARGETS[target]
    key = _key(target, srcs["blasfeo_src"], srcs["hpipm_src"], cc)
    root = cache_root(cache_dir) / "hostblas"
    out = root / f"{target}-{key}"
    if (out / MANIFEST).exists():
        return out
    root.mkdir(parents=True, exist_ok=True)
    libb, libh = f"libblasfeo_vereniki_{target}.so", f"libhpipm_vereniki_{target}.so"
    with tempfile.TemporaryDirectory(prefix=".tmp-", dir=root) as tmp:
        tmp = Path(tmp)
        ign = shutil.ignore_patterns(".git", "build", "*.o", "*.a", "*.so")
        b, h = tmp / "blasfeo", tmp / "hpipm"
        shutil.copytree(srcs["blasfeo_src"], b, ignore=ign, symlinks=True)
        shutil.copytree(srcs["hpipm_src"], h, ignore=ign, symlinks=True)
        log(f"building BLASFEO {_version(srcs['blasfeo_src'])} for {b_target} ...")
        _make(b, "static_library", f"-j{jobs}", f"TARGET={b_target}", "LA=HIGH_PERFORMANCE",
              "MF=PANELMAJ", f"CC={cc}", *BLASFEO_MAKE.get(target, ()))
        log(f"building HPIPM {_version(srcs['hpipm_src'])} for {h_target} ...")
        _make(h, "static_library", f"-j{jobs}", f"TARGET={h_target}", f"BLASFEO_PATH={b}",
              f"CC={cc}")
        if target in HPIPM_DROP:
            members = subprocess.run(["ar", "t", str(h / "libhpipm.a")], capture_output=True,
                                     text=True, check=True).stdout.split()
            drop = [m for m in members if m.startswith(HPIPM_DROP[target])]
            if drop:
                subprocess.run(["ar", "d", str(h / "libhpipm.a"), *drop], check=True)
        stage = tmp / "out"
        (stage / "lib").mkdir(parents=True)
        (stage / "include").mkdir()
        def link(so, a, *more):
            proc = subprocess.run(
                [cc, "-shared", f"-Wl,-soname,{so}", "-Wl,--no-undefined", "-o",
                 str(stage / "lib" / so), "-Wl,--whole-archive", str(a),
                 "-Wl,--no-whole-archive", *more, "-lm"], capture_output=True, text=True)
            if proc.returncode != 0:
                raise RuntimeError(f"linking {so} failed: {proc.stderr[-2000:]}")
        link(libb, b / "lib" / "libblasfeo.a")
        link(libh, h / "libhpipm.a", f"-L{stage / 'lib'}", f"-l:{libb}", "-Wl,-rpath,$ORIGIN")
        for inc in (b / "include", h / "include"):
            for f in inc.glob("*.h"):
                shutil.copy2(f, stage / "include" / f.name)
        (stage / MANIFEST).write_text(json.dumps({
            "target": target, "blasfeo_target": b_target, "hpipm_target": h_target,
            "blasfeo_version": _version(srcs["blasfeo_src"]),
            "hpipm_version": _version(srcs["hpipm_src"]), "compiler": cc,
            "cpu_flags": sorted(set(TARGETS[target][2]) & cpu_flags()),
            "libraries": [libb, libh]}, indent=2))
        try:
            os.rename(stage, out)
        except OSError:                 # built meanwhile by another process
            if not (out / MANIFEST).exists():
                raise
    return out
