"""Figures of a run, as a small extensible API.

Every figure is an *axes function* ``draw(ax, scene)`` (see :class:`Scene`:
a one-member trajectory and its config), registered by name in
:data:`FIGURES`. :func:`write_figures` draws each registered figure for each
seed and saves PNG and PDF atomically. A feature adds a figure with
:func:`register_figure` and adds things to every plan view (trajectories,
final formation, animation frames) with :func:`flockform.plots.scene.register_layer`.

The registry lives in :mod:`flockform.plots.registry`; a feature registers
from its own plotting module, imported at the top of this file (after the
built-in figures, which :mod:`~flockform.plots.registry` defines), so that
matplotlib is imported only when plotting.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..scenario.config import ScenarioConfig
from ..trajectory import Trajectory
from . import obstacles as _obstacles  # noqa: F401  (registers the obstacle layer and figures)
from . import rings as _rings  # noqa: F401  (multi-circle figures and layer)
from . import three_d as _three_d  # noqa: F401  (the 3-D paths figure)
from .base import new_figure, save_figure
from .distances import plot_leader_distances, plot_rmse, plot_spacing
from .formation import plot_final_formation, plot_trajectories
from .functions import write_function_figures
from .registry import FIGURES, FigureSpec, register_figure
from .scene import SCENE_LAYERS, Layer, Scene, draw_scene, register_layer
from ..errors import InputError

__all__ = [
    "FigureSpec",
    "FIGURES",
    "register_figure",
    "write_figures",
    "Scene",
    "Layer",
    "SCENE_LAYERS",
    "register_layer",
    "draw_scene",
    "plot_trajectories",
    "plot_final_formation",
    "plot_leader_distances",
    "plot_spacing",
    "plot_rmse",
    "write_function_figures",
    "FIGURE_MAX_AGENTS",
    "WHOLE_SWARM_FIGURES",
    "figure_sample",
    "FigureScenes",
    "figure_scenes",
]

#: Beyond this many agents, :func:`write_figures` draws an evenly spaced
#: sample of this many agents (and says so in each title); the figures in
#: :data:`WHOLE_SWARM_FIGURES` still use every agent.
FIGURE_MAX_AGENTS = 2000

#: Figures of swarm-wide statistics, computed from every agent even when the
#: others show a sample (``spacing`` draws a sample of its curves).
WHOLE_SWARM_FIGURES = ("spacing", "rmse")


def figure_sample(n_agents: int, max_agents: int | None = None) -> np.ndarray | None:
    """Indices of the agents drawn in a figure: None (all) up to ``max_agents``, else ``max_agents`` evenly spaced ones.

    Parameters
    ----------
    n_agents : int
        N, the agents of the run.
    max_agents : int, optional
        Most agents a figure draws; default :data:`FIGURE_MAX_AGENTS`.

    Returns
    -------
    ndarray of int64, shape (max_agents,), or None
        Sorted agent indices, or None when every agent is drawn.
    """
    max_agents = FIGURE_MAX_AGENTS if max_agents is None else int(max_agents)
    if n_agents <= max_agents:
        return None
    return np.unique(np.linspace(0, n_agents - 1, max_agents).round().astype(np.int64))


@dataclass(frozen=True)
class FigureScenes:
    """What the figures of one batch member draw.

    Attributes
    ----------
    whole : Scene or None
        Every agent, for :data:`WHOLE_SWARM_FIGURES`; None when the trajectory
        holds only some agents (read back from a run with ``simulation.record_agents``).
    drawn : Scene
        The recorded agents (``simulation.record_agents``), an evenly spaced
        sample of them beyond :data:`FIGURE_MAX_AGENTS`, for the other figures.
    note : str
        The line added to their titles ("" when every agent is drawn).
    """

    whole: Scene | None
    drawn: Scene
    note: str

    def draw(self, name: str, dpi: int = 150):
        """Figure ``name`` of :data:`FIGURES` drawn from the scene it needs, with :attr:`note` under its title.

        Parameters
        ----------
        name : str
            A key of :data:`FIGURES`; a whole-swarm figure needs :attr:`whole`.
        dpi : int, optional

        Returns
        -------
        matplotlib.figure.Figure
        """
        spec = FIGURES[name]
        fig, ax = new_figure(spec.size, dpi=dpi)
        whole = name in WHOLE_SWARM_FIGURES
        spec.draw(ax, self.whole if whole else self.drawn)
        if self.note and not whole:
            ax.set_title(f"{ax.get_title()}\n{self.note}", fontsize="small")
        return fig


def figure_scenes(traj: Trajectory, config: ScenarioConfig | None = None, member: int = 0, seed: int | None = None) -> FigureScenes:
    """The scenes the figures of batch member ``member`` draw, and the title note that says so.

    Figures other than :data:`WHOLE_SWARM_FIGURES` draw the agents that
    ``trajectory.nc`` keeps (``config.simulation.record_agents``: agents
    ``0 … k−1``), so a figure drawn while running equals the one drawn from the
    run directory; beyond :data:`FIGURE_MAX_AGENTS` of them, an evenly spaced sample.

    Parameters
    ----------
    traj : Trajectory
        B members; every agent, or the subset a run directory holds.
    config : ScenarioConfig, optional
    member : int, optional
    seed : int, optional
    """
    scene = Scene.of(traj, config, member=member, seed=seed)
    k = config.simulation.record_agents if config is not None else None
    kept = scene.traj.recorded(k)
    sample = figure_sample(kept.q.shape[2])
    drawn = kept if sample is None else kept.agents(sample)
    parts = []
    if kept.is_subset:
        parts.append(f"{kept.subset_note} (simulation.record_agents)")
    if sample is not None:
        parts.append(f"{sample.size} of {kept.q.shape[2]}{' recorded' if kept.is_subset else ''} agents shown (evenly spaced indices)")
    return FigureScenes(None if scene.traj.is_subset else scene, Scene(drawn, config, seed), "; ".join(parts))


def write_figures(
    out: str | Path,
    traj: Trajectory,
    config: ScenarioConfig | None = None,
    seeds: Sequence[int] | None = None,
    formats: Sequence[str] = ("png", "pdf"),
    names: Sequence[str] | None = None,
) -> list[Path]:
    """Draw the registered figures of every batch member into folder ``out``.

    With one member the files are ``out/<name>.<fmt>``; with several,
    ``out/<name>_seed<seed>.<fmt>``. Figures whose ``applies(config)`` is
    false are skipped.

    Every figure but those in :data:`WHOLE_SWARM_FIGURES` draws the agents
    ``simulation.record_agents`` keeps, an evenly spaced sample of them beyond
    :data:`FIGURE_MAX_AGENTS`, and says so in its title (:func:`figure_scenes`).
    The whole-swarm figures need every agent: given a trajectory that holds
    only some (a run directory read back), they are left out by default and
    refused when named.

    Parameters
    ----------
    out : str | Path
    traj : Trajectory
    config : ScenarioConfig, optional
    seeds : Sequence[int], optional
    formats : Sequence[str], optional
    names : Sequence[str], optional

    Returns
    -------
    list of Path
        Every file written.
    """
    seeds = list(range(traj.batch_size)) if seeds is None else list(seeds)
    if len(seeds) != traj.batch_size:
        raise InputError(f"seeds must have one entry per member (B={traj.batch_size}); got {len(seeds)}")
    chosen = list(FIGURES) if names is None else list(names)
    unknown = [n for n in chosen if n not in FIGURES]
    if unknown:
        raise InputError(f"unknown figure(s) {unknown}; available: {list(FIGURES)}")
    if traj.is_subset:
        if names is None:
            chosen = [n for n in chosen if n not in WHOLE_SWARM_FIGURES]
        else:
            for n in chosen:
                if n in WHOLE_SWARM_FIGURES:
                    traj.require_whole_swarm(f"the {n} figure")
    chosen = [n for n in chosen if FIGURES[n].applies is None or FIGURES[n].applies(config)]
    out = Path(out)
    paths: list[Path] = []
    for b, seed in enumerate(seeds):
        scenes = figure_scenes(traj, config, member=b, seed=seed)
        suffix = "" if traj.batch_size == 1 else f"_seed{seed}"
        for name in chosen:
            paths += save_figure(scenes.draw(name), out / f"{name}{suffix}", formats)
    return paths
