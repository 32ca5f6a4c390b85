"""The reproduction report: registry, claims, self-contained HTML, viewer data, CLI."""

from __future__ import annotations

import json
from html.parser import HTMLParser

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flockform import run_scenario
from flockform.cli import main
from flockform.report import Budget, ExperimentResult, experiment, experiment_names, get_experiment, reproduce, viewer_payload
from flockform.report import registry
from flockform.report.experiments.functions import action_functions
from flockform.report.experiments.polygon import polygon_failures
from flockform.report.model import Claim, Table
from flockform.report.viewer import frame_indices

SHORT = Budget(time_scale=0.2, optimiser_iterations=1, optimiser_population=4, jobs=1, optimiser_kernel="numpy")


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.urls: list[tuple[str, str, str]] = []
        self.tags: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        for k, v in attrs:
            if k in ("src", "href"):
                self.urls.append((tag, k, v or ""))


@pytest.fixture
def scratch_registry(monkeypatch):
    """The registry with the built-in experiments; experiments added by a test are dropped after it."""
    monkeypatch.setattr(registry, "EXPERIMENTS", list(registry.EXPERIMENTS))
    return registry.EXPERIMENTS


def test_paper_claims_of_figs_1_and_2_hold():
    res = action_functions(Budget())
    assert len(res.claims) == 4 and all(c.held for c in res.claims)
    assert [f.png[:4] for f in res.figures] == [b"\x89PNG"] * 2


def test_polygon_reforms_for_8_to_3_agents_on_the_documented_seed():
    res = polygon_failures(Budget(seeds=(1,)))
    ns = [int(c.text.split("N = ")[1].split(" ")[0]) for c in res.claims]
    assert ns == [8, 7, 6, 5, 4, 3]
    assert all(c.held for c in res.claims), [c.ours for c in res.claims if not c.held]
    # the paper's eq. 8 spacings, e.g. N = 3: 2 sin(π/3)·5 = 8.6603
    assert "8.6603" in res.claims[-1].paper and "8.6603" in res.claims[-1].ours


def test_a_short_run_reports_the_claim_not_held():
    # 10 % of 120 s ends before the first failure: the N < 8 phases never happen,
    # and in 12 s the octagon of seed 3 has not formed yet.
    res = polygon_failures(Budget(seeds=(3,), time_scale=0.1))
    assert [c.held for c in res.claims] == [False]


def test_claim_held_is_a_plain_bool():
    c = Claim("x", "1", "1", np.True_)
    assert type(c.held) is bool and json.dumps(c.held) == "true"


def test_table_rejects_ragged_rows():
    with pytest.raises(ValueError, match="cells"):
        Table("t", ("a", "b"), (("1",),))


@pytest.mark.parametrize("kwargs, match", [({"time_scale": 0.0}, "time_scale"), ({"time_scale": 1.5}, "time_scale"),
                                           ({"optimiser_iterations": 0}, "optimiser_iterations"), ({"seeds": ()}, "seeds"),
                                           ({"seeds": (-1,)}, "seeds"), ({"jobs": 0}, "jobs"),
                                           ({"optimiser_population": 1}, "optimiser_population")])
def test_budget_rejects_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Budget(**kwargs)


def test_registry_names_are_checked(scratch_registry):
    with pytest.raises(ValueError, match="a-z0-9"):
        experiment("Bad Name", "t", "Fig. 0")
    with pytest.raises(ValueError, match="already registered"):
        experiment("polygon-failures", "t", "Fig. 7")
    with pytest.raises(ValueError, match="choose from"):
        get_experiment("nope")


def test_missing_feature_is_listed_as_not_available(tmp_path, scratch_registry):
    calls = []

    @experiment("needs-missing", "Needs a scenario this build lacks", "Fig. 99", scenarios=("no-such-scenario",))
    def _needs(budget):
        calls.append(budget)
        return ExperimentResult()

    summary = reproduce(tmp_path, budget=SHORT, only=["needs-missing", "action-functions"])
    assert calls == []
    html = summary.report.read_text(encoding="utf-8")
    assert "Not available in this build: this build lacks built-in scenario &#x27;no-such-scenario&#x27;" in html
    results = json.loads((tmp_path / "results.json").read_text())
    status = {e["name"]: e["status"] for e in results["experiments"]}
    assert status == {"needs-missing": "unavailable", "action-functions": "ok"}


def test_a_failing_experiment_is_reported_and_the_others_still_run(tmp_path, scratch_registry):
    @experiment("raises", "Raises", "Fig. 98")
    def _raises(budget):
        raise RuntimeError("deliberate")

    summary = reproduce(tmp_path, budget=SHORT, only=["raises", "action-functions"])
    assert summary.failed == ["raises"]
    assert "This experiment failed: RuntimeError: deliberate" in summary.report.read_text(encoding="utf-8")
    assert (tmp_path / "figures" / "action-functions" / "fig1-action-function.png").stat().st_size > 0


@pytest.fixture(scope="module")
def small_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep")
    return reproduce(out, budget=SHORT), out


def test_report_is_self_contained(small_report):
    summary, out = small_report
    html = summary.report.read_text(encoding="utf-8")
    parser = _Links()
    parser.feed(html)
    imgs = [u for t, k, u in parser.urls if t == "img"]
    assert imgs and all(u.startswith("data:image/png;base64,") for u in imgs)
    assert not [u for t, k, u in parser.urls if t != "img" and "://" in u]
    assert "link" not in parser.tags and "iframe" not in parser.tags
    assert "default-src 'none'" in html  # the page's CSP forbids any network load


def test_report_lists_every_registered_experiment_and_writes_figures(small_report):
    summary, out = small_report
    assert summary.failed == [], [o.reason for o in summary.outcomes if o.status == "error"]
    html = summary.report.read_text(encoding="utf-8")
    results = json.loads((out / "results.json").read_text())
    assert [e["name"] for e in results["experiments"]] == experiment_names()
    for e in results["experiments"]:
        assert f"id='{e['name']}'" in html
        for fig in e.get("figures", []):
            assert (out / fig).read_bytes()[:4] == b"\x89PNG"
    meta = results["meta"]
    assert meta["version"] and meta["budget"]["time_scale"] == 0.2
    poly = next(e for e in results["experiments"] if e["name"] == "polygon-failures")
    assert poly["records"]["seeds"] == [1] and poly["records"]["config"]["name"] == "polygon-failures"
    assert "flockform docs, report.md § failures" in html and "ff-viewer" in html
    # a shared report has no checkout beside it: no link leaves the page
    links = _Links()
    links.feed(html)
    assert all(u.startswith("#") for t, k, u in links.urls if k == "href")
    assert not [p for p in out.rglob("*") if ".tmp-" in p.name]


def test_same_budget_gives_the_same_claims(tmp_path, small_report):
    _, out = small_report
    again = reproduce(tmp_path, budget=SHORT, only=["polygon-failures"])
    first = {e["name"]: e for e in json.loads((out / "results.json").read_text())["experiments"]}
    second = json.loads((again.out / "results.json").read_text())["experiments"][0]
    assert second["claims"] == first["polygon-failures"]["claims"]


@given(n=st.integers(1, 2000), m=st.integers(2, 500))
@settings(max_examples=60, deadline=None)
def test_frame_indices_are_increasing_and_keep_both_ends(n, m):
    idx = frame_indices(n, m)
    assert idx[0] == 0 and idx[-1] == n - 1
    assert len(idx) == min(n, m)
    assert np.all(np.diff(idx) > 0)


def test_viewer_payload_follows_the_trajectory():
    res = run_scenario("polygon-failures", seeds=[1], overrides={"simulation.t_final": 40.0})
    traj = res.trajectory
    p = viewer_payload(traj, 0, max_frames=50)
    idx = frame_indices(len(traj.t), 50)
    assert len(p["t"]) == len(p["q"]) == len(p["alive"]) == len(idx)
    q = np.array(p["q"]).reshape(len(idx), p["n"], 2)
    assert np.max(np.abs(q - traj.q[idx, 0, :, :2])) <= 0.005 + 1e-12
    dead = np.array([[c == "0" for c in row] for row in p["alive"]])
    np.testing.assert_array_equal(dead, ~traj.alive[idx, 0])
    fails = [e for e in p["events"] if e["kind"] == "fail"]
    assert fails and all(0 < e["t"] <= 40.0 for e in fails) and "agent=" in fails[0]["label"]
    np.testing.assert_allclose(p["r"], np.round(1.2 * traj.spacing[idx, 0], 4))


def test_cli_reproduce_writes_the_report(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["reproduce", "--quick", "--out", str(out), "--only", "action-functions"]) == 0
    assert (out / "report.html").exists()
    assert "quick run took" in capsys.readouterr().out


def test_cli_reproduce_bad_input_exits_2(tmp_path, capsys):
    assert main(["reproduce", "--only", "no-such-experiment", "--out", str(tmp_path)]) == 2
    assert "choose from" in capsys.readouterr().err
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["reproduce", "--out", str(f)]) == 2


def test_cli_reproduce_list(capsys):
    assert main(["reproduce", "--list"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in experiment_names())


def test_every_reading_links_to_an_anchor_of_the_docs():
    import re
    from pathlib import Path

    import flockform.report.experiments as pkg

    root = Path(__file__).resolve().parents[2]
    sources = "".join(p.read_text(encoding="utf-8") for p in Path(pkg.__file__).parent.glob("*.py"))
    links = set(re.findall(r'"(docs/[a-z0-9_.-]+\.md)#([a-z0-9-]+)"', sources))
    assert len(links) >= 10
    for page, anchor in links:
        text = (root / page).read_text(encoding="utf-8")
        assert f'<a id="{anchor}"></a>' in text, f"{page}#{anchor} has no anchor"


def test_report_records_no_commit_when_flockform_is_not_tracked(monkeypatch):
    """Installed (not a checkout) inside another git repository: no commit, as in meta.json."""
    import importlib
    import subprocess

    reproduce_module = importlib.import_module("flockform.report.reproduce")

    real_run = subprocess.run

    def fake_run(cmd, *args, **kwargs):
        if cmd[:1] == ["git"] and "ls-files" in cmd:
            raise subprocess.CalledProcessError(1, cmd)
        if cmd[:1] == ["git"] and "rev-parse" in cmd:
            return subprocess.CompletedProcess(cmd, 0, stdout="0" * 40 + "\n", stderr="")
        return real_run(cmd, *args, **kwargs)

    monkeypatch.setattr(subprocess, "run", fake_run)
    assert reproduce_module._git_commit() is None


def test_readings_link_only_to_a_published_docs_url():
    from flockform.report.html import ExperimentOutcome, render_report
    from flockform.report.model import Experiment, Reading

    exp = Experiment("x", "X", "Fig. 0", run=lambda b: ExperimentResult(), unavailable=lambda: None)
    res = ExperimentResult(readings=(Reading("The γ term points from the leader to the agent.", "docs/report.md#formed"),))
    outcomes = [ExperimentOutcome(exp, "ok", result=res)]
    meta = {"version": "0"}
    plain = render_report(outcomes, meta)
    assert "The γ term points from the leader to the agent." in plain and "report.md § formed" in plain
    assert "href='docs/" not in plain and "href='../" not in plain
    linked = render_report(outcomes, meta, docs_url="https://example.org/flockform/docs/")
    assert "href='https://example.org/flockform/docs/report.md#formed'" in linked


def test_cli_reproduce_rejects_a_relative_docs_url(tmp_path, capsys):
    assert main(["reproduce", "--only", "action-functions", "--out", str(tmp_path), "--docs-url", "docs"]) == 2
    assert "--docs-url" in capsys.readouterr().err


def test_an_interrupted_run_leaves_a_partial_report_and_resume_skips_finished_experiments(tmp_path, scratch_registry):
    calls = []

    @experiment("stops", "Stops the run", "Fig. 97")
    def _stops(budget):
        calls.append("stops")
        raise KeyboardInterrupt

    @experiment("counted", "Counts its runs", "Fig. 96")
    def _counted(budget):
        calls.append("counted")
        return ExperimentResult(claims=(Claim("x", "1", "1", True),))

    with pytest.raises(KeyboardInterrupt):
        reproduce(tmp_path, budget=SHORT, only=["counted", "stops", "action-functions"], laws=["paper"])
    html = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert "id='counted'" in html and "Not run yet" in html  # written after the first experiment
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["meta"]["status"] == "partial: 1 of 3 experiments done"
    assert [e["status"] for e in results["experiments"]] == ["ok", "pending", "pending"]

    logs, steps = [], []
    summary = reproduce(tmp_path, budget=SHORT, only=["counted", "action-functions"], laws=["paper"], resume=True, log=logs.append,
                        progress=lambda name, k, n: steps.append((name, k, n)))
    assert calls == ["counted", "stops"]  # "counted" was not run again
    assert any("counted: finished in an earlier run" in line for line in logs)
    assert steps == [("action-functions", 1, 2)]  # a bar only for the experiment that runs
    assert [o.status for o in summary.outcomes] == ["ok", "ok"]
    assert json.loads((tmp_path / "results.json").read_text())["meta"]["status"] == "complete"
    # another budget does not reuse the checkpoint
    reproduce(tmp_path, budget=Budget(time_scale=0.3, optimiser_iterations=1, optimiser_population=4, jobs=1,
                                      optimiser_kernel="numpy"), only=["counted"], laws=["paper"], resume=True)
    assert calls == ["counted", "stops", "counted"]


def test_a_damaged_checkpoint_is_run_again(tmp_path, scratch_registry):
    calls = []

    @experiment("counted2", "Counts its runs", "Fig. 95")
    def _counted(budget):
        calls.append(1)
        return ExperimentResult()

    reproduce(tmp_path, budget=SHORT, only=["counted2"], laws=["paper"])
    (tmp_path / ".checkpoints" / "counted2.pickle").write_bytes(b"not a pickle")
    reproduce(tmp_path, budget=SHORT, only=["counted2"], laws=["paper"], resume=True)
    assert calls == [1, 1]


def test_report_progress_reaches_the_simulation_steps():
    from flockform.report.runs import report_progress, run_for_report

    seen = []
    with report_progress(lambda done, total: seen.append((done, total))):
        run_for_report("polygon-failures", Budget(time_scale=0.02))
    assert seen and seen[-1][0] == seen[-1][1] == 24  # 2 % of 1200 steps


def test_budget_row_is_not_a_python_dict(small_report):
    summary, _ = small_report
    html = summary.report.read_text(encoding="utf-8")
    assert "{'seeds'" not in html and "optimiser_iterations = 1" in html


def test_report_shows_held_or_not_held_per_law(small_report):
    from flockform.law import LAWS

    summary, out = small_report
    results = json.loads((out / "results.json").read_text())
    assert results["meta"]["laws"] == list(LAWS)
    poly = next(e for e in results["experiments"] if e["name"] == "polygon-failures")
    assert poly["law"] == "paper" and [x["law"] for x in poly["other_laws"]] == list(LAWS)[1:]
    authors = poly["other_laws"][0]
    assert authors["status"] == "ok" and authors["records"]["config"]["model"]["law"] == "authors"
    assert len(authors["claims"]) == len(poly["claims"])
    html = summary.report.read_text(encoding="utf-8")
    assert "<th>Result (paper)</th><th>Ours (authors law)</th><th>Result (authors)</th>" in html
    assert "paper law: " in html and "; authors law: " in html


def test_reproduce_with_one_law_and_a_bad_law(tmp_path, capsys):
    from flockform.law import LAWS

    summary = reproduce(tmp_path / "one", budget=SHORT, only=["action-functions"], laws=["authors"])
    o = summary.outcomes[0]
    assert o.law == "authors" and o.laws == ()
    with pytest.raises(ValueError, match="unknown law 'robustest'"):
        reproduce(tmp_path / "bad", budget=SHORT, only=["action-functions"], laws=["robustest"])
    assert main(["reproduce", "--law", "nope", "--out", str(tmp_path / "x")]) == 2
    assert f"--law must be one of {', '.join(LAWS)}; got 'nope'" in capsys.readouterr().err
