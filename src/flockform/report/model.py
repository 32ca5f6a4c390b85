"""What an experiment of the reproduction report produces: figures, tables, claims.

Plain frozen dataclasses; the HTML builder and ``results.json`` read only these.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable
from ..errors import InputError

__all__ = ["Budget", "Claim", "Table", "Figure", "Reading", "Viewer", "ExperimentResult", "Experiment"]


@dataclass(frozen=True)
class Budget:
    """How much an experiment may compute.

    Attributes
    ----------
    seeds : tuple of int
        Seeds of the simulated scenarios; claims are evaluated over all of them.
        ``None`` uses each scenario's own seed only.
    optimiser_iterations : int
        Iterations of each optimiser run (the paper: 500).
    optimiser_population : int or None
        Population of each optimiser run; ``None`` keeps the scenario's (the paper: 30).
    time_scale : float
        Fraction of each simulated duration to run (scenarios and the optimiser's
        T = 50 s), in (0, 1]. 1 is the paper's duration; tests use less (claims may
        then not hold).
    jobs : int
        Local processes for independent runs (the twelve optimiser runs).
    optimiser_kernel : str
        Simulation kernel of the optimiser (``"auto"``, ``"numpy"``, ``"fused"``); tiny
        runs use ``"numpy"`` to skip the compiled kernel's one-off compilation.
    rate_seeds : int
        Seeds 0 … rate_seeds − 1 of the success-rate experiments (one batched run
        per scenario and method). The full reproduction uses 1000 (a rate the docs
        quote needs at least that many); the default 4 keeps test budgets small.
    law : str or None
        ``model.law`` to run every scenario with (a name of :data:`flockform.law.LAWS`);
        ``None`` keeps each scenario's own.
    """

    seeds: tuple[int, ...] | None = None
    optimiser_iterations: int = 500
    optimiser_population: int | None = None
    time_scale: float = 1.0
    jobs: int = 2
    optimiser_kernel: str = "auto"
    rate_seeds: int = 4
    law: str | None = None

    def __post_init__(self) -> None:
        from ..law import LAWS

        if self.law is not None and self.law not in LAWS:
            raise InputError(f"law must be one of {', '.join(LAWS)}; got {self.law!r}")
        if self.rate_seeds < 1:
            raise InputError(f"rate_seeds must be >= 1; got {self.rate_seeds}")
        if self.jobs < 1:
            raise InputError(f"jobs must be >= 1; got {self.jobs}")
        if self.optimiser_population is not None and self.optimiser_population < 2:
            raise InputError(f"optimiser_population must be >= 2; got {self.optimiser_population}")
        if not 0.0 < self.time_scale <= 1.0:
            raise InputError(f"time_scale must be in (0, 1]; got {self.time_scale}")
        if self.optimiser_iterations < 1:
            raise InputError(f"optimiser_iterations must be >= 1; got {self.optimiser_iterations}")
        if self.seeds is not None and (not self.seeds or any(s < 0 for s in self.seeds)):
            raise InputError(f"seeds must be a non-empty tuple of integers >= 0; got {self.seeds}")


@dataclass(frozen=True)
class Claim:
    """One quantitative statement of the paper, checked against our run.

    Attributes
    ----------
    text : str
        The claim, quoted or closely paraphrased from the paper.
    paper : str
        The paper's value, as the paper states it.
    ours : str
        Our measured value, with its unit and how it was measured.
    held : bool
        Whether our value supports the claim (the criterion is in ``criterion``).
    criterion : str
        The test applied to decide ``held``.
    """

    text: str
    paper: str
    ours: str
    held: bool
    criterion: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "held", bool(self.held))


@dataclass(frozen=True)
class Table:
    """A table shown in the report; cells are already formatted strings."""

    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    note: str = ""

    def __post_init__(self) -> None:
        for row in self.rows:
            if len(row) != len(self.columns):
                raise InputError(f"table {self.title!r}: row {row!r} has {len(row)} cells, expected {len(self.columns)}")


@dataclass(frozen=True)
class Figure:
    """A rendered figure: PNG bytes plus where it goes in the report.

    Attributes
    ----------
    name : str
        File stem, unique within the experiment (``[a-z0-9-]+``).
    caption : str
    png : bytes
    pdf : bytes or None
    """

    name: str
    caption: str
    png: bytes
    pdf: bytes | None = None


@dataclass(frozen=True)
class Reading:
    """How we read an ambiguous passage of the paper, and where the docs explain it.

    ``text`` states the reading in full (the report embeds it); ``doc`` names the
    docs section that explains it, a path relative to the repository root with an
    anchor, e.g. ``docs/report.md#readings``.
    """

    text: str
    doc: str


@dataclass(frozen=True)
class Viewer:
    """Data of one interactive player (see :func:`flockform.report.viewer.viewer_payload`)."""

    title: str
    payload: dict[str, Any]


@dataclass(frozen=True)
class ExperimentResult:
    """Everything one experiment contributes to the report."""

    figures: tuple[Figure, ...] = ()
    claims: tuple[Claim, ...] = ()
    tables: tuple[Table, ...] = ()
    viewers: tuple[Viewer, ...] = ()
    readings: tuple[Reading, ...] = ()
    records: dict[str, Any] = field(default_factory=dict)
    """Provenance for ``results.json``: configs, seeds, metrics."""


@dataclass(frozen=True)
class Experiment:
    """A paper experiment that the report re-runs.

    Attributes
    ----------
    name : str
        Identifier (``[a-z0-9-]+``), used for file names and ``--only``.
    title : str
    paper_ref : str
        The paper's figure(s)/table(s), e.g. ``"Fig. 7"``.
    run : callable
        ``run(budget) -> ExperimentResult``.
    unavailable : callable
        ``unavailable() -> str | None``: why this build cannot run it (a feature
        not merged yet), or ``None`` when it can.
    order : float
        Position in the report.
    """

    name: str
    title: str
    paper_ref: str
    run: Callable[[Budget], ExperimentResult]
    unavailable: Callable[[], str | None]
    order: float = 100.0
