"""The paper's first scenario (Sec. III-B, Fig. 7): failures and re-formation."""

import numpy as np
import pytest

import flockform as ff
from flockform.errors import ConfigError
from flockform.metrics import formation as M
from flockform.scenario.builtin import get_config, scenario_names

DOCUMENTED_SEED = 1  # docs/model.md: a seed for which every phase re-forms


@pytest.fixture(scope="module")
def paper_run():
    return ff.run_scenario("polygon-failures", seeds=[DOCUMENTED_SEED])


def test_scenario_is_the_papers(paper_run):
    cfg = paper_run.config
    assert cfg.agents.n == 8 and cfg.failures.count == 5
    assert (cfg.gains.c1_alpha, cfg.gains.c2_alpha, cfg.gains.c1_gamma, cfg.gains.c2_gamma) == (8.1, 2.3, 6.5, 8.0)
    assert cfg.leader.kind == "stationary-then-constant" and cfg.leader.t0 == 20.0
    assert int(round(cfg.simulation.t_final / cfg.simulation.dt)) == 1200
    traj = paper_run.trajectory
    assert sum(e["kind"] == "fail" for e in traj.events) == 5
    assert traj.alive[-1, 0].sum() == 3


def test_polygon_reforms_after_each_failure_at_eq8_spacing(paper_run):
    report = ff.reformation_report(paper_run.trajectory, 0)
    assert [ph["n_agents"] for ph in report] == [8, 7, 6, 5, 4, 3]
    for ph in report:
        assert ph["formed"], ph
        assert ph["spacing"] == pytest.approx(2 * np.sin(np.pi / ph["n_agents"]) * 5.0)


def test_distances_converge_to_dL_and_spacing_to_eq8(paper_run):
    traj = paper_run.trajectory
    q, alive, q_r = traj.q[-1], traj.alive[-1], traj.leader_q[-1]
    dl = M.leader_distances(q, q_r, alive)[0]
    assert np.nanmax(np.abs(dl - 5.0)) < 1e-3
    for rule in ("shortest", "angular"):
        adj = M.adjacent_distances(q, alive, rule, q_r[None])[0]
        adj = adj[~np.isnan(adj)]
        assert adj.size == 3
        assert np.allclose(adj, ff.polygon_spacing(3, 5.0), atol=1e-3)
    # the leader really moved, and the formation went with it
    assert np.linalg.norm(q_r) > 40.0
    assert paper_run.metrics[0]["formed"]
    assert paper_run.metrics[0]["min_inter_agent_distance"] > 1.0


def test_batch_of_seeds_equals_single_runs():
    batch = ff.run_scenario("polygon-failures", seeds=[3, 4], overrides={"simulation.t_final": 30.0})
    for b, s in enumerate([3, 4]):
        single = ff.run_scenario("polygon-failures", seeds=[s], overrides={"simulation.t_final": 30.0})
        assert np.array_equal(batch.trajectory.q[:, b], single.trajectory.q[:, 0])
        assert batch.metrics[b] == single.metrics[0]
        assert ff.reformation_report(batch.trajectory, b) == ff.reformation_report(single.trajectory, 0)


def test_every_builtin_scenario_config_loads():
    names = scenario_names()
    assert "polygon-failures" in names
    for name in names:
        assert get_config(name).name == name


def test_bad_overrides_are_rejected_with_field_names():
    with pytest.raises(ConfigError, match=r"shape\.eps.*less than 1"):
        get_config("polygon-failures", {"shape.eps": 1.0})
    with pytest.raises(ConfigError, match=r"agents\.n.*greater than or equal to 3"):
        get_config("polygon-failures", {"agents.n": 2})
    with pytest.raises(ConfigError, match=r"simulation\.dt.*greater than 0"):
        get_config("polygon-failures", {"simulation.dt": -0.1})
    with pytest.raises(ConfigError, match=r"gains\.c9.*unknown key"):
        get_config("polygon-failures", {"gains.c9": 1.0})
    with pytest.raises(ConfigError, match="a <= b"):
        get_config("polygon-failures", {"shape.a": 6.0})
    with pytest.raises(ConfigError, match="failures.count"):
        get_config("polygon-failures", {"failures.count": 6})
    with pytest.raises(ConfigError, match="unknown scenario"):
        get_config("no-such-scenario")


def test_rings_with_obstacles_is_rejected():
    with pytest.raises(ConfigError, match="rings cannot be combined with obstacles"):
        get_config("multi-circle-triangle", {"obstacles.circles": [{"center": [50.0, 0.0], "radius": 2.0}]})


@pytest.mark.parametrize("key,value", [("leader.velocity", [float("nan"), 0.0]), ("leader.origin", [float("inf"), 0.0])])
def test_non_finite_leader_vectors_are_rejected(key, value):
    with pytest.raises(ConfigError, match=f"{key}\\[0\\]: must be a finite number; got {value[0]}"):
        get_config("polygon-failures", {key: value})
