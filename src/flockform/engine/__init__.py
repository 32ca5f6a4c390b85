"""Time integration of eq. 3: argument checks, the reference loop, the fused loop.

* :mod:`~flockform.engine.checks` — the argument checks and the integrator
  names shared by both loops;
* :mod:`~flockform.engine.reference` — :func:`simulate`, the step-by-step
  NumPy loop that sums any control terms and runs supervisors, and
  :func:`step`, one step of it;
* :mod:`~flockform.engine.fused` — :func:`~flockform.engine.fused.simulate_fused`,
  the single-circle α + γ law in one compiled kernel (imported on demand:
  numba's import is slow).
"""

from .checks import DIVERGENCE_BOUND, INTEGRATORS, Integrator, check_run_arguments, diverged_agents, leader_feedforward, leader_velocity_increment, resolve_formation
from .reference import simulate, step

__all__ = ["DIVERGENCE_BOUND", "INTEGRATORS", "Integrator", "check_run_arguments", "diverged_agents", "leader_feedforward", "leader_velocity_increment", "resolve_formation", "simulate", "step"]
