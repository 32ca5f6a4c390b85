"""Run a scenario configuration: build the model from config, simulate, measure."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
import warnings
from typing import Any, Callable, Sequence

import numpy as np

from .config import LeaderConfig, ScenarioConfig
from ..engine.reference import simulate
from ..errors import ConfigError, InputError
from ..supervisors.failures import FailureSchedule, random_failure_times
from ..formation import Formation
from .initial import build_initial_state, member_rngs
from ..leader import CirclePath, FigureEight, Reference, Sinusoid, Spline, Stationary, StationaryThenConstant, Waypoints
from ..metrics.formation import SettleTolerances, formed_mask, hold_mask, relative_speed_max, summarize
from ..params import BatchParams
from .builtin import resolve_config
from .extension import SimulationParts
from .features import EXTENSIONS
from .resources import MEMORY_BUDGET_BYTES, check_resources
from ..state import State
from ..terms.backends import default_terms
from ..trajectory import Trajectory
from ..errors import InputError

__all__ = ["ScenarioWarning", "PreparedRun", "prepare_scenario", "ScenarioResult", "build_leader", "initial_state", "failure_schedule", "run_scenario", "reformation_report"]


class ScenarioWarning(UserWarning):
    """A pre-run finding about a scenario that does not stop the run (see ``SimulationParts.warnings``)."""


def build_leader(cfg: LeaderConfig, dim: int | None = None) -> Reference:
    """The :class:`~flockform.leader.Reference` described by a leader table.

    ``dim`` (``agents.dim``) places a leader without ``origin`` at the origin of
    D-space; by default it is read from ``origin``, the points or ``velocity``.

    Parameters
    ----------
    cfg : LeaderConfig
        The ``[leader]`` table.
    dim : int, optional
        ``agents.dim``; default: the length of ``origin``, else of ``velocity``.

    Returns
    -------
    Reference
        Of dimension ``dim`` (the points' dimension for the path kinds).
    """
    if cfg.kind in ("waypoints", "spline", "csv"):
        times, points = np.array(cfg.times), np.array(cfg.points)
        if cfg.kind == "waypoints" or (cfg.kind == "csv" and cfg.interpolation == "linear"):
            return Waypoints(times, points)
        return Spline(times, points, bc=cfg.bc)
    if dim is None:
        dim = len(cfg.origin) if cfg.origin is not None else len(cfg.velocity)
    origin = np.array(cfg.start_point(dim))
    if cfg.kind == "stationary":
        return Stationary(origin)
    if cfg.kind == "stationary-then-constant":
        return StationaryThenConstant(origin, np.array(cfg.velocity), cfg.t0)
    if cfg.kind == "circle":
        return CirclePath(origin, cfg.t0, radius=cfg.radius, period=cfg.period)
    if cfg.kind == "sinusoid":
        return Sinusoid(origin, cfg.t0, velocity_after=np.array(cfg.velocity), amplitude=cfg.amplitude, period=cfg.period)
    return FigureEight(origin, cfg.t0, amplitude=cfg.amplitude, period=cfg.period)


def initial_state(cfg: ScenarioConfig, seeds: Sequence[int]) -> State:
    """The start of every seed, shape (len(seeds), N, D), by ``[initial] kind`` (:mod:`flockform.initial`).

    The default ``normal`` draws positions ~ N(0, init_std²) per coordinate with
    zero velocities. Each seed gets its own ``SeedSequence(seed)``, split into
    an initial-state and a failure stream; so a scenario's seed maps to a start
    differently from :meth:`flockform.State.random_normal` (which spawns one
    child per batch member from a single seed).

    Parameters
    ----------
    cfg : ScenarioConfig
    seeds : sequence of int
        One seed per batch member, length B.

    Returns
    -------
    State
        Shape (B, N, D) with N = ``agents.n``, D = ``agents.dim``.

    Raises
    ------
    ConfigError
        A start file that cannot be read, or a start of the wrong shape.
    """
    try:
        return build_initial_state(cfg, seeds)
    except ValueError as err:
        raise ConfigError(str(err)) from None


def failure_schedule(cfg: ScenarioConfig, seeds: Sequence[int]) -> FailureSchedule:
    """The failure schedule of every seed (random draws or the listed events).

    Parameters
    ----------
    cfg : ScenarioConfig
    seeds : sequence of int
        One seed per batch member, length B.

    Returns
    -------
    FailureSchedule
        Failure times of shape (B, N).
    """
    f = cfg.failures
    n = cfg.agents.n
    timing = cfg.model.options.failure_timing
    if f.events:
        return replace(FailureSchedule.from_events(f.events, len(seeds), n, f.detection_delay, f.mode), timing=timing)
    rngs = member_rngs(seeds)
    ft = np.stack([random_failure_times(n, f.count, f.window, r_fail, f.min_separation) for _, r_fail in rngs])
    return FailureSchedule(ft, f.detection_delay, f.mode, timing)


@dataclass(frozen=True)
class ScenarioResult:
    """A finished scenario run.

    Attributes
    ----------
    config : ScenarioConfig
        The fully resolved configuration.
    seeds : list of int
        Seed of each batch member.
    trajectory : Trajectory
    metrics : list of dict
        Headline metrics per batch member (see :func:`flockform.metrics.formation.summarize`).
    warnings : list of str
        Pre-run warnings of the extensions (also issued with :func:`warnings.warn`).
    """

    config: ScenarioConfig
    seeds: list[int]
    trajectory: Trajectory
    metrics: list[dict]
    warnings: list[str] = field(default_factory=list)


def reformation_report(traj: Trajectory, member: int = 0, tol: SettleTolerances = SettleTolerances()) -> list[dict]:
    """Whether the polygon re-forms after each change of N (Assumption 3).

    For the initial formation and after each failure detection, reports the
    N in force, the eq. 8 spacing, the first time the formation is formed
    (:func:`~flockform.metrics.formation.formed_mask`) before N changes again, and
    whether it settles in that phase: formed and at rest relative to the
    leader (speed <= ``tol.speed_tol · d_L`` per second) at every frame of a
    ``tol.hold_s`` window that lies inside the phase.

    Parameters
    ----------
    traj : Trajectory
    member : int, optional
        Batch member index (default 0).
    tol : SettleTolerances, optional
        Tolerances of each phase's ``settled`` (default:
        :class:`~flockform.metrics.formation.SettleTolerances` ()).

    Returns
    -------
    list of dict
        One entry per phase with keys ``n_agents``, ``spacing``, ``start_s``,
        ``end_s``, ``formed``, ``time_to_form_s``, ``settled`` and
        ``time_to_settle_s`` (times from the phase start; the settle time is
        the start of the first held window).
    """
    if traj.batch_size > 1:  # the metrics below read every member: read only this one
        traj, member = traj.member(member), 0
    n = traj.n_agents[:, member]
    formed = formed_mask(traj, tol.radius_tol, tol.spacing_tol)[:, member]
    still = formed & (relative_speed_max(traj)[:, member] <= tol.speed_tol * traj.d_L[:, member])
    change = np.flatnonzero(np.diff(n) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(n)]])
    out = []
    for s, e in zip(starts, ends):
        hit = np.flatnonzero(formed[s:e])
        held = np.flatnonzero(hold_mask(still[s:e], traj.t[s:e], tol.hold_s))
        if held.size:
            k = s + held[0]
            while k > s and still[k - 1]:
                k -= 1
        out.append(
            {
                "n_agents": int(n[s]),
                "spacing": float(traj.spacing[s, member]),
                "start_s": float(traj.t[s]),
                "end_s": float(traj.t[e - 1]),
                "formed": bool(hit.size),
                "time_to_form_s": float(traj.t[s + hit[0]] - traj.t[s]) if hit.size else None,
                "settled": bool(held.size),
                "time_to_settle_s": float(traj.t[k] - traj.t[s]) if held.size else None,
            }
        )
    return out


@dataclass
class PreparedRun:
    """A scenario built and ready to simulate (what :func:`run_scenario` integrates).

    Attributes
    ----------
    config : ScenarioConfig
    seeds : list of int
    params : BatchParams
        Fields of shape (B,).
    initial : State
        Shape (B, N, D).
    parts : SimulationParts
        After every applicable extension has contributed.
    extensions : list of Extension
        The extensions that apply to ``config``.
    """

    config: ScenarioConfig
    seeds: list[int]
    params: BatchParams
    initial: State
    parts: SimulationParts
    extensions: list

    def simulate(self, supervisors: Sequence = (), record_every: int | None = None, progress: Callable[[int, int], None] | None = None) -> Trajectory:
        """Integrate the run; ``supervisors`` are appended to the extensions' (e.g. monitors)."""
        cfg, sim = self.config, self.config.simulation
        return simulate(
            self.initial,
            self.params,
            build_leader(cfg.leader, cfg.agents.dim),
            t_final=sim.t_final,
            dt=sim.dt,
            integrator=sim.integrator,
            formation=self.parts.formation,
            failures=failure_schedule(cfg, self.seeds),
            supervisors=[*self.parts.supervisors, *supervisors],
            terms=self.parts.terms,
            filters=self.parts.filters,
            record_every=sim.record_every if record_every is None else record_every,
            progress=progress,
            leader_feedforward=cfg.model.options.leader_feedforward,
            euler_lookahead=cfg.model.options.euler_lookahead,
        )


def prepare_scenario(cfg: ScenarioConfig, seeds: Sequence[int]) -> PreparedRun:
    """Build the parameters, initial state and simulation parts of ``cfg`` for ``seeds`` (no simulation).

    Raises :class:`~flockform.errors.ConfigError` where an extension rejects
    the configuration (e.g. a start inside an obstacle).

    Parameters
    ----------
    cfg : ScenarioConfig
        The validated scenario.
    seeds : sequence of int
        One seed per batch member, >= 0, at least one.
    """
    seeds = [int(s) for s in seeds]
    if not seeds or any(s < 0 for s in seeds):
        raise InputError(f"seeds must be a non-empty list of integers >= 0; got {seeds}")
    B = len(seeds)
    params = BatchParams.from_params(cfg.controller_params, batch=B)
    state = initial_state(cfg, seeds)
    parts = SimulationParts(
        terms=list(default_terms(cfg.simulation.backend, cfg.model.options, batch=B, n_agents=cfg.agents.n)),
        supervisors=[],
        formation=Formation.uniform(B, cfg.shape.d_L, cfg.agents.n),
        leader=build_leader(cfg.leader, cfg.agents.dim),
    )
    active = [ext for ext in EXTENSIONS.values() if ext.applies(cfg)]
    for ext in active:
        ext.contribute(cfg, seeds, parts, state)
    return PreparedRun(cfg, seeds, params, state if parts.initial is None else parts.initial, parts, active)


def run_scenario(
    scenario: str | Path | ScenarioConfig,
    seeds: Sequence[int] | None = None,
    overrides: dict[str, Any] | None = None,
    progress: Callable[[int, int], None] | None = None,
    memory_budget: int | None = MEMORY_BUDGET_BYTES,
) -> ScenarioResult:
    """Run a built-in scenario (by name), a TOML file or a config, for one or several seeds.

    Every seed is one batch member; all members are simulated together in one
    call, and member ``b`` equals a run with ``seeds=[seeds[b]]`` bit for bit.

    Parameters
    ----------
    scenario : str, Path or ScenarioConfig
    seeds : sequence of int, optional
        Default: the config's ``seed``.
    overrides : dict, optional
        Dotted keys to override, e.g. ``{"gains.c1_alpha": 7.0}``.
    progress : callable, optional
        ``progress(step, n_steps)``.
    memory_budget : int or None
        Bytes; a run whose estimate exceeds it raises
        :class:`~flockform.errors.ResourceLimitError` before simulating
        (:func:`flockform.scenario.resources.check_resources`). None: no check.

    Returns
    -------
    ScenarioResult
        A member whose state blew up has ``metrics[b]["status"] == "diverged"``
        (see :func:`flockform.engine.simulate`).
    """
    cfg = resolve_config(scenario, overrides)
    seeds = [cfg.seed] if seeds is None else [int(s) for s in seeds]
    if not seeds or any(s < 0 for s in seeds):
        raise InputError(f"seeds must be a non-empty list of integers >= 0; got {seeds}")
    B = len(seeds)
    if memory_budget is not None:
        check_resources(cfg, len(seeds), memory_budget)
    prepared = prepare_scenario(cfg, seeds)
    for message in prepared.parts.warnings:
        warnings.warn(message, ScenarioWarning, stacklevel=2)
    traj = prepared.simulate(progress=progress)
    parts, active = prepared.parts, prepared.extensions
    metrics = [s.to_dict() | {"seed": seed} for s, seed in zip(summarize(traj), seeds)]
    for ext in active:
        for m, extra in zip(metrics, ext.metrics(cfg, traj)):
            m.update(extra)
    return ScenarioResult(config=cfg, seeds=seeds, trajectory=traj, metrics=metrics, warnings=list(parts.warnings))
