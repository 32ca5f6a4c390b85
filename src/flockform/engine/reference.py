"""Time integration of a batch of second-order multi-agent systems (eq. 3)."""

from __future__ import annotations

from dataclasses import replace
from typing import Callable, Sequence

import numpy as np

from ..formation import Formation
from ..leader import Reference
from ..params import BatchParams
from ..state import State
from ..supervisors.base import StatefulSupervisor, Supervisor, run_supervisors, start_supervisors
from ..supervisors.failures import FailureSchedule, FailureSupervisor
from ..terms.backends import default_terms
from ..terms.control import AccelerationFilter, ControlTerm, StepContext
from ..trajectory import Recorder, Trajectory
from ..errors import InputError
from .checks import INTEGRATORS, Integrator, check_run_arguments, diverged_agents, leader_feedforward as leader_tracking, leader_velocity_of_state, resolve_formation

__all__ = ["simulate", "step", "lookahead_context"]


def lookahead_context(ctx: StepContext, dt: float) -> StepContext:
    """``ctx`` with every position moved to where explicit Euler puts it after the step.

    Explicit Euler (eq. 3, ``q ← q + dt p; p ← p + dt u``) moves the
    positions with the velocities the agents already have, so each agent
    knows its own next position, ``q_i + dt p_i``, and those of its
    neighbours and of the leader from the states it senses. The robust law's
    ``euler_lookahead`` evaluates eq. 4 there: the closed loop then takes the
    step ``q' = q + dt p; p' = p + dt u(q', p)``, the semi-implicit scheme of
    eq. 3 in the variables (q', p) (docs/robust.md, "The method, argued", item 6).

    Parameters
    ----------
    ctx : StepContext
        Positions ``q`` of shape (B, N, D) and ``q_r`` of shape (B, D).
    dt : float
        Step length, s.

    Returns
    -------
    StepContext
        With ``q + dt p`` and ``q_r + dt p_r``; everything else unchanged.
    """
    return replace(ctx, q=ctx.q + dt * ctx.p, q_r=ctx.q_r + dt * ctx.p_r)


def _advance(
    state: State,
    ctx: StepContext,
    terms: Sequence[ControlTerm],
    dt: float,
    integrator: str,
    t_next: float,
    feedforward: np.ndarray | None = None,
    filters: Sequence[AccelerationFilter] = (),
    lookahead: bool = False,
) -> State:
    """Sum the terms of eq. 4 at ``ctx`` and take one step of eq. 3 to time ``t_next``.

    ``lookahead`` (the robust law's ``euler_lookahead``; explicit Euler only)
    evaluates the terms at the positions after the step, ``q + dt p`` and
    ``q_r + dt p_r`` (:func:`lookahead_context`); the filters see ``ctx``.

    ``feedforward`` (shape (D,)), when given, is the leader's velocity change over
    the step (:func:`~flockform.engine.checks.leader_feedforward`); every
    alive agent adds it over dt to u (the robust law's ``leader_feedforward``).
    ``filters`` then change the commanded u in order (e.g. the obstacle safety
    filter, :class:`~flockform.terms.safety.SafetyFilter`).
    """
    term_ctx = lookahead_context(ctx, dt) if lookahead and integrator == "euler" else ctx
    u = terms[0](term_ctx)
    for term in terms[1:]:
        u = u + term(term_ctx)
    alive3 = state.alive[..., None]
    if feedforward is not None:
        u = u + feedforward[None, None, :] / dt
    u = np.where(alive3, u, 0.0)
    for filt in filters:
        u = filt(ctx, u, dt, integrator)
    if integrator == "euler":
        q_new = state.q + dt * state.p
        p_new = state.p + dt * u
    else:
        p_new = state.p + dt * u
        q_new = state.q + dt * p_new
    return State.unchecked(q_new, np.where(alive3, p_new, 0.0), ctx.active, t_next)


def step(
    state: State,
    params: BatchParams,
    leader: Reference,
    formation: Formation,
    *,
    dt: float = 0.1,
    integrator: Integrator = "euler",
    terms: Sequence[ControlTerm] | None = None,
    sensed: np.ndarray | None = None,
    leader_feedforward: bool = False,
    euler_lookahead: bool = False,
) -> State:
    """One step of eq. 3 with the control law of eq. 4, from ``state.t`` to ``state.t + dt``.

    :func:`simulate` is this step in a loop, with the supervisors run before
    each step; call it yourself to drive a run step by step.

    Parameters
    ----------
    state : State
        Positions and velocities, shape (B, N, D); failed agents are not moved.
    params : BatchParams
        Per-member parameters, each of shape (B,).
    leader : Reference
        The virtual leader, read at ``state.t``.
    formation : Formation
        The desired geometry, fields of shape (B,).
    dt : float
        Step length, s.
    integrator : {"euler", "semi-implicit"}
        See :func:`simulate`.
    terms : sequence of ControlTerm, optional
        The terms of eq. 4 to sum; by default
        :func:`~flockform.terms.backends.default_terms`.
    sensed : ndarray of bool, shape (B, N), optional
        Agents the others perceive; by default the alive ones.
    leader_feedforward : bool
        The robust law's feedforward, as in :func:`simulate`.
    euler_lookahead : bool
        The robust law's look-ahead, as in :func:`simulate`.

    Returns
    -------
    State
        At time ``state.t + dt``.

    Examples
    --------
    >>> import flockform as ff
    >>> s = ff.State.random_normal(1, 4, std=5.0, seed=0)
    >>> bp = ff.BatchParams.from_params(ff.ControllerParams())
    >>> s1 = ff.step(s, bp, ff.Stationary(), ff.Formation.uniform(1, 5.0, 4), dt=0.1)
    >>> round(s1.t, 9), s1.q.shape
    (0.1, (1, 4, 2))
    """
    if integrator not in INTEGRATORS:
        raise InputError(f"integrator must be one of {INTEGRATORS}; got {integrator!r}")
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be > 0; got {dt!r}")
    B, _, D = state.q.shape
    t = state.t
    p_r, feedforward = leader_tracking(leader, t, dt, integrator) if leader_feedforward else (leader.velocity(t), None)
    ctx = StepContext(
        q=state.q,
        p=state.p,
        sensed=state.alive if sensed is None else sensed,
        active=state.alive,
        t=t,
        q_r=np.broadcast_to(leader.position(t), (B, D)),
        p_r=np.broadcast_to(p_r, (B, D)),
        params=params,
        formation=formation,
    )
    return _advance(state, ctx, tuple(terms) if terms is not None else default_terms(), dt, integrator, t + dt, feedforward, lookahead=euler_lookahead)


def simulate(
    initial: State,
    params: BatchParams,
    leader: Reference,
    *,
    t_final: float,
    dt: float = 0.1,
    integrator: Integrator = "euler",
    formation: Formation | None = None,
    failures: FailureSchedule | None = None,
    supervisors: Sequence[Supervisor | StatefulSupervisor] = (),
    terms: Sequence[ControlTerm] | None = None,
    filters: Sequence[AccelerationFilter] = (),
    record_every: int = 1,
    progress: Callable[[int, int], None] | None = None,
    leader_feedforward: bool = False,
    euler_lookahead: bool = False,
) -> Trajectory:
    """Integrate eq. 3 with the control law of eq. 4 for a batch of runs.

    Parameters
    ----------
    initial : State
        Initial positions and velocities, shape (B, N, D).
    params : BatchParams
        Per-member parameters, each of shape (B,).
    leader : Reference
        The virtual leader's trajectory (shared by all members), dimension D.
    t_final : float
        End time in seconds; ``round(t_final / dt)`` steps are taken.
    dt : float
        Sampling time (0.1 s in the paper, reading 11, docs/readings.md).
    integrator : {"euler", "semi-implicit"}
        ``euler`` (default) moves positions with the old velocity,
        ``q ← q + dt p; p ← p + dt u``, as the paper's authors do.
        ``semi-implicit`` updates ``p`` first and moves ``q`` with the new one.
    formation : Formation, optional
        Desired geometry; by default ``d_L`` from ``params`` and N = number of agents.
    failures : FailureSchedule, optional
        Agent failures (Assumption 3); by default none.
    supervisors : sequence of Supervisor
        Extra discrete logic run after the failure supervisor at every step.
    terms : sequence of ControlTerm, optional
        The terms of eq. 4 to sum; by default :func:`default_terms`.
    filters : sequence of AccelerationFilter
        Applied in order to the summed acceleration (after failed agents'
        accelerations are zeroed), e.g. the obstacle safety filter.
    record_every : int
        Keep every k-th step (the first and last are always kept).
    progress : callable, optional
        ``progress(step, n_steps)`` called after each step.
    leader_feedforward : bool
        The robust law's feedforward (``LawOptions.leader_feedforward``): every
        alive agent adds the increment of
        :func:`~flockform.engine.checks.leader_feedforward` over dt to eq. 4's
        u, and the γ term reads the leader velocity that function gives
        (under semi-implicit Euler the leader's velocity over the last step).
    euler_lookahead : bool
        The robust law's look-ahead (``LawOptions.euler_lookahead``): under
        explicit Euler the terms of eq. 4 are evaluated at the positions after
        the step (:func:`lookahead_context`); ignored under semi-implicit Euler.

    Returns
    -------
    Trajectory
        A member whose state leaves the finite range (:func:`diverged_agents`)
        at step k + 1 is *diverged*: an event ``{"kind": "diverged", "time_s":
        (k + 1) dt, "batch": b, "agent": i}`` names the time and the first
        (lowest-index) such agent, and the member's state is frozen at its
        last finite value for the rest of the run, so that no NaN reaches the
        recorded frames, the supervisors or the other members.
    """
    check_run_arguments(initial, params, leader, t_final, dt, integrator, record_every)
    B, N, D = initial.q.shape

    formation = resolve_formation(formation, params, B, N)
    schedule = failures if failures is not None else FailureSchedule.none(B, N)
    if schedule.fail_time.shape != (B, N):
        raise InputError(f"failures.fail_time must have shape {(B, N)}; got {schedule.fail_time.shape}")
    failure_supervisor = FailureSupervisor(schedule)
    all_supervisors = (failure_supervisor, *supervisors)
    terms = tuple(terms) if terms is not None else default_terms()

    n_steps = int(round(t_final / dt))
    recorder = Recorder()
    events: list[dict] = []
    state = initial
    memories = start_supervisors(all_supervisors, state, formation)
    diverged = np.zeros(B, dtype=bool)
    with np.errstate(all="ignore"):  # a blow-up is detected explicitly, not through warnings
        for k in range(n_steps + 1):
            t = k * dt
            state, formation, ev, memories = run_supervisors(all_supervisors, t, state, formation, memories)
            events.extend(ev)
            q_r = np.broadcast_to(leader.position(t), (B, D))
            p_r = np.broadcast_to(leader.velocity(t), (B, D))
            if k % record_every == 0 or k == n_steps:
                recorder.record(t, state, q_r[0], p_r[0], formation, leader_velocity_of_state(leader, t, dt, integrator))
            if k == n_steps:
                break
            if leader_feedforward:
                p_read, feedforward = leader_tracking(leader, t, dt, integrator)
                p_r = np.broadcast_to(p_read, (B, D))
            else:
                feedforward = None
            ctx = StepContext(
                q=state.q,
                p=state.p,
                sensed=failure_supervisor.sensed(state.alive),
                active=state.alive,
                t=t,
                q_r=q_r,
                p_r=p_r,
                params=params,
                formation=formation,
            )
            new = _advance(state, ctx, terms, dt, integrator, (k + 1) * dt, feedforward, filters, euler_lookahead)
            bad = diverged_agents(new.q, new.p)
            for b in np.flatnonzero(bad.any(axis=1) & ~diverged):  # once per diverging member
                events.append({"time_s": float((k + 1) * dt), "batch": int(b), "kind": "diverged", "agent": int(np.argmax(bad[b]))})
                diverged[b] = True
            if diverged.any():
                frozen = diverged[:, None, None]
                new = State.unchecked(np.where(frozen, state.q, new.q), np.where(frozen, state.p, new.p), ctx.active, (k + 1) * dt)
            state = new
            if progress is not None:
                progress(k + 1, n_steps)
    return recorder.build(params, dt, int(record_every), events)
