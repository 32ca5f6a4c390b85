"""BASELINE ONLY: the α + γ law of eq. 4 as plain per-agent Python loops.

These are the reference points of ``bench_step.py``'s ratios, not library code.
Two styles, both explicit Euler (positions move with the old velocity, as the
engine's default), all agents alive and sensed:

``scalar``
    State and parameters converted once to Python lists and floats; every agent
    sums over every other agent with scalar ``math`` operations. The fastest
    plain-Python form we know.
``vector``
    The style of public flocking code: each agent is a small NumPy vector and
    every pair calls the library's scalar laws (:mod:`flockform.potentials`),
    after a Euclidean neighbour test ``‖q_j − q_i‖ < r`` (eq. 1).
"""

from __future__ import annotations

import math

import numpy as np

from flockform.params import BatchParams
from flockform.potentials import phi, phi_alpha_L, rho_h, sigma_gradient, sigma_norm


def member_constants(params: BatchParams, n_agents: int) -> list[dict[str, float]]:
    """Per-member scalars: d from eq. 8, r = κd, d_α, r_α, d_αL (σ-norms, eq. 5), offsets c, c_L."""
    out = []
    for b in range(params.batch_size):
        g = {k: float(v[b]) for k, v in vars(params).items()}
        d = 2.0 * math.sin(math.pi / n_agents) * g["d_L"]
        r = g["kappa"] * d
        sig = lambda s, e: (math.sqrt(1.0 + e * s * s) - 1.0) / e  # noqa: E731 - σ-norm, eq. 5
        g["d_alpha"] = sig(d, g["eps"])
        g["r_alpha"] = sig(r, g["eps"])
        g["d_alpha_L"] = sig(g["d_L"], g["eps_L"])
        g["c"] = abs(g["a"] - g["b"]) / math.sqrt(4.0 * g["a"] * g["b"])
        g["c_L"] = abs(g["a_L"] - g["b_L"]) / math.sqrt(4.0 * g["a_L"] * g["b_L"])
        out.append(g)
    return out


def accelerations(q, p, consts, q_r, p_r):
    """u of eq. 4 for nested lists ``q[b][i][k]``, ``p[b][i][k]``; returns the same nesting."""
    u_all = []
    for b, g in enumerate(consts):
        qb, pb = q[b], p[b]
        n, dim = len(qb), len(qb[0])
        u_b = []
        for i in range(n):
            u = [0.0] * dim
            for j in range(n):
                if j == i:
                    continue
                dq = [qb[j][k] - qb[i][k] for k in range(dim)]
                sq = sum(x * x for x in dq)
                s = math.sqrt(1.0 + g["eps"] * sq)
                z = (s - 1.0) / g["eps"]
                x = z / g["r_alpha"]
                if x > 1.0:  # outside r: ρ_h = 0 (eq. 6)
                    continue
                bump = 1.0 if x < g["h"] else 0.5 * (1.0 + math.cos(math.pi * (x - g["h"]) / (1.0 - g["h"])))
                w = z - g["d_alpha"] + g["c"]
                phi = 0.5 * ((g["a"] + g["b"]) * w / math.sqrt(1.0 + w * w) + (g["a"] - g["b"]))  # φ, eq. 5
                for k in range(dim):
                    u[k] += g["c1_alpha"] * bump * phi * dq[k] / s + g["c2_alpha"] * bump * (pb[j][k] - pb[i][k])
            rel = [qb[i][k] - q_r[k] for k in range(dim)]
            s = math.sqrt(1.0 + g["eps_L"] * sum(x * x for x in rel))
            z = (s - 1.0) / g["eps_L"]
            w = g["a_sigma_L"] * (z - g["d_alpha_L"]) / g["d_alpha_L"] + g["c_L"]
            act = 0.5 * ((g["a_L"] + g["b_L"]) * w / math.sqrt(1.0 + w * w) + (g["a_L"] - g["b_L"]))  # φ_αL, eq. 5
            for k in range(dim):
                u[k] += -g["c1_gamma"] * act * rel[k] / s - g["c2_gamma"] * (pb[i][k] - p_r[k])
            u_b.append(u)
        u_all.append(u_b)
    return u_all


def accelerations_vector(q: np.ndarray, p: np.ndarray, consts, q_r: np.ndarray, p_r: np.ndarray) -> np.ndarray:
    """u of eq. 4, shape (B, N, D), one agent pair at a time on NumPy vectors."""
    u = np.zeros_like(q)
    B, N, _ = q.shape
    for b, g in enumerate(consts):
        r = g["kappa"] * 2.0 * math.sin(math.pi / N) * g["d_L"]
        for i in range(N):
            for j in range(N):
                if j == i:
                    continue
                dq = q[b, j] - q[b, i]
                if np.linalg.norm(dq) >= r:
                    continue
                z = sigma_norm(dq, g["eps"])
                bump = rho_h(z / g["r_alpha"], g["h"])
                u[b, i] += g["c1_alpha"] * bump * phi(z - g["d_alpha"], g["a"], g["b"]) * sigma_gradient(dq, g["eps"])
                u[b, i] += g["c2_alpha"] * bump * (p[b, j] - p[b, i])
            rel = q[b, i] - q_r
            z = sigma_norm(rel, g["eps_L"])
            act = phi_alpha_L(z, g["d_alpha_L"], g["a_L"], g["b_L"], g["a_sigma_L"])
            u[b, i] += -g["c1_gamma"] * act * sigma_gradient(rel, g["eps_L"]) - g["c2_gamma"] * (p[b, i] - p_r)
    return u


def run_vector(q0: np.ndarray, p0: np.ndarray, params: BatchParams, q_r, p_r, n_steps: int, dt: float = 0.1):
    """``n_steps`` explicit-Euler steps (eq. 3) in the ``vector`` style; returns final (q, p)."""
    consts = member_constants(params, q0.shape[1])
    q, p = q0.copy(), p0.copy()
    q_r, p_r = np.asarray(q_r, dtype=float), np.asarray(p_r, dtype=float)
    for _ in range(n_steps):
        u = accelerations_vector(q, p, consts, q_r, p_r)
        q = q + dt * p
        p = p + dt * u
    return q, p


def run(q0: np.ndarray, p0: np.ndarray, params: BatchParams, q_r, p_r, n_steps: int, dt: float = 0.1):
    """``n_steps`` explicit-Euler steps (eq. 3) in the ``scalar`` style; returns final (q, p) lists."""
    consts = member_constants(params, q0.shape[1])
    q, p = q0.tolist(), p0.tolist()
    q_r, p_r = list(map(float, q_r)), list(map(float, p_r))
    for _ in range(n_steps):
        u = accelerations(q, p, consts, q_r, p_r)
        q = [[[qi[k] + dt * pi[k] for k in range(len(qi))] for qi, pi in zip(qb, pb)] for qb, pb in zip(q, p)]
        p = [[[pi[k] + dt * ui[k] for k in range(len(pi))] for pi, ui in zip(pb, ub)] for pb, ub in zip(p, u)]
    return q, p
