"""The run summary line, ``--version`` and the help text of flags."""

from __future__ import annotations

import re

import pytest
from typer.testing import CliRunner

from flockform import __version__
from flockform.cli import app, main
from flockform.cli.summary import summary_line

BASE = {"seed": 7, "final_alive": 8, "final_leader_distance_max_error": 0.01, "final_spacing_max_error": 0.02,
        "fitness_eq15": 0.5, "min_inter_agent_distance": 3.0}


@pytest.mark.parametrize("formed, ttf, words", [
    (True, 9.25, "formed (first at 9.2 s)"),
    (False, None, "never formed"),
    (False, 55.1, "not formed at the end (first formed at 55.1 s, then lost)"),
])
def test_formed_and_time_to_form_read_as_one_phrase(formed, ttf, words):
    line = summary_line(BASE | {"formed": formed, "time_to_form_s": ttf})
    assert line.startswith(f"seed 7: {words};")
    assert "formed=False" not in line and "time_to_form=" not in line


def test_features_add_their_headline_metric():
    rings = summary_line(BASE | {"formed": False, "time_to_form_s": 40.0, "rings_complete": True, "time_rings_complete_s": 93.0,
                                 "final_ring_counts": [6, 14], "planned_ring_counts": [6, 14]})
    assert "rings complete (planned counts) since 93.0 s" in rings and "ring shape not formed at the end" in rings
    missing = summary_line(BASE | {"formed": False, "time_to_form_s": None, "rings_complete": False,
                                   "final_ring_counts": [5, 15], "planned_ring_counts": [6, 14]})
    assert "rings not complete (agents per ring [5, 15], planned [6, 14])" in missing
    obst = summary_line(BASE | {"formed": True, "time_to_form_s": 3.0, "min_obstacle_clearance": 0.5234}, scaling=True)
    assert "min clearance 0.523" in obst and "no scaling events" in obst
    events = [{"time_s": 30.0, "kind": "expand", "d_L": 10.0}, {"time_s": 50.0, "kind": "restore", "d_L": 5.0}]
    scaled = summary_line(BASE | {"formed": True, "time_to_form_s": 3.0, "min_obstacle_clearance": 1.0, "scaling_events": events}, scaling=True)
    assert "2 scaling events (expand at 30.0 s, restore at 50.0 s)" in scaled
    assert "scaling" not in summary_line(BASE | {"formed": True, "time_to_form_s": 3.0, "scaling_events": events})
    settled = summary_line(BASE | {"formed": True, "time_to_form_s": 3.0, "settled": True, "time_to_settle_s": 12.0})
    assert "settled since 12.0 s" in settled
    assert "not settled at the end" in summary_line(BASE | {"formed": True, "time_to_form_s": 3.0, "settled": False, "time_to_settle_s": None})


def test_a_diverged_member_leads_its_line():
    line = summary_line(BASE | {"formed": False, "time_to_form_s": None, "status": "diverged", "diverged_at_s": 3.2, "diverged_agent": 4})
    assert line.startswith("seed 7: DIVERGED at t = 3.2 s (agent 4); never formed;")


def test_run_prints_the_obstacle_clearance(tmp_path, capsys):
    assert main(["run", "obstacles-moving-leader", "--out", str(tmp_path / "r"), "--no-figures", "--set", "simulation.t_final=1"]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert re.match(r"seed \d+: (never formed|formed|not formed).*; min clearance [0-9.e+-]+; final_alive=", line), line


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"flockform {__version__}"


def test_flags_show_no_value_type_in_help():
    result = CliRunner().invoke(app, ["run", "--help"], terminal_width=200)
    assert result.exit_code == 0
    assert "--no-figures" in result.output and "--animate" in result.output
    assert "<bool>" not in result.output
    assert "<path>" in result.output  # options with a value still show its type
