"""The multi-circle feature as a scenario extension (``[rings]`` table).

For a scenario with a ``[rings]`` table the extension

* plans the rings (:func:`flockform.rings.plan_rings`, first radius
  ``shape.d_L``, κ ``shape.kappa``);
* replaces the single-circle γ term by ``GammaTerm(action=…)`` with the eq. 10
  switching or the eq. 9 piecewise action (:mod:`flockform.terms.rings`);
* fixes the α spacing to the common d: ``Formation(fixed_spacing=d)``;
* adds a supervisor that records every switch of eq. 10 as an event;
* with ``rings.init = "annulus"`` replaces the N(0, σ²) start by the authors'
  alternative: exactly N_i agents drawn uniformly (by area) in an annulus
  around ring i centred on the leader's origin: ring i's basin between the
  cut-offs (default) or ``d_Li ± rings.annulus_half_width``;
* adds the ring metrics of :func:`flockform.metrics.rings.ring_metrics`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Sequence

import numpy as np

from ...formation import Formation
from ...params import BatchParams
from ...terms.backends import default_terms
from ...metrics.rings import ring_metrics
from ...rings import RingPlan
from ...state import State
from ...supervisors.rings import RingSwitchSupervisor
from ...terms.control import GammaTerm, StepContext
from ...terms.ring_actions import AuthorsPiecewiseAction, RankedRingAction, rank_rings
from ...terms.rings import PiecewiseAction, SwitchingAction
from ...trajectory import Trajectory
from ..extension import Extension, SimulationParts
from .rings_config import RingsConfig
from ...errors import InputError

if TYPE_CHECKING:
    from ..config import ScenarioConfig

__all__ = ["EXTENSION", "ring_plan", "ring_action", "ring_basins", "annulus_positions", "ring_jacobians", "RingsExtension"]


def ring_plan(cfg: ScenarioConfig) -> RingPlan:
    """The ring plan of a scenario with a ``[rings]`` table.

    Parameters
    ----------
    cfg : ScenarioConfig
        Has a ``[rings]`` table; d_L1 = ``shape.d_L``, κ = ``shape.kappa``.

    Returns
    -------
    RingPlan
    """
    if cfg.rings is None:
        raise InputError("the scenario has no [rings] table")
    return cfg.rings.plan(cfg.shape.d_L, cfg.shape.kappa)


def ring_action(cfg: ScenarioConfig, plan: RingPlan | None = None, initial: State | None = None) -> PiecewiseAction | AuthorsPiecewiseAction | RankedRingAction:
    """The leader action of ``rings.action``.

    ``switching`` (eq. 10, ts = ``rings.switch_steps × simulation.dt``, SW read
    as steps), ``piecewise`` (eq. 9), ``authors`` (:class:`AuthorsPiecewiseAction`)
    or ``ranked`` (:class:`RankedRingAction`, the robust mode). The first three
    use the cut-offs of ``rings.cutoffs``. ``rings.assignment = "initial"``
    needs the ``initial`` state: its distance ranks (leader at
    its start point) are the fixed targets.

    Parameters
    ----------
    cfg : ScenarioConfig
        Has a ``[rings]`` table.
    plan : RingPlan, optional
        Default: :func:`ring_plan` of ``cfg``.
    initial : State, optional
        The initial state, shape (B, N, 2); needed for ``rings.assignment = "initial"``.

    Returns
    -------
    PiecewiseAction or AuthorsPiecewiseAction or RankedRingAction
        Eq. 9, its eq. 10 subclass :class:`~flockform.terms.rings.SwitchingAction`,
        or the authors' or ranked variant.
    """
    plan = ring_plan(cfg) if plan is None else plan
    r = cfg.rings
    cutoffs = r.cutoff_radii(plan)
    if r.action == "ranked":
        fixed = None
        if r.assignment == "initial":
            if initial is None:
                raise InputError("rings.assignment = 'initial' needs the initial state")
            dist = np.linalg.norm(initial.q - np.asarray(cfg.leader.start_point(cfg.agents.dim), dtype=float), axis=-1)
            fixed = rank_rings(dist, initial.alive, plan.counts)
        return RankedRingAction(plan.radii, plan.counts, slope=r.slope, fixed=fixed)
    if r.action == "authors":
        return AuthorsPiecewiseAction(plan.radii, cutoffs, slope=r.slope)
    common = dict(radii=plan.radii, cutoffs=cutoffs, amplitudes=np.array(r.amplitudes), h_L=r.h_L, sigmoid=r.sigmoid)
    if r.action == "piecewise":
        return PiecewiseAction(**common)
    return SwitchingAction(**common, switch_time=r.switch_steps * cfg.simulation.dt)


def ring_jacobians(cfg: ScenarioConfig, h: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """``∂u/∂q`` and ``∂u/∂p`` of the α + γ terms of eq. 4 at the formed rings, by central differences.

    The rings are the plan's: N_i agents evenly spaced on the circle of radius
    d_Li around a leader at rest at the origin (ring i turned by 0.3 d_Li rad,
    so that no two rings line up), every agent at rest. With the ring action of
    ``rings.action`` (ranked: the targets are the rings the agents sit on) and
    the γ damping of ``model`` (split when ``model.c2_gamma_tangential`` is
    set), exactly as the runner builds them. The 4·N·D perturbed states are one
    batch. Feed the result to :func:`flockform.engine.stability.step_matrix`.

    Parameters
    ----------
    cfg : ScenarioConfig
        A scenario with a ``[rings]`` table.
    h : float
        Step of the central differences (default 1e-6).

    Returns
    -------
    jac_q, jac_p : ndarray, shape (N·D, N·D)
        N the planned total, D = 2.
    """
    plan = ring_plan(cfg)
    q0 = np.concatenate([
        np.c_[r * np.cos(2 * math.pi * np.arange(n) / n + 0.3 * r), r * np.sin(2 * math.pi * np.arange(n) / n + 0.3 * r)]
        for r, n in zip(plan.radii, plan.counts)
    ])
    n, dim = q0.shape
    m = n * dim
    eye = np.eye(m).reshape(m, n, dim)
    q = np.concatenate([q0 + h * eye, q0 - h * eye, np.broadcast_to(q0, (2 * m, n, dim))])
    p = np.concatenate([np.zeros((2 * m, n, dim)), h * eye, -h * eye])
    B = 4 * m
    ctx = StepContext(q=q, p=p, sensed=np.ones((B, n), dtype=bool), active=np.ones((B, n), dtype=bool), t=0.0,
                      q_r=np.zeros((B, dim)), p_r=np.zeros((B, dim)), params=BatchParams.from_params(cfg.controller_params, batch=B),
                      formation=Formation(d_L=np.full(B, plan.radii[0]), n_agents=np.full(B, plan.total), fixed_spacing=np.full(B, plan.spacing)))
    action = ring_action(cfg, plan)
    terms = [GammaTerm(action=action, tangential=t.tangential) if isinstance(t, GammaTerm) else t for t in default_terms("dense", cfg.model.options)]
    u = sum(term(ctx) for term in terms).reshape(B, m)
    return ((u[:m] - u[m : 2 * m]) / (2 * h)).T, ((u[2 * m : 3 * m] - u[3 * m :]) / (2 * h)).T


def ring_basins(plan: RingPlan, cutoffs: np.ndarray | None = None, last_outer: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Inner and outer edge of each ring's basin under eq. 9, shapes (n,), (n,).

    Ring i's basin runs from the previous cut-off r_L(i−1) (0 for ring 1) to
    its own cut-off r_Li; the last ring, which has no cut-off, gets the
    mirror image ``d_Ln ± (d_Ln − r_L(n−1))``. ``cutoffs`` (shape (n − 1,))
    replaces the plan's eq. 12 cut-offs, e.g. by the authors' ``d_Li + d_L1``;
    ``last_outer`` replaces the last ring's outer edge (the authors' rule
    gives ``d_Ln + d_L1``).

    Parameters
    ----------
    plan : RingPlan
        n rings.
    cutoffs : ndarray, shape (n − 1,), optional
        Replaces the plan's cut-offs.
    last_outer : float, optional
        Replaces the last ring's outer edge.

    Returns
    -------
    lo, hi : ndarray, shape (n,)
    """
    cut = plan.cutoffs if cutoffs is None else np.asarray(cutoffs, dtype=float)
    lo = np.concatenate([[0.0], cut])
    hi = np.concatenate([cut, [2.0 * plan.radii[-1] - cut[-1] if last_outer is None else float(last_outer)]])
    return lo, hi


#: Redraw rounds of the minimum-distance start before it gives up.
MAX_REDRAW_ROUNDS = 10_000


def annulus_positions(
    plan: RingPlan,
    half_width: float | None,
    origin: np.ndarray,
    rng: np.random.Generator,
    *,
    radius: str = "area",
    min_distance: float = 0.0,
    cutoffs: np.ndarray | None = None,
    last_outer: float | None = None,
) -> np.ndarray:
    """Exactly N_i start positions in an annulus around each ring (the authors' alternative start).

    Parameters
    ----------
    plan : RingPlan
    half_width : float or None
        The annulus is ``d_Li ± half_width`` (inner radius clipped at 0); with
        None it is the ring's basin (:func:`ring_basins` with ``cutoffs``).
    origin : ndarray, shape (2,)
    rng : numpy Generator
    radius : {"area", "uniform"}
        ``area``: uniform by area in the annulus; ``uniform``: the radius
        uniform between the annulus edges (the authors' script), which puts
        more agents per unit area near the inner edge.
    min_distance : float
        Smallest distance between any two start positions (the authors use
        4 m). Every agent that is closer than this to an agent of lower index
        is redrawn, all such agents at once, until none is.
    cutoffs : ndarray, shape (n − 1,), optional
        Cut-offs that bound the basins (default: the plan's eq. 12 ones).
    last_outer : float, optional
        Outer edge of the last ring's basin (:func:`ring_basins`).

    Returns
    -------
    ndarray, shape (N, 2)
        Ring 1's agents first, then ring 2's, and so on.

    Raises
    ------
    ValueError
        When the minimum distance cannot be met within
        :data:`MAX_REDRAW_ROUNDS` rounds (the annuli are too crowded).
    """
    if half_width is None:
        lo, hi = (np.repeat(edge, plan.counts) for edge in ring_basins(plan, cutoffs, last_outer))
    elif half_width > 0:
        ring_radius = np.repeat(plan.radii, plan.counts)
        lo, hi = np.maximum(ring_radius - half_width, 0.0), ring_radius + half_width
    else:
        raise InputError(f"half_width must be > 0; got {half_width!r}")
    if radius not in ("area", "uniform"):
        raise InputError(f"radius must be 'area' or 'uniform'; got {radius!r}")

    def draw(idx: np.ndarray) -> np.ndarray:
        rad = np.sqrt(rng.uniform(lo[idx] ** 2, hi[idx] ** 2)) if radius == "area" else rng.uniform(lo[idx], hi[idx])
        ang = rng.uniform(0.0, 2.0 * np.pi, size=rad.shape)
        return np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=-1)

    pos = draw(np.arange(lo.shape[0]))
    for _ in range(MAX_REDRAW_ROUNDS):
        if min_distance <= 0:
            break
        gap = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
        close = np.tril(gap < min_distance, k=-1).any(axis=1)  # closer than min_distance to an agent of lower index
        if not close.any():
            break
        pos[close] = draw(np.flatnonzero(close))
    else:
        raise InputError(f"rings.min_distance = {min_distance}: no start found after {MAX_REDRAW_ROUNDS} redraw rounds; lower it or widen the annuli")
    return np.asarray(origin, dtype=float) + pos


class RingsExtension(Extension):
    """Plugs the ``[rings]`` table into :func:`flockform.scenario.runner.run_scenario`."""

    table = "rings"
    model = RingsConfig

    def check(self, cfg: ScenarioConfig) -> None:
        """Plan the rings against ``[agents]`` and ``[shape]``; refuse obstacles and scaling (see :meth:`Extension.check`)."""
        if cfg.rings.init == "annulus" and cfg.initial.kind != "normal":
            raise InputError("initial.kind and rings.init = 'annulus' both set the start: keep one")
        cfg.rings.check(cfg.agents.n, cfg.agents.dim, cfg.shape.d_L, cfg.shape.kappa)
        if cfg.obstacles is not None or cfg.scaling is not None:
            raise InputError(
                "rings cannot be combined with obstacles or scaling yet: the obstacle checks and the "
                "scaling rule assume a single circle (drop the [obstacles]/[scaling] table or the [rings] table)"
            )

    def contribute(self, cfg: ScenarioConfig, seeds: Sequence[int], parts: SimulationParts, state: State) -> None:
        """Install the ring action, fix d, add the switch supervisor and the annulus start (module docstring)."""
        plan = ring_plan(cfg)
        if cfg.rings.init == "annulus":
            width = cfg.rings.annulus_half_width
            origin = np.array(cfg.leader.start_point(cfg.agents.dim))
            # child 2 of SeedSequence(seed): independent of the runner's initial-state and failure streams
            rngs = [np.random.default_rng(np.random.SeedSequence(int(s)).spawn(3)[2]) for s in seeds]
            cut = cfg.rings.cutoff_radii(plan)
            # the authors' cut-off rule d_Li + d_L1 also bounds the last ring's basin: d_Ln + d_L1
            last_outer = plan.radii[-1] + plan.radii[0] if cfg.rings.cutoffs == "authors" else None
            starts = [
                annulus_positions(plan, width, origin, r, radius=cfg.rings.annulus_radius, min_distance=cfg.rings.min_distance, cutoffs=cut, last_outer=last_outer)
                for r in rngs
            ]
            parts.initial = State.at_rest(np.stack(starts))
        action = ring_action(cfg, plan, state if parts.initial is None else parts.initial)
        if not any(isinstance(term, GammaTerm) for term in parts.terms):
            raise InputError("the rings extension needs a γ term to replace; none found")
        parts.terms = [GammaTerm(action=action, tangential=term.tangential) if isinstance(term, GammaTerm) else term for term in parts.terms]
        B = len(seeds)
        parts.formation = Formation(d_L=np.full(B, plan.radii[0]), n_agents=np.full(B, plan.total), fixed_spacing=np.full(B, plan.spacing))
        if isinstance(action, SwitchingAction):
            parts.supervisors.append(RingSwitchSupervisor(action, B))

    def metrics(self, cfg: ScenarioConfig, traj: Trajectory) -> list[dict]:
        """The ring metrics of :func:`flockform.metrics.rings.ring_metrics` per member."""
        r = cfg.rings
        return ring_metrics(traj, ring_plan(cfg), r.radius_tol, r.spacing_tol, r.settled_after_s, speed_tol=r.speed_tol, hold_s=r.hold_s)


#: The extension this module registers (:data:`flockform.scenario.features.FEATURES`).
EXTENSION = RingsExtension()
