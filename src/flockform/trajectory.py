"""The recorded result of a simulation."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .params import BatchParams
from .errors import InputError

__all__ = ["Trajectory", "Recorder"]


@dataclass(frozen=True)
class Trajectory:
    """Recorded frames of a batch run (every ``stride``-th step, and the last).

    Attributes
    ----------
    t : ndarray, shape (T,)
    q, p : ndarray, shape (T, B, N, D)
    alive : ndarray of bool, shape (T, B, N)
    leader_q, leader_p : ndarray, shape (T, D)
        The leader's position and velocity, ``q_r(t)`` and ``p_r(t)``.
    leader_p_tracked : ndarray, shape (T, D)
        The leader velocity that matches the agents' velocity state at each
        frame under the run's scheme of eq. 3
        (:func:`flockform.engine.checks.leader_velocity_of_state`): ``p_r(t)``
        under explicit Euler; under semi-implicit Euler the leader's velocity
        over the step before the frame, ``(q_r(t) − q_r(t − dt)) / dt``. It
        differs from ``leader_p`` where the leader's velocity changed within
        the last step: by the whole step at a velocity step, by O(dt · a)
        along a curved path. Speeds relative to the leader (the settled
        metrics) are measured against it. Not given (None): taken to be
        ``leader_p`` (a trajectory built by hand, or read from a file written
        before the field existed). A ``dataclasses.replace`` that changes
        ``leader_p`` must change it too.
    d_L, spacing : ndarray, shape (T, B)
        Desired radius and desired adjacent distance d(t) (eq. 8).
    n_agents : ndarray of int, shape (T, B)
        N of eq. 8 in force at each frame.
    params : BatchParams
    dt : float
    stride : int
    events : list of dict
        Supervisor events (failures, detections, scaling, …), each with
        ``time_s``, ``batch`` and ``kind``; agent indices in them count the whole swarm.
    agent_index : ndarray of int64, shape (N,), or None
        Index in the whole swarm of each agent held (strictly increasing); None:
        the trajectory holds every agent, ``0 … N−1``.
    swarm_size : int or None
        Agents of the whole swarm that ran (None: N, every agent is held). A
        trajectory that holds fewer (:attr:`is_subset`: ``simulation.record_agents``
        or a figure sample) keeps ``n_agents`` and ``spacing`` of the whole swarm.
    """

    t: np.ndarray
    q: np.ndarray
    p: np.ndarray
    alive: np.ndarray
    leader_q: np.ndarray
    leader_p: np.ndarray
    d_L: np.ndarray
    spacing: np.ndarray
    n_agents: np.ndarray
    params: BatchParams
    dt: float
    stride: int
    events: list[dict] = field(default_factory=list)
    agent_index: np.ndarray | None = None
    swarm_size: int | None = None
    leader_p_tracked: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.leader_p_tracked is None:
            object.__setattr__(self, "leader_p_tracked", self.leader_p)
        elif np.shape(self.leader_p_tracked) != np.shape(self.leader_p):
            raise InputError(f"leader_p_tracked must have the shape of leader_p, {np.shape(self.leader_p)}; got {np.shape(self.leader_p_tracked)}")
        held = int(self.q.shape[2])
        if self.agent_index is None:
            if self.swarm_size is not None and self.swarm_size != held:
                raise InputError(f"swarm_size = {self.swarm_size} needs agent_index (the trajectory holds {held} agents)")
            return
        index = np.asarray(self.agent_index)
        swarm = held if self.swarm_size is None else int(self.swarm_size)
        if index.shape != (held,) or (held and (index[0] < 0 or index[-1] >= swarm)) or np.any(np.diff(index) <= 0):
            raise InputError(f"agent_index must hold {held} strictly increasing indices in [0, {swarm - 1}]; got shape {index.shape}")

    @property
    def n_swarm(self) -> int:
        """Agents of the whole swarm that ran (the N of ``agents.n``)."""
        return int(self.q.shape[2]) if self.swarm_size is None else int(self.swarm_size)

    @property
    def held_agents(self) -> np.ndarray:
        """Index in the whole swarm of each agent held, shape (N,)."""
        return np.arange(self.q.shape[2], dtype=np.int64) if self.agent_index is None else np.asarray(self.agent_index, dtype=np.int64)

    @property
    def is_subset(self) -> bool:
        """Whether the trajectory holds fewer agents than the swarm had."""
        return int(self.q.shape[2]) < self.n_swarm

    @property
    def subset_note(self) -> str:
        """``"K of N agents recorded"`` for a subset, else ``""`` (for titles and summaries)."""
        return f"{self.q.shape[2]} of {self.n_swarm} agents recorded" if self.is_subset else ""

    def require_whole_swarm(self, what: str) -> None:
        """Refuse a trajectory that holds only some of the agents, for ``what`` (a metric or figure needing all of them).

        Raises
        ------
        InputError
            Naming ``what`` and how many agents are held.
        """
        if self.is_subset:
            raise InputError(
                f"{what} needs every agent; this trajectory holds {self.q.shape[2]} of the swarm's {self.n_swarm} agents "
                "(simulation.record_agents or a sample): take it from metrics.json, which `flockform run` computes from every agent"
            )

    def recorded(self, record_agents: int | None) -> "Trajectory":
        """The agents kept in ``trajectory.nc`` under ``simulation.record_agents = k``: agents ``0 … k−1``.

        Returns ``self`` when ``record_agents`` is None or ``self`` already holds a subset.

        Parameters
        ----------
        record_agents : int or None
            k, ``1 <= k <= N``.
        """
        if record_agents is None or self.is_subset:
            return self
        k, n = int(record_agents), int(self.q.shape[2])
        if not 1 <= k <= n:
            raise InputError(f"simulation.record_agents must be in [1, agents.n = {n}]; got {record_agents}")
        return self if k == n else self.agents(np.arange(k))

    @property
    def batch_size(self) -> int:
        """B, the batch members."""
        return int(self.q.shape[1])

    @property
    def divergence(self) -> tuple[np.ndarray, np.ndarray]:
        """When and where each member diverged, from its ``diverged`` event.

        Returns
        -------
        time_s : ndarray, shape (B,)
            Time the state first left the finite range (NaN: never).
        agent : ndarray of int, shape (B,)
            Lowest index of an agent that left it (−1: never).
        """
        time_s = np.full(self.batch_size, np.nan)
        agent = np.full(self.batch_size, -1, dtype=int)
        for e in self.events:
            b = e.get("batch")
            if e.get("kind") == "diverged" and isinstance(b, int) and 0 <= b < self.batch_size and np.isnan(time_s[b]):
                time_s[b] = float(e["time_s"])
                agent[b] = int(e.get("agent", -1))
        return time_s, agent

    @property
    def diverged(self) -> np.ndarray:
        """Whether each member diverged (see :attr:`divergence`), shape (B,)."""
        return ~np.isnan(self.divergence[0])

    def member(self, index: int) -> "Trajectory":
        """The trajectory of batch member ``index`` alone (a batch of one)."""
        if not 0 <= index < self.batch_size:
            raise InputError(f"member index must be in [0, {self.batch_size - 1}]; got {index}")
        sl = slice(index, index + 1)
        params = BatchParams(**{k: v[sl] for k, v in vars(self.params).items()})
        return Trajectory(
            t=self.t,
            q=self.q[:, sl],
            p=self.p[:, sl],
            alive=self.alive[:, sl],
            leader_q=self.leader_q,
            leader_p=self.leader_p,
            leader_p_tracked=self.leader_p_tracked,
            d_L=self.d_L[:, sl],
            spacing=self.spacing[:, sl],
            n_agents=self.n_agents[:, sl],
            params=params,
            dt=self.dt,
            stride=self.stride,
            events=[{**e, "batch": 0} for e in self.events if e.get("batch") == index],
            agent_index=self.agent_index,
            swarm_size=self.swarm_size,
        )


    def agents(self, index: np.ndarray) -> "Trajectory":
        """The same frames restricted to the agents ``index`` (for drawing a sample of a huge swarm).

        ``n_agents`` (N of eq. 8) and ``spacing`` keep the whole swarm's values;
        :attr:`agent_index` and :attr:`swarm_size` say which agents of the swarm are held.

        Parameters
        ----------
        index : ndarray of int, shape (K,)
            Strictly increasing positions in this trajectory's agent axis.
        """
        index = np.asarray(index, dtype=np.int64)
        return Trajectory(
            t=self.t,
            q=self.q[:, :, index],
            p=self.p[:, :, index],
            alive=self.alive[:, :, index],
            leader_q=self.leader_q,
            leader_p=self.leader_p,
            leader_p_tracked=self.leader_p_tracked,
            d_L=self.d_L,
            spacing=self.spacing,
            n_agents=self.n_agents,
            params=self.params,
            dt=self.dt,
            stride=self.stride,
            events=list(self.events),
            agent_index=self.held_agents[index],
            swarm_size=self.n_swarm,
        )


class Recorder:
    """Collects frames during a run and builds the :class:`Trajectory`."""

    def __init__(self) -> None:
        self._frames: dict[str, list[np.ndarray]] = {
            k: [] for k in ("t", "q", "p", "alive", "leader_q", "leader_p", "leader_p_tracked", "d_L", "spacing", "n_agents")
        }

    def record(self, t, state, q_r, p_r, formation, p_r_tracked=None) -> None:
        """Append one frame: time, agent state, leader state and the formation in force.

        ``p_r_tracked`` is the leader velocity matching the agents' velocity
        state (:attr:`Trajectory.leader_p_tracked`); None: ``p_r``.
        """
        f = self._frames
        f["t"].append(np.float64(t))
        f["q"].append(state.q.copy())
        f["p"].append(state.p.copy())
        f["alive"].append(state.alive.copy())
        f["leader_q"].append(q_r.copy())
        f["leader_p"].append(p_r.copy())
        f["leader_p_tracked"].append(np.asarray(p_r if p_r_tracked is None else p_r_tracked, dtype=float).copy())
        f["d_L"].append(formation.d_L.copy())
        f["spacing"].append(formation.spacing.copy())
        f["n_agents"].append(formation.n_agents.copy())

    def build(self, params: BatchParams, dt: float, stride: int, events: list[dict]) -> Trajectory:
        """The recorded frames as a :class:`Trajectory` (arrays stacked on a leading time axis T)."""
        arrays = {k: np.stack(v) for k, v in self._frames.items()}
        return Trajectory(**arrays, params=params, dt=dt, stride=stride, events=events)
