"""The backend table of eq. 4's α term: how it is evaluated, by name."""

from __future__ import annotations

from ..law import LawOptions
from ..pairs import make_backend
from .control import AlphaTerm, ControlTerm, GammaTerm, SingleCircleAction

__all__ = ["BACKENDS", "default_terms"]

#: Backends of the α term: the pair backends of :mod:`flockform.pairs` and the
#: compiled term of :mod:`flockform.terms.alpha_numba`.
BACKENDS: tuple[str, ...] = ("dense", "kdtree", "numba")


def default_terms(backend: str = "dense", law: LawOptions = LawOptions()) -> tuple[ControlTerm, ...]:
    """The α and γ terms of eq. 4 with the single-circle leader action.

    Parameters
    ----------
    backend : {"dense", "kdtree", "numba"}
        How the α term is evaluated: a pair backend of :mod:`flockform.pairs`,
        or ``"numba"`` for the compiled :class:`flockform.terms.alpha_numba.NumbaAlphaTerm`.
    law : LawOptions
        Its ``alpha_sigmoid`` and ``leader_sigmoid`` (:mod:`flockform.law`);
        the paper's law by default.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}; got {backend!r}")
    gamma = GammaTerm(action=SingleCircleAction(sigmoid=law.leader_sigmoid))
    if backend == "numba":
        from .alpha_numba import NumbaAlphaTerm  # imported on demand: numba's import is slow

        return (NumbaAlphaTerm(sigmoid=law.alpha_sigmoid), gamma)
    return (AlphaTerm(make_backend(backend), sigmoid=law.alpha_sigmoid), gamma)
