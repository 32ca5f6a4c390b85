"""A progress bar (rich) that appears only once a task has run for a couple of seconds."""

from __future__ import annotations

import time
from types import TracebackType

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from ..errors import InputError

__all__ = ["DelayedProgress"]


class DelayedProgress:
    """Context manager whose instance is a ``progress(step, n_steps)`` callback.

    Nothing is shown for tasks shorter than ``delay_s``; after that a bar on
    stderr tracks ``step / n_steps``.

    Parameters
    ----------
    description : str
    delay_s : float, >= 0
    console : rich.console.Console, optional
        Default: a console on stderr.
    """

    def __init__(self, description: str, delay_s: float = 2.0, console: Console | None = None) -> None:
        if delay_s < 0:
            raise InputError(f"delay_s must be >= 0; got {delay_s}")
        self.description = description
        self.delay_s = float(delay_s)
        self.console = console or Console(stderr=True)
        self._start = 0.0
        self._bar: Progress | None = None
        self._task = None

    def __enter__(self) -> "DelayedProgress":
        self._start = time.perf_counter()
        return self

    def __call__(self, step: int, n_steps: int) -> None:
        if self._bar is None:
            if time.perf_counter() - self._start < self.delay_s:
                return
            self._bar = Progress(
                TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total} steps"),
                TimeElapsedColumn(), TimeRemainingColumn(), console=self.console, transient=True,
            )
            self._bar.start()
            self._task = self._bar.add_task(self.description, total=n_steps)
        self._bar.update(self._task, completed=step, total=n_steps)

    @property
    def shown(self) -> bool:
        """Whether the bar has appeared."""
        return self._bar is not None

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        if self._bar is not None:
            self._bar.stop()
