"""The run directory: everything a finished run leaves on disk, and reading it back.

Layout (see ``docs/cli.md``)::

    DIR/
      config.toml     the fully resolved configuration (rerun it with ``flockform run DIR/config.toml``)
      meta.json       version, seeds, command line, start/end time (UTC), git commit, status
      trajectory.nc   the recorded trajectory (NetCDF-4, see :mod:`flockform.io.netcdf`)
      metrics.json    headline metrics (one seed: a flat object; several: ``members``)
      figures/        PNG and PDF figures
      animation.mp4   optional (``--animate``)

Every file is written atomically. ``meta.json`` is written first with
``"status": "running"`` and rewritten with ``"status": "complete"`` and the
end time as the very last step, so an interrupted run is recognisable.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Sequence

import tomli_w

from ..scenario.config import ScenarioConfig, load_config
from ..trajectory import Trajectory
from ..version import __version__
from .atomic import atomic_write_text, ensure_dir
from .netcdf import load_trajectory, save_trajectory
from ..errors import InputError

__all__ = [
    "Run",
    "RUN_FILES",
    "config_to_toml",
    "run_metadata",
    "begin_run",
    "save_results",
    "complete_run",
    "write_run",
    "metrics_document",
    "load_run",
    "record_files",
    "git_provenance",
]

#: File names inside a run directory.
RUN_FILES = {
    "config": "config.toml",
    "meta": "meta.json",
    "trajectory": "trajectory.nc",
    "metrics": "metrics.json",
    "figures": "figures",
}


@dataclass(frozen=True)
class Run:
    """A run directory read back by :func:`load_run`.

    Attributes
    ----------
    path : Path
    config : ScenarioConfig
    meta : dict
        Contents of ``meta.json`` (empty when the file is missing).
    metrics : list of dict
        One entry per seed, in the order of ``seeds``.
    trajectory : Trajectory
        B = len(seeds) members.
    seeds : list of int
    """

    path: Path
    config: ScenarioConfig
    meta: dict
    metrics: list[dict]
    trajectory: Trajectory
    seeds: list[int]

    @property
    def complete(self) -> bool:
        """Whether the run finished (``meta.json`` says ``"status": "complete"``)."""
        return self.meta.get("status") == "complete"


def _utc_now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _drop_none(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _drop_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_drop_none(v) for v in value]
    return value


def config_to_toml(cfg: ScenarioConfig) -> str:
    """The configuration as TOML text (``None`` values, which TOML lacks, are left out).

    Parameters
    ----------
    cfg : ScenarioConfig
    """
    return tomli_w.dumps(_drop_none(cfg.model_dump(mode="json")))


def git_provenance() -> dict[str, Any] | None:
    """Commit and dirty flag of the git checkout flockform runs from, if it is one.

    Returns
    -------
    dict or None
        ``{"commit": str, "dirty": bool}``; ``None`` when flockform's files are not
        tracked by a git checkout (an installed wheel, even inside someone else's repository).
    """
    here = Path(__file__).resolve().parent

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(here), *args], capture_output=True, text=True, timeout=5, check=True).stdout.strip()

    try:
        git("ls-files", "--error-unmatch", "rundir.py")
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "dirty": dirty}


def run_metadata(seeds: Sequence[int], argv: Sequence[str] | None = None, start: str | None = None) -> dict[str, Any]:
    """The provenance record of ``meta.json``: version, seeds, command line, start time, git commit.

    Parameters
    ----------
    seeds : Sequence[int]
    argv : Sequence[str], optional
    start : str, optional
    """
    import numpy as np

    git = git_provenance()
    return {
        "flockform_version": __version__,
        "seed": int(seeds[0]),
        "seeds": [int(s) for s in seeds],
        "argv": list(sys.argv if argv is None else argv),
        "start_utc": start or _utc_now(),
        "end_utc": None,
        "status": "running",
        "git_commit": git["commit"] if git else None,
        "git_dirty": git["dirty"] if git else None,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
    }


def _finite_or_none(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    return value


def _relative(out: str | Path, files: Sequence[str | Path]) -> list[str]:
    return sorted({Path(os.path.relpath(f, out)).as_posix() for f in files})


def dumps_finite(obj: Any, **kwargs: Any) -> str:
    """``json.dumps`` with NaN and ±inf written as ``null`` (standard JSON) and NumPy scalars as numbers."""

    def default(o: Any) -> Any:
        return _finite_or_none(float(o))

    return json.dumps(_finite_or_none(obj), allow_nan=False, default=default, **kwargs)


def _write_json(path: Path, obj: Any) -> None:
    atomic_write_text(path, dumps_finite(obj, indent=2) + "\n")


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except ValueError as err:
        raise InputError(f"{path}: invalid JSON ({err})") from None


def metrics_document(metrics: Sequence[dict], seeds: Sequence[int]) -> dict[str, Any]:
    """The ``metrics.json`` object: one seed's metrics flat, or ``{"seeds", "members"}`` for several.

    Parameters
    ----------
    metrics : Sequence[dict]
    seeds : Sequence[int]
    """
    if len(metrics) != len(seeds):
        raise InputError(f"metrics must have one entry per seed; got {len(metrics)} for {len(seeds)} seeds")
    if len(metrics) == 1:
        return dict(metrics[0])
    return {"seeds": [int(s) for s in seeds], "members": [dict(m) for m in metrics]}


def begin_run(out: str | Path, cfg: ScenarioConfig, seeds: Sequence[int], argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Create ``out`` and write ``config.toml`` and a ``running`` ``meta.json``; return the metadata.

    Parameters
    ----------
    out : str | Path
    cfg : ScenarioConfig
    seeds : Sequence[int]
    argv : Sequence[str], optional
    """
    out = ensure_dir(out, "--out")
    meta = run_metadata(seeds, argv)
    atomic_write_text(out / RUN_FILES["config"], config_to_toml(cfg))
    _write_json(Path(out) / RUN_FILES["meta"], meta)
    return meta


def save_results(out: str | Path, cfg: ScenarioConfig, traj: Trajectory, seeds: Sequence[int], metrics: Sequence[dict]) -> None:
    """Write ``trajectory.nc`` and ``metrics.json`` into ``out``.

    Parameters
    ----------
    out : str | Path
    cfg : ScenarioConfig
    traj : Trajectory
    seeds : Sequence[int]
    metrics : Sequence[dict]
    """
    out = Path(out)
    attrs = {"flockform_version": __version__, "scenario": cfg.name, "config_toml": config_to_toml(cfg)}
    save_trajectory(out / RUN_FILES["trajectory"], traj, seeds, attrs)
    _write_json(out / RUN_FILES["metrics"], metrics_document(metrics, seeds))


def complete_run(out: str | Path, meta: dict[str, Any], files: Sequence[str | Path] = ()) -> dict[str, Any]:
    """Rewrite ``meta.json`` with the end time, ``"status": "complete"`` and the files written (paths under ``out``).

    Parameters
    ----------
    out : str | Path
    meta : dict[str, Any]
    files : Sequence[str | Path], optional
    """
    meta = {**meta, "end_utc": _utc_now(), "status": "complete", "files": _relative(out, files)}
    _write_json(Path(out) / RUN_FILES["meta"], meta)
    return meta


def write_run(out: str | Path, cfg: ScenarioConfig, traj: Trajectory, seeds: Sequence[int], metrics: Sequence[dict], argv: Sequence[str] | None = None) -> Path:
    """Write a complete run directory without figures (the library form of ``flockform run --no-figures``).

    Parameters
    ----------
    out : str | Path
    cfg : ScenarioConfig
    traj : Trajectory
    seeds : Sequence[int]
    metrics : Sequence[dict]
    argv : Sequence[str], optional
    """
    meta = begin_run(out, cfg, seeds, argv)
    save_results(out, cfg, traj, seeds, metrics)
    complete_run(out, meta, [Path(out) / RUN_FILES[k] for k in ("config", "trajectory", "metrics")])
    return Path(out)


def load_run(path: str | Path) -> Run:
    """Read a run directory written by ``flockform run`` (or :func:`write_run`).

    Parameters
    ----------
    path : str or Path
        The run directory.

    Returns
    -------
    Run
        Its configuration, metadata, metrics (one dict per seed) and trajectory.

    Raises
    ------
    FileNotFoundError
        When the directory, its ``config.toml`` or its ``trajectory.nc`` is missing.
    ValueError
        When ``trajectory.nc``, ``meta.json`` or ``metrics.json`` cannot be read (the message names the file).
    """
    path = Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such run directory")
    for key in ("config", "trajectory"):
        if not (path / RUN_FILES[key]).is_file():
            raise FileNotFoundError(f"{path}: not a finished flockform run (missing {RUN_FILES[key]})")
    cfg = load_config(path / RUN_FILES["config"])
    traj, seeds, _ = load_trajectory(path / RUN_FILES["trajectory"])
    meta_file = path / RUN_FILES["meta"]
    meta = _read_json(meta_file) if meta_file.is_file() else {}
    metrics_file = path / RUN_FILES["metrics"]
    doc = _read_json(metrics_file) if metrics_file.is_file() else None
    metrics = [] if doc is None else doc["members"] if "members" in doc else [doc]
    return Run(path=path, config=cfg, meta=meta, metrics=metrics, trajectory=traj, seeds=seeds)


def record_files(out: str | Path, meta: dict[str, Any], files: Sequence[str | Path]) -> dict[str, Any]:
    """Add ``files`` (paths under ``out``) to the ``files`` list of ``meta.json``, keeping the rest.

    Parameters
    ----------
    out : str | Path
    meta : dict[str, Any]
    files : Sequence[str | Path]
    """
    meta = {**meta, "files": sorted(set(meta.get("files", [])) | set(_relative(out, files)))}
    _write_json(Path(out) / RUN_FILES["meta"], meta)
    return meta
