"""How often the moving-obstacle property of tests/terms/test_safety.py needs the filter's fallback (eq. S5).

Usage (from the repository root, which must be importable for ``tests``)::

    python scripts/safety_property_stats.py [EXAMPLES] [--stop-only]

Draws EXAMPLES (default 300) cases from the hypothesis strategy
``moving_layouts`` of the property test, runs each with the safety filter and
prints how many agent-steps the filter changed, how many of them used the
fallback (eq. S3 had no solution the closed-form QP found), in how many cases,
and the smallest clearance over every recorded step of the cases that stayed
bounded. ``--stop-only`` replaces the fallback by the earlier one (always stop
at the anchor) to show that the property then fails.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from flockform.terms import safety  # noqa: E402
import tests.terms.test_safety as prop  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("examples", nargs="?", type=int, default=300)
    ap.add_argument("--stop-only", action="store_true", help="use the stop at the anchor as the only fallback")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    if args.stop_only:
        safety.SafetyFilter.fallback_shift = lambda self, z, t_x, dt: np.zeros_like(z)
    counts = {"filtered": 0, "fallback": 0}
    solve = safety.safe_acceleration

    def counting(u_nom, normals, bounds, u_stop, tol):
        out = solve(u_nom, normals, bounds, u_stop, tol)
        counts["filtered"] += len(u_nom)
        counts["fallback"] += int(np.sum(np.all(out == u_stop, axis=1)))
        return out

    safety.safe_acceleration = counting
    cases = []

    @given(prop.moving_layouts())
    @settings(max_examples=args.examples, deadline=None, database=None, derandomize=True, suppress_health_check=list(HealthCheck))
    def run(case):
        field, q0, params, leader, dt, integrator, rate, d_L, steps = case
        before = counts["fallback"]
        clear = prop._run(field, q0, params, leader, dt, integrator, steps=steps, safety=True, rate=rate, d_L=d_L)
        cases.append((counts["fallback"] - before, float(clear.min()), bool(np.all(np.abs(clear) < 1e6))))

    run()
    bounded = [c for c in cases if c[2]]
    print(f"fallback: {'stop only' if args.stop_only else 'eq. S5'}; cases {len(cases)} ({len(bounded)} bounded)")
    print(f"agent-steps changed by the filter {counts['filtered']}, by the fallback {counts['fallback']}, in {sum(c[0] > 0 for c in cases)} cases")
    print(f"smallest clearance over the bounded cases {min(c[1] for c in bounded):.6g}; cases with an agent inside {sum(c[1] <= 0 for c in bounded)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
