"""ContactParameters: the Paper II defaults are valid; every broken rule is reported with its reason."""

import math

import pytest

from pandahrc.contact.parameters import ContactParameters


def test_defaults_are_paper_values_and_valid():
    p = ContactParameters()
    assert (p.N, p.w_min, p.w_max, p.F_th, p.gamma, p.h) == (500, 10.0, 100.0, 0.85, 6.2, 1e-3)
    assert p.validate() == []
    assert p.checked() is p
    assert p.nyquist == 500.0
    assert p.resolution == pytest.approx(2.0)
    # bins k with k / (N h) in [10, 100] Hz: 5 .. 50
    assert list(p.bins) == list(range(5, 51))


@pytest.mark.parametrize(
    ("changes", "needle"),
    [
        ({"w_max": 600.0}, "above the Nyquist frequency 1/(2h) = 500 Hz"),
        ({"w_min": 1.0}, "below 1/(N h) = 2 Hz"),
        ({"N": 1}, "N = 1 < 2"),
        ({"N": 2.5}, "integer"),
        ({"w_min": 50.0, "w_max": 20.0}, "must be below w_max"),
        ({"F_th": 0.0}, "F_th = 0.0 N must be > 0"),
        ({"F_th": -1.0}, "F_th = -1.0 N must be > 0"),
        ({"gamma": 0.0}, "gamma = 0.0 must be > 0"),
        ({"F_th": math.nan}, "F_th must be a finite number"),
        ({"w_max": math.inf}, "w_max must be a finite number"),
        ({"mode": "magic"}, "mode 'magic' is not one of"),
        ({"h": 0.0}, "sample period h = 0.0 s must be > 0"),
        ({"cos_collision": 1.5}, "cos_collision = 1.5 must be in [-1, 1]"),
        ({"onset_tolerance": -0.1}, "onset_tolerance"),
        ({"release_hold": -1.0}, "release_hold"),
        ({"tool_radius": 0.0}, "tool_radius = 0.0 m must be > 0"),
        ({"stop_rate": -1.0}, "stop_rate = -1.0 must be >= 0 (0 switches the test off)"),
        ({"energy_threshold": -0.1}, "energy_threshold = -0.1 must be >= 0"),
        ({"moment_threshold": -0.1}, "moment_threshold = -0.1 must be >= 0"),
        ({"rise_factor": -2.0}, "rise_factor = -2.0 must be >= 0"),
        ({"stop_window": 1e-4}, "stop_window = 0.0001 s must be at least one sample"),
        ({"energy_window": 0.0}, "energy_window = 0.0 s must be at least one sample"),
        ({"rise_lag": 0.5}, "rise_lag = 0.5 s must not exceed rearm_settle = 0.2 s"),
        ({"rearm_settle": -1.0}, "rearm_settle = -1.0 s must be >= 0"),
    ],
)
def test_each_rule_gives_its_reason(changes, needle):
    p = ContactParameters().with_values(**changes)
    reasons = p.validate()
    assert any(needle in r for r in reasons), reasons
    with pytest.raises(ValueError, match=r".+") as info:
        p.checked()
    assert needle in str(info.value)


def test_band_without_a_bin_is_refused():
    # N = 10 at 1 kHz: bins every 100 Hz; [120, 180] Hz contains none
    p = ContactParameters(N=10, w_min=120.0, w_max=180.0, onset_lookback=0.005)
    assert any("no DFT bin" in r for r in p.validate())


def test_several_reasons_at_once():
    reasons = ContactParameters(w_min=1.0, w_max=700.0, F_th=-1.0).validate()
    assert len(reasons) == 3
    assert any("Nyquist" in r for r in reasons)
    assert any("1/(N h)" in r for r in reasons)
    assert any("F_th" in r for r in reasons)


def test_window_length_sets_the_lowest_frequency():
    assert ContactParameters(N=100).validate() == []  # 1/(N h) = 10 Hz = w_min exactly
    assert any("below 1/(N h) = 10.101 Hz" in r for r in ContactParameters(N=99).validate())


def test_from_mapping_types_and_unknown_keys():
    p = ContactParameters.from_mapping({"N": 250, "F_th": "0.5", "mode": "robust", "w_min": 4})
    assert (p.N, p.F_th, p.mode, p.w_min) == (250, 0.5, "robust", 4.0)
    with pytest.raises(ValueError, match="unknown contact parameter"):
        ContactParameters.from_mapping({"Fth": 1.0})
    with pytest.raises(ValueError, match="Nyquist"):
        ContactParameters.from_mapping({"w_max": 501})


def test_mode_dependent_derived_values():
    paper = ContactParameters(release_hold=0.05, merge_window=0.02)
    robust = paper.with_values(mode="robust")
    assert paper.hold_samples == 1 and paper.merge_ns is None  # Algorithm 1 as printed
    assert robust.hold_samples == 50 and robust.merge_ns == 20_000_000
