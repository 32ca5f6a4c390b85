"""Figs. 1 and 2: the agent–agent and leader action and potential functions.

Drawn by :mod:`flockform.plots.functions` (as ``flockform plot-functions``); the claims
are measured here on a fine grid.
They use the paper's shape parameters
(d = 5, κ = 1.2, a = b = 5, h = 0.2, ε = 0.1; d_L = 5, a_L = b_L = 3, ε_L = 0.1,
a_σL = 1). The x axis is the Euclidean distance; the functions take its σ-norm.
"""

from __future__ import annotations

import numpy as np

from ...geometry import interaction_range
from ...params import ShapeParams
from ...potentials import phi, phi_alpha, phi_alpha_L, psi_alpha_L, sigma_norm_scalar
from ..model import Budget, Claim, ExperimentResult, Reading
from ...plots.functions import plot_alpha_action, plot_leader_action, plot_leader_potential
from ..panels import new_figure, render
from ..registry import experiment

_X_AXIS = Reading(
    "The figures' horizontal axis z is read as the Euclidean distance ‖q_j − q_i‖ (the paper says "
    "'for z = 6 and more, the action function is zero' with r = 6); the functions are evaluated at its σ-norm.",
    "docs/report.md#figs-1-2-axis",
)
_SLOPE = Reading(
    "Fig. 1b's 'action function without cut-off' is φ(‖·‖σ − d_α) of eq. 5 without ρ_h; "
    "Assumption 2's reduced slope is that of the leader action φ_αL at its zero.",
    "docs/report.md#fig-1b-slope",
)


def _slope_at(x: np.ndarray, y: np.ndarray, x0: float) -> float:
    """Finite-difference dy/dx at the grid point nearest ``x0``."""
    k = int(np.argmin(np.abs(x - x0)))
    return float((y[k + 1] - y[k - 1]) / (x[k + 1] - x[k - 1]))


@experiment("action-functions", "Action and potential functions", "Figs. 1, 2", order=1)
def action_functions(budget: Budget) -> ExperimentResult:
    """Figs. 1 (φ_α with and without cut-off, d = 5) and 2 (leader φ_αL and ψ_αL, d_L = 5)."""
    sp = ShapeParams()
    d = 5.0
    r = float(interaction_range(d, sp.kappa))
    d_a, r_a = sigma_norm_scalar(d, sp.eps), sigma_norm_scalar(r, sp.eps)
    dist = np.linspace(0.0, 10.0, 4001)
    z = sigma_norm_scalar(dist, sp.eps)
    with_cut = phi_alpha(z, d_a, r_a, sp.a, sp.b, sp.h)
    without_cut = phi(z - d_a, sp.a, sp.b)

    fig1 = new_figure(8.0, 3.0)
    ax1, ax2 = fig1.subplots(1, 2)
    plot_alpha_action(ax1, sp, d, cutoff=True)
    plot_alpha_action(ax2, sp, d, cutoff=False)
    ax1.set_title("(a) " + ax1.get_title(), fontsize=10)
    ax2.set_title("(b) " + ax2.get_title(), fontsize=10)
    f1 = render(fig1, "fig1-action-function", "Fig. 1: action function φ_α with d = 5, κ = 1.2, with (a) and without (b) the cut-off ρ_h.")

    d_L = sp.d_L
    dist_L = np.linspace(0.0, 20.0, 4001)
    d_aL = sigma_norm_scalar(d_L, sp.eps_L)
    zL = sigma_norm_scalar(dist_L, sp.eps_L)
    act_L = phi_alpha_L(zL, d_aL, sp.a_L, sp.b_L, sp.a_sigma_L)
    pot_L = psi_alpha_L(zL, d_aL, sp.a_L, sp.b_L, sp.a_sigma_L)
    fig2 = new_figure(8.0, 3.0)
    bx1, bx2 = fig2.subplots(1, 2)
    plot_leader_action(bx1, sp, d_L)
    plot_leader_potential(bx2, sp, d_L)
    bx1.set_title("(a) " + bx1.get_title(), fontsize=10)
    bx2.set_title("(b) " + bx2.get_title(), fontsize=10)
    f2 = render(fig2, "fig2-leader-functions", "Fig. 2: leader action φ_αL and potential ψ_αL (Assumptions 1–2, a_σL = 1, d_L = 5).")

    beyond = dist >= r
    max_beyond = float(np.max(np.abs(with_cut[beyond])))
    zero_cross = float(dist[np.argmin(np.abs(with_cut[dist < r]))])
    pot_min = float(dist_L[np.argmin(pot_L)])
    slope_plain = _slope_at(dist, without_cut, d)
    slope_leader = _slope_at(dist_L, act_L, d_L)
    grid = dist[1] - dist[0]
    claims = (
        Claim(
            "For z = 6 and more, the action function φ_α (d = 5, κ = 1.2) is zero (Fig. 1a).",
            "φ_α = 0 for z ≥ r = 6",
            f"max |φ_α(z)| over z ∈ [6, 10] = {max_beyond:.3g}",
            max_beyond == 0.0,
            "max |φ_α| beyond r is exactly 0",
        ),
        Claim(
            "The action function vanishes at the desired distance d = 5 (Fig. 1).",
            "φ_α(5) = 0",
            f"zero of φ_α on [0, 6) at z = {zero_cross:.4f}",
            abs(zero_cross - d) <= grid,
            f"zero within one grid step ({grid:.4f}) of 5",
        ),
        Claim(
            "Assumption 2 reduces the steep slope of the action function without cut-off (Fig. 1b vs Fig. 2a).",
            "slope reduced",
            f"slope at the zero: φ without cut-off {slope_plain:.3f}, leader φ_αL {slope_leader:.3f} per unit distance",
            slope_leader < slope_plain,
            "slope of φ_αL at d_L < slope of φ(·− d_α) at d",
        ),
        Claim(
            "With the leader potential of Fig. 2, agents settle at the desired distance d_L = 5 from the leader.",
            "minimum of ψ_αL at d_L = 5",
            f"argmin ψ_αL = {pot_min:.4f}",
            abs(pot_min - d_L) <= dist_L[1] - dist_L[0],
            "argmin within one grid step of 5",
        ),
    )
    return ExperimentResult(
        figures=(f1, f2),
        claims=claims,
        readings=(_X_AXIS, _SLOPE),
        records={"shape_params": sp.model_dump(), "d": d, "r": r},
    )
