"""The ``[formation]`` table: the plane of a 3-D circular formation.

::

    [formation]
    plane_normal = [0.0, 1.0, 1.0]   # the circle lies in the plane through the leader with this normal
    plane_c1 = 100.0                 # position gain of the plane term
    plane_c2 = 20.0                  # velocity gain of the plane term

See :mod:`flockform.scenario.features.formation`.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ...errors import InputError

__all__ = ["FormationConfig"]


class FormationConfig(BaseModel):
    """Plane of a 3-D formation and the gains of the term that holds agents in it."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    plane_normal: list[float] = Field(description="normal of the formation plane through the leader, 3 finite numbers, non-zero")
    plane_c1: float = Field(100.0, gt=0, allow_inf_nan=False, description="position gain of the plane term, > 0")
    plane_c2: float = Field(20.0, gt=0, allow_inf_nan=False, description="velocity gain of the plane term, > 0")

    @model_validator(mode="after")
    def _unit(self) -> "FormationConfig":
        n = self.plane_normal
        if len(n) != 3 or not all(math.isfinite(v) for v in n) or math.sqrt(sum(v * v for v in n)) <= 1e-12:
            raise InputError(f"formation.plane_normal must be 3 finite numbers, not all zero; got {n}")
        return self

    @property
    def unit_normal(self) -> list[float]:
        """``plane_normal`` scaled to length 1."""
        norm = math.sqrt(sum(v * v for v in self.plane_normal))
        return [v / norm for v in self.plane_normal]
