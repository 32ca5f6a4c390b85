"""The terms of the control law of eq. 4, one module per term.

* :mod:`~flockform.terms.control` — the step context, the term and
  leader-action protocols, the α term (agent–agent) and the γ term
  (agent–leader) with the single-circle action;
* :mod:`~flockform.terms.beta` — the β term (obstacles);
* :mod:`~flockform.terms.rings` — the multi-circle leader actions of eqs. 9–10;
* :mod:`~flockform.terms.kernels`, :mod:`~flockform.terms.alpha_numba` — the
  compiled (numba) twins of the α and γ terms;
* :mod:`~flockform.terms.backends` — the backend table: how the α term is
  evaluated, by name.
"""
