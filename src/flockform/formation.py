"""The desired formation geometry of each batch member, changed by supervisors."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .geometry import polygon_spacing
from .errors import InputError

__all__ = ["Formation"]


@dataclass(frozen=True)
class Formation:
    """Desired geometry per batch member.

    Attributes
    ----------
    d_L : ndarray, shape (B,)
        Desired agent–leader distance (the circle's radius).
    n_agents : ndarray of int, shape (B,)
        N of eq. 8: the number of agents the formation is planned for. The
        failure supervisor lowers it on detection (Assumption 3).
    fixed_spacing : ndarray, shape (B,), optional
        When given, the spacing d is this value instead of eq. 8 (the
        multi-circle planner fixes d for all rings, eqs. 9–13).
    """

    d_L: np.ndarray
    n_agents: np.ndarray
    fixed_spacing: np.ndarray | None = None

    def __post_init__(self) -> None:
        d_L = np.asarray(self.d_L, dtype=float)
        n = np.asarray(self.n_agents, dtype=int)
        if d_L.ndim != 1 or n.shape != d_L.shape:
            raise InputError(f"d_L and n_agents must both have shape (B,); got {d_L.shape}, {n.shape}")
        if np.any(d_L <= 0):
            raise InputError(f"d_L must be > 0; got {d_L}")
        if np.any(n < 2):
            raise InputError(f"n_agents must be >= 2 (eq. 8); got {n}")
        object.__setattr__(self, "d_L", d_L)
        object.__setattr__(self, "n_agents", n)
        if self.fixed_spacing is not None:
            fs = np.asarray(self.fixed_spacing, dtype=float)
            if fs.shape != d_L.shape or np.any(fs <= 0):
                raise InputError(f"fixed_spacing must have shape {d_L.shape} and be > 0; got {fs}")
            object.__setattr__(self, "fixed_spacing", fs)

    @classmethod
    def uniform(cls, batch: int, d_L: float, n_agents: int) -> "Formation":
        """The same ``d_L`` and ``N`` for every one of ``batch`` members."""
        return cls(d_L=np.full(batch, float(d_L)), n_agents=np.full(batch, int(n_agents)))

    @property
    def spacing(self) -> np.ndarray:
        """Desired adjacent distance d, shape (B,): eq. 8 unless fixed."""
        if self.fixed_spacing is not None:
            return self.fixed_spacing
        return polygon_spacing(self.n_agents, self.d_L)

    def with_changes(self, **changes) -> "Formation":
        """Return a copy with the given fields replaced (validated again)."""
        return replace(self, **changes)
