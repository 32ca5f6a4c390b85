"""Memory bounds checked before a run starts (``docs/cli.md``, "Resource limits").

Two estimates, both in bytes of float64 arrays:

* the dense pair backend holds, at every step, a ``(B, N, N, D)`` difference
  array and about eight ``(B, N, N)`` temporaries (squared distance, σ-norm,
  bump, φ, the two coefficients, the mask, a product):
  ``8 · B · N² · (D + 8)``;
* the metrics compare all pairs of a frame (eq. 15's shortest rule, the
  closest pair), on every backend: ``8 · B · N² · (D + 4)`` bytes below 256
  agents, and about ``8 · B · N · (D + 40)`` bytes from there on, where they
  use a k-d tree per frame (:func:`metrics_bytes`);
* the recorded trajectory keeps ``q`` and ``p`` (float64) and ``alive`` (one
  byte) for ``T`` frames, plus three float64 per frame and member:
  ``T · B · (N · (16 D + 1) + 24)``, with ``T = n_steps // record_every + 2``.

A run whose estimate exceeds the budget (:data:`MEMORY_BUDGET_BYTES`, 4 GiB,
or the ``budget`` argument) is refused with :class:`~flockform.errors.ResourceLimitError`
before anything is written; the message gives the bound.
"""

from __future__ import annotations

import math

from ..errors import ResourceLimitError

__all__ = ["MEMORY_BUDGET_BYTES", "dense_step_bytes", "metrics_bytes", "trajectory_bytes", "check_resources"]

#: Default memory budget of one run: 4 GiB.
MEMORY_BUDGET_BYTES: int = 4 * 2**30


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def dense_step_bytes(batch: int, n: int, dim: int) -> int:
    """Working memory of one dense-backend step, ``8 · B · N² · (D + 8)`` bytes.

    Parameters
    ----------
    batch : int
    n : int
    dim : int
    """
    return 8 * int(batch) * int(n) ** 2 * (int(dim) + 8)


def metrics_bytes(batch: int, n: int, dim: int) -> int:
    """Working memory of the frame metrics.

    ``8 · B · N² · (D + 4)`` bytes for their pair arrays below
    :data:`flockform.metrics.formation.TREE_MIN_N` agents; from there on the
    pair metrics use a k-d tree per frame (the tree, the k-nearest-neighbour
    arrays, the pairs within the bound δ): about ``8 · B · N · (D + 40)`` bytes.

    Parameters
    ----------
    batch : int
        B, the batch members.
    n : int
        N, the agents.
    dim : int
        D, the space dimension.

    Returns
    -------
    int
        Bytes.
    """
    from ..metrics.formation import TREE_MIN_N

    if int(n) >= TREE_MIN_N:
        return 8 * int(batch) * int(n) * (int(dim) + 40)
    return 8 * int(batch) * int(n) ** 2 * (int(dim) + 4)


def trajectory_bytes(frames: int, batch: int, n: int, dim: int) -> int:
    """Memory of a recorded trajectory, ``T · B · (N · (16 D + 1) + 24)`` bytes.

    Parameters
    ----------
    frames : int
    batch : int
    n : int
    dim : int
    """
    return int(frames) * int(batch) * (int(n) * (16 * int(dim) + 1) + 24)


def check_resources(cfg, n_seeds: int, budget: int = MEMORY_BUDGET_BYTES) -> None:
    """Refuse a run of ``cfg`` with ``n_seeds`` members whose memory would exceed ``budget``.

    Parameters
    ----------
    cfg : ScenarioConfig
    n_seeds : int
        Batch size B (one member per seed).
    budget : int
        Bytes.

    Raises
    ------
    ResourceLimitError
        Naming the estimate, the budget and the largest N (dense backend) or
        number of seeds that fits.
    """
    sim, n, dim = cfg.simulation, cfg.agents.n, cfg.agents.dim
    limit = f"the {_gib(budget)} memory budget"
    from ..terms.backends import resolve_backend  # "auto" is dense only for small N (and B·N²)

    dense = resolve_backend(sim.backend, int(n_seeds), n) == "dense"
    if dense and dense_step_bytes(1, n, dim) > budget:
        n_max = math.isqrt(budget // (8 * (dim + 8)))
        raise ResourceLimitError(
            f"agents.n = {n} on simulation.backend = \"dense\" needs about {_gib(dense_step_bytes(1, n, dim))} "
            f"per step for its (N, N) pair arrays, above {limit}; dense fits at most agents.n = {n_max}: "
            f"use simulation.backend = \"kdtree\" or \"numba\" (neighbour pairs only, no N x N arrays)"
        )
    if metrics_bytes(1, n, dim) > budget:
        n_max = math.isqrt(budget // (8 * (dim + 4)))
        raise ResourceLimitError(
            f"agents.n = {n} needs about {_gib(metrics_bytes(1, n, dim))} for the metrics, which compare all N x N "
            f"pairs of a frame (eq. 15's shortest rule, the closest pair) on every backend, above {limit}; "
            f"at most agents.n = {n_max} fits"
        )
    frames = int(round(sim.t_final / sim.dt)) // sim.record_every + 2
    per_seed = trajectory_bytes(frames, 1, n, dim) + (dense_step_bytes(1, n, dim) if dense else metrics_bytes(1, n, dim))
    if per_seed > budget:
        raise ResourceLimitError(
            f"one seed of agents.n = {n} needs about {_gib(per_seed)} ({frames} recorded frames"
            f"{' plus the dense pair arrays' if dense else ' plus the pair metrics'}), above {limit}: "
            "lower agents.n, raise simulation.record_every"
            + (" or use simulation.backend = \"kdtree\" or \"numba\"" if dense else "")
        )
    if n_seeds * per_seed > budget:
        raise ResourceLimitError(
            f"{n_seeds} seeds need about {_gib(n_seeds * per_seed)} ({frames} recorded frames of {n} agents"
            f"{' plus the dense pair arrays' if dense else ''}), above {limit}: at most {budget // per_seed} seeds fit; "
            "run fewer seeds at once or raise simulation.record_every"
        )
