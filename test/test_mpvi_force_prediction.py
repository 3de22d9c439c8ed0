"""Human-force prediction over the horizon (Paper VI Eqs. 45-47, 76-77)."""

import numpy as np
import pytest

from pandahrc.mpvi.force_prediction import ForcePredictor
from pandahrc.mpvi.scenarios import force_prediction_mae

LEADS = 0.1 * np.arange(10)


def _feed(pred, f, t_end=0.5, dt=1e-3):
    for k in range(int(round(t_end / dt)) + 1):
        pred.update(k * dt, f(k * dt))
    return int(round(t_end / dt)) * dt


def test_zero_and_constant_models():
    ramp = lambda t: np.array([2.0, -1.0, 0.5]) * t + np.array([1.0, 0.0, -3.0])  # noqa: E731
    zero, const = ForcePredictor("zero"), ForcePredictor("constant")
    t = _feed(zero, ramp)
    _feed(const, ramp)
    np.testing.assert_array_equal(zero.predict(LEADS), np.zeros((10, 3)))
    np.testing.assert_array_equal(const.predict(LEADS), np.tile(ramp(t), (10, 1)))
    np.testing.assert_array_equal(const.slope_now(), np.zeros(3))


@pytest.mark.parametrize("period", [0.001, 0.01, 0.02])
def test_linear_model_is_exact_on_a_ramp(period):
    slope = np.array([2.0, -1.0, 0.5])
    ramp = lambda t: slope * t + np.array([1.0, 0.0, -3.0])  # noqa: E731
    lin = ForcePredictor("linear", samples=10, sample_period=period)
    t = _feed(lin, ramp)
    np.testing.assert_allclose(lin.slope, slope, rtol=1e-9)  # block means of a ramp are on a ramp
    np.testing.assert_allclose(lin.predict(LEADS), ramp(t + LEADS[:, None]), rtol=1e-9, atol=1e-12)


def test_slope_is_the_least_squares_fit_of_eq77():
    rng = np.random.default_rng(4)
    lin = ForcePredictor("linear", samples=10, sample_period=0.001)
    ts = np.arange(40) * 1e-3
    values = rng.normal(size=(40, 3))
    for t, v in zip(ts, values, strict=True):
        lin.update(float(t), v)
    fit = np.polyfit(ts[-11:-1], values[-11:-1], 1)[0]  # the N_r samples before the current one
    np.testing.assert_allclose(lin.slope, fit, rtol=1e-9)


def test_slope_waits_for_nr_samples_and_reset_forgets():
    lin = ForcePredictor("linear", samples=10, sample_period=0.001)
    for k in range(10):
        lin.update(k * 1e-3, np.full(3, float(k)))
    np.testing.assert_array_equal(lin.slope, np.zeros(3))  # samples 0..8 closed, 9 still open
    lin.update(10e-3, np.full(3, 10.0))
    np.testing.assert_allclose(lin.slope, np.full(3, 1000.0))
    lin.reset()
    np.testing.assert_array_equal(lin.slope, np.zeros(3))
    np.testing.assert_array_equal(lin.current, np.zeros(3))


def test_refuses_unknown_models_and_bad_windows():
    with pytest.raises(ValueError, match="one of"):
        ForcePredictor("quadratic")
    with pytest.raises(ValueError, match=">= 2"):
        ForcePredictor("linear", samples=1)
    with pytest.raises(ValueError, match="> 0"):
        ForcePredictor("linear", sample_period=0.0)


def test_linear_beats_constant_at_short_leads_on_a_guidance_force_and_mae_of_eq78():
    # the half-sine guidance force of Eq. 79 plus estimate noise: at short leads linear < constant < zero;
    # at 1 s the extrapolation error of the linear model (A w^2 tau^2 / 2) exceeds the constant's (A w tau)
    rng = np.random.default_rng(5)
    t = np.arange(0, 6.0, 1e-3)
    f = np.zeros((t.size, 3))
    on = (t >= 2.0) & (t <= 3.5)
    f[on, 2] = -30.0 * np.sin(2 * np.pi / 3 * (t[on] - 2.0))
    f += rng.normal(size=f.shape) * 0.05
    lin = ForcePredictor("linear", samples=10, sample_period=0.01)
    slopes = np.zeros_like(f)
    for k in range(t.size):
        lin.update(float(t[k]), f[k])
        slopes[k] = lin.slope
    mae = force_prediction_mae(t, f, slopes, f, 0.1, 10, window=(t >= 1.5) & (t <= 3.5))
    assert len(mae["linear"]) == 10
    for j in range(3):
        assert mae["linear"][j] < mae["constant"][j] < mae["zero"][j]
    assert mae["linear"][-1] > mae["constant"][-1]
    # Eq. 78 by hand for the constant model at j = 1
    lag = 100
    keep = ((t >= 1.5) & (t <= 3.5))[:-lag]
    by_hand = np.mean(np.linalg.norm(f[lag:][keep] - f[:-lag][keep], axis=1))
    assert np.isclose(mae["constant"][0], by_hand)
