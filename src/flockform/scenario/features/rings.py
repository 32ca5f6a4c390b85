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

from typing import TYPE_CHECKING, Sequence

import numpy as np

from ...formation import Formation
from ...metrics.rings import ring_metrics
from ...rings import RingPlan
from ...state import State
from ...supervisors.rings import RingSwitchSupervisor
from ...terms.control import GammaTerm
from ...terms.rings import PiecewiseAction, SwitchingAction
from ...trajectory import Trajectory
from ..extension import Extension, SimulationParts
from .rings_config import RingsConfig
from ...errors import InputError

if TYPE_CHECKING:
    from ..config import ScenarioConfig

__all__ = ["EXTENSION", "ring_plan", "ring_action", "ring_basins", "annulus_positions", "RingsExtension"]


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


def ring_action(cfg: ScenarioConfig, plan: RingPlan | None = None) -> PiecewiseAction:
    """The leader action of ``rings.action``; ts = ``rings.switch_steps × simulation.dt`` (reading 8, docs/readings.md).

    Parameters
    ----------
    cfg : ScenarioConfig
        Has a ``[rings]`` table.
    plan : RingPlan, optional
        Default: :func:`ring_plan` of ``cfg``.

    Returns
    -------
    PiecewiseAction
        Eq. 9, or its eq. 10 subclass :class:`~flockform.terms.rings.SwitchingAction`.
    """
    plan = ring_plan(cfg) if plan is None else plan
    r = cfg.rings
    common = dict(radii=plan.radii, cutoffs=plan.cutoffs, amplitudes=np.array(r.amplitudes), h_L=r.h_L, sigmoid=r.sigmoid)
    if r.action == "piecewise":
        return PiecewiseAction(**common)
    return SwitchingAction(**common, switch_time=r.switch_steps * cfg.simulation.dt)


def ring_basins(plan: RingPlan) -> tuple[np.ndarray, np.ndarray]:
    """Inner and outer edge of each ring's basin under eq. 9, shapes (n,), (n,).

    Ring i's basin runs from the previous cut-off r_L(i−1) (0 for ring 1) to
    its own cut-off r_Li; the last ring, which has no cut-off, gets the
    mirror image ``d_Ln ± (d_Ln − r_L(n−1))``.

    Parameters
    ----------
    plan : RingPlan
        n rings.

    Returns
    -------
    lo, hi : ndarray, shape (n,)
    """
    lo = np.concatenate([[0.0], plan.cutoffs])
    hi = np.concatenate([plan.cutoffs, [2.0 * plan.radii[-1] - plan.cutoffs[-1]]])
    return lo, hi


def annulus_positions(plan: RingPlan, half_width: float | None, origin: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Exactly N_i positions uniform by area in an annulus around each ring (the authors' alternative start).

    Parameters
    ----------
    plan : RingPlan
    half_width : float or None
        The annulus is ``d_Li ± half_width`` (inner radius clipped at 0); with
        None it is the ring's basin (:func:`ring_basins`).
    origin : ndarray, shape (2,)
    rng : numpy Generator

    Returns
    -------
    ndarray, shape (N, 2)
        Ring 1's agents first, then ring 2's, and so on.
    """
    if half_width is None:
        lo, hi = (np.repeat(edge, plan.counts) for edge in ring_basins(plan))
    elif half_width > 0:
        ring_radius = np.repeat(plan.radii, plan.counts)
        lo, hi = np.maximum(ring_radius - half_width, 0.0), ring_radius + half_width
    else:
        raise InputError(f"half_width must be > 0; got {half_width!r}")
    rad = np.sqrt(rng.uniform(lo**2, hi**2))
    ang = rng.uniform(0.0, 2.0 * np.pi, size=rad.shape)
    return np.asarray(origin, dtype=float) + np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=-1)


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
        action = ring_action(cfg, plan)
        if not any(isinstance(term, GammaTerm) for term in parts.terms):
            raise InputError("the rings extension needs a γ term to replace; none found")
        parts.terms = [GammaTerm(action=action) if isinstance(term, GammaTerm) else term for term in parts.terms]
        B = len(seeds)
        parts.formation = Formation(d_L=np.full(B, plan.radii[0]), n_agents=np.full(B, plan.total), fixed_spacing=np.full(B, plan.spacing))
        if isinstance(action, SwitchingAction):
            parts.supervisors.append(RingSwitchSupervisor(action, B))
        if cfg.rings.init == "annulus":
            width = cfg.rings.annulus_half_width
            origin = np.array(cfg.leader.start_point(cfg.agents.dim))
            # child 2 of SeedSequence(seed): independent of the runner's initial-state and failure streams
            rngs = [np.random.default_rng(np.random.SeedSequence(int(s)).spawn(3)[2]) for s in seeds]
            parts.initial = State.at_rest(np.stack([annulus_positions(plan, width, origin, r) for r in rngs]))

    def metrics(self, cfg: ScenarioConfig, traj: Trajectory) -> list[dict]:
        """The ring metrics of :func:`flockform.metrics.rings.ring_metrics` per member."""
        r = cfg.rings
        return ring_metrics(traj, ring_plan(cfg), r.radius_tol, r.spacing_tol, r.settled_after_s)


#: The extension this module registers (:data:`flockform.scenario.features.FEATURES`).
EXTENSION = RingsExtension()
