"""The [rings] table, the runner extension and the three Table 3 scenarios."""

import numpy as np
import pytest

from flockform import run_scenario
from flockform.scenario.config import ConfigError
from flockform.terms.control import GammaTerm
from flockform.terms.rings import SwitchingAction
from flockform.scenario.features.rings import ring_basins, ring_plan
from flockform.scenario.builtin import get_config, scenario_names

SCENARIOS = ["multi-circle-triangle", "multi-circle-pentagon", "multi-circle-hexagon"]
# Seeds documented in docs/multicircle.md for which the full 200 s run ends
# with every ring holding exactly its planned count.
DOCUMENTED_SEED = {"multi-circle-triangle": 8, "multi-circle-pentagon": 13, "multi-circle-hexagon": 52}
PLANNED = {"multi-circle-triangle": [3, 11, 18, 26], "multi-circle-pentagon": [5, 14, 22, 31], "multi-circle-hexagon": [6, 14, 22, 30]}


def test_scenarios_are_registered():
    assert set(SCENARIOS) <= set(scenario_names())


@pytest.mark.parametrize("name", SCENARIOS)
def test_scenario_matches_table3(name):
    cfg = get_config(name)
    plan = ring_plan(cfg)
    assert list(plan.counts) == PLANNED[name]
    assert cfg.agents.n == plan.total
    assert cfg.simulation.t_final == 200.0 and cfg.agents.init_std == 60.0
    assert cfg.rings.amplitudes == [1.0, 1.5, 3.0]
    assert cfg.leader.kind == "stationary-then-constant" and cfg.leader.t0 == 80.0


def test_agent_count_must_match_the_plan():
    with pytest.raises(ConfigError, match=r"agents.n = 50 does not match .* 3 \+ 11 \+ 18 \+ 26 = 58"):
        get_config("multi-circle-triangle", {"agents.n": 50})


def test_assumption4_violation_is_a_config_error():
    with pytest.raises(ConfigError, match="Assumption 4"):
        get_config("multi-circle-triangle", {"shape.kappa": 1.2})


@pytest.mark.parametrize(
    "overrides, fragment",
    [
        ({"rings.radii": [15.0, 25.0, 36.0]}, "exactly one of rings.counts or rings.radii"),
        ({"rings.amplitudes": [1.0, 2.0]}, "n − 1 = 3"),
        ({"rings.switch_steps": 0}, "rings.switch_steps"),
        ({"rings.colour": "red"}, "rings.colour: unknown key"),
        ({"agents.dim": 3, "leader.origin": [0, 0, 0], "leader.velocity": [0.5, 0, 0]}, "agents.dim must be 2"),
    ],
)
def test_bad_rings_tables_name_the_field(overrides, fragment):
    with pytest.raises(ConfigError, match=fragment):
        get_config("multi-circle-triangle", overrides)


def test_short_run_installs_the_switching_action_and_records_switches():
    res = run_scenario("multi-circle-triangle", seeds=[0, 1], overrides={"simulation.t_final": 25.0})
    switches = [e for e in res.trajectory.events if e["kind"] == "ring-switch" and e["batch"] == 0]
    assert [(e["time_s"], e["active_rings"]) for e in switches] == [(0.0, 1), (pytest.approx(11.1), 2), (pytest.approx(22.1), 3)]
    np.testing.assert_allclose(res.trajectory.spacing, 8.660254037844386)
    for m in res.metrics:
        assert m["planned_ring_counts"] == [3, 11, 18, 26]
        assert sum(m["final_ring_counts"]) == 58
        assert m["fitness_rule"].startswith("final-time, per-ring")


def test_extension_replaces_the_gamma_term():
    from flockform.formation import Formation
    from flockform.scenario.features.rings import RingsExtension
    from flockform.scenario.extension import SimulationParts
    from flockform.scenario.runner import initial_state
    from flockform.terms.backends import default_terms

    cfg = get_config("multi-circle-pentagon")
    parts = SimulationParts(terms=list(default_terms()), supervisors=[], formation=Formation.uniform(1, 5.0, 72))
    RingsExtension().contribute(cfg, [0], parts, initial_state(cfg, [0]))
    gammas = [t for t in parts.terms if isinstance(t, GammaTerm)]
    assert len(gammas) == 1 and isinstance(gammas[0].action, SwitchingAction)
    assert gammas[0].action.switch_time == pytest.approx(7.5)  # SW = 75 steps × 0.1 s
    np.testing.assert_allclose(parts.formation.spacing, 5.877852522924732)


def test_annulus_start_puts_each_planned_count_inside_its_basin():
    res = run_scenario("multi-circle-hexagon", seeds=[4, 5], overrides={"rings.init": "annulus", "simulation.t_final": 0.1})
    plan = ring_plan(res.config)
    lo, hi = ring_basins(plan)
    r0 = np.linalg.norm(res.trajectory.q[0], axis=-1)  # (B, N)
    for b in range(2):
        for i, n in enumerate(plan.counts):
            assert np.sum((r0[b] > lo[i]) & (r0[b] < hi[i])) == n
    again = run_scenario("multi-circle-hexagon", seeds=[5], overrides={"rings.init": "annulus", "simulation.t_final": 0.1})
    np.testing.assert_array_equal(again.trajectory.q[0, 0], res.trajectory.q[0, 1])


@pytest.mark.parametrize("name", SCENARIOS)
def test_documented_seed_ends_with_every_ring_at_its_planned_count(name):
    seed = DOCUMENTED_SEED[name]
    if seed is None:
        pytest.fail(f"no documented seed for {name}")
    (m,) = run_scenario(name, seeds=[seed]).metrics
    assert m["final_ring_counts"] == PLANNED[name]
    assert m["rings_complete"]
