"""The supervisor protocol: discrete logic run before every step of eq. 3."""

from __future__ import annotations

from typing import Protocol

from ..formation import Formation
from ..state import State

__all__ = ["Supervisor"]


class Supervisor(Protocol):
    """Discrete logic run before every step.

    ``supervisor(t, state, formation) -> (state, formation, events)``; it may
    change the desired geometry (and, for failures, the alive mask) and
    returns a list of event dicts, each with ``time_s``, ``batch`` and ``kind``.
    """

    def __call__(self, t: float, state: State, formation: Formation) -> tuple[State, Formation, list[dict]]: ...
