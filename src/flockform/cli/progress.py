"""A progress bar (rich) that appears only once a task has run for a couple of seconds."""

from __future__ import annotations

import time
from types import TracebackType

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from ..errors import InputError

__all__ = ["DelayedProgress", "ExperimentBars"]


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
    unit : str
        What is counted, shown after the count ("steps", "seeds", ...).
    """

    def __init__(self, description: str, delay_s: float = 2.0, console: Console | None = None, unit: str = "steps") -> None:
        if delay_s < 0:
            raise InputError(f"delay_s must be >= 0; got {delay_s}")
        self.description = description
        self.unit = unit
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
                TextColumn("{task.description}"), BarColumn(), TextColumn(f"{{task.completed}}/{{task.total}} {self.unit}"),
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


class ExperimentBars:
    """One progress bar per experiment of ``flockform reproduce`` (rich, on stderr).

    ``start(name, k, n)`` opens the bar of experiment ``k`` of ``n`` (closing the
    previous one) and returns the ``step(done, total)`` callback its simulations
    report to; the bar shows the experiment, its steps, the time spent and an ETA
    for the simulation running now. ``log(msg)`` prints a line above the bars.
    """

    def __init__(self, console: Console | None = None) -> None:
        self.console = console or Console(stderr=True)
        self._bar = Progress(
            TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total} steps"),
            TimeElapsedColumn(), TimeRemainingColumn(), console=self.console, transient=False,
        )
        self._task = None

    def __enter__(self) -> "ExperimentBars":
        self._bar.start()
        return self

    def start(self, name: str, k: int, n: int):
        """Open the bar of experiment ``k`` (0-based) of ``n``; return its ``step(done, total)``."""
        self._finish()
        self._task = self._bar.add_task(f"[{k + 1}/{n}] {name}", total=None)
        task = self._task

        def step(done: int, total: int) -> None:
            self._bar.update(task, completed=done, total=total)

        return step

    def log(self, msg: str) -> None:
        """A line above the bars."""
        self._bar.console.print(msg, markup=False, highlight=False)

    def _finish(self) -> None:
        if self._task is not None:
            t = self._bar.tasks[-1]
            self._bar.update(self._task, total=t.total or 1, completed=t.total or 1)

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        if exc_type is None:
            self._finish()
        self._bar.stop()
