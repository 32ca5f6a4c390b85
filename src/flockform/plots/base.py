"""Shared plotting helpers: pyplot-free figures, atomic saving, agent colours, failure marks.

Figures are built with :class:`matplotlib.figure.Figure` directly (the Agg
canvas), never through ``pyplot``: nothing here changes the user's backend or
global state, and it works without a display.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..io.atomic import atomic_path
from ..trajectory import Trajectory

__all__ = ["new_figure", "save_figure", "agent_colors", "failure_times", "mark_failures", "FAILED_STYLE", "LEADER_STYLE", "DESIRED_STYLE"]

#: Marker style of failed agents (grey crosses), everywhere.
FAILED_STYLE = {"marker": "x", "color": "0.35", "s": 60, "linewidths": 2.0, "zorder": 5}
#: Marker style of the virtual leader.
LEADER_STYLE = {"marker": "*", "color": "black", "s": 140, "zorder": 6}
#: Line style of desired values (d_L, d, the desired circle).
DESIRED_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.4}


def new_figure(size: tuple[float, float] = (6.4, 4.8), dpi: int = 150) -> tuple[Figure, Axes]:
    """A new figure with one axes, on the Agg canvas (no pyplot).

    Parameters
    ----------
    size : tuple[float, float], optional
    dpi : int, optional
    """
    fig = Figure(figsize=size, dpi=dpi, layout="constrained")
    return fig, fig.add_subplot()


def save_figure(fig: Figure, stem: str | Path, formats: Sequence[str] = ("png", "pdf")) -> list[Path]:
    """Save ``fig`` as ``stem.<fmt>`` for each format, atomically; return the paths.

    Parameters
    ----------
    fig : Figure
    stem : str | Path
    formats : Sequence[str], optional
    """
    out = []
    for fmt in formats:
        path = Path(f"{stem}.{fmt}")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=fmt)
        out.append(path)
    return out


def agent_colors(n_agents: int) -> np.ndarray:
    """One RGBA colour per agent, shape (N, 4), from the ``tab10``/``tab20`` cycles.

    Parameters
    ----------
    n_agents : int
    """
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n_agents <= 10 else "tab20"]
    return np.array([cmap(i % cmap.N) for i in range(n_agents)])


def failure_times(traj: Trajectory, member: int = 0) -> list[tuple[float, int]]:
    """``(time_s, agent)`` of every failure of batch member ``member``, in time order.

    Parameters
    ----------
    traj : Trajectory
    member : int, optional
    """
    return sorted((float(e["time_s"]), int(e["agent"])) for e in traj.events if e.get("kind") == "fail" and e.get("batch") == member)


def mark_failures(ax: Axes, traj: Trajectory, member: int = 0) -> None:
    """Dotted vertical lines at the failure times on a time-axis plot.

    Parameters
    ----------
    ax : Axes
    traj : Trajectory
    member : int, optional
    """
    for i, (t, _) in enumerate(failure_times(traj, member)):
        ax.axvline(t, color="0.5", linestyle=":", linewidth=1.0, label="agent failure" if i == 0 else None)
