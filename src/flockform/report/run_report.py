"""``flockform report``: one self-contained HTML page for any run directories.

For each run: the summary line and headline metrics of every seed, the run's
figures (the same ones ``flockform run`` writes), its fully resolved config, its
provenance (``meta.json``) and the interactive viewer of :mod:`flockform.report`.
With several runs, or a run of several seeds, the page starts with a
comparison table (one row per run and seed) and metric plots of every member
overlaid on shared axes.

The page loads nothing from elsewhere: figures are PNG data URIs, the player
script and styles are inline, the trajectory data sits in
``<script type="application/json">`` blocks (the same rules as the
reproduction report, :mod:`flockform.report.html`).
"""

from __future__ import annotations

import base64
import io
from dataclasses import dataclass
from datetime import datetime, timezone
from html import escape
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..version import __version__
from ..scenario.config import ScenarioConfig
from ..errors import InputError
from ..geometry import polygon_spacing
from ..io.atomic import atomic_write_bytes
from ..io.rundir import Run, config_to_toml, dumps_finite, load_run
from ..metrics.formation import distance_rmse, pairwise_distances
from ..trajectory import Trajectory
from .viewer import frame_indices, report_stylesheet, viewer_payload, viewer_script

__all__ = ["RunReportSummary", "comparison_rows", "run_viewer_payload", "render_run_report", "write_run_report"]

#: Scalar metrics shown in the comparison table, with their column titles (absent keys are left blank).
COMPARISON_COLUMNS: tuple[tuple[str, str], ...] = (
    ("formed", "formed (end)"),
    ("time_to_form_s", "first formed [s]"),
    ("settled", "settled"),
    ("time_to_settle_s", "settled since [s]"),
    ("rings_complete", "rings complete"),
    ("final_alive", "alive (end)"),
    ("final_leader_distance_max_error", "leader-distance error (rel., end)"),
    ("final_spacing_max_error", "spacing error (rel., end)"),
    ("fitness_eq15", "eq. 15"),
    ("min_inter_agent_distance", "min distance"),
    ("min_obstacle_clearance", "min clearance"),
)

#: At most this many frames enter the overlaid metric plots (evenly spaced).
PLOT_FRAMES = 400


@dataclass(frozen=True)
class RunReportSummary:
    """What :func:`write_run_report` wrote."""

    out: Path
    runs: tuple[str, ...]
    members: int


def _fmt(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _label(run: Run, seed: int) -> str:
    return f"{run.path.name} · seed {seed}"


def comparison_rows(runs: Sequence[Run]) -> tuple[tuple[str, ...], list[tuple[str, ...]]]:
    """The comparison table: columns and one row per (run, seed).

    Parameters
    ----------
    runs : sequence of Run
        Loaded run directories (:func:`flockform.load_run`).

    Returns
    -------
    columns : tuple of str
        ``run``, ``scenario``, ``seed`` and the titles of the :data:`COMPARISON_COLUMNS`
        that at least one member has.
    rows : list of tuple of str
    """
    present = [(k, title) for k, title in COMPARISON_COLUMNS if any(k in m for r in runs for m in r.metrics)]
    columns = ("run", "scenario", "seed", *(title for _, title in present))
    rows = []
    for run in runs:
        for seed, m in zip(run.seeds, run.metrics):
            rows.append((run.path.name, run.config.name, str(seed), *(_fmt(m.get(k)) for k, _ in present)))
    return columns, rows


def _static_circles(cfg: ScenarioConfig) -> list[dict[str, float]]:
    """Static circles ``{"x", "y", "R", "range"}`` of a config (``range`` = R + r′ at the nominal spacing)."""
    obs = cfg.obstacles
    if obs is None:
        return []
    d = float(polygon_spacing(cfg.agents.n, cfg.shape.d_L))
    r_prime = obs.r_prime_ratio * obs.d_prime_ratio * d
    keys = ("x", "y", "z")
    return [{**{k: float(v) for k, v in zip(keys, c.center)}, "R": c.radius, "range": c.radius + r_prime} for c in obs.circles if c.center is not None]


def _walls(cfg: ScenarioConfig) -> list[dict[str, float]]:
    """Static walls ``{"x", "y", "nx", "ny"}`` (a point and the unit normal, x–y plane) of a config."""
    obs = cfg.obstacles
    if obs is None:
        return []
    out = []
    for w in obs.walls:
        if w.point is None:
            continue
        n = np.asarray(w.unit_normal, dtype=float)
        if np.hypot(n[0], n[1]) < 1e-9:  # a floor or ceiling (normal along z) has no trace in the x–y plane
            continue
        out.append({"x": float(w.point[0]), "y": float(w.point[1]), "nx": float(n[0]), "ny": float(n[1])})
    return out


def run_viewer_payload(run: Run, member: int, max_frames: int = 300) -> dict[str, Any]:
    """The viewer data of member ``member`` of a run: obstacles, walls and ring circles from its config.

    Parameters
    ----------
    run : Run
        A loaded run directory.
    member : int
        Batch member index, ``0 <= member < B``.
    max_frames : int
        At most this many frames are kept (default 300).
    """
    cfg = run.config
    circles = None
    if cfg.rings is not None:
        from ..scenario.features.rings import ring_plan

        circles = ring_plan(cfg).radii.tolist()
    normal = cfg.formation.unit_normal if cfg.formation is not None else None
    payload = viewer_payload(run.trajectory, member, max_frames=max_frames, circles=circles, obstacles=_static_circles(cfg),
                             follow=cfg.rings is not None, normal=normal)
    walls = _walls(cfg)
    if walls:
        payload["walls"] = walls
    return payload


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _run_figures(run: Run, member: int) -> list[tuple[str, str | None, str]]:
    """``(name, base64 PNG or None, caption note)`` of every figure ``flockform run`` draws for member ``member``.

    The figures draw what :func:`flockform.plots.figure_scenes` gives. A run that
    recorded a subset of its agents (``simulation.record_agents``) cannot redraw
    the whole-swarm figures from its file: the PNG ``flockform run`` drew from
    every agent is embedded from ``figures/`` instead, or None when it is missing.
    """
    from ..plots import FIGURES, WHOLE_SWARM_FIGURES, figure_scenes

    seed = run.seeds[member]
    scenes = figure_scenes(run.trajectory, run.config, member=member, seed=seed)
    suffix = "" if len(run.seeds) == 1 else f"_seed{seed}"
    out = []
    for name, spec in FIGURES.items():
        if spec.applies is not None and not spec.applies(run.config):
            continue
        whole = name in WHOLE_SWARM_FIGURES
        if whole and scenes.whole is None:
            png = run.path / "figures" / f"{name}{suffix}.png"
            data = base64.b64encode(png.read_bytes()).decode("ascii") if png.is_file() else None
            out.append((name, data, f"drawn from all {run.trajectory.n_swarm} agents by flockform run" if data else
                        f"not drawn: it needs every agent and trajectory.nc holds {run.trajectory.subset_note}"))
            continue
        out.append((name, _png(scenes.draw(name, dpi=100)), "" if whole else scenes.note))
    return out


def _overlay_figure(runs: Sequence[Run], max_members: int) -> str:
    """Leader-distance RMSE, adjacent-distance RMSE and the smallest inter-agent distance, overlaid.

    The first ``max_members`` seeds of each run (the seeds that get figures and viewers).
    Runs whose trajectory holds a subset of the agents are left out (these curves need every agent).
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 3.4), layout="constrained")
    axes = fig.subplots(1, 3)
    for run in runs:
        traj = run.trajectory
        if traj.is_subset:
            continue
        idx = frame_indices(len(traj.t), PLOT_FRAMES)
        shown = min(len(run.seeds), max_members)
        sub = _frames(traj, idx, shown)
        lead, spac = distance_rmse(sub, rule="angular")
        closest = pairwise_distances(sub.q, sub.alive).min(axis=(2, 3))
        for b, seed in enumerate(run.seeds[:shown]):
            label = _label(run, seed)
            axes[0].plot(sub.t, lead[:, b], lw=1.2, label=label)
            axes[1].plot(sub.t, spac[:, b], lw=1.2, label=label)
            axes[2].plot(sub.t, closest[:, b], lw=1.2, label=label)
    for ax, title in zip(axes, ("leader-distance RMSE", "adjacent-distance RMSE (angular)", "smallest inter-agent distance")):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    axes[0].set_yscale("log")
    axes[1].set_yscale("log")
    handles, labels = axes[0].get_legend_handles_labels()
    if len(labels) <= 12:
        axes[2].legend(handles, labels, fontsize=7, loc="best")
    return _png(fig)


def _frames(traj: Trajectory, idx: np.ndarray, members: int) -> Trajectory:
    """``traj`` restricted to the recorded frames ``idx`` and its first ``members`` batch members."""
    from dataclasses import replace

    m = slice(0, members)
    return replace(
        traj, t=traj.t[idx], q=traj.q[idx, m], p=traj.p[idx, m], alive=traj.alive[idx, m], leader_q=traj.leader_q[idx],
        leader_p=traj.leader_p[idx], leader_p_tracked=traj.leader_p_tracked[idx], d_L=traj.d_L[idx, m], spacing=traj.spacing[idx, m], n_agents=traj.n_agents[idx, m],
        params=type(traj.params)(**{k: v[m] for k, v in vars(traj.params).items()}),
    )


def _summary_lines(run: Run) -> list[str]:
    from ..cli.summary import summary_line

    scaling = run.config.scaling is not None and run.config.scaling.enabled
    return [summary_line(m | {"seed": seed}, scaling=scaling) for seed, m in zip(run.seeds, run.metrics)]


def _table(columns: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    head = "".join(f"<th>{escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{escape(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<div class='ff-scroll'><table><tr>{head}</tr>{body}</table></div>"


def _meta_rows(run: Run) -> list[tuple[str, str]]:
    keys = ("flockform_version", "status", "seeds", "start_utc", "end_utc", "git_commit", "git_dirty", "argv")
    return [(k, " ".join(run.meta[k]) if k == "argv" and isinstance(run.meta.get(k), list) else _fmt(run.meta.get(k))) for k in keys if k in run.meta]


def _run_section(run: Run, index: int, max_frames: int, max_members: int) -> str:
    cfg = run.config
    parts = [f"<section id='run-{index}'><h2>{escape(run.path.name)}: {escape(cfg.name)}</h2>"]
    if cfg.description:
        parts.append(f"<p>{escape(cfg.description)}</p>")
    if not run.complete:
        parts.append("<p class='unavailable'>This run did not finish (meta.json does not say complete).</p>")
    parts.append("<pre class='ff-summary'>" + escape("\n".join(_summary_lines(run))) + "</pre>")
    traj = run.trajectory
    if traj.is_subset:
        parts.append(f"<p class='meta'>trajectory.nc holds {escape(traj.subset_note)} (simulation.record_agents): the metrics "
                     "come from every agent (metrics.json); the figures and the viewer show the recorded agents, except "
                     "spacing and rmse, which flockform run drew from every agent.</p>")
    columns, rows = comparison_rows([run])
    parts.append("<h3>Metrics</h3>" + _table(columns[2:], [r[2:] for r in rows]))
    shown = list(range(min(len(run.seeds), max_members)))
    if len(run.seeds) > len(shown):
        parts.append(f"<p class='meta'>Figures and viewers of the first {len(shown)} of {len(run.seeds)} seeds; "
                     "the table above has every seed.</p>")
    for b in shown:
        seed = run.seeds[b]
        parts.append(f"<h3>Seed {seed}</h3>")
        for name, data, note in _run_figures(run, b):
            caption = f"{escape(name)} (seed {seed}{'; ' + escape(note) if note else ''})"
            if data is None:
                parts.append(f"<p class='unavailable'>{caption}</p>")
            else:
                parts.append(f"<figure><img alt='{escape(name)} seed {seed}' src='data:image/png;base64,{data}'>"
                             f"<figcaption>{caption}</figcaption></figure>")
        pid = f"ff-run-{index}-{b}"
        payload = dumps_finite(run_viewer_payload(run, b, max_frames), separators=(",", ":")).replace("</", "<\\/")
        shows = f" ({escape(traj.subset_note)})" if traj.is_subset else ""
        parts.append(f"<h4>Viewer: {escape(cfg.name)}, seed {seed}{shows}</h4><div class='ff-viewer' data-payload='{pid}'></div>"
                     f"<script type='application/json' id='{pid}'>{payload}</script>")
    parts.append("<h3>Provenance</h3>" + _table(("key", "value"), _meta_rows(run)))
    parts.append(f"<details><summary>Configuration (config.toml)</summary><pre>{escape(config_to_toml(cfg))}</pre></details>")
    parts.append("</section>")
    return "".join(parts)


def render_run_report(runs: Sequence[Run], command: str = "", max_frames: int = 300, max_members: int = 4) -> str:
    """The report of one or several runs as one HTML string.

    Parameters
    ----------
    runs : sequence of Run
        Run directories read back with :func:`flockform.load_run`.
    command : str
        Command line shown in the header.
    max_frames : int
        Frames per viewer (evenly spaced, first and last kept).
    max_members : int
        Seeds per run that get figures and a viewer (the tables list every seed).
    """
    if not runs:
        raise InputError("at least one run is needed")
    n_members = sum(len(r.seeds) for r in runs)
    meta = {"flockform": __version__, "generated": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "runs": ", ".join(r.path.name for r in runs)}
    if command:
        meta["command"] = command
    meta_rows = "".join(f"<tr><th>{escape(k)}</th><td>{escape(v)}</td></tr>" for k, v in meta.items())
    parts = []
    if n_members > 1:
        columns, rows = comparison_rows(runs)
        partial = [r.path.name for r in runs if r.trajectory.is_subset]
        left_out = (f" Left out: {escape(', '.join(partial))}, whose trajectory.nc holds only some agents "
                    "(simulation.record_agents); their metrics are in the table.") if partial else ""
        links = "".join(f"<li><a href='#run-{i}'>{escape(r.path.name)}</a> ({escape(r.config.name)})</li>" for i, r in enumerate(runs))
        parts.append("<section id='comparison'><h2>Comparison</h2>" + _table(columns, rows)
                     + f"<figure><img alt='overlaid metrics' src='data:image/png;base64,{_overlay_figure(runs, max_members)}'>"
                     f"<figcaption>Every run (its first {max_members} seeds at most) on shared axes: leader-distance RMSE, "
                     "adjacent-distance RMSE (angular neighbours) and the smallest distance between two alive agents."
                     f"{left_out}</figcaption></figure>"
                     f"<ul>{links}</ul></section>")
    parts += [_run_section(r, i, max_frames, max_members) for i, r in enumerate(runs)]
    title = "flockform report: " + ", ".join(r.config.name for r in runs)
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        "<meta http-equiv='Content-Security-Policy' content=\"default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'\">"
        f"<title>{escape(title)}</title><style>{report_stylesheet()}</style></head><body>"
        f"<h1>{escape(title)}</h1><table class='meta'>{meta_rows}</table>{''.join(parts)}"
        f"<script>{viewer_script()}</script></body></html>"
    )


def write_run_report(run_dirs: Sequence[str | Path], out: str | Path, command: str = "", max_frames: int = 300, max_members: int = 4) -> RunReportSummary:
    """Read run directories and write their report to ``out`` (atomically).

    Parameters
    ----------
    run_dirs : sequence of str or Path
        Run directories written by ``flockform run``, at least one.
    out : str or Path
        The HTML file to write.
    command : str
        Command line recorded in the report.
    max_frames : int
        Frames per viewer at most (default 300).
    max_members : int
        Batch members per run shown in viewers at most (default 4).

    Raises
    ------
    FileNotFoundError, ValueError
        From :func:`flockform.load_run` for a missing or damaged run directory.
    """
    runs = [load_run(p) for p in run_dirs]
    html = render_run_report(runs, command=command, max_frames=max_frames, max_members=max_members)
    out = Path(out)
    atomic_write_bytes(out, html.encode("utf-8"))
    return RunReportSummary(out=out, runs=tuple(str(p) for p in run_dirs), members=sum(len(r.seeds) for r in runs))
