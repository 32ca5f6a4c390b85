"""The ``[optimize]`` table of a scenario: what is tuned, within which bounds, scored how.

Bounds are a box per free parameter. The paper gives none (Sec. II-F); the
built-in scenarios ``optimize-1`` … ``optimize-4`` document theirs. Pairs that
must be ordered (``a <= b`` and ``a_L <= b_L``, eq. 5) are searched over the
same box and decoded by sorting (:func:`flockform.optimize.problem.decode`).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..metrics.formation import AdjacencyRule
from ..params import PARAMETER_NAMES
from ..errors import InputError

__all__ = ["OptimizeConfig", "OPEN_UNIT_PARAMETERS"]

#: Parameters that must lie in the open interval (0, 1) (eq. 5, ρ_h and σ-norms).
OPEN_UNIT_PARAMETERS: frozenset[str] = frozenset({"eps", "h", "eps_L"})


class OptimizeConfig(BaseModel):
    """Settings of one optimisation problem (readings 9–10, docs/readings.md).

    Attributes
    ----------
    free : list of str
        Names (from :data:`flockform.params.PARAMETER_NAMES`) that are optimised;
        every other parameter keeps the scenario's ``[gains]``/``[shape]`` value.
    bounds : dict of str to (float, float)
        ``[low, high]`` for every free parameter, ``0 < low < high`` (and
        ``high < 1`` for ε, h, ε_L).
    population, iterations : int
        Population size and number of generations (the paper: 30 and 500).
        Generation 1 is the initial population.
    fitness_window : (float, float), optional
        Time window of eq. 15's sum; ``None`` (default) scores the final frame only
        (reading 9, docs/readings.md).
    adjacency : {"shortest", "angular"}
        Adjacent-distance rule of eq. 15 (reading 9, docs/readings.md; the paper's text: shortest).
    starts : int
        Robust mode: the fitness is the mean of eq. 15 over this many random
        starts, seeds ``seed, seed + 1, …`` of the scenario (1 = the paper's
        single start).
    heldout : int
        Number of held-out starts on which the optimum's success rate is
        reported; their seeds ``heldout_seed, heldout_seed + 1, …`` must not
        overlap the tuning seeds.
    heldout_seed : int
    penalty : float
        Fitness given to a candidate whose simulation diverges: non-finite
        costs, and costs above it, are set to it.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    free: list[str] = Field(min_length=1)
    bounds: dict[str, tuple[float, float]]
    population: int = Field(30, ge=4, le=10_000, description="population size, 4 <= population <= 10000")
    iterations: int = Field(500, ge=1, le=1_000_000, description="number of generations, >= 1")
    fitness_window: tuple[float, float] | None = None
    adjacency: AdjacencyRule = "shortest"
    starts: int = Field(1, ge=1, le=1000, description="starts averaged per candidate, 1 <= starts <= 1000")
    heldout: int = Field(20, ge=0, le=10_000, description="held-out starts for the success rate, >= 0")
    heldout_seed: int = Field(1_000_000, ge=0, description="first held-out seed, >= 0")
    penalty: float = Field(1e6, gt=0, description="fitness of a diverging candidate, > 0")

    @model_validator(mode="after")
    def _consistent(self) -> "OptimizeConfig":
        unknown = [n for n in self.free if n not in PARAMETER_NAMES]
        if unknown:
            raise InputError(f"optimize.free: unknown parameter(s) {unknown}; allowed: {list(PARAMETER_NAMES)}")
        if len(set(self.free)) != len(self.free):
            raise InputError(f"optimize.free: names must be unique; got {self.free}")
        missing = [n for n in self.free if n not in self.bounds]
        extra = [n for n in self.bounds if n not in self.free]
        if missing or extra:
            raise InputError(f"optimize.bounds must have exactly the free parameters; missing {missing}, not free {extra}")
        for name, (lo, hi) in self.bounds.items():
            if not 0 < lo < hi:
                raise InputError(f"optimize.bounds.{name} must satisfy 0 < low < high; got [{lo}, {hi}]")
            if name in OPEN_UNIT_PARAMETERS and hi >= 1:
                raise InputError(f"optimize.bounds.{name} must satisfy high < 1 ({name} is in (0, 1)); got [{lo}, {hi}]")
            if name == "kappa" and not (1 < lo and hi < 2):
                raise InputError(f"optimize.bounds.kappa must lie in (1, 2); got [{lo}, {hi}]")
        for first, second in (("a", "b"), ("a_L", "b_L")):
            if (first in self.free) != (second in self.free):
                raise InputError(f"optimize.free: {first} and {second} are decoded as an ordered pair (eq. 5) and must be free together")
        if self.fitness_window is not None and not 0 <= self.fitness_window[0] <= self.fitness_window[1]:
            raise InputError(f"optimize.fitness_window must satisfy 0 <= start <= end; got {self.fitness_window}")
        return self

    @property
    def fitness_rule(self) -> str:
        """A one-line description of the eq. 15 variant, recorded with every result."""
        window = "final frame" if self.fitness_window is None else f"window [{self.fitness_window[0]}, {self.fitness_window[1]}] s"
        robust = "" if self.starts == 1 else f", mean over {self.starts} starts"
        return f"eq. 15 at {window}, adjacency={self.adjacency}{robust}"
