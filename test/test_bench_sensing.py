"""``pandahrc bench sensing``: the calibration figures per profile, keyed profiles.<name>.<figure>."""

from __future__ import annotations

import json

import pytest

from pandahrc.cli.main import main
from pandahrc.experiments.sensing import CONFIGURATIONS


@pytest.mark.slow
def test_figures_of_two_profiles_side_by_side(tmp_path, capsys):
    out = tmp_path / "sensing.json"
    args = ["bench", "sensing", "--profiles", "ideal", "panda_measured", "--episodes", "1", "--no-friction"]
    assert main([*args, "--seed", "3", "--json", str(out)]) == 0
    summary = json.loads(out.read_text())
    assert summary["benchmark"] == "sensing" and summary["seed"] == 3
    profiles = summary["profiles"]
    assert list(profiles) == ["ideal", "panda_measured"]
    ideal, measured = profiles["ideal"], profiles["panda_measured"]
    for figures in (ideal, measured):
        assert len(figures["free_motion_band_amplitude"]) == 3  # x, y, z [N]
        assert figures["free_motion_band_amplitude_max"] == max(figures["free_motion_band_amplitude"])
        assert set(figures["estimate_error"]) == set(CONFIGURATIONS)
        assert "friction_std_near_zero" not in figures  # --no-friction
    # the ideal plant's band is its 0.02 Nm torque noise; the measured robot's is an order larger
    assert ideal["free_motion_band_amplitude_max"] < 0.05
    assert measured["free_motion_band_amplitude_max"] > 5 * ideal["free_motion_band_amplitude_max"]
    # the model error biases the held robot's estimate in free space (ground truth zero there)
    worst = max(v["static"] for v in measured["estimate_error"].values())
    assert worst > 3 * max(v["static"] for v in ideal["estimate_error"].values())
    assert ideal["sources"] == {} and "calibration" in measured["sources"]
    assert "panda_measured: free-motion band amplitude" in capsys.readouterr().out


def test_unknown_profile_is_refused(tmp_path, capsys):
    code = main(["bench", "sensing", "--profiles", "perfect", "--json", str(tmp_path / "x.json")])
    assert code == 2
    assert "unknown sensing profiles ['perfect']" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()


def test_episode_count_must_be_positive(tmp_path):
    with pytest.raises(SystemExit):
        main(["bench", "sensing", "--episodes", "0", "--json", str(tmp_path / "x.json")])
