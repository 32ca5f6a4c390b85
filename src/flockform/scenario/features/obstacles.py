"""The ``[obstacles]`` feature: the β term of eq. 4 and the obstacle metrics.

A scenario with an ``[obstacles]`` table gets the β term of eq. 4 (the
``[scaling]`` table, :mod:`~flockform.scenario.features.scaling`, builds on
it). Its metrics (per batch member, merged into ``metrics.json``):

* ``min_obstacle_clearance``: smallest signed distance of any alive agent to any
  obstacle surface over the recorded frames (negative means a collision);
* ``min_clearance_per_obstacle``: the same per obstacle, keyed by config name;
* ``min_inter_agent_distance``: smallest distance between two alive agents;
* ``min_inter_agent_distance_after_forming``: the same over the frames from the
  first time the polygon is formed (:func:`~flockform.metrics.formation.time_to_form`),
  ``None`` if it never forms; the random initial positions do not count
  (the paper's "smallest distance between agents is 2", Sec. III-C);
* ``scaling_events``: ``[{time_s, kind, d_L}]`` with kind expand | shrink | restore;
* ``formation_radius``: desired d_L and the measured mean agent–leader distance,
  sampled once per second.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np
from pydantic import Field, create_model

from ...errors import ConfigError, InputError
from ...metrics.formation import min_inter_agent_distance
from ...metrics.obstacles import formation_radius, min_distance_after_forming, obstacle_clearance, scaling_events
from ...obstacles import ObstacleField, ObstaclesConfig
from ...shapes import SHAPE_MODELS
from ...state import State
from ...terms.beta import BetaSettings, BetaTerm
from ...terms.safety import SafetyFilter, moving_obstacle_problems
from ...trajectory import Trajectory
from ..extension import Extension, SimulationParts
from .obstacle_checks import layout_problems, step_stability_warning

if TYPE_CHECKING:
    from ..config import ScenarioConfig

__all__ = ["EXTENSION", "ObstacleExtension", "check_initial_clearance", "obstacles_model"]


def check_initial_clearance(field: ObstacleField, q: np.ndarray, seeds: Sequence[int], p: np.ndarray | None = None, dt: float = 0.0) -> None:
    """Raise :class:`ConfigError` if an agent starts inside (or on) an obstacle.

    With ``p`` and ``dt > 0`` it also checks explicit Euler's first anchor
    ``q + dt p`` against the obstacles at t = dt: that position does not depend
    on any control, so the safety filter (docs/obstacles.md, "Safety filter")
    needs it outside, as it needs the start.

    Parameters
    ----------
    field : ObstacleField
    q : ndarray, shape (B, N, D)
        Initial positions.
    seeds : sequence of int, length B
    p : ndarray, shape (B, N, D), optional
        Initial velocities (explicit Euler only).
    dt : float
        Step, s.
    """
    checks = [(q, 0.0, "starts inside the obstacle")]
    if p is not None and dt > 0:
        checks.append((q + dt * p, dt, f"is inside the obstacle at t = dt = {dt:g} s, where explicit Euler moves it without any control"))
    for pos, t, what in checks:
        clear = field.clearance(pos, t)
        if np.all(clear > 0):
            continue
        b, i, k = (int(x) for x in np.argwhere(clear <= 0)[0])
        raise ConfigError(
            f"obstacles.{field.names[k]}: agent {i} of seed {seeds[b]} {what} "
            f"(clearance {clear[b, i, k]:.3g}); move the obstacle, or change agents.init_std or the seed"
        )


def obstacles_model() -> type[ObstaclesConfig]:
    """The model of the ``[obstacles]`` table: circles, walls and one list per shape of :mod:`flockform.shapes`.

    Returns
    -------
    type
        :class:`~flockform.obstacles.ObstaclesConfig` itself when no shape is
        added, else a subclass of it with the added lists.
    """
    if not SHAPE_MODELS:
        return ObstaclesConfig
    fields = {shape.table: (list[shape], Field(default_factory=list)) for shape in SHAPE_MODELS}
    return create_model("ObstaclesConfig", __base__=ObstaclesConfig, __module__=__name__, **fields)


class ObstacleExtension(Extension):
    """The ``[obstacles]`` table: the β term of eq. 4 and the obstacle metrics (module docstring)."""

    table = "obstacles"
    model = obstacles_model()

    def check(self, cfg: ScenarioConfig) -> None:
        """The obstacles have the agents' dimension; with the safety filter, only circles and walls, and moving obstacles meet eq. S6 (see :meth:`Extension.check`).

        Eq. S6 (docs/obstacles.md, "Safety filter"): each moving obstacle moves
        less per step than its smallest surface gap to every other obstacle.
        """
        if cfg.obstacles.dim != cfg.agents.dim:
            raise InputError(f"obstacles: the obstacles are {cfg.obstacles.dim}-D but agents.dim = {cfg.agents.dim} (allowed: obstacles of dimension agents.dim)")
        if cfg.obstacles.safety == "cbf":
            plugged = [f"obstacles.{shape.table}" for shape in SHAPE_MODELS if getattr(cfg.obstacles, shape.table)]
            if plugged:
                raise InputError(
                    f"obstacles.safety = \"cbf\" covers circles, spheres and walls only, but {', '.join(plugged)} "
                    f"is set (allowed with cbf: obstacles.circles and obstacles.walls; or obstacles.safety = \"off\")"
                )
            dt = cfg.simulation.dt
            problems = moving_obstacle_problems(ObstacleField.from_config(cfg.obstacles), dt, cfg.simulation.t_final + 2 * dt)
            if problems:
                raise InputError("; ".join(problems))

    def contribute(self, cfg: ScenarioConfig, seeds: Sequence[int], parts: SimulationParts, state: State) -> None:
        """Check the start against the obstacles and add the β term (see :meth:`Extension.contribute`)."""
        field = ObstacleField.from_config(cfg.obstacles)
        euler = cfg.simulation.integrator == "euler"
        check_initial_clearance(field, state.q, seeds, state.p if euler else None, cfg.simulation.dt if euler else 0.0)
        errors, layout_warnings = layout_problems(cfg)
        if errors:
            raise ConfigError("; ".join(errors))
        parts.warnings.extend(layout_warnings)
        unstable = step_stability_warning(cfg)
        if unstable is not None:
            parts.warnings.append(unstable)
        settings = BetaSettings.from_config(cfg.obstacles, parts.formation.spacing.copy())
        parts.terms.append(BetaTerm(field, settings, velocity=cfg.model.options.beta_velocity))
        if cfg.obstacles.safety == "cbf":
            parts.filters.append(SafetyFilter(field, cfg.obstacles.safety_rate, cfg.obstacles.safety_margin))

    def metrics(self, cfg: ScenarioConfig, traj: Trajectory) -> list[dict]:
        """Clearance, inter-agent distance, scaling events and radius per member (module docstring)."""
        clear = obstacle_clearance(cfg, traj)
        names = ObstacleField.from_config(cfg.obstacles).names
        per_obstacle = np.nanmin(clear, axis=(0, 2))
        radius = formation_radius(traj)
        every = max(1, int(round(1.0 / (traj.dt * traj.stride))))
        sample = slice(None, None, every)
        min_dist = min_inter_agent_distance(traj)
        after = min_distance_after_forming(traj)
        return [
            {
                "min_obstacle_clearance": float(np.nanmin(per_obstacle[b])),
                "min_clearance_per_obstacle": {n: float(v) for n, v in zip(names, per_obstacle[b])},
                "min_inter_agent_distance": float(min_dist[b]),
                "min_inter_agent_distance_after_forming": after[b],
                "scaling_events": scaling_events(traj, b),
                "formation_radius": {
                    "time_s": [float(x) for x in traj.t[sample]],
                    "desired": [float(x) for x in traj.d_L[sample, b]],
                    "measured": [float(x) for x in radius[sample, b]],
                },
            }
            for b in range(traj.batch_size)
        ]


#: The extension this module registers (:data:`flockform.scenario.features.FEATURES`).
EXTENSION = ObstacleExtension()
