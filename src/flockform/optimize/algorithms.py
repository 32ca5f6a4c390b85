"""The three optimisers of Table 1 by name: GA and canonical PSO (pymoo), and GWO.

* ``ga`` — pymoo's real-coded genetic algorithm (tournament selection, SBX
  crossover, polynomial mutation, duplicate elimination; Mitchell 1998).
* ``pso`` — the canonical inertia-weight PSO of Shi & Eberhart (1998) with the
  constant coefficients of the SPSO standard (Bratton & Kennedy 2007):
  w = 0.7298, c1 = c2 = 1.49618, global-best topology, no parameter adaptation
  and no perturbation of the global best.
* ``gwo`` — :class:`flockform.optimize.gwo.GWO` (Mirjalili et al. 2014).

Each generation evaluates exactly ``pop_size`` candidates, so the paper's
"population 30, iteration 500" is the same budget for all three.
"""

from __future__ import annotations

from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.algorithms.soo.nonconvex.pso import PSO
from pymoo.core.algorithm import Algorithm

from .gwo import GWO
from ..errors import InputError

__all__ = ["ALGORITHMS", "make_algorithm", "PSO_INERTIA", "PSO_ACCELERATION"]

ALGORITHMS: tuple[str, ...] = ("ga", "pso", "gwo")

#: Inertia weight and acceleration coefficients of the canonical PSO (Bratton & Kennedy 2007).
PSO_INERTIA = 0.7298
PSO_ACCELERATION = 1.49618


def make_algorithm(name: str, pop_size: int, n_max_gen: int) -> Algorithm:
    """A fresh optimiser ``name`` with ``pop_size`` candidates per generation.

    Parameters
    ----------
    name : {"ga", "pso", "gwo"}
    pop_size : int
        Candidates evaluated per generation (>= 4).
    n_max_gen : int
        Planned number of generations (GWO's a-schedule).
    """
    if name not in ALGORITHMS:
        raise InputError(f"algorithm must be one of {ALGORITHMS}; got {name!r}")
    if pop_size < 4:
        raise InputError(f"population must be >= 4; got {pop_size}")
    if name == "ga":
        return GA(pop_size=pop_size, eliminate_duplicates=True)
    if name == "pso":
        return PSO(pop_size=pop_size, w=PSO_INERTIA, c1=PSO_ACCELERATION, c2=PSO_ACCELERATION, adaptive=False, pertube_best=False)
    return GWO(pop_size=pop_size, n_max_gen=n_max_gen)
