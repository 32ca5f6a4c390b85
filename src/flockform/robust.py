"""The robust controller mode, ``[model] law = "robust"``: the single-circle law that forms.

The paper's law (eq. 4 with the Sec. III-B gains) forms the polygon from
fresh N(0, 10²) starts in about 73 % of seeds at N = 8 and not at all under
explicit Euler at dt = 0.1 (docs/robust.md). The robust mode is one bundle,
measured and argued in docs/robust.md:

* the authors' α sigmoid, ``φ((z − d_α)/d)`` inside φ_α (eq. 5 with the
  argument divided by the Euclidean spacing d of eq. 8), with c1α from one
  rule of N (:func:`robust_c1_alpha`) that holds the α pair stiffness at
  about 25 s⁻² for every N, so that explicit Euler at dt = 0.1 stays stable;
* asymmetric levels ``b = b_L = 10`` (eq. 5; a = 5, a_L = 3): an agent inside
  the ring is pushed out by up to ``c1γ b_L`` instead of ``c1γ a_L``, so it is
  no longer held between the γ repulsion and the ring's α repulsion, and
  close pairs repel harder;
* split leader damping (γ term of eq. 4): the radial part of ``p_i − p_r``
  (about the leader) is damped by ``c2γ = 3``, the tangential part by
  ``c2γ_t = min(0.5, 10/N)`` (``model.c2_gamma_tangential``, rule of N in
  :func:`robust_c2_gamma_tangential`). Sliding along the ring
  is what equalises the gaps; the paper's ``c2γ = 8`` on every direction
  overdamps it into a creep (N = 31 never settles within 30 s), while the
  radial and translational motion, which a moving leader excites, stay
  damped;
* ``c2α = 4`` instead of 2.3 and ``c1γ = 6`` instead of 6.5 (eq. 4): more
  consensus damping for the α modes under explicit Euler;
* from N = 200 on, the large-ring values :data:`LARGE_RING_VALUES`
  (:func:`robust_values`): ``c2α = 2.5``, because the arrival of a large
  ring stacks agents so close that the consensus term of eq. 4 sums c2α
  over several neighbours and the step of eq. 3 barely damps their
  relative velocity at c2α = 4; and ``b_L = 30``, which pushes an agent that
  plunges through the ring back out harder;
* the leader feedforward (``model.leader_feedforward``): every agent adds the
  leader's velocity change per step, so a formation at rest relative to the
  leader moves with it exactly under both schemes of eq. 3
  (:func:`flockform.engine.checks.leader_feedforward`);
* the Euler look-ahead (``model.euler_lookahead``, the rule of the
  integrator): under explicit Euler eq. 4 is evaluated at the positions after
  the step, ``q + dt p``, which every agent knows before the step; the closed
  loop is then the semi-implicit scheme one step later
  (:func:`flockform.engine.reference.lookahead_context`);
* hole filling (``model.hole_filling``, rule of N in
  :func:`robust_hole_filling`): from N = 200 agents on (2-D), an agent on the
  circle whose next agent around the leader is farther than the α range r
  slides into that hole at ``c_h = 0.005`` m/s²
  (:class:`flockform.terms.holes.HoleFillingTerm`). A large ring that forms
  in pieces keeps holes that no α force crosses; below N = 200 the ring's α
  pressure closes them and the rule is off.

Every other value is the paper's. The bundle fills only the keys a scenario
does not set itself: ``[gains] c2_gamma = 8`` in a robust scenario wins.
"""

from __future__ import annotations

import math
from typing import Any

from .params import ShapeParams

__all__ = [
    "ROBUST_VALUES",
    "LARGE_RING_VALUES",
    "LARGE_RING_MIN_N",
    "ALPHA_STIFFNESS",
    "HOLE_FILLING_GAIN",
    "HOLE_FILLING_MIN_N",
    "robust_defaults",
    "robust_values",
    "robust_c1_alpha",
    "robust_c2_gamma_tangential",
    "robust_hole_filling",
    "apply_law_defaults",
]

#: The gain and shape values of the robust mode, by table and key (c1α comes
#: from :func:`robust_c1_alpha`).
ROBUST_VALUES: dict[str, dict[str, float]] = {
    "gains": {"c2_alpha": 4.0, "c1_gamma": 6.0, "c2_gamma": 3.0},
    "shape": {"b": 10.0, "b_L": 10.0},
}

#: The values that replace those of :data:`ROBUST_VALUES` from
#: :data:`LARGE_RING_MIN_N` agents on (:func:`robust_values`).
LARGE_RING_VALUES: dict[str, dict[str, float]] = {
    "gains": {"c2_alpha": 2.5},
    "shape": {"b_L": 30.0},
}

#: The robust mode uses :data:`LARGE_RING_VALUES` and fills holes from this many agents on.
LARGE_RING_MIN_N = 200

#: K of the c1α rule of :func:`robust_c1_alpha`.
ALPHA_STIFFNESS = 30.0


#: c_h of the hole-filling rule (m/s²) where :func:`robust_hole_filling` turns it on.
HOLE_FILLING_GAIN = 0.005

#: The robust mode fills holes from this many agents on (:data:`LARGE_RING_MIN_N`).
HOLE_FILLING_MIN_N = LARGE_RING_MIN_N


def robust_values(n: int) -> dict[str, dict[str, float]]:
    """The robust mode's gain and shape values for N agents, by table and key (a fresh copy).

    :data:`ROBUST_VALUES` below N = 200; from N = 200 on, with
    :data:`LARGE_RING_VALUES` over them (c2α = 2.5, b_L = 30). Measured and
    argued in docs/robust.md ("The method, argued", item 8):

    * The consensus part of eq. 4, ``Σ_j c2α a_ij (p_j − p_i)``, moves an
      agent's velocity towards its neighbours'. The step of eq. 3 damps its
      fastest mode, neighbours whose relative velocities alternate in sign,
      by the factor ``1 − dt c2α λ_max`` per step (``λ_max`` the largest
      eigenvalue of the Laplacian weighted by the ``a_ij`` of eq. 6), and
      not at all from ``dt c2α λ_max = 2`` on. While a large ring arrives,
      its agents stack in lanes and ``λ_max`` reaches 4–5: at c2α = 4 and
      dt = 0.1 the factor reaches −0.5 to −1.1 and the lanes' relative
      velocities turn into close passes; at c2α = 2.5 it stays above −0.3.
    * An agent that arrives late and fast plunges through the formed ring;
      b_L = 30 (instead of 10) pushes it back out harder (item 1), before it
      meets the ring's agents a second time.

    Below N = 200 every target was met with :data:`ROBUST_VALUES`, so those
    values stay there.

    Parameters
    ----------
    n : int
        The number of agents, ``agents.n``.

    Returns
    -------
    dict
        ``{table: {key: value}}`` for the ``[gains]`` and ``[shape]`` tables.
    """
    values = robust_defaults()
    if n >= LARGE_RING_MIN_N:
        for table, large in LARGE_RING_VALUES.items():
            values[table].update(large)
    return values


def robust_hole_filling(n: int, dim: int = 2) -> float:
    """The robust mode's rule of N for the hole-filling gain: ``c_h = 0.005`` m/s² for N >= 200 in 2-D, else 0.

    A hole of a ring, a gap wider than the α range r, is closed by the α
    pressure of the other gaps, which are then narrower than d by about
    ``0.2 d / N`` each: at N <= 100 that closes it (every target of
    docs/robust.md at N <= 100 is met without the rule); at N = 1000 it does
    not within 300 s, and the rule closes it (docs/robust.md, "The method, argued", item 7).
    The rule is defined about the leader in the plane, so it is off in 3-D.

    Parameters
    ----------
    n : int, >= 2
    dim : int
        ``agents.dim``.

    Returns
    -------
    float
    """
    return HOLE_FILLING_GAIN if (n >= HOLE_FILLING_MIN_N and dim == 2) else 0.0


def robust_c2_gamma_tangential(n: int) -> float:
    """The robust mode's rule of N for the tangential leader damping: ``c2γ_t = min(0.5, 10/N)``.

    The slowest way a ring evens out its gaps is its longest tangential wave,
    whose stiffness falls like ``(2π/N)²``; a fixed damping overdamps it more
    and more as N grows (N = 100 never settles within 60 s at 0.5), so the
    damping falls like 1/N above N = 20.

    Parameters
    ----------
    n : int, >= 2

    Returns
    -------
    float
    """
    return min(0.5, 10.0 / n)


def robust_c1_alpha(n: int, d_L: float, eps: float, a: float, b: float, stiffness: float = ALPHA_STIFFNESS) -> float:
    """The robust mode's rule of N for c1α: ``c1α = K (1 + ε d²) / (((a + b)/2) d)``.

    With d the eq. 8 spacing ``2 d_L sin(π/N)`` and the authors' α sigmoid
    ``φ((z − d_α)/d)``, the α pair stiffness at the polygon is
    ``c1α ((a + b)/2) σ1'(c) d / (1 + ε d²)`` (eq. 5: ``dz/ds = s/sqrt(1 + ε s²)``
    at s = d, and the sigmoid's slope ``((a + b)/2) σ1'(c) / d``), so the rule
    makes it ``K σ1'(c)`` for every N: about 25 s⁻² with K = 30, a = 5, b = 10.
    That keeps ``dt k`` below the α consensus damping for explicit Euler at
    dt = 0.1 at N = 8 as at N = 31.

    Parameters
    ----------
    n : int, >= 2
    d_L, eps, a, b : float
        Shape values of eq. 5 (``0 < a <= b``).
    stiffness : float
        K.

    Returns
    -------
    float
    """
    d = 2.0 * d_L * math.sin(math.pi / n)
    return stiffness * (1.0 + eps * d * d) / (0.5 * (a + b) * d)


def robust_defaults() -> dict[str, dict[str, float]]:
    """A fresh copy of :data:`ROBUST_VALUES`."""
    return {table: dict(values) for table, values in ROBUST_VALUES.items()}


def apply_law_defaults(data: Any, default_n: int = 8) -> Any:
    """Fill the robust bundle into a raw scenario table where ``model.law`` resolves to ``"robust"``.

    ``model.law`` missing means ``"robust"`` (the default of
    :class:`flockform.law.ModelConfig`). Keys the table already sets are kept;
    c1α, unless given, follows :func:`robust_c1_alpha` for the table's
    ``agents.n`` and shape values, and ``model.c2_gamma_tangential``, unless
    given, follows :func:`robust_c2_gamma_tangential`, and
    ``model.hole_filling``, unless given, :func:`robust_hole_filling` (with
    ``agents.dim``). Anything that is not a table is returned
    unchanged for the validator to reject.

    Parameters
    ----------
    data : dict
        The raw (unvalidated) scenario table.
    default_n : int
        ``agents.n`` when the table does not set it (the ``[agents]`` default).

    Returns
    -------
    dict
        A copy with the robust gains and shape values filled in, or ``data``.
    """
    if not isinstance(data, dict):
        return data
    model = data.get("model", {})
    law = model.get("law", "robust") if isinstance(model, dict) else None
    if law != "robust":
        return data
    agents = data.get("agents", {})
    try:
        n = int(agents.get("n", default_n)) if isinstance(agents, dict) else None
    except (TypeError, ValueError, OverflowError):
        n = None  # the validator names a bad n
    out = dict(data)
    for table, values in robust_values(n if n is not None else default_n).items():
        given = out.get(table, {})
        if not isinstance(given, dict):
            return data
        out[table] = {**values, **given}
    if n is None:
        return out
    if n >= 2 and isinstance(model, dict) and "c2_gamma_tangential" not in model:
        out["model"] = {**model, "c2_gamma_tangential": robust_c2_gamma_tangential(n)}
    dim = agents.get("dim", 2)
    if n >= 2 and isinstance(model, dict) and "hole_filling" not in model and dim in (2, 3):
        out["model"] = {**out.get("model", model), "hole_filling": robust_hole_filling(n, int(dim))}
    if "c1_alpha" not in out["gains"]:
        shape = {name: field.default for name, field in ShapeParams.model_fields.items()} | out["shape"]
        try:
            c1 = robust_c1_alpha(n, float(shape["d_L"]), float(shape["eps"]), float(shape["a"]), float(shape["b"]))
        except (TypeError, ValueError, ZeroDivisionError, OverflowError):
            return out  # a bad n or shape value: the validator names it
        if math.isfinite(c1) and c1 > 0:
            out["gains"]["c1_alpha"] = c1
    return out

