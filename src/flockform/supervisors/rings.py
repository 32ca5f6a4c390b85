"""The switching events of the multi-circle leader action (eq. 10)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..terms.rings import SwitchingAction

__all__ = ["RingSwitchSupervisor"]


@dataclass
class RingSwitchSupervisor:
    """Records each switch of eq. 10 as a ``ring-switch`` event (changes nothing)."""

    action: SwitchingAction
    batch: int
    _active: int = field(default=0, init=False)

    def __call__(self, t, state, formation):
        k = self.action.active_rings(t)
        if k == self._active:
            return state, formation, []
        self._active = k
        events = [{"time_s": float(t), "batch": b, "kind": "ring-switch", "active_rings": k} for b in range(self.batch)]
        return state, formation, events
