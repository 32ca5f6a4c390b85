"""Obstacles and their β-agents (Olfati-Saber 2006, Sec. VII; the paper, eq. 4).

An obstacle k induces, for every α-agent i, one β-agent: the point of the
obstacle's surface closest to the agent, ``q̂_{i,k}``, moving with velocity
``p̂_{i,k}``. Two shapes are supported:

* **circles** (spheres in 3-D) with centre ``y_k`` and radius ``R_k``, OS06 eq. 40;
* **walls**, hyperplanes through ``y_k`` with unit normal ``a_k``, OS06 eq. 39.
  The free side is the one the normal points to; the half-space behind the
  wall is the obstacle.

Each obstacle's reference point (centre or wall point) follows a path: at rest
(a :class:`~flockform.leader.Stationary` path) or piecewise linear through
waypoints (:class:`~flockform.leader.Waypoints`). OS06 treats obstacles at rest;
for a moving obstacle with velocity ``v_k`` the β-agent velocity used here is
the exact time derivative of ``q̂_{i,k}`` (see :func:`project_circles`), which
reduces to OS06 eqs. 39–40 when ``v_k = 0``.

This module also holds the ``[obstacles]`` table of a scenario file
(:class:`ObstaclesConfig`).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .leader import Reference, Stationary, Waypoints
from .errors import InputError

#: How the β term's d′ follows the spacing (``obstacles.spacing``): the one list of the choices.
BETA_SPACINGS: tuple[str, ...] = ("current", "nominal")
BetaSpacing = Literal[BETA_SPACINGS]

__all__ = [
    "PlacedConfig",
    "PathConfig",
    "CircleConfig",
    "WallConfig",
    "ObstaclesConfig",
    "ObstacleField",
    "project_circles",
    "project_walls",
]

_STRICT = ConfigDict(frozen=True, extra="forbid")

#: Below this distance from a circle's centre the outward direction is undefined;
#: the projection then uses this floor (the agent is deep inside the obstacle).
_CENTRE_FLOOR = 1e-12


class PathConfig(BaseModel):
    """A piecewise-linear path: the point is at ``points[k]`` at ``times[k]`` (at rest before and after)."""

    model_config = _STRICT

    times: list[float] = Field(min_length=1, description="strictly increasing times in s")
    points: list[list[float]] = Field(min_length=1, description="one point (length 2 or 3) per time")

    @model_validator(mode="after")
    def _consistent(self) -> "PathConfig":
        if len(self.times) != len(self.points):
            raise InputError(f"path.times and path.points must have equal length; got {len(self.times)} and {len(self.points)}")
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise InputError("path.times must be strictly increasing")
        dims = {len(p) for p in self.points}
        if len(dims) != 1 or not dims <= {2, 3}:
            raise InputError(f"path.points must all have length 2 or all length 3; got lengths {sorted(dims)}")
        return self

    def reference(self) -> Reference:
        """The path as a :class:`~flockform.leader.Waypoints` reference."""
        return Waypoints(np.array(self.times), np.array(self.points))


class _Placed(BaseModel):
    """An obstacle anchored at a fixed point or moving along ``path``; subclasses name the anchor field.

    A new shape (:mod:`flockform.shapes`) subclasses it as :class:`PlacedConfig`
    and adds the class attribute ``table`` (its key in ``[obstacles]``), the
    classmethods ``project(q, p, items, t)`` and ``clearance(q, items, t)``
    (the β-agents and signed distances of a list of such obstacles, with the
    shapes of :meth:`ObstacleField.project` and :meth:`ObstacleField.clearance`)
    and the method ``draw(ax, t)``.
    """

    model_config = _STRICT

    _anchor_name: ClassVar[str]
    path: PathConfig | None = Field(None, description="path of the anchor point of a moving obstacle")

    @property
    def _anchor(self) -> list[float] | None:
        return getattr(self, self._anchor_name)

    @model_validator(mode="after")
    def _placed(self):
        anchor, name = self._anchor, self._anchor_name
        if (anchor is None) == (self.path is None):
            raise InputError(f"give exactly one of {name} (at rest) or path (moving)")
        if anchor is not None and len(anchor) not in (2, 3):
            raise InputError(f"{name} must have length 2 or 3; got {len(anchor)}")
        return self

    @property
    def dim(self) -> int:
        """Space dimension D (2 or 3)."""
        return len(self._anchor) if self._anchor is not None else len(self.path.points[0])

    def reference(self) -> Reference:
        """The anchor's trajectory: at rest or along the path."""
        return Stationary(np.array(self._anchor)) if self._anchor is not None else self.path.reference()


#: The public name of the base class of an obstacle's config (see :mod:`flockform.shapes`).
PlacedConfig = _Placed


class CircleConfig(_Placed):
    """A circular (2-D) or spherical (3-D) obstacle, at rest at ``center`` or moving along ``path``."""

    _anchor_name: ClassVar[str] = "center"
    radius: float = Field(gt=0, description="obstacle radius R_k > 0")
    center: list[float] | None = Field(None, description="centre y_k of an obstacle at rest")


class WallConfig(_Placed):
    """A wall: the hyperplane through ``point`` with normal ``normal`` (pointing to the free side)."""

    _anchor_name: ClassVar[str] = "point"
    normal: list[float] = Field(min_length=2, max_length=3, description="normal a_k pointing to the free side, non-zero")
    point: list[float] | None = Field(None, description="a point y_k of a wall at rest")

    @model_validator(mode="after")
    def _valid_normal(self) -> "WallConfig":
        if float(np.linalg.norm(self.normal)) <= 1e-12:
            raise InputError(f"normal must be a non-zero vector; got {self.normal}")
        if len(self.normal) != self.dim:
            raise InputError(f"normal must have the length of the wall point ({self.dim}); got {len(self.normal)}")
        return self

    @property
    def unit_normal(self) -> np.ndarray:
        """The normal scaled to length 1, shape (D,)."""
        n = np.asarray(self.normal, dtype=float)
        return n / np.linalg.norm(n)


class ObstaclesConfig(BaseModel):
    """The ``[obstacles]`` table: obstacle shapes and the β-interaction settings.

    ``safety = "cbf"`` adds the barrier filter of :mod:`flockform.terms.safety`
    (not in the paper) with rate ``safety_rate`` and margin ``safety_margin``.

    The paper gives no d′ or r′; the defaults are Olfati-Saber's (reading 3, docs/readings.md):
    ``d′ = 0.6 d``, ``r′ = 1.2 d′`` and ``h_β = 0.9``. ``spacing`` says which d
    they follow: ``"current"`` (default) uses d(t) of eq. 8 as it changes with
    failures and size scaling; ``"nominal"`` uses the d in force at t = 0.
    """

    model_config = _STRICT

    circles: list[CircleConfig] = Field(default_factory=list)
    walls: list[WallConfig] = Field(default_factory=list)
    d_prime_ratio: float = Field(0.6, gt=0, lt=2, description="d′ = d_prime_ratio · d, 0 < ratio < 2")
    d_prime: float | None = Field(None, gt=0, description="a fixed d′ in length units, > 0 (the authors' scripts use 3); replaces d_prime_ratio and spacing")
    r_prime_ratio: float = Field(1.2, gt=1, lt=2, description="r′ = r_prime_ratio · d′, 1 < ratio < 2")
    h_beta: float = Field(0.9, gt=0, lt=1, description="bump parameter h of the β interaction, 0 < h_beta < 1")
    spacing: BetaSpacing = "current"
    allow_overlap: bool = Field(False, description="allow obstacles that intersect each other")
    safety: Literal["off", "cbf"] = Field(
        "off", description="'cbf' adds the barrier filter of flockform.terms.safety on top of the β term (no agent enters an obstacle); 'off' is the paper's β term alone"
    )
    safety_rate: float = Field(2.0, gt=0, le=1000, description="barrier rate α in 1/s: clearance decays at most like exp(−α t), 0 < α <= 1000")
    safety_margin: float = Field(1e-3, gt=0, le=1, description="clearance m in m the barrier decays toward, 0 < m <= 1")

    def placed(self) -> list[_Placed]:
        """Every obstacle of the table: circles, walls, then each added shape's list, in field order.

        Returns
        -------
        list of PlacedConfig
        """
        return [o for name in type(self).model_fields if isinstance(getattr(self, name), list) for o in getattr(self, name) if isinstance(o, _Placed)]

    def extra_shapes(self) -> list[tuple[type[_Placed], tuple[_Placed, ...]]]:
        """The non-empty lists of added shapes (:mod:`flockform.shapes`) as ``(model, items)``, in field order.

        Returns
        -------
        list of (type, tuple)
        """
        out = []
        for name in type(self).model_fields:
            if name in ("circles", "walls"):
                continue
            items = getattr(self, name)
            if isinstance(items, list) and items and isinstance(items[0], _Placed):
                out.append((type(items[0]), tuple(items)))
        return out

    def d_prime_at(self, spacing: float) -> float:
        """d′ at the spacing d: the fixed ``d_prime`` if set, else ``d_prime_ratio · d``."""
        return float(self.d_prime) if self.d_prime is not None else self.d_prime_ratio * float(spacing)

    @model_validator(mode="after")
    def _valid_field(self) -> "ObstaclesConfig":
        if not self.placed():
            raise InputError("obstacles: give at least one entry in circles or walls")
        dims = {o.dim for o in self.placed()}
        if len(dims) != 1:
            raise InputError(f"obstacles: all obstacles must have the same dimension; got {sorted(dims)}")
        if not self.allow_overlap:
            _check_no_overlap(self)
        return self

    @property
    def dim(self) -> int:
        """Space dimension D of the obstacles (2 or 3)."""
        return self.placed()[0].dim


def _check_times(cfg: ObstaclesConfig) -> list[float]:
    """Instants at which overlap is checked: t = 0 and every waypoint time."""
    times = {0.0}
    for o in cfg.placed():
        if o.path is not None:
            times.update(o.path.times)
    return sorted(times)


def _check_no_overlap(cfg: ObstaclesConfig) -> None:
    """Raise if two circles, or a circle and a wall, intersect at a checked instant.

    Moving obstacles are checked at t = 0 and at every waypoint time of any
    path (between waypoints each obstacle moves on a straight line, but two of
    them may still meet in between; that case is not detected).
    """
    for t in _check_times(cfg):
        centres = [c.reference().position(t) for c in cfg.circles]
        for (i, a), (j, b) in combinations(enumerate(cfg.circles), 2):
            gap = float(np.linalg.norm(centres[i] - centres[j])) - a.radius - b.radius
            if gap <= 0:
                raise InputError(
                    f"obstacles.circles[{i}] and obstacles.circles[{j}] overlap at t={t:g} s (surface gap {gap:.4g}); "
                    "move them apart or set obstacles.allow_overlap = true"
                )
        for j, w in enumerate(cfg.walls):
            y = w.reference().position(t)
            for i, c in enumerate(cfg.circles):
                gap = float((centres[i] - y) @ w.unit_normal) - c.radius
                if gap <= 0:
                    raise InputError(
                        f"obstacles.circles[{i}] crosses obstacles.walls[{j}] at t={t:g} s (surface gap {gap:.4g}); "
                        "move it to the wall's free side or set obstacles.allow_overlap = true"
                    )


def project_circles(q: np.ndarray, p: np.ndarray, centers: np.ndarray, velocities: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """β-agents of circular/spherical obstacles, OS06 eq. 40 (reading 3, docs/readings.md).

    With ``μ = R_k / ‖q_i − y_k‖``, ``a_k = (q_i − y_k)/‖q_i − y_k‖`` and
    ``P = I − a_k a_kᵀ``: ``q̂ = μ q_i + (1 − μ) y_k`` and
    ``p̂ = v_k + μ P (p_i − v_k)``, the time derivative of ``q̂`` for a centre
    moving at ``v_k`` (OS06's ``p̂ = μ P p_i`` when ``v_k = 0``).

    Parameters
    ----------
    q, p : ndarray, shape (B, N, D)
    centers, velocities : ndarray, shape (K, D)
    radii : ndarray, shape (K,)

    Returns
    -------
    q_hat, p_hat : ndarray, shape (B, N, K, D)
    """
    rel = q[:, :, None, :] - centers[None, None]
    dist = np.maximum(np.sqrt(np.einsum("bnkd,bnkd->bnk", rel, rel)), _CENTRE_FLOOR)
    a = rel / dist[..., None]
    mu = (radii / dist)[..., None]
    q_hat = centers + radii[:, None] * a
    dp = p[:, :, None, :] - velocities[None, None]
    tangential = dp - np.einsum("bnkd,bnkd->bnk", dp, a)[..., None] * a
    p_hat = velocities + mu * tangential
    return q_hat, p_hat


def project_walls(q: np.ndarray, p: np.ndarray, points: np.ndarray, velocities: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """β-agents of hyperplanes (walls), OS06 eq. 39.

    With ``P = I − a_k a_kᵀ``: ``q̂ = P q_i + (I − P) y_k`` and
    ``p̂ = P p_i + (I − P) v_k`` (OS06's ``p̂ = P p_i`` when the wall is at rest).

    Parameters
    ----------
    q, p : ndarray, shape (B, N, D)
    points, velocities : ndarray, shape (W, D)
        A point of each wall and its velocity.
    normals : ndarray, shape (W, D)
        Unit normals.

    Returns
    -------
    q_hat, p_hat : ndarray, shape (B, N, W, D)
    """
    height = np.einsum("bnd,wd->bnw", q, normals) - np.einsum("wd,wd->w", points, normals)
    q_hat = q[:, :, None, :] - height[..., None] * normals
    normal_p = np.einsum("bnd,wd->bnw", p, normals) - np.einsum("wd,wd->w", velocities, normals)
    p_hat = p[:, :, None, :] - normal_p[..., None] * normals
    return q_hat, p_hat


@dataclass(frozen=True)
class ObstacleField:
    """All obstacles of a scenario; circles first, then walls, along the obstacle axis K.

    Attributes
    ----------
    circle_paths : tuple of Reference
        Path of each circle's centre.
    radii : ndarray, shape (Kc,)
    wall_paths : tuple of Reference
        Path of a point of each wall.
    normals : ndarray, shape (Kw, D)
        Unit normals of the walls, pointing to the free side.
    extra : tuple of (type, tuple)
        Obstacles of added shapes (:mod:`flockform.shapes`), after the walls
        on the K axis: ``(model, items)`` per shape, as
        :meth:`ObstaclesConfig.extra_shapes` gives them.
    """

    circle_paths: tuple[Reference, ...]
    radii: np.ndarray
    wall_paths: tuple[Reference, ...]
    normals: np.ndarray
    extra: tuple = ()

    @classmethod
    def from_config(cls, cfg: ObstaclesConfig) -> "ObstacleField":
        """Build the field of an ``[obstacles]`` table."""
        dim = cfg.dim
        return cls(
            circle_paths=tuple(c.reference() for c in cfg.circles),
            radii=np.array([c.radius for c in cfg.circles], dtype=float),
            wall_paths=tuple(w.reference() for w in cfg.walls),
            normals=np.array([w.unit_normal for w in cfg.walls], dtype=float).reshape(-1, dim),
            extra=tuple(cfg.extra_shapes()),
        )

    @property
    def n_obstacles(self) -> int:
        """K, the number of obstacles."""
        return len(self.circle_paths) + len(self.wall_paths) + sum(len(items) for _, items in self.extra)

    @property
    def names(self) -> list[str]:
        """Config names of the obstacles in K order, e.g. ``"circles[0]"``."""
        extra = [f"{model.table}[{k}]" for model, items in self.extra for k in range(len(items))]
        return [f"circles[{k}]" for k in range(len(self.circle_paths))] + [f"walls[{k}]" for k in range(len(self.wall_paths))] + extra

    @property
    def dim(self) -> int:
        """Space dimension D of the field (2 or 3)."""
        return int(self.normals.shape[1]) if not self.circle_paths else self.circle_paths[0].dim

    def centers(self, t: float) -> np.ndarray:
        """Circle centres at time ``t``, shape (Kc, D)."""
        return np.array([c.position(t) for c in self.circle_paths]).reshape(-1, self.dim)

    def _wall_points(self, t: float) -> np.ndarray:
        return np.array([w.position(t) for w in self.wall_paths]).reshape(-1, self.dim)

    def project(self, q: np.ndarray, p: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """β-agent positions and velocities of every obstacle, each of shape (B, N, K, D)."""
        parts = []
        if self.circle_paths:
            vel = np.array([c.velocity(t) for c in self.circle_paths])
            parts.append(project_circles(q, p, self.centers(t), vel, self.radii))
        if self.wall_paths:
            vel = np.array([w.velocity(t) for w in self.wall_paths])
            parts.append(project_walls(q, p, self._wall_points(t), vel, self.normals))
        parts += [model.project(q, p, items, t) for model, items in self.extra]
        if len(parts) == 1:
            return parts[0]
        return np.concatenate([x[0] for x in parts], axis=2), np.concatenate([x[1] for x in parts], axis=2)

    def clearance(self, q: np.ndarray, t: float) -> np.ndarray:
        """Signed distance of each agent to each obstacle surface at time ``t``.

        Parameters
        ----------
        q : ndarray, shape (..., N, D)

        Returns
        -------
        ndarray, shape (..., N, K)
            Positive outside, zero on the surface, negative inside (a collision).
        """
        q = np.asarray(q, dtype=float)
        parts = []
        if self.circle_paths:
            rel = q[..., None, :] - self.centers(t)
            parts.append(np.linalg.norm(rel, axis=-1) - self.radii)
        if self.wall_paths:
            pts = self._wall_points(t)
            parts.append(np.einsum("...d,wd->...w", q, self.normals) - np.einsum("wd,wd->w", pts, self.normals))
        parts += [model.clearance(q, items, t) for model, items in self.extra]
        return np.concatenate(parts, axis=-1)

    def clearance_history(self, q: np.ndarray, times: np.ndarray) -> np.ndarray:
        """:meth:`clearance` for each recorded frame: ``q`` (T, B, N, D), ``times`` (T,) -> (T, B, N, K)."""
        return np.stack([self.clearance(q[k], float(t)) for k, t in enumerate(times)])
