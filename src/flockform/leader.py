"""Reference trajectories of the virtual leader (the γ-agent of eq. 4).

A reference returns the leader's position and velocity at time ``t``; in every
class here the velocity is the exact time derivative of the position (a test
checks it by finite differences). The paper's leader starts at the origin and
is stationary until the formation has formed, then moves at constant speed
(reading 12, docs/readings.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from .errors import InputError

#: End conditions of a :class:`Spline` (``leader.bc``).
SPLINE_BCS: tuple[str, ...] = ("clamped", "natural")

__all__ = ["Reference", "sample_path", "Stationary", "StationaryThenConstant", "Waypoints", "Spline", "SPLINE_BCS", "CirclePath", "Sinusoid", "FigureEight"]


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
    def dim(self) -> int:
        """Space dimension D of the path."""
        ...

    def position(self, t: float) -> np.ndarray:
        """Leader position q_r(t), shape (D,)."""
        ...

    def velocity(self, t: float) -> np.ndarray:
        """Leader velocity p_r(t) = dq_r/dt, shape (D,)."""
        ...


@dataclass(frozen=True)
class Stationary:
    """A leader at rest at ``origin`` (shape ``(D,)``)."""

    origin: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", _vector("origin", self.origin))

    @property
    def dim(self) -> int:
        """Space dimension D of the path."""
        return int(self.origin.shape[0])

    def position(self, t: float) -> np.ndarray:
        """Leader position q_r(t), shape (D,)."""
        return self.origin.copy()

    def velocity(self, t: float) -> np.ndarray:
        """Leader velocity p_r(t), the exact time derivative of :meth:`position`, shape (D,)."""
        return np.zeros_like(self.origin)


def sample_path(leader: Reference, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The leader's positions and velocities at every time of ``times``.

    The same values as calling :meth:`Reference.position` and
    :meth:`Reference.velocity` at each time; a :class:`Stationary` leader is
    broadcast instead (the compiled loops sample the leader at every step, and
    for the optimisers' 500 steps the per-time calls cost milliseconds).

    Parameters
    ----------
    leader : Reference
    times : ndarray, shape (K,)

    Returns
    -------
    positions, velocities : ndarray, shape (K, D)
    """
    times = np.asarray(times, dtype=float).reshape(-1)
    shape = (times.shape[0], leader.dim)
    if isinstance(leader, Stationary):
        return np.broadcast_to(leader.origin, shape).astype(np.float64), np.zeros(shape)
    positions = np.array([leader.position(t) for t in times], dtype=np.float64).reshape(shape)
    velocities = np.array([leader.velocity(t) for t in times], dtype=np.float64).reshape(shape)
    return positions, velocities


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
        """Space dimension D of the path."""
        return int(self.origin.shape[0])

    def position(self, t: float) -> np.ndarray:
        """Leader position q_r(t), shape (D,)."""
        return self.origin + max(t - self.t0, 0.0) * self.velocity_after

    def velocity(self, t: float) -> np.ndarray:
        """Leader velocity p_r(t), the exact time derivative of :meth:`position`, shape (D,)."""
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
        """Space dimension D of the path."""
        return int(self.points.shape[1])

    def _segment(self, t: float) -> int:
        return int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, max(len(self.times) - 2, 0)))

    def position(self, t: float) -> np.ndarray:
        """Leader position q_r(t), shape (D,)."""
        return np.array([np.interp(t, self.times, self.points[:, k]) for k in range(self.dim)])

    def velocity(self, t: float) -> np.ndarray:
        """Leader velocity p_r(t), the exact time derivative of :meth:`position`, shape (D,)."""
        if len(self.times) == 1 or t < self.times[0] or t >= self.times[-1]:
            return np.zeros(self.dim)
        k = self._segment(t)
        return (self.points[k + 1] - self.points[k]) / (self.times[k + 1] - self.times[k])


def _plane_axes(dim: int) -> tuple[np.ndarray, np.ndarray]:
    """The unit vectors e_x, e_y of the x–y plane in D dimensions (the presets move in it)."""
    e1, e2 = np.zeros(dim), np.zeros(dim)
    e1[0], e2[1] = 1.0, 1.0
    return e1, e2


@dataclass(frozen=True)
class Spline:
    """A C² cubic spline through ``points`` (shape ``(K, D)``) at ``times`` (shape ``(K,)``, K ≥ 2).

    ``scipy.interpolate.CubicSpline`` per coordinate with ``bc`` end conditions:
    ``"clamped"`` (default) starts and ends at zero velocity, so the leader rests at
    the first point before ``times[0]`` and at the last after ``times[-1]`` with a
    continuous velocity; ``"natural"`` has zero curvature at the ends (the leader then
    stops abruptly at the last point). The velocity is the spline's analytic
    derivative, exactly (zero outside ``[times[0], times[-1]]``).
    """

    times: np.ndarray
    points: np.ndarray
    bc: str = "clamped"

    def __post_init__(self) -> None:
        from scipy.interpolate import CubicSpline

        wp = Waypoints(self.times, self.points)
        if len(wp.times) < 2:
            raise InputError("a spline needs at least 2 points")
        if self.bc not in SPLINE_BCS:
            raise InputError(f"bc must be one of {list(SPLINE_BCS)}; got {self.bc!r}")
        object.__setattr__(self, "times", wp.times)
        object.__setattr__(self, "points", wp.points)
        object.__setattr__(self, "_spline", CubicSpline(wp.times, wp.points, axis=0, bc_type=self.bc))

    @property
    def dim(self) -> int:
        """Space dimension D of the path."""
        return int(self.points.shape[1])

    def position(self, t: float) -> np.ndarray:
        """Leader position q_r(t), shape (D,)."""
        return np.asarray(self._spline(np.clip(t, self.times[0], self.times[-1])), dtype=float)

    def velocity(self, t: float) -> np.ndarray:
        """Leader velocity p_r(t), the exact time derivative of :meth:`position`, shape (D,)."""
        if t < self.times[0] or t > self.times[-1]:
            return np.zeros(self.dim)
        return np.asarray(self._spline(t, 1), dtype=float)


@dataclass(frozen=True)
class _Preset:
    """A closed-form path ``origin + f(s)`` in the x–y plane with ``s = max(t − t0, 0)``, ``f(0) = 0``.

    The leader rests at ``origin`` until ``t0`` (as the paper's leader does while the
    formation forms), then follows ``f``; ``velocity`` is ``f′(s)`` for ``t ≥ t0``,
    the exact derivative of ``position``, and zero before (the right derivative at t0).
    """

    origin: np.ndarray
    t0: float = 20.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", _vector("origin", self.origin))
        if not np.isfinite(self.t0) or self.t0 < 0:
            raise InputError(f"t0 must be a finite time >= 0; got {self.t0!r}")

    @property
    def dim(self) -> int:
        """Space dimension D of the path."""
        return int(self.origin.shape[0])

    def _f(self, s: float) -> tuple[np.ndarray, np.ndarray]:  # (offset, derivative) in the x–y plane, shape (2,)
        raise NotImplementedError

    def position(self, t: float) -> np.ndarray:
        """Leader position q_r(t), shape (D,)."""
        off, _ = self._f(max(t - self.t0, 0.0))
        e1, e2 = _plane_axes(self.dim)
        return self.origin + off[0] * e1 + off[1] * e2

    def velocity(self, t: float) -> np.ndarray:
        """Leader velocity p_r(t), the exact time derivative of :meth:`position`, shape (D,)."""
        if t < self.t0:
            return np.zeros(self.dim)
        _, der = self._f(t - self.t0)
        e1, e2 = _plane_axes(self.dim)
        return der[0] * e1 + der[1] * e2


def _positive(name: str, value: float) -> float:
    if not (np.isfinite(value) and value > 0):
        raise InputError(f"{name} must be finite and > 0; got {value!r}")
    return float(value)


@dataclass(frozen=True)
class CirclePath(_Preset):
    """A circle of ``radius`` travelled counter-clockwise once per ``period`` seconds, from ``origin``.

    ``f(s) = R (cos ωs − 1, sin ωs)``, ``ω = 2π/period``: the centre is at
    ``origin − (R, 0)``; ``f′(s) = R ω (−sin ωs, cos ωs)`` (speed ``R ω``).
    """

    radius: float = 20.0
    period: float = 120.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _positive("radius", self.radius)
        _positive("period", self.period)

    def _f(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        w = 2 * np.pi / self.period
        R = self.radius
        return R * np.array([np.cos(w * s) - 1.0, np.sin(w * s)]), R * w * np.array([-np.sin(w * s), np.cos(w * s)])


@dataclass(frozen=True)
class Sinusoid(_Preset):
    """Drift at ``velocity_after`` (x–y) with a sideways sine of ``amplitude`` and ``period``.

    ``f(s) = s v + A sin(ωs) n``, ``n = (−v_y, v_x)/‖v‖`` (to the left of the drift),
    ``ω = 2π/period``; ``f′(s) = v + A ω cos(ωs) n``.
    """

    velocity_after: np.ndarray = field(default_factory=lambda: np.array([0.5, 0.0]))
    amplitude: float = 5.0
    period: float = 40.0

    def __post_init__(self) -> None:
        super().__post_init__()
        v = _vector("velocity_after", self.velocity_after)
        if np.hypot(v[0], v[1]) <= 0:
            raise InputError("velocity_after must have a non-zero x–y part (the drift direction)")
        object.__setattr__(self, "velocity_after", v)
        _positive("amplitude", self.amplitude)
        _positive("period", self.period)

    def _f(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        v = self.velocity_after[:2]
        n = np.array([-v[1], v[0]]) / np.hypot(v[0], v[1])
        w = 2 * np.pi / self.period
        return s * v + self.amplitude * np.sin(w * s) * n, v + self.amplitude * w * np.cos(w * s) * n


@dataclass(frozen=True)
class FigureEight(_Preset):
    """A figure-eight (lemniscate of Gerono) of half width ``amplitude``, once per ``period``, through ``origin``.

    ``f(s) = A (sin ωs, sin ωs cos ωs) = A (sin ωs, ½ sin 2ωs)``, ``ω = 2π/period``;
    ``f′(s) = A ω (cos ωs, cos 2ωs)``. The path crosses itself at ``origin``; its
    lobes reach ``x = ±A`` and ``y = ±A/2``.
    """

    amplitude: float = 20.0
    period: float = 120.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _positive("amplitude", self.amplitude)
        _positive("period", self.period)

    def _f(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        w = 2 * np.pi / self.period
        A = self.amplitude
        return A * np.array([np.sin(w * s), 0.5 * np.sin(2 * w * s)]), A * w * np.array([np.cos(w * s), np.cos(2 * w * s)])
