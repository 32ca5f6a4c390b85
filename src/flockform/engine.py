"""Time integration of a batch of second-order multi-agent systems (eq. 3)."""

from __future__ import annotations

from typing import Callable, Literal, Protocol, Sequence

import numpy as np

from .control import AlphaTerm, ControlTerm, GammaTerm, StepContext
from .failures import FailureSchedule, FailureSupervisor
from .formation import Formation
from .leader import Reference
from .pairs import make_backend
from .params import BatchParams
from .state import State
from .trajectory import Recorder, Trajectory

__all__ = [
    "Supervisor",
    "check_run_arguments",
    "resolve_formation",
    "simulate",
    "default_terms",
    "resolve_backend",
    "INTEGRATORS",
    "BACKENDS",
    "DENSE_MAX_N",
    "DENSE_MAX_PAIRS",
]

Integrator = Literal["euler", "semi-implicit"]
INTEGRATORS: tuple[str, ...] = ("euler", "semi-implicit")


class Supervisor(Protocol):
    """Discrete logic run before every step.

    ``supervisor(t, state, formation) -> (state, formation, events)``; it may
    change the desired geometry (and, for failures, the alive mask) and
    returns a list of event dicts, each with ``time_s``, ``batch`` and ``kind``.
    """

    def __call__(self, t: float, state: State, formation: Formation) -> tuple[State, Formation, list[dict]]: ...


#: Backends of the α term: ``auto`` (chosen by :func:`resolve_backend`), the pair
#: backends of :mod:`flockform.pairs` and the compiled term of :mod:`flockform.fast`.
BACKENDS: tuple[str, ...] = ("auto", "dense", "kdtree", "numba")

#: ``auto`` uses ``dense`` below this many agents ...
DENSE_MAX_N = 192
#: ... and while the batch's pair matrices hold at most this many entries (B·N²).
DENSE_MAX_PAIRS = 4_000_000


def resolve_backend(backend: str, batch: int, n_agents: int) -> str:
    """The α backend a run of ``batch`` members of ``n_agents`` agents uses.

    ``auto`` is ``dense`` (the NumPy reference, no compile step) when
    ``N < DENSE_MAX_N`` and ``B·N² ≤ DENSE_MAX_PAIRS``, and ``numba`` otherwise
    (the compiled term: every pair tested below
    :data:`flockform.fast.kernels.CELL_MIN_N` agents, a threaded cell list from
    there on). Any other name is returned unchanged, so every backend can be forced.

    Parameters
    ----------
    backend : {"auto", "dense", "kdtree", "numba"}
    batch, n_agents : int
        B and N of the run.

    Returns
    -------
    str
        One of ``dense``, ``kdtree``, ``numba``.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}; got {backend!r}")
    if backend != "auto":
        return backend
    if n_agents < DENSE_MAX_N and batch * n_agents * n_agents <= DENSE_MAX_PAIRS:
        return "dense"
    return "numba"


def default_terms(backend: str = "dense", batch: int | None = None, n_agents: int | None = None) -> tuple[ControlTerm, ...]:
    """The α and γ terms of eq. 4 with the single-circle leader action.

    Parameters
    ----------
    backend : {"auto", "dense", "kdtree", "numba"}
        How the α term is evaluated: a pair backend of :mod:`flockform.pairs`,
        ``"numba"`` for the compiled :class:`flockform.fast.NumbaAlphaTerm`, or
        ``"auto"`` for the choice of :func:`resolve_backend` (needs ``batch``
        and ``n_agents``).
    batch, n_agents : int, optional
        B and N of the run, for ``auto``; with ``numba`` and
        ``N ≥ DENSE_MAX_N`` the γ term is the compiled
        :class:`flockform.fast.NumbaGammaTerm` too.
    """
    if backend == "auto":
        if batch is None or n_agents is None:
            raise ValueError("backend 'auto' needs the batch size and the number of agents")
        backend = resolve_backend(backend, batch, n_agents)
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}; got {backend!r}")
    if backend == "numba":
        from .fast import NumbaAlphaTerm, NumbaGammaTerm  # imported on demand: numba's import is slow

        if n_agents is not None and n_agents >= DENSE_MAX_N:
            return (NumbaAlphaTerm(), NumbaGammaTerm())
        return (NumbaAlphaTerm(), GammaTerm())
    return (AlphaTerm(make_backend(backend)), GammaTerm())


def check_run_arguments(initial: State, params: BatchParams, leader: Reference, t_final: float, dt: float, integrator: str, record_every: int) -> None:
    """Validate the arguments shared by every integrator of eq. 3; raise naming the bad one."""
    if not isinstance(initial, State):
        raise TypeError(f"initial must be a State; got {type(initial).__name__}")
    if initial.t != 0.0:
        raise ValueError(f"initial.t must be 0: the run's clock, leader and failure times start at 0; got {initial.t}")
    B, N, D = initial.q.shape
    if not isinstance(params, BatchParams):
        raise TypeError(f"params must be a BatchParams; got {type(params).__name__}")
    if params.batch_size != B:
        raise ValueError(f"params has batch size {params.batch_size} but the state has B={B}")
    if leader.dim != D:
        raise ValueError(f"leader dimension {leader.dim} does not match the state's D={D}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be > 0; got {dt!r}")
    if not (np.isfinite(t_final) and t_final >= 0):
        raise ValueError(f"t_final must be >= 0; got {t_final!r}")
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {INTEGRATORS}; got {integrator!r}")
    if int(record_every) != record_every or record_every < 1:
        raise ValueError(f"record_every must be an integer >= 1; got {record_every!r}")
    if N < 2:
        raise ValueError(f"the state must hold at least 2 agents; got N={N}")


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
        raise ValueError(f"formation must have batch size {batch}; got {formation.d_L.shape[0]}")
    return formation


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
    supervisors: Sequence[Supervisor] = (),
    terms: Sequence[ControlTerm] | None = None,
    record_every: int = 1,
    progress: Callable[[int, int], None] | None = None,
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
        Sampling time (0.1 s in the paper, DESIGN §11).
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
    record_every : int
        Keep every k-th step (the first and last are always kept).
    progress : callable, optional
        ``progress(step, n_steps)`` called after each step.

    Returns
    -------
    Trajectory
    """
    check_run_arguments(initial, params, leader, t_final, dt, integrator, record_every)
    B, N, D = initial.q.shape

    formation = resolve_formation(formation, params, B, N)
    schedule = failures if failures is not None else FailureSchedule.none(B, N)
    if schedule.fail_time.shape != (B, N):
        raise ValueError(f"failures.fail_time must have shape {(B, N)}; got {schedule.fail_time.shape}")
    failure_supervisor = FailureSupervisor(schedule)
    all_supervisors: tuple[Supervisor, ...] = (failure_supervisor, *supervisors)
    terms = tuple(terms) if terms is not None else default_terms()

    n_steps = int(round(t_final / dt))
    recorder = Recorder()
    events: list[dict] = []
    state = initial
    for k in range(n_steps + 1):
        t = k * dt
        for sup in all_supervisors:
            state, formation, ev = sup(t, state, formation)
            events.extend(ev)
        q_r = np.broadcast_to(leader.position(t), (B, D))
        p_r = np.broadcast_to(leader.velocity(t), (B, D))
        if k % record_every == 0 or k == n_steps:
            recorder.record(t, state, q_r[0], p_r[0], formation)
        if k == n_steps:
            break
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
        u = terms[0](ctx)
        for term in terms[1:]:
            u = u + term(ctx)
        alive3 = state.alive[..., None]
        u = np.where(alive3, u, 0.0)
        if integrator == "euler":
            q_new = state.q + dt * state.p
            p_new = state.p + dt * u
        else:
            p_new = state.p + dt * u
            q_new = state.q + dt * p_new
        state = State.unchecked(q_new, np.where(alive3, p_new, 0.0), ctx.active, (k + 1) * dt)
        if progress is not None:
            progress(k + 1, n_steps)
    return recorder.build(params, dt, int(record_every), events)
