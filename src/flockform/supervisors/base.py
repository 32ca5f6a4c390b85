"""The supervisor protocols: discrete logic run before every step of eq. 3.

A supervisor may change the state (e.g. the alive mask) and the desired
geometry, and reports what it did as event dicts, each with ``time_s``,
``batch`` and ``kind``. Its own state between steps is explicit: a
:class:`StatefulSupervisor` is given its memory and returns the next one,
so a supervisor object never changes while a run goes on and one object
can serve any number of runs. A plain :class:`Supervisor` (any callable,
e.g. a function) keeps no memory.

>>> import numpy as np
>>> import flockform as ff
>>> def grow_at_one_second(t, state, formation):
...     if abs(t - 1.0) > 1e-9:
...         return state, formation, []
...     return state, formation.with_changes(d_L=formation.d_L * 2), [{"time_s": t, "batch": 0, "kind": "grow"}]
>>> traj = ff.simulate(ff.State.random_normal(1, 4, std=5.0, seed=0), ff.BatchParams.from_params(ff.ControllerParams()),
...                    ff.Stationary(), t_final=2.0, supervisors=[grow_at_one_second])
>>> [e["kind"] for e in traj.events]
['grow']
"""

from __future__ import annotations

from typing import Any, Protocol, Sequence, runtime_checkable

from ..formation import Formation
from ..state import State

__all__ = ["Supervisor", "StatefulSupervisor", "start_supervisors", "run_supervisors"]


class Supervisor(Protocol):
    """Memoryless discrete logic: ``supervisor(t, state, formation) -> (state, formation, events)``."""

    def __call__(self, t: float, state: State, formation: Formation) -> tuple[State, Formation, list[dict]]: ...


@runtime_checkable
class StatefulSupervisor(Protocol):
    """Discrete logic with explicit memory carried by the engine.

    ``start(state, formation)`` gives the memory before the first step;
    ``update(t, state, formation, memory)`` returns
    ``(state, formation, events, memory)`` with the memory for the next step.
    Neither changes the supervisor object or the memory passed in.
    """

    def start(self, state: State, formation: Formation) -> Any:
        """The memory before the first step, from the initial state and formation."""
        ...

    def update(self, t: float, state: State, formation: Formation, memory: Any) -> tuple[State, Formation, list[dict], Any]:
        """One step's decision at time ``t``: the new state, formation, events and memory."""
        ...


def start_supervisors(supervisors: Sequence[Supervisor | StatefulSupervisor], state: State, formation: Formation) -> tuple[Any, ...]:
    """The initial memory of each supervisor (None for a memoryless one).

    Parameters
    ----------
    supervisors : sequence of Supervisor or StatefulSupervisor
    state : State
        The initial state, shape (B, N, D).
    formation : Formation
        The initial formation, fields of shape (B,).

    Returns
    -------
    tuple
        One memory per supervisor.
    """
    return tuple(sup.start(state, formation) if isinstance(sup, StatefulSupervisor) else None for sup in supervisors)


def run_supervisors(
    supervisors: Sequence[Supervisor | StatefulSupervisor], t: float, state: State, formation: Formation, memories: Sequence[Any]
) -> tuple[State, Formation, list[dict], tuple[Any, ...]]:
    """Run every supervisor once, in order, at time ``t``.

    Parameters
    ----------
    supervisors : sequence of Supervisor or StatefulSupervisor
    t : float
        The time of the step, s.
    state : State
        Shape (B, N, D).
    formation : Formation
        Fields of shape (B,).
    memories : sequence
        One memory per supervisor, as returned by :func:`start_supervisors`
        or by the previous call.

    Returns
    -------
    state : State
    formation : Formation
    events : list of dict
        The events of every supervisor, in supervisor order.
    memories : tuple
        The memories for the next step.
    """
    events: list[dict] = []
    new_memories = []
    for sup, memory in zip(supervisors, memories):
        if isinstance(sup, StatefulSupervisor):
            state, formation, ev, memory = sup.update(t, state, formation, memory)
        else:
            state, formation, ev = sup(t, state, formation)
        events.extend(ev)
        new_memories.append(memory)
    return state, formation, events, tuple(new_memories)
