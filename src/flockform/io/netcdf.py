"""A :class:`~flockform.trajectory.Trajectory` as a self-describing NetCDF-4 file.

Layout (dimensions ``time``, ``member``, ``agent``, ``space``):

==================  ==============================  ==========================================================
variable            dimensions                      meaning
==================  ==============================  ==========================================================
q, p                time, member, agent, space      positions and velocities
alive               time, member, agent             False once an agent has failed
leader_q/p          time, space                     virtual leader position and velocity
leader_p_tracked    time, space                     the leader velocity the agents' velocity state tracks
d_L                 time, member                    desired agent–leader distance
spacing             time, member                    desired adjacent distance d(t) (eq. 8)
n_agents            time, member                    N of eq. 8 in force
param_<name>        member                          every :class:`~flockform.params.BatchParams` field
==================  ==============================  ==========================================================

Coordinates: ``time`` (s), ``seed`` on ``member``, ``agent`` (each held
agent's index in the whole swarm) and ``space`` names. Attributes hold ``dt``,
``stride``, ``swarm_agents`` (agents of the swarm that ran; more than the
``agent`` dimension when only a subset was kept, ``simulation.record_agents``),
the supervisor events (JSON), and whatever the caller adds (the run directory adds the resolved
config as TOML and the flockform version). The file is written through
xarray with the h5netcdf engine, compressed, and atomically.
"""

from __future__ import annotations

from ..errors import InputError, InputTypeError

import json
from dataclasses import fields
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..params import BatchParams
from ..trajectory import Trajectory
from .atomic import atomic_path

__all__ = ["trajectory_to_dataset", "dataset_to_trajectory", "save_trajectory", "load_trajectory"]

_ENGINE = "h5netcdf"
_SPACE = ("x", "y", "z")


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise InputTypeError(f"not JSON serialisable: {type(value).__name__}")


def trajectory_to_dataset(traj: Trajectory, seeds: Sequence[int] | None = None, attrs: dict[str, Any] | None = None):
    """Convert a trajectory to an :class:`xarray.Dataset`.

    Parameters
    ----------
    traj : Trajectory
        B members, T frames, N agents, D dimensions.
    seeds : sequence of int, optional
        Seed of each member (length B); default ``0 … B−1`` labels.
    attrs : dict, optional
        Extra string/number attributes of the dataset.

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr

    T, B, N, D = traj.q.shape
    seeds = list(range(B)) if seeds is None else [int(s) for s in seeds]
    if len(seeds) != B:
        raise InputError(f"seeds must have one entry per member (B={B}); got {len(seeds)}")
    tbn = ("time", "member", "agent")
    data = {
        "q": (tbn + ("space",), traj.q, {"long_name": "agent position"}),
        "p": (tbn + ("space",), traj.p, {"long_name": "agent velocity"}),
        "alive": (tbn, traj.alive.astype(bool), {"long_name": "agent not failed"}),
        "leader_q": (("time", "space"), traj.leader_q, {"long_name": "virtual leader position"}),
        "leader_p": (("time", "space"), traj.leader_p, {"long_name": "virtual leader velocity"}),
        "leader_p_tracked": (("time", "space"), traj.leader_p_tracked, {"long_name": "virtual leader velocity matching the agents' velocity state (the integrator's convention)"}),
        "d_L": (("time", "member"), traj.d_L, {"long_name": "desired agent-leader distance d_L"}),
        "spacing": (("time", "member"), traj.spacing, {"long_name": "desired adjacent distance d (eq. 8)"}),
        "n_agents": (("time", "member"), traj.n_agents.astype(np.int64), {"long_name": "N of eq. 8"}),
    }
    for f in fields(BatchParams):
        data[f"param_{f.name}"] = (("member",), np.asarray(getattr(traj.params, f.name), dtype=float), {"long_name": f"controller parameter {f.name}"})
    ds = xr.Dataset(
        {k: xr.Variable(dims, np.asarray(v), attrs=a) for k, (dims, v, a) in data.items()},
        coords={
            "time": ("time", np.asarray(traj.t, dtype=float), {"units": "s"}),
            "seed": ("member", np.asarray(seeds, dtype=np.int64)),
            "agent": ("agent", traj.held_agents, {"long_name": "index of the agent in the whole swarm"}),
            "space": ("space", list(_SPACE[:D])),
        },
        attrs={
            "title": "flockform trajectory",
            "dt": float(traj.dt),
            "stride": int(traj.stride),
            "swarm_agents": int(traj.n_swarm),
            "events": json.dumps(traj.events, default=_json_default),
            **(attrs or {}),
        },
    )
    return ds


def dataset_to_trajectory(ds) -> Trajectory:
    """Rebuild a :class:`Trajectory` from a dataset written by :func:`trajectory_to_dataset`.

    Parameters
    ----------
    ds
    """
    required = ("q", "p", "alive", "leader_q", "leader_p", "d_L", "spacing", "n_agents", *(f"param_{f.name}" for f in fields(BatchParams)))
    missing = [k for k in required if k not in ds]
    if missing:
        raise InputError(f"not a flockform trajectory: missing variables {missing}")
    absent = [k for k in ("dt", "stride") if k not in ds.attrs]
    if absent or "seed" not in ds.coords:
        raise InputError(f"not a flockform trajectory: missing attributes {absent + ([] if 'seed' in ds.coords else ['seed'])}")
    try:
        events = json.loads(ds.attrs.get("events", "[]"))
    except ValueError as err:
        raise InputError(f"the events attribute is not valid JSON ({err})") from None
    if not (isinstance(events, list) and all(isinstance(e, dict) for e in events)):
        raise InputError("the events attribute must be a JSON list of objects")
    params = BatchParams(**{f.name: np.asarray(ds[f"param_{f.name}"].values, dtype=float) for f in fields(BatchParams)})
    held = int(ds.sizes["agent"])
    swarm = int(ds.attrs.get("swarm_agents", held))
    index = np.asarray(ds["agent"].values, dtype=np.int64) if "agent" in ds.coords else np.arange(held)
    if swarm < held:
        raise InputError(f"the swarm_agents attribute ({swarm}) is below the {held} agents held")
    subset = swarm > held or not np.array_equal(index, np.arange(held))
    return Trajectory(
        t=np.asarray(ds["time"].values, dtype=float),
        q=np.asarray(ds["q"].values, dtype=float),
        p=np.asarray(ds["p"].values, dtype=float),
        alive=np.asarray(ds["alive"].values, dtype=bool),
        leader_q=np.asarray(ds["leader_q"].values, dtype=float),
        leader_p=np.asarray(ds["leader_p"].values, dtype=float),
        leader_p_tracked=np.asarray(ds["leader_p_tracked"].values, dtype=float) if "leader_p_tracked" in ds else None,
        d_L=np.asarray(ds["d_L"].values, dtype=float),
        spacing=np.asarray(ds["spacing"].values, dtype=float),
        n_agents=np.asarray(ds["n_agents"].values, dtype=int),
        params=params,
        dt=float(ds.attrs["dt"]),
        stride=int(ds.attrs["stride"]),
        events=events,
        agent_index=index if subset else None,
        swarm_size=swarm if subset else None,
    )


def save_trajectory(path: str | Path, traj: Trajectory, seeds: Sequence[int] | None = None, attrs: dict[str, Any] | None = None) -> Path:
    """Write ``traj`` to a NetCDF-4 file at ``path`` atomically; return ``path``.

    Parameters
    ----------
    path : str | Path
    traj : Trajectory
    seeds : Sequence[int], optional
    attrs : dict[str, Any], optional
    """
    ds = trajectory_to_dataset(traj, seeds, attrs)
    encoding = {name: {"zlib": True, "complevel": 4} for name in ds.data_vars if ds[name].ndim >= 2}
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine=_ENGINE, encoding=encoding)
    return Path(path)


def load_trajectory(path: str | Path) -> tuple[Trajectory, list[int], dict[str, Any]]:
    """Read a trajectory file; return ``(trajectory, seeds, attributes)``.

    Parameters
    ----------
    path : str | Path

    Raises
    ------
    FileNotFoundError
        When ``path`` is missing.
    ValueError
        When it is not a NetCDF-4 file or not a flockform trajectory (the message names ``path``).
    """
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such trajectory file")
    try:
        ds = xr.load_dataset(path, engine=_ENGINE)
    except (OSError, ValueError) as err:
        raise InputError(f"{path}: not a readable NetCDF-4 file ({err})") from None
    try:
        traj = dataset_to_trajectory(ds)
    except ValueError as err:
        raise InputError(f"{path}: {err}") from None
    return traj, [int(s) for s in ds["seed"].values], dict(ds.attrs)
