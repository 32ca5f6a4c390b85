"""The ``[optimize]`` table: settings of ``flockform optimize`` (Sec. II-F).

A run of the scenario ignores it; :mod:`flockform.optimize` reads it. It is
registered here so that every optional table of a scenario has one place.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...optimize.settings import OptimizeConfig
from ..extension import Extension

if TYPE_CHECKING:
    from ..config import ScenarioConfig

__all__ = ["EXTENSION", "OptimizeTable"]


class OptimizeTable(Extension):
    """The ``[optimize]`` table; it changes nothing in a run (:meth:`applies` is false)."""

    table = "optimize"
    model = OptimizeConfig

    def applies(self, cfg: ScenarioConfig) -> bool:
        """Never: a run ignores the table.

        Parameters
        ----------
        cfg : ScenarioConfig

        Returns
        -------
        bool
        """
        return False


#: The extension this module registers (:data:`flockform.scenario.features.FEATURES`).
EXTENSION = OptimizeTable()
