"""Fig. 4, Fig. 11 and Table 3: multi-circle formations (Sec. II-E, III-D).

Needs the multi-circle feature (``flockform.terms.rings``, ``flockform.scenario.features.rings``
and the built-in ``multi-circle-*`` scenarios); listed as not available without it.
"""

from __future__ import annotations

import numpy as np
from matplotlib.patches import Circle

from ...params import ShapeParams
from ...potentials import sigma_norm_scalar
from ...scenario.features.rings_config import robust_ring_overrides
from ..model import Budget, Claim, ExperimentResult, Reading, Table, Viewer
from ..panels import new_figure, render
from ..registry import experiment
from ..runs import run_for_report, run_record
from ..viewer import viewer_payload

SHAPES = ("triangle", "pentagon", "hexagon")

#: Table 3 of the paper: c1α, c2α, c1γ, c2γ, d, κ, d_L2, d_L3, d_L4, d_ε, SW, N.
PAPER_TABLE3 = {
    "triangle": (6.6, 2.4, 4.3, 11.2, 8.6603, 1.07, 15.3696, 24.9362, 35.9237, 1.5, 110, 58),
    "pentagon": (6.1, 2.8, 4.9, 12.7, 5.8779, 1.09, 13.2074, 20.6509, 29.0499, 0.9, 75, 72),
    "hexagon": (5.9, 2.3, 5.2, 13.3, 5.0, 1.1, 11.2349, 17.5667, 23.9169, 1.0, 70, 72),
}
_T3_COLUMNS = ("", "c1α", "c2α", "c1γ", "c2γ", "d", "κ", "d_L2", "d_L3", "d_L4", "d_ε", "SW", "N")

_READINGS = (
    Reading("Each ring's radius follows from eq. 8 at the common spacing d; cut-offs r_Li = d_Li cos(π/N_i) + (√3/2) d − d_ε "
            "(eqs. 11–12).", "docs/report.md#ring-geometry"),
    Reading("Table 3's SW column is read as steps of dt = 0.1 s (SW = 110 → ts = 11 s); read as seconds, the fourth ring "
            "would never switch on within T = 200 s.", "docs/report.md#switching-steps"),
    Reading("The 'minimum adjacent distance' is the smallest distance between angular neighbours on the same ring, relative "
            "to d, over the frames after the rings have had time to settle (the random start excluded; both are shown).",
            "docs/report.md#min-adjacent"),
)


@experiment("piecewise-functions", "Piecewise leader action and potential for five circles", "Fig. 4",
            modules=("flockform.terms.rings",), order=4)
def piecewise_functions(budget: Budget) -> ExperimentResult:
    """Fig. 4: eq. 9 with radii 5, 10, 15, 20, 25 and cut-offs at κ = 1.2 times the first four radii."""
    from ...terms.rings import phi_alpha_L_piecewise, psi_alpha_L_piecewise

    sp = ShapeParams()
    radii = np.array([5.0, 10.0, 15.0, 20.0, 25.0])
    cutoffs = 1.2 * radii[:-1]
    amps = np.ones(4)
    d_aL, r_aL = sigma_norm_scalar(radii, sp.eps_L), sigma_norm_scalar(cutoffs, sp.eps_L)
    dist = np.linspace(0.0, 32.0, 6401)
    z = sigma_norm_scalar(dist, sp.eps_L)
    act = phi_alpha_L_piecewise(z, d_aL, r_aL, amps, sp.a_L, sp.b_L, sp.a_sigma_L)
    pot = psi_alpha_L_piecewise(z, d_aL, r_aL, amps, sp.a_L, sp.b_L, sp.a_sigma_L)
    fig = new_figure(8.0, 3.0)
    ax1, ax2 = fig.subplots(1, 2)
    for ax, y, title in ((ax1, act, "(a) action function φ_αL"), (ax2, pot, "(b) potential function ψ_αL")):
        ax.plot(dist, y)
        for r in radii:
            ax.axvline(r, color="tab:green", ls="--", lw=0.6)
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel("z (distance to the leader)")
        ax.set_title(title, fontsize=10)
    f4 = render(fig, "fig4-piecewise-functions", "Fig. 4: piecewise leader action (eq. 9) and potential for five circles "
                "(radii 5–25, cut-offs at 1.2 × the first four radii, a_i = 1).")
    step = dist[1] - dist[0]
    zeros = []
    for r in radii:
        near = np.abs(dist - r) <= 2 * step
        zeros.append(float(np.max(np.abs(act[near]))))
    peaks = [float(np.max(act[(dist > lo) & (dist < hi)])) for lo, hi in zip(radii[:-1], cutoffs)]
    before_cut = [float(abs(act[np.searchsorted(dist, c) - 1])) for c in cutoffs]
    claims = (
        Claim("The circles have radii 5, 10, 15, 20 and 25: the action function vanishes at each.", "φ_αL(d_Li) = 0",
              f"max |φ_αL| within two grid steps of each radius: {max(zeros):.3g}", max(zeros) < 0.05,
              "|φ_αL| < 0.05 within ±2 grid steps of every radius"),
        Claim("The first four circles have a cut-off with κ = 1.2.", "φ_αL → 0 at 6, 12, 18, 24 (from inside)",
              "|φ_αL| just inside each cut-off: " + ", ".join(f"{v:.3g}" for v in before_cut), max(before_cut) < 0.05,
              "|φ_αL| < 0.05 one grid step inside each cut-off"),
        Claim("The action function amplitude for long distances decreases (with a_i = 1).", "decreasing",
              "peak attraction on rings 1–4: " + ", ".join(f"{p:.3f}" for p in peaks), bool(np.all(np.diff(peaks) < 0)),
              "peak of each piece smaller than the previous"),
    )
    return ExperimentResult(figures=(f4,), claims=claims, readings=(_READINGS[0],),
                            records={"radii": radii.tolist(), "cutoffs": cutoffs.tolist(), "amplitudes": amps.tolist()})


def _run_shape(shape: str, budget: Budget):
    from ...metrics.rings import ring_frames
    from ...scenario.features.rings import ring_plan

    res = run_for_report(f"multi-circle-{shape}", budget)
    plan = ring_plan(res.config)
    return res, plan, ring_frames(res.trajectory.member(0), plan)


def _fig11(runs):
    fig = new_figure(12.0, 10.0)
    axes = fig.subplots(3, 3)
    for k, (shape, (res, plan, fr)) in enumerate(runs.items()):
        traj = res.trajectory.member(0)
        q, lead = traj.q[-1, 0], traj.leader_q[-1]
        ax = axes[0, k]
        ax.plot(traj.leader_q[:, 0], traj.leader_q[:, 1], "k:", lw=0.8)
        for r in plan.radii:
            ax.add_patch(Circle(lead, r, fill=False, ls="--", color="tab:green"))
        ax.scatter(q[:, 0], q[:, 1], s=10, c=fr.ring[-1, 0], cmap="tab10", vmin=0, vmax=9, zorder=3)
        ax.scatter(*lead, s=20, color="k")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"({'abc'[k]}) {shape.capitalize()}, t = {traj.t[-1]:.0f} s", fontsize=9)
        ax = axes[1, k]
        ax.plot(traj.t, fr.dist[:, 0], lw=0.5)
        for r in plan.radii:
            ax.axhline(r, color="k", ls="--", lw=0.8)
        ax.set_title(f"({'def'[k]}) {shape.capitalize()}: distances to the leader", fontsize=9)
        ax.set_xlabel("t [s]")
        ax = axes[2, k]
        ax.plot(traj.t, fr.adjacent[:, 0], lw=0.5)
        ax.axhline(plan.spacing, color="k", ls="--", lw=1.0, label="d")
        ax.axhline(0.7 * plan.spacing, color="tab:red", ls=":", lw=1.0, label="0.7 d (paper's worst case)")
        # the claim is about the 0.7 d region: far-off agents (up to ~100) would squash it
        ax.set_ylim(0.0, 2.0 * plan.spacing)
        ax.legend(fontsize=7)
        ax.set_title(f"({'ghi'[k]}) {shape.capitalize()}: adjacent distances (axis to 2 d)", fontsize=9)
        ax.set_xlabel("t [s]")
    return render(fig, "fig11-multi-circle", "Fig. 11: four-circle formations (triangle, pentagon, hexagon): final formation "
                  "(colour = ring), distances to the leader, adjacent distances on each ring.")


def _table3(runs) -> tuple[Table, Table]:
    rows, geo = [], []
    for shape, (res, plan, _) in runs.items():
        cfg = res.config
        g = cfg.gains
        ours = (g.c1_alpha, g.c2_alpha, g.c1_gamma, g.c2_gamma, plan.spacing, cfg.shape.kappa, *plan.radii[1:4],
                cfg.rings.d_eps, cfg.rings.switch_steps, plan.total)
        rows.append((f"{shape}: paper",) + tuple(f"{v:g}" for v in PAPER_TABLE3[shape]))
        rows.append((f"{shape}: ours",) + tuple(f"{v:.4f}".rstrip("0").rstrip(".") for v in ours))
        for i, row in enumerate(plan.table()):
            geo.append((shape, str(row["ring"]), str(row["count"]), f"{row['radius']:.4f}",
                        "—" if row["cutoff"] is None else f"{row['cutoff']:.4f}", f"{row['spacing']:.4f}"))
    return (Table("Table 3: parameters, paper vs ours", _T3_COLUMNS, tuple(rows)),
            Table("Table 3 geometry from the ring planner (eqs. 8, 11–12)", ("shape", "ring", "agents", "radius", "cut-off r_L", "spacing"),
                  tuple(geo)))


@experiment("multi-circle", "Multi-circle formations", "Fig. 11, Table 3",
            scenarios=tuple(f"multi-circle-{s}" for s in SHAPES), modules=("flockform.scenario.features.rings", "flockform.metrics.rings"), order=11)
def multi_circle(budget: Budget) -> ExperimentResult:
    """Sec. III-D: four rings around the leader for 3, 5 and 6 agents on the first ring."""
    runs = {s: _run_shape(s, budget) for s in SHAPES}
    claims = []
    for shape, (res, plan, _) in runs.items():
        paper = PAPER_TABLE3[shape]
        geo_ok = abs(plan.spacing - paper[4]) <= 1e-4 and np.allclose(plan.radii[1:4], paper[6:9], atol=1e-4) and plan.total == paper[11]
        claims.append(Claim(f"{shape.capitalize()}: spacing, radii and number of agents of Table 3.",
                            f"d = {paper[4]:g}, radii {paper[6]:g} / {paper[7]:g} / {paper[8]:g}, N = {paper[11]}",
                            f"d = {plan.spacing:.4f}, radii " + " / ".join(f"{r:.4f}" for r in plan.radii[1:4]) + f", N = {plan.total}",
                            geo_ok, "within 1e-4 of Table 3, N equal"))
        m = res.metrics
        done = sum(bool(x["rings_complete"]) for x in m)
        settled = sum(bool(x["rings_settled"]) for x in m)
        err = max(x["final_leader_distance_max_error"] for x in m)
        tol = m[0]["ring_tolerances"]
        claims.append(Claim(f"{shape.capitalize()}: all agents are finally placed at the desired distances of the leader.",
                            "every ring complete, agents on their circles",
                            f"rings settled in {settled}/{len(m)} seeds (complete at the end in {done}); largest final radius error {100 * err:.1f} %",
                            settled == len(m),
                            f"rings_settled in every seed: counts, radius within {tol['radius_tol']:g} d, per-ring spacing within "
                            f"{tol['spacing_tol']:g} d and speed below {tol['speed_tol']:g} d/s relative to the leader, held to the end "
                            f"for at least {tol['hold_s']:g} s"))
        late = [x["min_adjacent_distance_ratio"] for x in m]
        every = min(x["min_adjacent_distance_ratio_all_frames"] for x in m)
        after = m[0]["ring_tolerances"]["settled_after_s"]
        ratio = None if None in late else min(late)
        ours = (f"{ratio:.3f} d from t = {after:g} s" if ratio is not None else f"no frame after t = {after:g} s") + \
            f" (worst over seeds; {every:.3f} d over every frame, random start included)"
        claims.append(Claim(f"{shape.capitalize()}: the minimum adjacent distance in bad conditions is approximately 70 % of d, "
                            "so collision avoidance is guaranteed.", "≈ 0.7 d", ours, ratio is not None and ratio >= 0.6,
                            f"≥ 0.6 d from t = {after:g} s on (the paper's ≈ 0.7 d, read off a plot, less 0.1)"))
    t3, geo = _table3(runs)
    viewers = tuple(Viewer(f"multi-circle-{s}, seed {r[0].seeds[0]}", viewer_payload(r[0].trajectory, 0, circles=r[1].radii.tolist(), follow=True))
                    for s, r in runs.items())
    return ExperimentResult(figures=(_fig11(runs),), claims=tuple(claims), tables=(t3, geo), viewers=viewers, readings=_READINGS,
                            records={s: run_record(r[0]) for s, r in runs.items()})


#: The ring methods the rate experiment compares: (label, scenarios, overrides).
RATE_METHODS: tuple[tuple[str, tuple[str, ...], dict], ...] = (
    ("paper: eq. 10 switching", tuple(f"multi-circle-{s}" for s in SHAPES), {}),
    ("robust ranked rings", tuple(f"multi-circle-{s}" for s in SHAPES), robust_ring_overrides()),
    ("authors' variant, their start", tuple(f"multi-circle-{s}-authors" for s in SHAPES) + ("authors-multi-circle-3-14-25-36",), {}),
)


def _wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of k/n."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _rate_run(name: str, overrides: dict, budget: Budget, chunk: int = 250) -> list[dict]:
    """Ring metrics of seeds 0 … rate_seeds − 1, in batches of ``chunk`` on the compiled α term."""
    seeds = list(range(budget.rate_seeds))
    out = []
    for k in range(0, len(seeds), chunk):
        b = Budget(seeds=tuple(seeds[k : k + chunk]), time_scale=budget.time_scale, rate_seeds=budget.rate_seeds)
        out.extend(run_for_report(name, b, {"simulation.backend": "numba"} | overrides).metrics)
    return out


@experiment("multi-circle-rates", "Multi-circle formations from random starts: paper, robust and the authors' variant", "Sec. III-D, Table 3",
            scenarios=tuple(f"multi-circle-{s}" for s in SHAPES), modules=("flockform.scenario.features.rings", "flockform.terms.ring_actions"), order=12)
def multi_circle_rates(budget: Budget) -> ExperimentResult:
    """Rings settled over many seeds: the paper's switching from N(0, 60²), the robust ring method, the authors' variant."""
    rows, claims, records = [], [], {}
    for label, scenarios, overrides in RATE_METHODS:
        for name in scenarios:
            m = _rate_run(name, overrides, budget)
            n = len(m)
            ok = [x for x in m if x["rings_settled"]]
            lo, hi = _wilson(len(ok), n)
            after = [x["min_adjacent_distance_ratio_after_settle"] for x in ok]
            worst = min(after) if after else None
            times = [x["time_to_settle_s"] for x in ok]
            rows.append((label, name, f"{len(ok)}/{n} ({100 * len(ok) / n:.1f} %)", f"{100 * lo:.1f}–{100 * hi:.1f} %",
                         f"{sum(bool(x['rings_complete']) for x in m)}/{n}", "–" if not times else f"{np.median(times):.0f} / {max(times):.0f}",
                         "–" if worst is None else f"{worst:.3f}"))
            records[f"{label} | {name}"] = {"seeds": [0, n - 1], "settled": len(ok), "n": n, "wilson95": [lo, hi], "worst_min_adjacent_after_settle": worst,
                                             "overrides": overrides}
            shape = name.removeprefix("multi-circle-")
            ours = f"rings settled in {len(ok)}/{n} seeds ({100 * len(ok) / n:.1f} %, 95 % CI {100 * lo:.1f}–{100 * hi:.1f} %)"
            claims.append(Claim(f"{label}, {shape}: the rings form (every ring complete, on its radius, evenly spaced, at rest).",
                                "all rings formed", ours, n > 0 and len(ok) / n >= 0.99,
                                f"rings_settled (tolerances of [rings]) in >= 99 % of seeds 0–{n - 1}, within the scenario's "
                                f"{'run' if budget.time_scale == 1 else 'shortened run'}"))
            if label.startswith("robust"):
                claims.append(Claim(f"{label}, {shape}: the minimum adjacent distance after the rings settle is about 0.7 d or more.",
                                    "≈ 0.7 d", "no seed settled" if worst is None else f"{worst:.3f} d (worst settled seed)",
                                    worst is not None and worst >= 0.7, "≥ 0.7 d in every settled seed, from its time to settle on"))
    table = Table("Rings settled over seeds (rings_settled: counts, radius, per-ring spacing and speed held to the end)",
                  ("method", "scenario", "settled", "95 % Wilson", "complete at the end", "time to settle median / max [s]", "min adjacent / d after settling"),
                  tuple(rows), note="docs/multicircle.md gives the same table over seeds 0–999 (scripts/ring_study.py).")
    return ExperimentResult(claims=tuple(claims), tables=(table,), readings=_READINGS[2:], records=records)
