"""Obstacle shapes beyond circles and walls, one module each.

:data:`SHAPES` is the one registry: each name is a module of this package
that defines ``SHAPE``, a subclass of :class:`flockform.obstacles.PlacedConfig`
with

* ``table`` — its key in the ``[obstacles]`` table (a list of such tables);
* ``project(q, p, items, t)`` — the β-agents of eq. 4, positions and
  velocities of shape (B, N, K, D) for agents ``q, p`` (B, N, D);
* ``clearance(q, items, t)`` — signed distances (..., N, K), negative inside;
* ``draw(ax, t)`` — the obstacle in a plan view.

The ``[obstacles]`` table gets one optional list per registered shape, the
β term, the metrics and the figures use them like circles and walls. A new
shape is one module here plus its name in :data:`SHAPES` (docs/extending.md).

>>> from flockform.shapes import SHAPE_MODELS
>>> SHAPE_MODELS
()
"""

from __future__ import annotations

from importlib import import_module

from ..obstacles import PlacedConfig

__all__ = ["SHAPES", "SHAPE_MODELS"]

#: The shape modules of this package.
SHAPES: tuple[str, ...] = ()

#: Each registered shape's config model, in :data:`SHAPES` order.
SHAPE_MODELS: tuple[type[PlacedConfig], ...] = tuple(import_module(f"{__name__}.{name}").SHAPE for name in SHAPES)
