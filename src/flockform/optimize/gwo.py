"""Grey Wolf Optimizer (Mirjalili, Mirjalili & Lewis 2014) as a pymoo algorithm.

Each generation, every wolf X moves towards the three best solutions found so
far, α, β and δ (eqs. 3.1–3.7 of Mirjalili et al. 2014):

    D_l = |C_l · X_l − X|,   X'_l = X_l − A_l · D_l,   l ∈ {α, β, δ}
    X(t+1) = (X'_α + X'_β + X'_δ) / 3

with ``A = 2a·r1 − a``, ``C = 2·r2``, ``r1, r2 ~ U(0, 1)`` drawn per wolf and
dimension, and ``a`` decreasing linearly from 2 to 0 over the run. Positions
outside the box are clipped to it, as in the authors' reference code. The whole
pack moves in one vectorised update; its evaluation is one batched call.
"""

from __future__ import annotations

import numpy as np
from pymoo.core.algorithm import Algorithm
from pymoo.core.initialization import Initialization
from pymoo.core.population import Population
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.termination.max_gen import MaximumGenerationTermination
from pymoo.util.display.single import SingleObjectiveOutput
from ..errors import InputError

__all__ = ["GWO", "gwo_step"]


def gwo_step(X: np.ndarray, leaders: np.ndarray, a: float, rng: np.random.Generator) -> np.ndarray:
    """One GWO position update (Mirjalili et al. 2014, eqs. 3.1–3.7).

    Parameters
    ----------
    X : ndarray, shape (P, n)
        Current wolves.
    leaders : ndarray, shape (3, n)
        α, β and δ.
    a : float
        Exploration coefficient, 2 → 0 over the run.
    rng : numpy.random.Generator

    Returns
    -------
    ndarray, shape (P, n)
    """
    P, n = X.shape
    r1 = rng.random((3, P, n))
    r2 = rng.random((3, P, n))
    A = 2.0 * a * r1 - a  # eq. 3.3
    C = 2.0 * r2  # eq. 3.4
    D = np.abs(C * leaders[:, None, :] - X[None])  # eq. 3.5
    return (leaders[:, None, :] - A * D).mean(axis=0)  # eqs. 3.6–3.7


class GWO(Algorithm):
    """Grey Wolf Optimizer for single-objective box-bounded problems.

    Parameters
    ----------
    pop_size : int
        Number of wolves (>= 3).
    n_max_gen : int, optional
        Length of the ``a`` schedule (2 → 0). By default the termination's
        maximum number of generations, which must then be given as
        ``("n_gen", G)``.
    sampling : pymoo Sampling
        Initial pack (uniform in the box by default).
    """

    def __init__(self, pop_size: int = 30, n_max_gen: int | None = None, sampling=FloatRandomSampling(), output=SingleObjectiveOutput(), **kwargs):
        super().__init__(output=output, **kwargs)
        if pop_size < 3:
            raise InputError(f"GWO needs pop_size >= 3 (α, β and δ); got {pop_size}")
        self.pop_size = int(pop_size)
        self.n_max_gen = n_max_gen
        self.initialization = Initialization(sampling)
        self.leaders: Population | None = None

    def _setup(self, problem, **kwargs):
        if self.n_max_gen is None:
            if not isinstance(self.termination, MaximumGenerationTermination):
                raise InputError("GWO needs n_max_gen or a termination ('n_gen', G) for its a-schedule")
            self.n_max_gen = int(self.termination.n_max_gen)

    def _initialize_infill(self):
        return self.initialization.do(self.problem, self.pop_size, algorithm=self, random_state=self.random_state)

    def _initialize_advance(self, infills=None, **kwargs):
        self._update_leaders(infills)

    def _update_leaders(self, wolves: Population) -> None:
        pool = wolves if self.leaders is None else Population.merge(self.leaders, wolves)
        F = pool.get("F")[:, 0]
        self.leaders = pool[np.argsort(F, kind="stable")[:3]]

    def _infill(self):
        # n_iter counts generations from 1 (the initial pack); a goes 2 → 0 (Mirjalili 2014, Sec. 3.3).
        a = 2.0 * (1.0 - (self.n_iter - 1) / max(self.n_max_gen - 1, 1))
        X = gwo_step(self.pop.get("X"), self.leaders.get("X"), a, self.random_state)
        X = np.clip(X, self.problem.xl, self.problem.xu)
        return Population.new(X=X)

    def _advance(self, infills=None, **kwargs):
        self.pop = infills
        self._update_leaders(infills)

    def _set_optimum(self):
        self.opt = self.leaders[:1]
