"""Marker for a config field whose value is a name from a registry that can grow.

A fixed list is a ``Literal[TUPLE]`` annotation; a registry that a user may
extend at run time (the laws of :data:`flockform.law.LAWS`) is instead
annotated ``Annotated[str, OneOf(names)]`` and checked by a validator. Both
reach :func:`flockform.scenario.config.choice_fields`, and from there the CLI
help and docs/cli.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

__all__ = ["OneOf"]


@dataclass(frozen=True)
class OneOf:
    """Field metadata: the value is one of ``names()``.

    Parameters
    ----------
    names : callable
        Returns the accepted values, in registry order.

    Examples
    --------
    >>> OneOf(lambda: ("a", "b")).names()
    ('a', 'b')
    """

    names: Callable[[], tuple[str, ...]]
