"""Typed, frozen, validated parameters of the control law (eq. 4–6).

:class:`Gains` holds the gains of eq. 4, :class:`ShapeParams` the shape
parameters of eqs. 5–6 and Assumption 2, and :class:`ControllerParams` both.
Every model is frozen and rejects unknown keyword arguments; each out-of-range
value raises :class:`pydantic.ValidationError` (a ``ValueError``) that names the
field and the allowed range.

:class:`BatchParams` is the array form used by the engine: one value per batch
member, shape ``(B,)``, so that a whole optimiser population is simulated in one
call.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator
from .errors import InputError

__all__ = ["Gains", "ShapeParams", "ControllerParams", "BatchParams", "PARAMETER_NAMES"]

_MODEL_CONFIG = ConfigDict(frozen=True, extra="forbid", validate_default=True)


class Gains(BaseModel):
    """Gains of eq. 4; all must be > 0 (the paper, text below eq. 4).

    Defaults are the Sec. III-B values (c1α = 8.1, c2α = 2.3, c1γ = 6.5,
    c2γ = 8) and Table 2's β gains (c1β = 15, c2β = 7).
    """

    model_config = _MODEL_CONFIG

    c1_alpha: float = Field(8.1, gt=0, description="c1α, agent–agent gradient gain")
    c2_alpha: float = Field(2.3, gt=0, description="c2α, agent–agent velocity consensus gain")
    c1_beta: float = Field(15.0, gt=0, description="c1β, agent–obstacle gradient gain")
    c2_beta: float = Field(7.0, gt=0, description="c2β, agent–obstacle velocity gain")
    c1_gamma: float = Field(6.5, gt=0, description="c1γ, agent–leader gradient gain")
    c2_gamma: float = Field(8.0, gt=0, description="c2γ, agent–leader velocity gain")


class ShapeParams(BaseModel):
    """Shape parameters of eqs. 5–6, Assumption 2 and eq. 8.

    Defaults are the values the paper fixes in its optimisation scenarios 2 and
    3 (a = b = 5, a_L = b_L = 3, ε = 0.1, h = 0.2, ε_L = 0.1; reading 10, docs/readings.md),
    κ = 1.2 (Fig. 1), d_L = 5 and a_σL = 1 (Assumption 2).
    """

    model_config = _MODEL_CONFIG

    a: float = Field(5.0, gt=0, description="attraction level a of φ (φ → a as z → ∞), 0 < a <= b")
    b: float = Field(5.0, gt=0, description="repulsion level b of φ (φ → −b as z → −∞), b >= a")
    a_L: float = Field(3.0, gt=0, description="leader sigmoid a_L, 0 < a_L <= b_L")
    b_L: float = Field(3.0, gt=0, description="leader sigmoid b_L, b_L >= a_L")
    eps: float = Field(0.1, gt=0, lt=1, description="σ-norm ε of the α interaction, 0 < ε < 1")
    h: float = Field(0.2, gt=0, lt=1, description="bump parameter h of ρ_h, 0 < h < 1")
    eps_L: float = Field(0.1, gt=0, lt=1, description="σ-norm ε_L of the leader interaction, 0 < ε_L < 1")
    kappa: float = Field(1.2, gt=1, lt=2, description="interaction range ratio κ = r/d, 1 < κ < 2")
    d_L: float = Field(5.0, gt=0, description="desired agent–leader distance d_L > 0")
    a_sigma_L: float = Field(1.0, gt=0, description="leader slope a_σL of Assumption 2, > 0")

    @model_validator(mode="after")
    def _ordered(self) -> "ShapeParams":
        if self.a > self.b:
            raise InputError(f"a must satisfy 0 < a <= b (eq. 5); got a={self.a}, b={self.b}")
        if self.a_L > self.b_L:
            raise InputError(f"a_L must satisfy 0 < a_L <= b_L (eq. 5); got a_L={self.a_L}, b_L={self.b_L}")
        return self


#: Names of the flat parameter vector, in order: the 11 optimised by the paper
#: (Sec. II-F) followed by the remaining gains and shape parameters.
PARAMETER_NAMES: tuple[str, ...] = (
    "c1_alpha",
    "c2_alpha",
    "c1_gamma",
    "c2_gamma",
    "a",
    "b",
    "a_L",
    "b_L",
    "eps",
    "h",
    "eps_L",
    "c1_beta",
    "c2_beta",
    "kappa",
    "d_L",
    "a_sigma_L",
)


class ControllerParams(BaseModel):
    """Gains and shape parameters together, with a flat-vector round trip."""

    model_config = _MODEL_CONFIG

    gains: Gains = Field(default_factory=Gains)
    shape: ShapeParams = Field(default_factory=ShapeParams)

    def to_vector(self, names: Sequence[str] = PARAMETER_NAMES) -> np.ndarray:
        """Return the named parameters as a float vector of shape ``(len(names),)``."""
        flat = {**self.gains.model_dump(), **self.shape.model_dump()}
        unknown = [n for n in names if n not in flat]
        if unknown:
            raise InputError(f"unknown parameter name(s) {unknown}; allowed: {list(PARAMETER_NAMES)}")
        return np.array([flat[n] for n in names], dtype=float)

    def with_vector(self, vector: Sequence[float] | np.ndarray, names: Sequence[str] = PARAMETER_NAMES) -> "ControllerParams":
        """Return a copy with the named parameters replaced from ``vector`` (validated).

        Parameters
        ----------
        vector : array_like, shape (len(names),)
        names : sequence of str
            Any subset of :data:`PARAMETER_NAMES`.
        """
        vec = np.asarray(vector, dtype=float)
        if vec.shape != (len(names),):
            raise InputError(f"vector must have shape ({len(names)},) to match names; got {vec.shape}")
        gain_fields = set(Gains.model_fields)
        shape_fields = set(ShapeParams.model_fields)
        g = self.gains.model_dump()
        s = self.shape.model_dump()
        for n, v in zip(names, vec):
            if n in gain_fields:
                g[n] = float(v)
            elif n in shape_fields:
                s[n] = float(v)
            else:
                raise InputError(f"unknown parameter name {n!r}; allowed: {list(PARAMETER_NAMES)}")
        return ControllerParams(gains=Gains(**g), shape=ShapeParams(**s))


@dataclass(frozen=True)
class BatchParams:
    """Controller parameters as arrays of shape ``(B,)``, one entry per batch member.

    Build it with :meth:`from_params`; the engine reads the fields directly and
    broadcasts them against ``(B, N)`` or ``(B, N, N)`` arrays.
    """

    c1_alpha: np.ndarray
    c2_alpha: np.ndarray
    c1_beta: np.ndarray
    c2_beta: np.ndarray
    c1_gamma: np.ndarray
    c2_gamma: np.ndarray
    a: np.ndarray
    b: np.ndarray
    a_L: np.ndarray
    b_L: np.ndarray
    eps: np.ndarray
    h: np.ndarray
    eps_L: np.ndarray
    kappa: np.ndarray
    d_L: np.ndarray
    a_sigma_L: np.ndarray

    @classmethod
    def from_params(cls, params: ControllerParams | Sequence[ControllerParams], batch: int | None = None) -> "BatchParams":
        """Stack one or several :class:`ControllerParams` into ``(B,)`` arrays.

        Parameters
        ----------
        params : ControllerParams or sequence of them
            A single object is repeated ``batch`` times (default 1).
        batch : int, optional
            Batch size when ``params`` is a single object.

        Returns
        -------
        BatchParams
            Every field an array of shape ``(B,)``.
        """
        if isinstance(params, ControllerParams):
            n = 1 if batch is None else int(batch)
            if n < 1:
                raise InputError(f"batch must be >= 1; got {batch}")
            params = [params] * n
        elif batch is not None and batch != len(params):
            raise InputError(f"batch={batch} does not match len(params)={len(params)}")
        if len(params) == 0:
            raise InputError("params must hold at least one ControllerParams")
        rows = [{**p.gains.model_dump(), **p.shape.model_dump()} for p in params]
        return cls(**{f.name: np.array([r[f.name] for r in rows], dtype=float) for f in fields(cls)})

    @property
    def batch_size(self) -> int:
        """Number of batch members ``B``."""
        return int(self.c1_alpha.shape[0])
