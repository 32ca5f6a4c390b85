"""The ``[rings]`` table of a scenario: a multi-circle formation (Sec. II-E, Table 3).

::

    [rings]
    first_count = 3            # N_1; the first radius is shape.d_L, κ is shape.kappa
    counts = [11, 18, 26]      # N_2 … N_n  (or radii = [d_L2, …, d_Ln])
    d_eps = 1.5                # d_ε of eq. 12
    amplitudes = [1.0, 1.5, 3.0]   # a_1 … a_(n−1) of eqs. 9–10
    action = "switching"       # eq. 10, "piecewise" (eq. 9), "authors" (their fixed piecewise
                               # action) or "ranked" (the robust mode's own-ring action)
    slope = "shared"           # "ranked"/"authors": one sigmoid slope (ring 1's) for every ring, or "own"
    assignment = "rank"        # "ranked": target ring by distance rank at every step, or "initial" (ranks at t = 0)
    cutoffs = "eq12"           # cut-offs of "piecewise"/"switching"/"authors": eq. 12, or
                               # "authors" (d_Li + d_L1)
    switch_steps = 110         # ts = switch_steps × simulation.dt (Table 3's SW, reading 8, docs/readings.md)
    h_L = 0.2                  # bump parameter of the ring cut-offs
    sigmoid = "phi_L"          # eq. 9's φ: φ_L with Assumption 2's slope, or "phi" (eq. 5's φ)
    init = "normal"            # or "annulus": each agent starts inside its planned ring's annulus
    annulus_radius = "area"    # annulus start: radius uniform by area, or "uniform" in radius (the authors')
    min_distance = 0.0         # annulus start: smallest distance between two start positions
    radius_tol = 0.1           # metrics: on-ring tolerance, relative to d
    spacing_tol = 0.1          # metrics: adjacent-distance tolerance, relative to d
    settled_after_s = 80.0     # metrics: min adjacent distance over t >= this
    speed_tol = 0.01           # metrics (settled): largest speed relative to the leader, in d per second
    hold_s = 10.0              # metrics (settled): the tolerances hold from t_s to the end, >= hold_s
    robust_gains = "auto"      # model.law = "robust": the gains for the integrator ("auto"), or
                               # "semi-implicit" / "euler" whatever the integrator
    euler_margin = 0.75        # the Euler gains: c1α makes the stiffest α ring mode k dt = margin · c

This module holds the model only (it imports nothing from the rest of the
package's scenario machinery, so :mod:`flockform.scenario.config` can import it).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ...engine.stability import alpha_ring_mode
from ...geometry import polygon_spacing
from ...params import Gains, ShapeParams
from ...rings import RingPlan, plan_rings
from ...terms.rings import Sigmoid
from ...errors import InputError

__all__ = [
    "RingsConfig",
    "ROBUST_GAINS",
    "ROBUST_RINGS",
    "ROBUST_RINGS_EULER",
    "EULER_MARGIN",
    "apply_robust_rings",
    "euler_ring_c1_alpha",
    "robust_ring_overrides",
]

#: Values of ``rings.robust_gains``: which gain set ``model.law = "robust"`` picks.
ROBUST_GAINS = ("auto", "semi-implicit", "euler")

#: What ``model.law = "robust"`` sets in a scenario with a ``[rings]`` table
#: (docs/multicircle.md, "Ring formation from any start"): the ranked own-ring
#: action with one shared slope, re-ranked at every step; c2γ = 1 (isotropic:
#: the split damping with both parts 1); b_L = 2 a_L (a stronger outward push
#: for agents inside their ring, set by :func:`apply_robust_rings`); the paper's
#: α term (eq. 5 sigmoid, σ-gradient repulsion) and no leader feedforward, which
#: is what the ring study measured (the single-circle law options are not part
#: of the ring mode).
ROBUST_RINGS: dict[str, dict[str, Any]] = {
    "rings": {"action": "ranked", "slope": "shared", "assignment": "rank"},
    "gains": {"c2_gamma": 1.0},
    "model": {"alpha_sigmoid": "paper", "alpha_unit_repulsion": False, "leader_feedforward": False, "c2_gamma_tangential": 1.0},
}

#: The explicit-Euler gains of the robust ring mode, on top of :data:`ROBUST_RINGS`
#: (docs/multicircle.md, "Explicit Euler"): split leader damping, radial
#: c2γ = 3 (the radial γ mode of every ring is Euler-stable at dt = 0.1),
#: tangential 1 (as the semi-implicit set); c1α from :func:`euler_ring_c1_alpha`.
ROBUST_RINGS_EULER: dict[str, dict[str, Any]] = {
    "gains": {"c2_gamma": 3.0},
    "model": {"c2_gamma_tangential": 1.0},
}

#: Fraction of the explicit-Euler bound ``k dt < c`` of the stiffest α ring
#: mode that :func:`euler_ring_c1_alpha` uses (``k dt = EULER_MARGIN · c``).
EULER_MARGIN = 0.75


def euler_ring_c1_alpha(c1_alpha: float, c2_alpha: float, shape: ShapeParams, spacing: float, dt: float, tangential: float, margin: float = EULER_MARGIN) -> float:
    """c1α of the robust ring mode under explicit Euler: the scenario's, capped by the α-mode bound.

    The stiffest α mode of a formed ring (:func:`flockform.engine.stability.alpha_ring_mode`,
    ``x'' = −k x − c x'`` with ``k ∝ c1α``) is stable under explicit Euler iff
    ``k dt < c``. The cap makes ``k dt = margin · c``:
    ``c1α = margin · c / (dt · k(c1α = 1))``.

    Parameters
    ----------
    c1_alpha, c2_alpha : float
        The scenario's α gains (eq. 4).
    shape : ShapeParams
        a, b, ε, h, κ of eq. 5.
    spacing : float
        Ring spacing d (eq. 8).
    dt : float
        ``simulation.dt``.
    tangential : float
        Leader damping along the ring (the tangential part of the split damping).
    margin : float
        In (0, 1).

    Returns
    -------
    float
        ``min(c1_alpha, cap)``.
    """
    if not 0 < margin < 1:
        raise InputError(f"margin must lie in (0, 1); got {margin}")
    c, k_unit = alpha_ring_mode(1.0, c2_alpha, shape.a, shape.b, shape.eps, shape.h, shape.kappa, spacing, tangential)
    return float(min(c1_alpha, margin * c / (dt * k_unit)))


def robust_ring_overrides(a_L: float = 3.0) -> dict[str, Any]:
    """The ``rings``, ``gains`` and ``shape`` part of :data:`ROBUST_RINGS` as dotted overrides, with ``shape.b_L = 2 a_L``.

    These are what ``model.law = "robust"`` sets for semi-implicit Euler, less
    its ``[model]`` part, which they leave to the scenario's law. Under
    ``model.law = "paper"`` they give the same law as ``model.law = "robust"``
    with ``rings.robust_gains = "semi-implicit"`` (the isotropic c2γ = 1 instead of
    the split damping with both parts 1), and other keys can still be changed
    one by one (the leads of docs/multicircle.md).

    Parameters
    ----------
    a_L : float
        ``shape.a_L`` (default 3).
    """
    out = {f"{table}.{key}": value for table, values in ROBUST_RINGS.items() if table != "model" for key, value in values.items()}
    out["shape.b_L"] = 2.0 * float(a_L)
    return out


def apply_robust_rings(data: dict[str, Any], integrator: str = "euler", dt: float = 0.1) -> dict[str, Any]:
    """The raw scenario table with the robust ring settings applied.

    Applies only to a table with ``[rings]`` and ``model.law = "robust"``; the
    settings replace the scenario's own values (a paper scenario run with
    ``--set model.law=robust`` gets the robust mode, not a mix):
    :data:`ROBUST_RINGS`, ``shape.b_L = 2 · shape.a_L`` (a_L's default 3 when the
    table has none) and, when ``rings.robust_gains`` is ``"euler"``, or
    ``"auto"`` (the default) with ``simulation.integrator = "euler"``,
    :data:`ROBUST_RINGS_EULER` with c1α from :func:`euler_ring_c1_alpha`
    (margin ``rings.euler_margin``).
    Returns a new dict; ``data`` is not changed. A value the validator will
    reject (a bad shape value, for instance) leaves c1α as it is.

    Parameters
    ----------
    data : dict
        The raw scenario table (before validation).
    integrator : str
        ``simulation.integrator`` when the table does not set it (the default of
        :class:`~flockform.scenario.config.SimulationConfig`).
    dt : float
        ``simulation.dt`` when the table does not set it.
    """
    if not isinstance(data.get("rings"), dict) or not isinstance(data.get("model"), dict) or data["model"].get("law") != "robust":
        return data
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items()}
    sim = out.get("simulation") if isinstance(out.get("simulation"), dict) else {}
    choice = out["rings"].get("robust_gains", "auto")
    euler = choice == "euler" or (choice == "auto" and sim.get("integrator", integrator) == "euler")
    bundles = (ROBUST_RINGS, ROBUST_RINGS_EULER) if euler else (ROBUST_RINGS,)
    for bundle in bundles:
        for table, values in bundle.items():
            out[table] = {**(out.get(table) or {}), **values}
    shape = out["shape"] = dict(out.get("shape") or {})
    shape["b_L"] = 2.0 * float(shape.get("a_L", 3.0))
    if euler:
        try:
            prm = ShapeParams(**shape)
            gains = Gains(**out["gains"])
            spacing = float(polygon_spacing(int(out["rings"].get("first_count", 3)), prm.d_L))
            step = float(sim.get("dt", dt))
            margin = float(out["rings"].get("euler_margin", EULER_MARGIN))
            out["gains"]["c1_alpha"] = euler_ring_c1_alpha(gains.c1_alpha, gains.c2_alpha, prm, spacing, step, out["model"]["c2_gamma_tangential"], margin)
        except (ValueError, TypeError, ZeroDivisionError, OverflowError):
            pass  # the validator names the bad value
    return out


class RingsConfig(BaseModel):
    """Multi-circle formation settings; see the module docstring for the keys."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    first_count: int = Field(3, ge=2, description="agents on the first ring N_1, >= 2")
    counts: list[int] | None = Field(None, description="agents on rings 2 … n, each >= 2")
    radii: list[float] | None = Field(None, description="radii of rings 2 … n, increasing, > shape.d_L")
    d_eps: float = Field(1.5, gt=0, description="d_ε of eq. 12, > 0")
    amplitudes: list[float] = Field(default_factory=lambda: [1.0, 1.5, 3.0], description="a_1 … a_(n−1), each > 0")
    action: Literal["switching", "piecewise", "authors", "ranked"] = "switching"
    cutoffs: Literal["eq12", "authors"] = "eq12"
    slope: Literal["shared", "own"] = "shared"
    assignment: Literal["rank", "initial"] = "rank"
    switch_steps: int = Field(110, ge=1, description="switching period ts in steps of simulation.dt, >= 1")
    h_L: float = Field(0.2, gt=0, lt=1, description="bump parameter of the ring cut-offs, 0 < h_L < 1")
    sigmoid: Sigmoid = "phi_L"
    init: Literal["normal", "annulus"] = "normal"
    annulus_radius: Literal["area", "uniform"] = "area"
    min_distance: float = Field(0.0, ge=0, description="smallest distance between start positions of the annulus start in m, >= 0")
    annulus_half_width: float | None = Field(None, gt=0, description="half width of each ring's start annulus, > 0 (default: the ring's basin between cut-offs)")
    radius_tol: float = Field(0.1, gt=0, lt=1, description="on-ring tolerance relative to d, 0 < radius_tol < 1")
    spacing_tol: float = Field(0.1, gt=0, lt=1, description="adjacent-distance tolerance relative to d, 0 < spacing_tol < 1")
    settled_after_s: float = Field(80.0, ge=0, description="metrics: start of the settled window in s, >= 0 (80 s: the paper's leader waits for the rings)")
    speed_tol: float = Field(0.01, gt=0, lt=1, description="metrics: largest speed relative to the leader of a settled formation, as a fraction of d per second, 0 < speed_tol < 1")
    hold_s: float = Field(10.0, ge=0, description="metrics: a settled formation holds from its time to settle to the end, for at least this long in s, >= 0")
    robust_gains: Literal[ROBUST_GAINS] = Field("auto", description="model.law = 'robust': 'auto' (the gains for simulation.integrator), 'semi-implicit' or 'euler' (docs/multicircle.md)")
    euler_margin: float = Field(EULER_MARGIN, gt=0, lt=1, description="model.law = 'robust' with the Euler gains: fraction of the Euler bound k dt < c of the stiffest α ring mode that c1α uses, 0 < value < 1")

    @model_validator(mode="after")
    def _one_of(self) -> "RingsConfig":
        if (self.counts is None) == (self.radii is None):
            raise InputError("rings: give exactly one of rings.counts or rings.radii")
        others = self.counts if self.counts is not None else self.radii
        if len(others) < 1:
            raise InputError("rings.counts / rings.radii must list at least one ring beyond the first")
        if self.counts is not None and any(c < 2 for c in self.counts):
            raise InputError(f"rings.counts must all be >= 2; got {self.counts}")
        if len(self.amplitudes) != len(others):
            raise InputError(f"rings.amplitudes must hold n − 1 = {len(others)} values a_1 … a_(n−1); got {len(self.amplitudes)}")
        if any(a <= 0 for a in self.amplitudes):
            raise InputError(f"rings.amplitudes must all be > 0; got {self.amplitudes}")
        return self

    @property
    def n_rings(self) -> int:
        """Number of rings n."""
        return 1 + len(self.counts if self.counts is not None else self.radii)

    def plan(self, first_radius: float, kappa: float) -> RingPlan:
        """The :class:`~flockform.rings.RingPlan` of this table with d_L1 = ``first_radius`` and κ = ``kappa``."""
        return plan_rings(self.first_count, first_radius, counts=self.counts, radii=self.radii, kappa=kappa, d_eps=self.d_eps)

    def cutoff_radii(self, plan: RingPlan) -> np.ndarray:
        """Euclidean cut-offs of rings 1 … n−1, shape (n − 1,): eq. 12's, or the authors' ``d_Li + d_L1``."""
        if self.cutoffs == "authors":
            return plan.radii[:-1] + plan.radii[0]
        return plan.cutoffs

    def check(self, n_agents: int, dim: int, first_radius: float, kappa: float) -> RingPlan:
        """Plan the rings; check that ``agents.n`` equals the planned total and that ``agents.dim`` is 2.

        Raises
        ------
        ValueError
            Naming ``rings``/``agents.n`` and the numbers (a
            :class:`~flockform.rings.RingPlanError` for an infeasible plan).
        """
        if dim != 2:
            raise InputError(f"rings: multi-circle formations are planar; agents.dim must be 2, got {dim}")
        plan = self.plan(first_radius, kappa)
        cut = self.cutoff_radii(plan)
        if np.any(cut >= plan.radii[1:]):
            i = int(np.flatnonzero(cut >= plan.radii[1:])[0])
            raise InputError(
                f"rings.cutoffs = {self.cutoffs!r}: the cut-off of ring {i + 1}, {cut[i]:.4f}, does not lie inside the next ring "
                f"(radius {plan.radii[i + 1]:.4f}); use rings.cutoffs = 'eq12' or other counts"
            )
        if plan.total != n_agents:
            counts = " + ".join(str(c) for c in plan.counts)
            raise InputError(f"agents.n = {n_agents} does not match the rings' planned total {counts} = {plan.total}")
        return plan
