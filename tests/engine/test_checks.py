"""Divergence as a result on every backend, the stability limit, run-folder safety, NaN fuzz."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flockform import load_run, run_scenario
from flockform.cli import main
from flockform.terms.control import GammaTerm, StepContext
from flockform.engine import DIVERGENCE_BOUND
from flockform.errors import RunDirError
from flockform.formation import Formation
from flockform.io.rundir import run_lock
from flockform.optimize.problem import FormationProblem, simulate_batch
from flockform.params import BatchParams
from flockform.scenario.runner import initial_state
from flockform.scenario.builtin import resolve_config
from flockform.engine.stability import euler_dt_limit, leader_mode, stability_warning

BLOW_UP = {"gains.c2_gamma": 25.0, "simulation.t_final": 10.0}  # dt = 0.1 > 2 / 25


@pytest.fixture(scope="module")
def blown():
    """Divergence time and agent of two seeds on dense, kdtree, numba (engine) and the fused kernel."""
    out = {}
    for backend in ("dense", "kdtree", "numba"):
        r = run_scenario("optimize-1", seeds=[0, 1], overrides={**BLOW_UP, "simulation.backend": backend})
        out[backend] = r
    cfg = resolve_config("optimize-1", BLOW_UP)
    out["fused"] = simulate_batch(initial_state(cfg, [0, 1]), BatchParams.from_params(cfg.controller_params, batch=2), cfg, record_every=1, kernel="fused")
    return out


def test_divergence_is_the_same_result_on_every_backend(blown):
    ref_t, ref_a = blown["dense"].trajectory.divergence
    assert np.all(np.isfinite(ref_t)) and np.all(ref_a >= 0)
    for name in ("kdtree", "numba"):
        t, a = blown[name].trajectory.divergence
        np.testing.assert_array_equal(t, ref_t, err_msg=name)
        np.testing.assert_array_equal(a, ref_a, err_msg=name)
    t, a = blown["fused"].divergence
    np.testing.assert_array_equal(t, ref_t)
    np.testing.assert_array_equal(a, ref_a)


def test_a_diverged_run_is_finite_marked_and_scores_infinity(blown):
    r = blown["dense"]
    assert np.isfinite(r.trajectory.q).all() and np.isfinite(r.trajectory.p).all()
    assert np.abs(r.trajectory.q).max() <= DIVERGENCE_BOUND
    for m, (t, a) in zip(r.metrics, zip(*r.trajectory.divergence)):
        assert m["status"] == "diverged" and m["diverged_at_s"] == t and m["diverged_agent"] == a
        assert m["fitness_eq15"] == math.inf and m["formed"] is False
    # the frozen state is the last one before the blow-up: one more explicit-Euler step leaves the bound
    k = int(round(r.trajectory.divergence[0][0] / r.trajectory.dt))
    assert np.all(r.trajectory.q[k:, 0] == r.trajectory.q[k - 1, 0])


def test_the_optimiser_penalises_a_diverging_candidate():
    cfg = resolve_config("optimize-4", {"optimize.bounds.c2_gamma": [0.1, 1000.0], "optimize.heldout": 0, "simulation.t_final": 20.0})
    problem = FormationProblem(cfg, kernel="numpy")
    x = np.array([[cfg.controller_params.to_vector([n])[0] if n != "c2_gamma" else 729.5 for n in problem.names]])
    assert problem.fitness(x)[0] == cfg.optimize.penalty


@pytest.mark.parametrize("c, k", [(8.0, 0.0), (8.0, 1.0), (8.0, 16.0), (2.0, 19.7), (0.5, 3.0)])
@pytest.mark.parametrize("integrator", ["euler", "semi-implicit"])
def test_the_step_limit_is_where_the_spectral_radius_crosses_one(c, k, integrator):
    def radius(dt):
        if integrator == "euler":
            m = np.array([[1.0, dt], [-k * dt, 1.0 - c * dt]])
        else:
            m = np.array([[1.0 - k * dt * dt, dt * (1.0 - c * dt)], [-k * dt, 1.0 - c * dt]])
        return np.abs(np.linalg.eigvals(m)).max()

    limit = euler_dt_limit(c, k, integrator)
    assert radius(limit * 0.999) < 1.0 + 1e-12
    assert radius(limit * 1.001) > 1.0


def test_leader_stiffness_matches_a_finite_difference_of_the_gamma_term():
    cfg = resolve_config("optimize-1")
    g, s = cfg.gains, cfg.shape
    c, k = leader_mode(g.c1_gamma, g.c2_gamma, s.a_L, s.b_L, s.eps_L, s.a_sigma_L, s.d_L)
    params = BatchParams.from_params(cfg.controller_params)
    h = 1e-5

    def radial_force(r):
        ctx = StepContext(q=np.array([[[r, 0.0]]]), p=np.zeros((1, 1, 2)), sensed=np.ones((1, 1), bool), active=np.ones((1, 1), bool),
                          t=0.0, q_r=np.zeros((1, 2)), p_r=np.zeros((1, 2)), params=params, formation=Formation(d_L=np.array([s.d_L]), n_agents=np.array([3])))
        return -GammaTerm()(ctx)[0, 0, 0]

    assert c == g.c2_gamma
    assert k == pytest.approx((radial_force(s.d_L + h) - radial_force(s.d_L - h)) / (2 * h), rel=1e-6)


def test_the_stability_warning_names_the_limit():
    assert stability_warning(resolve_config("optimize-1")) is None
    text = stability_warning(resolve_config("optimize-1", {"gains.c2_gamma": 25.0}))
    assert "simulation.dt = 0.1" in text and "0.08216" in text


def test_cli_diverged_run_exits_3_and_is_marked(tmp_path, capsys):
    out = tmp_path / "r"
    code = main(["run", "optimize-1", "--out", str(out), "--no-figures", "--set", "gains.c2_gamma=25.0", "--set", "simulation.t_final=10"])
    err = capsys.readouterr().err
    assert code == 3
    assert "warning: simulation.dt" in err and "diverged" in err and "Traceback" not in err
    run = load_run(out)
    assert run.complete and run.diverged and run.metrics[0]["status"] == "diverged"


def _run(out, *extra):
    return main(["run", "polygon-failures", "--out", str(out), "--no-figures", "--set", "simulation.t_final=2", *extra])


def test_a_rerun_removes_temporary_leftovers_and_older_results(tmp_path, capsys):
    out = tmp_path / "r"
    assert _run(out, "--seed", "3", "--seed", "4") == 0
    (out / ".config.tmp-abc.toml").write_text("x")
    (out / ".animation.tmp-1.mp4").write_text("x")
    (out / "figures").mkdir(exist_ok=True)
    (out / "figures" / ".fig.tmp-2.png").write_text("x")
    assert _run(out, "--seed", "5") == 0
    leftovers = [p.name for p in out.rglob("*") if ".tmp-" in p.name]
    assert leftovers == []
    assert load_run(out).seeds == [5]


def test_a_second_writer_fails_clearly_and_changes_nothing(tmp_path, capsys):
    out = tmp_path / "r"
    assert _run(out, "--seed", "1") == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    with run_lock(out):
        assert _run(out, "--seed", "2") == 4
    assert "another flockform process" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


@pytest.fixture()
def run_dir(tmp_path, capsys):
    out = tmp_path / "r"
    assert _run(out, "--seed", "1") == 0
    return out


@pytest.mark.parametrize(
    "damage, fragment",
    [
        (lambda d: (d / "metrics.json").write_text("3"), "metrics.json: expected a JSON object"),
        (lambda d: (d / "metrics.json").write_text("[1, 2]"), "metrics.json: expected a JSON object"),
        (lambda d: (d / "metrics.json").write_text('{"members": 5}'), "'members' must be a list"),
        (lambda d: (d / "meta.json").write_text("[]"), "meta.json: expected a JSON object"),
        (lambda d: (d / "meta.json").write_text("{"), "meta.json: invalid JSON"),
        (lambda d: (d / "config.toml").write_text((d / "config.toml").read_text().replace("n = 8", "n = 12")), "does not match"),
        (lambda d: (d / "config.toml").write_text((d / "config.toml").read_text().replace("c1_alpha = 8.1", "c1_alpha = 7.0")), "differ at gains.c1_alpha"),
        (lambda d: (d / "meta.json").write_text(json.dumps({**json.loads((d / "meta.json").read_text()), "seeds": [9]})), "lists seeds [9]"),
    ],
)
def test_load_run_names_what_is_wrong(run_dir, damage, fragment):
    damage(run_dir)
    with pytest.raises(RunDirError, match=None) as info:
        load_run(run_dir)
    assert fragment in str(info.value)


def test_load_run_names_a_missing_variable(run_dir):
    import xarray as xr

    ds = xr.load_dataset(run_dir / "trajectory.nc", engine="h5netcdf").drop_vars("param_c1_alpha")
    ds.to_netcdf(run_dir / "trajectory.nc", engine="h5netcdf")
    with pytest.raises(ValueError, match="missing variables \\['param_c1_alpha'\\]"):
        load_run(run_dir)


def test_an_interrupted_run_is_reported_and_animate_refuses_it(run_dir, capsys):
    meta = json.loads((run_dir / "meta.json").read_text())
    (run_dir / "meta.json").write_text(json.dumps({**meta, "status": "running"}))
    assert load_run(run_dir).complete is False
    assert main(["animate", str(run_dir)]) == 2
    assert "incomplete" in capsys.readouterr().err
    (run_dir / "trajectory.nc").unlink()
    with pytest.raises(FileNotFoundError, match="interrupted"):
        load_run(run_dir)


finite_gain = st.floats(0.05, 200.0)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    c1a=finite_gain, c2a=finite_gain, c1g=finite_gain, c2g=finite_gain,
    dt=st.floats(0.01, 1.0), n=st.integers(3, 10), init_std=st.floats(0.5, 50.0),
    integrator=st.sampled_from(["euler", "semi-implicit"]),
)
def test_fuzz_no_nan_goes_unreported(c1a, c2a, c1g, c2g, dt, n, init_std, integrator):
    """Valid configurations: every member is finite, or marked diverged with fitness +inf (dense and fused agree)."""
    overrides = {
        "gains.c1_alpha": c1a, "gains.c2_alpha": c2a, "gains.c1_gamma": c1g, "gains.c2_gamma": c2g,
        "simulation.dt": dt, "simulation.t_final": min(30.0, 150 * dt), "agents.n": n, "agents.init_std": init_std,
        "simulation.integrator": integrator,
    }
    r = run_scenario("optimize-1", seeds=[0, 1], overrides=overrides)
    traj = r.trajectory
    assert np.isfinite(traj.q).all() and np.isfinite(traj.p).all()
    for b, m in enumerate(r.metrics):
        if m["status"] == "diverged":
            assert m["fitness_eq15"] == math.inf
        else:
            assert m["status"] == "ok"
            assert all(math.isfinite(v) for v in m.values() if isinstance(v, float)), m
    cfg = r.config
    fused = simulate_batch(initial_state(cfg, [0, 1]), BatchParams.from_params(cfg.controller_params, batch=2), cfg, record_every=1, kernel="fused")
    np.testing.assert_array_equal(fused.diverged, traj.diverged)


def test_resource_bounds_are_the_hand_computed_ones():
    from flockform.errors import ResourceLimitError
    from flockform.scenario.resources import check_resources

    # dense, 2-D, 4 GiB: 8 · N² · (2 + 8) <= 2**32  ->  N <= sqrt(2**32 / 80) = 7327.1
    cfg = resolve_config("polygon-failures", {"agents.n": 7328, "failures.count": 0, "simulation.record_every": 1000, "simulation.backend": "dense"})
    with pytest.raises(ResourceLimitError, match="dense fits at most agents.n = 7327"):
        check_resources(cfg, 1)
    # polygon-failures (N = 8, 1202 frames): 1202 · (8 · 33 + 24) + 8 · 8² · 10 = 351 296 bytes per seed -> 12 226 seeds in 4 GiB
    cfg = resolve_config("polygon-failures")
    per_seed = 1202 * (8 * 33 + 24) + 8 * 64 * 10
    assert per_seed == 351_296 and 2**32 // per_seed == 12_226
    with pytest.raises(ResourceLimitError, match=f"at most {2**32 // per_seed} seeds fit"):
        check_resources(cfg, 2**32 // per_seed + 1)
    check_resources(cfg, 2**32 // per_seed)


def test_closest_pair_per_frame_matches_pdist_when_chunked():
    from scipy.spatial.distance import pdist

    from flockform.metrics.formation import closest_pair_per_frame

    rng = np.random.default_rng(5)
    q = rng.normal(size=(7, 3, 6, 2))
    alive = rng.random((7, 3, 6)) > 0.3
    got = closest_pair_per_frame(q, alive, chunk_bytes=1)  # one frame per chunk
    for t in range(7):
        for b in range(3):
            pts = q[t, b, alive[t, b]]
            want = pdist(pts).min() if len(pts) >= 2 else np.inf
            assert got[t, b] == pytest.approx(want)


def test_the_raw_check_covers_tables_it_was_never_told_about():
    """A table added later (any pydantic model) gets the finite and no-boolean rules with no extra code."""
    from pydantic import BaseModel, Field

    from flockform.scenario.validation import raw_problems

    class Inner(BaseModel):
        gain: float = Field(1.0, gt=0, description="a gain")
        count: int = 1

    class NewTable(BaseModel):
        inner: Inner | None = None
        series: list[float] = []
        pairs: dict[str, tuple[float, float]] = {}
        flag: bool = False

    data = {"inner": {"gain": math.inf, "count": True}, "series": [1.0, math.nan], "pairs": {"x": [0.0, -math.inf]}, "flag": True}
    assert raw_problems(data, NewTable) == [
        "inner.gain: must be a finite number; got inf (a gain; allowed: > 0)",
        "inner.count: must be a number, not a boolean; got true",
        "series[1]: must be a finite number; got nan",
        "pairs.x[1]: must be a finite number; got -inf",
    ]
    assert raw_problems({"inner": {"gain": 2.0}, "series": [1.0], "flag": False}, NewTable) == []
