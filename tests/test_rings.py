"""Ring planner (eqs. 8, 11–13) against Table 3 and reading 8, docs/readings.md."""

import numpy as np
import pytest

from flockform.cli import main
from flockform.rings import RingPlanError, plan_rings

# Table 3 of the paper: first-ring count, κ, d_ε, counts of rings 2–4, d, d_L2–d_L4, N
TABLE3 = {
    "triangle": (3, 1.07, 1.5, [11, 18, 26], 8.6603, [15.3696, 24.9362, 35.9237], 58),
    "pentagon": (5, 1.09, 0.9, [14, 22, 31], 5.8779, [13.2074, 20.6509, 29.0499], 72),
    "hexagon": (6, 1.1, 1.0, [14, 22, 30], 5.0, [11.2349, 17.5667, 23.9169], 72),
}


@pytest.mark.parametrize("case", sorted(TABLE3))
def test_plan_from_counts_reproduces_table3(case):
    first, kappa, d_eps, counts, d, radii, total = TABLE3[case]
    plan = plan_rings(first, 5.0, counts=counts, kappa=kappa, d_eps=d_eps)
    assert plan.spacing == pytest.approx(d, abs=5e-5)
    np.testing.assert_allclose(plan.radii, [5.0, *radii], atol=5e-5)
    assert plan.total == total
    np.testing.assert_allclose(plan.ring_spacing, d, atol=5e-5)


@pytest.mark.parametrize("case", sorted(TABLE3))
def test_plan_from_table3_radii_recovers_the_counts(case):
    first, kappa, d_eps, counts, _, radii, total = TABLE3[case]
    plan = plan_rings(first, 5.0, radii=radii, kappa=kappa, d_eps=d_eps)
    assert list(plan.counts) == [first, *counts]
    assert plan.total == total


def test_triangle_first_cutoff_is_8_5():
    # reading 8, docs/readings.md: d_L1 cos(π/3) + (√3/2)·8.6603 − 1.5 = 2.5 + 7.5 − 1.5
    plan = plan_rings(3, 5.0, counts=[11, 18, 26], kappa=1.07, d_eps=1.5)
    assert plan.cutoffs[0] == pytest.approx(8.5, abs=1e-9)
    assert plan.cutoffs.shape == (3,)  # the last ring has no cut-off (eq. 9)
    assert np.all((plan.cutoffs > plan.radii[:-1]) & (plan.cutoffs < plan.radii[1:]))


def test_assumption4_violation_names_both_rings_and_the_numbers():
    # κ = 1.2: r = 10.3923 is not below the ring 1–2 gap 15.3696 − 5 = 10.3696
    with pytest.raises(RingPlanError) as err:
        plan_rings(3, 5.0, counts=[11, 18, 26], kappa=1.2, d_eps=1.5)
    msg = str(err.value)
    assert "Assumption 4" in msg and "ring 1 and ring 2" in msg
    assert "10.3923" in msg and "10.3696" in msg


def test_assumption4_checks_outer_gaps_too():
    # κ = 1.15: r = 9.9593 passes the first gap (10.3696) but not the second (9.5666)
    with pytest.raises(RingPlanError, match="ring 2 and ring 3"):
        plan_rings(3, 5.0, counts=[11, 18, 26], kappa=1.15, d_eps=1.5)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"counts": [11], "radii": [15.0]}, "exactly one"),
        ({}, "exactly one"),
        ({"counts": [11, 1]}, "integers >= 2"),
        ({"radii": [25.0, 15.0]}, "increase outwards"),
        ({"counts": [11, 18], "d_eps": 5.0}, "ring 1: cut-off"),
        ({"counts": [11, 18], "d_eps": 0.0}, "d_eps must be > 0"),
        ({"counts": [11, 18], "kappa": 2.0}, "kappa"),
    ],
)
def test_bad_arguments_raise_one_clear_error(kwargs, fragment):
    args = {"kappa": 1.07, "d_eps": 1.5} | kwargs
    with pytest.raises(RingPlanError, match=fragment):
        plan_rings(3, 5.0, **args)


def test_cli_prints_the_table(capsys):
    code = main(["plan-rings", "--first", "3", "--radius", "5", "--counts", "11,18,26", "--kappa", "1.07", "--d-eps", "1.5"])
    out = capsys.readouterr().out
    assert code == 0
    for number in ("8.6603", "15.3696", "24.9362", "35.9237", "8.5000", "N = 58"):
        assert number in out


def test_cli_accepts_radii(capsys):
    code = main(["plan-rings", "--first", "6", "--radius", "5", "--radii", "11.2349,17.5667,23.9169", "--kappa", "1.1", "--d-eps", "1", "--json"])
    out = capsys.readouterr().out
    assert code == 0
    assert '"total": 72' in out


@pytest.mark.parametrize(
    "argv",
    [
        ["--counts", "11,18,26", "--kappa", "1.2"],
        ["--counts", "11,x"],
        ["--counts", "11", "--radii", "15"],
    ],
)
def test_cli_bad_input_exits_2_with_one_line(capsys, argv):
    code = main(["plan-rings", "--first", "3", "--radius", "5", *argv])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error:") and err.count("\n") == 1
