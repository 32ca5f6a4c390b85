"""Figures of the multi-circle formation: Fig. 4 (action and potential) and Fig. 11.

Every function draws on the Matplotlib ``Axes`` it is given and returns it;
nothing here creates figures or writes files. :mod:`flockform.plots.rings`
registers the Fig. 11 panels as run figures (``flockform run`` draws them for
every run with a ``[rings]`` table) and writes Fig. 4
(``flockform plot-ring-functions``).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..scenario.config import ScenarioConfig
from ..terms.rings import phi_alpha_L_piecewise, psi_alpha_L_piecewise
from ..params import ShapeParams
from ..potentials import sigma_norm_scalar
from ..metrics.rings import ring_frames
from ..scenario.features.rings import ring_plan
from ..trajectory import Trajectory

__all__ = ["FIG4_RADII", "plot_action_functions", "plot_ring_formation", "plot_ring_leader_distances", "plot_ring_adjacent_distances"]

#: Fig. 4: five circles of radii 5 … 25; the first four have the cut-off κ d_Li with κ = 1.2.
FIG4_RADII: tuple[float, ...] = (5.0, 10.0, 15.0, 20.0, 25.0)


def plot_action_functions(
    ax_action,
    ax_potential=None,
    radii: Sequence[float] = FIG4_RADII,
    kappa: float = 1.2,
    amplitudes: Sequence[float] | None = None,
    shape: ShapeParams | None = None,
    h_L: float = 0.2,
    sigmoid: str = "phi_L",
    max_distance: float | None = None,
):
    """Fig. 4: the eq. 9 action φ_αL and its potential ψ_αL against the leader distance.

    Parameters
    ----------
    ax_action : matplotlib Axes
        Receives φ_αL (Fig. 4a).
    ax_potential : matplotlib Axes, optional
        Receives ψ_αL (Fig. 4b).
    radii : sequence of float, shape (n,)
        Ring radii d_Li.
    kappa : float
        The Fig. 4 cut-offs are ``r_Li = κ d_Li`` for the first n − 1 rings
        (the text below Fig. 4); the scenarios use eq. 12 instead.
    amplitudes : sequence of float, shape (n − 1,), optional
        a_1 … a_(n−1); all 1 by default.
    shape : ShapeParams, optional
        a_L, b_L, ε_L, a_σL (default: the package defaults).
    h_L : float
    sigmoid : {"phi_L", "phi"}
    max_distance : float, optional
        Right end of the distance axis (default 1.4 × the last radius).

    Returns
    -------
    matplotlib Axes
        ``ax_action``.
    """
    shape = shape or ShapeParams()
    radii = np.asarray(radii, dtype=float)
    cut = kappa * radii[:-1]
    amp = np.ones(len(radii) - 1) if amplitudes is None else np.asarray(amplitudes, dtype=float)
    dist = np.linspace(0.0, max_distance or 1.4 * radii[-1], 4001)
    z = sigma_norm_scalar(dist, shape.eps_L)
    d_al = sigma_norm_scalar(radii, shape.eps_L)
    r_al = sigma_norm_scalar(cut, shape.eps_L)
    levels = (shape.a_L, shape.b_L) if sigmoid == "phi_L" else (shape.a, shape.b)
    args = (d_al, r_al, amp, levels[0], levels[1], shape.a_sigma_L, h_L, sigmoid)
    ax_action.plot(dist, phi_alpha_L_piecewise(z, *args), lw=1.2)
    ax_action.axhline(0.0, color="0.6", lw=0.6)
    for r in radii:
        ax_action.axvline(r, color="tab:green", ls=":", lw=0.7)
    for c in cut:
        ax_action.axvline(c, color="tab:red", ls="--", lw=0.7)
    ax_action.set_xlabel("leader distance ‖q_i − q_r‖")
    ax_action.set_ylabel("φ_αL (eq. 9)")
    ax_action.set_title(f"action, radii {', '.join(f'{r:g}' for r in radii)}; cut-offs κd_Li, κ = {kappa:g}")
    if ax_potential is not None:
        ax_potential.plot(dist, psi_alpha_L_piecewise(z, *args), lw=1.2)
        for r in radii:
            ax_potential.axvline(r, color="tab:green", ls=":", lw=0.7)
        ax_potential.set_xlabel("leader distance ‖q_i − q_r‖")
        ax_potential.set_ylabel("ψ_αL = ∫ φ_αL dz (from d_αL1)")
        ax_potential.set_title("potential")
    return ax_action


def _member_rings(traj: Trajectory, cfg: ScenarioConfig, member: int):
    """Member ``member`` of ``traj``, its ring plan, ring frames and final ring of each agent (N,)."""
    tr = traj if traj.batch_size == 1 and member == 0 else traj.member(member)
    plan = ring_plan(cfg)
    fr = ring_frames(tr, plan)
    return tr, plan, fr, fr.ring[-1, 0]


def plot_ring_formation(traj: Trajectory, cfg: ScenarioConfig, ax, member: int = 0):
    """Fig. 11a–c: final positions coloured by ring, the planned circles and the leader's path.

    Parameters
    ----------
    traj : Trajectory
    cfg : ScenarioConfig
    ax
    member : int, optional

    Returns
    -------
    matplotlib Axes
    """
    tr, plan, fr, ring = _member_rings(traj, cfg, member)
    q, lead = tr.q[-1, 0], tr.leader_q[-1]
    ang = np.linspace(0, 2 * np.pi, 361)
    for i, r in enumerate(plan.radii):
        colour = f"C{i}"
        ax.plot(lead[0] + r * np.cos(ang), lead[1] + r * np.sin(ang), ls="--", lw=0.7, color=colour)
        on = ring == i
        ax.scatter(q[on, 0], q[on, 1], s=14, color=colour, label=f"ring {i + 1}: {on.sum()}/{plan.counts[i]}")
    ax.plot(tr.leader_q[:, 0], tr.leader_q[:, 1], color="k", lw=0.8)
    ax.scatter([lead[0]], [lead[1]], marker="*", s=60, color="k", label="leader")
    ax.set_aspect("equal")
    ax.set_title(f"{cfg.name}, t = {tr.t[-1]:g} s")
    ax.legend(fontsize="x-small", loc="upper left")
    return ax


def plot_ring_leader_distances(traj: Trajectory, cfg: ScenarioConfig, ax, member: int = 0):
    """Fig. 11d–f: every agent's distance to the leader over time, with the planned radii.

    Parameters
    ----------
    traj : Trajectory
    cfg : ScenarioConfig
    ax
    member : int, optional

    Returns
    -------
    matplotlib Axes
    """
    tr, plan, fr, final_ring = _member_rings(traj, cfg, member)
    for i in range(plan.n_rings):
        ax.plot(tr.t, fr.dist[:, 0, final_ring == i], color=f"C{i}", lw=0.5)
        ax.axhline(plan.radii[i], color="k", ls="--", lw=0.6)
    _switch_lines(tr, ax)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("‖q_i − q_r‖")
    ax.set_ylim(0, 1.5 * plan.radii[-1])
    ax.set_title("distance to the leader (colour: final ring)")
    return ax


def plot_ring_adjacent_distances(traj: Trajectory, cfg: ScenarioConfig, ax, member: int = 0):
    """Fig. 11g–i: per-ring angular adjacent distances over time, with d and 0.7 d.

    Parameters
    ----------
    traj : Trajectory
    cfg : ScenarioConfig
    ax
    member : int, optional

    Returns
    -------
    matplotlib Axes
    """
    tr, plan, fr, final_ring = _member_rings(traj, cfg, member)
    for i in range(plan.n_rings):
        ax.plot(tr.t, fr.adjacent[:, 0, final_ring == i], color=f"C{i}", lw=0.5)
    ax.axhline(plan.spacing, color="k", ls="--", lw=0.7, label=f"d = {plan.spacing:.4f}")
    ax.axhline(0.7 * plan.spacing, color="tab:red", ls=":", lw=0.7, label="0.7 d")
    _switch_lines(tr, ax)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("adjacent distance (per ring, angular)")
    ax.set_ylim(0, 2.5 * plan.spacing)
    ax.legend(fontsize="x-small")
    ax.set_title("adjacent distances")
    return ax


def _switch_lines(tr: Trajectory, ax) -> None:
    for e in tr.events:
        if e.get("kind") == "ring-switch" and e["time_s"] > 0:
            ax.axvline(e["time_s"], color="0.5", ls=":", lw=0.6)
