"""Which version of the control law of eq. 4 a run uses: the ``[model]`` table.

The paper prints one law; the first author's published MATLAB scripts compute
a slightly different one (docs/authors.md). Each difference is a *deviation*
that can be switched on its own; a *law* is a named bundle of deviations.

:data:`LAWS` is the one list of laws. ``model.law`` accepts its keys, the CLI
help and the docs list them from here; a new law is one more entry (and, if it
needs a new deviation, one more field of :class:`LawOptions` whose default is
the paper's behaviour).

The four deviations, each ``"paper"`` or ``"authors"``:

``alpha_sigmoid``
    Argument of the α sigmoid inside ``φ_α`` (eq. 5). ``paper``:
    ``σ1(z − d_α + c)``; ``authors``: ``σ1((z − d_α)/d + c)`` with d the
    current Euclidean spacing of eq. 8 (the α stiffness drops by the factor d).
``leader_sigmoid``
    Argument of the leader sigmoid ``φ_L`` (eq. 5, Assumption 2). ``paper``:
    ``a_σL (z − d_αL)/d_αL + c_L``; ``authors``: ``(z − d_αL)/d_L + c_L`` with
    the current Euclidean d_L (so the slope follows 1/d_L when d_L changes).
``beta_velocity``
    Velocity part of the β term (eq. 4). ``paper``:
    ``c2β Σ b_ik (p̂_ik − p_i)`` with the projected β-agent velocity ``p̂``;
    ``authors``: ``p̂ = 0``, i.e. pure damping ``−c2β Σ b_ik p_i``.
``failure_timing``
    When a failed agent's velocity is zeroed (Assumption 3). ``paper``: before
    the step, so it does not move at its failure step; ``authors``: after it,
    so it moves once more with its old velocity and (in ``frozen`` failure
    mode) its neighbours see that velocity once. N of eq. 8 drops in the
    failure step in both (with ``failures.detection_delay = 0``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator
from .choices import OneOf
from .errors import InputError

__all__ = ["Variant", "LawOptions", "LAWS", "DEVIATIONS", "ModelConfig", "law_names"]

Variant = Literal["paper", "authors"]


@dataclass(frozen=True)
class LawOptions:
    """The resolved deviations of one run (module docstring), each ``"paper"`` or ``"authors"``."""

    alpha_sigmoid: Variant = "paper"
    leader_sigmoid: Variant = "paper"
    beta_velocity: Variant = "paper"
    failure_timing: Variant = "paper"
    #: Tangential leader damping of the robust mode (docs/robust.md): None is
    #: the paper's isotropic ``−c2γ (p_i − p_r)``; a gain c splits it into
    #: ``−c2γ v_rad − c v_tan`` (radial and tangential parts of ``p_i − p_r``
    #: about the leader).
    c2_gamma_tangential: float | None = None
    #: Robust α repulsion (docs/robust.md): False is eq. 5's σ-gradient
    #: ``n_ij = (q_j − q_i)/sqrt(1 + ε‖q_j − q_i‖²)`` everywhere; True uses
    #: ``(q_j − q_i)/‖q_j − q_i‖ · d/sqrt(1 + ε d²)`` where φ_α < 0 (repulsion),
    #: so a close pair is pushed apart as hard as at the polygon spacing instead
    #: of with a force that vanishes at contact.
    alpha_unit_repulsion: bool = False
    #: Leader feedforward of the robust mode: each agent adds the leader's
    #: velocity increment over the step divided by dt (a quantity the leader
    #: can broadcast), so a change of leader velocity moves the whole formation.
    leader_feedforward: bool = False
    #: Euler look-ahead of the robust mode (docs/robust.md): under explicit
    #: Euler every position that enters u (agents' and leader's) is the one
    #: after the step, ``q + dt p``; ignored under semi-implicit Euler.
    euler_lookahead: bool = False
    #: Hole filling of the robust mode (docs/robust.md, "The method, argued", item 7): the
    #: gain ``c_h`` (m/s²) of :class:`flockform.terms.holes.HoleFillingTerm`;
    #: 0 is off (the paper's law). 2-D, single circle only.
    hole_filling: float = 0.0


#: Names of the deviations, in the order of the docs (the paper-or-authors
#: switches; ``c2_gamma_tangential`` is the robust mode's own option).
DEVIATIONS: tuple[str, ...] = ("alpha_sigmoid", "leader_sigmoid", "beta_velocity", "failure_timing")

#: The robust mode's own options (not paper-or-authors switches).
ROBUST_OPTIONS: tuple[str, ...] = ("c2_gamma_tangential", "alpha_unit_repulsion", "leader_feedforward", "euler_lookahead", "hole_filling")

#: The laws ``model.law`` accepts. Add a law here (one entry).
LAWS: dict[str, LawOptions] = {
    "paper": LawOptions(),
    "authors": LawOptions(**{name: "authors" for name in DEVIATIONS}),
    # The mode that forms (flockform.robust, docs/robust.md): the authors' α
    # sigmoid plus the gain bundle of flockform.robust.ROBUST_VALUES.
    "robust": LawOptions(alpha_sigmoid="authors", c2_gamma_tangential=0.5, alpha_unit_repulsion=True, leader_feedforward=True, euler_lookahead=True),
}


def law_names() -> tuple[str, ...]:
    """The accepted values of ``model.law``, in registry order."""
    return tuple(LAWS)


class ModelConfig(BaseModel):
    """The ``[model]`` table: ``law`` picks a bundle, each deviation key overrides one item.

    ``law = "authors"`` with ``beta_velocity = "paper"`` is the authors' law
    with the paper's β velocity term, for instance.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    law: Annotated[str, OneOf(law_names)] = Field("robust", description="control law bundle: one of the names in flockform.law.LAWS (default 'robust', the mode that forms; the paper scenarios name 'paper')")
    alpha_sigmoid: Variant | None = Field(None, description="α sigmoid argument: 'paper' (z − d_α + c) or 'authors' ((z − d_α)/d + c)")
    leader_sigmoid: Variant | None = Field(None, description="leader sigmoid argument: 'paper' (a_σL(z − d_αL)/d_αL + c_L) or 'authors' ((z − d_αL)/d_L + c_L)")
    beta_velocity: Variant | None = Field(None, description="β velocity term: 'paper' (p̂ projected) or 'authors' (p̂ = 0, pure damping)")
    failure_timing: Variant | None = Field(None, description="failed agent's velocity zeroed 'paper' (before its failure step) or 'authors' (after it)")
    c2_gamma_tangential: float | None = Field(None, gt=0, le=100, description="tangential leader damping gain of the split γ damping, 0 < value <= 100 (robust law: 0.5)")
    alpha_unit_repulsion: bool | None = Field(None, description="α repulsion along the unit vector, scaled to the polygon spacing (robust law: true)")
    leader_feedforward: bool | None = Field(None, description="add the leader's velocity increment per step (robust law: true)")
    euler_lookahead: bool | None = Field(None, description="under explicit Euler, evaluate u at the positions after the step, q + dt p (robust law: true)")
    hole_filling: float | None = Field(None, ge=0, le=10, description="gain c_h (m/s²) of the hole-filling rule, 0 <= value <= 10, 0 = off; 2-D single circle only (robust law: 0.005 from N = 200 agents on in 2-D, else 0)")

    @field_validator("law")
    @classmethod
    def _known_law(cls, value: str) -> str:
        if value not in LAWS:
            raise InputError(f"model.law must be one of {', '.join(repr(n) for n in LAWS)}; got {value!r}")
        return value

    @property
    def options(self) -> LawOptions:
        """The law's deviations with this table's per-item overrides applied."""
        overrides = {name: getattr(self, name) for name in (*DEVIATIONS, *ROBUST_OPTIONS) if getattr(self, name) is not None}
        return replace(LAWS[self.law], **overrides)
