"""Scenario configuration: TOML data validated into typed, frozen models.

A scenario file has these tables (every key optional unless noted)::

    name = "polygon-failures"
    description = "..."
    seed = 0

    [model]        law = "robust" (default) | "paper" | "authors", alpha_sigmoid, leader_sigmoid, beta_velocity,
                   failure_timing (flockform.law; docs/authors.md)
    [simulation]   t_final, dt, integrator, record_every, record_agents, backend
    [agents]       n, dim, init = "normal", init_std   (the annulus start is rings.init)
    [initial]      kind = "normal" | "uniform" | "file" | "inline", path, velocities_path, positions,
                   velocities (flockform.initial)
    [gains]        c1_alpha, c2_alpha, c1_beta, c2_beta, c1_gamma, c2_gamma
    [shape]        a, b, a_L, b_L, eps, h, eps_L, kappa, d_L, a_sigma_L
    [leader]       kind = "stationary" | "stationary-then-constant" | "waypoints" | "spline"
                   | "circle" | "sinusoid" | "figure-eight" | "csv", origin, velocity, t0,
                   times, points, radius, amplitude, period, bc, file, interpolation
    [failures]     count, window, min_separation, detection_delay, mode, events
    [obstacles]    circles, walls, d_prime_ratio, d_prime, r_prime_ratio, h_beta, spacing, allow_overlap
    [scaling]      enabled, trigger_fraction, confirm_steps, expand_factor, shrink_factor, hold_s,
                   rule, trigger_range, ramp_s
    [rings]        multi-circle formation (flockform.scenario.features.rings_config)
    [formation]    plane_normal, plane_c1, plane_c2 (3-D: the formation's plane,
                   flockform.scenario.features.formation)
    [optimize]     free, bounds, population, iterations, fitness_window, adjacency,
                   starts, heldout, heldout_seed, penalty (flockform.optimize.settings)

Unknown keys, wrong types and out-of-range values are rejected by pydantic
with the dotted key and the allowed range in the message. Before any table is
validated, :func:`flockform.scenario.validation.raw_problems` rejects every non-finite
number and every boolean given for a number, in every table (also tables
added later); after the tables, :meth:`ScenarioConfig._cross_checks` applies
the rules that span tables. All of it runs before a run writes anything.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model, model_validator

from ..engine.checks import INTEGRATORS
from ..choices import OneOf
from ..errors import ConfigError, InputError
from ..law import ModelConfig
from ..leader import SPLINE_BCS
from ..params import ControllerParams, Gains, ShapeParams
from ..supervisors.failures import FailureMode
from ..terms.backends import BACKENDS
from .features import EXTENSIONS
from .features.rings_config import apply_robust_rings
from .initial import InitialConfig
from ..robust import apply_law_defaults
from .starts import START_KINDS
from .validation import describe_field, field_info_at, model_at, raw_problems

__all__ = [
    "SimulationConfig",
    "AgentsConfig",
    "LeaderConfig",
    "FailuresConfig",
    "CoreConfig",
    "ScenarioConfig",
    "ConfigError",
    "load_config",
    "read_toml",
    "parse_config",
    "format_validation_error",
    "choice_fields",
    "apply_overrides",
]

_STRICT = ConfigDict(frozen=True, extra="forbid")


class SimulationConfig(BaseModel):
    """Integration settings (reading 11, docs/readings.md)."""

    model_config = _STRICT

    t_final: float = Field(120.0, gt=0, le=1e5, description="simulated time in s, 0 < t_final <= 1e5")
    dt: float = Field(0.1, gt=0, le=1.0, description="sampling time in s, 0 < dt <= 1")
    integrator: Literal[INTEGRATORS] = Field("euler", description=f"time integration of eq. 3: {' | '.join(INTEGRATORS)}")
    record_every: int = Field(1, ge=1, description="keep every k-th step, k >= 1")
    record_agents: int | None = Field(
        None, ge=1, description="trajectory.nc keeps agents 0 … k−1, 1 <= k <= agents.n (default: every agent)"
    )
    backend: Literal[BACKENDS] = Field("auto", description=f"how the α term is evaluated: {' | '.join(BACKENDS)}")


class AgentsConfig(BaseModel):
    """Number of agents and their initial positions (velocities start at zero; kinds in :mod:`flockform.scenario.starts`)."""

    model_config = _STRICT

    n: int = Field(8, ge=3, le=100_000, description="number of agents, 3 <= n")
    dim: Literal[2, 3] = 2
    init: Literal[START_KINDS] = "normal"
    init_std: float = Field(10.0, gt=0, description="std of each initial coordinate, > 0 (initial.kind = 'uniform': the box [−√3 σ, √3 σ]^D has this std)")
    init_center: list[float] | None = Field(None, min_length=2, max_length=3, description="centre of the start (agents.dim entries; default the origin)")
    init_half_width: float = Field(10.0, gt=0, allow_inf_nan=False, description="half width of the box start, > 0")
    init_radii: tuple[float, float] = Field((5.0, 15.0), description="inner and outer radius of the annulus start, 0 <= inner < outer")
    init_spacing: float = Field(3.0, gt=0, allow_inf_nan=False, description="pitch of the lattice start, > 0")
    init_jitter: float = Field(0.0, ge=0, allow_inf_nan=False, description="std of the per-seed jitter of the lattice start, >= 0")

    @model_validator(mode="after")
    def _start_ranges(self) -> "AgentsConfig":
        inner, outer = self.init_radii
        if not (math.isfinite(outer) and 0 <= inner < outer):
            raise InputError(f"agents.init_radii must satisfy 0 <= inner < outer < inf; got {list(self.init_radii)}")
        if self.init_center is not None:
            if len(self.init_center) != self.dim:
                raise InputError(f"agents.init_center must have agents.dim={self.dim} entries; got {len(self.init_center)}")
            if not all(math.isfinite(v) for v in self.init_center):
                raise InputError(f"agents.init_center must hold finite numbers; got {self.init_center}")
        return self


class LeaderConfig(BaseModel):
    """The virtual leader's reference trajectory (reading 12, docs/readings.md)."""

    model_config = _STRICT

    kind: Literal["stationary", "stationary-then-constant", "waypoints", "spline", "circle", "sinusoid", "figure-eight", "csv"] = "stationary"
    origin: list[float] | None = Field(None, min_length=2, max_length=3, description="start of the leader (agents.dim entries; default the origin; unused by waypoints, spline and csv)")
    velocity: list[float] = Field(default_factory=lambda: [0.0, 0.0], min_length=2, max_length=3)
    t0: float = Field(20.0, ge=0, allow_inf_nan=False, description="time the leader starts moving, finite and >= 0")
    times: list[float] = Field(default_factory=list)
    points: list[list[float]] = Field(default_factory=list)
    radius: float = Field(20.0, gt=0, allow_inf_nan=False, description="radius of the circle path, > 0")
    amplitude: float = Field(20.0, gt=0, allow_inf_nan=False, description="sideways amplitude (sinusoid) or half width (figure-eight), > 0")
    period: float = Field(120.0, gt=0, allow_inf_nan=False, description="period of the circle, sinusoid or figure-eight in s, > 0")
    bc: Literal[SPLINE_BCS] = "clamped"
    file: str | None = Field(None, description="CSV file of the csv path: columns t, x, y[, z]")
    interpolation: Literal["spline", "linear"] = "spline"

    @model_validator(mode="before")
    @classmethod
    def _read_csv(cls, data: Any) -> Any:
        """``kind = "csv"``: read ``file`` into ``times`` and ``points`` (once; the resolved config keeps them)."""
        if isinstance(data, dict) and data.get("kind") == "csv" and not data.get("times"):
            if not data.get("file"):
                raise InputError("leader.file must name a CSV file (columns t, x, y[, z]) for kind='csv'")
            from ..leader_csv import read_path_csv

            times, points = read_path_csv(data["file"])
            data = {**data, "times": times, "points": points}
        return data

    @model_validator(mode="after")
    def _consistent(self) -> "LeaderConfig":
        values = {"origin": self.origin or [], "velocity": self.velocity, "times": self.times, "points": [x for p in self.points for x in p]}
        for name, vals in values.items():
            if not all(math.isfinite(v) for v in vals):
                raise InputError(f"leader.{name} must hold finite numbers; got {getattr(self, name)}")
        if self.kind in ("stationary-then-constant", "sinusoid") and self.origin is not None and len(self.velocity) != len(self.origin):
            raise InputError("leader.velocity must have the length of leader.origin")
        if self.kind == "sinusoid" and math.hypot(*self.velocity[:2]) <= 0:
            raise InputError("leader.velocity must have a non-zero x–y part for kind='sinusoid' (the drift of the path)")
        if self.kind in ("waypoints", "spline", "csv"):
            need = 1 if self.kind == "waypoints" else 2
            if len(self.times) < need or len(self.times) != len(self.points):
                raise InputError(f"leader.times and leader.points must have equal length >= {need} for kind={self.kind!r}")
            if any(b <= a for a, b in zip(self.times, self.times[1:])):
                raise InputError("leader.times must be strictly increasing")
        return self

    @property
    def uses_origin(self) -> bool:
        """Whether the kind starts at ``origin`` (the path kinds start at their first point)."""
        return self.kind not in ("waypoints", "spline", "csv")

    def start_point(self, dim: int) -> list[float]:
        """``origin``, or the origin of D-space when it is not given."""
        return list(self.origin) if self.origin is not None else [0.0] * dim


class FailuresConfig(BaseModel):
    """Agent failures (Assumption 3): random (``count`` in ``window``) or listed ``events``."""

    model_config = _STRICT

    count: int = Field(0, ge=0, description="number of random failures, >= 0, leaving >= 3 agents")
    window: tuple[float, float] = (0.0, 100.0)
    min_separation: float = Field(0.0, ge=0, description="minimum time between random failures in s, >= 0")
    detection_delay: float = Field(0.0, ge=0, description="seconds from failure to detection, >= 0")
    mode: FailureMode = "removed"
    events: list[tuple[float, int]] = Field(default_factory=list, description="explicit (time_s, agent) failures")

    @model_validator(mode="after")
    def _one_kind(self) -> "FailuresConfig":
        if self.count and self.events:
            raise InputError("failures: give either count (random) or events (listed), not both")
        lo, hi = self.window
        if not (0 <= lo < hi and math.isfinite(hi)):
            raise InputError(f"failures.window must satisfy 0 <= start < end < inf; got {self.window}")
        for time, _ in self.events:
            if not (math.isfinite(time) and time >= 0):
                raise InputError(f"failures.events times must be finite and >= 0; got {time}")
        agents = [agent for _, agent in self.events]
        twice = sorted({a for a in agents if agents.count(a) > 1})
        if twice:
            raise InputError(f"failures.events: each agent may fail once; agent(s) {twice} are listed more than once")
        needed = max(self.count - 1, 0) * self.min_separation
        if needed > hi - lo:
            raise InputError(
                f"failures.min_separation = {self.min_separation} s is too large: {self.count} failures need "
                f"(count - 1) * min_separation = {needed} s but failures.window = [{lo}, {hi}] spans {hi - lo} s "
                f"(allowed: min_separation <= {(hi - lo) / max(self.count - 1, 1):g})"
            )
        return self


class CoreConfig(BaseModel):
    """The tables every scenario has; :class:`ScenarioConfig` adds the features' optional tables."""

    model_config = _STRICT

    name: str = "custom"
    description: str = ""
    seed: int = Field(0, ge=0, description="random seed, >= 0")
    model: ModelConfig = Field(default_factory=ModelConfig)
    simulation: SimulationConfig = Field(default_factory=SimulationConfig)
    agents: AgentsConfig = Field(default_factory=AgentsConfig)
    initial: InitialConfig = Field(default_factory=InitialConfig)
    gains: Gains = Field(default_factory=Gains)
    shape: ShapeParams = Field(default_factory=ShapeParams)
    leader: LeaderConfig = Field(default_factory=LeaderConfig)
    failures: FailuresConfig = Field(default_factory=FailuresConfig)

    @model_validator(mode="before")
    @classmethod
    def _finite_everywhere(cls, data: Any) -> Any:
        """Reject non-finite numbers anywhere, then, under ``model.law = "robust"`` (the default) without ``[rings]``, fill the robust gains (flockform.robust)."""
        problems = raw_problems(data, cls)
        if problems:
            raise InputError("; ".join(problems))
        if isinstance(data, dict) and data.get("rings") is not None:
            return data
        return apply_law_defaults(data, default_n=int(AgentsConfig.model_fields["n"].default))

    @model_validator(mode="after")
    def _cross_checks(self) -> "CoreConfig":
        dim = self.agents.dim
        sim = self.simulation
        if round(sim.t_final / sim.dt) < 1:
            raise InputError(
                f"simulation.dt = {sim.dt} is larger than simulation.t_final = {sim.t_final}: the run would take "
                f"{round(sim.t_final / sim.dt)} steps (allowed: dt <= t_final, at least one step)"
            )
        if self.leader.origin is not None and len(self.leader.origin) != dim:
            raise InputError(f"leader.origin must have agents.dim={dim} entries; got {len(self.leader.origin)}")
        if self.leader.kind in ("stationary-then-constant", "sinusoid") and len(self.leader.velocity) != dim:
            raise InputError(f"leader.velocity must have agents.dim={dim} entries; got {len(self.leader.velocity)}")
        if self.leader.kind in ("waypoints", "spline", "csv"):
            for k, point in enumerate(self.leader.points):
                if len(point) != dim:
                    raise InputError(f"leader.points[{k}] must have agents.dim={dim} entries; got {len(point)}")
        rings = getattr(self, "rings", None)
        if self.model.options.hole_filling > 0 and (dim != 2 or rings is not None):
            raise InputError(
                f"model.hole_filling must be 0 with agents.dim = {dim}{' and a [rings] table' if rings is not None else ''}: "
                f"the rule is defined for one circle in 2-D (allowed: 0 <= value <= 10 with agents.dim = 2 and no [rings]); got {self.model.hole_filling}"
            )
        if sim.record_agents is not None and sim.record_agents > self.agents.n:
            raise InputError(f"simulation.record_agents must be in [1, agents.n = {self.agents.n}]; got {sim.record_agents}")
        if self.failures.count > self.agents.n - 3:
            raise InputError(f"failures.count must be <= agents.n - 3 = {self.agents.n - 3}; got {self.failures.count}")
        for _, agent in self.failures.events:
            if not 0 <= agent < self.agents.n:
                raise InputError(f"failures.events agent index must be in [0, {self.agents.n - 1}]; got {agent}")
        if len(self.failures.events) > self.agents.n - 3:
            raise InputError(
                f"failures.events lists {len(self.failures.events)} failures; at most agents.n - 3 = {self.agents.n - 3} "
                f"may fail (Assumption 3 keeps >= 3 agents)"
            )
        for key in ("positions", "velocities"):
            given = getattr(self.initial, key)
            if given is not None and np.shape(given)[-2:] != (self.agents.n, dim):
                raise InputError(f"initial.{key} must have N = agents.n = {self.agents.n} rows of D = agents.dim = {dim} coordinates; got shape {np.shape(given)}")
        for table, ext in EXTENSIONS.items():
            if getattr(self, table, None) is not None:
                ext.check(self)
        return self

    @property
    def controller_params(self) -> ControllerParams:
        """The gains and shape parameters as one :class:`ControllerParams`."""
        return ControllerParams(gains=self.gains, shape=self.shape)


#: A whole scenario, fully resolved (every default filled in): the core tables
#: of :class:`CoreConfig` and one optional table per feature of
#: :data:`flockform.scenario.features.EXTENSIONS`, named by its ``table`` and
#: validated by its ``model``.
ScenarioConfig = create_model(
    "ScenarioConfig",
    __base__=CoreConfig,
    __module__=__name__,
    **{table: (ext.model | None, None) for table, ext in EXTENSIONS.items()},
)
ScenarioConfig.__doc__ = "A whole scenario, fully resolved: the core tables and each feature's optional table (None when absent)."


def choice_fields(model: type[BaseModel] | None = None, prefix: str = "") -> dict[str, tuple]:
    """Every config key whose value is one of a fixed list, with that list.

    The lists come from the models' ``Literal`` annotations, which in turn
    come from the one definition of each list (e.g.
    :data:`flockform.terms.backends.BACKENDS`); the CLI help and
    docs/cli.md are derived from this.

    Parameters
    ----------
    model : pydantic model class, optional
        Default: :class:`ScenarioConfig`.
    prefix : str
        Dotted prefix of the keys (used by the recursion).

    Returns
    -------
    dict
        Dotted key -> tuple of allowed values, in field order.

    Examples
    --------
    >>> choice_fields()["simulation.integrator"]
    ('euler', 'semi-implicit')
    """
    out: dict[str, tuple] = {}
    for name, info in (model or ScenarioConfig).model_fields.items():
        key = f"{prefix}{name}"
        for marker in info.metadata:
            if isinstance(marker, OneOf):
                out[key] = marker.names()
        for ann in (info.annotation, *get_args(info.annotation)):
            if get_origin(ann) is Literal:
                out[key] = get_args(ann)
            elif isinstance(ann, type) and issubclass(ann, BaseModel):
                out |= choice_fields(ann, f"{key}.")
    return out


def _model_at(loc: tuple) -> tuple[type[BaseModel] | None, Any]:
    """The model holding the last key of ``loc`` and that key's field info (None if unknown).

    Optional tables (``ObstaclesConfig | None``) and lists of tables are looked through.
    """
    return model_at(ScenarioConfig, tuple(loc[:-1])), (field_info_at(ScenarioConfig, tuple(loc)) if loc else None)


def format_validation_error(err: ValidationError, source: str = "config") -> str:
    """One line per problem: ``source: key.path: message; got value (field description)``.

    An unknown key lists the keys allowed in its table; a bad value repeats
    the value given and the field's description (which states its range).

    Parameters
    ----------
    err : ValidationError
    source : str, optional
    """
    lines = []
    for e in err.errors():
        loc = ".".join(str(x) for x in e["loc"])
        msg = e["msg"].removeprefix("Value error, ")
        model, info = _model_at(tuple(e["loc"]))
        if e["type"] == "extra_forbidden":
            msg = "unknown key" + (f"; allowed keys: {', '.join(model.model_fields)}" if model else "")
        elif e["type"] not in ("value_error", "assertion_error"):
            msg += f"; got {e['input']!r}" + describe_field(info)
        if not loc or msg.startswith((f"{loc}:", f"{loc}.", f"{loc} ")):  # the message already names the key
            lines.append(f"{source}: {msg}")
        else:
            lines.append(f"{source}: {loc}: {msg}")
    return "; ".join(lines)


def parse_config(data: dict[str, Any], source: str = "config") -> ScenarioConfig:
    """Validate a nested dict into a :class:`ScenarioConfig`, raising :class:`ConfigError`.

    With ``model.law = "robust"`` and a ``[rings]`` table, the robust ring
    settings are applied first (:func:`flockform.scenario.features.rings_config.apply_robust_rings`,
    with the gains for ``simulation.integrator``).

    Parameters
    ----------
    data : dict[str, Any]
    source : str, optional
        Name of the source in error messages.
    """
    try:
        sim = SimulationConfig.model_fields
        return ScenarioConfig.model_validate(apply_robust_rings(data, integrator=sim["integrator"].default, dt=sim["dt"].default))
    except ValidationError as err:
        raise ConfigError(format_validation_error(err, source)) from None


def read_toml(path: str | Path) -> dict[str, Any]:
    """The raw table of a TOML file, raising :class:`ConfigError` naming the file.

    Parameters
    ----------
    path : str | Path
    """
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: invalid TOML: {err}") from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: not a UTF-8 text file: {err.reason}") from None
    except OSError as err:
        raise ConfigError(f"{path}: cannot read: {err.strerror or err}") from None


def load_config(path: str | Path) -> ScenarioConfig:
    """Read and validate a scenario TOML file.

    Parameters
    ----------
    path : str | Path
    """
    return parse_config(read_toml(path), source=str(path))


def apply_overrides(data: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """Return a copy of ``data`` with dotted keys (``"gains.c1_alpha"``) set to values.

    Parameters
    ----------
    data : dict[str, Any]
    overrides : dict[str, Any]
    """
    out = _deepcopy(data)
    for key, value in overrides.items():
        parts = key.split(".")
        node = out
        for part in parts[:-1]:
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise ConfigError(f"override {key!r}: {part!r} is not a table")
            node = nxt
        node[parts[-1]] = value
    return out


def _deepcopy(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _deepcopy(v) for k, v in d.items()}
    if isinstance(d, list):
        return [_deepcopy(v) for v in d]
    return d
