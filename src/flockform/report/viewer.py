"""Trajectory data for the report's canvas player, as compact JSON.

The player itself is ``assets/viewer.js`` (vanilla JS, no network). This module
downsamples a :class:`~flockform.trajectory.Trajectory` to at most
``max_frames`` frames and rounds coordinates, so that a 120 s run of 8 agents
costs a few tens of kilobytes in the HTML file.
"""

from __future__ import annotations

from importlib import resources
from typing import Any, Sequence

import numpy as np

from ..animation import frame_indices
from ..geometry import interaction_range
from ..trajectory import Trajectory

__all__ = ["viewer_payload", "frame_indices", "viewer_script", "report_stylesheet"]

_SKIP_EVENT_KEYS = {"time_s", "batch", "kind"}


def _event_label(event: dict) -> str:
    extra = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in event.items() if k not in _SKIP_EVENT_KEYS)
    return f"{event['kind']} at {event['time_s']:.1f} s" + (f" ({extra})" if extra else "")


def _round(a: np.ndarray, decimals: int) -> list:
    return np.round(np.asarray(a, dtype=float), decimals).tolist()


def viewer_payload(
    traj: Trajectory,
    b: int = 0,
    max_frames: int = 300,
    circles: Sequence[float] | None = None,
    obstacles: Sequence[dict[str, float]] = (),
    decimals: int = 2,
    follow: bool = False,
    normal: Sequence[float] | None = None,
) -> dict[str, Any]:
    """The JSON object one player draws: batch member ``b`` of ``traj``.

    Parameters
    ----------
    traj : Trajectory
    b : int
        Batch member.
    max_frames : int
        Downsampling bound (evenly spaced frames, first and last kept).
    circles : sequence of float, optional
        Fixed desired radii around the leader (multi-circle rings). By default
        the player draws the single circle of radius d_L(t).
    obstacles : sequence of dict
        Static circular (spherical) obstacles ``{"x", "y", "R", "range"}`` (and ``"z"`` in
        3-D), where ``range`` is the radius within which agents interact with the obstacle.
    decimals : int
        Rounding of coordinates.
    follow : bool
        Start with the view following the leader (for runs whose start is spread far
        beyond the formation).
    normal : sequence of float, optional
        Normal of the formation plane (3-D runs); the player draws the desired circles
        in that plane. Default ``[0, 0, 1]``.

    Returns
    -------
    dict
        Keys ``dim`` (D, 2 or 3), ``t`` (F,), ``n``, ``q`` (F lists of D·N numbers
        x0, y0[, z0], x1, …), ``alive`` (F strings of N "0"/"1"), ``leader`` (F × D),
        ``dL``, ``d``, ``r`` (interaction range κ d(t)), ``events`` (``t``, ``kind``,
        ``label``), ``follow``, and optionally ``circles``, ``obstacles`` and ``normal``.
    """
    m = traj.member(b)
    idx = frame_indices(len(m.t), max_frames)
    D = int(m.q.shape[-1])
    q = m.q[idx, 0]
    n = int(q.shape[1])
    alive = m.alive[idx, 0]
    r = interaction_range(m.spacing[idx, 0], m.params.kappa[0])
    payload: dict[str, Any] = {
        "dim": D,
        "t": _round(m.t[idx], 3),
        "n": n,
        "q": _round(q.reshape(len(idx), D * n), decimals),
        "alive": ["".join("1" if a else "0" for a in row) for row in alive],
        "leader": _round(m.leader_q[idx], decimals),
        "dL": _round(m.d_L[idx, 0], 4),
        "d": _round(m.spacing[idx, 0], 4),
        "r": _round(r, 4),
        "events": [{"t": float(e["time_s"]), "kind": str(e["kind"]), "label": _event_label(e)} for e in m.events],
        "follow": bool(follow),
    }
    if circles is not None:
        payload["circles"] = [float(c) for c in circles]
    if obstacles:
        payload["obstacles"] = [{k: float(o[k]) for k in ("x", "y", "z", "R", "range") if k in o} for o in obstacles]
    if normal is not None:
        v = np.asarray(normal, dtype=float)
        payload["normal"] = (v / np.linalg.norm(v)).tolist()
    return payload


def _asset(name: str) -> str:
    return resources.files(__package__).joinpath("assets", name).read_text(encoding="utf-8")


def viewer_script() -> str:
    """Source of the canvas player (``assets/viewer.js``)."""
    return _asset("viewer.js")


def report_stylesheet() -> str:
    """CSS of the report (``assets/report.css``)."""
    return _asset("report.css")
