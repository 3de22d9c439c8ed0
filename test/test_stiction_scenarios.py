"""Paper I scenarios, shortened: no joint limit exceeded, realised and commanded."""

import pytest

from pandahrc.experiments.stiction.trajectories import stiction_nullspace_drift
from pandahrc.scenarios.context import ScenarioContext
from pandahrc.scenarios.loader import load_scenario


@pytest.fixture(scope="module")
def exp1_limits():
    """Exp. 1 (alpha = 3, 1 Hz, Eq. 22) for 1.3 s at 1 and 10 ms null-space sampling.

    1.3 s covers the onset at Eq. 18's steepest slope, both velocity-limited peaks, a zero crossing
    where joint 1 would need 0.91 ddq_max, and an end in mid-swing (Eq. 18 stops at 0.95 alpha).
    """
    spec = load_scenario("stiction_nullspace_drift")
    spec["params"].update({"duration": 1.3, "samplings": [0.001, 0.01]})
    out = stiction_nullspace_drift(ScenarioContext("stiction_nullspace_drift", spec, progress=False))
    return out.metrics["limits"]


def test_exp1_short_run_realises_no_joint_limit(exp1_limits):
    m = exp1_limits
    assert m["reflexes"] == 0
    assert m["position_ratio_max"] < 1.0
    assert m["velocity_ratio_max"] < 1.0
    assert m["acceleration_ratio_max"] < 1.0  # 1 ms differences of the measured joint velocity
    assert m["within_limits"]


def test_exp1_short_run_commands_within_the_panda_limits(exp1_limits):
    m = exp1_limits
    assert m["reference_velocity_ratio_max"] < 1.0
    assert m["reference_acceleration_ratio_max"] < 1.0
    assert m["reference_jerk_ratio_max"] < 1.0
    assert m["command_within_limits"]
