"""Reference trajectories of the virtual leader (the γ-agent of eq. 4).

A reference returns the leader's position and velocity at time ``t``; in every
class here the velocity is the exact time derivative of the position (a test
checks it by finite differences). The paper's leader starts at the origin and
is stationary until the formation has formed, then moves at constant speed
(DESIGN §12).
"""

from __future__ import annotations

from .errors import InputError

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Reference", "Stationary", "StationaryThenConstant", "Waypoints"]


def _vector(name: str, value, dim: int | None = None) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.ndim != 1 or v.shape[0] not in (2, 3):
        raise InputError(f"{name} must be a vector of length 2 or 3; got shape {v.shape}")
    if dim is not None and v.shape[0] != dim:
        raise InputError(f"{name} must have length {dim}; got {v.shape[0]}")
    if not np.all(np.isfinite(v)):
        raise InputError(f"{name} must be finite; got {value!r}")
    return v


@runtime_checkable
class Reference(Protocol):
    """A leader trajectory: ``position(t)`` and ``velocity(t)``, each of shape ``(D,)``."""

    @property
    def dim(self) -> int: ...

    def position(self, t: float) -> np.ndarray: ...

    def velocity(self, t: float) -> np.ndarray: ...


@dataclass(frozen=True)
class Stationary:
    """A leader at rest at ``origin`` (shape ``(D,)``)."""

    origin: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", _vector("origin", self.origin))

    @property
    def dim(self) -> int:
        return int(self.origin.shape[0])

    def position(self, t: float) -> np.ndarray:
        return self.origin.copy()

    def velocity(self, t: float) -> np.ndarray:
        return np.zeros_like(self.origin)


@dataclass(frozen=True)
class StationaryThenConstant:
    """At rest at ``origin`` until ``t0``, then constant ``velocity_after``.

    ``q_r(t) = origin + max(t − t0, 0) v``, ``p_r(t) = v`` for ``t ≥ t0`` and 0
    before (the paper's Sec. III-B leader with t0 = 20 s).
    """

    origin: np.ndarray
    velocity_after: np.ndarray
    t0: float = 20.0

    def __post_init__(self) -> None:
        origin = _vector("origin", self.origin)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "velocity_after", _vector("velocity_after", self.velocity_after, origin.shape[0]))
        if not np.isfinite(self.t0) or self.t0 < 0:
            raise InputError(f"t0 must be a finite time >= 0; got {self.t0!r}")

    @property
    def dim(self) -> int:
        return int(self.origin.shape[0])

    def position(self, t: float) -> np.ndarray:
        return self.origin + max(t - self.t0, 0.0) * self.velocity_after

    def velocity(self, t: float) -> np.ndarray:
        return self.velocity_after.copy() if t >= self.t0 else np.zeros_like(self.origin)


@dataclass(frozen=True)
class Waypoints:
    """Piecewise-linear path through ``points`` (shape ``(K, D)``) at ``times`` (shape ``(K,)``).

    Before the first time the leader rests at the first point, after the last
    at the last point. Between waypoints it moves at the constant velocity of
    the segment, so velocity is the derivative of position everywhere except at
    the waypoint instants (where the right derivative is returned).
    """

    times: np.ndarray
    points: np.ndarray

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float)
        points = np.asarray(self.points, dtype=float)
        if times.ndim != 1 or times.shape[0] < 1:
            raise InputError(f"times must be a non-empty 1-D array; got shape {times.shape}")
        if points.ndim != 2 or points.shape[0] != times.shape[0] or points.shape[1] not in (2, 3):
            raise InputError(f"points must have shape ({times.shape[0]}, 2 or 3); got {points.shape}")
        if np.any(np.diff(times) <= 0):
            raise InputError("times must be strictly increasing")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(points))):
            raise InputError("times and points must be finite")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "points", points)

    @property
    def dim(self) -> int:
        return int(self.points.shape[1])

    def _segment(self, t: float) -> int:
        return int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, max(len(self.times) - 2, 0)))

    def position(self, t: float) -> np.ndarray:
        return np.array([np.interp(t, self.times, self.points[:, k]) for k in range(self.dim)])

    def velocity(self, t: float) -> np.ndarray:
        if len(self.times) == 1 or t < self.times[0] or t >= self.times[-1]:
            return np.zeros(self.dim)
        k = self._segment(t)
        return (self.points[k + 1] - self.points[k]) / (self.times[k + 1] - self.times[k])
