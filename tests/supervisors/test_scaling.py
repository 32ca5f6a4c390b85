"""The Sec. II-D size-scaling rule and supervisor."""

from __future__ import annotations

import numpy as np
import pytest

from flockform.terms.beta import BetaSettings
from flockform.formation import Formation
from flockform.leader import Stationary
from flockform.obstacles import ObstacleField
from flockform.params import BatchParams, ControllerParams
from flockform.scenario.runner import run_scenario
from flockform.supervisors.scaling import ScalingConfig, ScalingSupervisor, neighbour_clusters, scaling_choice, single_obstacle
from flockform.state import State

N = 12
D_L = 5.0
SPACING = 2 * np.sin(np.pi / N) * D_L  # eq. 8: 2.5882 (Sec. III-C)


def _ring(centre_x=0.0):
    ang = 2 * np.pi * np.arange(N) / N
    return np.stack([centre_x + D_L * np.cos(ang), D_L * np.sin(ang)], axis=1)


def _field(centres, radii):
    return ObstacleField(tuple(Stationary(np.array(c, dtype=float)) for c in centres), np.array(radii, dtype=float), (), np.zeros((0, 2)))


def _supervisor(field, **cfg):
    params = BatchParams.from_params(ControllerParams(), batch=1)
    beta = BetaSettings(nominal_spacing=np.array([SPACING]))
    return ScalingSupervisor(field, beta, params, ScalingConfig(**cfg))


def _run(sup, q, steps, dt=0.1):
    state = State.at_rest(q[None])
    formation = Formation.uniform(1, D_L, N)
    events = []
    memory = sup.start(state, formation)
    for k in range(steps):
        state = State(q=state.q, p=state.p, alive=state.alive, t=k * dt)
        state, formation, ev, memory = sup.update(k * dt, state, formation, memory)
        events.extend(ev)
    return formation, events


# The ring is centred at the origin with agent 0 at (5, 0); r' = 1.2 * 0.6 d = 1.86.
# The big obstacle (radius 5, the formation's radius) stands 0.3 ahead of agent 0,
# so agents 11, 0, 1 (adjacent on the ring) are within r' of it. The side
# obstacles (radius 2) stand 0.2 beside agents 3 and 9, so agents 2-4 and 8-10
# are within r' of them: two groups far apart.
BIG = _field([(5.0 + 0.3 + 5.0, 0.0)], [5.0])
GAP = _field([(0.0, 5.0 + 0.2 + 2.0), (0.0, -(5.0 + 0.2 + 2.0))], [2.0, 2.0])


def test_big_obstacle_gives_expand_and_gap_gives_shrink():
    for field, kind, d_L in ((BIG, "expand", 10.0), (GAP, "shrink", 2.5)):
        formation, events = _run(_supervisor(field), _ring(), steps=5)
        assert [e["kind"] for e in events] == [kind]
        assert events[0]["d_L"] == pytest.approx(d_L)
        assert events[0]["n_in_range"] >= 3  # a quarter of N = 12
        assert formation.d_L[0] == pytest.approx(d_L)
        assert formation.spacing[0] == pytest.approx(2 * np.sin(np.pi / N) * d_L)  # eq. 8 updated


def test_trigger_needs_the_confirmation_steps():
    _, events = _run(_supervisor(BIG, confirm_steps=3), _ring(), steps=2)
    assert events == []
    _, events = _run(_supervisor(BIG, confirm_steps=3), _ring(), steps=3)
    assert [e["time_s"] for e in events] == [pytest.approx(0.2)]


def test_restore_after_the_hold_time():
    _, events = _run(_supervisor(BIG, hold_s=1.0, confirm_steps=1), _ring(), steps=13)
    kinds = [(e["kind"], round(e["time_s"], 6)) for e in events]
    assert kinds[:2] == [("expand", 0.0), ("restore", 1.0)]
    assert events[1]["d_L"] == pytest.approx(D_L)


def test_no_event_far_from_obstacles():
    _, events = _run(_supervisor(_field([(40.0, 0.0)], [5.0])), _ring(), steps=10)
    assert events == []


def test_connected_and_paired_rules_differ_on_two_separate_pairs():
    """Two pairs of neighbours far apart: 'connected' shrinks, 'paired' (the rule as written, reading 7) expands."""
    q = np.array([[0.0, 0.0], [1.0, 0.0], [10.0, 0.0], [11.0, 0.0], [20.0, 20.0]])
    dist = np.linalg.norm(q[:, None] - q[None], axis=-1)
    adjacent = ((dist < 2.0) & ~np.eye(5, dtype=bool))[None]
    members = np.array([[True, True, True, True, False]])
    assert not scaling_choice(adjacent, members, "connected")[0]
    assert scaling_choice(adjacent, members, "paired")[0]
    labels = neighbour_clusters(adjacent, members)[0]
    assert labels[0] == labels[1] != labels[2] == labels[3]
    assert labels[4] == 5


def test_chain_is_one_cluster():
    k = 6
    adjacent = np.zeros((1, k, k), dtype=bool)
    idx = np.arange(k - 1)
    adjacent[0, idx, idx + 1] = adjacent[0, idx + 1, idx] = True
    assert scaling_choice(adjacent, np.ones((1, k), bool), "connected")[0]


def test_single_obstacle_rule():
    near = np.zeros((2, 4, 2), dtype=bool)
    near[0, :3, 0] = True  # member 0: agents 0-2 all near obstacle 0
    near[1, :2, 0] = near[1, 2:, 1] = True  # member 1: two agents near each obstacle
    members = np.any(near, axis=2)
    assert single_obstacle(near, members).tolist() == [True, False]


def test_ramp_moves_d_L_linearly_and_restores_after_the_hold():
    sup = _supervisor(BIG, confirm_steps=1, ramp_s=1.0, hold_s=2.0)
    near, away = _ring()[None], _ring()[None] + np.array([0.0, 100.0])  # the ring leaves the obstacle at 1.5 s
    formation = Formation.uniform(1, D_L, N)
    radii, kinds = [], []
    memory = sup.start(State.at_rest(near), formation)
    for k in range(31):
        state = State.at_rest(near if k < 15 else away)
        state, formation, ev, memory = sup.update(k * 0.1, state, formation, memory)
        radii.append(float(formation.d_L[0]))
        kinds += [(e["kind"], round(e["time_s"], 6), e["d_L"]) for e in ev]
    assert kinds == [("expand", 0.0, 10.0), ("restore", 2.0, 5.0)]
    assert radii[5] == pytest.approx(7.5)  # half way through the 1 s ramp
    assert radii[10] == pytest.approx(10.0)
    assert radii[25] == pytest.approx(7.5)  # half way back


def test_bad_scaling_settings_name_the_field():
    with pytest.raises(ValueError, match="shrink_factor"):
        ScalingConfig(shrink_factor=1.5)
    with pytest.raises(ValueError, match="trigger_fraction"):
        ScalingConfig(trigger_fraction=0.0)
    with pytest.raises(ValueError, match="scaling.ramp_s must be <= scaling.hold_s"):
        ScalingConfig(ramp_s=30.0, hold_s=20.0)


SEEDS = list(range(8))


def test_size_scaling_expands_at_the_large_obstacle_and_keeps_more_seeds_out_of_it():
    """Up to the large obstacle (140 s), β term alone: every seed expands first, and fewer seeds collide than with scaling off."""
    paper_beta = {"simulation.t_final": 140.0, "obstacles.safety": "off", "leader.velocity": [0.5, 0.0], "scaling.ramp_s": 10.0}
    on = run_scenario("size-scaling", seeds=SEEDS, overrides=paper_beta)
    off = run_scenario("size-scaling", seeds=SEEDS, overrides={**paper_beta, "scaling.enabled": False})
    for m in on.metrics:
        ev = m["scaling_events"]
        assert ev[0]["kind"] == "expand" and ev[0]["d_L"] == pytest.approx(2 * D_L)
        assert ev[1]["kind"] == "restore" and ev[1]["time_s"] == pytest.approx(ev[0]["time_s"] + 20.0)
        assert all(set(e) == {"time_s", "kind", "d_L"} for e in ev)
    assert all(m["scaling_events"] == [] for m in off.metrics)
    assert np.all(off.trajectory.d_L == D_L)
    hits_on = sum(m["min_obstacle_clearance"] < 0 for m in on.metrics)
    hits_off = sum(m["min_obstacle_clearance"] < 0 for m in off.metrics)
    assert hits_on < hits_off


def test_size_scaling_shrinks_between_the_side_obstacles():
    """Starting next to the gap (leader moved ahead): the first event is a shrink to d_L / 2."""
    res = run_scenario(
        "size-scaling",
        seeds=[0, 1],
        overrides={"simulation.t_final": 120.0, "obstacles.circles": [{"center": [40.0, 6.0], "radius": 2.0}, {"center": [40.0, -6.0], "radius": 2.0}]},
    )
    for m in res.metrics:
        assert m["scaling_events"][0]["kind"] == "shrink"
        assert m["scaling_events"][0]["d_L"] == pytest.approx(D_L / 2)
        assert m["min_obstacle_clearance"] > 0


def _rearm_steps(rearm: str) -> list[tuple[float, str]]:
    """One agent 0.5 from an obstacle, then 10 away, then back; the others far off; leader far from the obstacle."""
    field = _field([(0.0, 0.0)], [1.0])
    params = BatchParams.from_params(ControllerParams(), batch=1)
    beta = BetaSettings(nominal_spacing=np.array([SPACING]))
    cfg = ScalingConfig(trigger_fraction=1 / N, confirm_steps=1, hold_s=1.0, rearm=rearm)
    sup = ScalingSupervisor(field, beta, params, cfg, Stationary(np.array([40.0, 0.0])))
    far = np.column_stack([np.full(N, 60.0), np.arange(N, dtype=float)])
    near = far.copy()
    near[0] = (1.5, 0.0)  # clearance 0.5 < r′ = 1.2 · 0.6 · 2.5882 = 1.86
    away = far.copy()
    away[0] = (11.0, 0.0)
    formation = Formation.uniform(1, D_L, N)
    out = []
    memory = sup.start(State.at_rest(near[None]), formation)
    for k in range(40):
        t = 0.1 * k
        q = near if (k < 20 or k >= 25) else away  # away during t in [2.0, 2.5)
        _, formation, ev, memory = sup.update(t, State.at_rest(q[None]), formation, memory)
        out += [(round(e["time_s"], 1), e["kind"]) for e in ev]
    return out


def test_rearm_immediate_scales_again_at_once_and_leave_waits_until_the_agents_have_left():
    # immediate (the paper's step 3 as printed): restore at 1.0 s and expand again in the same step
    assert _rearm_steps("immediate")[:3] == [(0.0, "expand"), (1.0, "restore"), (1.0, "expand")]
    # leave: the restore holds while the agent stays in range; it leaves at 2.0 s, comes back at 2.5 s
    assert _rearm_steps("leave") == [(0.0, "expand"), (1.0, "restore"), (2.5, "expand"), (3.5, "restore")]


def test_rearm_leave_waits_until_the_leaders_circle_clears_the_obstacle():
    field = _field([(0.0, 0.0)], [1.0])
    params = BatchParams.from_params(ControllerParams(), batch=1)
    cfg = ScalingConfig(trigger_fraction=1 / N, confirm_steps=1, hold_s=1.0, rearm="leave")
    # leader 6 from the obstacle's surface < d_L + r′ = 5 + 1.86: the obstacle stays disarmed
    sup = ScalingSupervisor(field, BetaSettings(nominal_spacing=np.array([SPACING])), params, cfg, Stationary(np.array([7.0, 0.0])))
    far = np.column_stack([np.full(N, 60.0), np.arange(N, dtype=float)])
    near = far.copy()
    near[0] = (1.5, 0.0)
    away = far.copy()
    away[0] = (11.0, 0.0)
    formation = Formation.uniform(1, D_L, N)
    kinds = []
    memory = sup.start(State.at_rest(near[None]), formation)
    for k in range(40):
        _, formation, ev, memory = sup.update(0.1 * k, State.at_rest((near if (k < 20 or k >= 25) else away)[None]), formation, memory)
        kinds += [e["kind"] for e in ev]
    assert kinds == ["expand", "restore"]


def test_rearm_leave_needs_the_leader():
    with pytest.raises(ValueError, match="leader"):
        _supervisor(_field([(0.0, 0.0)], [1.0]), rearm="leave")


def test_report_claim_returns_after_the_hold_and_stays():
    from flockform.report.experiments.obstacles import _scaling_claims

    def events(*pairs):
        d = {"expand": 10.0, "shrink": 2.5, "restore": 5.0}
        return {"scaling_events": [{"time_s": t, "kind": k, "d_L": d[k]} for t, k in pairs]}

    stays = events((45.0, "expand"), (65.0, "restore"), (89.0, "shrink"), (109.0, "restore"))
    again = events((45.0, "expand"), (65.0, "restore"), (65.1, "expand"), (85.1, "restore"), (89.0, "shrink"), (109.0, "restore"))
    claim = lambda ms: next(c for c in _scaling_claims(ms, 5.0, 20.0) if c.text.startswith("After 20 seconds"))
    assert claim([stays]).held
    assert not claim([stays, again]).held
