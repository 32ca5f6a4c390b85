"""GA, canonical PSO and GWO find the known optima of standard test functions."""

from __future__ import annotations

import numpy as np
import pytest
from pymoo.core.problem import Problem
from pymoo.optimize import minimize

from flockform.optimize.algorithms import ALGORITHMS, PSO_ACCELERATION, PSO_INERTIA, make_algorithm
from flockform.optimize.gwo import GWO, gwo_step


class Benchmark(Problem):
    """A vectorised test function on a box ``[lo, hi]^n``."""

    def __init__(self, f, lo, hi, n=2):
        self.f = f
        super().__init__(n_var=n, n_obj=1, xl=np.full(n, float(lo)), xu=np.full(n, float(hi)))

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = self.f(X)[:, None]


def sphere(X):
    return (X**2).sum(axis=1)


def rastrigin(X):
    return 10.0 * X.shape[1] + (X**2 - 10.0 * np.cos(2.0 * np.pi * X)).sum(axis=1)


def rosenbrock(X):
    return (100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2).sum(axis=1)


# (function, box, known minimiser, tolerance on f, tolerance on x). Rastrigin's
# nearest local minima have f ≈ 0.995, so f < 0.5 means the global basin.
CASES = {
    "sphere": (sphere, (-5.0, 5.0), np.zeros(2), 1e-3, 0.05),
    "rastrigin": (rastrigin, (-5.12, 5.12), np.zeros(2), 0.5, 0.1),
    "rosenbrock": (rosenbrock, (-2.0, 2.0), np.ones(2), 0.05, 0.3),
}


@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_optimiser_finds_known_optimum(algorithm, case):
    f, (lo, hi), x_star, f_tol, x_tol = CASES[case]
    res = minimize(Benchmark(f, lo, hi), make_algorithm(algorithm, 20, 120), ("n_gen", 120), seed=3)
    assert res.F[0] < f_tol
    np.testing.assert_allclose(res.X, x_star, atol=x_tol)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_same_seed_same_result_other_seed_differs(algorithm):
    prob = Benchmark(rastrigin, -5.12, 5.12, n=3)
    runs = [minimize(prob, make_algorithm(algorithm, 10, 5), ("n_gen", 5), seed=s) for s in (1, 1, 2)]
    assert np.array_equal(runs[0].X, runs[1].X)
    assert not np.array_equal(runs[0].X, runs[2].X)


def test_pso_is_canonical_inertia_weight():
    pso = make_algorithm("pso", 10, 5)
    assert (pso.w, pso.c1, pso.c2) == (PSO_INERTIA, PSO_ACCELERATION, PSO_ACCELERATION)
    assert not pso.adaptive and not pso.pertube_best


def test_gwo_step_without_exploration_is_the_leaders_mean():
    # with a = 0, A = 0 and X(t+1) = (X_α + X_β + X_δ)/3 for every wolf (eqs. 3.6–3.7)
    leaders = np.array([[1.0, 2.0], [3.0, -1.0], [-2.0, 5.0]])
    X = np.random.default_rng(0).normal(size=(7, 2))
    out = gwo_step(X, leaders, 0.0, np.random.default_rng(1))
    np.testing.assert_allclose(out, np.broadcast_to(leaders.mean(axis=0), (7, 2)))


def test_gwo_step_range_follows_a():
    # |X'_l − X_l| = |A| D_l <= a·|C X_l − X| <= a (2|X_l| + |X|)
    leaders = np.zeros((3, 4))
    X = np.ones((50, 4))
    out = gwo_step(X, leaders, 0.5, np.random.default_rng(2))
    assert np.all(np.abs(out) <= 0.5 * 1.0 + 1e-12)


def test_gwo_keeps_the_best_three_so_far():
    prob = Benchmark(sphere, -5, 5, n=3)
    alg = GWO(pop_size=6)
    alg.setup(prob, termination=("n_gen", 4), seed=0)
    best = []
    while alg.has_next():
        alg.next()
        best.append(alg.opt[0].F[0])
        F = alg.leaders.get("F")[:, 0]
        assert np.all(np.diff(F) >= 0)
    assert all(b2 <= b1 for b1, b2 in zip(best, best[1:]))


def test_bad_algorithm_and_population_raise():
    with pytest.raises(ValueError, match="algorithm must be one of"):
        make_algorithm("de", 10, 5)
    with pytest.raises(ValueError, match="population must be >= 4"):
        make_algorithm("ga", 3, 5)
    with pytest.raises(ValueError, match="a-schedule"):
        GWO(pop_size=5).setup(Benchmark(sphere, -1, 1), termination=("n_evals", 50), seed=0)
