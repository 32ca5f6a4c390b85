"""The state of a batch of multi-agent systems (eq. 3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .seeding import child_seeds
from .errors import InputError

__all__ = ["State"]


@dataclass(frozen=True)
class State:
    """Positions, velocities and alive mask of B independent runs.

    Attributes
    ----------
    q : ndarray, shape (B, N, D)
        Positions, D = 2 or 3.
    p : ndarray, shape (B, N, D)
        Velocities (eq. 3: ``q̇ = p``, ``ṗ = u``).
    alive : ndarray of bool, shape (B, N)
        False once an agent has failed. Failures flip this mask and never
        change the arrays' shapes.
    t : float
        Time in seconds.
    """

    q: np.ndarray
    p: np.ndarray
    alive: np.ndarray
    t: float = 0.0

    def __post_init__(self) -> None:
        q = np.asarray(self.q, dtype=float)
        p = np.asarray(self.p, dtype=float)
        alive = np.asarray(self.alive, dtype=bool)
        if q.ndim != 3 or q.shape[2] not in (2, 3):
            raise InputError(f"q must have shape (B, N, D) with D in {{2, 3}}; got {q.shape}")
        if p.shape != q.shape:
            raise InputError(f"p must have the shape of q {q.shape}; got {p.shape}")
        if alive.shape != q.shape[:2]:
            raise InputError(f"alive must have shape (B, N) = {q.shape[:2]}; got {alive.shape}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(p))):
            raise InputError("q and p must be finite")
        if not np.isfinite(self.t):
            raise InputError(f"t must be finite; got {self.t!r}")
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "p", p)
        object.__setattr__(self, "alive", alive)
        object.__setattr__(self, "t", float(self.t))

    @property
    def batch_size(self) -> int:
        """B, the batch members."""
        return int(self.q.shape[0])

    @property
    def n_agents(self) -> int:
        """N, the agent slots of each member (failed agents included)."""
        return int(self.q.shape[1])

    @property
    def dim(self) -> int:
        """D, the space dimension."""
        return int(self.q.shape[2])

    @classmethod
    def unchecked(cls, q: np.ndarray, p: np.ndarray, alive: np.ndarray, t: float) -> "State":
        """Build a state without validation, for the engine's inner loop only."""
        state = cls.__new__(cls)
        object.__setattr__(state, "q", q)
        object.__setattr__(state, "p", p)
        object.__setattr__(state, "alive", alive)
        object.__setattr__(state, "t", t)
        return state

    @classmethod
    def at_rest(cls, q: np.ndarray) -> "State":
        """All agents alive with zero velocity at the positions ``q`` (shape (B, N, D))."""
        q = np.asarray(q, dtype=float)
        return cls(q=q, p=np.zeros_like(q), alive=np.ones(q.shape[:2], dtype=bool), t=0.0)

    @classmethod
    def random_normal(cls, batch: int, n_agents: int, dim: int = 2, std: float = 10.0, seed: int | np.random.SeedSequence = 0) -> "State":
        """Positions drawn from N(0, std²) in each coordinate, zero velocity (Sec. III-A).

        Batch member ``b`` uses the ``b``-th child of ``SeedSequence(seed)``, so
        member ``b`` of a batch equals a single run seeded with that child.
        """
        if batch < 1 or n_agents < 1:
            raise InputError(f"batch and n_agents must be >= 1; got {batch}, {n_agents}")
        if dim not in (2, 3):
            raise InputError(f"dim must be 2 or 3; got {dim}")
        if not std > 0:
            raise InputError(f"std must be > 0; got {std}")
        q = np.stack([np.random.default_rng(c).normal(0.0, std, size=(n_agents, dim)) for c in child_seeds(seed, batch)])
        return cls.at_rest(q)
