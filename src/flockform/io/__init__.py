"""Reading and writing run outputs: atomic files, NetCDF trajectories, run directories.

The NetCDF and run-directory helpers are imported on first use (PEP 562), so
``flockform.io.atomic`` alone does not pull in NumPy, pydantic or xarray.
"""

from importlib import import_module

from .atomic import atomic_path, atomic_write_bytes, atomic_write_text, ensure_dir

#: Public name -> submodule that defines it.
_LAZY = {
    **{name: "netcdf" for name in ("dataset_to_trajectory", "load_trajectory", "save_trajectory", "trajectory_to_dataset")},
    **{
        name: "rundir"
        for name in (
            "RUN_FILES",
            "Run",
            "begin_run",
            "complete_run",
            "config_to_toml",
            "load_run",
            "metrics_document",
            "record_files",
            "run_metadata",
            "save_results",
            "write_run",
        )
    },
}

__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_text", "ensure_dir", *_LAZY]


def __getattr__(name: str):
    """Import a public name's submodule on first access (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'flockform.io' has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
