"""Initial states of a scenario: the ``[initial]`` table and one builder per ``kind``.

::

    [initial]
    kind = "normal"        # default: q ~ N(0, agents.init_std²) per coordinate, seeded
    kind = "uniform"       # q uniform on [−√3 σ, √3 σ] per coordinate (σ = agents.init_std), seeded
    kind = "file"          # positions from a .npy or .csv file
    path = "start.npy"     #   (N, D), or (M, N, D): seed s takes row s
    velocities_path = "v.npy"   # optional, same shape rules; zero velocities otherwise
    kind = "inline"        # positions written in the table
    positions = [[x, y], ...]   # (N, D), or [[[x, y], ...], ...] (M, N, D): seed s takes row s
    velocities = [...]     # optional, same shapes

A file or inline start of shape ``(N, D)`` is the same for every seed; one of
shape ``(M, N, D)`` gives seed ``s`` its row ``s`` (so a batch member's start
depends on its seed only, never on its place in the batch). A .csv file holds
one agent per row and one coordinate per column (``(N, D)`` only); a relative
path is read from the working directory.

:data:`INITIAL_KINDS` maps each ``kind`` to its builder
``builder(cfg, seeds) -> State``; a new start distribution is one builder and
one entry.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..state import State
from ..errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from .config import ScenarioConfig

__all__ = ["InitialConfig", "INITIAL_KINDS", "build_initial_state", "member_rngs", "read_array"]


class InitialConfig(BaseModel):
    """The ``[initial]`` table (module docstring)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: str = Field("normal", description="start distribution: one of the names in flockform.scenario.initial.INITIAL_KINDS")
    path: str | None = Field(None, description="kind = 'file': .npy or .csv file of positions, shape (N, D) or (M, N, D)")
    velocities_path: str | None = Field(None, description="kind = 'file': optional .npy or .csv file of velocities, shape as path")
    positions: list | None = Field(None, description="kind = 'inline': positions, shape (N, D) or (M, N, D)")
    velocities: list | None = Field(None, description="kind = 'inline': optional velocities, shape as positions")

    @model_validator(mode="after")
    def _keys_of_kind(self) -> "InitialConfig":
        if self.kind not in INITIAL_KINDS:
            raise InputError(f"initial.kind must be one of {', '.join(repr(k) for k in INITIAL_KINDS)}; got {self.kind!r}")
        file_keys = {"path": self.path, "velocities_path": self.velocities_path}
        inline_keys = {"positions": self.positions, "velocities": self.velocities}
        own = {"file": file_keys, "inline": inline_keys}.get(self.kind, {})
        stray = [k for k, v in (file_keys | inline_keys).items() if v is not None and k not in own]
        if stray:
            raise InputError(f"initial.{stray[0]} does not apply to initial.kind = {self.kind!r}")
        if self.kind == "file" and self.path is None:
            raise InputError("initial.path is required for initial.kind = 'file'")
        if self.kind == "inline" and self.positions is None:
            raise InputError("initial.positions is required for initial.kind = 'inline'")
        for key in ("positions", "velocities"):
            if getattr(self, key) is not None:
                _as_start(getattr(self, key), f"initial.{key}")
        return self


def _as_start(values, name: str) -> np.ndarray:
    """``values`` as a finite float array of shape (N, D) or (M, N, D); ValueError naming ``name``."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a rectangular array of numbers, shape (N, D) or (M, N, D)") from None
    if arr.ndim not in (2, 3):
        raise InputError(f"{name} must have shape (N, D) or (M, N, D); got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must hold finite numbers")
    return arr


def read_array(path: str | Path, name: str) -> np.ndarray:
    """Read a start array from a .npy or .csv file; ValueError naming the key and the file.

    Parameters
    ----------
    path : str | Path
    name : str
    """
    path = Path(path)
    try:
        if path.suffix == ".npy":
            arr = np.load(path, allow_pickle=False)
        elif path.suffix == ".csv":
            arr = np.loadtxt(path, delimiter=",", ndmin=2)
        else:
            raise InputError(f"{name}: {path} must be a .npy or .csv file")
    except FileNotFoundError:
        raise InputError(f"{name}: {path}: no such file") from None
    except (OSError, ValueError) as err:
        if str(err).startswith(name):
            raise
        raise InputError(f"{name}: {path}: cannot read an array: {err}") from None
    return _as_start(arr, f"{name} ({path})")


def _rows_for_seeds(arr: np.ndarray, seeds: Sequence[int], n: int, dim: int, name: str) -> np.ndarray:
    """Shape (len(seeds), N, D): the one start for every seed, or row s for seed s."""
    if arr.shape[-2:] != (n, dim):
        raise InputError(f"{name} must have N = agents.n = {n} rows of D = agents.dim = {dim} coordinates; got shape {arr.shape}")
    if arr.ndim == 2:
        return np.broadcast_to(arr, (len(seeds), n, dim)).copy()
    too_big = [s for s in seeds if s >= arr.shape[0]]
    if too_big:
        raise InputError(f"{name} holds starts for seeds 0..{arr.shape[0] - 1}; seed {too_big[0]} has none")
    return arr[list(seeds)].copy()


def member_rngs(seeds: Sequence[int]) -> list[tuple[np.random.Generator, np.random.Generator]]:
    """Independent (initial-state, failure) generators per seed: children of SeedSequence(seed).

    Parameters
    ----------
    seeds : Sequence[int]
    """
    out = []
    for s in seeds:
        init_ss, fail_ss = np.random.SeedSequence(int(s)).spawn(2)
        out.append((np.random.default_rng(init_ss), np.random.default_rng(fail_ss)))
    return out


def _normal(cfg: "ScenarioConfig", seeds: Sequence[int]) -> State:
    """The seeded draw of ``agents.init`` from each seed's initial-state stream, p = 0.

    ``agents.init = "normal"`` (the default) is q ~ N(0, init_std²) per coordinate;
    ``"box"``, ``"annulus"`` and ``"lattice"`` are the other draws of
    :mod:`flockform.scenario.starts`.
    """
    from .starts import draw_start

    q = np.stack([draw_start(cfg.agents, r_init) for r_init, _ in member_rngs(seeds)])
    return State.at_rest(q)


def _uniform(cfg: "ScenarioConfig", seeds: Sequence[int]) -> State:
    """q uniform on [−√3 σ, √3 σ] per coordinate (σ = agents.init_std, the same std as ``normal``), p = 0."""
    a = cfg.agents
    half = np.sqrt(3.0) * a.init_std
    q = np.stack([r_init.uniform(-half, half, size=(a.n, a.dim)) for r_init, _ in member_rngs(seeds)])
    return State.at_rest(q)


def _given(cfg: "ScenarioConfig", seeds: Sequence[int], q, p, q_name: str, p_name: str) -> State:
    a = cfg.agents
    q = _rows_for_seeds(q, seeds, a.n, a.dim, q_name)
    p = np.zeros_like(q) if p is None else _rows_for_seeds(p, seeds, a.n, a.dim, p_name)
    return State(q=q, p=p, alive=np.ones(q.shape[:2], dtype=bool))


def _file(cfg: "ScenarioConfig", seeds: Sequence[int]) -> State:
    init = cfg.initial
    q = read_array(init.path, "initial.path")
    p = None if init.velocities_path is None else read_array(init.velocities_path, "initial.velocities_path")
    return _given(cfg, seeds, q, p, "initial.path", "initial.velocities_path")


def _inline(cfg: "ScenarioConfig", seeds: Sequence[int]) -> State:
    init = cfg.initial
    p = None if init.velocities is None else _as_start(init.velocities, "initial.velocities")
    return _given(cfg, seeds, _as_start(init.positions, "initial.positions"), p, "initial.positions", "initial.velocities")


#: Builder of each ``[initial] kind``: ``builder(cfg, seeds) -> State`` of shape (len(seeds), N, D).
INITIAL_KINDS: dict[str, Callable[["ScenarioConfig", Sequence[int]], State]] = {
    "normal": _normal,
    "uniform": _uniform,
    "file": _file,
    "inline": _inline,
}


def build_initial_state(cfg: "ScenarioConfig", seeds: Sequence[int]) -> State:
    """The initial state of every seed, shape (len(seeds), N, D), by ``cfg.initial.kind``.

    Parameters
    ----------
    cfg : "ScenarioConfig"
    seeds : Sequence[int]

    Raises
    ------
    ValueError
        A file that cannot be read or an array of the wrong shape, naming the key.
    """
    return INITIAL_KINDS[cfg.initial.kind](cfg, seeds)
