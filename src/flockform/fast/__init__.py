"""Compiled (numba) fast paths of the single-circle α + γ law.

* :class:`NumbaAlphaTerm` — a drop-in replacement of :class:`flockform.control.AlphaTerm`
  for the step-by-step engine (backend ``"numba"`` of :func:`flockform.engine.default_terms`).
* :func:`simulate_fused` — the whole time loop in one compiled, batch-parallel
  kernel, for the optimisers (no obstacles, failures or supervisors).

Both equal the NumPy reference engine to round-off (``tests/test_fast.py``).
From :data:`flockform.fast.kernels.CELL_MIN_N` agents on, both find the α
pairs with the cell list of :mod:`flockform.fast.cells` and spread agents over
threads. The compiled code is cached on disk per user
(:mod:`flockform.fast.jitcache`).
"""

from . import jitcache  # noqa: F401  (first: sets numba's cache folder before any kernel is decorated)
from .fused import simulate_fused
from .term import NumbaAlphaTerm, NumbaGammaTerm

__all__ = ["NumbaAlphaTerm", "NumbaGammaTerm", "simulate_fused"]
