"""The action and potential functions (the paper's Figs. 1 and 2), against Euclidean distance.

Fig. 1: the agent–agent action φ_α with cut-off (eq. 5, ``ρ_h(z/r_α) φ(z − d_α)``,
zero beyond r = κ d) and without it (``φ(z − d_α)``). Fig. 2: the leader
action φ_αL without cut-off (Assumptions 1–2) and its potential ψ_αL (eq. 7).
The paper's figures use d = 5, κ = 1.2 (so r = 6) and d_L = 5, a_σL = 1.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..geometry import interaction_range
from ..params import ShapeParams
from ..potentials import phi, phi_alpha, phi_alpha_L, psi_alpha_L, sigma_norm_scalar
from .base import DESIRED_STYLE, save_figure
from ..errors import InputError

__all__ = ["plot_alpha_action", "plot_leader_action", "plot_leader_potential", "write_function_figures"]


def _grid(upper: float, n: int = 800) -> np.ndarray:
    return np.linspace(1e-3, upper, n)


def plot_alpha_action(ax: Axes, shape: ShapeParams, d: float = 5.0, cutoff: bool = True) -> None:
    """φ_α (eq. 5) of the σ-norm of a distance s in [0, 1.6 d]; ``cutoff=False`` drops ρ_h.

    Parameters
    ----------
    ax : Axes
    shape : ShapeParams
    d : float, optional
    cutoff : bool, optional
    """
    s = _grid(1.6 * d)
    r = float(interaction_range(d, shape.kappa))
    z = sigma_norm_scalar(s, shape.eps)
    d_alpha = sigma_norm_scalar(d, shape.eps)
    if cutoff:
        y = phi_alpha(z, d_alpha, sigma_norm_scalar(r, shape.eps), shape.a, shape.b, shape.h)
        ax.axvline(r, color="tab:red", linestyle=":", label=f"r = κd = {r:g}")
    else:
        y = phi(z - d_alpha, shape.a, shape.b)
    ax.plot(s, y, color="tab:blue", label="$\\phi_\\alpha$" + (" with cut-off" if cutoff else " without cut-off"))
    ax.axvline(d, label=f"d = {d:g}", **DESIRED_STYLE)
    ax.axhline(0.0, color="0.6", linewidth=0.8)
    ax.set_xlabel("distance $\\|q_j - q_i\\|$")
    ax.set_ylabel("$\\phi_\\alpha$")
    ax.set_title("$\\phi_\\alpha$ " + ("with" if cutoff else "without") + " cut-off")
    ax.legend(fontsize="small")


def _leader_setup(shape: ShapeParams, d_L: float) -> tuple[np.ndarray, np.ndarray, float]:
    s = _grid(3.0 * d_L)
    return s, sigma_norm_scalar(s, shape.eps_L), float(sigma_norm_scalar(d_L, shape.eps_L))


def plot_leader_action(ax: Axes, shape: ShapeParams, d_L: float = 5.0) -> None:
    """φ_αL without cut-off (eq. 5, Assumptions 1–2) of the σ-norm (ε_L) of a leader distance.

    Parameters
    ----------
    ax : Axes
    shape : ShapeParams
    d_L : float, optional
    """
    s, z, d_alpha_L = _leader_setup(shape, d_L)
    ax.plot(s, phi_alpha_L(z, d_alpha_L, shape.a_L, shape.b_L, shape.a_sigma_L), color="tab:blue", label="$\\phi_{\\alpha L}$")
    ax.axvline(d_L, label=f"$d_L$ = {d_L:g}", **DESIRED_STYLE)
    ax.axhline(0.0, color="0.6", linewidth=0.8)
    ax.set_xlabel("distance to leader $\\|q_i - q_r\\|$")
    ax.set_ylabel("$\\phi_{\\alpha L}$")
    ax.set_title(f"$\\phi_{{\\alpha L}}$ without cut-off ($a_{{\\sigma L}}$ = {shape.a_sigma_L:g})")
    ax.legend(fontsize="small")


def plot_leader_potential(ax: Axes, shape: ShapeParams, d_L: float = 5.0) -> None:
    """ψ_αL (eq. 7 applied to φ_αL): minimum 0 on the circle of radius d_L.

    Parameters
    ----------
    ax : Axes
    shape : ShapeParams
    d_L : float, optional
    """
    s, z, d_alpha_L = _leader_setup(shape, d_L)
    ax.plot(s, psi_alpha_L(z, d_alpha_L, shape.a_L, shape.b_L, shape.a_sigma_L), color="tab:purple", label="$\\psi_{\\alpha L}$")
    ax.axvline(d_L, label=f"$d_L$ = {d_L:g}", **DESIRED_STYLE)
    ax.set_xlabel("distance to leader $\\|q_i - q_r\\|$")
    ax.set_ylabel("$\\psi_{\\alpha L}$")
    ax.set_title("$\\psi_{\\alpha L}$ without cut-off")
    ax.legend(fontsize="small")


def write_function_figures(out: str | Path, shape: ShapeParams | None = None, d: float = 5.0, d_L: float = 5.0, formats: Sequence[str] = ("png", "pdf")) -> list[Path]:
    """Write ``fig1_action`` (φ_α with/without cut-off) and ``fig2_leader`` (φ_αL, ψ_αL) into ``out``.

    Parameters
    ----------
    out : str | Path
    shape : ShapeParams, optional
    d : float, optional
    d_L : float, optional
    formats : Sequence[str], optional
    """
    shape = shape or ShapeParams()
    if not (d > 0 and d_L > 0):
        raise InputError(f"d and d_L must be > 0; got d={d}, d_L={d_L}")
    out = Path(out)
    paths = []
    fig1 = Figure(figsize=(10, 4), dpi=150, layout="constrained")
    ax1, ax2 = fig1.subplots(1, 2)
    plot_alpha_action(ax1, shape, d, cutoff=True)
    plot_alpha_action(ax2, shape, d, cutoff=False)
    fig1.suptitle(f"Fig. 1: action function with d = {d:g} (κ = {shape.kappa:g}, a = {shape.a:g}, b = {shape.b:g}, ε = {shape.eps:g}, h = {shape.h:g})")
    paths += save_figure(fig1, out / "fig1_action", formats)
    fig2 = Figure(figsize=(10, 4), dpi=150, layout="constrained")
    ax3, ax4 = fig2.subplots(1, 2)
    plot_leader_action(ax3, shape, d_L)
    plot_leader_potential(ax4, shape, d_L)
    fig2.suptitle(f"Fig. 2: leader action and potential ($a_L$ = {shape.a_L:g}, $b_L$ = {shape.b_L:g}, $\\epsilon_L$ = {shape.eps_L:g})")
    paths += save_figure(fig2, out / "fig2_leader", formats)
    return paths
