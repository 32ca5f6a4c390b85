"""Gain optimisation of the control law (Sec. II-F, eqs. 14–15, Table 1).

Submodules, one concept each:

* :mod:`~flockform.optimize.settings` — the ``[optimize]`` table of a scenario
  (free parameters, bounds, fitness rule, robust mode);
* :mod:`~flockform.optimize.problem` — the pymoo problem: a whole population
  simulated in one batched call and scored with eq. 15;
* :mod:`~flockform.optimize.gwo` — the Grey Wolf Optimizer as a pymoo algorithm;
* :mod:`~flockform.optimize.algorithms` — GA, canonical PSO and GWO by name;
* :mod:`~flockform.optimize.run` — one checkpointed, resumable run;
* :mod:`~flockform.optimize.table1` — the twelve runs of Table 1 as tasks
  (in-process, joblib or Dask).

This package file imports nothing heavy, so that :mod:`flockform.scenario.config` can
import the settings model without an import cycle.
"""

__all__ = ["KERNELS"]

#: Simulation loops the optimiser can run a population on: ``numpy`` is the
#: reference engine (:mod:`flockform.engine.reference`), ``fused`` the compiled
#: loop (:mod:`flockform.engine.fused`), ``auto`` the compiled one when numba is
#: installed. Defined here, free of heavy imports, so that the CLI's help can list it.
KERNELS: tuple[str, ...] = ("auto", "numpy", "fused")
