"""Content-addressed cache of compiled CasADi Functions.

Layout::

    <root>/codegen/<key[:16]>/<name>.c
                             /<name>.so
                             /manifest.json
    <root>/codegen/.tmp-*    builds in progress (same file system, so rename is atomic)
    <root>/codegen/.trash-*  corrupt entries being removed
    <root>/codegen/.lock-*   one advisory lock per key (empty files, kept)

An entry is *valid* when its manifest parses, records the full key, and the sha256 of the
``.so`` equals the one in the manifest. The hash is checked before ``dlopen``: loading a
truncated ELF file kills the process with SIGBUS (seen on CasADi 3.8.2 / glibc 2.36), it does not
raise.

Concurrency: correctness rests on the atomic rename of a complete build (:func:`install`); two
processes that miss the same key at once would both compile, so a builder holds the key's
advisory lock (:func:`key_lock`, ``flock``) while it compiles and the other waits, then finds
the entry and loads it. The lock is released by the kernel if its holder dies; a waiter gives up
waiting after ``timeout_s`` and compiles anyway (the rename still keeps the cache consistent).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import time
import uuid
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no lock, the rename protocol alone
    fcntl = None

__all__ = ["cache_root", "cached_tree", "clear_cache", "entries_dir", "key_lock"]

MANIFEST = "manifest.json"
_KEY_DIR_LEN = 16


def cache_root(cache_dir: str | os.PathLike | None = None) -> Path:
    """Root directory of the Vereniki cache.

    Parameters
    ----------
    cache_dir : str or path-like, optional
        Explicit root; wins over the environment.

    Returns
    -------
    pathlib.Path
        ``cache_dir`` if given, else ``$VERENIKI_CACHE_DIR`` if set, else
        ``$XDG_CACHE_HOME/vereniki``, else ``~/.cache/vereniki``. Not created here.
    """
    if cache_dir is not None:
        return Path(cache_dir).expanduser()
    env = os.environ.get("VERENIKI_CACHE_DIR", "").strip()
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    # The XDG spec says relative values are invalid and must be ignored.
    if xdg and os.path.isabs(xdg):
        return Path(xdg) / "vereniki"
    return Path.home() / ".cache" / "vereniki"


def entries_dir(cache_dir: str | os.PathLike | None = None) -> Path:
    """Directory that holds the codegen entries, ``<root>/codegen``."""
    return cache_root(cache_dir) / "codegen"


def clear_cache(cache_dir: str | os.PathLike | None = None) -> int:
    """Remove every codegen entry (and leftovers of interrupted builds).

    Only ``<root>/codegen`` is removed; other sub-directories of the root belong to other
    packages. Functions already loaded stay usable: their files are unlinked, not overwritten.

    Parameters
    ----------
    cache_dir : str or path-like, optional
        Root as in :func:`cache_root`.

    Returns
    -------
    int
        Number of entries removed (not counting temporary directories).
    """
    d = entries_dir(cache_dir)
    if not d.is_dir():
        return 0
    n = sum(1 for p in d.iterdir() if p.is_dir() and not p.name.startswith("."))
    shutil.rmtree(d, ignore_errors=True)
    return n


def entry_dir(root_entries: Path, key: str) -> Path:
    """Directory of the entry for ``key``."""
    return root_entries / key[:_KEY_DIR_LEN]


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_valid_manifest(entry: Path, key: str) -> dict | None:
    """Return the manifest of ``entry`` if the entry is valid for ``key``, else ``None``."""
    try:
        manifest = json.loads((entry / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(manifest, dict) or manifest.get("key") != key:
        return None
    try:
        so = entry / manifest["so_file"]
        if not so.is_file() or sha256_file(so) != manifest["so_sha256"]:
            return None
    except (KeyError, TypeError, OSError):
        return None
    return manifest


def new_tmp_dir(root_entries: Path, key: str) -> Path:
    """Create a private build directory next to the entries (same file system)."""
    root_entries.mkdir(parents=True, exist_ok=True)
    d = root_entries / f".tmp-{key[:_KEY_DIR_LEN]}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    d.mkdir()
    return d


def sweep_stale(root_entries: Path, max_age_s: float = 24 * 3600.0) -> None:
    """Delete ``.tmp-*`` / ``.trash-*`` directories older than ``max_age_s`` seconds.

    They are left behind only by processes killed mid-build; a day is far longer than any
    compile, so a live build is never swept.
    """
    if not root_entries.is_dir():
        return
    now = time.time()
    for p in root_entries.iterdir():
        if p.name.startswith((".tmp-", ".trash-")):
            try:
                if now - p.stat().st_mtime > max_age_s:
                    shutil.rmtree(p, ignore_errors=True)
            except OSError:
                pass


def discard(path: Path) -> None:
    """Move ``path`` out of the way under a unique name, then delete it.

    Renaming first keeps the entry name free at once, even if deletion is slow or fails.
    """
    trash = path.parent / f".trash-{path.name}-{uuid.uuid4().hex[:8]}"
    try:
        os.rename(path, trash)
    except FileNotFoundError:
        return
    shutil.rmtree(trash, ignore_errors=True)


@contextlib.contextmanager
def key_lock(root_entries: Path, key: str, timeout_s: float = 1800.0, poll_s: float = 0.1):
    """Hold the advisory lock of ``key`` (``<root>/codegen/.lock-<key[:16]>``) while compiling.

    Yields ``True`` when the lock is held, ``False`` when ``timeout_s`` [s] passed first (or
    the platform has no ``flock``): the caller then compiles without it. 30 min by default,
    longer than any compile of this project (1-2 min per NMPC solver at -O2).
    """
    if fcntl is None:
        yield False
        return
    root_entries.mkdir(parents=True, exist_ok=True)
    with open(root_entries / f".lock-{key[:_KEY_DIR_LEN]}", "a+b") as f:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    yield False
                    return
                time.sleep(poll_s)
        try:
            yield True
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def install(tmp: Path, entry: Path, key: str) -> tuple[dict, bool]:
    """Atomically move the finished build ``tmp`` to ``entry``.

    Parameters
    ----------
    tmp : pathlib.Path
        Complete build directory (manifest written last).
    entry : pathlib.Path
        Final entry directory.
    key : str
        Full cache key.

    Returns
    -------
    manifest : dict
        Manifest of the entry now in place.
    installed : bool
        True if ``tmp`` became the entry; False if a concurrent builder's valid entry was
        already there, in which case ``tmp`` has been deleted and that entry is used.
    """
    for _ in range(5):
        try:
            # rename(2) of a directory onto an existing non-empty directory fails, so at most
            # one builder wins; readers never see a half-written entry.
            os.rename(tmp, entry)
            manifest = read_valid_manifest(entry, key)
            if manifest is None:  # pragma: no cover - our own files just written
                raise RuntimeError(f"cache entry {entry} is invalid right after installing it")
            return manifest, True
        except OSError:
            if not entry.exists():
                raise
        manifest = read_valid_manifest(entry, key)
        if manifest is not None:
            shutil.rmtree(tmp, ignore_errors=True)
            return manifest, False
        # The existing entry is corrupt (or a foreign key prefix): move it aside and retry.
        discard(entry)
    raise RuntimeError(f"could not install cache entry {entry} after 5 attempts")


def cached_tree(key: str, make, cache_dir: str | os.PathLike | None = None) -> Path:
    """A directory built once per ``key`` under the cache root, by the protocol of the
    compiled Functions (private build directory, the key's lock, atomic rename).

    ``make(directory)`` builds the tree inside the empty ``directory`` and returns the path,
    relative to it, of its main file (a library), whose sha256 the manifest records and
    every later lookup checks. Returns the entry's directory.
    """
    entries = entries_dir(cache_dir)
    entry = entry_dir(entries, key)
    if read_valid_manifest(entry, key) is not None:
        return entry
    with key_lock(entries, key):
        if read_valid_manifest(entry, key) is not None:
            return entry
        if entry.exists():
            discard(entry)
        sweep_stale(entries)
        tmp = new_tmp_dir(entries, key)
        try:
            main = str(make(tmp))
            manifest = {"key": key, "kind": "tree", "so_file": main,
                        "so_sha256": sha256_file(tmp / main)}
            (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True))
            install(tmp, entry, key)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
    return entry
