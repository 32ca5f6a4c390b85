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
``"status": "running"`` and rewritten with ``"status": "complete"`` (or
``"diverged"`` when a member's state blew up) and the end time as the very
last step, so an interrupted run is recognisable.

A writer holds :func:`run_lock` (an exclusive ``flock`` on ``DIR/.flockform.lock``,
released by the kernel even on ``kill -9``) from :func:`begin_run` to
:func:`complete_run`: a second run into the same folder fails at once with
:class:`~flockform.errors.RunDirBusyError` instead of mixing its files in.
:func:`begin_run` removes what a killed writer left: hidden temporary files
(``.NAME.tmp-*``) and the previous run's trajectory, metrics, figures and
animations, so that no file of an older run survives next to a new config.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterator, Sequence

import tomli_w

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: runs are not locked
    fcntl = None

from ..errors import InputError, RunDirBusyError, RunDirError
from ..scenario.config import ConfigError, ScenarioConfig, load_config, parse_config
from ..trajectory import Trajectory
from ..version import __version__
from .atomic import TMP_MARKER, atomic_write_text, ensure_dir
from .netcdf import load_trajectory, save_trajectory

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
    "run_lock",
    "LOCK_FILE",
    "FINISHED_STATUSES",
]

#: The lock file inside a run directory (see :func:`run_lock`).
LOCK_FILE = ".flockform.lock"

#: ``meta.json`` statuses of a run whose files are all written.
FINISHED_STATUSES = ("complete", "diverged")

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
        """Whether the run finished writing (``meta.json`` status ``complete`` or ``diverged``)."""
        return self.meta.get("status") in FINISHED_STATUSES

    @property
    def diverged(self) -> bool:
        """Whether a member's state blew up (``meta.json`` status ``diverged``)."""
        return self.meta.get("status") == "diverged"


def _utc_now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def drop_none(value: Any) -> Any:
    """``value`` with every ``None`` left out of its dicts (recursively): TOML has no null."""
    if isinstance(value, dict):
        return {k: drop_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [drop_none(v) for v in value]
    return value


def config_to_toml(cfg: ScenarioConfig) -> str:
    """The configuration as TOML text (``None`` values, which TOML lacks, are left out).

    Parameters
    ----------
    cfg : ScenarioConfig
    """
    return tomli_w.dumps(drop_none(cfg.model_dump(mode="json")))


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
        raise RunDirError(f"{path}: invalid JSON ({err})") from None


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


@contextmanager
def run_lock(out: str | Path) -> Iterator[Path]:
    """Create ``out`` and hold an exclusive lock on it while the block runs.

    Parameters
    ----------
    out : str | Path

    Raises
    ------
    RunDirBusyError
        When another process holds the lock (it is writing a run into ``out``).
    ValueError
        When ``out`` cannot be created (see :func:`~flockform.io.atomic.ensure_dir`).
    """
    out = ensure_dir(out, "--out")
    if fcntl is None:  # pragma: no cover
        yield out
        return
    with open(out / LOCK_FILE, "a") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunDirBusyError(
                f"--out {out}: another flockform process is writing a run into this directory; "
                "wait for it to finish or choose another --out"
            ) from None
        try:
            yield out
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def _remove_leftovers(out: Path) -> None:
    """Delete a previous writer's temporary files and result files (not config/meta, which are rewritten)."""
    old = []
    meta_file = out / RUN_FILES["meta"]
    if meta_file.is_file():
        try:
            doc = json.loads(meta_file.read_text(encoding="utf-8"))
            old = [f for f in doc.get("files", []) if isinstance(f, str)] if isinstance(doc, dict) else []
        except (ValueError, OSError):
            old = []
    for name in (*old, RUN_FILES["trajectory"], RUN_FILES["metrics"]):
        target = (out / name).resolve()
        if target.parent.is_relative_to(out.resolve()) and target.is_file() and target.name not in (RUN_FILES["config"], RUN_FILES["meta"]):
            target.unlink(missing_ok=True)
    for folder in (out, out / RUN_FILES["figures"]):
        if folder.is_dir():
            for f in folder.iterdir():
                if f.name.startswith(".") and TMP_MARKER in f.name and f.is_file():
                    f.unlink(missing_ok=True)


def begin_run(out: str | Path, cfg: ScenarioConfig, seeds: Sequence[int], argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Create ``out``, clear a previous run's leftovers, write ``config.toml`` and a ``running`` ``meta.json``.

    Call it inside :func:`run_lock`. Returns the metadata.

    Parameters
    ----------
    out : str | Path
    cfg : ScenarioConfig
    seeds : Sequence[int]
    argv : Sequence[str], optional
    """
    out = ensure_dir(out, "--out")
    _remove_leftovers(out)
    meta = run_metadata(seeds, argv)
    atomic_write_text(out / RUN_FILES["config"], config_to_toml(cfg))
    _write_json(Path(out) / RUN_FILES["meta"], meta)
    return meta


def save_results(out: str | Path, cfg: ScenarioConfig, traj: Trajectory, seeds: Sequence[int], metrics: Sequence[dict]) -> None:
    """Write ``trajectory.nc`` and ``metrics.json`` into ``out``.

    ``trajectory.nc`` keeps the agents ``simulation.record_agents`` names
    (:meth:`~flockform.trajectory.Trajectory.recorded`: agents ``0 … k−1``, default
    every agent); ``metrics`` are written as given (``flockform run`` computes them
    from every agent).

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
    save_trajectory(out / RUN_FILES["trajectory"], traj.recorded(cfg.simulation.record_agents), seeds, attrs)
    _write_json(out / RUN_FILES["metrics"], metrics_document(metrics, seeds))


def complete_run(out: str | Path, meta: dict[str, Any], files: Sequence[str | Path] = (), status: str = "complete") -> dict[str, Any]:
    """Rewrite ``meta.json`` with the end time, the final ``status`` and the files written (paths under ``out``).

    ``status`` is ``"complete"`` or ``"diverged"`` (a member's state blew up; see
    :attr:`flockform.trajectory.Trajectory.diverged`).

    Parameters
    ----------
    out : str | Path
    meta : dict[str, Any]
    files : Sequence[str | Path], optional
    status : str, optional
    """
    if status not in FINISHED_STATUSES:
        raise InputError(f"status must be one of {FINISHED_STATUSES}; got {status!r}")
    meta = {**meta, "end_utc": _utc_now(), "status": status, "files": _relative(out, files)}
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
    with run_lock(out):
        meta = begin_run(out, cfg, seeds, argv)
        save_results(out, cfg, traj, seeds, metrics)
        status = "diverged" if traj.diverged.any() else "complete"
        complete_run(out, meta, [Path(out) / RUN_FILES[k] for k in ("config", "trajectory", "metrics")], status)
    return Path(out)


def _first_difference(a: Any, b: Any, prefix: str = "") -> str | None:
    """Dotted key of the first difference between two nested tables (None when equal)."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            where = f"{prefix}.{key}" if prefix else str(key)
            if key not in a or key not in b:
                return where
            diff = _first_difference(a[key], b[key], where)
            if diff is not None:
                return diff
        return None
    return None if a == b else (prefix or "(top level)")


def _check_consistent(path: Path, cfg: ScenarioConfig, traj: Trajectory, seeds: list[int], attrs: dict, meta: dict, metrics: list) -> None:
    """Raise :class:`RunDirError` when the files of a run directory do not belong together."""
    import numpy as np

    T, B, K, D = traj.q.shape
    N = traj.n_swarm
    tname, cname = RUN_FILES["trajectory"], RUN_FILES["config"]
    if (cfg.agents.n, cfg.agents.dim) != (N, D):
        raise RunDirError(f"{path}: {cname} (agents.n = {cfg.agents.n}, agents.dim = {cfg.agents.dim}) does not match {tname} ({N} agents in {D}-D)")
    k = cfg.simulation.record_agents
    if K != (N if k is None else k) or (traj.is_subset and not np.array_equal(traj.held_agents, np.arange(K))):
        raise RunDirError(f"{path}: {cname} (simulation.record_agents = {k}) does not match {tname} (agents {traj.held_agents[:5].tolist()}… of {N} held, {K} in all)")
    stored = attrs.get("config_toml")
    if isinstance(stored, str):
        try:
            stored_cfg = parse_config(tomllib.loads(stored), source=f"{tname} config")
        except (tomllib.TOMLDecodeError, ConfigError):
            stored_cfg = None
        if stored_cfg is not None:
            diff = _first_difference(stored_cfg.model_dump(mode="json"), cfg.model_dump(mode="json"))
            if diff is not None:
                raise RunDirError(f"{path}: {cname} does not match the configuration stored in {tname} (they differ at {diff}); the folder mixes two runs")
    if meta and meta.get("seeds") is not None and [int(s) for s in meta["seeds"]] != seeds:
        raise RunDirError(f"{path}: {RUN_FILES['meta']} lists seeds {meta['seeds']} but {tname} holds seeds {seeds}")
    if metrics:
        metric_seeds = [m.get("seed") for m in metrics]
        if len(metrics) != len(seeds) or any(s is not None and s != t for s, t in zip(metric_seeds, seeds)):
            raise RunDirError(f"{path}: {RUN_FILES['metrics']} is for seeds {metric_seeds} but {tname} holds seeds {seeds}")


def load_run(path: str | Path) -> Run:
    """Read a run directory written by ``flockform run`` (or :func:`write_run`) and check it.

    Hidden temporary files and the lock file are ignored. A run that was
    interrupted (``meta.json`` still ``running``) loads when its config and
    trajectory exist, with :attr:`Run.complete` False.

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
        When the directory, its ``config.toml`` or its ``trajectory.nc`` is missing
        (the message says whether the run was interrupted).
    RunDirError
        A ``ValueError`` naming the file: ``trajectory.nc``, ``meta.json`` or
        ``metrics.json`` cannot be read or has the wrong shape, or the files do
        not belong together (config vs trajectory, seeds).
    """
    path = Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such run directory")
    meta_file = path / RUN_FILES["meta"]
    meta = _read_json(meta_file) if meta_file.is_file() else {}
    if not isinstance(meta, dict):
        raise RunDirError(f"{meta_file}: expected a JSON object; got {type(meta).__name__}")
    for key in ("config", "trajectory"):
        if not (path / RUN_FILES[key]).is_file():
            why = " (meta.json says it is still running: it was interrupted; rerun it)" if meta.get("status") == "running" else ""
            raise FileNotFoundError(f"{path}: not a finished flockform run (missing {RUN_FILES[key]}){why}")
    cfg = load_config(path / RUN_FILES["config"])
    traj, seeds, attrs = load_trajectory(path / RUN_FILES["trajectory"])
    metrics_file = path / RUN_FILES["metrics"]
    doc = _read_json(metrics_file) if metrics_file.is_file() else None
    if doc is None:
        metrics: list = []
    elif not isinstance(doc, dict):
        raise RunDirError(f"{metrics_file}: expected a JSON object; got {type(doc).__name__}")
    elif "members" in doc:
        metrics = doc["members"]
        if not (isinstance(metrics, list) and all(isinstance(m, dict) for m in metrics)):
            raise RunDirError(f"{metrics_file}: 'members' must be a list of objects")
    else:
        metrics = [doc]
    _check_consistent(path, cfg, traj, seeds, attrs, meta, metrics)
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
