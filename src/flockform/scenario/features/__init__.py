"""Scenario features, each an :class:`~flockform.scenario.extension.Extension`.

:data:`EXTENSIONS` is the one registry: :func:`~flockform.scenario.runner.run_scenario`
consults its entries in this order. A new feature is one module in this
package plus one line here.
"""

from __future__ import annotations

from ..extension import Extension
from .obstacles import ObstacleExtension
from .plane import PlaneExtension
from .rings import RingsExtension

__all__ = ["EXTENSIONS"]

#: Every scenario feature, by the config table that switches it on.
EXTENSIONS: dict[str, Extension] = {
    "obstacles": ObstacleExtension(),
    "rings": RingsExtension(),
    "formation": PlaneExtension(),
}
