"""Argument checks and the divergence test shared by the reference loop and the fused loop of eq. 3."""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..formation import Formation
from ..leader import Reference
from ..params import BatchParams
from ..state import State
from ..errors import InputError, InputTypeError

__all__ = ["Integrator", "INTEGRATORS", "check_run_arguments", "resolve_formation", "DIVERGENCE_BOUND", "diverged_agents", "leader_velocity_increment", "leader_velocity_of_state", "leader_feedforward"]

#: The integrators of eq. 3, by name: the one list of them (the config's
#: ``simulation.integrator`` values and the docs derive from it).
INTEGRATORS: tuple[str, ...] = ("euler", "semi-implicit")
Integrator = Literal[INTEGRATORS]


def check_run_arguments(initial: State, params: BatchParams, leader: Reference, t_final: float, dt: float, integrator: str, record_every: int) -> None:
    """Validate the arguments shared by every integrator of eq. 3; raise naming the bad one.

    Parameters
    ----------
    initial : State
    params : BatchParams
    leader : Reference
    t_final : float
    dt : float
    integrator : str
    record_every : int
    """
    if not isinstance(initial, State):
        raise InputTypeError(f"initial must be a State; got {type(initial).__name__}")
    if initial.t != 0.0:
        raise InputError(f"initial.t must be 0: the run's clock, leader and failure times start at 0; got {initial.t}")
    B, N, D = initial.q.shape
    if not isinstance(params, BatchParams):
        raise InputTypeError(f"params must be a BatchParams; got {type(params).__name__}")
    if params.batch_size != B:
        raise InputError(f"params has batch size {params.batch_size} but the state has B={B}")
    if leader.dim != D:
        raise InputError(f"leader dimension {leader.dim} does not match the state's D={D}")
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be > 0; got {dt!r}")
    if not (np.isfinite(t_final) and t_final >= 0):
        raise InputError(f"t_final must be >= 0; got {t_final!r}")
    if integrator not in INTEGRATORS:
        raise InputError(f"integrator must be one of {INTEGRATORS}; got {integrator!r}")
    if int(record_every) != record_every or record_every < 1:
        raise InputError(f"record_every must be an integer >= 1; got {record_every!r}")
    if N < 2:
        raise InputError(f"the state must hold at least 2 agents; got N={N}")


def resolve_formation(formation: Formation | None, params: BatchParams, batch: int, n_agents: int) -> Formation:
    """The run's initial formation: ``formation`` checked against the batch, or the default.

    The default has ``d_L`` from ``params`` and N of eq. 8 equal to the number
    of agents.

    Parameters
    ----------
    formation : Formation or None
    params : BatchParams
        Fields of shape (B,).
    batch, n_agents : int
        B and N of the initial state.

    Returns
    -------
    Formation
        With fields of shape (B,).
    """
    if formation is None:
        return Formation(d_L=params.d_L.copy(), n_agents=np.full(batch, n_agents))
    if formation.d_L.shape != (batch,):
        raise InputError(f"formation must have batch size {batch}; got {formation.d_L.shape[0]}")
    return formation


#: A state component whose magnitude exceeds this bound (or is NaN/inf) makes
#: its batch member *diverged*: 1e12 m (or m/s) is ten orders of magnitude
#: beyond any formation flockform simulates, so a state there has blown up
#: (explicit Euler above its step limit grows geometrically and reaches NaN a
#: few dozen steps later). Freezing the member there keeps every square far
#: from overflow, so the pair searches of the other members never see NaN.
DIVERGENCE_BOUND: float = 1e12


def diverged_agents(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Agents whose position or velocity is non-finite or beyond :data:`DIVERGENCE_BOUND`.

    Parameters
    ----------
    q, p : ndarray, shape (B, N, D)

    Returns
    -------
    ndarray of bool, shape (B, N)
    """
    ok = (np.abs(q) <= DIVERGENCE_BOUND) & (np.abs(p) <= DIVERGENCE_BOUND)  # False for NaN
    return ~ok.all(axis=-1)


def leader_velocity_increment(leader: Reference, t: float, dt: float) -> np.ndarray:
    """The leader's velocity change over the step from ``t``, ``p_r(t + dt) − p_r(t)``, shape (D,).

    The robust law's feedforward (``LawOptions.leader_feedforward``) adds it,
    divided by dt, to every alive agent's u in both loops (reference and
    fused). Under explicit Euler (positions move with the old velocity) an
    agent's velocity then follows the leader's exactly when nothing else acts,
    so a leader that starts moving carries the formation with it; under
    semi-implicit Euler the agent moves one step early, an offset of
    ``dt |Δp_r|`` that the γ term then removes.

    Parameters
    ----------
    leader : Reference
        The virtual leader, dimension D.
    t : float
        Start of the step, s.
    dt : float
        Step length, s.
    """
    return np.asarray(leader.velocity(t + dt), dtype=float) - np.asarray(leader.velocity(t), dtype=float)


def leader_velocity_of_state(leader: Reference, t: float, dt: float, integrator: str) -> np.ndarray:
    """The leader velocity that matches an agent's velocity state at ``t`` under the scheme of eq. 3, shape (D,).

    * ``euler`` (``q ← q + dt p``): an agent's velocity at ``t`` is the one it
      moves with over the next step; the match is the leader's ``p_r(t)``.
    * ``semi-implicit`` (``p ← p + dt u; q ← q + dt p``): an agent's velocity
      at ``t`` is the one it moved with over the step *before* ``t``,
      ``(q_i(t) − q_i(t − dt)) / dt``; the match is the leader's velocity over
      that step, ``(q_r(t) − q_r(t − dt)) / dt`` (``p_r(0)`` at the start).

    The two differ where the leader's velocity changes within a step: by the
    whole step at a velocity step, by O(dt · a) along a curved path. The γ term of eq. 4 reads this
    velocity under the robust law's feedforward, and the speed relative to the
    leader of the settled metrics is measured against it
    (:attr:`flockform.trajectory.Trajectory.leader_p_tracked`).

    Parameters
    ----------
    leader : Reference
        The virtual leader, dimension D.
    t : float
        Time of the state, s.
    dt : float
        Step length, s.
    integrator : {"euler", "semi-implicit"}
        The scheme of eq. 3 that made the state.

    Returns
    -------
    ndarray, shape (D,)
        The leader velocity, m/s.
    """
    if integrator == "euler" or t < dt * (1.0 - 1e-9):
        return np.asarray(leader.velocity(t), dtype=float)
    return (np.asarray(leader.position(t), dtype=float) - np.asarray(leader.position(t - dt), dtype=float)) / dt


def leader_feedforward(leader: Reference, t: float, dt: float, integrator: str) -> tuple[np.ndarray, np.ndarray]:
    """The leader velocity that the γ term of eq. 4 reads, and the feedforward increment, for the step from ``t``.

    The robust law's ``leader_feedforward`` makes a formation at rest relative
    to the leader move with it exactly, under both schemes of eq. 3:

    * ``euler`` (positions move with the old velocity, ``q ← q + dt p``): the
      γ term reads ``p_r(t)`` and every agent adds
      ``(p_r(t + dt) − p_r(t)) / dt`` (:func:`leader_velocity_increment`);
    * ``semi-implicit`` (``p ← p + dt u; q ← q + dt p``): an agent's velocity
      at ``t`` is the one it moved with over the step *before* ``t``, so the γ
      term reads the leader's velocity over that step,
      ``D(t − dt) = (q_r(t) − q_r(t − dt)) / dt`` (``p_r(0)`` at the first
      step), and every agent adds ``(D(t) − D(t − dt)) / dt`` with
      ``D(t) = (q_r(t + dt) − q_r(t)) / dt``, the leader's next displacement
      (what it broadcasts, as ``p_r(t + dt)`` under Euler).

    An agent whose velocity equals the leader's in this sense and on which no
    other force acts then moves by exactly ``q_r(t + dt) − q_r(t)`` per step.

    Parameters
    ----------
    leader : Reference
        The virtual leader, dimension D.
    t : float
        Start of the step, s.
    dt : float
        Step length, s.
    integrator : {"euler", "semi-implicit"}

    Returns
    -------
    (ndarray, ndarray)
        The leader velocity the γ term reads, shape (D,), and the velocity
        increment added (divided by dt) to u, shape (D,).
    """
    if integrator == "euler":
        return np.asarray(leader.velocity(t), dtype=float), leader_velocity_increment(leader, t, dt)
    behind = leader_velocity_of_state(leader, t, dt, integrator)
    ahead = (np.asarray(leader.position(t + dt), dtype=float) - np.asarray(leader.position(t), dtype=float)) / dt
    return behind, ahead - behind
