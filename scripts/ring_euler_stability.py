"""Why the robust ring mode chatters under explicit Euler at dt = 0.1, and what its Euler gains change.

Usage: ``python scripts/ring_euler_stability.py [--simulate]``

1. For each Table 3 geometry and each gain set (``SETS``: the two of
   ``model.law = "robust"``, ``rings.robust_gains = "semi-implicit"``, tuned for
   semi-implicit Euler, and the Euler set that ``"auto"`` picks under explicit
   Euler, and the leads of docs/multicircle.md, "Explicit Euler"): the
   spectral radius of one step of each integrator at dt = 0.1, linearised at the
   formed rings (``flockform.scenario.features.rings.ring_jacobians``; the
   neutral rotation of the rings about the leader, eigenvalue 1, left out), the
   largest stable dt of the whole formation, the closed-form limit of the
   stiffest α ring mode (``flockform.engine.stability.alpha_ring_mode``), and
   the least stable mode: its continuous-time eigenvalue, its radial share and
   the ring that carries it.
2. With ``--simulate``: explicit Euler, tuning seeds 1 000 000 … 1 000 019, the
   two gain sets of ``model.law = "robust"``: the settled count, and the largest and median agent speed
   relative to the leader over the last 20 s (a settled ring: below
   ``rings.speed_tol · d`` = 0.05–0.087 m/s).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from flockform import run_scenario
from flockform.engine.stability import alpha_ring_mode, euler_dt_limit, largest_stable_dt, leader_mode, step_matrix
from flockform.potentials import sigma_norm_scalar
from flockform.scenario.builtin import get_config
from flockform.scenario.features.rings import ring_jacobians, ring_plan
from flockform.scenario.features.rings_config import robust_ring_overrides

TABLE3 = ("multi-circle-triangle", "multi-circle-pentagon", "multi-circle-hexagon")
LAW_EULER = {"model.law": "robust", "simulation.integrator": "euler"}
#: the leads of docs/multicircle.md ("Explicit Euler") set key by key on the scenario's (paper) law
KEYS = robust_ring_overrides() | {"simulation.integrator": "euler"}
SPLIT = KEYS | {"gains.c2_gamma": 3.0, "model.c2_gamma_tangential": 1.0}
SETS = {
    "semi-implicit gains": LAW_EULER | {"rings.robust_gains": "semi-implicit"},
    "Euler gains": LAW_EULER,
    "Euler gains, margin 0.5": LAW_EULER | {"rings.euler_margin": 0.5},
    "isotropic c2γ = 3": KEYS | {"gains.c2_gamma": 3.0},
    "isotropic c2γ = 5": KEYS | {"gains.c2_gamma": 5.0},
    "isotropic c2γ = 3, c1α = 3": KEYS | {"gains.c2_gamma": 3.0, "gains.c1_alpha": 3.0},
    "split 3/1, Table 3 c1α": SPLIT,
    "split 3/1, c1α = 2": SPLIT | {"gains.c1_alpha": 2.0},
}
SIMULATED = ("semi-implicit gains", "Euler gains")


def _radius(jq: np.ndarray, jp: np.ndarray, integrator: str) -> float:
    ev = np.linalg.eigvals(step_matrix(jq, jp, 0.1, integrator))
    return float(np.abs(ev[np.abs(ev - 1) > 1e-7]).max())


def _worst_mode(cfg, jq: np.ndarray, jp: np.ndarray) -> str:
    """The continuous-time mode λ whose Euler factor ``abs(1 + dt λ)`` is largest, with its radial share and ring."""
    m = jq.shape[0]
    lam, vec = np.linalg.eig(np.block([[np.zeros((m, m)), np.eye(m)], [jq, jp]]))
    keep = np.abs(lam) > 1e-7
    lam, vec = lam[keep], vec[:, keep]
    k = int(np.argmax(np.abs(1 + 0.1 * lam)))
    plan = ring_plan(cfg)
    ang = np.concatenate([2 * math.pi * np.arange(n) / n + 0.3 * r for r, n in zip(plan.radii, plan.counts)])
    v = vec[:m, k].reshape(-1, 2)
    radial = np.abs(v[:, 0] * np.cos(ang) + v[:, 1] * np.sin(ang)) ** 2
    share = radial.sum() / (np.abs(v) ** 2).sum()
    ring = np.repeat(np.arange(plan.counts.shape[0]), plan.counts)
    energy = (np.abs(v) ** 2).sum(axis=1)
    main = int(np.argmax([energy[ring == i].sum() for i in range(plan.counts.shape[0])]))
    return f"λ = {lam[k].real:+.2f}{lam[k].imag:+.2f}i s⁻¹ (Euler factor {abs(1 + 0.1 * lam[k]):.3f}), radial share {share:.2f}, ring {main + 1}"


def linear_table() -> None:
    print("| scenario | gains | c1α | c2γ radial / tangential | ρ Euler | ρ semi-implicit | largest stable dt (Euler) | α-mode limit (Euler) | least stable Euler mode |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in TABLE3:
        for label, extra in SETS.items():
            cfg = get_config(name, extra)
            jq, jp = ring_jacobians(cfg)
            g, s = cfg.gains, cfg.shape
            tangential = g.c2_gamma if cfg.model.c2_gamma_tangential is None else cfg.model.c2_gamma_tangential
            c, k = alpha_ring_mode(g.c1_alpha, g.c2_alpha, s.a, s.b, s.eps, s.h, s.kappa, ring_plan(cfg).spacing, tangential)
            print(f"| {name} | {label} | {g.c1_alpha:.3f} | {g.c2_gamma:g} / {tangential:g} | {_radius(jq, jp, 'euler'):.4f} | "
                  f"{_radius(jq, jp, 'semi-implicit'):.4f} | {largest_stable_dt(jq, jp, 'euler', dt_max=0.3):.4f} | {euler_dt_limit(c, k):.4f} | "
                  f"{_worst_mode(cfg, jq, jp)} |", flush=True)


def gamma_table() -> None:
    """The radial γ mode of each ring alone (``leader_mode`` with the shared slope a_σL / d_αL1) and its Euler limit per c2γ."""
    print("\n| scenario | ring | d_Li | radial γ stiffness k_i [s⁻²] | Euler limit, c2γ = 1 | Euler limit, c2γ = 3 |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name in TABLE3:
        cfg = get_config(name, SETS["Euler gains"])
        g, s = cfg.gains, cfg.shape
        radii = ring_plan(cfg).radii
        d_a1 = float(sigma_norm_scalar(radii[0], s.eps_L))
        for i, r in enumerate(radii):
            # leader_mode's slope is a_σL / d_αL at its d_L: scale a_σL so that it is a_σL / d_αL1 at d_Li
            shared = s.a_sigma_L * float(sigma_norm_scalar(r, s.eps_L)) / d_a1
            _, k = leader_mode(g.c1_gamma, 1.0, s.a_L, s.b_L, s.eps_L, shared, float(r))
            print(f"| {name} | {i + 1} | {r:.4f} | {k:.2f} | {euler_dt_limit(1.0, k):.4f} | {euler_dt_limit(3.0, k):.4f} |")


def simulate() -> None:
    seeds = list(range(1_000_000, 1_000_020))
    print("\n| scenario | gains | settled (tuning seeds) | max / median speed rel. to leader, t > 180 s [m/s] |")
    print("| --- | --- | --- | --- |")
    for name in TABLE3:
        for label in SIMULATED:
            res = run_scenario(name, seeds=seeds, overrides={"simulation.backend": "numba"} | SETS[label])
            tr = res.trajectory
            speed = np.linalg.norm(tr.p - tr.leader_p[:, None, None, :], axis=-1).max(axis=-1)[tr.t > 180.0]  # (T', B)
            settled = sum(bool(m["rings_settled"]) for m in res.metrics)
            print(f"| {name} | {label} | {settled}/{len(seeds)} | {speed.max():.3f} / {np.median(speed):.3f} |", flush=True)


if __name__ == "__main__":
    linear_table()
    gamma_table()
    if "--simulate" in sys.argv[1:]:
        simulate()
