"""Figs. 8–10 and Table 2: obstacle avoidance (β-agents) and size scaling (Sec. III-C).

Needs the obstacle feature (built-in scenarios ``obstacles-moving-leader``,
``obstacles-stationary-leader``, ``size-scaling``); listed as not available in a
build without it.
"""

from __future__ import annotations

import numpy as np

from ...geometry import polygon_spacing
from ...metrics.formation import pairwise_distances
from ..model import Budget, Claim, ExperimentResult, Reading, Table, Viewer
from ..panels import adjacent_distance_panel, leader_distance_panel, min_distance_panel, paper_layout
from ..registry import experiment
from ..runs import run_for_report, run_record
from ..viewer import viewer_payload

#: Table 2 of the paper: c1α, c2α, c1β, c2β, c1γ, c2γ, N.
PAPER_TABLE2 = {
    "obstacles-moving-leader": ("First scenario", 6.6, 2.4, 15, 7, 4.3, 11.2, 10),
    "obstacles-stationary-leader": ("Second scenario", 6.1, 2.8, 15, 7, 4.9, 12.7, 10),
    "size-scaling": ("Size scaling", 5.9, 2.3, 15, 7, 5.2, 13.3, 12),
}
_GAINS = ("c1_alpha", "c2_alpha", "c1_beta", "c2_beta", "c1_gamma", "c2_gamma")

_READINGS = (
    Reading("The paper gives no obstacle positions; the layouts are designed so that each behaviour happens.",
            "docs/report.md#obstacle-layouts"),
    Reading("b_{i,k} of eq. 5 uses d_β (Olfati-Saber), not d_α as printed.", "docs/report.md#b-ik"),
)


def _beta_reading(cfg) -> Reading:
    """The β-agent settings this scenario runs with (the paper gives no d′ or r′)."""
    o = cfg.obstacles
    d_prime = f"d′ = {o.d_prime:g}" if o.d_prime is not None else f"d′ = {o.d_prime_ratio:g} d"
    return Reading(f"β-agents on circular obstacles follow Olfati-Saber 2006 eq. 40; the paper gives no d′ or r′: this scenario "
                   f"uses {d_prime}, r′ = {o.r_prime_ratio:g} d′, h_β = {o.h_beta:g}; "
                   + ("the safety filter (obstacles.safety = 'cbf', not in the paper) keeps agents out of obstacles."
                      if o.safety == "cbf" else "the β term alone (obstacles.safety = 'off', the paper)."), "docs/report.md#beta-agents")


def _scaling_reading(cfg) -> Reading:
    """The size-scaling rule as configured (Sec. II-D leaves trigger, choice and timing open)."""
    sc = cfg.scaling
    return Reading(f"Size scaling: trigger when ≥ {sc.trigger_fraction:g}·N agents are in an obstacle's range "
                   f"({sc.trigger_range}) for {sc.confirm_steps} steps; choice rule '{sc.rule}'; d_L × {sc.expand_factor:g} or "
                   f"× {sc.shrink_factor:g}, held {sc.hold_s:g} s, changed over a {sc.ramp_s:g} s ramp; re-arm '{sc.rearm}'.", "docs/report.md#size-scaling-rule")


def static_circles(cfg) -> list[dict]:
    """Static circular obstacles of a config as ``{"x", "y", "R", "range"}``.

    ``range`` is the radius around the centre within which an agent has a β-neighbour at the nominal
    spacing: ``R + r′`` with ``r′ = r_prime_ratio · d′``, d′ from :meth:`ObstaclesConfig.d_prime_at` and d from eq. 8.
    """
    obs = cfg.obstacles
    d = float(polygon_spacing(cfg.agents.n, cfg.shape.d_L))
    r_prime = obs.r_prime_ratio * obs.d_prime_at(d)
    return [{"x": c.center[0], "y": c.center[1], "R": c.radius, "range": c.radius + r_prime} for c in obs.circles if c.center is not None]


def _table2(cfg) -> Table:
    paper = PAPER_TABLE2[cfg.name]
    ours = [getattr(cfg.gains, g) for g in _GAINS] + [cfg.agents.n]
    return Table(
        "Table 2 (this scenario's row)",
        ("", "c1α", "c2α", "c1β", "c2β", "c1γ", "c2γ", "N"),
        ((f"paper: {paper[0]}",) + tuple(f"{v:g}" for v in paper[1:]), ("ours",) + tuple(f"{v:g}" for v in ours)),
    )


def _clearance_claim(metrics: list[dict]) -> Claim:
    worst = min(m["min_obstacle_clearance"] for m in metrics)
    return Claim("Obstacle avoidance is demonstrated: no agent enters an obstacle.", "no collision",
                 f"smallest clearance to an obstacle surface over {len(metrics)} seed(s): {worst:.3f}", worst > 0.0,
                 "smallest clearance > 0 in every seed")


def _formed_claim(text: str, metrics: list[dict]) -> Claim:
    n = sum(bool(m["formed"]) for m in metrics)
    n_settled = sum(bool(m.get("settled")) for m in metrics)
    return Claim(text, "formed", f"formed at the end in {n}/{len(metrics)} seeds; settled (formed and at rest relative to the leader for the last 5 s) in {n_settled}/{len(metrics)}", n == len(metrics), "formed at the final frame in every seed")


def _snapshot_times(traj, n: int) -> list[float]:
    return list(np.linspace(traj.t[0], traj.t[-1], n))


def _passage_times(traj, cfg) -> list[float]:
    """Four snapshot times that show a passage through the obstacles (Fig. 9).

    The start, the frame halfway to the closest approach, the closest approach of
    any agent to any obstacle surface, and the end: evenly spaced times would show
    the agents formed around the leader three times and miss the passage.
    """
    from ...metrics.obstacles import obstacle_clearance

    closest = np.nanmin(obstacle_clearance(cfg, traj)[:, 0], axis=(1, 2))
    k = int(np.nanargmin(closest))
    times = sorted({float(traj.t[0]), float(traj.t[k // 2]), float(traj.t[k]), float(traj.t[-1])})
    return times if len(times) == 4 else _snapshot_times(traj, 4)


def _run(name: str, budget: Budget):
    """The scenario's run, its static circles and its first member."""
    res = run_for_report(name, budget)
    return res, static_circles(res.config), res.trajectory.member(0)


def _result(res, circles, fig, claims, readings=()) -> ExperimentResult:
    """Figure, claims, the Table 2 row, one viewer (first seed), the readings and the run's provenance."""
    readings = (_beta_reading(res.config), *_READINGS, *readings)
    viewer = Viewer(f"{res.config.name}, seed {res.seeds[0]}", viewer_payload(res.trajectory, 0, obstacles=circles))
    return ExperimentResult(figures=(fig,), claims=tuple(claims), tables=(_table2(res.config),), viewers=(viewer,),
                            readings=readings, records=run_record(res))


@experiment("obstacles-moving-leader", "Obstacle avoidance with a moving leader", "Fig. 8, Table 2",
            scenarios=("obstacles-moving-leader",), order=8)
def obstacles_moving_leader(budget: Budget) -> ExperimentResult:
    """Fig. 8: ten agents follow the leader through the obstacle field; smallest distance between agents ≈ 2."""
    res, circles, member = _run("obstacles-moving-leader", budget)
    traj = res.trajectory
    moving = traj.t >= res.config.leader.t0 - 1e-9
    after = pairwise_distances(traj.q[moving], traj.alive[moving]).min(axis=(0, 2, 3)) if moving.any() else np.array([np.nan])
    smallest = float(np.min(after))
    fig = paper_layout(member, _snapshot_times(member, 5),
                       [("distances to the leader", lambda ax: leader_distance_panel(ax, member, res.config)),
                        ("smallest distance between agents", lambda ax: min_distance_panel(ax, member, reference=2.0))],
                       "fig8-obstacles-moving-leader", "Fig. 8: first obstacle scenario, N = 10, d = 3.0902, moving leader.",
                       obstacles=circles, config=res.config)
    claims = (
        _clearance_claim(res.metrics),
        Claim("The smallest distance between agents is 2 (Fig. 8g), with d = 3.0902.", "2",
              f"{smallest:.3f} (smallest over seeds, from the time the leader moves)", abs(smallest - 2.0) <= 0.3,
              "within ±0.3 of 2 (the paper's value is read off a plot)"),
        Claim("…so the agents do not collide with each other.", "no collision", f"smallest distance {smallest:.3f}", smallest > 0.0,
              "smallest distance > 0"),
    )
    return _result(res, circles, fig, claims)


@experiment("obstacles-stationary-leader", "Obstacle avoidance with a stationary leader", "Fig. 9, Table 2",
            scenarios=("obstacles-stationary-leader",), order=9)
def obstacles_stationary_leader(budget: Budget) -> ExperimentResult:
    """Fig. 9: the agents start beyond the obstacles and pass them to reach the stationary leader."""
    res, circles, member = _run("obstacles-stationary-leader", budget)
    fig = paper_layout(member, _passage_times(member, res.config),
                       [("distances to the leader", lambda ax: leader_distance_panel(ax, member, res.config)),
                        ("distances between adjacent agents", lambda ax: adjacent_distance_panel(ax, member, res.config))],
                       "fig9-obstacles-stationary-leader", "Fig. 9: second obstacle scenario, N = 10, stationary leader.",
                       obstacles=circles, config=res.config)
    claims = (_clearance_claim(res.metrics),
              _formed_claim("The agents reach the leader after passing through the obstacles and form the polygon.", res.metrics))
    return _result(res, circles, fig, claims)


def _scaling_claims(metrics: list[dict], nominal: float, hold_s: float) -> list[Claim]:
    def first(events, kind, after=-np.inf):
        return next((e for e in events if e["kind"] == kind and e["time_s"] > after), None)

    n = len(metrics)
    doubled = restored1 = halved = restored2 = 0
    detail = []
    for m in metrics:
        ev = m["scaling_events"]
        exp = first(ev, "expand")
        if exp is not None and abs(exp["d_L"] - 2 * nominal) <= 1e-9 * nominal:
            doubled += 1
            back = first(ev, "restore", exp["time_s"])
            stays = back is not None and next((e["kind"] for e in ev if e["time_s"] > back["time_s"]), "shrink") == "shrink"
            if back is not None and abs(back["d_L"] - nominal) <= 1e-9 * nominal and abs(back["time_s"] - exp["time_s"] - hold_s) <= 0.5 and stays:
                restored1 += 1
        shr = first(ev, "shrink")
        if shr is not None and abs(shr["d_L"] - nominal / 2) <= 1e-9 * nominal:
            halved += 1
            if first(ev, "restore", shr["time_s"]) is not None:
                restored2 += 1
        detail.append(", ".join(f"{e['kind']} {e['time_s']:.1f} s → d_L {e['d_L']:g}" for e in ev) or "no events")

    def ours(word: str, k: int) -> str:
        return f"{word} in {k}/{n} seeds; events of the first seed: {detail[0]}"

    return [
        Claim("The radius of the formation is doubled at the large obstacle (Fig. 10).", f"d_L: {nominal:g} → {2 * nominal:g}",
              ours("doubled", doubled), doubled == n, "an expand event to 2·d_L in every seed"),
        Claim("After 20 seconds and passing the obstacle, the radius returns to the first state.", f"restore to {nominal:g} after 20 s, and stays",
              ours("restored after the hold time and stayed", restored1), restored1 == n,
              f"a restore to d_L {hold_s:g} s (±0.5 s) after the expansion, and no further expansion before the shrink "
              "(the radius returns and stays), in every seed"),
        Claim("When agents reach the side obstacles, the formation radius is halved.", f"d_L: {nominal:g} → {nominal / 2:g}",
              ours("halved", halved), halved == n, "a shrink event to d_L/2 in every seed"),
        Claim("After passing the side obstacles, the radius returns to the first state.", "restored",
              ours("restored after the shrink", restored2), restored2 == n, "a restore event after the shrink, in every seed"),
    ]


@experiment("size-scaling", "Size scaling of the formation", "Fig. 10, Table 2", scenarios=("size-scaling",), order=10)
def size_scaling(budget: Budget) -> ExperimentResult:
    """Fig. 10: N = 12 expands (×2) at an obstacle as large as the formation, shrinks (×½) between side obstacles."""
    res, circles, member = _run("size-scaling", budget)
    cfg = res.config
    events = [e for e in member.events if e["kind"] in ("expand", "shrink", "restore")]

    def radius(ax):
        ax.step(member.t, member.d_L[:, 0], where="post", color="k", label="desired d_L(t)")
        for e in events:
            ax.axvline(e["time_s"], color={"expand": "tab:blue", "shrink": "tab:purple"}.get(e["kind"], "tab:green"), ls=":", lw=0.8)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("formation radius d_L")
        ax.legend(fontsize=7)

    fig = paper_layout(member, _snapshot_times(member, 5),
                       [("desired radius with scaling events", radius),
                        ("distances to the leader", lambda ax: leader_distance_panel(ax, member, res.config))],
                       "fig10-size-scaling", "Fig. 10: size scaling, N = 12, d = 2.5882.", obstacles=circles, config=res.config)
    claims = [_clearance_claim(res.metrics)] + _scaling_claims(res.metrics, cfg.shape.d_L, cfg.scaling.hold_s)
    return _result(res, circles, fig, claims, readings=(_scaling_reading(cfg),))
