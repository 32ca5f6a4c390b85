"""``flockform study formed``: how often each control law forms a settled formation.

One *case* is a control law (``model.law``), a number of agents N, an
integrator and a leader speed. Its configuration is what a user gets from a
minimal scenario file that names only that law and N (:func:`case_config`):
the law's own defaults, N(0, 10²) starts, d_L = 5, dt = 0.1 s. Every seed of a
case is one batch member of one compiled run (:func:`flockform.engine.fused.simulate_fused`),
so a 1000-seed case takes seconds.

Per case the study reports the settled rate with its 95 % Wilson interval
(:func:`wilson_interval`), the median and 90th percentile of
``time_to_settle_s`` (:func:`flockform.metrics.formation.time_to_settle`), the closest
pair after 5 s relative to d (tracked at every step, not only at frames) and
the number of runs with a non-finite state. :func:`run_failures_case` measures
the polygon-failures experiment (eight agents, five failures) under a law: the
share of seeds in which every phase settles.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import asdict, dataclass, replace
from typing import Callable, Sequence

import numpy as np

from .scenario.config import ScenarioConfig, apply_overrides, parse_config
from .formation import Formation
from .geometry import polygon_spacing
from .metrics.formation import SettleTolerances, min_inter_agent_distance, time_to_settle
from .params import BatchParams
from .errors import InputError

__all__ = [
    "STUDY_INTEGRATORS",
    "CaseResult",
    "wilson_interval",
    "case_config",
    "run_case",
    "failures_config",
    "run_failures_case",
    "results_csv",
    "results_markdown",
    "plot_results",
]

STUDY_INTEGRATORS: tuple[str, ...] = ("semi-implicit", "euler")

#: Time after which the closest pair is checked (the issue's safety target).
SAFETY_AFTER_S = 5.0

#: The leader starts moving at this time in the moving-leader cases.
LEADER_START_S = 10.0


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial rate ``successes / n``.

    ``(p̂ + z²/2n ∓ z sqrt(p̂(1 − p̂)/n + z²/4n²)) / (1 + z²/n)``.

    Parameters
    ----------
    successes, n : int
        ``0 <= successes <= n``, ``n >= 1``.
    z : float
        Normal quantile (1.96 for 95 %).

    Returns
    -------
    (float, float)
        Lower and upper bound, within [0, 1].
    """
    if n < 1 or not 0 <= successes <= n:
        raise InputError(f"need 0 <= successes <= n and n >= 1; got {successes}, {n}")
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    # round-off can put a bound a hair past p̂ at p̂ = 0 or 1; the interval always holds p̂
    return min(lo, p), max(hi, p)


@dataclass(frozen=True)
class CaseResult:
    """Outcome of one study case over its seeds.

    Attributes
    ----------
    mode, n, integrator, leader_speed, t_final : the case
    seeds : int
        Number of seeds.
    settled : int
        Seeds settled at the end of the run (:func:`flockform.metrics.formation.settled_mask`).
    rate, ci_low, ci_high : float
        ``settled / seeds`` and its 95 % Wilson interval.
    median_time_to_settle_s, p90_time_to_settle_s : float or None
        Over the settled seeds.
    min_closest_pair_ratio : float
        Smallest distance between two agents at any step after 5 s, over all
        seeds, divided by the eq. 8 spacing d.
    unsafe : int
        Seeds whose closest pair after 5 s is below 0.5 d.
    nan_runs : int
        Seeds with a non-finite position or velocity.
    """

    mode: str
    n: int
    integrator: str
    leader_speed: float
    t_final: float
    seeds: int
    settled: int
    rate: float
    ci_low: float
    ci_high: float
    median_time_to_settle_s: float | None
    p90_time_to_settle_s: float | None
    min_closest_pair_ratio: float
    unsafe: int
    nan_runs: int

    @classmethod
    def from_runs(cls, case: dict, tts: np.ndarray, closest_ratio: np.ndarray, nan: np.ndarray) -> "CaseResult":
        """Aggregate per-seed outcomes (``tts`` NaN where not settled), each of shape (S,)."""
        ok = np.isfinite(tts)
        k, s = int(ok.sum()), int(tts.shape[0])
        lo, hi = wilson_interval(k, s)
        times = tts[ok]
        ratio = np.where(np.isfinite(closest_ratio), closest_ratio, 0.0)
        return cls(
            **case,
            seeds=s,
            settled=k,
            rate=k / s,
            ci_low=lo,
            ci_high=hi,
            median_time_to_settle_s=float(np.median(times)) if k else None,
            p90_time_to_settle_s=float(np.percentile(times, 90)) if k else None,
            min_closest_pair_ratio=float(ratio.min()),
            unsafe=int((ratio < 0.5).sum()),
            nan_runs=int(nan.sum()),
        )


def case_config(
    mode: str,
    n: int,
    integrator: str = "semi-implicit",
    leader_speed: float = 0.0,
    t_final: float = 30.0,
    record_every: int = 5,
    overrides: dict | None = None,
) -> ScenarioConfig:
    """The configuration of one study case: a minimal scenario naming only ``mode`` and ``n``.

    A stationary leader at the origin, or one that moves along x at
    ``leader_speed`` from 10 s; dt = 0.1 s; frames every ``record_every``
    steps. ``overrides`` (dotted keys, e.g. ``{"gains.c2_gamma": 1.0}``) are
    set in the raw table before validation, so the law's bundle fills only
    the keys they leave open (``scripts/robust_leads.py`` measures variants
    this way).

    Parameters
    ----------
    mode : str
        ``model.law`` of the case (a name of :data:`flockform.law.LAWS`).
    n : int
        Number of agents, >= 3.
    integrator : str
        ``simulation.integrator`` (default ``semi-implicit``).
    leader_speed : float
        Leader speed along x from 10 s, m/s (default 0: stationary).
    t_final : float
        Run length, s, > 0 (default 30).
    record_every : int
        Keep every k-th step (default 5).
    overrides : dict, optional
        Dotted keys set in the raw table before validation.

    Raises
    ------
    ConfigError
        An unknown law, N < 3, a bad integrator or a non-positive ``t_final``.
    """
    leader: dict = {"kind": "stationary", "origin": [0.0, 0.0]}
    if leader_speed:
        leader = {"kind": "stationary-then-constant", "origin": [0.0, 0.0], "velocity": [float(leader_speed), 0.0], "t0": LEADER_START_S}
    data = {
        "name": f"study-formed-{mode}-n{n}",
        "model": {"law": mode},
        "agents": {"n": int(n)},
        "simulation": {"t_final": float(t_final), "dt": 0.1, "integrator": integrator, "record_every": int(record_every)},
        "leader": leader,
    }
    return parse_config(apply_overrides(data, overrides or {}), source="study formed")


def _chunks(seeds: Sequence[int], n: int, frames: int, budget_bytes: float = 1.5e8) -> list[Sequence[int]]:
    per_seed = max(1, frames * n * 2 * 2 * 8)
    size = max(1, int(budget_bytes // per_seed))
    return [seeds[i : i + size] for i in range(0, len(seeds), size)]


def _run_chunk(cfg: ScenarioConfig, chunk: Sequence[int], tol: SettleTolerances, threads: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`run_case` of one chunk of seeds (one fused batch), optionally on ``threads`` numba threads."""
    from .engine.fused import simulate_fused  # numba's import is slow
    from .scenario.runner import build_leader, initial_state

    if threads is not None:
        import numba

        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    sim = cfg.simulation
    n = cfg.agents.n
    d = float(polygon_spacing(n, cfg.shape.d_L))
    B = len(chunk)
    state = initial_state(cfg, list(chunk))
    params = BatchParams.from_params(cfg.controller_params, batch=B)
    closest = np.empty(B)
    traj = simulate_fused(
        state,
        params,
        build_leader(cfg.leader),
        t_final=sim.t_final,
        dt=sim.dt,
        integrator=sim.integrator,
        formation=Formation.uniform(B, cfg.shape.d_L, n),
        record_every=sim.record_every,
        law=cfg.model.options,
        closest_pair_after=SAFETY_AFTER_S,
        closest_pair_out=closest,
    )
    finite = np.isfinite(traj.q).all(axis=(0, 2, 3)) & np.isfinite(traj.p).all(axis=(0, 2, 3))
    return np.where(finite, time_to_settle(traj, tol), np.nan), np.where(finite, closest / d, np.nan), ~finite


def run_case(
    cfg: ScenarioConfig, seeds: Sequence[int], tol: SettleTolerances = SettleTolerances(), progress: Callable[[int], None] | None = None, jobs: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Simulate one case for every seed with the fused kernel; per-seed outcomes.

    The seeds run in chunks (one fused batch each, its frames within about
    150 MB). Every batch member is integrated on its own, so a seed's outcome
    does not depend on the chunk it runs in, nor on ``jobs``.

    Parameters
    ----------
    cfg : ScenarioConfig
        A single-circle configuration without failures (e.g. :func:`case_config`).
    seeds : sequence of int
    tol : SettleTolerances
    progress : callable, optional
        ``progress(k)`` after each chunk of ``k`` seeds.
    jobs : int
        Chunks run at once in local processes (joblib), each on
        ``cpus // jobs`` numba threads; 1 (default) runs them here, one after
        another. Each chunk already spreads its members over the threads, so
        ``jobs > 1`` pays mainly where chunks are few or uneven.

    Returns
    -------
    time_to_settle : ndarray, shape (S,)
        NaN where the run is not settled at its end.
    closest_pair_ratio : ndarray, shape (S,)
        Closest pair at any step after 5 s, divided by the eq. 8 spacing.
    nan : ndarray of bool, shape (S,)
        A non-finite position or velocity at some frame.
    """
    sim = cfg.simulation
    frames = int(round(sim.t_final / sim.dt)) // sim.record_every + 2
    chunks = _chunks(list(seeds), cfg.agents.n, frames)
    if jobs == 1 or len(chunks) == 1:
        parts = []
        for chunk in chunks:
            parts.append(_run_chunk(cfg, chunk, tol))
            if progress is not None:
                progress(len(chunk))
    else:
        from joblib import Parallel, delayed

        threads = max(1, (os.cpu_count() or 1) // max(1, jobs))
        parts = []
        for chunk, part in zip(chunks, Parallel(n_jobs=jobs, return_as="generator")(delayed(_run_chunk)(cfg, c, tol, threads) for c in chunks)):
            parts.append(part)
            if progress is not None:
                progress(len(chunk))
    return tuple(np.concatenate([part[k] for part in parts]) for k in range(3))


def failures_config(mode: str, record_every: int = 5, integrator: str = "semi-implicit") -> ScenarioConfig:
    """The polygon-failures experiment (Sec. III-B) under ``mode`` with that law's own gains.

    Eight agents, five failures at random times in [25, 100] s at least 12 s
    apart, detected at once, leader stationary for 20 s then 0.5 m/s along x,
    T = 120 s, dt = 0.1 s. Only ``model.law`` and the integrator differ
    from a minimal file: the gains are the law's defaults.

    Parameters
    ----------
    mode : str
        ``model.law`` of the run.
    record_every : int
        Keep every k-th step (default 5).
    integrator : str
        ``simulation.integrator``, one of :data:`STUDY_INTEGRATORS` (default ``"semi-implicit"``).
    """
    data = {
        "name": f"study-formed-failures-{mode}",
        "model": {"law": mode},
        "agents": {"n": 8},
        "simulation": {"t_final": 120.0, "dt": 0.1, "integrator": integrator, "record_every": int(record_every), "backend": "numba"},
        "leader": {"kind": "stationary-then-constant", "origin": [0.0, 0.0], "velocity": [0.5, 0.0], "t0": 20.0},
        "failures": {"count": 5, "window": [25.0, 100.0], "min_separation": 12.0, "detection_delay": 0.0, "mode": "removed"},
    }
    return parse_config(data, source="study formed")


def run_failures_case(
    mode: str, seeds: Sequence[int], tol: SettleTolerances = SettleTolerances(), chunk: int = 500, integrator: str = "semi-implicit"
) -> dict:
    """Share of seeds in which every phase of polygon-failures settles, under ``mode``.

    Runs the reference engine (failures need the supervisor) on chunks of
    seeds. The closest pair after 5 s is taken over the recorded frames
    (every 0.5 s), since the engine records frames only.

    Parameters
    ----------
    mode : str
        ``model.law`` of the run.
    seeds : sequence of int
        The seeds, one batch member each.
    tol : SettleTolerances, optional
        Tolerances of the settled metric (default: :class:`~flockform.metrics.formation.SettleTolerances` ()).
    chunk : int
        Seeds per batched run (default 500).
    integrator : str
        ``simulation.integrator``, one of :data:`STUDY_INTEGRATORS` (default ``"semi-implicit"``).

    Returns
    -------
    dict
        ``mode``, ``integrator``, ``seeds``, ``all_phases_settled``, ``rate``, ``ci_low``,
        ``ci_high``, ``min_closest_pair_ratio`` (relative to the d in force),
        ``nan_runs``.
    """
    from .scenario.runner import reformation_report, run_scenario

    cfg = failures_config(mode, integrator=integrator)
    ok = 0
    worst = np.inf
    nan_runs = 0
    seeds = list(seeds)
    for i in range(0, len(seeds), chunk):
        res = run_scenario(cfg, seeds=seeds[i : i + chunk])
        traj = res.trajectory
        finite = np.isfinite(traj.q).all(axis=(0, 2, 3))
        nan_runs += int((~finite).sum())
        for b in range(traj.batch_size):
            ok += bool(finite[b]) and all(p["settled"] for p in reformation_report(traj, b, tol))
        late = traj.t >= SAFETY_AFTER_S - 1e-9
        late_traj = replace(traj, t=traj.t[late], q=traj.q[late], p=traj.p[late], alive=traj.alive[late])
        ratio = min_inter_agent_distance(late_traj) / traj.spacing[late].min(axis=0)
        worst = min(worst, float(np.nanmin(ratio)))
    lo, hi = wilson_interval(ok, len(seeds))
    return {"mode": mode, "integrator": integrator, "seeds": len(seeds), "all_phases_settled": ok, "rate": ok / len(seeds), "ci_low": lo, "ci_high": hi,
            "min_closest_pair_ratio": worst, "nan_runs": nan_runs}


_COLUMNS = tuple(CaseResult.__dataclass_fields__)


def results_csv(results: Sequence[CaseResult]) -> str:
    """The results as CSV text, one row per case, columns in :class:`CaseResult` order.

    Parameters
    ----------
    results : sequence of CaseResult
        One entry per study case.
    """
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in results:
        w.writerow({k: ("" if v is None else v) for k, v in asdict(r).items()})
    return buf.getvalue()


def _fmt_time(v: float | None) -> str:
    return "—" if v is None else f"{v:.1f}"


def results_markdown(results: Sequence[CaseResult], failures: Sequence[dict] = ()) -> str:
    """The results as a markdown table (and the failures table when given).

    Parameters
    ----------
    results : sequence of CaseResult
        One entry per study case.
    failures : sequence of dict, optional
        Outcomes of :func:`run_failures_case`; default none (no failures table).
    """
    head = ("| law | N | integrator | leader speed (m/s) | settled | rate (95 % CI) | median / p90 time to settle (s) "
            "| closest pair after 5 s (× d) | runs < 0.5 d | NaN runs |")
    lines = [head, "|" + "---|" * 10]
    for r in results:
        lines.append(
            f"| {r.mode} | {r.n} | {r.integrator} | {r.leader_speed:g} | {r.settled}/{r.seeds} | "
            f"{100 * r.rate:.2f} % ({100 * r.ci_low:.2f}–{100 * r.ci_high:.2f}) | "
            f"{_fmt_time(r.median_time_to_settle_s)} / {_fmt_time(r.p90_time_to_settle_s)} | {r.min_closest_pair_ratio:.2f} | {r.unsafe} | {r.nan_runs} |"
        )
    if failures:
        lines += ["", "| law | integrator | polygon-failures: every phase settled | rate (95 % CI) | closest pair after 5 s (× d, frames) | NaN runs |",
                  "|---|---|---|---|---|---|"]
        for f in failures:
            lines.append(f"| {f['mode']} | {f['integrator']} | {f['all_phases_settled']}/{f['seeds']} | {100 * f['rate']:.2f} % "
                         f"({100 * f['ci_low']:.2f}–{100 * f['ci_high']:.2f}) | {f['min_closest_pair_ratio']:.2f} | {f['nan_runs']} |")
    return "\n".join(lines) + "\n"


def plot_results(results: Sequence[CaseResult]):
    """Settled rate against N with 95 % Wilson intervals, and median time to settle, per case family.

    Parameters
    ----------
    results : sequence of CaseResult
        One entry per study case.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels; one line per (law, integrator, leader speed).
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.2), constrained_layout=True)
    ax_rate, ax_time = fig.subplots(1, 2)
    families: dict[tuple, list[CaseResult]] = {}
    for r in results:
        families.setdefault((r.mode, r.integrator, r.leader_speed), []).append(r)
    for (mode, integ, speed), rows in families.items():
        rows = sorted(rows, key=lambda r: r.n)
        ns = [r.n for r in rows]
        label = f"{mode}, {integ}" + (f", leader {speed:g} m/s" if speed else "")
        rate = np.array([r.rate for r in rows]) * 100
        err = np.clip(np.array([[r.rate - r.ci_low for r in rows], [r.ci_high - r.rate for r in rows]]), 0.0, None) * 100
        line = ax_rate.errorbar(ns, rate, yerr=err, marker="o", capsize=3, label=label)
        med = [np.nan if r.median_time_to_settle_s is None else r.median_time_to_settle_s for r in rows]
        ax_time.plot(ns, med, marker="o", color=line[0].get_color(), label=label)
    ax_rate.set_xscale("log")
    ax_time.set_xscale("log")
    ax_rate.set_xlabel("N (agents)")
    ax_time.set_xlabel("N (agents)")
    ax_rate.set_ylabel("settled within T [%] (95 % Wilson CI)")
    ax_time.set_ylabel("median time to settle [s]")
    ax_rate.set_ylim(-2, 102)
    ax_rate.grid(alpha=0.3)
    ax_time.grid(alpha=0.3)
    ax_rate.legend(fontsize=7)
    return fig
