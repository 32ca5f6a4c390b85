"""Where numba keeps the compiled kernels between processes.

The kernels of :mod:`flockform.fast` are compiled with ``cache=True`` so that
only the first process on a machine pays the JIT compile; later processes load
the machine code from disk. The cache lives in a per-user folder
(``platformdirs.user_cache_dir("flockform")/numba``, e.g.
``~/.cache/flockform/numba`` on Linux), never next to the installed sources,
so a read-only install works.

Rules, applied once when :mod:`flockform.fast` is first imported:

* ``NUMBA_CACHE_DIR`` set in the environment wins (numba's own setting);
* ``FLOCKFORM_JIT_CACHE=0`` turns the on-disk cache off (compile every time);
* otherwise the per-user folder is created and tested for writing; if that
  fails (read-only home, no home), the cache is off and the kernels compile in
  memory as before. Nothing is ever written into the package folder.

Concurrent processes are safe: numba writes every index and data file to a
unique temporary name and renames it into place, and a stale or half-written
entry is recompiled, not loaded (numba keys entries on the source file's
timestamp and the CPU).
"""

from __future__ import annotations

import os
import tempfile

__all__ = ["JIT_CACHE", "cache_dir", "resolve_cache_dir"]


def resolve_cache_dir() -> str | None:
    """The folder numba should cache into, or None when on-disk caching is off.

    Returns
    -------
    str or None
        An existing, writable folder; None if ``FLOCKFORM_JIT_CACHE=0`` or no
        writable per-user folder exists.
    """
    if os.environ.get("FLOCKFORM_JIT_CACHE", "1").strip() in ("0", "false", "no", "off"):
        return None
    chosen = os.environ.get("NUMBA_CACHE_DIR")
    if not chosen:
        from platformdirs import user_cache_dir

        chosen = os.path.join(user_cache_dir("flockform", appauthor=False), "numba")
    try:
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
    # run before the kernel modules are imported (flockform.fast does that).
    config.CACHE_DIR = path
    return path


_CACHE_DIR = _configure()

#: Whether the kernels are compiled with ``cache=True``.
JIT_CACHE: bool = _CACHE_DIR is not None


def cache_dir() -> str | None:
    """The folder the compiled kernels are cached in (None when caching is off)."""
    return _CACHE_DIR
