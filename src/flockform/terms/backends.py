"""The backend table of eq. 4's α term: how it is evaluated, by name, and the automatic choice.

:data:`ALPHA_BACKENDS` is the one table of backends; :data:`BACKENDS` (the
table's names after ``auto``) gives the config's ``simulation.backend`` values,
the CLI help and the docs. A new backend is one entry here (a factory of the
α term).

>>> from flockform.terms.backends import BACKENDS
>>> BACKENDS
('auto', 'dense', 'kdtree', 'numba')
"""

from __future__ import annotations

from functools import partial
from typing import Callable

from ..errors import InputError
from ..law import LawOptions
from ..pairs import PAIR_BACKENDS, make_backend
from .control import AlphaTerm, ControlTerm, GammaTerm, SingleCircleAction
from .holes import HoleFillingTerm

__all__ = ["ALPHA_BACKENDS", "BACKENDS", "DENSE_MAX_N", "DENSE_MAX_PAIRS", "default_terms", "resolve_backend"]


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

#: The backend names: ``auto`` (chosen by :func:`resolve_backend`), then the table's, in table order.
BACKENDS: tuple[str, ...] = ("auto", *ALPHA_BACKENDS)

#: ``auto`` uses ``dense`` below this many agents ...
DENSE_MAX_N = 192
#: ... and while the batch's pair matrices hold at most this many entries (B·N²).
DENSE_MAX_PAIRS = 4_000_000


def resolve_backend(backend: str, batch: int, n_agents: int) -> str:
    """The α backend a run of ``batch`` members of ``n_agents`` agents uses.

    ``auto`` is ``dense`` (the NumPy reference, no compile step) when
    ``N < DENSE_MAX_N`` and ``B·N² ≤ DENSE_MAX_PAIRS``, and ``numba`` otherwise
    (the compiled term: every pair tested below
    :data:`flockform.terms.kernels.CELL_MIN_N` agents, a threaded cell list from
    there on). Any other name is returned unchanged, so every backend can be forced.

    Parameters
    ----------
    backend : {"auto", "dense", "kdtree", "numba"}
    batch, n_agents : int
        B and N of the run.

    Returns
    -------
    str
        One of ``dense``, ``kdtree``, ``numba``.
    """
    if backend not in BACKENDS:
        raise InputError(f"backend must be one of {BACKENDS}; got {backend!r}")
    if backend != "auto":
        return backend
    if n_agents < DENSE_MAX_N and batch * n_agents * n_agents <= DENSE_MAX_PAIRS:
        return "dense"
    return "numba"


def default_terms(
    backend: str = "dense", law: LawOptions = LawOptions(), *, batch: int | None = None, n_agents: int | None = None
) -> tuple[ControlTerm, ...]:
    """The α and γ terms of eq. 4 with the single-circle leader action.

    Parameters
    ----------
    backend : {"auto", "dense", "kdtree", "numba"}
        How the α term is evaluated: a pair backend of :mod:`flockform.pairs`,
        ``"numba"`` for the compiled :class:`flockform.terms.alpha_numba.NumbaAlphaTerm`,
        or ``"auto"`` for the choice of :func:`resolve_backend` (needs ``batch``
        and ``n_agents``).
    law : LawOptions
        Its ``alpha_sigmoid``, ``leader_sigmoid``, ``alpha_unit_repulsion``,
        ``c2_gamma_tangential`` and ``hole_filling`` (:mod:`flockform.law`);
        the paper's law by default.
    batch, n_agents : int, optional
        B and N of the run, for ``auto``; with ``numba`` and ``N ≥ DENSE_MAX_N``
        the γ term is the compiled :class:`flockform.terms.alpha_numba.NumbaGammaTerm` too.

    Returns
    -------
    tuple of ControlTerm
        The α term, then the γ term, then, when ``law.hole_filling > 0``, the
        :class:`flockform.terms.holes.HoleFillingTerm`.
    """
    if backend == "auto":
        if batch is None or n_agents is None:
            raise InputError("backend 'auto' needs the batch size and the number of agents")
        backend = resolve_backend(backend, batch, n_agents)
    if backend not in BACKENDS:
        raise InputError(f"backend must be one of {BACKENDS}; got {backend!r}")
    gamma = GammaTerm(action=SingleCircleAction(sigmoid=law.leader_sigmoid), tangential=law.c2_gamma_tangential)
    holes = (HoleFillingTerm(gain=law.hole_filling),) if law.hole_filling > 0 else ()
    if backend == "numba":
        from .alpha_numba import NumbaAlphaTerm, NumbaGammaTerm  # imported on demand: numba's import is slow

        alpha = NumbaAlphaTerm(sigmoid=law.alpha_sigmoid, unit_repulsion=law.alpha_unit_repulsion)
        if n_agents is not None and n_agents >= DENSE_MAX_N:
            return (alpha, NumbaGammaTerm(action=gamma.action, tangential=gamma.tangential), *holes)
        return (alpha, gamma, *holes)
    return (AlphaTerm(make_backend(backend), sigmoid=law.alpha_sigmoid, unit_repulsion=law.alpha_unit_repulsion), gamma, *holes)
