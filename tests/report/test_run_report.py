"""``flockform report`` and ``flockform run --report``: the page of any run directories."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser

import numpy as np
import pytest

from flockform import load_run
from flockform.cli import main
from flockform.report.run_report import comparison_rows, run_viewer_payload


class _Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.urls: list[tuple[str, str]] = []
        self.tags: list[str] = []
        self.ids: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        for k, v in attrs:
            if k in ("src", "href"):
                self.urls.append((tag, v or ""))
            if k == "id":
                self.ids.append(v or "")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    poly, corr = root / "poly", root / "corr"
    assert main(["run", "polygon-failures", "--out", str(poly), "--seeds", "1:3", "--no-figures", "--set", "simulation.t_final=12"]) == 0
    assert main(["run", "obstacles-corridor", "--out", str(corr), "--no-figures", "--set", "simulation.t_final=12", "--report"]) == 0
    assert main(["report", str(poly), str(corr), "--out", str(root / "both.html")]) == 0
    return root, poly, corr


def test_run_report_is_one_self_contained_page(runs):
    root, _, corr = runs
    for html_path in (root / "both.html", corr / "report.html"):
        html = html_path.read_text(encoding="utf-8")
        page = _Page()
        page.feed(html)
        imgs = [u for t, u in page.urls if t == "img"]
        assert imgs and all(u.startswith("data:image/png;base64,") for u in imgs)
        assert all(u.startswith("#") for t, u in page.urls if t == "a")
        assert "link" not in page.tags and "iframe" not in page.tags and "default-src 'none'" in html
        assert "window.flockformViewers" in html and "ff-viewer" in html


def test_run_report_is_recorded_in_meta(runs):
    _, _, corr = runs
    assert "report.html" in json.loads((corr / "meta.json").read_text())["files"]


def test_comparison_has_one_row_per_run_and_seed_with_the_metrics_of_metrics_json(runs):
    root, poly, corr = runs
    html = (root / "both.html").read_text(encoding="utf-8")
    assert "<h2>Comparison</h2>" in html
    loaded = [load_run(poly), load_run(corr)]
    columns, rows = comparison_rows(loaded)
    assert [(r[0], r[2]) for r in rows] == [("poly", "1"), ("poly", "2"), ("corr", "0")]
    clearance = columns.index("min clearance")
    assert rows[0][clearance] == "–"  # the polygon run has no obstacles
    m = json.loads((corr / "metrics.json").read_text())
    assert rows[2][clearance] == f"{m['min_obstacle_clearance']:.4g}"
    assert rows[2][columns.index("formed (end)")] == ("yes" if m["formed"] else "no")
    # every member's viewer: two seeds of the polygon run and the corridor run
    assert len(re.findall(r"class='ff-viewer'", html)) == 3


def test_single_run_page_has_no_comparison_but_its_config_and_figures(runs):
    _, _, corr = runs
    html = (corr / "report.html").read_text(encoding="utf-8")
    assert "<h2>Comparison</h2>" not in html
    assert "Configuration (config.toml)" in html and "obstacles-corridor" in html
    assert html.count("<img") >= 5  # the figures of `flockform run`, drawn although the run had --no-figures


def test_viewer_payload_carries_the_walls(runs):
    _, _, corr = runs
    p = run_viewer_payload(load_run(corr), 0)
    assert sorted((w["y"], w["ny"]) for w in p["walls"]) == [(-9.0, 1.0), (9.0, -1.0)]
    assert p["dim"] == 2 and len(p["q"][0]) == 2 * p["n"]


def test_report_bad_input_exits_2(tmp_path, runs, capsys):
    _, poly, _ = runs
    assert main(["report", str(tmp_path / "missing"), "--out", str(tmp_path / "r.html")]) == 2
    assert "no such run directory" in capsys.readouterr().err
    assert main(["report", str(poly), "--out", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert main(["report", str(poly), str(poly), "--out", str(tmp_path / "r.html")]) == 2
    assert "twice" in capsys.readouterr().err
    assert not (tmp_path / "r.html").exists()


def test_report_of_a_subset_run_without_figures_says_what_it_cannot_draw(tmp_path):
    """A run with simulation.record_agents and no figures/: spacing and rmse are named as not drawable, not redrawn from 3 agents."""
    from flockform import run_scenario
    from flockform.io import write_run
    from flockform.report.run_report import render_run_report

    res = run_scenario("polygon-failures", overrides={"simulation.t_final": 1.0, "simulation.record_agents": 3})
    write_run(tmp_path / "part", res.config, res.trajectory, res.seeds, res.metrics)
    run = load_run(tmp_path / "part")
    html = render_run_report([run])
    assert "trajectory.nc holds 3 of 8 agents recorded" in html
    for name in ("spacing", "rmse"):
        assert f"{name} (seed 1; not drawn: it needs every agent and trajectory.nc holds 3 of 8 agents recorded)" in html
    assert "trajectories (seed 1; 3 of 8 agents recorded (simulation.record_agents))" in html
    assert len(run_viewer_payload(run, 0)["alive"][0]) == 3
