"""Built-in scenarios: TOML files shipped in this package, found by name."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from ..config import ConfigError, ScenarioConfig, apply_overrides, parse_config, read_toml

__all__ = ["scenario_names", "scenario_data", "get_config", "resolve_config"]


def _files() -> dict[str, Any]:
    root = resources.files(__name__)
    return {f.name.removesuffix(".toml"): f for f in root.iterdir() if f.name.endswith(".toml")}


def scenario_names() -> list[str]:
    """Names of the built-in scenarios, sorted."""
    return sorted(_files())


def scenario_data(name: str) -> dict[str, Any]:
    """The raw TOML table of built-in scenario ``name``.

    Parameters
    ----------
    name : str
        A name of :func:`scenario_names`.

    Returns
    -------
    dict
        The TOML document, not yet validated.
    """
    files = _files()
    if name not in files:
        raise ConfigError(f"unknown scenario {name!r}; built-in scenarios: {', '.join(sorted(files))}")
    return tomllib.loads(files[name].read_text(encoding="utf-8"))


def get_config(name: str, overrides: dict[str, Any] | None = None) -> ScenarioConfig:
    """Validated configuration of built-in scenario ``name``, with optional dotted overrides.

    Parameters
    ----------
    name : str
        A name of :func:`scenario_names`.
    overrides : dict, optional
        Dotted keys to override, e.g. ``{"gains.c1_alpha": 7.0}``.

    Returns
    -------
    ScenarioConfig
    """
    data = scenario_data(name)
    return parse_config(apply_overrides(data, overrides or {}), source=f"scenario {name}")


def resolve_config(scenario: str | Path | ScenarioConfig, overrides: dict[str, Any] | None = None) -> ScenarioConfig:
    """A config from a built-in name, a TOML path or a config object, with overrides.

    Parameters
    ----------
    scenario : str, Path or ScenarioConfig
        A built-in name, a path to a TOML file, or a config (returned as is
        without overrides).
    overrides : dict, optional
        Dotted keys to override, e.g. ``{"gains.c1_alpha": 7.0}``.

    Returns
    -------
    ScenarioConfig
    """
    if isinstance(scenario, ScenarioConfig):
        if not overrides:
            return scenario
        return parse_config(apply_overrides(scenario.model_dump(mode="json"), overrides))
    path = Path(scenario)
    if path.suffix == ".toml" or path.is_file():
        return parse_config(apply_overrides(read_toml(path), overrides or {}), source=str(path))
    return get_config(str(scenario), overrides)
