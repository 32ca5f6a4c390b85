"""Scenario features, each an :class:`~flockform.scenario.extension.Extension`.

:data:`FEATURES` is the one registry: each name is a module of this package
that defines ``EXTENSION``, the table it adds to the scenario config is
``EXTENSION.table``, and :func:`~flockform.scenario.runner.run_scenario`
consults the extensions in this order. A new feature is one module here plus
its name in :data:`FEATURES` (docs/extending.md).

>>> from flockform.scenario.features import EXTENSIONS
>>> list(EXTENSIONS)
['obstacles', 'scaling', 'rings', 'formation', 'optimize']
"""

from __future__ import annotations

from importlib import import_module

from ..extension import Extension

__all__ = ["FEATURES", "EXTENSIONS"]

#: The feature modules of this package, in the order their hooks run.
FEATURES: tuple[str, ...] = ("obstacles", "scaling", "rings", "formation", "optimize")

#: Every feature's extension, by the config table that switches it on.
EXTENSIONS: dict[str, Extension] = {ext.table: ext for ext in (import_module(f"{__name__}.{name}").EXTENSION for name in FEATURES)}
