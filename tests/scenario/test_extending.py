"""docs/extending.md's worked example is true: applied to a copy of the package
as printed (one new module, one registry line), the [wind] table works."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import flockform

SRC = Path(flockform.__file__).parent
DOC = SRC.parents[1] / "docs" / "extending.md"

CHECK = r'''
import numpy as np
import flockform as ff
from flockform.errors import ConfigError
from flockform.scenario.builtin import scenario_data
from flockform.scenario.config import parse_config
from flockform.scenario.runner import build_leader, failure_schedule, initial_state
from flockform.terms.backends import default_terms

data = scenario_data("polygon-failures")
data["simulation"]["t_final"] = 20.0
plain = parse_config(data)
data["wind"] = {"accel": [0.3, 0.0]}
cfg = parse_config(data)
seeds = [1, 2]
res = ff.run_scenario(cfg, seeds=seeds)

def wind(ctx):  # the term written out independently of the feature module
    return np.broadcast_to(np.array([0.3, 0.0]), ctx.q.shape)

sim = cfg.simulation
by_hand = ff.simulate(
    initial_state(cfg, seeds), ff.BatchParams.from_params(cfg.controller_params, batch=2), build_leader(cfg.leader),
    t_final=sim.t_final, dt=sim.dt, integrator=sim.integrator, failures=failure_schedule(cfg, seeds),
    terms=[*default_terms(sim.backend), wind], record_every=sim.record_every,
)
assert np.array_equal(res.trajectory.q, by_hand.q)
assert [m["wind_accel"] for m in res.metrics] == [[0.3, 0.0], [0.3, 0.0]]
assert not np.allclose(ff.run_scenario(plain, seeds=seeds).trajectory.q, res.trajectory.q)
data["wind"] = {"accel": [0.3]}
try:
    parse_config(data)
except ConfigError as err:
    assert "wind.accel must have agents.dim = 2 entries; got 1" in str(err), err
else:
    raise AssertionError("a 1-entry wind.accel in 2-D was accepted")
data["wind"] = {"accel": [0.3, 0.0], "gust": 1.0}
try:
    parse_config(data)
except ConfigError as err:
    assert "wind.gust: unknown key" in str(err), err
else:
    raise AssertionError("an unknown key of [wind] was accepted")
print("ok")
'''


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)


def test_the_wind_example_as_printed_adds_a_working_table(tmp_path):
    module = next(b for b in _blocks("python") if "class WindExtension" in b)
    (diff,) = _blocks("diff")
    old = [line[1:] for line in diff.splitlines() if line.startswith("-")]
    new = [line[1:] for line in diff.splitlines() if line.startswith("+")]
    assert len(old) == len(new) == 1, "the registry change is one line"
    pkg = tmp_path / "flockform"
    shutil.copytree(SRC, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    registry = pkg / "scenario" / "features" / "__init__.py"
    text = registry.read_text(encoding="utf-8")
    assert text.count(old[0] + "\n") == 1, "the diff's old line is the registry line as it is"
    registry.write_text(text.replace(old[0] + "\n", new[0] + "\n"), encoding="utf-8")
    (pkg / "scenario" / "features" / "wind.py").write_text(module, encoding="utf-8")
    env = os.environ | {"PYTHONPATH": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", CHECK], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
