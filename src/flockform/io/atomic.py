"""Atomic file writes: write to a temporary file in the same folder, then ``os.replace``.

A reader (or a run killed midway) never sees a half-written file under the
final name: the temporary name starts with a dot and contains ``.tmp-``, and
it is removed when the writer fails.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator
from ..errors import InputError

__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_text", "ensure_dir", "TMP_MARKER"]

#: Every temporary file name contains this marker.
TMP_MARKER = ".tmp-"


def ensure_dir(path: str | Path, option: str = "--out") -> Path:
    """Create the output folder ``path`` (and its parents); bad paths raise one-line ``ValueError``.

    Parameters
    ----------
    path : str or Path
        The folder to create; an existing folder is reused.
    option : str
        The command-line option that named it, quoted in the error.

    Raises
    ------
    ValueError
        When ``path`` exists and is not a folder, or cannot be created
        (read-only or missing file system, no permission).
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{option} {path}: exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"{option} {path}: cannot create the directory ({err.strerror or err})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise InputError(f"{option} {path}: the directory is not writable")
    return path


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success move it onto ``path``.

    The temporary file keeps ``path``'s suffix, so writers that pick a format
    from the file name (matplotlib, ffmpeg) still work. On any exception the
    temporary file is deleted and ``path`` is left untouched.

    Parameters
    ----------
    path : str | Path

    Examples
    --------
    >>> with atomic_path(out / "figure.png") as tmp:  # doctest: +SKIP
    ...     fig.savefig(tmp)
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.stem}{TMP_MARKER}", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    os.chmod(tmp, 0o666 & ~_umask())
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; return ``path``.

    Parameters
    ----------
    path : str | Path
    data : bytes
    """
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically; return ``path``.

    Parameters
    ----------
    path : str | Path
    text : str
    """
    return atomic_write_bytes(path, text.encode("utf-8"))
