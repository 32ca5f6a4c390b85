"""3-D formations in a plane (``[formation] plane_normal``).

In 3-D the γ term of eq. 4 attracts every agent to the *sphere* of radius
``d_L`` around the leader, and the α term spaces them on it: nothing in the
paper's law picks a circle. This feature adds one term, not in the paper,
that brings every agent onto the plane through the leader with unit normal
``n``::

    u_plane,i = −c1_plane ((q_i − q_r)·n) n − c2_plane ((p_i − p_r)·n) n

a linear spring and damper along ``n`` only: it leaves the in-plane motion to
the paper's α and γ terms, so on the plane the law is the paper's 2-D law and
the agents settle on the plane's circle of radius ``d_L`` around the leader.

Metrics that understand the plane (they replace the x–y ones of
:func:`flockform.metrics.formation.summarize`): angles are measured around
``n`` (the trajectory is rotated so that ``n`` becomes the z axis), and
*formed* further asks that every alive agent is within 2 % of ``d_L`` of the
plane. ``final_plane_max_error`` is ``max_i |(q_i − q_r)·n| / d_L`` at the
final frame.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Sequence

import numpy as np

from ...errors import InputError
from ...metrics.formation import formed_mask, summarize
from ...state import State
from ...terms.control import StepContext
from ...trajectory import Trajectory
from ..extension import Extension, SimulationParts
from .formation_config import FormationConfig

if TYPE_CHECKING:
    from ..config import ScenarioConfig

__all__ = ["EXTENSION", "PlaneTerm", "plane_rotation", "in_plane_frame", "plane_formed_mask", "PlaneExtension"]

#: Largest distance from the plane, relative to d_L, of a formed agent.
PLANE_TOL = 0.02


@dataclass(frozen=True)
class PlaneTerm:
    """The plane term: ``−c1 ((q_i − q_r)·n) n − c2 ((p_i − p_r)·n) n``, shape (B, N, 3).

    Attributes
    ----------
    normal : ndarray, shape (3,)
        Unit normal of the plane.
    c1, c2 : float
        Position and velocity gains, > 0.
    """

    normal: np.ndarray
    c1: float
    c2: float

    def __call__(self, ctx: StepContext) -> np.ndarray:
        n = self.normal
        off = np.einsum("bnd,d->bn", ctx.q - ctx.q_r[:, None, :], n)
        vel = np.einsum("bnd,d->bn", ctx.p - ctx.p_r[:, None, :], n)
        return -(self.c1 * off + self.c2 * vel)[..., None] * n


def plane_rotation(normal: Sequence[float]) -> np.ndarray:
    """A rotation matrix ``R`` (3 × 3, rows e1, e2, n) with ``R n = e_z``.

    ``e1`` is the unit vector along the part of e_x (or e_y, when n is near e_x)
    orthogonal to ``n``; ``e2 = n × e1``.

    Parameters
    ----------
    normal : sequence of float, length 3
        Normal of the plane, any non-zero length.
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = a - np.dot(a, n) * n
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    return np.stack([e1, e2, n])


def in_plane_frame(traj: Trajectory, normal: Sequence[float]) -> Trajectory:
    """``traj`` with positions and velocities in the plane's frame: x, y in the plane, z along ``n``.

    Parameters
    ----------
    traj : Trajectory
        A 3-D trajectory, positions of shape (T, B, N, 3).
    normal : sequence of float, length 3
        Normal of the plane, any non-zero length.
    """
    R = plane_rotation(normal)
    return replace(traj, q=traj.q @ R.T, p=traj.p @ R.T, leader_q=traj.leader_q @ R.T, leader_p=traj.leader_p @ R.T, leader_p_tracked=traj.leader_p_tracked @ R.T)


def plane_formed_mask(rotated: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """``(formed, plane_error)`` of a trajectory in the plane's frame.

    Parameters
    ----------
    rotated : Trajectory
        A trajectory in the plane's frame (:func:`in_plane_frame`), shape (T, B, N, 3).

    Returns
    -------
    formed : ndarray of bool, shape (T, B)
        :func:`~flockform.metrics.formation.formed_mask` (radius and angular gaps, now
        around n) and every alive agent within ``PLANE_TOL · d_L`` of the plane.
    plane_error : ndarray, shape (T, B)
        ``max_i |(q_i − q_r)·n| / d_L`` over the alive agents.
    """
    off = np.abs(rotated.q[..., 2] - rotated.leader_q[:, None, None, 2])
    err = np.max(np.where(rotated.alive, off, 0.0), axis=-1) / rotated.d_L
    return formed_mask(rotated) & (err <= PLANE_TOL), err


class PlaneExtension(Extension):
    """Adds the plane term and the plane-aware metrics to a run with a ``[formation]`` table."""

    table = "formation"
    model = FormationConfig

    def check(self, cfg: ScenarioConfig) -> None:
        """A plane needs ``agents.dim = 3`` and no ``[rings]`` table (see :meth:`Extension.check`)."""
        dim = cfg.agents.dim
        if dim != 3:
            raise InputError(f"formation.plane_normal needs agents.dim = 3; got agents.dim = {dim}")
        if cfg.rings is not None:
            raise InputError("formation (a plane) cannot be combined with rings yet: drop the [formation] or the [rings] table")

    def contribute(self, cfg: ScenarioConfig, seeds: Sequence[int], parts: SimulationParts, state: State) -> None:
        """Add the plane term (an added term, not the paper's) to the run."""
        f = cfg.formation
        parts.terms.append(PlaneTerm(np.array(f.unit_normal), f.plane_c1, f.plane_c2))

    def metrics(self, cfg: ScenarioConfig, traj: Trajectory) -> list[dict]:
        """Plane-aware formation metrics, one dict per batch member."""
        rotated = in_plane_frame(traj, cfg.formation.unit_normal)
        formed, err = plane_formed_mask(rotated)
        flat = summarize(rotated)
        first = np.argmax(formed, axis=0)
        return [
            {
                "formed": bool(formed[-1, b]),
                "time_to_form_s": float(traj.t[first[b]]) if formed[:, b].any() else None,
                "final_spacing_max_error": flat[b].final_spacing_max_error,
                "final_plane_max_error": float(err[-1, b]),
                "formation_plane_normal": list(cfg.formation.unit_normal),
            }
            for b in range(traj.batch_size)
        ]


#: The extension this module registers (:data:`flockform.scenario.features.FEATURES`).
EXTENSION = PlaneExtension()
