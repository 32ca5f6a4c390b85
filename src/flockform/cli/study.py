"""``flockform study formed``: settled rate per control law, N, integrator and leader speed."""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path

import typer

from ..io.atomic import atomic_write_text, ensure_dir
from ..law import law_names
from .app import BadInput, app

__all__ = ["study_app", "formed_command", "parse_seed_range"]

study_app = typer.Typer(help="Studies over many seeds (batched runs).", no_args_is_help=True)
app.add_typer(study_app, name="study")


def parse_seed_range(text: str) -> list[int]:
    """``"0:1000"`` (start inclusive, end exclusive) or ``"3,5,9"`` into a list of seeds >= 0.

    Parameters
    ----------
    text : str
        ``A:B`` (A included, B excluded) or a comma-separated list of seeds.
    """
    try:
        if ":" in text:
            lo, hi = (int(v) for v in text.split(":"))
            seeds = list(range(lo, hi))
        else:
            seeds = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise BadInput(f"--seeds must be START:END or a comma-separated list of integers >= 0; got {text!r}") from None
    if not seeds or min(seeds) < 0:
        raise BadInput(f"--seeds must name at least one seed, every seed >= 0; got {text!r}")
    return seeds


def _list(text: str, name: str, kind: type, allowed: tuple | None = None) -> list:
    try:
        values = [kind(v.strip()) for v in text.split(",") if v.strip()]
    except ValueError:
        raise BadInput(f"--{name} must be a comma-separated list of {kind.__name__}; got {text!r}") from None
    if not values:
        raise BadInput(f"--{name} must name at least one value; got {text!r}")
    if allowed is not None:
        bad = [v for v in values if v not in allowed]
        if bad:
            raise BadInput(f"--{name} must be among {', '.join(map(str, allowed))}; got {bad[0]!r}")
    return list(dict.fromkeys(values))


@study_app.command("formed")
def formed_command(
    ctx: typer.Context,
    n: str = typer.Option("8,10,12,31", "--n", help="numbers of agents, comma-separated, each >= 3"),
    seeds: str = typer.Option("0:1000", "--seeds", help="seeds START:END (END excluded) or a comma-separated list"),
    mode: str = typer.Option("paper,authors,robust", "--mode", help=f"control laws (model.law), comma-separated: {', '.join(law_names())}"),
    integrator: str = typer.Option("semi-implicit,euler", "--integrator", help="integrators, comma-separated: semi-implicit, euler"),
    leader_speed: str = typer.Option("0", "--leader-speed", help="leader speeds in m/s, comma-separated; a nonzero speed starts at 10 s"),
    t_final: float = typer.Option(30.0, "--t-final", help="simulated time per run in s, > 5 (the run must be settled at its end)"),
    failures: bool = typer.Option(False, "--failures/--no-failures", help="also run polygon-failures (N = 8, five failures) per law and integrator"),
    out: Path = typer.Option(Path("runs/study-formed"), "--out", help="output folder for formed.csv, formed.md, formed.png and study.json"),
    jobs: int = typer.Option(1, "--jobs", help="local processes running chunks of seeds at once, 1 to 64 (the numbers do not depend on it)"),
) -> None:
    """Settled rate (95 % Wilson CI), time to settle and closest pair per law, N, integrator and leader speed."""
    from .. import __version__
    from ..formed_study import STUDY_INTEGRATORS, CaseResult, case_config, plot_results, results_csv, results_markdown, run_case, run_failures_case
    from ..metrics.formation import SettleTolerances
    from ..plots.base import save_figure
    from .progress import DelayedProgress

    ns = _list(n, "n", int)
    if min(ns) < 3:
        raise BadInput(f"--n values must be >= 3; got {min(ns)}")
    seed_list = parse_seed_range(seeds)
    modes = _list(mode, "mode", str, law_names())
    integrators = _list(integrator, "integrator", str, STUDY_INTEGRATORS)
    speeds = _list(leader_speed, "leader-speed", float)
    if not 5.0 < t_final <= 1e4:
        raise BadInput(f"--t-final must be in (5, 10000] s; got {t_final}")
    if not 1 <= jobs <= 64:
        raise BadInput(f"--jobs must be in [1, 64]; got {jobs}")
    out = ensure_dir(out)
    tol = SettleTolerances()
    results: list[CaseResult] = []
    started = time.time()
    for m in modes:
        for integ in integrators:
            for v in speeds:
                for k in ns:
                    t0 = time.time()
                    cfg = case_config(m, k, integ, v, t_final)
                    with DelayedProgress(f"{m} N={k} {integ} v={v:g}", unit="seeds") as bar:
                        done = [0]

                        def tick(count: int) -> None:
                            done[0] += count
                            bar(done[0], len(seed_list))

                        tts, closest, nan = run_case(cfg, seed_list, tol, progress=tick, jobs=jobs)
                    case = dict(mode=m, n=k, integrator=integ, leader_speed=v, t_final=t_final)
                    r = CaseResult.from_runs(case, tts, closest, nan)
                    results.append(r)
                    typer.echo(f"{m:>7} N={k:<5} {integ:<13} v={v:<4g} settled {r.settled}/{r.seeds} "
                               f"({100 * r.ci_low:.2f}–{100 * r.ci_high:.2f} %) closest {r.min_closest_pair_ratio:.2f} d "
                               f"[{time.time() - t0:.1f} s]", err=True)
    fail_rows = []
    if failures:
        for m in modes:
            for integ in integrators:
                t0 = time.time()
                fail_rows.append(run_failures_case(m, seed_list, tol, integrator=integ))
                f = fail_rows[-1]
                typer.echo(f"{m:>7} {integ:<13} polygon-failures: every phase settled {f['all_phases_settled']}/{f['seeds']} [{time.time() - t0:.1f} s]", err=True)
    atomic_write_text(out / "formed.csv", results_csv(results))
    atomic_write_text(out / "formed.md", results_markdown(results, fail_rows))
    save_figure(plot_results(results), out / "formed", ("png",))
    meta = {
        "command": " ".join((ctx.obj or {}).get("argv", [])) or None,
        "version": __version__,
        "n": ns, "seeds": [seed_list[0], seed_list[-1] + 1] if seed_list == list(range(seed_list[0], seed_list[-1] + 1)) else seed_list,
        "modes": modes, "integrators": integrators, "leader_speeds": speeds, "t_final": t_final, "dt": 0.1,
        "tolerances": asdict(tol),
        "failures": fail_rows,
        "jobs": jobs,
        "wall_s": round(time.time() - started, 1),
    }
    atomic_write_text(out / "study.json", json.dumps(meta, indent=2) + "\n")
    typer.echo(results_markdown(results, fail_rows))
