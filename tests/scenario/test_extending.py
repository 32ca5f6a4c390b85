"""docs/extending.md's worked examples are true: applied to a copy of the
package as printed (one new module, one registry line each), the [wind] table
and the box obstacle work."""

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
    terms=[*default_terms(sim.backend, cfg.model.options, batch=2, n_agents=cfg.agents.n), wind], record_every=sim.record_every,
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


BOX_CHECK = r'''
import numpy as np
import flockform as ff
from flockform.obstacles import ObstacleField, ObstaclesConfig
from flockform.scenario.builtin import scenario_data
from flockform.scenario.config import parse_config
from flockform.scenario.features.obstacles import ObstacleExtension

model = ObstacleExtension.model
rng = np.random.default_rng(0)

# 1. the β-agent is the nearest surface point (brute force over the perimeter), inside and outside
box = model(boxes=[{"center": [1.0, -2.0], "half_size": [3.0, 1.5]}])
field = ObstacleField.from_config(box)
q = rng.uniform(-6.0, 6.0, size=(1, 400, 2))
q_hat, _ = field.project(q, np.zeros_like(q), 0.0)
s = np.linspace(-1.0, 1.0, 4001)
edge = np.concatenate([np.stack([1 + 3 * s, np.full_like(s, y)], 1) for y in (-3.5, -0.5)]
                      + [np.stack([np.full_like(s, x), -2 + 1.5 * s], 1) for x in (-2.0, 4.0)])
nearest = np.min(np.linalg.norm(q[0, :, None, :] - edge[None], axis=-1), axis=1)
assert np.allclose(np.linalg.norm(q[0] - q_hat[0, :, 0], axis=-1), nearest, atol=2e-3)
clear = field.clearance(q, 0.0)[0, :, 0]
assert np.allclose(np.abs(clear), nearest, atol=2e-3)
inside = (np.abs(q[0, :, 0] - 1) < 3) & (np.abs(q[0, :, 1] + 2) < 1.5)
assert inside.any() and np.all(clear[inside] < 0) and np.all(clear[~inside] > 0)

# 2. a box shaped like a wall (its top face at y = -6) gives the wall's β-agents and clearance
wall = ObstacleField.from_config(ObstaclesConfig(walls=[{"point": [0.0, -6.0], "normal": [0.0, 1.0]}]))
slab = ObstacleField.from_config(model(boxes=[{"center": [0.0, -1006.0], "half_size": [1e5, 1000.0]}]))
q = rng.normal(0.0, 3.0, size=(2, 8, 2))
p = rng.normal(0.0, 1.0, size=(2, 8, 2))
for a, b in zip(wall.project(q, p, 0.0), slab.project(q, p, 0.0)):
    assert np.allclose(a, b, atol=1e-9)
assert np.allclose(wall.clearance(q, 0.0), slab.clearance(q, 0.0), atol=1e-9)

# 3. the same through a whole run, and the box changes the run
data = scenario_data("polygon-failures")
data["simulation"]["t_final"] = 30.0
data["agents"]["init_std"] = 2.0
data["leader"] = {"kind": "stationary", "origin": [0.0, 0.0]}
runs = {}
for name, table in (("wall", {"walls": [{"point": [0.0, -6.0], "normal": [0.0, 1.0]}]}),
                    ("box", {"boxes": [{"center": [0.0, -1006.0], "half_size": [1e5, 1000.0]}]}), ("none", None)):
    d = dict(data)
    if table is not None:
        d["obstacles"] = table
    runs[name] = ff.run_scenario(parse_config(d), seeds=[1])
assert np.allclose(runs["wall"].trajectory.q, runs["box"].trajectory.q, atol=1e-6)
assert not np.allclose(runs["none"].trajectory.q, runs["box"].trajectory.q, atol=1e-3)
m = runs["box"].metrics[0]
assert list(m["min_clearance_per_obstacle"]) == ["boxes[0]"] and m["min_obstacle_clearance"] > 0
assert abs(m["min_obstacle_clearance"] - runs["wall"].metrics[0]["min_obstacle_clearance"]) < 1e-6

# the safety filter covers circles and walls only: it refuses the box
d = dict(data)
d["obstacles"] = {"boxes": [{"center": [0.0, -1006.0], "half_size": [1e5, 1000.0]}], "safety": "cbf"}
try:
    ff.run_scenario(parse_config(d), seeds=[1])
except ValueError as err:
    assert "obstacles.boxes" in str(err) and "obstacles.safety" in str(err), err
else:
    raise AssertionError("cbf accepted a box")

# 4. the plan-view figures draw it
import tempfile
from matplotlib.patches import Rectangle
from matplotlib.figure import Figure
from flockform.plots import write_figures
from flockform.plots.scene import Scene, draw_scene
with tempfile.TemporaryDirectory() as out:
    assert write_figures(out, runs["box"].trajectory, runs["box"].config, seeds=[1], formats=("png",))
ax = Figure().subplots()
draw_scene(ax, Scene.of(runs["box"].trajectory, runs["box"].config), k=-1)
assert any(isinstance(patch, Rectangle) for patch in ax.patches)
print("ok")
'''


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)


def _apply_example(tmp_path: Path, marker: str, registry: str, module_path: str) -> Path:
    """Copy the package, write the docs' module holding ``marker`` and apply the docs' one-line registry diff."""
    module = next(b for b in _blocks("python") if marker in b)
    diff = next(b for b in _blocks("diff") if _registry_of(b) == registry)
    old = [line[1:] for line in diff.splitlines() if line.startswith("-")]
    new = [line[1:] for line in diff.splitlines() if line.startswith("+")]
    assert len(old) == len(new) == 1, "the registry change is one line"
    pkg = tmp_path / "flockform"
    shutil.copytree(SRC, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    reg = pkg / registry
    text = reg.read_text(encoding="utf-8")
    assert text.count(old[0] + "\n") == 1, "the diff's old line is the registry line as it is"
    reg.write_text(text.replace(old[0] + "\n", new[0] + "\n"), encoding="utf-8")
    (pkg / module_path).write_text(module, encoding="utf-8")
    return tmp_path


def _registry_of(diff: str) -> str:
    """The registry file a diff block changes, from the name it assigns."""
    return {"FEATURES": "scenario/features/__init__.py", "SHAPES": "shapes/__init__.py"}[re.search(r"^-(\w+)", diff, re.M).group(1)]


def _run(root: Path, script: str) -> None:
    env = os.environ | {"PYTHONPATH": str(root)}
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_the_wind_example_as_printed_adds_a_working_table(tmp_path):
    _run(_apply_example(tmp_path, "class WindExtension", "scenario/features/__init__.py", "scenario/features/wind.py"), CHECK)


def test_the_box_example_as_printed_adds_a_working_shape(tmp_path):
    _run(_apply_example(tmp_path, "class BoxConfig", "shapes/__init__.py", "shapes/box.py"), BOX_CHECK)
