"""The backend table of eq. 4's α term: how it is evaluated, by name.

:data:`ALPHA_BACKENDS` is the one list of backends: the config's
``simulation.backend`` values, the CLI help and the docs are derived from it.
A new backend is one entry here (a factory of the α term).

>>> from flockform.terms.backends import BACKENDS
>>> BACKENDS
('dense', 'kdtree', 'numba')
"""

from __future__ import annotations

from functools import partial
from typing import Callable

from ..errors import InputError
from ..law import LawOptions
from ..pairs import PAIR_BACKENDS, make_backend
from .control import AlphaTerm, ControlTerm, GammaTerm, SingleCircleAction

__all__ = ["ALPHA_BACKENDS", "BACKENDS", "default_terms"]


def _pair_alpha(name: str, sigmoid: str, unit_repulsion: bool) -> ControlTerm:
    """The NumPy α term over pair backend ``name`` of :mod:`flockform.pairs`."""
    return AlphaTerm(make_backend(name), sigmoid=sigmoid, unit_repulsion=unit_repulsion)


def _numba_alpha(sigmoid: str, unit_repulsion: bool) -> ControlTerm:
    """The compiled α term (imported on demand: numba's import is slow)."""
    from .alpha_numba import NumbaAlphaTerm

    return NumbaAlphaTerm(sigmoid=sigmoid, unit_repulsion=unit_repulsion)


#: Factories of the α term, by backend name (called with the law's
#: ``alpha_sigmoid`` and ``alpha_unit_repulsion``):
#: the pair backends of :mod:`flockform.pairs` and the compiled term of
#: :mod:`flockform.terms.alpha_numba`.
ALPHA_BACKENDS: dict[str, Callable[[str, bool], ControlTerm]] = {name: partial(_pair_alpha, name) for name in PAIR_BACKENDS} | {"numba": _numba_alpha}

#: The backend names, in table order.
BACKENDS: tuple[str, ...] = tuple(ALPHA_BACKENDS)


def default_terms(backend: str = "dense", law: LawOptions = LawOptions()) -> tuple[ControlTerm, ...]:
    """The α and γ terms of eq. 4 with the single-circle leader action.

    Parameters
    ----------
    backend : str
        How the α term is evaluated, a name of :data:`BACKENDS`: a pair
        backend of :mod:`flockform.pairs`, or ``"numba"`` for the compiled
        :class:`flockform.terms.alpha_numba.NumbaAlphaTerm`.
    law : LawOptions
        Its ``alpha_sigmoid``, ``leader_sigmoid``, ``alpha_unit_repulsion`` and
        ``c2_gamma_tangential`` (:mod:`flockform.law`); the paper's law by default.

    Returns
    -------
    tuple of ControlTerm
        The α term, then the γ term.
    """
    if backend not in ALPHA_BACKENDS:
        raise InputError(f"backend must be one of {BACKENDS}; got {backend!r}")
    gamma = GammaTerm(action=SingleCircleAction(sigmoid=law.leader_sigmoid), tangential=law.c2_gamma_tangential)
    return (ALPHA_BACKENDS[backend](law.alpha_sigmoid, law.alpha_unit_repulsion), gamma)
