"""Human-force prediction over the horizon (Paper VI Eqs. 45-47, 76-77)."""

import numpy as np
import pytest

from pandahrc.experiments.mpvi.force_metrics import force_prediction_mae
from pandahrc.mpvi.force_prediction import ForcePredictor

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


def test_eq78_on_a_linear_ramp_constant_error_is_slope_times_lead_and_linear_is_exact():
    # F(t) = a t: after the N_r block means exist, the linear model predicts exactly and the constant
    # one is off by |a| j T at lead j (every prediction time, so the mean is exactly that)
    slope = np.array([3.0, -4.0, 12.0])  # |a| = 13 N/s
    t = np.arange(0.0, 3.0, 1e-3)
    f = t[:, None] * slope
    lin = ForcePredictor("linear", samples=10, sample_period=0.01)
    slopes = np.zeros_like(f)
    for k in range(t.size):
        lin.update(float(t[k]), f[k])
        slopes[k] = lin.slope
    warm = t >= 0.11  # 10 closed blocks of 10 ms
    np.testing.assert_allclose(slopes[warm], np.tile(slope, (int(warm.sum()), 1)), rtol=1e-9)
    leads = 0.1 * np.arange(1, 11)
    mae = force_prediction_mae(t, f, slopes, f, 0.1, 10, window=warm)
    np.testing.assert_allclose(mae["constant"], 13.0 * leads, rtol=1e-9)
    np.testing.assert_allclose(mae["linear"], np.zeros(10), atol=1e-9)
    mae_z = force_prediction_mae(t, f, slopes, f, 0.1, 10, window=warm, axis=2)
    np.testing.assert_allclose(mae_z["constant"], 12.0 * leads, rtol=1e-9)
    np.testing.assert_allclose(mae_z["linear"], np.zeros(10), atol=1e-9)
    # the zero model's error is the mean |F| at the targets: |a| (mean t_k + j T) over the k kept
    kept = [t[: t.size - int(round(100 * j))][warm[: t.size - int(round(100 * j))]] for j in range(1, 11)]
    np.testing.assert_allclose(
        mae["zero"], [13.0 * float(np.mean(tk + 0.1 * j)) for j, tk in enumerate(kept, 1)], rtol=1e-9
    )
    # before the warm-up the slope is zero, so the linear model is the constant one there
    early = (t < 0.1) & (t >= 0.0)
    mae_early = force_prediction_mae(t, f, slopes, f, 0.1, 10, window=early)
    np.testing.assert_allclose(mae_early["linear"], mae_early["constant"], rtol=1e-12)


def test_jerk_model_is_eq77_on_the_acceleration_times_the_effective_mass():
    # p_ddot(t) = c t (jerk c), mass Lambda: r_k = Lambda c; the force itself plays no part in r_k
    jerk = np.array([0.5, -2.0, 1.0])
    mass = np.array([[4.0, 0.3, 0.0], [0.3, 5.0, 0.1], [0.0, 0.1, 6.0]])
    pred = ForcePredictor("jerk", samples=10, sample_period=0.01)
    for k in range(400):
        tk = k * 1e-3
        pred.update(tk, np.full(3, 7.0), acceleration=jerk * tk, mass=mass)
    np.testing.assert_allclose(pred.slope, mass @ jerk, rtol=1e-9)
    np.testing.assert_allclose(pred.predict(np.array([0.5])), [np.full(3, 7.0) + 0.5 * mass @ jerk])
    scalar = ForcePredictor("jerk", samples=10, sample_period=0.001, effective_mass=2.0)
    for k in range(40):
        scalar.update(k * 1e-3, np.zeros(3), acceleration=jerk * k * 1e-3)
    np.testing.assert_allclose(scalar.slope, 2.0 * jerk, rtol=1e-9)
    with pytest.raises(ValueError, match="acceleration"):
        ForcePredictor("jerk").update(0.0, np.zeros(3))
    with pytest.raises(ValueError, match="effective mass"):
        ForcePredictor("jerk").update(0.0, np.zeros(3), acceleration=np.zeros(3))


def test_jerk_model_is_not_a_controller_predictor():
    # the controller does not pass the acceleration, so its parameters refuse the jerk model
    from pandahrc.mpvi.force_prediction import MODELS
    from pandahrc.mpvi.parameters import MpviParameters

    assert "jerk" in MODELS
    assert any("predictor" in r for r in MpviParameters(predictor="jerk").validate())


@pytest.fixture(scope="module")
def force_prediction_short():
    """mpvi_force_prediction_pull shortened to 3 s (+1 s settle): the pull at 0.5 / 1.0 / 1.5 s."""
    from pandahrc.experiments.mpvi.force_prediction import force_prediction
    from pandahrc.scenarios.context import ScenarioContext
    from pandahrc.scenarios.loader import load_scenario

    spec = load_scenario("mpvi_force_prediction_pull")
    spec["duration"] = 3.0
    spec["pull"].update({"engage_time": 0.5, "return_time": 1.0, "release_time": 1.5})
    ctx = ScenarioContext("mpvi_force_prediction_pull", spec, seed=0, progress=False, via="direct")
    return force_prediction(ctx).metrics


def test_force_prediction_scenario_reports_eq78_per_lead(force_prediction_short):
    m = force_prediction_short
    for key in ("force_mae_zero", "force_mae_constant", "force_mae_linear", "force_mae_jerk", "min_h"):
        assert np.isfinite(m[key]), key
    per = m["force_mae_per_step"]
    assert set(per) == {"zero", "constant", "linear", "jerk"}
    assert all(len(v) == 10 for v in per.values())
    for model in ("zero", "constant", "linear", "jerk"):
        assert np.isclose(m[f"force_mae_{model}"], np.mean(per[model]))
    assert m["linear_beats_constant"] == (np.mean(per["linear"]) < np.mean(per["constant"]))
    assert m["linear_better_steps"] == [j + 1 for j in range(10) if per["linear"][j] < per["constant"][j]]
    assert m["offline_linear_matches_law"] is True  # the law's r_k is the evaluated one
    assert m["axis"] == 2
    # the operator pulled along -z (force on the robot) and moved the TCP below its reference
    assert m["peak_pull_force"] > 5.0
    assert m["peak_offset_from_reference"] > 0.02
    assert m["min_h"] >= 0.0 and m["fallbacks"] == 0


@pytest.mark.parametrize(("period", "linear_wins"), [(3.0, False), (12.0, True)])
def test_linear_beats_constant_over_the_horizon_only_on_slow_force_events(period, linear_wins):
    # Eq. 78 over N = f t_max, noise-free half sine of 30 N starting at 2 s: on Eq. 79's (3 s period,
    # 1.5 s event) the 1 s extrapolation overshoots and linear loses the mean over j = 1..10 (it wins
    # the first leads only); on a 4x slower event it wins at every lead
    t = np.arange(0.0, 11.0, 1e-3)
    f = np.zeros((t.size, 3))
    on = (t >= 2.0) & (t <= 2.0 + period / 2)
    f[on, 2] = -30.0 * np.sin(2 * np.pi / period * (t[on] - 2.0))
    lin = ForcePredictor("linear", samples=10, sample_period=0.01)
    slopes = np.zeros_like(f)
    for k in range(t.size):
        lin.update(float(t[k]), f[k])
        slopes[k] = lin.slope
    mae = force_prediction_mae(t, f, slopes, f, 0.1, 10, window=t < 10.0, axis=2)
    assert bool(np.mean(mae["linear"]) < np.mean(mae["constant"])) is linear_wins
    assert mae["linear"][0] < mae["constant"][0]  # the first lead: linear better in both
    assert all(a < b for a, b in zip(mae["linear"], mae["constant"], strict=True)) is linear_wins


def test_slow_drift_away_from_the_path_lets_linear_beat_constant_at_every_lead():
    """mpvi_force_prediction (the paper's drift: a 3 s hand move away, held) shortened to 4 s.

    The grip at 0.5 s overlaps the shortened ramp's avoidance, unlike the full run; the force still
    rises with the displacement through K, so the 1 s extrapolation of its slope beats holding it
    at every lead, and the zero model is the worst at every lead (Fig. 9's ordering).
    """
    from pandahrc.experiments.mpvi.force_prediction import force_prediction
    from pandahrc.scenarios.context import ScenarioContext
    from pandahrc.scenarios.loader import load_scenario

    spec = load_scenario("mpvi_force_prediction")
    assert spec["operator"]["overrides"]["move_duration"] == [3.0, 3.0]
    assert spec["pull"]["return_time"] is None and spec["pull"]["release_time"] is None
    spec["duration"] = 4.0
    spec["pull"]["engage_time"] = 0.5
    # Paper VI's form (the EE point, the obstacle virtual): this is about the predictor, and the
    # shortened ramp's avoidance overlapping the grip is where the hand and a real ball would meet
    spec["protect"]["robot"] = "tcp"
    spec["scene"]["objects"][0]["collide"] = False
    m = force_prediction(
        ScenarioContext("mpvi_force_prediction", spec, seed=0, progress=False, via="direct")
    ).metrics
    per = m["force_mae_per_step"]
    assert m["linear_beats_constant"] and m["linear_better_steps"] == list(range(1, 11))
    assert m["zero_better_than_constant_steps"] == []
    assert all(z > c for z, c in zip(per["zero"], per["constant"], strict=True))
    assert m["force_capped_time"] == 0.0 and m["min_h"] >= 0.0 and m["fallbacks"] == 0
