"""Agent failures and their detection (Assumption 3).

A :class:`FailureSchedule` gives, for every batch member and agent, the time it
fails (``inf`` for never). At that time the agent stops: it receives no control
and its velocity is set to zero, before the step (``timing = "paper"``) or after
it (``timing = "authors"``, as in the authors' MATLAB code: the agent moves once
more with its old velocity and, in ``frozen`` mode, its neighbours see that
velocity once). After ``detection_delay`` seconds the failure
is detected and N in eq. 8 is lowered, so the desired spacing d and the range
r = κd grow (Assumption 3).

Two modes say what the others perceive of a failed agent (reading 6, docs/readings.md):

``removed`` (default)
    It is lost to the formation: no longer sensed as a neighbour, from the
    moment it fails. This is the paper's reading.
``frozen``
    It stays where it failed and is still sensed as a neighbour (with zero
    velocity), as in the authors' published MATLAB code.
"""

from __future__ import annotations

from ..errors import InputError

from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from ..formation import Formation
from ..law import Variant
from ..seeding import child_seeds
from ..state import State

__all__ = ["FAILURE_MODES", "FailureMode", "FailureSchedule", "FailureSupervisor", "random_failure_times"]

#: The failure modes of Assumption 3: the one list of them.
FAILURE_MODES: tuple[str, ...] = ("removed", "frozen")
FailureMode = Literal[FAILURE_MODES]


def random_failure_times(
    n_agents: int,
    n_failures: int,
    window: tuple[float, float],
    rng: np.random.Generator,
    min_separation: float = 0.0,
    min_alive: int = 3,
) -> np.ndarray:
    """Draw ``n_failures`` distinct agents failing at random times in ``window``.

    The times are uniform in the window subject to consecutive failures being
    at least ``min_separation`` apart (sorted uniform draws on a shortened
    window, then spread by the separation). Agents are chosen uniformly without
    replacement.

    Parameters
    ----------
    n_agents : int
    n_failures : int
        Must leave at least ``min_alive`` agents (default 3).
    window : (float, float)
        ``(start, end)`` in seconds, ``0 <= start < end``.
    rng : numpy.random.Generator
    min_separation : float, >= 0
    min_alive : int, >= 2

    Returns
    -------
    ndarray, shape (n_agents,)
        Failure time per agent, ``inf`` for agents that never fail.
    """
    start, end = (float(window[0]), float(window[1]))
    if not (0.0 <= start < end and np.isfinite(end)):
        raise InputError(f"window must satisfy 0 <= start < end < inf; got {window!r}")
    if min_alive < 2:
        raise InputError(f"min_alive must be >= 2 (eq. 8 needs N >= 2); got {min_alive}")
    if n_failures < 0 or n_agents - n_failures < min_alive:
        raise InputError(
            f"n_failures must be in [0, {n_agents - min_alive}] to leave at least {min_alive} of {n_agents} agents; got {n_failures}"
        )
    if min_separation < 0:
        raise InputError(f"min_separation must be >= 0; got {min_separation}")
    slack = (end - start) - max(n_failures - 1, 0) * min_separation
    if slack < 0:
        raise InputError(
            f"min_separation={min_separation} s is too large for {n_failures} failures in a {end - start} s window"
        )
    times = np.full(n_agents, np.inf)
    if n_failures == 0:
        return times
    draws = np.sort(rng.uniform(0.0, slack, size=n_failures)) + start + min_separation * np.arange(n_failures)
    agents = rng.choice(n_agents, size=n_failures, replace=False)
    times[agents] = draws
    return times


@dataclass(frozen=True)
class FailureSchedule:
    """When each agent of each batch member fails.

    Attributes
    ----------
    fail_time : ndarray, shape (B, N)
        Failure time in seconds, ``inf`` for never.
    detection_delay : float
        Seconds between a failure and its detection (the eq. 8 update).
    mode : {"removed", "frozen"}
    timing : {"paper", "authors"}
        ``model.failure_timing``: zero the failed agent's velocity before its
        failure step (``paper``) or leave it for that one step (``authors``;
        the engine zeroes it after the step, as for every failed agent).
    """

    fail_time: np.ndarray
    detection_delay: float = 0.0
    mode: FailureMode = "removed"
    timing: Variant = "paper"

    def __post_init__(self) -> None:
        ft = np.asarray(self.fail_time, dtype=float)
        if ft.ndim != 2:
            raise InputError(f"fail_time must have shape (B, N); got {ft.shape}")
        if np.any(np.isnan(ft)) or np.any(ft < 0):
            raise InputError("fail_time must be >= 0 (inf for never)")
        remaining = np.sum(~np.isfinite(ft), axis=1)
        if np.any(remaining < 2):
            raise InputError(f"every batch member must keep at least 2 agents (eq. 8); remaining: {remaining.tolist()}")
        if not (np.isfinite(self.detection_delay) and self.detection_delay >= 0):
            raise InputError(f"detection_delay must be a finite number >= 0; got {self.detection_delay!r}")
        if self.mode not in FAILURE_MODES:
            raise InputError(f"mode must be one of {FAILURE_MODES}; got {self.mode!r}")
        if self.timing not in ("paper", "authors"):
            raise InputError(f"timing must be 'paper' or 'authors'; got {self.timing!r}")
        object.__setattr__(self, "fail_time", ft)
        object.__setattr__(self, "detection_delay", float(self.detection_delay))

    @classmethod
    def none(cls, batch: int, n_agents: int) -> "FailureSchedule":
        """No agent ever fails."""
        return cls(np.full((batch, n_agents), np.inf))

    @classmethod
    def from_events(
        cls,
        events: Sequence[tuple[float, int]],
        batch: int,
        n_agents: int,
        detection_delay: float = 0.0,
        mode: FailureMode = "removed",
    ) -> "FailureSchedule":
        """The same list of ``(time, agent)`` failures for every batch member."""
        ft = np.full((batch, n_agents), np.inf)
        for time, agent in events:
            if not 0 <= int(agent) < n_agents:
                raise InputError(f"failure agent index must be in [0, {n_agents - 1}]; got {agent}")
            if np.isfinite(ft[0, int(agent)]):
                raise InputError(f"agent {agent} is listed to fail twice")
            ft[:, int(agent)] = float(time)
        return cls(ft, detection_delay, mode)

    @classmethod
    def random(
        cls,
        batch: int,
        n_agents: int,
        n_failures: int,
        window: tuple[float, float],
        seed: int | np.random.SeedSequence = 0,
        min_separation: float = 0.0,
        detection_delay: float = 0.0,
        mode: FailureMode = "removed",
    ) -> "FailureSchedule":
        """Seeded random failures; member ``b`` uses child ``b`` of ``SeedSequence(seed)``.

        See :func:`random_failure_times`; at least 3 agents always remain.
        """
        ft = np.stack(
            [random_failure_times(n_agents, n_failures, window, np.random.default_rng(c), min_separation) for c in child_seeds(seed, batch)]
        )
        return cls(ft, detection_delay, mode)

    @property
    def detect_time(self) -> np.ndarray:
        """Detection time per agent, shape (B, N)."""
        return self.fail_time + self.detection_delay


@dataclass(frozen=True)
class FailureSupervisor:
    """Applies a :class:`FailureSchedule` between steps.

    At each step it marks agents with ``fail_time <= t`` as failed (their
    velocity is zeroed) and lowers N of eq. 8 by the number of failures
    detected since its previous step. It changes N only by that difference,
    so a change of N made by another supervisor is kept. Its memory is the
    number of detections applied per member, carried by the engine
    (:class:`~flockform.supervisors.base.StatefulSupervisor`).
    """

    schedule: FailureSchedule

    def sensed(self, alive: np.ndarray) -> np.ndarray:
        """Agents others perceive, shape (B, N): alive ones, or all in ``frozen`` mode."""
        return np.ones_like(alive) if self.schedule.mode == "frozen" else alive

    def start(self, state: State, formation: Formation) -> np.ndarray:
        """The memory before the first step: no detection applied.

        Parameters
        ----------
        state : State
            Shape (B, N, D).
        formation : Formation
            Fields of shape (B,).

        Returns
        -------
        ndarray of int, shape (B,)
        """
        return np.zeros(self.schedule.fail_time.shape[0], dtype=int)

    def update(self, t: float, state: State, formation: Formation, applied: np.ndarray) -> tuple[State, Formation, list[dict], np.ndarray]:
        """Apply the failures and detections due at time ``t``.

        Parameters
        ----------
        t : float
            Time of the step, s.
        state : State
            Arrays of shape (B, N, D) and (B, N).
        formation : Formation
            Arrays of shape (B,).
        applied : ndarray of int, shape (B,)
            Detections applied so far per member (the memory).

        Returns
        -------
        state : State
        formation : Formation
        events : list of dict
            One ``fail`` dict per newly failed agent and one ``detect`` dict
            (with the new ``n_agents``) per member whose N changed.
        applied : ndarray of int, shape (B,)
            The memory for the next step.
        """
        failed_now = self.schedule.fail_time <= t
        newly = failed_now & state.alive
        events: list[dict] = []
        if newly.any():
            for b, i in zip(*np.nonzero(newly)):
                events.append({"time_s": t, "batch": int(b), "agent": int(i), "kind": "fail"})
            alive = state.alive & ~failed_now
            keep = state.alive if self.schedule.timing == "authors" else alive
            p = np.where(keep[..., None], state.p, 0.0)
            state = State(q=state.q, p=p, alive=alive, t=state.t)
        n_detected = np.sum(self.schedule.detect_time <= t, axis=1)
        delta = n_detected - applied
        if np.any(delta):
            n_now = formation.n_agents - delta
            for b in np.flatnonzero(delta):
                events.append({"time_s": t, "batch": int(b), "kind": "detect", "n_agents": int(n_now[b])})
            formation = formation.with_changes(n_agents=n_now)
            applied = n_detected
        return state, formation, events, applied
