import numpy as np
import pytest
from sklearn import metrics as skm

from pplc.metrics import per_column, regression_metrics


@pytest.mark.parametrize("k", [1, 3, 7])
def test_matches_scikit_learn_per_column_and_averaged(k):
    rng = np.random.default_rng(k)
    y = rng.normal(size=(200, k)) * rng.uniform(0.5, 5, k)
    p = y + rng.normal(size=(200, k)) * 0.3 + 0.1
    cols = per_column(y, p)
    np.testing.assert_allclose(cols["mae"], skm.mean_absolute_error(y, p, multioutput="raw_values"))
    np.testing.assert_allclose(cols["rmse"], np.sqrt(skm.mean_squared_error(y, p, multioutput="raw_values")))
    np.testing.assert_allclose(cols["r2"], skm.r2_score(y, p, multioutput="raw_values"))
    np.testing.assert_allclose(cols["evs"], skm.explained_variance_score(y, p, multioutput="raw_values"))
    avg = regression_metrics(y, p)
    assert avg["r2"] == pytest.approx(skm.r2_score(y, p))
    assert avg["evs"] == pytest.approx(skm.explained_variance_score(y, p))
    assert avg["mae"] == pytest.approx(skm.mean_absolute_error(y, p))


def test_r2_and_evs_differ_under_bias():
    y = np.arange(10.0)
    m = regression_metrics(y, y + 2.0)  # a constant bias: EVS ignores it, R² does not
    assert m["evs"] == pytest.approx(1.0)
    assert m["r2"] < 0.9
    assert m["mae"] == pytest.approx(2.0) and m["rmse"] == pytest.approx(2.0)


def test_constant_target_follows_scikit_learn():
    y = np.ones(5)
    assert regression_metrics(y, y)["r2"] == skm.r2_score(y, y) == 1.0
    assert regression_metrics(y, y + 1)["r2"] == skm.r2_score(y, y + 1) == 0.0


def test_shape_mismatch_rejected():
    with pytest.raises(ValueError):
        regression_metrics(np.ones(3), np.ones(4))


def test_a_column_constant_up_to_rounding_scores_like_a_constant_one():
    """A flag that never changes in the held-out part, after standardisation: not R² = −1e29."""
    from pplc.metrics import per_column

    rng = np.random.default_rng(0)
    flag = np.full(500, -0.0847) + rng.normal(0, 1e-17, 500)  # (0 − mean) / std, with rounding error
    pred = flag + rng.normal(0, 0.01, 500)
    m = per_column(flag, pred)
    assert m["r2"][0] == 0.0 and m["evs"][0] == 0.0  # scikit-learn: imperfect prediction of a constant
    exact = per_column(flag, flag)
    assert exact["r2"][0] == 1.0
