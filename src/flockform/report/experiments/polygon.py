"""Fig. 7: polygon formation of eight agents while five fail (Sec. III-B)."""

from __future__ import annotations

import numpy as np

from ...geometry import polygon_spacing
from ...scenario.runner import reformation_report
from ..model import Budget, Claim, ExperimentResult, Reading, Table, Viewer
from ..panels import adjacent_distance_panel, paper_layout
from ..registry import experiment
from ..runs import run_for_report, run_record
from ..viewer import viewer_payload

_READINGS = (
    Reading("A failed agent is removed from the formation (it no longer acts as a neighbour); failures are detected at once "
            "and N in eq. 8 is updated (Assumption 3).", "docs/report.md#failures"),
    Reading("The paper gives no failure times: five are drawn per seed, uniformly in [25, 100] s, at least 12 s apart.",
            "docs/report.md#failure-times"),
    Reading("'The polygon formation is formed' is read as: every alive agent within 2 % of d_L from the leader and every "
            "angular gap within 5 % of d(t).", "docs/report.md#formed"),
    Reading("Semi-implicit Euler at dt = 0.1 s (explicit Euler leaves a bounded ~3 % chatter with these gains).",
            "docs/report.md#integration"),
)


def _fig7(traj, config):
    """Fig. 7 layout: snapshots (a)–(e), adjacent distances (f), desired distance d(t) (g)."""
    fail_times = sorted(e["time_s"] for e in traj.events if e["kind"] == "fail")
    times = [traj.t[0]] + [fail_times[k] - traj.dt for k in (0, 2, 4) if k < len(fail_times)] + [traj.t[-1]]

    def desired(ax):
        ax.step(traj.t, traj.spacing[:, 0], where="post", color="k")
        for t in fail_times:
            ax.axvline(t, color="tab:red", lw=0.6, ls=":")
        ax.set_ylim(0.0, 1.1 * float(traj.spacing.max()))
        ax.set_xlabel("t [s]")
        ax.set_ylabel("d(t), eq. 8")

    wide = [("distances between adjacent agents", lambda ax: adjacent_distance_panel(ax, traj, config)),
            ("desired distance, updated at each failure", desired)]
    if len(times) < 5:  # a run shorter than the failures: evenly spaced snapshots
        times = list(np.linspace(traj.t[0], traj.t[-1], 5))
    return paper_layout(traj, times, wide, "fig7-polygon-failures", "Fig. 7: eight agents, five failures, moving leader from 20 s. "
                        "(a)–(e) snapshots (× = failed agent), (f) adjacent distances vs d(t), (g) d(t) of eq. 8.",
                        config=config)


def _phase_claims(phases_by_seed: list[list[dict]], d_L: float) -> list[Claim]:
    n_seeds = len(phases_by_seed)
    counts = sorted({p["n_agents"] for ph in phases_by_seed for p in ph}, reverse=True)
    claims = []
    for n in counts:
        rows = [p for ph in phases_by_seed for p in ph if p["n_agents"] == n]
        d_eq8 = float(polygon_spacing(n, d_L))
        spacing_ok = all(abs(p["spacing"] - d_eq8) <= 1e-9 * d_eq8 for p in rows)
        formed = [p for p in rows if p["formed"]]
        times = [p["time_to_form_s"] for p in formed]
        when = "initially" if n == max(counts) else "after a failure"
        settled = [p for p in rows if p.get("settled")]
        ours = f"d in force = {rows[0]['spacing']:.4f}; formed in {len(formed)}/{n_seeds} seeds"
        if times:
            ours += f", {np.median(times):.1f} s median (max {max(times):.1f} s) after N changed"
        ours += f"; settled (formed and at rest relative to the leader for 5 s) in {len(settled)}/{n_seeds} seeds"
        claims.append(
            Claim(
                f"With N = {n} ({when}) the agents form a regular polygon at the eq. 8 spacing.",
                f"formed, d = 2 sin(π/{n})·{d_L:g} = {d_eq8:.4f}",
                ours,
                spacing_ok and len(formed) == n_seeds == len(rows),
                "d equals eq. 8 and the polygon is formed in every seed before N changes again",
            )
        )
    return claims


@experiment("polygon-failures", "Polygon formation with failed agents", "Fig. 7", scenarios=("polygon-failures",), order=7)
def polygon_failures(budget: Budget) -> ExperimentResult:
    """Sec. III-B: the polygon re-forms at the eq. 8 spacing after each of five failures (N = 8 … 3)."""
    res = run_for_report("polygon-failures", budget)
    traj = res.trajectory
    phases = [reformation_report(traj, b) for b in range(traj.batch_size)]
    claims = _phase_claims(phases, res.config.shape.d_L)
    table = Table(
        f"Phases of seed {res.seeds[0]}",
        ("N", "d (eq. 8)", "from [s]", "to [s]", "formed", "time to form [s]", "settled", "time to settle [s]"),
        tuple(
            (str(p["n_agents"]), f"{p['spacing']:.4f}", f"{p['start_s']:.1f}", f"{p['end_s']:.1f}", "yes" if p["formed"] else "no",
             "—" if p["time_to_form_s"] is None else f"{p['time_to_form_s']:.1f}", "yes" if p["settled"] else "no",
             "—" if p["time_to_settle_s"] is None else f"{p['time_to_settle_s']:.1f}")
            for p in phases[0]
        ),
    )
    member = traj.member(0)
    return ExperimentResult(
        figures=(_fig7(member, res.config),),
        claims=tuple(claims),
        tables=(table,),
        viewers=(Viewer(f"polygon-failures, seed {res.seeds[0]}", viewer_payload(traj, 0)),),
        readings=_READINGS,
        records=run_record(res) | {"phases": phases},
    )
