"""The ``[scaling]`` feature: the Sec. II-D size-scaling supervisor.

A scenario with a ``[scaling]`` table (``enabled = true``) and an
``[obstacles]`` table gets :class:`~flockform.supervisors.scaling.ScalingSupervisor`
(``supervisor = "flockform"``, the default) or
:class:`~flockform.supervisors.scaling.AuthorsScalingSupervisor`
(``supervisor = "authors"``, docs/authors.md); both read the same β
interaction as the obstacle feature's β term. Its
events and the formation radius are in the obstacle feature's metrics.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

from ...errors import InputError
from ...obstacles import ObstacleField
from ...params import BatchParams
from ...state import State
from ...supervisors.scaling import AuthorsScalingSupervisor, ScalingConfig, ScalingSupervisor
from ...terms.beta import BetaSettings
from ..extension import Extension, SimulationParts

if TYPE_CHECKING:
    from ..config import ScenarioConfig

__all__ = ["EXTENSION", "ScalingExtension"]


class ScalingExtension(Extension):
    """The ``[scaling]`` table: adds the size-scaling supervisor (module docstring)."""

    table = "scaling"
    model = ScalingConfig

    def check(self, cfg: ScenarioConfig) -> None:
        """A ``[scaling]`` table needs an ``[obstacles]`` table (see :meth:`Extension.check`)."""
        if cfg.obstacles is None:
            raise InputError("scaling: a [scaling] table needs an [obstacles] table (the radius reacts to obstacles)")

    def contribute(self, cfg: ScenarioConfig, seeds: Sequence[int], parts: SimulationParts, state: State) -> None:
        """Add the supervisor when ``scaling.enabled`` (see :meth:`Extension.contribute`)."""
        if not cfg.scaling.enabled:
            return
        field = ObstacleField.from_config(cfg.obstacles)
        settings = BetaSettings.from_config(cfg.obstacles, parts.formation.spacing.copy())
        params = BatchParams.from_params(cfg.controller_params, batch=len(seeds))
        if cfg.scaling.supervisor == "authors":
            parts.supervisors.append(AuthorsScalingSupervisor(field, settings, params, cfg.scaling))
        else:
            parts.supervisors.append(ScalingSupervisor(field, settings, params, cfg.scaling, parts.leader))


#: The extension this module registers (:data:`flockform.scenario.features.FEATURES`).
EXTENSION = ScalingExtension()
