"""Multi-circle figures in the run-figure registry (:data:`flockform.plots.FIGURES`).

Runs whose config has a ``[rings]`` table get ``ring_formation``,
``ring_leader_distances`` and ``ring_adjacent_distances`` (Fig. 11, drawn by
:mod:`flockform.plots.rings_axes`) and a plan-view layer with every planned ring.
The single-circle ``leader_distances``, ``spacing`` and ``rmse`` figures
compare every agent with one circle; they are skipped for such runs.
:func:`write_ring_function_figure` writes Fig. 4.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Sequence

from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ..scenario.config import ScenarioConfig
from ..params import ShapeParams
from .rings_axes import FIG4_RADII, plot_action_functions, plot_ring_adjacent_distances, plot_ring_formation, plot_ring_leader_distances
from ..scenario.features.rings import ring_plan
from .base import DESIRED_STYLE, save_figure
from .registry import FIGURES, register_figure
from .scene import Layer, Scene, register_layer

__all__ = ["has_rings", "write_ring_function_figure"]


def has_rings(cfg: ScenarioConfig | None) -> bool:
    """Whether a run's config describes a multi-circle formation.

    Parameters
    ----------
    cfg : ScenarioConfig
    """
    return cfg is not None and cfg.rings is not None


def _ring_circles(ax: Axes, scene: Scene, k: int) -> None:
    if not has_rings(scene.config):
        return
    centre = tuple(scene.traj.leader_q[k, :2])
    for i, r in enumerate(ring_plan(scene.config).radii):
        ax.add_patch(Circle(centre, float(r), fill=False, label="planned rings" if i == 0 else None, **DESIRED_STYLE | {"linewidth": 0.8}))


def write_ring_function_figure(out: str | Path, shape: ShapeParams | None = None, radii: Sequence[float] = FIG4_RADII, kappa: float = 1.2, formats: Sequence[str] = ("png", "pdf")) -> list[Path]:
    """Write ``fig4_multicircle`` (eq. 9 action and potential, Fig. 4) into ``out``.

    Parameters
    ----------
    out : str | Path
    shape : ShapeParams, optional
    radii : Sequence[float], optional
    kappa : float, optional
    formats : Sequence[str], optional
    """
    fig = Figure(figsize=(10, 4), dpi=150, layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    plot_action_functions(ax1, ax2, radii=radii, kappa=kappa, shape=shape)
    fig.suptitle("Fig. 4: piecewise leader action and potential (eq. 9)")
    return save_figure(fig, Path(out) / "fig4_multicircle", formats)


def _register() -> None:
    """Add the ring figures and layer, and skip the single-circle distance figures for ring runs."""
    register_figure("ring_formation", lambda ax, sc: plot_ring_formation(sc.traj, sc.config, ax), (6.5, 6.5), has_rings)
    register_figure("ring_leader_distances", lambda ax, sc: plot_ring_leader_distances(sc.traj, sc.config, ax), (7.0, 4.8), has_rings)
    register_figure("ring_adjacent_distances", lambda ax, sc: plot_ring_adjacent_distances(sc.traj, sc.config, ax), (7.0, 4.8), has_rings)
    for name in ("leader_distances", "spacing", "rmse"):
        if name in FIGURES:
            old = FIGURES[name].applies
            FIGURES[name] = replace(FIGURES[name], applies=lambda cfg, old=old: not has_rings(cfg) and (old is None or old(cfg)))
    register_layer(Layer("planned-rings", _ring_circles), before="desired-circle")


_register()
