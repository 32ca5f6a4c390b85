"""The switching events of the multi-circle leader action (eq. 10)."""

from __future__ import annotations

from dataclasses import dataclass

from ..formation import Formation
from ..state import State
from ..terms.rings import SwitchingAction

__all__ = ["RingSwitchSupervisor"]


@dataclass(frozen=True)
class RingSwitchSupervisor:
    """Records each switch of eq. 10 as a ``ring-switch`` event (changes nothing).

    Its memory is the number of rings switched on at the previous step.

    Attributes
    ----------
    action : SwitchingAction
    batch : int
        B, the number of batch members (one event per member).
    """

    action: SwitchingAction
    batch: int

    def start(self, state: State, formation: Formation) -> int:
        """The memory before the first step: no ring switched on yet.

        Parameters
        ----------
        state : State
        formation : Formation

        Returns
        -------
        int
        """
        return 0

    def update(self, t: float, state: State, formation: Formation, active: int) -> tuple[State, Formation, list[dict], int]:
        """Report a switch if the number of active rings changed since the previous step.

        Parameters
        ----------
        t : float
            Time of the step, s.
        state : State
        formation : Formation
        active : int
            Rings switched on at the previous step (the memory).

        Returns
        -------
        state : State
            Unchanged.
        formation : Formation
            Unchanged.
        events : list of dict
            One ``ring-switch`` event per member when the count changed.
        active : int
            The memory for the next step.
        """
        k = self.action.active_rings(t)
        if k == active:
            return state, formation, [], active
        events = [{"time_s": float(t), "batch": b, "kind": "ring-switch", "active_rings": k} for b in range(self.batch)]
        return state, formation, events, k
