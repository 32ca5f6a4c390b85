"""Leader paths: splines, circle, sinusoid, figure-eight, CSV; velocity = d/dt position, exactly."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flockform.cli import main
from flockform.leader import CirclePath, FigureEight, Sinusoid, Spline, Stationary, StationaryThenConstant, Waypoints, sample_path
from flockform.leader_csv import read_path_csv
from flockform.scenario.builtin import get_config, resolve_config
from flockform.scenario.runner import build_leader, run_scenario

PRESETS = [
    CirclePath(np.array([1.0, 2.0]), t0=5.0, radius=3.0, period=12.0),
    CirclePath(np.array([0.0, 0.0, 4.0]), t0=0.0, radius=10.0, period=60.0),
    Sinusoid(np.array([0.0, 0.0]), t0=20.0, velocity_after=np.array([0.5, 0.25]), amplitude=4.0, period=30.0),
    FigureEight(np.array([0.0, 0.0]), t0=10.0, amplitude=20.0, period=120.0),
    FigureEight(np.array([1.0, 1.0, 1.0]), t0=0.0, amplitude=5.0, period=20.0),
    Spline([0.0, 10.0, 25.0, 40.0], [[0.0, 0.0], [5.0, 8.0], [12.0, -3.0], [20.0, 0.0]]),
    Spline([0.0, 10.0, 30.0], [[0.0, 0.0, 0.0], [5.0, 8.0, 1.0], [12.0, -3.0, 2.0]], bc="natural"),
]


@pytest.mark.parametrize("ref", PRESETS, ids=lambda r: f"{type(r).__name__}{r.dim}d")
@given(t=st.floats(0.0, 200.0))
@settings(max_examples=60, deadline=None)
def test_velocity_is_the_derivative_of_position(ref, t):
    """Central differences of the position (step 1e-5, away from the kinks at t0 and the spline ends)."""
    kinks = [getattr(ref, "t0", None)] + (list(ref.times[[0, -1]]) if isinstance(ref, Spline) else [])
    if any(k is not None and abs(t - k) < 1e-3 for k in kinks):
        return
    h = 1e-5
    fd = (ref.position(t + h) - ref.position(t - h)) / (2 * h)
    np.testing.assert_allclose(ref.velocity(t), fd, atol=1e-6 * (1 + np.abs(fd).max()))


def test_presets_at_a_quarter_period_by_hand():
    c = CirclePath(np.array([1.0, 2.0]), t0=5.0, radius=3.0, period=12.0)
    np.testing.assert_allclose(c.position(0.0), [1.0, 2.0])  # at rest at origin before t0
    np.testing.assert_allclose(c.position(5.0 + 3.0), [1.0 - 3.0, 2.0 + 3.0])  # R (cos π/2 − 1, sin π/2)
    np.testing.assert_allclose(c.velocity(5.0), [0.0, 3.0 * 2 * np.pi / 12.0])  # speed R ω, heading +y
    f = FigureEight(np.array([0.0, 0.0]), t0=0.0, amplitude=20.0, period=120.0)
    np.testing.assert_allclose(f.position(30.0), [20.0, 0.0], atol=1e-12)  # the right lobe's tip
    np.testing.assert_allclose(f.position(120.0), [0.0, 0.0], atol=1e-12)  # back through the crossing
    s = Sinusoid(np.array([0.0, 0.0]), t0=0.0, velocity_after=np.array([1.0, 0.0]), amplitude=4.0, period=40.0)
    np.testing.assert_allclose(s.position(10.0), [10.0, 4.0], atol=1e-12)  # s v + A n, n = +y
    np.testing.assert_allclose(s.velocity(0.0), [1.0, 4.0 * 2 * np.pi / 40.0])


def test_clamped_spline_passes_through_its_points_and_rests_at_the_ends():
    sp = Spline([0.0, 10.0, 25.0], [[0.0, 0.0], [5.0, 8.0], [12.0, -3.0]])
    for t, p in zip(sp.times, sp.points):
        np.testing.assert_allclose(sp.position(t), p, atol=1e-12)
    np.testing.assert_allclose(sp.velocity(0.0), 0.0, atol=1e-12)
    np.testing.assert_allclose(sp.velocity(25.0), 0.0, atol=1e-12)
    np.testing.assert_allclose(sp.position(99.0), [12.0, -3.0])
    np.testing.assert_array_equal(sp.velocity(-1.0), 0.0)


def test_csv_path_reads_header_comments_and_3d(tmp_path):
    f = tmp_path / "path.csv"
    f.write_text("t,x,y,z\n# a comment\n0,0,0,0\n10, 5, 1, 2\n\n20,10,0,4\n")
    times, points = read_path_csv(f)
    assert times == [0.0, 10.0, 20.0] and points[1] == [5.0, 1.0, 2.0]


@pytest.mark.parametrize("text, match", [
    ("t,x,y\n0,0,0\n", "at least 2 rows"),
    ("0,0,0\n1,1\n", "3 or 4 columns"),
    ("0,0,0\n1,1,1,1\n", "columns after rows of 3"),
    ("0,0,0\n1,a,1\n", "line 2: expected numbers"),
    ("0,0,0\n1,nan,1\n", "finite"),
])
def test_bad_csv_paths_are_named(tmp_path, text, match):
    f = tmp_path / "p.csv"
    f.write_text(text)
    with pytest.raises(ValueError, match=match):
        read_path_csv(f)


def test_csv_leader_in_a_scenario_and_its_resolved_config_keeps_the_samples(tmp_path, capsys):
    path = tmp_path / "path.csv"
    path.write_text("t,x,y\n0,0,0\n20,0,0\n60,20,10\n100,40,0\n")
    out = tmp_path / "r"
    code = main(["run", "polygon-failures", "--out", str(out), "--no-figures", "--set", "leader.kind=csv",
                 "--set", f"leader.file={str(path)!r}".replace("'", '"'), "--set", "simulation.t_final=30"])
    assert code == 0, capsys.readouterr().err
    path.unlink()  # the run directory's config.toml holds the samples: it reruns without the file
    assert main(["run", str(out / "config.toml"), "--out", str(tmp_path / "again"), "--no-figures"]) == 0
    cfg = resolve_config(out / "config.toml")
    assert cfg.leader.times == [0.0, 20.0, 60.0, 100.0]
    leader = build_leader(cfg.leader, 2)
    np.testing.assert_allclose(leader.position(60.0), [20.0, 10.0], atol=1e-12)


def test_origin_is_not_needed_with_waypoints_in_3d(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('[agents]\ndim = 3\n[simulation]\nt_final = 2.0\n[leader]\nkind = "spline"\ntimes = [0, 50]\n'
                 'points = [[0, 0, 0], [10, 0, 5]]\n')
    cfg = resolve_config(f)
    assert cfg.leader.origin is None
    res = run_scenario(cfg)
    np.testing.assert_allclose(res.trajectory.leader_q[0], [0.0, 0.0, 0.0])


def test_preset_kinds_run_and_record_their_exact_velocity():
    cfg = get_config("polygon-failures", {"leader.kind": "figure-eight", "leader.amplitude": 10.0, "leader.period": 40.0,
                                          "leader.t0": 0.0, "simulation.t_final": 5.0})
    res = run_scenario(cfg)
    ref = FigureEight(np.zeros(2), 0.0, amplitude=10.0, period=40.0)
    k = len(res.trajectory.t) // 2
    np.testing.assert_allclose(res.trajectory.leader_p[k], ref.velocity(float(res.trajectory.t[k])))


@pytest.mark.parametrize("sets, match", [
    (["leader.kind=sinusoid", "leader.velocity=[0, 0]"], "non-zero x–y part"),
    (["leader.kind=circle", "leader.radius=0"], "leader.radius"),
    (["leader.kind=figure-eight", "leader.period=-1"], "leader.period"),
    (["leader.kind=csv"], "leader.file"),
    (["leader.kind=csv", "leader.file=/no/such.csv"], "no such file"),
    (["leader.kind=spline", "leader.times=[0]", "leader.points=[[0, 0]]"], "equal length >= 2"),
])
def test_bad_leader_settings_exit_2(sets, match, tmp_path, capsys):
    argv = ["run", "polygon-failures", "--out", str(tmp_path / "r")]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1


LEADERS = [
    Stationary(np.array([1.0, 2.0])),
    StationaryThenConstant(np.array([0.0, 0.0]), np.array([0.5, -0.2]), t0=20.0),
    StationaryThenConstant(np.array([0.0, 0.0, 1.0]), np.array([0.5, -0.2, 0.1]), t0=3.0),
    Waypoints(np.array([0.0, 10.0, 30.0]), np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 10.0]])),
]


@pytest.mark.parametrize("leader", LEADERS)
def test_leader_velocity_is_derivative_of_position(leader):
    e = 1e-6
    for t in np.linspace(0.05, 40, 97):
        if any(abs(t - s) < 1e-3 for s in (3.0, 10.0, 20.0, 30.0)):
            continue
        fd = (leader.position(t + e) - leader.position(t - e)) / (2 * e)
        assert np.allclose(fd, leader.velocity(t), atol=1e-6)
        assert leader.position(t).shape == (leader.dim,)


def test_leader_bad_input():
    with pytest.raises(ValueError, match="origin"):
        Stationary(np.array([1.0]))
    with pytest.raises(ValueError, match="velocity_after"):
        StationaryThenConstant(np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match="t0"):
        StationaryThenConstant(np.zeros(2), np.zeros(2), t0=-1)
    with pytest.raises(ValueError, match="strictly increasing"):
        Waypoints(np.array([0.0, 0.0]), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="points"):
        Waypoints(np.array([0.0, 1.0]), np.zeros((3, 2)))


@pytest.mark.parametrize(
    "leader",
    [Stationary(np.array([1.5, -2.0])), Stationary(np.array([0.0, 1.0, 2.0])), StationaryThenConstant(np.zeros(2), np.array([0.3, 0.4]), t0=1.0)],
)
def test_sample_path_equals_the_per_time_calls(leader):
    times = np.arange(51) * 0.1
    q, p = sample_path(leader, times)
    assert q.shape == p.shape == (51, leader.dim)
    np.testing.assert_array_equal(q, np.array([leader.position(t) for t in times]))
    np.testing.assert_array_equal(p, np.array([leader.velocity(t) for t in times]))
    q[0, 0] = 99.0  # a fresh array: writing to it leaves the leader alone
    np.testing.assert_array_equal(sample_path(leader, times)[0][0], leader.position(0.0))
