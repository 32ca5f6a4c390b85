"""Where the optimiser's kernel spends its time (issue 16): displacements, pair lists and the parts of a member-step.

Run::

    python benchmarks/profile_optimize.py

1. Runs GWO on ``optimize-1`` (seed 0) for 1, 20, 100 and 300 generations,
   re-simulates each final population (30 candidates, 500 steps, every frame
   recorded) and prints: the in-range pairs per member-step (of 465), the
   median over steps of the largest agent displacement per step, and for
   skins 0.2, 0.4 and 0.6 m the mean pairs within ``r + s`` and the fraction of
   steps at which a pair list with that skin would be rebuilt under the rule
   "some agent moved more than s/2 since the last build" (the kernel's rule,
   the two largest displacements summing to ``s``, rebuilds less often).
2. On the final, formed states of 30 near-optimal candidates (the Sec. III-B
   gains × U(0.9, 1.1)), one thread, CPU time per member-step (best of 5): the
   plain all-pairs α loop (``alpha_member``), the pair-list α loop
   (``alpha_member_listed``, skins 0 and 0.5; the list is kept, the state does
   not move) and the γ term; and the block law for 29 pairs
   (``pair_coefficients``) per call.
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np
from numba import njit

from flockform.geometry import interaction_range
from flockform.optimize.problem import FormationProblem, simulate_batch
from flockform.optimize.run import load_checkpoint, make_spec, run_optimization
from flockform.params import BatchParams
from flockform.scenario.builtin import get_config
from flockform.state import State
from flockform.terms.kernels import alpha_constants, alpha_member, alpha_member_listed, gamma_member, member_coefficients, pair_coefficients, verlet_work


def displacements() -> None:
    tmp = tempfile.mkdtemp()
    print("| generation | diverged members | in-range pairs per member-step | median largest displacement per step (m) | r (m) | skin 0.2: listed pairs, rebuilt | skin 0.4 | skin 0.6 |")
    print("|---|---|---|---|---|---|---|---|")
    for g in (1, 20, 100, 300):
        run_optimization(make_spec("gwo", "optimize-1", seed=0, iterations=g, kernel="fused"), f"{tmp}/g{g}")
        alg = load_checkpoint(f"{tmp}/g{g}")["algorithm"]
        prob = alg.problem
        params = BatchParams.from_params(prob.decode(alg.pop.get("X")))
        state = State.at_rest(np.tile(prob._starts.q, (params.batch_size, 1, 1)))
        traj = simulate_batch(state, params, prob.cfg, record_every=1, kernel="fused")
        q = traj.q
        r = interaction_range(traj.spacing[0], params.kappa)
        disp = np.linalg.norm(np.diff(q, axis=0), axis=-1).max(axis=-1)
        iu = np.triu_indices(q.shape[2], 1)
        dist = np.linalg.norm(q[:, :, iu[0]] - q[:, :, iu[1]], axis=-1)
        cells = []
        for s in (0.2, 0.4, 0.6):
            listed = (dist < (r + s)[None, :, None]).sum(-1).mean()
            rebuilds = total = 0
            for b in range(q.shape[1]):
                ref = q[0, b]
                for k in range(1, q.shape[0]):
                    if np.linalg.norm(q[k, b] - ref, axis=-1).max() > s / 2:
                        rebuilds += 1
                        ref = q[k, b]
                    total += 1
            cells.append(f"{listed:.1f}, {100 * rebuilds / total:.0f} %")
        inr = (dist < r[None, :, None]).sum(-1).mean()
        print(f"| {g} | {int(traj.diverged.sum())} | {inr:.1f} | {np.nanmedian(disp):.3f} | {r.mean():.3f} | " + " | ".join(cells) + " |", flush=True)


@njit
def _plain(q, p, c, reps):
    out = np.zeros_like(q)
    sensed = np.ones(q.shape[1], np.bool_)
    for _ in range(reps):
        for b in range(q.shape[0]):
            alpha_member(q[b], p[b], sensed, c[b], out[b])
    return out


@njit
def _listed(q, p, c, reps, skin):
    out = np.zeros_like(q)
    works = [verlet_work(q.shape[1], q.shape[2]) for _ in range(q.shape[0])]
    for _ in range(reps):
        for b in range(q.shape[0]):
            alpha_member_listed(q[b], p[b], c[b], out[b], skin, works[b])
    return out


@njit
def _gamma(q, p, c, reps):
    out = np.zeros_like(q)
    zero = np.zeros(q.shape[2])
    for _ in range(reps):
        for b in range(q.shape[0]):
            gamma_member(q[b], p[b], zero, zero, c[b], out[b])
    return out


@njit
def _block(c, reps, m):
    k = alpha_constants(c)
    sqb = np.linspace(0.0, 1.4, 300)
    cq = np.empty(300)
    cp = np.empty(300)
    for _ in range(reps):
        pair_coefficients(sqb, m, k, cq, cp)
    return cq


def parts() -> None:
    import numba

    numba.set_num_threads(1)
    cfg = get_config("optimize-1")
    prob = FormationProblem(cfg, kernel="fused")
    gains = np.array([8.1, 2.3, 6.5, 8.0, 5, 5, 3, 3, 0.1, 0.2, 0.1])
    X = gains * np.random.default_rng(1).uniform(0.9, 1.1, size=(30, 11))
    params = BatchParams.from_params(prob.decode(X))
    state = State.at_rest(np.tile(prob._starts.q, (30, 1, 1)))
    traj = simulate_batch(state, params, cfg, record_every=500, kernel="fused")
    q, p = traj.q[-1], traj.p[-1]
    coeffs = member_coefficients(params, traj.spacing[-1], traj.d_L[-1], cfg.model.options)
    reps = 500

    def best(f, per):
        f()
        t = []
        for _ in range(5):
            c0 = time.process_time()
            f()
            t.append(time.process_time() - c0)
        return 1e9 * min(t) / per

    assert np.array_equal(_plain(q, p, coeffs, 1), _listed(q, p, coeffs, 1, 0.5))
    print("\none thread, CPU time, formed states of 30 near-optimal candidates")
    print("| part | ns per member-step |")
    print("|---|---|")
    print(f"| α, plain all-pairs loop (alpha_member) | {best(lambda: _plain(q, p, coeffs, reps), reps * 30):.0f} |")
    print(f"| α, pair list, skin 0 (every pair tested, block law) | {best(lambda: _listed(q, p, coeffs, reps, 0.0), reps * 30):.0f} |")
    print(f"| α, pair list, skin 0.5 (list kept) | {best(lambda: _listed(q, p, coeffs, reps, 0.5), reps * 30):.0f} |")
    print(f"| γ (gamma_member) | {best(lambda: _gamma(q, p, coeffs, reps), reps * 30):.0f} |")
    print(f"| block law of 29 pairs (pair_coefficients), per call | {best(lambda: _block(coeffs[0], reps * 30, 29), reps * 30):.0f} |")


def main() -> None:
    print("load average at start: %.2f %.2f %.2f" % os.getloadavg())
    displacements()
    parts()
    print("load average at end: %.2f %.2f %.2f" % os.getloadavg())


if __name__ == "__main__":
    main()
