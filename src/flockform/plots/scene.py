"""The formation seen from above at one frame, drawn as a stack of layers.

A *layer* draws one kind of object at frame ``k`` of a one-member
:class:`Scene`: the desired circle, α-edges, agents, failed agents, the
leader. The snapshot figure, the trajectories figure and every frame of the
animation draw the same layers, so a feature adds itself everywhere with one
call, for example a layer that marks the leader's start (a copy of the list
is passed here, so the package's own :data:`SCENE_LAYERS` stays as it is):

>>> import flockform as ff
>>> from matplotlib.figure import Figure
>>> from matplotlib.patches import Circle
>>> from flockform.plots.scene import SCENE_LAYERS, Layer, Scene, draw_scene
>>> def draw_start(ax, scene, k):
...     ax.add_patch(Circle(tuple(scene.traj.leader_q[0, :2]), 0.5, color="0.6"))
>>> res = ff.run_scenario("polygon-failures", overrides={"simulation.t_final": 1.0})
>>> ax = Figure().subplots()
>>> draw_scene(ax, Scene.of(res.trajectory, res.config), k=-1, layers=[Layer("start", draw_start), *SCENE_LAYERS])
>>> len(ax.patches) >= 1
True

A feature registers its layer once, in its own plotting module, with
``register_layer(Layer(name, draw), before="desired-circle")`` (see
:mod:`flockform.plots.obstacles`).

Layers only read the trajectory and the config; they never run the model.
Positions in 3-D are drawn as their x–y projection.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle

from ..scenario.config import ScenarioConfig
from ..geometry import interaction_range
from ..metrics.formation import pairwise_distances
from ..trajectory import Trajectory
from .base import DESIRED_STYLE, FAILED_STYLE, LEADER_STYLE, agent_colors
from ..errors import InputError

__all__ = ["Scene", "Layer", "SCENE_LAYERS", "register_layer", "draw_scene", "alpha_edges", "view_limits"]


@dataclass(frozen=True)
class Scene:
    """One batch member's trajectory and the config it ran with.

    Attributes
    ----------
    traj : Trajectory
        A batch of one (see :meth:`Trajectory.member`).
    config : ScenarioConfig or None
    seed : int or None
    """

    traj: Trajectory
    config: ScenarioConfig | None = None
    seed: int | None = None

    @classmethod
    def of(cls, traj: Trajectory, config: ScenarioConfig | None = None, member: int = 0, seed: int | None = None) -> "Scene":
        """The scene of batch member ``member`` of ``traj``."""
        return cls(traj.member(member) if traj.batch_size > 1 else traj, config, seed)

    @property
    def sensed(self) -> np.ndarray:
        """Agents perceived as neighbours, shape (T, N): alive, or all in ``frozen`` failure mode."""
        alive = self.traj.alive[:, 0]
        if self.config is not None and self.config.failures.mode == "frozen":
            return np.ones_like(alive)
        return alive


@dataclass(frozen=True)
class Layer:
    """A named drawing step ``draw(ax, scene, k)``.

    ``on_paths`` says whether the trajectories figure draws it too (static
    things such as obstacles: yes; α-edges: no).
    """

    name: str
    draw: Callable[[Axes, Scene, int], None]
    on_paths: bool = True


def alpha_edges(scene: Scene, k: int) -> np.ndarray:
    """α-edges at frame ``k``: pairs of sensed agents closer than r = κ d(t) (eq. 1).

    Parameters
    ----------
    scene : Scene
    k : int

    Returns
    -------
    ndarray of int, shape (E, 2)
        Agent index pairs ``i < j``.
    """
    traj = scene.traj
    dist = pairwise_distances(traj.q[k, 0], scene.sensed[k])
    r = interaction_range(traj.spacing[k, 0], traj.params.kappa[0])
    i, j = np.nonzero(np.triu(dist < r, k=1))
    return np.stack([i, j], axis=1)


def _desired_circle(ax: Axes, scene: Scene, k: int) -> None:
    centre = scene.traj.leader_q[k, :2]
    ax.add_patch(Circle(tuple(centre), float(scene.traj.d_L[k, 0]), fill=False, label="desired circle", **DESIRED_STYLE))


def _alpha_edges(ax: Axes, scene: Scene, k: int) -> None:
    edges = alpha_edges(scene, k)
    if edges.size:
        q = scene.traj.q[k, 0, :, :2]
        ax.add_collection(LineCollection(q[edges], colors="tab:blue", linewidths=1.0, alpha=0.6, label="α-edges", zorder=2))


def _agents(ax: Axes, scene: Scene, k: int) -> None:
    alive = scene.traj.alive[k, 0]
    q = scene.traj.q[k, 0, :, :2]
    colors = agent_colors(q.shape[0])
    ax.scatter(q[alive, 0], q[alive, 1], c=colors[alive], s=45, edgecolors="black", linewidths=0.6, zorder=4, label="agents")


def _failed_agents(ax: Axes, scene: Scene, k: int) -> None:
    failed = ~scene.traj.alive[k, 0]
    if failed.any():
        q = scene.traj.q[k, 0, :, :2]
        ax.scatter(q[failed, 0], q[failed, 1], label="failed agents", **FAILED_STYLE)


def _leader(ax: Axes, scene: Scene, k: int) -> None:
    q_r = scene.traj.leader_q[k, :2]
    ax.scatter([q_r[0]], [q_r[1]], label="leader", **LEADER_STYLE)


#: The layers drawn, in order (later ones on top). Features insert theirs with :func:`register_layer`.
SCENE_LAYERS: list[Layer] = [
    Layer("desired-circle", _desired_circle),
    Layer("alpha-edges", _alpha_edges, on_paths=False),
    Layer("agents", _agents),
    Layer("failed-agents", _failed_agents),
    Layer("leader", _leader),
]


def register_layer(layer: Layer, before: str | None = None) -> None:
    """Add ``layer`` to :data:`SCENE_LAYERS` (replacing one of the same name), before ``before`` or on top.

    Parameters
    ----------
    layer : Layer
    before : str, optional
    """
    names = [lay.name for lay in SCENE_LAYERS]
    if layer.name in names:
        SCENE_LAYERS[names.index(layer.name)] = layer
        return
    if before is None:
        SCENE_LAYERS.append(layer)
        return
    if before not in names:
        raise InputError(f"before must name a registered layer {names}; got {before!r}")
    SCENE_LAYERS.insert(names.index(before), layer)


def draw_scene(ax: Axes, scene: Scene, k: int, layers: list[Layer] | None = None) -> None:
    """Draw ``layers`` (default: all of :data:`SCENE_LAYERS`) of frame ``k`` on ``ax``.

    Parameters
    ----------
    ax : Axes
    scene : Scene
    k : int
    layers : list[Layer], optional
    """
    for layer in SCENE_LAYERS if layers is None else layers:
        layer.draw(ax, scene, k)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")


def view_limits(scene: Scene, k: int, margin: float = 1.35) -> tuple[float, float, float]:
    """A square view around the leader at frame ``k``: ``(centre_x, centre_y, half_width)``.

    The half width covers the desired circle and every alive agent, times ``margin``.

    Parameters
    ----------
    scene : Scene
    k : int
    margin : float, optional
    """
    traj = scene.traj
    centre = traj.leader_q[k, :2]
    alive = traj.alive[k, 0]
    rel = np.abs(traj.q[k, 0, alive, :2] - centre)
    reach = max(float(traj.d_L[k, 0]), float(rel.max()) if rel.size else 0.0)
    return float(centre[0]), float(centre[1]), margin * reach
