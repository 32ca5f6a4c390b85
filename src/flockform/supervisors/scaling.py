"""Size scaling of the circular formation near obstacles (the paper, Sec. II-D; reading 7, docs/readings.md).

The rule, evaluated before every step for each batch member at its nominal
radius:

1. **Trigger.** Let S be the alive agents in the interaction range of some
   obstacle. The paper names r′ "the interaction range between agent–obstacle"
   (text below eq. 7), so by default (``trigger_range = "r_prime"``) S holds
   the agents with a β-neighbour, ``‖q̂_{i,k} − q_i‖ < r′``; with
   ``trigger_range = "b_positive"`` it holds those with ``b_{i,k} > 0``
   (within d′, reading 7, docs/readings.md). Agents held off an obstacle by the β term hover
   near ``d′``, where ``b_{i,k}`` is small or zero, so fewer of them count.
   The trigger holds when
   ``|S| ≥ trigger_fraction · N`` (N of eq. 8). It must hold for
   ``confirm_steps`` consecutive steps (the authors' code uses 3).
2. **Choice.** If the agents of S are "in each other's neighbourhood", the
   formation expands (``d_L ← expand_factor · d_L``); otherwise it shrinks
   (``d_L ← shrink_factor · d_L``). Neighbourhood is the α adjacency
   ``a_ij > 0``, i.e. ``‖q_j − q_i‖ < r = κ d`` (eq. 5). ``rule`` offers two
   readings of it and one without it:

   * ``"connected"`` (default): S is one connected cluster of the α graph
     restricted to S. Agents pressed against one big obstacle form one arc
     of neighbours; agents touching two side obstacles form two separate arcs.
   * ``"paired"``: every agent of S has at least one α-neighbour in S
     (the rule as written; reading 7, docs/readings.md). Two arcs of two agents each pass this test,
     so a gap between two obstacles can be read as "expand".
   * ``"obstacle"``: every agent of S is in range of one and the same
     obstacle (the intent stated in Sec. II-D: one large obstacle → expand,
     two side obstacles → shrink), without the α test. A large obstacle on
     the path splits the ring's front into two arcs that are not
     α-neighbours, so the two α readings can answer "shrink" there
     (docs/obstacles.md).
3. **Update** eq. 8 (the spacing follows d_L through
   :attr:`~flockform.formation.Formation.spacing`), hold for ``hold_s``
   seconds, then return to the nominal radius and check again. The paper
   changes d_L in one step (``ramp_s = 0``, the default); ``ramp_s > 0`` moves
   it linearly over that many seconds instead (the hold counts from the start
   of the change).

4. **Re-arm** (``rearm``, not in the paper). With ``"immediate"`` (default)
   the trigger is checked again from the step after the restore, so an
   obstacle still in range scales the formation again at once. With
   ``"leave"`` the obstacles whose range held the agents of S when the change
   fired are *disarmed* at the restore: they do not count toward the trigger
   until (a) no alive agent is within their trigger range (``r′`` or ``d′`` as
   above) and (b) the nominal circle around the leader clears their surface
   by the nominal ``r′`` (leader–surface distance ``≥ d_L + r′``, with d_L and
   r′ at the nominal radius); then they count again. Condition (b) keeps a
   ring that is contracting back to d_L next to the obstacle it has just
   passed from re-triggering on it; it needs the leader's reference. Other obstacles stay armed, so the radius
   returns after the hold and stays until a different obstacle (or the same
   one, approached anew) triggers.

Each change is recorded as an event ``{time_s, batch, kind, d_L, n_in_range}``
with ``kind`` one of ``"expand"``, ``"shrink"``, ``"restore"``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..errors import InputError
from ..formation import Formation
from ..geometry import interaction_range, polygon_spacing
from ..leader import Reference
from ..obstacles import ObstacleField
from ..params import BatchParams
from ..state import State
from ..terms.beta import BetaSettings, beta_interaction
from ..terms.control import StepContext

__all__ = ["ScalingConfig", "ScalingRule", "SCALING_RULES", "ScalingSupervisor", "ScalingMemory", "neighbour_clusters", "scaling_choice", "single_obstacle"]

#: The scaling choice rules: the one list of them.
SCALING_RULES: tuple[str, ...] = ("connected", "paired", "obstacle")
ScalingRule = Literal[SCALING_RULES]

_NOMINAL, _EXPANDED, _SHRUNK = 0, 1, 2


class ScalingConfig(BaseModel):
    """The ``[scaling]`` table (Sec. II-D); it needs an ``[obstacles]`` table."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    enabled: bool = Field(True, description="switch the supervisor on or off")
    trigger_fraction: float = Field(0.25, gt=0, le=1, description="fraction of N in obstacle range that triggers, 0 < f <= 1")
    confirm_steps: int = Field(3, ge=1, description="consecutive steps the trigger must hold, >= 1")
    expand_factor: float = Field(2.0, gt=1, description="d_L multiplier for expansion, > 1")
    shrink_factor: float = Field(0.5, gt=0, lt=1, description="d_L multiplier for shrinking, 0 < f < 1")
    hold_s: float = Field(20.0, gt=0, description="seconds before the radius returns to nominal, > 0")
    rule: ScalingRule = "connected"
    trigger_range: Literal["r_prime", "b_positive"] = "r_prime"
    ramp_s: float = Field(0.0, ge=0, description="seconds over which d_L moves linearly to its new value, >= 0 (0: a jump)")
    rearm: Literal["immediate", "leave"] = Field(
        "immediate",
        description="after a restore, 'immediate' checks every obstacle again at once (Sec. II-D step 3 as printed); "
        "'leave' ignores the obstacles that caused the change until no agent is in their range",
    )

    @model_validator(mode="after")
    def _ramp_within_hold(self) -> "ScalingConfig":
        if self.ramp_s > self.hold_s:
            raise InputError(f"scaling.ramp_s must be <= scaling.hold_s = {self.hold_s}; got {self.ramp_s}")
        return self


def neighbour_clusters(adjacent: np.ndarray, members: np.ndarray) -> np.ndarray:
    """Connected-component labels of the graph ``adjacent`` restricted to ``members``.

    Label propagation: each member repeatedly takes the smallest label among
    itself and its member neighbours; at most N rounds.

    Parameters
    ----------
    adjacent : ndarray of bool, shape (B, N, N)
        Symmetric adjacency.
    members : ndarray of bool, shape (B, N)

    Returns
    -------
    ndarray of int, shape (B, N)
        Equal labels for members of one component; ``N`` for non-members.
    """
    N = members.shape[1]
    link = adjacent & members[:, :, None] & members[:, None, :]
    labels = np.where(members, np.arange(N)[None, :], N)
    for _ in range(N):
        spread = np.where(link, labels[:, None, :], N).min(axis=2)
        new = np.where(members, np.minimum(labels, spread), N)
        if np.array_equal(new, labels):
            break
        labels = new
    return labels


def scaling_choice(adjacent: np.ndarray, members: np.ndarray, rule: ScalingRule = "connected") -> np.ndarray:
    """Whether the agents in obstacle range call for expansion (True) or shrinking (False).

    Parameters
    ----------
    adjacent : ndarray of bool, shape (B, N, N)
        α adjacency ``a_ij > 0`` (no self-loops).
    members : ndarray of bool, shape (B, N)
        The set S of agents in some obstacle's range.
    rule : {"connected", "paired"}
        See the module docstring (the ``"obstacle"`` rule is
        :func:`single_obstacle`).

    Returns
    -------
    ndarray of bool, shape (B,)
    """
    if rule == "connected":
        labels = neighbour_clusters(adjacent, members)
        first = labels.min(axis=1, keepdims=True)
        return np.all(~members | (labels == first), axis=1)
    if rule == "paired":
        has_partner = np.any(adjacent & members[:, None, :], axis=2)
        return np.all(~members | has_partner, axis=1)
    raise InputError(f"rule must be one of ('connected', 'paired'); got {rule!r}")


def single_obstacle(in_range: np.ndarray, members: np.ndarray) -> np.ndarray:
    """Whether all agents of S are in range of one common obstacle (the ``"obstacle"`` rule).

    Parameters
    ----------
    in_range : ndarray of bool, shape (B, N, K)
        Agent i within the trigger range of obstacle k.
    members : ndarray of bool, shape (B, N)

    Returns
    -------
    ndarray of bool, shape (B,)
    """
    common = np.all(in_range | ~members[:, :, None], axis=1)
    return np.any(common, axis=1)


@dataclass(frozen=True)
class ScalingMemory:
    """What :class:`ScalingSupervisor` remembers between steps, per member, each of shape (B,).

    Attributes
    ----------
    mode : ndarray of int
        Nominal, expanded or shrunk.
    since : ndarray of float
        Time of the last change of d_L, s.
    count : ndarray of int
        Consecutive steps the trigger has held (the confirmation count).
    nominal : ndarray of float
        d_L at the first step.
    start : ndarray of float
        d_L at the start of the current ramp.
    target : ndarray of float
        d_L at the end of the current ramp.
    cause : ndarray of bool, shape (B, K), optional
        The obstacles that triggered each member's current change (None before
        the first check of the trigger).
    disarmed : ndarray of bool, shape (B, K), optional
        Obstacles that may not trigger again until the formation has left them
        (``rearm = "leave"``); None before the first check of the trigger.
    """

    mode: np.ndarray
    since: np.ndarray
    count: np.ndarray
    nominal: np.ndarray
    start: np.ndarray
    target: np.ndarray
    cause: np.ndarray | None = None
    disarmed: np.ndarray | None = None

    @classmethod
    def fresh(cls, nominal: np.ndarray) -> "ScalingMemory":
        """The memory of a run whose nominal d_L is ``nominal``, shape (B,).

        Parameters
        ----------
        nominal : ndarray, shape (B,)

        Returns
        -------
        ScalingMemory
        """
        batch = nominal.shape[0]
        return cls(np.full(batch, _NOMINAL), np.zeros(batch), np.zeros(batch, dtype=int), nominal.copy(), nominal.copy(), nominal.copy())


@dataclass(frozen=True)
class ScalingSupervisor:
    """The Sec. II-D size-scaling rule as an engine supervisor (module docstring).

    Its memory (:class:`ScalingMemory`: mode, time of the last change,
    confirmation count, ramp ends) is carried by the engine
    (:class:`~flockform.supervisors.base.StatefulSupervisor`); the
    supervisor itself never changes, so one instance serves any number of runs.

    Attributes
    ----------
    field : ObstacleField
    beta : BetaSettings
        The β interaction whose r′ (or d′, see ``trigger_range``) defines "in range".
    params : BatchParams
        ε and κ per member, shape (B,).
    config : ScalingConfig
    leader : Reference, optional
        The leader's trajectory; required for ``rearm = "leave"``.
    """

    field: ObstacleField
    beta: BetaSettings
    params: BatchParams
    config: ScalingConfig
    leader: Reference | None = None

    def __post_init__(self) -> None:
        if self.config.rearm == "leave" and self.leader is None:
            raise InputError("rearm = 'leave' needs the leader reference")

    def start(self, state: State, formation: Formation) -> ScalingMemory | None:
        """The memory before the first step: none yet (the first step records the nominal d_L).

        Parameters
        ----------
        state : State
        formation : Formation

        Returns
        -------
        None
        """
        return None

    def _ramped(self, t: float, since: np.ndarray, start: np.ndarray, target: np.ndarray) -> np.ndarray:
        """d_L of every member at time t, shape (B,)."""
        if self.config.ramp_s == 0.0:
            return target.copy()
        frac = np.clip((t - since) / self.config.ramp_s, 0.0, 1.0)
        return start + (target - start) * frac

    def in_range(self, state: State, formation: Formation) -> np.ndarray:
        """Agents within the trigger range of each obstacle k.

        Parameters
        ----------
        state : State
            Shape (B, N, D).
        formation : Formation
            Fields of shape (B,).

        Returns
        -------
        ndarray of bool, shape (B, N, K)
        """
        B, _, D = state.q.shape
        ctx = StepContext(
            q=state.q,
            p=state.p,
            sensed=state.alive,
            active=state.alive,
            t=state.t,
            q_r=np.zeros((B, D)),
            p_r=np.zeros((B, D)),
            params=self.params,
            formation=formation,
        )
        inter = beta_interaction(self.field, self.beta, ctx)
        if self.config.trigger_range == "b_positive":
            return inter.b > 0.0
        return inter.neighbour

    def _circle_clear(self, t: float, formation: Formation, nominal: np.ndarray) -> np.ndarray:
        """Whether the nominal circle (d_L ``nominal``, shape (B,)) around the leader clears each obstacle by the nominal r′, shape (B, K)."""
        leader = np.asarray(self.leader.position(t), dtype=float)
        surface = self.field.clearance(leader[None, None, :], t)[0, 0]  # (K,)
        _, r_prime = self.beta.ranges(polygon_spacing(formation.n_agents, nominal))
        return surface[None, :] >= (nominal + r_prime)[:, None]

    def _choose(self, state: State, formation: Formation, near: np.ndarray, members: np.ndarray) -> np.ndarray:
        """Expand (True) or shrink (False) per member, shape (B,), by the configured rule."""
        if self.config.rule == "obstacle":
            return single_obstacle(near, members)
        diff = state.q[:, None, :, :] - state.q[:, :, None, :]
        dist = np.sqrt(np.einsum("bijd,bijd->bij", diff, diff))
        r = interaction_range(formation.spacing, self.params.kappa)
        adjacent = (dist < r[:, None, None]) & ~np.eye(state.n_agents, dtype=bool)[None]
        return scaling_choice(adjacent, members, self.config.rule)

    def update(self, t: float, state: State, formation: Formation, memory: ScalingMemory | None) -> tuple[State, Formation, list[dict], ScalingMemory]:
        """Apply the scaling rule at time ``t``.

        Parameters
        ----------
        t : float
            Time of the step, s.
        state : State
            Shape (B, N, D).
        formation : Formation
            Fields of shape (B,).
        memory : ScalingMemory or None
            The previous step's memory; None (or ``t = 0``) starts afresh with
            the current d_L as the nominal one.

        Returns
        -------
        state : State
            Unchanged.
        formation : Formation
            With the ramped d_L.
        events : list of dict
            ``expand``, ``shrink`` and ``restore`` events, by member.
        memory : ScalingMemory
            The memory for the next step.
        """
        cfg = self.config
        if t == 0.0 or memory is None:
            memory = ScalingMemory.fresh(formation.d_L)
        mode, since, count = memory.mode.copy(), memory.since.copy(), memory.count.copy()
        start, target, nominal_d = memory.start.copy(), memory.target.copy(), memory.nominal
        cause = None if memory.cause is None else memory.cause.copy()
        disarmed = None if memory.disarmed is None else memory.disarmed.copy()
        current = formation.d_L
        events: list[dict] = []

        def begin(b: int, value: float) -> None:
            start[b] = current[b]
            target[b] = value
            since[b] = t

        held = (mode != _NOMINAL) & (t - since >= cfg.hold_s - 1e-9)
        for b in np.flatnonzero(held):
            begin(b, nominal_d[b])
            events.append({"time_s": float(t), "batch": int(b), "kind": "restore", "d_L": float(nominal_d[b])})
        mode[held] = _NOMINAL
        count[held] = 0

        nominal = mode == _NOMINAL
        if nominal.any():
            near = self.in_range(state, formation)
            if disarmed is None:
                disarmed = np.zeros(near.shape[::2], dtype=bool)
                cause = np.zeros(near.shape[::2], dtype=bool)
            if cfg.rearm == "leave":
                disarmed |= held[:, None] & cause
                disarmed &= np.any(near & state.alive[:, :, None], axis=1) | ~self._circle_clear(t, formation, nominal_d)
                near = near & ~disarmed[:, None, :]
            members = np.any(near, axis=2) & state.alive & nominal[:, None]
            n_in = members.sum(axis=1)
            triggered = nominal & (n_in >= cfg.trigger_fraction * formation.n_agents)
            count = np.where(triggered, count + 1, 0)
            fire = count >= cfg.confirm_steps
            if fire.any():
                expand = self._choose(state, formation, near, members)
                for b in np.flatnonzero(fire):
                    grow = bool(expand[b])
                    value = nominal_d[b] * (cfg.expand_factor if grow else cfg.shrink_factor)
                    begin(b, value)
                    mode[b] = _EXPANDED if grow else _SHRUNK
                    cause[b] = np.any(near[b] & members[b][:, None], axis=0)
                    count[b] = 0
                    events.append(
                        {"time_s": float(t), "batch": int(b), "kind": "expand" if grow else "shrink", "d_L": float(value), "n_in_range": int(n_in[b])}
                    )
        d_L = self._ramped(t, since, start, target)
        if not np.array_equal(d_L, current):
            formation = formation.with_changes(d_L=d_L)
        events.sort(key=lambda e: e["batch"])
        return state, formation, events, ScalingMemory(mode, since, count, nominal_d, start, target, cause, disarmed)
