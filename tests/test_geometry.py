"""Eq. 8, the polygon spacing."""

import pytest

from flockform import polygon_spacing


@pytest.mark.parametrize("n,d_L,expected", [(31, 5, 1.0117), (10, 5, 3.0902), (12, 5, 2.5882), (3, 5, 8.6603), (5, 5, 5.8779), (6, 5, 5.0)])
def test_eq8_matches_paper_numbers(n, d_L, expected):
    assert polygon_spacing(n, d_L) == pytest.approx(expected, abs=5e-5)


def test_eq8_bad_input():
    with pytest.raises(ValueError, match="n_agents"):
        polygon_spacing(1, 5)
    with pytest.raises(ValueError, match="d_L"):
        polygon_spacing(5, 0)
