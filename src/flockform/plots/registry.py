"""The figures of a run, by name: :data:`FIGURES` and :func:`register_figure`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from matplotlib.axes import Axes

from .distances import plot_leader_distances, plot_rmse, plot_spacing
from .formation import plot_final_formation, plot_trajectories
from .scene import Scene
from ..errors import InputError

if TYPE_CHECKING:
    from ..scenario.config import ScenarioConfig

__all__ = ["FigureSpec", "FIGURES", "register_figure"]


@dataclass(frozen=True)
class FigureSpec:
    """A figure of a run: ``draw(ax, scene)`` on one axes of ``size`` inches.

    ``applies(config)``, when given, says whether a run with that config gets
    this figure (e.g. only runs with obstacles); by default every run does.
    """

    draw: Callable[[Axes, Scene], None]
    size: tuple[float, float] = (6.4, 4.8)
    applies: Callable[[ScenarioConfig | None], bool] | None = None


#: Figures written by :func:`write_figures`, by file stem.
FIGURES: dict[str, FigureSpec] = {
    "trajectories": FigureSpec(plot_trajectories, (9.0, 5.0)),
    "leader_distances": FigureSpec(plot_leader_distances),
    "spacing": FigureSpec(plot_spacing),
    "rmse": FigureSpec(plot_rmse),
    "final_formation": FigureSpec(plot_final_formation, (6.0, 6.0)),
}


def register_figure(
    name: str,
    draw: Callable[[Axes, Scene], None],
    size: tuple[float, float] = (6.4, 4.8),
    applies: Callable[[ScenarioConfig | None], bool] | None = None,
) -> None:
    """Add (or replace) figure ``name`` in :data:`FIGURES` (see :class:`FigureSpec`).

    Parameters
    ----------
    name : str
    draw : Callable[[Axes, Scene], None]
    size : tuple[float, float], optional
    applies : Callable[[ScenarioConfig], bool], optional
    """
    if not name or "/" in name:
        raise InputError(f"figure name must be a non-empty file stem; got {name!r}")
    FIGURES[name] = FigureSpec(draw, size, applies)
