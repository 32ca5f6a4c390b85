"""Every lead tried for the robust mode, measured the same way (docs/robust.md, "Leads").

Each variant is a minimal scenario naming a law plus dotted overrides
(:func:`flockform.formed_study.case_config`); each case runs its seeds in one
fused batch and reports the settled rate at T = 30 s with its 95 % Wilson
interval and the closest pair after 5 s relative to d. The default seeds are
tuning seeds (1 000 000 …), never the seeds the study reports.

Usage: python scripts/robust_leads.py [--seeds 1000000:1001000] [--cases s8,s12,s31,e8,e31,x31] [--t-final 30] [--median] [--only TEXT | --exact NAME]

``--median`` adds the median time to settle (s, from t = 0) to each cell.

A case is ``s`` (semi-implicit, stationary leader), ``e`` (explicit Euler,
stationary), ``m`` (semi-implicit, leader 2 m/s from 10 s) or ``x`` (explicit
Euler, leader 2 m/s) followed by N.
"""

from __future__ import annotations

import argparse
import time

from flockform.formed_study import CaseResult, case_config, run_case

#: (name, law, overrides). The robust ablations switch one part of the bundle
#: back: c2_gamma_tangential = 3 equals the isotropic c2γ = 3.
VARIANTS: list[tuple[str, str, dict]] = [
    ("paper law, Sec. III-B gains", "paper", {}),
    ("paper: c2γ 8 → 1, c1γ 6.5 → 13", "paper", {"gains.c2_gamma": 1.0, "gains.c1_gamma": 13.0}),
    ("paper: c2γ 8 → 1, b_L 3 → 10", "paper", {"gains.c2_gamma": 1.0, "shape.b_L": 10.0}),
    ("paper: b_L 3 → 10", "paper", {"shape.b_L": 10.0}),
    ("paper gains, authors' α sigmoid", "paper", {"model.alpha_sigmoid": "authors"}),
    ("authors' law (all four deviations), paper gains", "authors", {}),
    ("authors' α sigmoid, b_L = 10, c2α = 4, c1γ = 6, c2γ = 3", "paper",
     {"model.alpha_sigmoid": "authors", "shape.b_L": 10.0, "gains.c2_alpha": 4.0, "gains.c1_gamma": 6.0, "gains.c2_gamma": 3.0}),
    ("robust without the split damping (c2γ_t = c2γ = 3)", "robust", {"model.c2_gamma_tangential": 3.0}),
    ("robust without the unit-vector repulsion", "robust", {"model.alpha_unit_repulsion": False}),
    ("robust without the leader feedforward", "robust", {"model.leader_feedforward": False}),
    ("robust without the Euler look-ahead", "robust", {"model.euler_lookahead": False}),
    ("robust with c1α fixed at its N = 8 value (no rule of N)", "robust", {"gains.c1_alpha": 2.5759841013614606}),
    ("robust with b = 5 (a = b)", "robust", {"shape.b": 5.0}),
    ("robust", "robust", {}),
]


def _seeds(text: str) -> list[int]:
    lo, hi = (int(v) for v in text.split(":"))
    return list(range(lo, hi))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1000000:1001000", help="START:END (END excluded)")
    ap.add_argument("--cases", default="s8,s12,s31,e8,e31,x31")
    ap.add_argument("--only", default=None, help="run only variants whose name contains this text")
    ap.add_argument("--exact", default=None, help="run only the variant of exactly this name")
    ap.add_argument("--t-final", type=float, default=30.0, help="run length, s (default 30)")
    ap.add_argument("--median", action="store_true", help="add the median time to settle to each cell")
    args = ap.parse_args()
    seeds = _seeds(args.seeds)
    cases = [(c[0], int(c[1:])) for c in args.cases.split(",")]
    head = "| variant | " + " | ".join(f"{'semi' if k in 'sm' else 'Euler'}{', 2 m/s' if k in 'mx' else ''} N={n}" for k, n in cases) + " |"
    print(head)
    print("|---|" + "---|" * len(cases))
    started = time.perf_counter()
    for name, law, overrides in VARIANTS:
        if (args.only and args.only not in name) or (args.exact and args.exact != name):
            continue
        cells = []
        for kind, n in cases:
            integrator = "semi-implicit" if kind in "sm" else "euler"
            speed = 2.0 if kind in "mx" else 0.0
            cfg = case_config(law, n, integrator, speed, args.t_final, overrides=overrides)
            r = CaseResult.from_runs(dict(mode=law, n=n, integrator=integrator, leader_speed=speed, t_final=args.t_final), *run_case(cfg, seeds))
            cell = f"{r.settled}/{r.seeds} ({100 * r.ci_low:.1f}–{100 * r.ci_high:.1f} %), {r.min_closest_pair_ratio:.2f} d"
            if args.median:
                cell += f", {r.median_time_to_settle_s} s" if r.median_time_to_settle_s is not None else ", – s"
            cells.append(cell)
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    print(f"\nseeds {args.seeds}, T = {args.t_final:g} s, dt = 0.1 s; cell: settled/seeds (95 % Wilson CI), closest pair after 5 s / d"
          f"{', median time to settle' if args.median else ''}; "
          f"{time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
