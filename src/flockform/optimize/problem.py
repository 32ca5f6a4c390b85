"""The optimisation problem of Sec. II-F: eq. 15 of a batched simulation, as a pymoo Problem.

One call of :meth:`FormationProblem.fitness` simulates the whole population —
``P`` candidates times ``K`` starts — as one batch of ``B = P·K`` members and
scores every member with eq. 15 (:func:`flockform.metrics.formation.fitness_eq15`).
"""

from __future__ import annotations

import time
from dataclasses import fields
from typing import Literal

import numpy as np
from pymoo.core.problem import Problem

from ..scenario.config import ScenarioConfig
from ..engine.reference import simulate
from ..metrics.formation import fitness_eq15, formed_mask
from ..params import BatchParams, ControllerParams
from ..scenario.runner import build_leader, initial_state
from ..state import State
from ..terms.backends import default_terms
from ..trajectory import Trajectory
from . import KERNELS
from .settings import OptimizeConfig
from ..errors import InputError

__all__ = ["Kernel", "KERNELS", "FormationProblem", "decode", "decode_batch", "resolve_kernel", "simulate_batch"]

Kernel = Literal[KERNELS]


def resolve_kernel(kernel: str) -> str:
    """``"numpy"`` or ``"fused"``: ``"auto"`` picks the compiled kernel when it is installed.

    Parameters
    ----------
    kernel : str
    """
    if kernel not in KERNELS:
        raise InputError(f"kernel must be one of {KERNELS}; got {kernel!r}")
    if kernel != "auto":
        return kernel
    try:
        from ..engine.fused import simulate_fused  # noqa: F401
    except ImportError:
        return "numpy"
    return "fused"


def decode(X: np.ndarray, names: list[str], base: ControllerParams) -> list[ControllerParams]:
    """Candidate rows to validated parameter objects.

    The ordered pairs of eq. 5 (``a <= b``, ``a_L <= b_L``) are searched as
    unordered pairs and decoded by sorting, so every point of the box is valid.

    Parameters
    ----------
    X : ndarray, shape (P, len(names))
    names : list of str
    base : ControllerParams
        Values of the parameters that are not free.

    Returns
    -------
    list of ControllerParams, length P
    """
    return [base.with_vector(row, names) for row in _sorted_pairs(X, names)]


def _sorted_pairs(X: np.ndarray, names: list[str]) -> np.ndarray:
    """A float copy of ``X`` (shape (P, len(names))) with each free pair of eq. 5 sorted: ``a <= b``, ``a_L <= b_L``.

    The pairs are free together (``OptimizeConfig``).
    """
    X = np.array(X, dtype=float, ndmin=2)
    col = {n: i for i, n in enumerate(names)}
    for first, second in (("a", "b"), ("a_L", "b_L")):
        if first in col:
            lo = np.minimum(X[:, col[first]], X[:, col[second]])
            hi = np.maximum(X[:, col[first]], X[:, col[second]])
            X[:, col[first]], X[:, col[second]] = lo, hi
    return X


def decode_batch(X: np.ndarray, names: list[str], base: ControllerParams, repeat: int = 1) -> BatchParams:
    """Candidate rows straight to :class:`BatchParams`, each row ``repeat`` times in a row.

    The same arrays as ``BatchParams.from_params`` of :func:`decode` (every
    row repeated), without a parameter object per row: the optimiser's loop
    decodes a population every generation. For rows inside a validated
    ``[optimize]`` box nothing is lost: the box lies inside each field's range
    and the pairs of eq. 5 are free together (``OptimizeConfig``) and sorted as
    in :func:`decode`. Rows outside the box must go through :func:`decode`
    (:meth:`FormationProblem.fitness` does so).

    Parameters
    ----------
    X : ndarray, shape (P, len(names))
    names : list of str
    base : ControllerParams
    repeat : int
        Copies of each row (the tuning starts of one candidate).

    Returns
    -------
    BatchParams
        Arrays of shape (P · repeat,).
    """
    X = _sorted_pairs(X, names)
    col = {n: i for i, n in enumerate(names)}
    flat = {**base.gains.model_dump(), **base.shape.model_dump()}
    values = {f.name: X[:, col[f.name]] if f.name in col else np.full(X.shape[0], float(flat[f.name])) for f in fields(BatchParams)}
    return BatchParams(**{name: np.repeat(v, repeat) for name, v in values.items()})


def simulate_batch(state: State, params: BatchParams, cfg: ScenarioConfig, *, record_every: int, kernel: str) -> Trajectory:
    """Simulate a batch of the single-circle α + γ law with the chosen kernel.

    ``kernel="numpy"`` is the engine :func:`flockform.engine.simulate` with the
    scenario's ``simulation.backend``; ``"fused"`` the compiled whole-run
    kernel, equal to the reference to round-off.

    Parameters
    ----------
    state : State
    params : BatchParams
    cfg : ScenarioConfig
    record_every : int
    kernel : str
    """
    sim = cfg.simulation
    leader = build_leader(cfg.leader, cfg.agents.dim)
    with np.errstate(all="ignore"):  # diverging candidates are penalised, not reported
        if resolve_kernel(kernel) == "fused":
            from ..engine.fused import simulate_fused

            return simulate_fused(
                state, params, leader, t_final=sim.t_final, dt=sim.dt, integrator=sim.integrator, record_every=record_every,
                law=cfg.model.options,
            )
        return simulate(
            state, params, leader, t_final=sim.t_final, dt=sim.dt, integrator=sim.integrator,
            terms=default_terms(sim.backend, cfg.model.options, batch=state.q.shape[0], n_agents=state.q.shape[1]),
            record_every=record_every,
            leader_feedforward=cfg.model.options.leader_feedforward,
            euler_lookahead=cfg.model.options.euler_lookahead,
        )


class FormationProblem(Problem):
    """Minimise eq. 15 over the free parameters of a scenario's ``[optimize]`` table.

    Parameters
    ----------
    cfg : ScenarioConfig
        A scenario with an ``optimize`` table (e.g. built-in ``optimize-1``).
    kernel : {"auto", "numpy", "fused"}
        Simulation kernel; ``auto`` uses the compiled one when available.

    Notes
    -----
    The tuning starts are the scenario's initial states for seeds
    ``cfg.seed + k``, ``k < starts`` (:func:`flockform.scenario.runner.initial_state`),
    so ``flockform run`` of the written snippet with seed ``cfg.seed``
    reproduces the reported fitness (single-start mode).
    """

    def __init__(self, cfg: ScenarioConfig, kernel: Kernel = "auto") -> None:
        if cfg.optimize is None:
            raise InputError(f"scenario {cfg.name!r} has no [optimize] table")
        opt: OptimizeConfig = cfg.optimize
        if cfg.failures.count or cfg.failures.events:
            raise InputError("optimisation scenarios must not have failures (Sec. II-F: single circle, all agents)")
        extra = [name for name in ("obstacles", "scaling", "rings") if getattr(cfg, name, None) is not None]
        if extra:
            raise InputError(f"optimisation covers the single-circle α + γ law only (Sec. II-F); remove the table(s) {extra}")
        self.cfg = cfg
        self.names = list(opt.free)
        self.kernel = resolve_kernel(kernel)
        self.tuning_seeds = [cfg.seed + k for k in range(opt.starts)]
        heldout = [opt.heldout_seed + k for k in range(opt.heldout)]
        if set(heldout) & set(self.tuning_seeds):
            raise InputError(f"optimize.heldout_seed={opt.heldout_seed} overlaps the tuning seeds {self.tuning_seeds}")
        self.heldout_seeds = heldout
        self._starts = initial_state(cfg, self.tuning_seeds)
        lo = np.array([opt.bounds[n][0] for n in self.names])
        hi = np.array([opt.bounds[n][1] for n in self.names])
        super().__init__(n_var=len(self.names), n_obj=1, xl=lo, xu=hi)

    @property
    def n_steps(self) -> int:
        """Steps per simulation, ``round(t_final / dt)``."""
        return int(round(self.cfg.simulation.t_final / self.cfg.simulation.dt))

    def warm_up(self) -> float:
        """Compile the kernels this problem's evaluations call, and return the seconds it took.

        Simulates the scenario's own parameters on the tuning starts, as one
        batch of the population's size (``population × starts`` members, so
        that a size-dependent backend choice is the evaluations' own), for two
        steps with the evaluations' kernel. numba compiles a kernel once per
        process and argument types, so the generations timed after this call
        no longer include the JIT compile, which :func:`flockform.optimize.run.run_optimization`
        records as ``compile_s`` instead of charging it to the first generation.

        Returns
        -------
        float
            Wall-clock seconds of the warm-up (the compile, or loading the
            kernels from the on-disk cache, plus two steps).
        """
        t0 = time.perf_counter()
        sim = self.cfg.simulation
        short = self.cfg.model_copy(update={"simulation": sim.model_copy(update={"t_final": 2 * sim.dt})})
        P = self.cfg.optimize.population
        params = BatchParams.from_params([self.cfg.controller_params] * (P * self._starts.batch_size))
        state = State.at_rest(np.tile(self._starts.q, (P, 1, 1)))
        record_every = 1 if self.cfg.optimize.fitness_window is not None else 2
        simulate_batch(state, params, short, record_every=record_every, kernel=self.kernel)
        return time.perf_counter() - t0

    def decode(self, X: np.ndarray) -> list[ControllerParams]:
        """Rows of ``X`` (shape (P, n_var)) as parameter objects; see :func:`decode`."""
        return decode(X, self.names, self.cfg.controller_params)

    def _scores(self, X: np.ndarray, start: State) -> np.ndarray:
        """Eq. 15 of every (candidate, start) pair, shape (P, K), for the rows of ``X`` (shape (P, n_var))."""
        X = np.array(X, dtype=float, ndmin=2)
        P, K = X.shape[0], start.batch_size
        if np.all((X >= self.xl) & (X <= self.xu)):
            params = decode_batch(X, self.names, self.cfg.controller_params, repeat=K)
        else:  # validated row by row: a point outside the box may be no valid parameter set
            params = BatchParams.from_params([c for c in self.decode(X) for _ in range(K)])
        state = State.at_rest(np.tile(start.q, (P, 1, 1)))
        opt = self.cfg.optimize
        record_every = 1 if opt.fitness_window is not None else max(self.n_steps, 1)
        traj = simulate_batch(state, params, self.cfg, record_every=record_every, kernel=self.kernel)
        with np.errstate(all="ignore"):
            cost = fitness_eq15(traj, window=opt.fitness_window, rule=opt.adjacency)
        cost = np.where(np.isfinite(cost), np.minimum(cost, opt.penalty), opt.penalty)
        return cost.reshape(P, K)

    def fitness(self, X: np.ndarray) -> np.ndarray:
        """Fitness of each candidate, shape (P,): eq. 15, averaged over the K tuning starts."""
        return self._scores(X, self._starts).mean(axis=1)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = self.fitness(X)[:, None]

    def heldout_report(self, x: np.ndarray) -> dict:
        """Success rate of one candidate (shape (n_var,)) on the held-out starts.

        Success means the polygon is formed at the final time
        (:func:`flockform.metrics.formation.formed_mask`: every radius within 2 % of d_L,
        every angular gap within 5 % of d).

        Returns
        -------
        dict
            ``seeds`` (first, count), ``success_rate``, ``fitness_median`` and
            ``fitness_max`` of eq. 15 over the held-out starts (None if none).
        """
        seeds = self.heldout_seeds
        if not seeds:
            return {"seeds": [], "success_rate": None, "fitness_median": None, "fitness_max": None}
        cand = self.decode(np.asarray(x)[None, :])
        params = BatchParams.from_params(cand[0], batch=len(seeds))
        traj = simulate_batch(initial_state(self.cfg, seeds), params, self.cfg, record_every=max(self.n_steps, 1), kernel=self.kernel)
        with np.errstate(all="ignore"):
            cost = fitness_eq15(traj, rule=self.cfg.optimize.adjacency)
            formed = formed_mask(traj)[-1] & np.isfinite(cost)
        cost = np.where(np.isfinite(cost), np.minimum(cost, self.cfg.optimize.penalty), self.cfg.optimize.penalty)
        return {
            "seeds": [seeds[0], len(seeds)],
            "success_rate": float(formed.mean()),
            "fitness_median": float(np.median(cost)),
            "fitness_max": float(np.max(cost)),
        }
