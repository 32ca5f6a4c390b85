"""Initial positions of the agents (``[agents] init``), one draw per batch member.

Each kind is a function ``draw(agents, rng) -> (N, D)`` in :data:`STARTS`, keyed
by the value of ``agents.init``; :func:`flockform.scenario.runner.initial_state` calls it
once per seed with that seed's own generator, so every batch member has its
own start and member ``b`` equals a single run of its seed. Velocities start at
zero. A new kind is one function and one entry here, plus its value in
:class:`flockform.scenario.config.AgentsConfig`.

Kinds (``c`` is ``agents.init_center``, the origin by default):

* ``normal`` — every coordinate ``~ N(c, init_std²)`` (the paper's starts);
* ``box`` — every coordinate uniform in ``[c − init_half_width, c + init_half_width]``;
* ``annulus`` — uniform over the area (2-D) or volume (3-D) between the circles
  (spheres) of radii ``init_radii = [inner, outer]`` around ``c``;
* ``lattice`` — a square (cubic) lattice of pitch ``init_spacing`` centred on
  ``c``, filled row by row, each point moved by ``N(0, init_jitter²)`` per
  coordinate (``init_jitter = 0`` gives the same lattice for every seed).
"""

from __future__ import annotations

import math
from typing import Callable, Protocol

import numpy as np

from ..errors import InputError

__all__ = ["STARTS", "START_KINDS", "draw_start", "normal_start", "box_start", "annulus_start", "lattice_start"]


class _Agents(Protocol):
    n: int
    dim: int
    init: str
    init_std: float
    init_half_width: float
    init_radii: tuple[float, float]
    init_spacing: float
    init_jitter: float
    init_center: list[float] | None


def _center(agents: _Agents) -> np.ndarray:
    return np.zeros(agents.dim) if agents.init_center is None else np.asarray(agents.init_center, dtype=float)


def normal_start(agents: _Agents, rng: np.random.Generator) -> np.ndarray:
    """``N(c, init_std²)`` per coordinate, shape (N, D).

    Parameters
    ----------
    agents : AgentsConfig
        The ``[agents]`` table: ``n``, ``dim`` and the start's keys (``init_center`` c, ``init_std``, ...).
    rng : numpy.random.Generator
        The batch member's generator.
    """
    return _center(agents) + rng.normal(0.0, agents.init_std, size=(agents.n, agents.dim))


def box_start(agents: _Agents, rng: np.random.Generator) -> np.ndarray:
    """Uniform in the cube ``c ± init_half_width``, shape (N, D).

    Parameters
    ----------
    agents : AgentsConfig
        The ``[agents]`` table: ``n``, ``dim`` and the start's keys (``init_center`` c, ``init_std``, ...).
    rng : numpy.random.Generator
        The batch member's generator.
    """
    w = agents.init_half_width
    return _center(agents) + rng.uniform(-w, w, size=(agents.n, agents.dim))


def annulus_start(agents: _Agents, rng: np.random.Generator) -> np.ndarray:
    """Uniform over the annulus (2-D) or spherical shell (3-D) ``inner ≤ ‖q − c‖ ≤ outer``, shape (N, D).

    The radius is drawn by inverting the shell's volume fraction,
    ``r = (U(inner^D, outer^D))^(1/D)``, and the direction uniformly on the
    circle (sphere) as a normalised Gaussian vector.

    Parameters
    ----------
    agents : AgentsConfig
        The ``[agents]`` table: ``n``, ``dim`` and the start's keys (``init_center`` c, ``init_std``, ...).
    rng : numpy.random.Generator
        The batch member's generator.
    """
    inner, outer = agents.init_radii
    D = agents.dim
    r = rng.uniform(inner**D, outer**D, size=agents.n) ** (1.0 / D)
    u = rng.normal(size=(agents.n, D))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return _center(agents) + r[:, None] * u


def lattice_start(agents: _Agents, rng: np.random.Generator) -> np.ndarray:
    """A square (cubic) lattice of pitch ``init_spacing`` centred on ``c``, plus ``N(0, init_jitter²)``; shape (N, D).

    ``k = ceil(N^(1/D))`` points per side; the first N points in row-major order,
    re-centred on ``c`` by their mean.

    Parameters
    ----------
    agents : AgentsConfig
        The ``[agents]`` table: ``n``, ``dim`` and the start's keys (``init_center`` c, ``init_std``, ...).
    rng : numpy.random.Generator
        The batch member's generator.
    """
    n, D = agents.n, agents.dim
    k = math.ceil(round(n ** (1.0 / D), 9))
    grid = np.stack(np.meshgrid(*[np.arange(k)] * D, indexing="ij"), axis=-1).reshape(-1, D)[:n].astype(float)
    grid = (grid - grid.mean(axis=0)) * agents.init_spacing
    jitter = rng.normal(0.0, agents.init_jitter, size=(n, D)) if agents.init_jitter > 0 else 0.0
    return _center(agents) + grid + jitter


#: ``agents.init`` → the function drawing one member's start.
STARTS: dict[str, Callable[[_Agents, np.random.Generator], np.ndarray]] = {
    "normal": normal_start,
    "box": box_start,
    "annulus": annulus_start,
    "lattice": lattice_start,
}

#: The values of ``agents.init``, in registry order.
START_KINDS: tuple[str, ...] = tuple(STARTS)


def draw_start(agents: _Agents, rng: np.random.Generator) -> np.ndarray:
    """One batch member's initial positions, shape (N, D), by ``agents.init``.

    Parameters
    ----------
    agents : AgentsConfig
        The ``[agents]`` table: ``n``, ``dim`` and the start's keys (``init_center`` c, ``init_std``, ...).
    rng : numpy.random.Generator
        The batch member's generator.
    """
    try:
        draw = STARTS[agents.init]
    except KeyError:
        raise InputError(f"agents.init must be one of {sorted(STARTS)}; got {agents.init!r}") from None
    return draw(agents, rng)
