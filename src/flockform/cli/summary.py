"""The one-line summary that ``flockform run`` prints per seed.

The line leads with the formation's state in words that cannot contradict each
other, then each feature's headline metric, then the common numbers::

    seed 1: formed since 9.2 s; settled since 14.0 s; final_alive=3 leader_err=... min_dist=...
    seed 52: rings complete (planned counts) since 93.0 s; ring shape not formed at the end (...); ...
    seed 3: not formed at the end (first formed at 55.1 s, then lost); min clearance 0.52; ...

*Formed* is judged at the final frame and *first formed* is the first frame
that was; the line says "then lost" when the two differ, instead of printing a
false ``formed`` beside a time to form. Ring runs lead with ``rings_complete``
(every ring holds its planned count) and then the ring-aware shape test.
"""

from __future__ import annotations

from typing import Any

__all__ = ["summary_line"]


def _seconds(x: float | None) -> str:
    return f"{x:.1f} s"


def _formed_words(m: dict[str, Any], what: str = "") -> str:
    """``formed`` (at the final frame) and ``time_to_form_s`` (first frame formed) in one phrase."""
    first = m.get("time_to_form_s")
    if m.get("formed"):
        text = "formed" if first is None else f"formed (first at {_seconds(first)})"
    elif first is None:
        text = "never formed"
    else:
        text = f"not formed at the end (first formed at {_seconds(first)}, then lost)"
    return f"{what} {text}" if what else text


def _settled_words(m: dict[str, Any]) -> str | None:
    if "settled" not in m:
        return None
    if m["settled"]:
        since = m.get("time_to_settle_s")
        return "settled" if since is None else f"settled since {_seconds(since)}"
    return "not settled at the end"


def _rings_words(m: dict[str, Any]) -> str:
    if m.get("rings_complete"):
        since = m.get("time_rings_complete_s")
        return "rings complete" if since is None else f"rings complete (planned counts) since {_seconds(since)}"
    counts, planned = m.get("final_ring_counts"), m.get("planned_ring_counts")
    detail = f" (agents per ring {counts}, planned {planned})" if counts is not None and planned is not None else ""
    return "rings not complete" + detail


def _scaling_words(events: list[dict]) -> str:
    if not events:
        return "no scaling events"
    kinds = ", ".join(f"{e['kind']} at {_seconds(e['time_s'])}" for e in events[:4])
    more = f", … ({len(events)} in all)" if len(events) > 4 else ""
    return f"{len(events)} scaling event{'s' if len(events) > 1 else ''} ({kinds}{more})"


def summary_line(m: dict[str, Any], scaling: bool = False) -> str:
    """One line of text for one seed's metrics (a member of ``metrics.json``).

    Parameters
    ----------
    m : dict
        The seed's metrics: the keys of :func:`flockform.metrics.summarize`, ``seed``,
        and any feature keys (``rings_complete``, ``min_obstacle_clearance``,
        ``scaling_events``, ``settled``).
    scaling : bool
        Whether the run had the size-scaling supervisor (its events are then listed,
        even when there were none).

    Returns
    -------
    str
    """
    words = [_rings_words(m), _formed_words(m, "ring shape")] if "rings_complete" in m else [_formed_words(m)]
    if m.get("status", "ok") == "diverged":
        words.insert(0, f"DIVERGED at t = {m['diverged_at_s']:g} s (agent {m['diverged_agent']})")
    settled = _settled_words(m)
    if settled is not None:
        words.append(settled)
    if m.get("final_plane_max_error") is not None:
        words.append(f"plane offset {m['final_plane_max_error']:.2g} d_L")
    if m.get("min_obstacle_clearance") is not None:
        words.append(f"min clearance {m['min_obstacle_clearance']:.3g}")
    if scaling:
        words.append(_scaling_words(m.get("scaling_events") or []))
    numbers = (
        f"final_alive={m['final_alive']} leader_err={m['final_leader_distance_max_error']:.3g} "
        f"spacing_err={m['final_spacing_max_error']:.3g} fitness_eq15={m['fitness_eq15']:.4g} "
        f"min_dist={m['min_inter_agent_distance']:.3g}"
    )
    return f"seed {m['seed']}: " + "; ".join(words) + f"; {numbers}"
