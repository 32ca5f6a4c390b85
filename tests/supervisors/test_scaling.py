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
from flockform.supervisors.scaling import (
    AuthorsScalingSupervisor,
    ScalingConfig,
    ScalingSupervisor,
    large_obstacles,
    neighbour_clusters,
    scaling_choice,
    single_obstacle,
)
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


# ---------------------------------------------------------------- the authors' supervisor (docs/authors.md, item 6)


def _authors(field, batch=1, **cfg):
    params = BatchParams.from_params(ControllerParams(), batch=batch)
    beta = BetaSettings(nominal_spacing=np.full(batch, SPACING))
    return AuthorsScalingSupervisor(field, beta, params, ScalingConfig(supervisor="authors", **cfg))


def _radii(sup, positions, steps, dt=0.1):
    """d_L each step's control sees and the events, for ``positions(k)`` of shape (B, N, 2) at step k."""
    batch = positions(0).shape[0]
    formation = Formation.uniform(batch, D_L, N)
    memory = sup.start(State.at_rest(positions(0)), formation)
    radii, events = [], []
    for k in range(steps):
        q = positions(k)
        state = State(q=q, p=np.zeros_like(q), alive=np.ones(q.shape[:2], bool), t=k * dt)
        _, formation, ev, memory = sup.update(k * dt, state, formation, memory)
        radii.append(formation.d_L.copy())
        events.extend(ev)
    return np.array(radii), events


FAR = np.array([0.0, 100.0])  # the ring moved 100 m away: no obstacle in range


def test_authors_hold_100_steps_after_expanding_and_50_after_shrinking():
    """A still ring at the big obstacle (member 0) and far from it (member 1), confirm_steps = 1.

    Decided at step 0, the expansion acts at steps 1..100 (100 steps); the
    restore acts at step 101, where the trigger fires again, so the next
    expansion acts from step 102. Shrinking: steps 1..50, restore at 51, again from 52.
    """
    near_far = lambda k: np.stack([_ring(), _ring() + FAR])
    radii, events = _radii(_authors(BIG, batch=2, confirm_steps=1), near_far, steps=250)
    expected = [5.0] + [10.0] * 100 + [5.0] + [10.0] * 100 + [5.0] + [10.0] * 47
    assert radii[:, 0].tolist() == expected
    assert radii[:, 1].tolist() == [5.0] * 250
    first = [(e["kind"], e["batch"], round(e["time_s"], 6), round(e["decided_s"], 6), e["d_L"]) for e in events[:3]]
    assert first == [("expand", 0, 0.1, 0.0, 10.0), ("restore", 0, 10.1, 10.0, 5.0), ("expand", 0, 10.2, 10.1, 10.0)]
    assert events[0]["n_in_range"] == 3  # agents 11, 0, 1 (the comment above BIG)

    radii, events = _radii(_authors(GAP, confirm_steps=1), lambda k: _ring()[None], steps=150)
    assert radii[:, 0].tolist() == [5.0] + [2.5] * 50 + [5.0] + [2.5] * 50 + [5.0] + [2.5] * 47
    assert events[0]["n_in_range"] == 6  # agents 2-4 and 8-10

    radii, _ = _radii(_authors(BIG, confirm_steps=1, expand_hold_steps=3), lambda k: _ring()[None], steps=10)
    assert radii[:, 0].tolist() == [5.0, 10.0, 10.0, 10.0, 5.0, 10.0, 10.0, 10.0, 5.0, 10.0]


def test_authors_decision_acts_one_step_later_than_flockforms():
    # confirm_steps = 3: both decide at step 2; flockform's d_L changes at step 2, the authors' at step 3
    flock, _ = _run(_supervisor(BIG, confirm_steps=3), _ring(), steps=3)
    assert flock.d_L[0] == 10.0
    radii, events = _radii(_authors(BIG, confirm_steps=3), lambda k: _ring()[None], steps=4)
    assert radii[:, 0].tolist() == [5.0, 5.0, 5.0, 10.0]
    assert (round(events[0]["time_s"], 6), round(events[0]["decided_s"], 6)) == (0.3, 0.2)


def test_authors_decision_uses_the_state_of_its_own_step():
    """The ring is at the big obstacle at step 5 only: the expansion decided from that state acts at step 6."""
    only_at_5 = lambda k: (_ring() if k == 5 else _ring() + FAR)[None]
    radii, events = _radii(_authors(BIG, confirm_steps=1), only_at_5, steps=120)
    assert radii[:, 0].tolist() == [5.0] * 6 + [10.0] * 100 + [5.0] * 14
    assert [(e["kind"], round(e["time_s"], 6)) for e in events] == [("expand", 0.6), ("restore", 10.6)]
    # flockform's supervisor changes d_L in the step whose state triggered it
    sup = _supervisor(BIG, confirm_steps=1)
    formation, memory = Formation.uniform(1, D_L, N), None
    seen = []
    for k in range(7):
        _, formation, _, memory = sup.update(k * 0.1, State.at_rest(only_at_5(k)), formation, memory)
        seen.append(float(formation.d_L[0]))
    assert seen == [5.0] * 5 + [10.0, 10.0]


# A radius-4 circle (4 < d_L = 5: a side obstacle) 0.2 ahead of agent 0: agents
# 11, 0, 1 are in r' = 1.86 (agent 1 at (4.33, 2.5) is 5.47 - 4 = 1.47 from it,
# agent 2 at (2.5, 4.33) 7.98 - 4 = 3.98).
ONE_SMALL = _field([(5.0 + 0.2 + 4.0, 0.0)], [4.0])
# Two radius-5 circles (large) 0.2 beside agents 3 and 9: agents 2-4 and 8-10 in
# range (agent 2 is 6.38 - 5 = 1.38 from the upper one, agent 1 8.83 - 5 = 3.83).
TWO_LARGE = _field([(0.0, 5.0 + 0.2 + 5.0), (0.0, -(5.0 + 0.2 + 5.0))], [5.0, 5.0])


def test_authors_large_obstacles_expand_and_side_obstacles_shrink():
    ring = lambda k: _ring()[None]
    for field, kind in ((BIG, "expand"), (GAP, "shrink"), (ONE_SMALL, "shrink"), (TWO_LARGE, "expand")):
        _, events = _radii(_authors(field), ring, steps=5)
        assert [e["kind"] for e in events] == [kind], field.radii
    # flockform's 'obstacle' rule reads the two middle layouts the other way round:
    # one obstacle in front -> expand, two beside -> shrink, whatever their size
    for field, kind in ((ONE_SMALL, "expand"), (TWO_LARGE, "shrink")):
        _, events = _run(_supervisor(field, rule="obstacle"), _ring(), steps=5)
        assert [e["kind"] for e in events] == [kind]


def test_authors_counts_the_large_and_the_side_obstacles_apart():
    """Two agents at a large obstacle and two at a side one: 4 in range of some obstacle, but neither class reaches N/4 = 3."""
    large = (10.3 * np.cos(np.pi / 12), 10.3 * np.sin(np.pi / 12))  # R 5 toward 15°: agents 0, 1 at 5.62 - 5 = 0.62; 11, 2 at 7.63 - 5 = 2.63
    side = (6.3 * np.cos(13 * np.pi / 12), 6.3 * np.sin(13 * np.pi / 12))  # R 1 toward 195°: agents 6, 7 at 1.96 - 1 = 0.96; 5, 8 at 3.49
    field = _field([large, side], [5.0, 1.0])
    _, events = _radii(_authors(field), lambda k: _ring()[None], steps=10)
    assert events == []
    _, events = _run(_supervisor(field, rule="obstacle"), _ring(), steps=5)
    assert [(e["kind"], e["n_in_range"]) for e in events] == [("shrink", 4)]


def test_large_obstacles_are_circles_at_least_the_formation_radius():
    field = ObstacleField(
        tuple(Stationary(np.array([x, 0.0])) for x in (0.0, 20.0, 40.0)), np.array([5.0, 4.99, 10.0]),
        (Stationary(np.array([0.0, -50.0])),), np.array([[0.0, 1.0]]),
    )
    assert large_obstacles(field, np.array([5.0, 10.0])).tolist() == [[True, False, True, False], [False, False, True, False]]


def test_bad_authors_scaling_settings_name_the_field():
    with pytest.raises(ValueError, match="supervisor"):
        ScalingConfig(supervisor="matlab")
    with pytest.raises(ValueError, match="expand_hold_steps"):
        ScalingConfig(supervisor="authors", expand_hold_steps=0)
    with pytest.raises(ValueError, match="shrink_hold_steps"):
        ScalingConfig(supervisor="authors", shrink_hold_steps=0)
    with pytest.raises(ValueError, match="scaling.ramp_s must be 0 with scaling.supervisor = 'authors'"):
        ScalingConfig(supervisor="authors", ramp_s=1.0)
    with pytest.raises(ValueError, match="scaling.rearm must be 'immediate'"):
        ScalingConfig(supervisor="authors", rearm="leave")


def test_authors_size_scaling_expands_then_shrinks_with_the_authors_holds():
    res = run_scenario("authors-size-scaling", seeds=[0, 1])
    assert res.config.scaling.supervisor == "authors"
    for member, m in enumerate(res.metrics):
        ev = m["scaling_events"]
        kinds = [e["kind"] for e in ev]
        assert kinds[0] == "expand" and "shrink" in kinds
        assert "expand" not in kinds[kinds.index("shrink"):]  # the side obstacles come after the large one
        for change, back in zip(ev[::2], ev[1::2]):
            assert back["kind"] == "restore"
            steps = 100 if change["kind"] == "expand" else 50
            assert back["time_s"] - change["time_s"] == pytest.approx(steps * 0.1)
        raw = [e for e in res.trajectory.events if e.get("batch") == member and e["kind"] in ("expand", "shrink", "restore")]
        assert all(e["time_s"] - e["decided_s"] == pytest.approx(0.1) for e in raw)
