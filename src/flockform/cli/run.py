"""The ``run``, ``scenarios``, ``config``, ``animate`` and ``plot-functions`` commands."""

from __future__ import annotations

import math
import sys
import warnings
import tomllib
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import typer
import typer.core

from ..scenario.resources import MEMORY_BUDGET_BYTES, check_resources
from .app import BadInput, Diverged, app
from .summary import summary_line

if TYPE_CHECKING:  # the commands import NumPy, pydantic and rich when they run, so `--help` stays fast
    from ..scenario.config import ScenarioConfig
    from ..trajectory import Trajectory

__all__ = ["parse_set", "parse_seeds", "resolve_run"]

_ANIMATION_FORMATS = ("mp4", "gif")

#: Largest seed a run directory can store (``trajectory.nc`` keeps seeds as int64).
MAX_SEED = 2**63 - 1


def _toml_value(text: str) -> Any:
    """``text`` read as a TOML value (``7``, ``[1, 0]``, ``"euler"``), or as a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_set(items: list[str] | None) -> dict[str, Any]:
    """Parse ``--set key=value`` items into dotted-key overrides; values are TOML literals.

    Parameters
    ----------
    items : list[str]
    """
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        key = key.strip()
        parts = key.split(".")
        if not sep or not key or not all(p.strip() for p in parts):
            raise BadInput(f"--set {item!r}: expected key=value with a dotted key, e.g. gains.c1_alpha=7")
        out[key] = _toml_value(value.strip())
    return out


def _seed_range(seeds: str | None) -> range:
    """The ``--seeds A:B`` range (empty when not given), not yet materialised."""
    if seeds is None:
        return range(0)
    lo, sep, hi = seeds.partition(":")
    try:
        a, b = int(lo), int(hi)
    except ValueError:
        raise BadInput(f"--seeds {seeds!r}: expected a range A:B of integers, e.g. 0:10") from None
    if not sep or not 0 <= a < b:
        raise BadInput(f"--seeds {seeds!r}: expected A:B with 0 <= A < B")
    return range(a, b)


def parse_seeds(seed: list[int] | None, seeds: str | None) -> list[int]:
    """Seeds from repeated ``--seed N`` and a ``--seeds A:B`` range (A included, B excluded).

    Parameters
    ----------
    seed : list[int]
    seeds : str
    """
    out = [int(s) for s in seed or []]
    out += list(_seed_range(seeds))
    if any(s < 0 for s in out):
        raise BadInput(f"--seed must be >= 0; got {[s for s in out if s < 0]}")
    if len(set(out)) != len(out):
        raise BadInput(f"seeds must be distinct; got {out}")
    return out


def resolve_run(
    scenario: str, sets: list[str] | None, seed: list[int] | None = None, seeds: str | None = None, memory_budget: int | None = None
) -> tuple[ScenarioConfig, list[int]]:
    """The resolved configuration and seed list of a command line; ``seed`` in the config is the first seed.

    With ``memory_budget`` (bytes), a run above it is refused
    (:func:`flockform.scenario.resources.check_resources`) before the seed list is built.

    Parameters
    ----------
    scenario : str
    sets : list[str]
    seed : list[int], optional
    seeds : str, optional
    memory_budget : int, optional
    """
    from ..scenario.builtin import resolve_config

    overrides = parse_set(sets)
    explicit, span = [int(s) for s in seed or []], _seed_range(seeds)
    if any(s < 0 for s in explicit):
        raise BadInput(f"--seed must be >= 0; got {[s for s in explicit if s < 0]}")
    if explicit or span:
        overrides["seed"] = explicit[0] if explicit else span[0]
    cfg = resolve_config(scenario, overrides)
    if memory_budget is not None:
        check_resources(cfg, max(len(explicit) + len(span), 1), memory_budget)
    chosen = parse_seeds(seed, seeds)
    seed_list = chosen or [cfg.seed]
    too_large = [s for s in seed_list if s > MAX_SEED]
    if too_large:
        raise BadInput(f"seed must be in [0, 2**63 - 1] (stored as a 64-bit integer); got {too_large[0]}")
    return cfg, seed_list


def _default_out(cfg: ScenarioConfig) -> Path:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{cfg.name}-{stamp}"


def _animation_name(fmt: str, seed: int, several: bool) -> str:
    return f"animation_seed{seed}.{fmt}" if several else f"animation.{fmt}"


def _write_animations(out: Path, traj: Trajectory, cfg: ScenarioConfig, seeds: list[int], formats: list[str], only_seed: int | None = None, fps: int = 20, max_frames: int = 300) -> list[Path]:
    """Animations of every seed (or ``only_seed``) in every format, into ``out``."""
    from ..animation import write_animation
    from .progress import DelayedProgress

    paths = []
    for b, s in enumerate(seeds):
        if only_seed is not None and s != only_seed:
            continue
        for fmt in formats:
            path = out / _animation_name(fmt, s, len(seeds) > 1)
            with DelayedProgress(f"animation {path.name}") as bar:
                paths.append(write_animation(path, traj, cfg, member=b, fps=fps, max_frames=max_frames, progress=bar))
    return paths


def _check_formats(formats: list[str] | None) -> list[str]:
    chosen = formats or ["mp4"]
    bad = [f for f in chosen if f not in _ANIMATION_FORMATS]
    if bad:
        raise BadInput(f"--format must be one of {list(_ANIMATION_FORMATS)}; got {bad[0]!r}")
    return list(dict.fromkeys(chosen))


SET_HELP = (
    "Override a config key, KEY=VALUE with a dotted key and a TOML value (repeatable), e.g. --set gains.c1_alpha=7 "
    "--set leader.velocity=[1,0]."
)


def set_help() -> str:
    """The ``--set`` help: :data:`SET_HELP` plus every key with a fixed set of values.

    The keys and their values come from :func:`flockform.scenario.config.choice_fields`,
    so the help lists what the config accepts.

    Returns
    -------
    str
    """
    from ..scenario.config import choice_fields

    keys = "; ".join(f"{key} = {' | '.join(map(str, values))}" for key, values in choice_fields().items())
    return f"{SET_HELP} Keys with a fixed set of values: {keys}."


class ChoiceHelpCommand(typer.core.TyperCommand):
    """A command whose ``--set`` help lists the fixed-choice keys.

    The list needs the config models (pydantic, NumPy), so it is built when
    the command's help is shown, not when the CLI starts.
    """

    def format_help(self, ctx, formatter):  # noqa: D102 - click's hook
        for param in self.params:
            if param.name == "set_":
                param.help = set_help()
        return super().format_help(ctx, formatter)


@app.command(cls=ChoiceHelpCommand)
def run(
    ctx: typer.Context,
    scenario: str = typer.Argument(..., help="Built-in scenario name (see `flockform scenarios`) or path to a TOML file."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Run directory (default runs/<name>-<UTC time>)."),
    seed: Optional[list[int]] = typer.Option(None, "--seed", help="Seed (repeatable: one batch member per seed). Default: the config's seed."),
    seeds: Optional[str] = typer.Option(None, "--seeds", help="A range of seeds A:B (A included, B excluded), added to --seed."),
    set_: Optional[list[str]] = typer.Option(None, "--set", help=SET_HELP),
    no_figures: bool = typer.Option(False, "--no-figures", help="Do not draw the figures."),
    animate: bool = typer.Option(False, "--animate", help="Also write the animation (see --format)."),
    formats: Optional[list[str]] = typer.Option(None, "--format", help="Animation format: mp4 (default) or gif; repeatable; implies --animate."),
    report: bool = typer.Option(False, "--report", help="Also write report.html (as `flockform report`) into the run directory."),
    memory_budget: float = typer.Option(MEMORY_BUDGET_BYTES / 2**30, "--memory-budget", help="Refuse runs whose estimated memory exceeds this many GiB (see docs/cli.md)."),
) -> None:
    """Run a scenario and write its run directory (config, meta, trajectory, metrics, figures).

    Exits 3 after writing the run when a member diverged (``meta.json`` status ``diverged``).
    """
    from ..engine.stability import stability_warning
    from ..io.rundir import RUN_FILES, begin_run, complete_run, record_files, run_lock, save_results
    from ..scenario.runner import ScenarioWarning, reformation_report, run_scenario
    from .progress import DelayedProgress

    if not (math.isfinite(memory_budget) and memory_budget > 0):
        raise BadInput(f"--memory-budget must be a finite number of GiB > 0; got {memory_budget}")
    cfg, seed_list = resolve_run(scenario, set_, seed, seeds, memory_budget=int(memory_budget * 2**30))
    anim_formats = _check_formats(formats) if animate or formats else []
    warning = stability_warning(cfg)
    if warning:
        typer.echo(f"warning: {warning}", err=True)
    out = out or _default_out(cfg)
    argv = (ctx.obj or {}).get("argv", sys.argv)
    with run_lock(out):
        meta = begin_run(out, cfg, seed_list, argv)
        with DelayedProgress(f"{cfg.name} ({len(seed_list)} seed{'s' if len(seed_list) > 1 else ''})") as bar:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ScenarioWarning)  # printed below, once, without a source line
                result = run_scenario(cfg, seeds=seed_list, progress=bar, memory_budget=None)
        for message in result.warnings:
            typer.echo(f"warning: {message}", err=True)
        metrics = [m | {"reformation_report": reformation_report(result.trajectory, b)} for b, m in enumerate(result.metrics)]
        save_results(out, cfg, result.trajectory, seed_list, metrics)
        files: list[Path] = [out / RUN_FILES[k] for k in ("config", "trajectory", "metrics")]
        if not no_figures:
            from ..plots import write_figures  # matplotlib only when drawing

            files += write_figures(out / RUN_FILES["figures"], result.trajectory, cfg, seed_list)
        if anim_formats:
            files += _write_animations(out, result.trajectory, cfg, seed_list, anim_formats)
        diverged = [m for m in metrics if m["status"] == "diverged"]
        meta = complete_run(out, meta, files, "diverged" if diverged else "complete")
        if report:
            from ..report.run_report import write_run_report

            written = write_run_report([out], out / "report.html", command=" ".join(argv))
            record_files(out, meta, [written.out])
    scaling = cfg.scaling is not None and cfg.scaling.enabled
    for m in metrics:
        typer.echo(summary_line(m, scaling=scaling))
    kept = cfg.simulation.record_agents
    if kept is not None and kept < cfg.agents.n:
        typer.echo(f"trajectory.nc: {kept} of {cfg.agents.n} agents recorded (simulation.record_agents); metrics use every agent")
    typer.echo(f"run directory: {out}")
    if diverged:
        where = ", ".join(f"seed {m['seed']} at t = {m['diverged_at_s']:g} s (agent {m['diverged_agent']})" for m in diverged[:3])
        more = f" and {len(diverged) - 3} more" if len(diverged) > 3 else ""
        raise Diverged(
            f"{len(diverged)} of {len(metrics)} seed(s) diverged: {where}{more}; the state blew up (a position or velocity "
            f"passed 1e12 or became non-finite; fitness_eq15 = inf); results in {out} (meta.json status \"diverged\")"
        )


@app.command()
def scenarios() -> None:
    """List the built-in scenarios, one per line with its description."""
    from ..scenario.builtin import scenario_data, scenario_names

    names = scenario_names()
    width = max(len(n) for n in names)
    for name in names:
        description = str(scenario_data(name).get("description", "")).strip()
        typer.echo(f"{name:<{width}}  {description}")


@app.command(cls=ChoiceHelpCommand)
def config(
    scenario: str = typer.Argument(..., help="Built-in scenario name or path to a TOML file."),
    set_: Optional[list[str]] = typer.Option(None, "--set", help=SET_HELP),
    seed: Optional[int] = typer.Option(None, "--seed", help="Seed to put in the config."),
) -> None:
    """Print the fully resolved configuration as TOML."""
    from ..io.rundir import config_to_toml

    cfg, _ = resolve_run(scenario, set_, None if seed is None else [seed])
    typer.echo(config_to_toml(cfg), nl=False)


@app.command("animate")
def animate_cmd(
    run_dir: Path = typer.Argument(..., help="A run directory written by `flockform run`."),
    formats: Optional[list[str]] = typer.Option(None, "--format", help="mp4 (default) or gif; repeatable."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Which seed of a several-seed run (default: all)."),
    fps: int = typer.Option(20, "--fps", min=1, max=60, help="Frames per second, 1-60."),
    max_frames: int = typer.Option(300, "--max-frames", min=2, help="At most this many frames, evenly spaced in time."),
) -> None:
    """Write the animation of a finished run into its directory."""
    from ..io.rundir import load_run, record_files, run_lock

    chosen = _check_formats(formats)
    try:
        run_data = load_run(run_dir)
    except FileNotFoundError as err:
        raise BadInput(str(err)) from None
    if run_data.meta and not run_data.complete:
        raise BadInput(
            f"{run_dir}: the run is incomplete (meta.json status {run_data.meta.get('status')!r}: it was interrupted "
            "or is still running); rerun it before animating"
        )
    if seed is not None and seed not in run_data.seeds:
        raise BadInput(f"--seed {seed}: not in this run; its seeds are {run_data.seeds}")
    with run_lock(run_dir):
        paths = _write_animations(run_dir, run_data.trajectory, run_data.config, run_data.seeds, chosen, seed, fps, max_frames)
        if run_data.meta:
            record_files(run_dir, run_data.meta, paths)
    for p in paths:
        typer.echo(str(p))


@app.command("plot-functions", cls=ChoiceHelpCommand)
def plot_functions(
    out: Path = typer.Option(Path("runs/functions"), "--out", "-o", help="Folder for fig1_action and fig2_leader (PNG and PDF)."),
    scenario: Optional[str] = typer.Option(None, "--scenario", help="Take the shape parameters (and d_L) from this scenario (default: the paper's values)."),
    set_: Optional[list[str]] = typer.Option(None, "--set", help=SET_HELP),
    d: float = typer.Option(5.0, "--d", help="Desired inter-agent distance d of Fig. 1, > 0."),
) -> None:
    """Draw the action and potential functions (the paper's Figs. 1 and 2), with and without cut-off."""
    from ..io.atomic import ensure_dir
    from ..scenario.builtin import resolve_config
    from ..plots.functions import write_function_figures
    from ..scenario.config import ScenarioConfig

    if not (d > 0 and math.isfinite(d)):
        raise BadInput(f"--d must be > 0 and finite; got {d}")
    cfg = resolve_config(scenario if scenario else ScenarioConfig(), parse_set(set_))
    ensure_dir(out, "--out")
    for p in write_function_figures(out, cfg.shape, d=d, d_L=cfg.shape.d_L):
        typer.echo(str(p))
