"""The reports in real headless Chromium (Debian's ``chromium`` package).

Skipped, with the reason, when Chromium is not installed
(``apt-get install -y chromium``). Both pages, the reproduction report and the
``flockform report`` page of run directories, go through the same checks: the
page loads without console errors, every viewer plays (its frame index
advances) and its slider moves the frame, and a screenshot is written.
"""

from __future__ import annotations

import pytest

from .cdp_client import Browser, find_chromium
from flockform.cli import main
from flockform.report import Budget, experiment_names, reproduce

CHROMIUM = find_chromium()
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Chromium not found (/usr/bin/chromium); install it with `apt-get install -y chromium`")


#: Every experiment with a viewer: all but the optimiser's Table 1 (no trajectories, the slowest).
WITH_VIEWERS = [n for n in experiment_names() if n != "table-1"]


#: Run directories of the ``flockform report`` page: a polygon run of two seeds, an obstacle run with a wall.
RUNS = (
    ("polygon-failures", ["--seeds", "1:3", "--set", "simulation.t_final=15"]),
    ("obstacles-corridor", ["--set", "simulation.t_final=15"]),
    ("formation-3d", ["--set", "simulation.t_final=20"]),
)


def _run_report(out):
    dirs = []
    for name, extra in RUNS:
        assert main(["run", name, "--out", str(out / name), "--no-figures", *extra]) == 0
        dirs.append(str(out / name))
    assert main(["report", *dirs, "--out", str(out / "report.html")]) == 0
    return out / "report.html", 1 + len(RUNS)  # the comparison section and one section per run


@pytest.fixture(scope="module", params=["reproduce", "runs"])
def page(request, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    if request.param == "reproduce":
        report = reproduce(out, budget=Budget(time_scale=0.1), only=WITH_VIEWERS).report
        sections = len(WITH_VIEWERS)
    else:
        report, sections = _run_report(out)
    with Browser(CHROMIUM) as browser:
        browser.open_page()
        browser.navigate(report.resolve().as_uri())
        yield browser, out, sections


def test_loads_without_console_errors(page):
    browser, _, sections = page
    assert browser.evaluate("document.querySelectorAll('section').length") == sections
    n_viewers = browser.evaluate("document.querySelectorAll('.ff-viewer').length")
    assert n_viewers >= 1 and browser.evaluate("window.flockformViewers.length") == n_viewers
    assert browser.console_errors() == []


def test_each_viewer_plays(page):
    browser, *_ = page
    n = browser.evaluate("window.flockformViewers.length")
    for i in range(n):
        browser.evaluate(f"(() => {{ const v = window.flockformViewers[{i}]; v.pause(); v.setFrame(0); v.speed = 4; "
                         f"v.root.querySelector('.ff-play').click(); }})()")
        frame = browser.evaluate(f"new Promise(r => setTimeout(() => r(window.flockformViewers[{i}].frame), 700))")
        assert frame > 0, f"viewer {i} did not advance"
        assert browser.evaluate(f"window.flockformViewers[{i}].playing") in (True, False)
        browser.evaluate(f"window.flockformViewers[{i}].root.querySelector('.ff-play').click()")
        assert browser.evaluate(f"window.flockformViewers[{i}].playing") is False
    assert browser.console_errors() == []


def test_slider_moves_the_frame(page):
    browser, *_ = page
    n = browser.evaluate("window.flockformViewers.length")
    for i in range(n):
        target = browser.evaluate(f"Math.floor(window.flockformViewers[{i}].nFrames / 2)")
        moved = browser.evaluate(
            f"(() => {{ const v = window.flockformViewers[{i}]; const s = v.root.querySelector('.ff-slider'); "
            f"s.value = {target}; s.dispatchEvent(new Event('input')); return [v.frame, Number(v.root.dataset.frame)]; }})()"
        )
        assert moved == [target, target]
    assert browser.console_errors() == []


def test_layer_toggles_redraw_without_errors(page):
    browser, *_ = page
    toggled = browser.evaluate(
        "(() => { let n = 0; document.querySelectorAll('.ff-toggles input').forEach(b => { b.click(); b.click(); n++; }); return n; })()"
    )
    assert toggled >= 4 * browser.evaluate("window.flockformViewers.length")
    assert browser.console_errors() == []


def test_three_d_viewers_orbit_and_switch_views(page):
    browser, *_ = page
    turned = browser.evaluate(
        "(() => { let n = 0; window.flockformViewers.forEach(v => { if (v.dim !== 3) { return; } "
        "const y = v.yaw; v.orbit(0.4, 0.2); v.setView('top'); v.setView('front'); v.orbit(0.1, -5); "
        "if (v.yaw !== y && v.pitch >= -Math.PI / 2) { n++; } }); return n; })()"
    )
    kinds = browser.evaluate("window.flockformViewers.map(v => v.dim)")
    assert turned == kinds.count(3)
    assert browser.console_errors() == []


def test_screenshot_is_written(page):
    browser, out, _ = page
    shot = out / "screenshot.png"
    browser.screenshot(shot)
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert shot.stat().st_size > 10_000
