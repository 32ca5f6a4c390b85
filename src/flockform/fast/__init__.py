"""Compiled (numba) fast paths of the single-circle α + γ law.

* :class:`NumbaAlphaTerm` — a drop-in replacement of :class:`flockform.control.AlphaTerm`
  for the step-by-step engine (backend ``"numba"`` of :func:`flockform.engine.default_terms`).
* :func:`simulate_fused` — the whole time loop in one compiled, batch-parallel
  kernel, for the optimisers (no obstacles, failures or supervisors).

Both equal the NumPy reference engine to round-off (``tests/test_fast.py``).
"""

from .fused import simulate_fused
from .term import NumbaAlphaTerm

__all__ = ["NumbaAlphaTerm", "simulate_fused"]
