"""Reading and writing run outputs: atomic files, NetCDF trajectories, run directories."""

from .atomic import atomic_path, atomic_write_bytes, atomic_write_text, ensure_dir
from .netcdf import dataset_to_trajectory, load_trajectory, save_trajectory, trajectory_to_dataset
from .rundir import RUN_FILES, Run, begin_run, complete_run, config_to_toml, load_run, metrics_document, record_files, run_metadata, save_results, write_run

__all__ = [
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "ensure_dir",
    "dataset_to_trajectory",
    "load_trajectory",
    "save_trajectory",
    "trajectory_to_dataset",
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
]
