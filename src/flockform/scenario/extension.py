"""The base class of a scenario feature, and the parts it may change.

A feature (obstacles, rings, …) plugs into
:func:`flockform.scenario.runner.run_scenario` through an :class:`Extension`
registered by name in :data:`flockform.scenario.features.EXTENSIONS`. For a
config that uses the feature, the runner calls, in registry order,

1. :meth:`Extension.contribute` before the run, to add or replace terms of
   eq. 4, add supervisors, change the formation or the initial state in
   :class:`SimulationParts`;
2. :meth:`Extension.metrics` after the run, to add keys to each member's
   ``metrics.json``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

from ..formation import Formation
from ..state import State
from ..trajectory import Trajectory

if TYPE_CHECKING:  # annotations only: the config imports the features' table models
    from .config import ScenarioConfig

__all__ = ["Extension", "SimulationParts"]


@dataclass
class SimulationParts:
    """What a scenario is simulated with; extensions may change any field.

    Attributes
    ----------
    terms : list of ControlTerm
        The terms of eq. 4 (α and γ by default).
    supervisors : list of Supervisor
        Discrete logic run after the failure supervisor at every step.
    formation : Formation
        The initial desired geometry.
    initial : State, optional
        Replaces the initial state drawn from ``[agents]`` when set.
    """

    terms: list
    supervisors: list
    formation: Formation
    initial: State | None = None


class Extension:
    """A feature that plugs into :func:`~flockform.scenario.runner.run_scenario`.

    Subclasses override the hooks they need; the defaults do nothing.
    """

    def applies(self, cfg: ScenarioConfig) -> bool:
        """Whether a run with config ``cfg`` uses the feature (default: never).

        Parameters
        ----------
        cfg : ScenarioConfig

        Returns
        -------
        bool
        """
        return False

    def contribute(self, cfg: ScenarioConfig, seeds: Sequence[int], parts: SimulationParts, state: State) -> None:
        """Adjust ``parts`` in place before the run (default: no change).

        Parameters
        ----------
        cfg : ScenarioConfig
        seeds : sequence of int
            One seed per batch member, length B.
        parts : SimulationParts
            Terms, supervisors, formation and initial state, changed in place.
        state : State
            The initial state drawn from ``[agents]``, shape (B, N, D).
        """

    def metrics(self, cfg: ScenarioConfig, traj: Trajectory) -> list[dict]:
        """Extra ``metrics.json`` keys, one dict per batch member (default: none).

        Parameters
        ----------
        cfg : ScenarioConfig
        traj : Trajectory
            The finished run, B members.

        Returns
        -------
        list of dict
            Length B.
        """
        return [{} for _ in range(traj.batch_size)]
