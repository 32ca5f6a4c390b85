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

**The authors' supervisor** (``supervisor = "authors"``,
:class:`AuthorsScalingSupervisor`; docs/authors.md, item 6) is the rule as the
first author's size-scaling script runs it. It differs in three places:

* **Which obstacle decides.** The obstacles are split into *large* ones, the
  circles whose radius is at least the formation's nominal radius d_L (Sec.
  II-D: "a circle obstacle with a radius equal to or larger than our
  formation"), and *side* ones, every other obstacle (smaller circles, walls,
  added shapes). Expansion counts only the agents in range of a large
  obstacle, shrinking only those in range of a side obstacle; each count must
  reach ``trigger_fraction · N`` for ``confirm_steps`` consecutive steps on its
  own. No α test; ``rule`` is not read. When both fire in one step, expansion wins.
* **Two holds, in steps.** The radius stays changed for ``expand_hold_steps``
  steps (100) after an expansion and ``shrink_hold_steps`` (50) after a
  shrink, then returns to nominal; ``hold_s`` is not read.
* **One step late.** The script decides after the step's control, from the
  state that control used, so the new d_L acts from the next step on. Here:
  the decision taken at step n (from the state of step n) changes d_L at step
  n + 1; a change applied at step n + 1 holds for steps n + 1 … n + H and the
  restore acts at step n + H + 1. The trigger counts again from that step.

Its events carry ``time_s`` (the step the change acts from) and
``decided_s`` (the step it was decided at, one step earlier).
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

__all__ = [
    "ScalingConfig",
    "ScalingRule",
    "SCALING_RULES",
    "ScalingSupervisorName",
    "SCALING_SUPERVISORS",
    "ScalingSupervisor",
    "ScalingMemory",
    "AuthorsScalingSupervisor",
    "AuthorsScalingMemory",
    "agents_in_range",
    "large_obstacles",
    "neighbour_clusters",
    "scaling_choice",
    "single_obstacle",
]

#: The scaling choice rules: the one list of them.
SCALING_RULES: tuple[str, ...] = ("connected", "paired", "obstacle")
ScalingRule = Literal[SCALING_RULES]

#: The size-scaling supervisors (``scaling.supervisor``): the one list of them.
SCALING_SUPERVISORS: tuple[str, ...] = ("flockform", "authors")
ScalingSupervisorName = Literal[SCALING_SUPERVISORS]

_NOMINAL, _EXPANDED, _SHRUNK = 0, 1, 2
_NO_CHANGE = -1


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
    supervisor: ScalingSupervisorName = Field(
        "flockform",
        description="'flockform' (rule, hold_s, ramp_s, rearm) or 'authors' (the first author's script: large obstacles expand, "
        "side obstacles shrink, expand_hold_steps / shrink_hold_steps, acts one step after its decision)",
    )
    expand_hold_steps: int = Field(100, ge=1, description="supervisor = 'authors': steps at the expanded radius before it returns, >= 1")
    shrink_hold_steps: int = Field(50, ge=1, description="supervisor = 'authors': steps at the shrunk radius before it returns, >= 1")

    @model_validator(mode="after")
    def _ramp_within_hold(self) -> "ScalingConfig":
        if self.ramp_s > self.hold_s:
            raise InputError(f"scaling.ramp_s must be <= scaling.hold_s = {self.hold_s}; got {self.ramp_s}")
        if self.supervisor == "authors" and self.ramp_s != 0.0:
            raise InputError(f"scaling.ramp_s must be 0 with scaling.supervisor = 'authors' (the authors' script jumps); got {self.ramp_s}")
        if self.supervisor == "authors" and self.rearm != "immediate":
            raise InputError(f"scaling.rearm must be 'immediate' with scaling.supervisor = 'authors'; got {self.rearm!r}")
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


def agents_in_range(
    field: ObstacleField, beta: BetaSettings, params: BatchParams, trigger_range: str, state: State, formation: Formation
) -> np.ndarray:
    """Agents within the trigger range of each obstacle k (module docstring, step 1).

    Parameters
    ----------
    field : ObstacleField
    beta : BetaSettings
    params : BatchParams
        Shape (B,) per parameter.
    trigger_range : {"r_prime", "b_positive"}
        A β-neighbour (``‖q̂_{i,k} − q_i‖ < r′``) or ``b_{i,k} > 0`` (eq. 5).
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
        params=params,
        formation=formation,
    )
    inter = beta_interaction(field, beta, ctx)
    if trigger_range == "b_positive":
        return inter.b > 0.0
    return inter.neighbour


def large_obstacles(field: ObstacleField, radius: np.ndarray) -> np.ndarray:
    """The *large* obstacles of the authors' rule: circles whose radius is at least ``radius``.

    Sec. II-D expands "when facing a circle obstacle with a radius equal to or
    larger than our formation"; every other obstacle (a smaller circle, a wall,
    an added shape) is a *side* obstacle.

    Parameters
    ----------
    field : ObstacleField
        K obstacles, circles first.
    radius : ndarray, shape (B,)
        The formation's nominal radius d_L per member.

    Returns
    -------
    ndarray of bool, shape (B, K)
    """
    circles = field.radii[None, :] >= radius[:, None]
    rest = np.zeros((radius.shape[0], field.n_obstacles - field.radii.shape[0]), dtype=bool)
    return np.concatenate([circles, rest], axis=1)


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
        return agents_in_range(self.field, self.beta, self.params, self.config.trigger_range, state, formation)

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


@dataclass(frozen=True)
class AuthorsScalingMemory:
    """What :class:`AuthorsScalingSupervisor` remembers between steps, per member, each of shape (B,).

    Attributes
    ----------
    mode : ndarray of int
        Nominal, expanded or shrunk: the radius in force at this step.
    steps_left : ndarray of int
        Steps still to run at the changed radius after this one (0 when nominal).
    count_expand, count_shrink : ndarray of int
        Consecutive steps the large-obstacle (side-obstacle) trigger has held.
    nominal : ndarray of float
        d_L at the first step.
    pending : ndarray of int
        The mode decided at the last step, which acts from this step on
        (``-1``: no change).
    pending_n : ndarray of int
        Agents in range when that decision was taken (0 for a restore).
    decided : ndarray of float
        Time of that decision, s.
    """

    mode: np.ndarray
    steps_left: np.ndarray
    count_expand: np.ndarray
    count_shrink: np.ndarray
    nominal: np.ndarray
    pending: np.ndarray
    pending_n: np.ndarray
    decided: np.ndarray

    @classmethod
    def fresh(cls, nominal: np.ndarray) -> "AuthorsScalingMemory":
        """The memory of a run whose nominal d_L is ``nominal``, shape (B,).

        Parameters
        ----------
        nominal : ndarray, shape (B,)

        Returns
        -------
        AuthorsScalingMemory
        """
        batch = nominal.shape[0]
        zeros = np.zeros(batch, dtype=int)
        return cls(np.full(batch, _NOMINAL), zeros, zeros, zeros, nominal.copy(), np.full(batch, _NO_CHANGE), zeros, np.zeros(batch))


@dataclass(frozen=True)
class AuthorsScalingSupervisor:
    """The size-scaling rule as the first author's script runs it (module docstring, "The authors' supervisor").

    Memory: :class:`AuthorsScalingMemory`, carried by the engine; the
    supervisor never changes. Every member is handled at once along the
    batch axis.

    Attributes
    ----------
    field : ObstacleField
    beta : BetaSettings
        The β interaction whose r′ (or d′, see ``trigger_range``) defines "in range".
    params : BatchParams
        ε and κ per member, shape (B,).
    config : ScalingConfig
        With ``supervisor = "authors"``; reads ``trigger_fraction``,
        ``confirm_steps``, ``expand_factor``, ``shrink_factor``,
        ``trigger_range``, ``expand_hold_steps`` and ``shrink_hold_steps``.
    """

    field: ObstacleField
    beta: BetaSettings
    params: BatchParams
    config: ScalingConfig

    def start(self, state: State, formation: Formation) -> AuthorsScalingMemory | None:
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

    def update(
        self, t: float, state: State, formation: Formation, memory: AuthorsScalingMemory | None
    ) -> tuple[State, Formation, list[dict], AuthorsScalingMemory]:
        """Apply the last step's decision, then decide from this step's state.

        Parameters
        ----------
        t : float
            Time of the step, s.
        state : State
            Shape (B, N, D): the state this step's control sees.
        formation : Formation
            Fields of shape (B,).
        memory : AuthorsScalingMemory or None
            The previous step's memory; None (or ``t = 0``) starts afresh with
            the current d_L as the nominal one.

        Returns
        -------
        state : State
            Unchanged.
        formation : Formation
            With the d_L decided at the previous step.
        events : list of dict
            ``expand``, ``shrink`` and ``restore`` events acting from this
            step, by member.
        memory : AuthorsScalingMemory
            The memory for the next step.
        """
        cfg = self.config
        if t == 0.0 or memory is None:
            memory = AuthorsScalingMemory.fresh(formation.d_L)
        nominal_d, pending = memory.nominal, memory.pending

        # 1. The decision of the previous step acts now (eq. 8 follows d_L through Formation.spacing).
        apply = pending != _NO_CHANGE
        factor = np.where(pending == _EXPANDED, cfg.expand_factor, np.where(pending == _SHRUNK, cfg.shrink_factor, 1.0))
        mode = np.where(apply, pending, memory.mode)
        hold = np.where(pending == _EXPANDED, cfg.expand_hold_steps, np.where(pending == _SHRUNK, cfg.shrink_hold_steps, 0))
        steps_left = np.where(apply, hold, memory.steps_left)
        events = [
            {"time_s": float(t), "batch": int(member), "kind": ("restore", "expand", "shrink")[pending[member]],
             "d_L": float(nominal_d[member] * factor[member]), "decided_s": float(memory.decided[member])}
            | ({"n_in_range": int(memory.pending_n[member])} if pending[member] != _NOMINAL else {})
            for member in np.flatnonzero(apply)
        ]
        if apply.any():
            formation = formation.with_changes(d_L=np.where(apply, nominal_d * factor, formation.d_L))

        # 2. This step's decision, from the state this step's control uses; it acts from the next step.
        changed = mode != _NOMINAL
        steps_left = np.where(changed, steps_left - 1, 0)
        new_pending = np.where(changed & (steps_left <= 0), _NOMINAL, _NO_CHANGE)
        new_n = np.zeros_like(memory.pending_n)
        count_expand = np.zeros_like(memory.count_expand)
        count_shrink = np.zeros_like(memory.count_shrink)
        if not changed.all():
            near = agents_in_range(self.field, self.beta, self.params, cfg.trigger_range, state, formation) & state.alive[:, :, None]
            large = large_obstacles(self.field, nominal_d)[:, None, :]  # (B, 1, K)
            n_large = np.any(near & large, axis=2).sum(axis=1)
            n_side = np.any(near & ~large, axis=2).sum(axis=1)
            quota = cfg.trigger_fraction * formation.n_agents
            count_expand = np.where(~changed & (n_large >= quota), memory.count_expand + 1, 0)
            count_shrink = np.where(~changed & (n_side >= quota), memory.count_shrink + 1, 0)
            grow = count_expand >= cfg.confirm_steps
            shrink = (count_shrink >= cfg.confirm_steps) & ~grow
            new_pending = np.where(grow, _EXPANDED, np.where(shrink, _SHRUNK, new_pending))
            new_n = np.where(grow, n_large, np.where(shrink, n_side, 0))
            fired = grow | shrink
            count_expand = np.where(fired, 0, count_expand)
            count_shrink = np.where(fired, 0, count_shrink)
        decided = np.where(new_pending != _NO_CHANGE, float(t), memory.decided)
        new_memory = AuthorsScalingMemory(mode, steps_left, count_expand, count_shrink, nominal_d, new_pending, new_n, decided)
        return state, formation, events, new_memory
