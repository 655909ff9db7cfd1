"""REC curve and error-metric properties."""

import numpy as np
import pytest

from visrssi.models.evaluate import error_metrics, euclidean_errors, rec_curve


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rec_curve_is_a_monotone_fraction_that_reaches_one_at_the_largest_error(seed):
    errors = np.random.default_rng(seed).gamma(2.0, 0.8, size=257)
    curve = rec_curve(errors, step_m=0.05)
    assert (np.diff(curve["error_m"]) > 0).all()
    assert (np.diff(curve["fraction"]) >= 0).all()
    assert curve["fraction"].between(0, 1).all()
    assert curve["error_m"].iloc[0] == 0
    assert curve["fraction"].iloc[-1] == 1.0
    assert curve["error_m"].iloc[-1] >= errors.max()
    assert curve["fraction"].iloc[-2] < 1.0  # the curve ends at the first threshold reaching 1
    at = curve.iloc[len(curve) // 2]
    assert at["fraction"] == pytest.approx((errors <= at["error_m"]).mean(), abs=1e-6)


def test_rec_curve_of_perfect_predictions_is_one_from_zero():
    curve = rec_curve(np.zeros(5), step_m=0.1)
    assert curve.to_dict("list") == {"error_m": [0.0], "fraction": [1.0]}


def test_error_metrics_match_numpy():
    predicted = np.array([[0.0, 0.0], [3.0, 4.0], [1.0, 1.0], [6.0, 8.0]])
    truth = np.zeros((4, 2))
    errors = euclidean_errors(predicted, truth)
    np.testing.assert_allclose(errors, [0, 5, np.sqrt(2), 10])
    metrics = error_metrics(errors)
    assert metrics["mean_m"] == pytest.approx(errors.mean(), abs=1e-4)
    assert metrics["std_m"] == pytest.approx(errors.std(), abs=1e-4)
    assert metrics["median_m"] == pytest.approx(np.median(errors), abs=1e-4)
    assert metrics["p90_m"] == pytest.approx(np.percentile(errors, 90), abs=1e-4)
    assert metrics["samples"] == 4


def test_no_test_samples_is_a_clear_error():
    with pytest.raises(ValueError, match="test split is empty"):
        error_metrics(np.array([]))
