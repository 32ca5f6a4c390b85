import numpy as np
import pytest
from pydantic import ValidationError

from flockform import BatchParams, ControllerParams, Gains, ShapeParams
from flockform.params import PARAMETER_NAMES


@pytest.mark.parametrize(
    "kwargs,field,fragment",
    [
        ({"eps": 1.0}, "eps", "less than 1"),
        ({"eps": 0.0}, "eps", "greater than 0"),
        ({"h": 1.5}, "h", "less than 1"),
        ({"kappa": 2.0}, "kappa", "less than 2"),
        ({"kappa": 1.0}, "kappa", "greater than 1"),
        ({"d_L": -1.0}, "d_L", "greater than 0"),
        ({"a": 6.0, "b": 5.0}, "a", "0 < a <= b"),
        ({"a_L": 4.0, "b_L": 3.0}, "a_L", "0 < a_L <= b_L"),
    ],
)
def test_shape_validation_names_field_and_range(kwargs, field, fragment):
    with pytest.raises(ValidationError) as err:
        ShapeParams(**kwargs)
    text = str(err.value)
    assert field in text and fragment in text


def test_gains_must_be_positive_and_unknown_kwargs_raise():
    with pytest.raises(ValidationError, match="c1_alpha"):
        Gains(c1_alpha=0.0)
    with pytest.raises(ValidationError, match="c3_alpha"):
        Gains(c3_alpha=1.0)
    with pytest.raises(ValidationError, match="kapa"):
        ShapeParams(kapa=1.1)


def test_frozen():
    g = Gains()
    with pytest.raises(ValidationError):
        g.c1_alpha = 3.0


def test_vector_round_trip():
    p = ControllerParams(gains=Gains(c1_alpha=3.0, c2_gamma=1.5), shape=ShapeParams(a=1.0, b=2.0, h=0.4))
    vec = p.to_vector()
    assert vec.shape == (len(PARAMETER_NAMES),)
    assert ControllerParams().with_vector(vec) == p
    sub = ["c1_alpha", "h"]
    assert np.array_equal(p.to_vector(sub), [3.0, 0.4])
    assert p.with_vector([7.0, 0.5], sub).gains.c1_alpha == 7.0


def test_vector_errors():
    p = ControllerParams()
    with pytest.raises(ValueError, match="unknown parameter"):
        p.to_vector(["nope"])
    with pytest.raises(ValueError, match="shape"):
        p.with_vector([1.0, 2.0], ["a"])
    with pytest.raises(ValidationError, match="eps"):
        p.with_vector([1.5], ["eps"])


def test_batch_params():
    ps = [ControllerParams(gains=Gains(c1_alpha=float(k + 1))) for k in range(3)]
    bp = BatchParams.from_params(ps)
    assert bp.batch_size == 3
    assert np.array_equal(bp.c1_alpha, [1.0, 2.0, 3.0])
    assert BatchParams.from_params(ControllerParams(), batch=4).kappa.shape == (4,)
    with pytest.raises(ValueError, match="batch"):
        BatchParams.from_params(ps, batch=2)
    with pytest.raises(ValueError, match="at least one"):
        BatchParams.from_params([])
