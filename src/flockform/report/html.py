"""The self-contained HTML report: figures as base64 PNG, tables, claims, viewers.

The page loads nothing from the network: styles and the player script are
inlined, images are data URIs and trajectory data sits in
``<script type="application/json">`` blocks.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass
from html import escape
from typing import Any, Sequence

from ..io.rundir import dumps_finite
from .model import Claim, Experiment, ExperimentResult, Table
from .viewer import report_stylesheet, viewer_script
from ..errors import InputError

__all__ = ["ExperimentOutcome", "render_report"]


@dataclass(frozen=True)
class ExperimentOutcome:
    """One experiment as it ended in this build.

    Attributes
    ----------
    experiment : Experiment
    status : {"ok", "unavailable", "error", "pending"}
        ``"pending"``: not run yet (a partial report, written while the run goes on).
    result : ExperimentResult or None
        Set when ``status == "ok"``.
    reason : str
        Why it is unavailable, or the error message.
    seconds : float
        Wall time of the run.
    law : str or None
        ``model.law`` the experiment ran with (``None``: each scenario's own).
    laws : tuple of ExperimentOutcome
        The same experiment run under the other laws, shown beside this one.
    """

    experiment: Experiment
    status: str
    result: ExperimentResult | None = None
    reason: str = ""
    seconds: float = 0.0
    law: str | None = None
    laws: tuple["ExperimentOutcome", ...] = ()

    def __post_init__(self) -> None:
        if self.status not in ("ok", "unavailable", "error", "pending"):
            raise InputError(f"status must be 'ok', 'unavailable', 'error' or 'pending'; got {self.status!r}")


def _table(table: Table) -> str:
    head = "".join(f"<th>{escape(c)}</th>" for c in table.columns)
    body = "".join("<tr>" + "".join(f"<td>{escape(c)}</td>" for c in row) + "</tr>" for row in table.rows)
    note = f"<p class='meta'>{escape(table.note)}</p>" if table.note else ""
    return f"<h4>{escape(table.title)}</h4><table><tr>{head}</tr>{body}</table>{note}"


def _law_cells(claim: Claim, index: int, other: "ExperimentOutcome") -> str:
    """Ours and held/not held of the same claim under another law (matched by text, else by position)."""
    if other.status != "ok" or other.result is None:
        return f"<td colspan='2' class='meta'>{escape(other.status)}: {escape(other.reason)}</td>"
    same = [c for c in other.result.claims if c.text == claim.text]
    match = same[0] if same else (other.result.claims[index] if index < len(other.result.claims) else None)
    if match is None:
        return "<td colspan='2' class='meta'>no such claim</td>"
    word, cls = ("held", "held") if match.held else ("not held", "not-held")
    return f"<td>{escape(match.ours)}</td><td class='{cls}'>{word}</td>"


def _law_claims(out: "ExperimentOutcome") -> str:
    claims = out.result.claims
    heads = "".join(f"<th>Ours ({escape(str(o.law))} law)</th><th>Result ({escape(str(o.law))})</th>" for o in (out, *out.laws))
    rows = "".join(
        f"<tr><td>{escape(c.text)}</td><td>{escape(c.paper)}</td><td>{escape(c.ours)}</td>"
        f"<td class='{'held' if c.held else 'not-held'}'>{'held' if c.held else 'not held'}</td>"
        + "".join(_law_cells(c, i, o) for o in out.laws)
        + f"<td class='meta'>{escape(c.criterion)}</td></tr>"
        for i, c in enumerate(claims)
    )
    return f"<h4>Claims, per law (model.law)</h4><table class='claims'><tr><th>Claim of the paper</th><th>Paper</th>{heads}<th>Criterion</th></tr>{rows}</table>"


def _claims(claims: Sequence[Claim]) -> str:
    rows = "".join(
        f"<tr><td>{escape(c.text)}</td><td>{escape(c.paper)}</td><td>{escape(c.ours)}</td>"
        f"<td class='{'held' if c.held else 'not-held'}'>{'held' if c.held else 'not held'}</td>"
        f"<td class='meta'>{escape(c.criterion)}</td></tr>"
        for c in claims
    )
    return ("<h4>Claims</h4><table class='claims'><tr><th>Claim of the paper</th><th>Paper</th><th>Ours</th>"
            f"<th>Result</th><th>Criterion</th></tr>{rows}</table>")


def _doc_ref(doc: str, docs_url: str | None) -> str:
    """Where the flockform docs explain a reading: a link under ``docs_url``, else a plain citation.

    A shared report has no checkout beside it, so a relative path would not resolve;
    without a published docs URL the reading's text in the page is all there is, and
    the page names the docs section in words.
    """
    page, _, anchor = doc.removeprefix("docs/").partition("#")
    label = f"flockform docs, {page}" + (f" § {anchor}" if anchor else "")
    if docs_url is None:
        return f"<span class='meta'>({escape(label)})</span>"
    return f"<a href='{escape(docs_url.rstrip('/') + '/' + doc.removeprefix('docs/'))}'>{escape(label)}</a>"


def _section(out: ExperimentOutcome, index: int, docs_url: str | None) -> str:
    exp = out.experiment
    parts = [f"<section id='{escape(exp.name)}'><h2>{escape(exp.paper_ref)}: {escape(exp.title)}</h2>"]
    if out.status == "unavailable":
        parts.append(f"<p class='unavailable'>Not available in this build: {escape(out.reason)}.</p></section>")
        return "".join(parts)
    if out.status == "error":
        parts.append(f"<p class='unavailable'>This experiment failed: {escape(out.reason)}</p></section>")
        return "".join(parts)
    if out.status == "pending":
        parts.append("<p class='unavailable'>Not run yet: this report is partial and is rewritten after each experiment.</p></section>")
        return "".join(parts)
    res = out.result
    assert res is not None
    ran = "".join(f"; {x.law} law {x.seconds:.1f} s" for x in out.laws)
    law = f" ({out.law} law{ran}; figures and tables from the {out.law} law)" if out.laws else ""
    parts.append(f"<p class='meta'>ran in {out.seconds:.1f} s{law}</p>")
    for fig in res.figures:
        data = base64.b64encode(fig.png).decode("ascii")
        parts.append(f"<figure><img alt='{escape(fig.name)}' src='data:image/png;base64,{data}'>"
                     f"<figcaption>{escape(fig.caption)} (file figures/{escape(exp.name)}/{escape(fig.name)}.png)</figcaption></figure>")
    parts.extend(_table(t) for t in res.tables)
    if res.claims:
        parts.append(_law_claims(out) if out.laws else _claims(res.claims))
    if res.readings:
        items = "".join(f"<li>{escape(r.text)} {_doc_ref(r.doc, docs_url)}</li>" for r in res.readings)
        parts.append(f"<h4>Readings of the paper</h4><ul>{items}</ul>")
    for k, v in enumerate(res.viewers):
        pid = f"ff-data-{index}-{k}"
        payload = dumps_finite(v.payload, separators=(",", ":")).replace("</", "<\\/")
        parts.append(f"<h4>Viewer: {escape(v.title)}</h4><div class='ff-viewer' data-payload='{pid}'></div>"
                     f"<script type='application/json' id='{pid}'>{payload}</script>")
    parts.append("</section>")
    return "".join(parts)


def _status(o: ExperimentOutcome) -> str:
    if o.status == "ok" and o.result is not None:
        return f"{sum(c.held for c in o.result.claims)} of {len(o.result.claims)} claims held"
    return "not available in this build" if o.status == "unavailable" else "failed"


def _summary(outcomes: Sequence[ExperimentOutcome]) -> str:
    rows = []
    for o in outcomes:
        status = _status(o)
        if o.laws:
            status = "; ".join(f"{x.law} law: {_status(x)}" for x in (o, *o.laws))
        rows.append(f"<tr><td><a href='#{escape(o.experiment.name)}'>{escape(o.experiment.paper_ref)}</a></td>"
                    f"<td>{escape(o.experiment.title)}</td><td>{escape(status)}</td><td>{o.seconds + sum(x.seconds for x in o.laws):.1f}</td></tr>")
    return ("<table><tr><th>Paper</th><th>Experiment</th><th>Outcome</th><th>Time [s]</th></tr>" + "".join(rows) + "</table>")


def _meta_value(v: Any) -> str:
    """A header value as text: a dict as ``key = value`` pairs (the budget), not as a Python dict."""
    if isinstance(v, dict):
        return "; ".join(f"{k} = {'(each scenario’s own)' if x is None else ', '.join(map(str, x)) if isinstance(x, (list, tuple)) else x}" for k, x in v.items())
    return str(v)


def render_report(outcomes: Sequence[ExperimentOutcome], meta: dict[str, Any], docs_url: str | None = None) -> str:
    """The whole report as one HTML string.

    Parameters
    ----------
    outcomes : sequence of ExperimentOutcome
        In report order.
    meta : dict
        Shown in the header: at least ``version``, ``mode``, ``command``, ``started``,
        ``total_seconds``; any further keys are listed too.
    docs_url : str, optional
        Absolute URL of the published flockform docs (the folder holding ``report.md``);
        each reading then links to its section there. ``None`` (the default) names the
        section in words and links nothing: the reading's text is in the page.
    """
    meta_rows = "".join(f"<tr><th>{escape(str(k))}</th><td>{escape(_meta_value(v))}</td></tr>" for k, v in meta.items())
    body = "".join(_section(o, i, docs_url) for i, o in enumerate(outcomes))
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<meta http-equiv='Content-Security-Policy' content=\"default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'\">"
        "<title>flockform: reproduction of Seyed Sajadi &amp; Atrianfar</title>"
        f"<style>{report_stylesheet()}</style></head><body>"
        "<h1>Reproduction report: dynamic circular formation with obstacle avoidance and size scaling (a flocking approach)</h1>"
        "<p>Every experiment of the paper, re-run with flockform and set beside the paper's numbers. "
        "A claim is <span class='held'>held</span> when our measurement meets the stated criterion, else "
        "<span class='not-held'>not held</span>.</p>"
        f"<table class='meta'>{meta_rows}</table><h2>Summary</h2>{_summary(outcomes)}{body}"
        f"<script>{viewer_script()}</script></body></html>"
    )
