"""The base class of a scenario feature, and the parts it may change.

A feature (obstacles, scaling, rings, …) is one module of
:mod:`flockform.scenario.features` that defines an :class:`Extension`
subclass and an instance of it named ``EXTENSION``; its name in
:data:`flockform.scenario.features.FEATURES` registers it. The extension
names its optional config table (:attr:`Extension.table`) and the pydantic
model of that table (:attr:`Extension.model`): the scenario config gets the
table from there. For a config that holds the table,

1. :meth:`Extension.check` runs when the config is validated (cross-table
   rules);
2. :meth:`Extension.contribute` runs before the run, to add or replace terms
   of eq. 4, add supervisors, change the formation or the initial state in
   :class:`SimulationParts`;
3. :meth:`Extension.metrics` runs after the run, to add keys to each
   member's ``metrics.json``.

Hooks run in registry order; the defaults do nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar, Sequence

from pydantic import BaseModel

from ..formation import Formation
from ..leader import Reference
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
    leader : Reference, optional
        The virtual leader of the run (read-only for extensions).
    filters : list of AccelerationFilter
        Applied to the summed acceleration before each step (the obstacle safety filter).
    warnings : list of str
        Pre-run findings that do not stop the run (infeasible-looking layouts,
        an unstable step size); copied to ``ScenarioResult.warnings``.
    """

    terms: list
    supervisors: list
    formation: Formation
    initial: State | None = None
    leader: Reference | None = None
    filters: list = field(default_factory=list)
    warnings: list = field(default_factory=list)


class Extension:
    """A feature that plugs into :func:`~flockform.scenario.runner.run_scenario`.

    Subclasses set :attr:`table` and :attr:`model` and override the hooks
    they need; the defaults do nothing.

    Attributes
    ----------
    table : str
        The optional config table that switches the feature on (``[table]``),
        and the name of the feature's module.
    model : type of pydantic BaseModel
        The model of that table (frozen, ``extra="forbid"``).
    """

    table: ClassVar[str] = ""
    model: ClassVar[type[BaseModel]] = BaseModel

    def applies(self, cfg: ScenarioConfig) -> bool:
        """Whether a run with config ``cfg`` uses the feature (default: it has the table).

        Parameters
        ----------
        cfg : ScenarioConfig

        Returns
        -------
        bool
        """
        return getattr(cfg, self.table, None) is not None

    def check(self, cfg: ScenarioConfig) -> None:
        """Cross-table rules, run when a config with the table is validated (default: none).

        Raise :class:`~flockform.errors.InputError` (or
        :class:`~flockform.errors.ConfigError`) naming the keys.

        Parameters
        ----------
        cfg : ScenarioConfig
        """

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
