"""Where numba keeps the compiled kernels between processes.

The compiled kernels (:data:`COMPILED_SOURCES`: the cell list, the α/γ
kernels and terms, the fused loop) are compiled with ``cache=True`` so that
only the first process on a machine pays the JIT compile; later processes load
the machine code from disk. The cache lives in a per-user folder
(``platformdirs.user_cache_dir("flockform")/numba``, e.g.
``~/.cache/flockform/numba`` on Linux), never next to the installed sources,
so a read-only install works.

Rules, applied once when this module is first imported (every compiled module
imports it before decorating a kernel):

* ``NUMBA_CACHE_DIR`` set in the environment replaces the per-user folder;
* ``FLOCKFORM_JIT_CACHE=0`` turns the on-disk cache off (compile every time);
* otherwise the per-user folder is created and tested for writing; if that
  fails (read-only home, no home), the cache is off and the kernels compile in
  memory as before. Nothing is ever written into the package folder.

numba checks a cached kernel only against the timestamp of its own source
file, not against the kernels it calls from other files, so an edit of
``kernels.py`` would leave a stale ``fused.py`` kernel in the cache. The folder
is therefore keyed by a hash of every file of :data:`COMPILED_SOURCES` and
the numba version (``<cache>/<key>/``): any change of the compiled code starts
a fresh folder.

How numba's threads wait: the kernels' parallel regions run on numba's
OpenMP thread pool, whose idle threads by default spin (busy-wait) between
regions. On cores shared with other processes a spinning thread takes the time
slice the working one needs, and a step of a few milliseconds with three
parallel regions became ten times slower (``benchmarks/bench_cells.py``,
docs/performance.md). This module therefore sets ``OMP_WAIT_POLICY=PASSIVE``
(idle threads sleep) unless the environment already sets it; it takes effect
when numba starts its thread pool, at the first parallel kernel call of the
process, so it does nothing if that happened before flockform was imported.

Concurrent processes are safe: numba writes every index and data file to a
unique temporary name and renames it into place, and a stale or half-written
entry is recompiled, not loaded (numba keys entries on the source file's
timestamp and the CPU).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

__all__ = ["JIT_CACHE", "COMPILED_SOURCES", "cache_dir", "resolve_cache_dir", "source_key", "OMP_WAIT_POLICY"]

#: numba's OpenMP threads sleep between parallel regions unless the environment says otherwise.
OMP_WAIT_POLICY: str = os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

#: The modules with numba kernels, relative to the package folder.
COMPILED_SOURCES: tuple[str, ...] = (
    "jitcache.py",
    "terms/cells.py",
    "terms/kernels.py",
    "terms/alpha_numba.py",
    "engine/fused.py",
)


def source_key() -> str:
    """Hash of :data:`COMPILED_SOURCES` and the numba version, 16 hex digits."""
    from numba import __version__ as numba_version

    root = Path(__file__).parent
    digest = hashlib.sha1(numba_version.encode())
    for name in COMPILED_SOURCES:
        digest.update(name.encode())
        digest.update((root / name).read_bytes())
    return digest.hexdigest()[:16]


def resolve_cache_dir() -> str | None:
    """The folder numba should cache into, or None when on-disk caching is off.

    Returns
    -------
    str or None
        An existing, writable folder ``<root>/<source key>``; None if
        ``FLOCKFORM_JIT_CACHE=0`` or it cannot be created and written.
    """
    if os.environ.get("FLOCKFORM_JIT_CACHE", "1").strip().lower() in ("0", "false", "no", "off"):
        return None
    root = os.environ.get("NUMBA_CACHE_DIR")
    if not root:
        from platformdirs import user_cache_dir

        root = os.path.join(user_cache_dir("flockform", appauthor=False), "numba")
    try:
        chosen = os.path.join(root, source_key())
        os.makedirs(chosen, exist_ok=True)
        tempfile.TemporaryFile(dir=chosen).close()
    except OSError:
        return None
    return chosen


def _configure() -> str | None:
    path = resolve_cache_dir()
    if path is None:
        return None
    from numba.core import config

    # numba reads CACHE_DIR when a cached function is decorated, so this must
    # run before the kernels are decorated: every compiled module imports this one first.
    config.CACHE_DIR = path
    return path


_CACHE_DIR = _configure()

#: Whether the kernels are compiled with ``cache=True``.
JIT_CACHE: bool = _CACHE_DIR is not None


def cache_dir() -> str | None:
    """The folder the compiled kernels are cached in (None when caching is off)."""
    return _CACHE_DIR
