"""3-D formations in a plane: the plane term, the plane frame, plane-aware metrics, the 3-D figure."""

from __future__ import annotations

import numpy as np
import pytest

from flockform.cli import main
from flockform.formation import Formation
from flockform.params import BatchParams, ControllerParams
from flockform.scenario.features.formation import PlaneTerm, in_plane_frame, plane_rotation
from flockform.scenario.runner import run_scenario
from flockform.terms.control import StepContext


@pytest.mark.parametrize("normal", [[0, 0, 1], [0, 1, 1], [1, 0, 0], [0.3, -2.0, 0.7]])
def test_plane_rotation_is_a_rotation_taking_n_to_z(normal):
    R = plane_rotation(normal)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0)
    np.testing.assert_allclose(R @ n, [0.0, 0.0, 1.0], atol=1e-12)


def test_plane_term_by_hand():
    n = np.array([0.0, 0.6, 0.8])
    q = np.array([[[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]]])
    p = np.array([[[0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]])
    ctx = StepContext(q=q, p=p, sensed=np.ones((1, 2), bool), active=np.ones((1, 2), bool), t=0.0,
                      q_r=np.zeros((1, 3)), p_r=np.zeros((1, 3)),
                      params=BatchParams.from_params(ControllerParams(), batch=1), formation=Formation.uniform(1, 5.0, 2))
    u = PlaneTerm(n, 10.0, 2.0)(ctx)
    # agent 0: offset (q·n) = 1.2 + 2.4 = 3.6, normal speed (p·n) = 0.6 → u = −(10·3.6 + 2·0.6) n = −37.2 n
    np.testing.assert_allclose(u[0, 0], -37.2 * n)
    np.testing.assert_allclose(u[0, 1], 0.0)


@pytest.fixture(scope="module")
def tilted():
    """The built-in 3-D scenario before its leader moves (t0 = 30 s): the ring forms in the tilted plane."""
    return run_scenario("formation-3d", seeds=[0, 1], overrides={"simulation.t_final": 25.0})


def test_three_d_scenario_forms_on_the_planes_circle(tilted):
    n = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
    traj = tilted.trajectory
    rel = traj.q[-1] - traj.leader_q[-1]
    np.testing.assert_allclose(rel @ n, 0.0, atol=0.02 * 5.0)  # in the plane
    np.testing.assert_allclose(np.linalg.norm(rel, axis=-1), 5.0, rtol=0.02)  # on the circle of radius d_L
    for m in tilted.metrics:
        assert m["formed"] and m["final_plane_max_error"] < 0.02 and m["formation_plane_normal"] == pytest.approx(list(n))


def test_plane_metrics_measure_angles_around_the_normal(tilted):
    """In the plane frame the agents are spread evenly by angle: 12 gaps of 30°."""
    rot = in_plane_frame(tilted.trajectory, [0.0, 1.0, 1.0])
    rel = rot.q[-1, 0] - rot.leader_q[-1]
    ang = np.sort(np.arctan2(rel[:, 1], rel[:, 0]))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    np.testing.assert_allclose(gaps, 2 * np.pi / 12, atol=0.05)


def test_a_sphere_of_agents_is_not_formed():
    """Without the plane's term the agents spread over the sphere of radius d_L: formed must say no."""
    res = run_scenario("formation-3d", seeds=[0], overrides={"formation.plane_c1": 1e-9, "formation.plane_c2": 1e-9,
                                                             "simulation.t_final": 25.0})
    m = res.metrics[0]
    assert m["final_plane_max_error"] > 0.1 and not m["formed"]


def test_formation_table_needs_3d(tmp_path, capsys):
    assert main(["run", "polygon-failures", "--out", str(tmp_path / "r"), "--set", "formation.plane_normal=[0, 0, 1]"]) == 2
    assert "agents.dim = 3" in capsys.readouterr().err
    assert main(["run", "formation-3d", "--out", str(tmp_path / "r"), "--set", "formation.plane_normal=[0, 0, 0]"]) == 2
    assert "formation.plane_normal" in capsys.readouterr().err


def test_three_d_figure_and_viewer(tmp_path, tilted):
    from flockform.plots import write_figures
    from flockform.report.viewer import viewer_payload

    paths = write_figures(tmp_path, tilted.trajectory, tilted.config, tilted.seeds, formats=("png",), names=["trajectories_3d"])
    assert [p.read_bytes()[:4] for p in paths] == [b"\x89PNG"] * 2
    p = viewer_payload(tilted.trajectory, 0, normal=[0.0, 1.0, 1.0])
    assert p["dim"] == 3 and len(p["q"][0]) == 3 * 12 and len(p["leader"][0]) == 3
    np.testing.assert_allclose(p["normal"], np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0))
