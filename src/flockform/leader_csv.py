"""A leader path read from a CSV file: columns ``t, x, y[, z]``, one sample per row.

A first row that does not parse as numbers is a header and is skipped; so are
blank lines and lines starting with ``#``. Times must be strictly increasing.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from .errors import InputError

__all__ = ["read_path_csv"]


def read_path_csv(path: str | Path) -> tuple[list[float], list[list[float]]]:
    """``(times, points)`` of a path CSV; ``points`` has 2 or 3 coordinates per row.

    Parameters
    ----------
    path : str or Path
        The CSV file: rows ``t, x, y`` or ``t, x, y, z`` (a header line is allowed).

    Raises
    ------
    ValueError
        Naming the file, and the line where it applies, for a missing or unreadable
        file, a row of the wrong width, a non-number or a non-finite number.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"leader.file {path}: no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"leader.file {path}: cannot read it ({err})") from None
    times: list[float] = []
    points: list[list[float]] = []
    width = None
    for line_no, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not cells or not any(cells) or cells[0].startswith("#"):
            continue
        try:
            values = [float(c) for c in cells]
        except ValueError:
            if not times and width is None:
                width = -1  # a header line: skip it, once
                continue
            raise InputError(f"leader.file {path}, line {line_no}: expected numbers t, x, y[, z]; got {row}") from None
        if len(values) not in (3, 4):
            raise InputError(f"leader.file {path}, line {line_no}: expected 3 or 4 columns (t, x, y[, z]); got {len(values)}")
        if width not in (None, -1) and len(values) != width:
            raise InputError(f"leader.file {path}, line {line_no}: {len(values)} columns after rows of {width}")
        if not all(math.isfinite(v) for v in values):
            raise InputError(f"leader.file {path}, line {line_no}: numbers must be finite; got {row}")
        width = len(values)
        times.append(values[0])
        points.append(values[1:])
    if len(times) < 2:
        raise InputError(f"leader.file {path}: needs at least 2 rows of t, x, y[, z]; got {len(times)}")
    return times, points
