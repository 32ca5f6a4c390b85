"""The bad-input contract of ``flockform run``: exit code, one line on stderr, no traceback, nothing written.

Each case is an input a user can type; the expected fragment names the key
(or option) the message must mention.
"""

from __future__ import annotations

import pytest

from flockform.cli import main

S = "--set"
NO_RANDOM = [S, "failures.count=0"]
CIRCLE = "obstacles.circles=[{radius = 1.0, center = [30.0, 0.0]}]"

#: (extra argv, exit code, fragment of the one-line message)
CASES = [
    ([S, "gains.c1_alpha=inf"], 2, "gains.c1_alpha: must be a finite number; got inf"),
    ([S, "gains.c1_alpha=nan"], 2, "gains.c1_alpha: must be a finite number; got nan"),
    ([S, "gains.c1_alpha=-1"], 2, "gains.c1_alpha"),
    ([S, "gains.c1_alpha=true"], 2, "gains.c1_alpha: must be a number, not a boolean"),
    ([S, "gains.c1_alpha=x"], 2, "gains.c1_alpha"),
    ([S, "gains.c2_gamma=inf"], 2, "gains.c2_gamma: must be a finite number"),
    ([S, "gains.c1_beta=-inf"], 2, "gains.c1_beta: must be a finite number"),
    ([S, "shape.d_L=inf"], 2, "shape.d_L: must be a finite number"),
    ([S, "shape.a=inf", S, "shape.b=inf"], 2, "shape.a: must be a finite number"),
    ([S, "shape.a_L=inf"], 2, "shape.a_L: must be a finite number"),
    ([S, "shape.b_L=inf"], 2, "shape.b_L: must be a finite number"),
    ([S, "shape.a_sigma_L=inf"], 2, "shape.a_sigma_L: must be a finite number"),
    ([S, "shape.kappa=2.5"], 2, "shape.kappa"),
    ([S, "agents.init_std=inf"], 2, "agents.init_std: must be a finite number"),
    ([S, "agents.n=2"], 2, "agents.n"),
    ([S, "agents.n=true"], 2, "agents.n: must be a number, not a boolean"),
    ([S, "agents.dim=4"], 2, "agents.dim"),
    ([S, "simulation.dt=1", S, "simulation.t_final=0.5"], 2, "simulation.dt = 1.0 is larger than simulation.t_final = 0.5"),
    ([S, "simulation.dt=0"], 2, "simulation.dt"),
    ([S, "simulation.dt=nan"], 2, "simulation.dt: must be a finite number"),
    ([S, "simulation.t_final=inf"], 2, "simulation.t_final: must be a finite number"),
    ([S, "simulation.record_every=0"], 2, "simulation.record_every"),
    ([S, "simulation.backend=gpu"], 2, "simulation.backend"),
    ([S, "simulation.integrator=rk4"], 2, "simulation.integrator"),
    ([S, "leader.origin=[nan, 0]"], 2, "leader.origin[0]: must be a finite number; got nan"),
    ([S, "leader.origin=[0, 0, 0]"], 2, "leader.origin"),
    ([S, "leader.kind=stationary-then-constant", S, "leader.velocity=[inf, 0]"], 2, "leader.velocity[0]: must be a finite number"),
    ([*NO_RANDOM, S, "failures.events=[[10.0, 2], [20.0, 2]]"], 2, "failures.events: each agent may fail once; agent(s) [2]"),
    ([*NO_RANDOM, S, "failures.events=[[1.0, 0], [2.0, 1], [3.0, 2], [4.0, 3], [5.0, 4], [6.0, 5]]"], 2, "failures.events lists 6 failures; at most agents.n - 3 = 5"),
    ([*NO_RANDOM, S, "failures.events=[[1.0, 0], [2.0, 1], [3.0, 2], [4.0, 3], [5.0, 4], [6.0, 5], [7.0, 6], [8.0, 7]]"], 2, "failures.events lists 8 failures"),
    ([*NO_RANDOM, S, "failures.events=[[1.0, 9]]"], 2, "failures.events agent index must be in [0, 7]"),
    ([S, "failures.window=[0, inf]"], 2, "failures.window[1]: must be a finite number"),
    ([S, "failures.min_separation=60"], 2, "failures.min_separation = 60.0 s is too large"),
    ([S, "failures.count=6"], 2, "failures.count must be <= agents.n - 3 = 5"),
    ([S, "failures.detection_delay=inf"], 2, "failures.detection_delay: must be a finite number"),
    ([S, "failures.mode=gone"], 2, "failures.mode"),
    ([S, "obstacles.circles=[{radius = 1.0, center = [30.0, 0.0, 1.0]}]"], 2, "obstacles: the obstacles are 3-D but agents.dim = 2"),
    ([S, "scaling.enabled=true"], 2, "scaling: a [scaling] table needs an [obstacles] table"),
    ([S, "obstacles.circles=[{radius = inf, center = [30.0, 0.0]}]"], 2, "obstacles.circles[0].radius: must be a finite number"),
    ([S, "obstacles.circles=[{radius = 1.0, center = [nan, 0.0]}]"], 2, "obstacles.circles[0].center[0]: must be a finite number"),
    ([S, "obstacles.walls=[{normal = [nan, 1.0], point = [0.0, -40.0]}]"], 2, "obstacles.walls[0].normal[0]: must be a finite number"),
    ([S, CIRCLE, S, "obstacles.d_prime_ratio=inf"], 2, "obstacles.d_prime_ratio: must be a finite number"),
    ([S, "gains.c9_alpha=1"], 2, "gains.c9_alpha: unknown key"),
    ([S, "seed=-1"], 2, "seed"),
    ([S, "seed=true"], 2, "seed: must be a number, not a boolean"),
    ([S, "agents.n=100000", S, "simulation.backend=\"dense\""], 2, "dense fits at most agents.n ="),
    (["--seeds", "0:100000000"], 2, "seeds fit"),
    (["--seeds", "5:2"], 2, "--seeds"),
    (["--seed", "-1"], 2, "--seed"),
    (["--format", "avi"], 2, "--format"),
    (["--memory-budget", "0"], 2, "--memory-budget"),
    ([S, "gains.c1_alpha"], 2, "--set"),
    ([S, "optimize.free=['c1_alpha']", S, "optimize.bounds.c1_alpha=[0.1, inf]"], 2, "optimize.bounds.c1_alpha[1]: must be a finite number"),
]


def test_the_table_has_at_least_40_cases():
    assert len(CASES) >= 40


@pytest.mark.parametrize("extra, code, fragment", CASES, ids=[" ".join(c[0])[:60] for c in CASES])
def test_bad_input_contract(extra, code, fragment, tmp_path, capsys):
    out = tmp_path / "run"
    got = main(["run", "polygon-failures", "--out", str(out), "--no-figures", *extra])
    stdout, stderr = capsys.readouterr()
    assert got == code, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("error: ")
    assert fragment in lines[0]
    assert "Traceback" not in stderr + stdout
    assert not out.exists(), "nothing may be written for a bad input"


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["run", "no-such-scenario"], "unknown scenario"),
        (["run", "missing.toml"], "missing.toml: no such file"),
        (["animate", "no-such-dir"], "no such run directory"),
    ],
)
def test_bad_names_are_one_line_errors(argv, fragment, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    stderr = capsys.readouterr().err
    assert len(stderr.strip().splitlines()) == 1 and fragment in stderr
    assert list(tmp_path.iterdir()) == []
