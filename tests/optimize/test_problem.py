"""The optimisation problem: settings validation, decoding, batched eq. 15, kernels, robust mode."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest
from pydantic import ValidationError

from flockform.scenario.config import ConfigError, parse_config
from flockform.metrics.formation import fitness_eq15
from flockform.optimize.problem import FormationProblem, decode, decode_batch
from flockform.params import BatchParams, ControllerParams
from flockform.scenario.runner import run_scenario
from flockform.scenario.builtin import get_config, scenario_data

GAINS = ["c1_alpha", "c2_alpha", "c1_gamma", "c2_gamma"]
SMALL = {"agents.n": 6, "simulation.t_final": 8.0, "optimize.heldout": 4}
PAPER_GAINS = np.array([8.1, 2.3, 6.5, 8.0])  # Sec. III-B


def small(number: int = 4, **extra):
    return get_config(f"optimize-{number}", SMALL | extra)


@pytest.mark.parametrize("number, n_free", [(1, 11), (2, 7), (3, 8), (4, 4)])
def test_builtin_scenarios_match_the_papers_optimisation_setup(number, n_free):
    cfg = get_config(f"optimize-{number}")
    opt = cfg.optimize
    assert len(opt.free) == n_free
    assert (cfg.agents.n, cfg.simulation.t_final, cfg.shape.d_L, cfg.agents.init_std) == (31, 50.0, 5.0, 10.0)
    assert (opt.population, opt.iterations) == (30, 500)
    fixed = {k: v for k, v in {**cfg.gains.model_dump(), **cfg.shape.model_dump()}.items() if k not in opt.free}
    if number == 2:
        assert {k: fixed[k] for k in ("a", "b", "a_L", "b_L")} == {"a": 5.0, "b": 5.0, "a_L": 3.0, "b_L": 3.0}
    if number == 3:
        assert {k: fixed[k] for k in ("eps", "h", "eps_L")} == {"eps": 0.1, "h": 0.2, "eps_L": 0.1}
    assert set(GAINS) <= set(opt.free)
    # d = 2 sin(π/31) d_L = 1.0117 (eq. 8, Sec. III-A)
    assert np.isclose(2 * np.sin(np.pi / 31) * cfg.shape.d_L, 1.0117, atol=5e-5)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"free": ["c1_alpha", "nope"]}, "unknown parameter"),
        ({"bounds": {"c1_alpha": [0.1, 10.0]}}, "missing"),
        ({"bounds": {"c1_alpha": [5.0, 1.0], "c2_alpha": [0.1, 1], "c1_gamma": [0.1, 1], "c2_gamma": [0.1, 1]}}, "0 < low < high"),
        ({"free": ["c1_alpha", "a"], "bounds": {"c1_alpha": [0.1, 1.0], "a": [1.0, 2.0]}}, "free together"),
        ({"free": ["eps"], "bounds": {"eps": [0.1, 1.5]}}, "high < 1"),
        ({"population": 2}, "population"),
    ],
)
def test_bad_optimize_table_is_rejected_naming_the_field(change, message):
    data = scenario_data("optimize-4")
    data["optimize"] = data["optimize"] | change
    with pytest.raises(ConfigError, match=message) as err:
        parse_config(data)
    assert "optimize" in str(err.value)


def test_decode_sorts_ordered_pairs_and_keeps_fixed_values():
    names = ["c1_alpha", "a", "b", "a_L", "b_L"]
    X = np.array([[1.0, 7.0, 2.0, 1.0, 4.0], [2.0, 3.0, 3.5, 6.0, 0.5]])
    base = ControllerParams()
    out = decode(X, names, base)
    assert [(p.shape.a, p.shape.b, p.shape.a_L, p.shape.b_L) for p in out] == [(2.0, 7.0, 1.0, 4.0), (3.0, 3.5, 0.5, 6.0)]
    assert out[1].gains.c1_alpha == 2.0 and out[1].gains.c2_gamma == base.gains.c2_gamma
    assert X[0, 1] == 7.0  # the input is not modified


def test_population_fitness_equals_each_candidate_alone():
    prob = FormationProblem(small(), kernel="numpy")
    X = np.random.default_rng(0).uniform(prob.xl, prob.xu, size=(5, 4))
    together = prob.fitness(X)
    alone = np.array([prob.fitness(x[None]) [0] for x in X])
    np.testing.assert_array_equal(together, alone)
    assert together.shape == (5,) and np.all(together > 0)


@pytest.mark.parametrize("window, rule", [(None, "shortest"), (None, "angular"), ((6.0, 8.0), "shortest")])
def test_fitness_is_eq15_of_the_scenario_run_with_the_candidate(window, rule):
    cfg = small(**{"optimize.fitness_window": window, "optimize.adjacency": rule})
    prob = FormationProblem(cfg, kernel="numpy")
    X = np.array([PAPER_GAINS, [1.0, 0.5, 2.0, 1.5]])
    expected = []
    for x in X:
        res = run_scenario(cfg, seeds=[cfg.seed], overrides=dict(zip((f"gains.{n}" for n in GAINS), x)))
        expected.append(fitness_eq15(res.trajectory, window=window, rule=rule)[0])
    np.testing.assert_allclose(prob.fitness(X), expected, rtol=1e-12)


def test_diverging_candidate_gets_the_penalty():
    cfg = small(**{"optimize.bounds.c2_gamma": [0.1, 50.0]})
    prob = FormationProblem(cfg, kernel="numpy")
    # c2γ·dt = 4.5 > 2: the velocity damping of the γ term is unstable under explicit Euler
    f = prob.fitness(np.array([[1.0, 1.0, 1.0, 45.0], list(PAPER_GAINS)]))
    assert f[0] == cfg.optimize.penalty  # grown past the penalty (or overflowed): capped
    assert f[1] < 100


def test_robust_mode_averages_the_single_start_costs():
    robust = FormationProblem(small(**{"optimize.starts": 3}), kernel="numpy")
    assert robust.tuning_seeds == [0, 1, 2]
    X = np.array([PAPER_GAINS, [3.0, 1.0, 2.0, 4.0]])
    singles = np.stack([FormationProblem(small(seed=s), kernel="numpy").fitness(X) for s in (0, 1, 2)])
    np.testing.assert_allclose(robust.fitness(X), singles.mean(axis=0), rtol=1e-12)


def test_heldout_report_uses_unseen_seeds():
    cfg = small(**{"simulation.t_final": 40.0, "simulation.integrator": "semi-implicit"})
    prob = FormationProblem(cfg, kernel="numpy")
    rep = prob.heldout_report(PAPER_GAINS)
    seeds = list(range(1_000_000, 1_000_004))
    assert rep["seeds"] == [seeds[0], len(seeds)]
    assert not set(seeds) & set(prob.tuning_seeds)
    res = run_scenario(cfg, seeds=seeds, overrides=dict(zip((f"gains.{n}" for n in GAINS), PAPER_GAINS)))
    assert rep["success_rate"] == np.mean([m["formed"] for m in res.metrics])
    assert rep["fitness_median"] == pytest.approx(np.median([m["fitness_eq15"] for m in res.metrics]), rel=1e-12)
    with pytest.raises(ValueError, match="overlaps the tuning seeds"):
        FormationProblem(small(**{"optimize.heldout_seed": 0}))


@pytest.mark.parametrize("number, integrator, t_final", [(4, "semi-implicit", 20.0), (1, "euler", 5.0)])
def test_fused_kernel_gives_the_numpy_fitness(number, integrator, t_final):
    cfg = get_config(f"optimize-{number}", {"agents.n": 8, "simulation.t_final": t_final, "simulation.integrator": integrator})
    numpy_p = FormationProblem(cfg, kernel="numpy")
    fused_p = FormationProblem(cfg, kernel="fused")
    assert fused_p.kernel == "fused"
    # candidates around the Sec. III-B values. Longer explicit-Euler runs chatter
    # chaotically (docs/optimization.md), so round-off differences grow there.
    rng = np.random.default_rng(4)
    base = numpy_p.cfg.controller_params.to_vector(numpy_p.names)
    X = base * rng.uniform(0.8, 1.2, size=(4, base.size))
    np.testing.assert_allclose(fused_p.fitness(X), numpy_p.fitness(X), rtol=0, atol=1e-10)


def test_problem_needs_an_optimize_table_and_no_failures():
    with pytest.raises(ValueError, match="no \\[optimize\\] table"):
        FormationProblem(get_config("polygon-failures"))
    with pytest.raises(ValueError, match="must not have failures"):
        FormationProblem(small(**{"failures.count": 1}))
    with pytest.raises(ValueError, match="single-circle"):
        FormationProblem(small(obstacles=get_config("obstacles-stationary-leader").model_dump(mode="json")["obstacles"]))
    with pytest.raises(ValueError, match="kernel must be one of"):
        FormationProblem(small(), kernel="cuda")


#: Run in a fresh process: counts the compiled signatures of every numba kernel
#: after the warm-up and after a timed-path evaluation, per kernel.
_WARM_UP_PROBE = """
import json, sys
import numpy as np
from numba.core.registry import CPUDispatcher
from flockform import jitcache
from flockform.optimize.problem import FormationProblem
from flockform.scenario.builtin import get_config
import flockform.engine.fused, flockform.terms.cells, flockform.terms.kernels, flockform.terms.alpha_numba

modules = [flockform.engine.fused, flockform.terms.cells, flockform.terms.kernels, flockform.terms.alpha_numba]
def signatures():
    return sorted(f"{m.__name__}.{n}:{s}" for m in modules for n, d in vars(m).items() if isinstance(d, CPUDispatcher) for s in d.signatures)
out = {"before": signatures()}
cfg = get_config("optimize-4", {"agents.n": 6, "simulation.t_final": 3.0, "optimize.population": 5, "optimize.starts": 2, "simulation.backend": "numba"})
for kernel in ("fused", "numpy"):
    problem = FormationProblem(cfg, kernel=kernel)
    problem.warm_up()
    out[kernel + "_warm"] = signatures()
    rng = np.random.default_rng(0)
    X = problem.xl + (problem.xu - problem.xl) * rng.random((5, problem.n_var))
    problem.fitness(X)
    out[kernel + "_evaluated"] = signatures()
print(json.dumps(out))
"""


def test_warm_up_compiles_every_kernel_the_evaluations_call():
    import json
    import os
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _WARM_UP_PROBE], capture_output=True, text=True, timeout=600, env=os.environ.copy())
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["before"] == []
    assert len(out["fused_warm"]) > 0
    # the timed generations compile nothing the warm-up did not
    assert out["fused_evaluated"] == out["fused_warm"]
    assert len(out["numpy_warm"]) > len(out["fused_evaluated"])  # the numba backend's own kernels
    assert out["numpy_evaluated"] == out["numpy_warm"]


@pytest.mark.parametrize("number", [1, 2, 3, 4])
def test_decode_batch_equals_the_validated_decode(number):
    cfg = get_config(f"optimize-{number}")
    prob = FormationProblem(cfg, kernel="numpy")
    X = np.random.default_rng(number).uniform(*prob.bounds(), size=(9, len(cfg.optimize.free)))
    fast = decode_batch(X, prob.names, cfg.controller_params, repeat=3)
    slow = BatchParams.from_params([c for c in decode(X, prob.names, cfg.controller_params) for _ in range(3)])
    for f in fields(BatchParams):
        np.testing.assert_array_equal(getattr(fast, f.name), getattr(slow, f.name), err_msg=f.name)
    if "a" in prob.names:  # the unordered pair is sorted as decode sorts it
        assert np.all(fast.a <= fast.b) and np.any(X[:, prob.names.index("a")] > X[:, prob.names.index("b")])


def test_fitness_outside_the_box_is_validated_row_by_row():
    prob = FormationProblem(small(), kernel="numpy")
    x = np.array([[8.1, 2.3, 6.5, -1.0]])  # c2_gamma < 0 is no valid gain
    with pytest.raises(ValidationError, match="c2_gamma"):
        prob.fitness(x)
