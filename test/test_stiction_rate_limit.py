"""Velocity commands within the Panda's velocity, acceleration and jerk limits (rate_limit.py)."""

import math

import numpy as np
import pytest

from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import PANDA_LIMITS
from pandahrc.stiction.nullspace import NullSpaceMotion, NullSpaceSettings
from pandahrc.stiction.rate_limit import (
    DT,
    CommandLimits,
    JointRateLimiter,
    NullSpaceScaleLimiter,
    braking_rate,
)

Q_EXP1 = np.array([0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.0])
LIMITS = CommandLimits.from_limits(velocity_scale=0.9, acceleration_scale=0.85, jerk_scale=0.9)
TOL = 1e-9


def _check_within(commands: np.ndarray, limits: CommandLimits) -> None:
    """Every row within the velocity limit, every 1 ms rate and rate-of-rate within theirs."""
    rate = np.diff(commands, axis=0) / DT
    jerk = np.diff(rate, axis=0) / DT
    assert np.max(np.abs(commands) / limits.velocity) <= 1.0 + TOL
    assert np.max(np.abs(rate) / limits.acceleration) <= 1.0 + TOL
    assert np.max(np.abs(jerk) / limits.jerk) <= 1.0 + TOL


def test_braking_rate_covers_the_distance_and_is_dead_beat_for_small_ones():
    d = np.array([-2.0, -1e-3, 0.0, 1e-9, 0.5, 3.0])
    J = 1875.0
    r = braking_rate(d, J)
    np.testing.assert_allclose(r * DT + r * np.abs(r) / (2.0 * J), d, atol=1e-12)
    assert braking_rate(1e-9, J) == pytest.approx(1e-9 / DT, rel=1e-3)


def test_joint_limiter_passes_a_feasible_target_exactly():
    lim = JointRateLimiter(LIMITS)
    t = np.arange(2000) * DT
    target = 0.3 * np.sin(2 * np.pi * t)[:, None] * np.linspace(0.2, 1.0, 7)  # smooth, well inside
    target -= target[0]
    out = []
    for row in target:
        cmd, limited = lim.step(row)
        assert not limited
        out.append(cmd)
    np.testing.assert_array_equal(np.asarray(out), target)


def test_joint_limiter_steps_and_saturation_stay_within_limits_without_overshoot():
    lim = JointRateLimiter(LIMITS)
    targets = np.zeros((1500, 7))
    targets[10:700] = 0.5  # a velocity step: acceleration and jerk limited, then settles on 0.5
    targets[700:] = 5.0  # beyond the velocity limit: braked onto it
    out = np.asarray([lim.step(row)[0] for row in targets])
    _check_within(out, LIMITS)
    first = out[10:700]
    assert np.max(first) <= 0.5 + 1e-9  # no overshoot of the step
    np.testing.assert_allclose(first[-1], 0.5, atol=1e-12)  # reached it
    np.testing.assert_allclose(out[-1], LIMITS.velocity, atol=1e-9)  # sits on the velocity limit


def test_nullspace_scale_follows_eq18_within_limits_and_stays_in_the_null_space():
    """Exp. 1 (alpha = 3, 1 Hz, Eq. 22) asks joint 1 for 0.91 ddq_max, 0.99 dq_max, 1.8x jerk at onset."""
    model = RobotModel()
    ns = NullSpaceMotion(NullSpaceSettings(alpha=3.0, period=1.0))
    ns.reset(0.0, 1.0)
    shaper = NullSpaceScaleLimiter(LIMITS)
    q = Q_EXP1.copy()
    mpc = np.zeros(7)
    commands, targets, scales, twist = [], [], [], []
    n_prev, n_rate = None, np.zeros(7)
    for k in range(2300):  # the sine over [0, 2 s], then 0: brought to rest
        t = k * DT
        J = model.jacobian(q)
        out = ns.compute(t, J)
        if n_prev is not None:
            n_rate = (out.unit - n_prev) / DT
        n_prev = out.unit
        target = ns.scale(t) if t <= 2.0 else 0.0
        s = shaper.step(target, out.unit, n_rate, mpc)
        cmd = mpc + out.unit * s
        twist.append(np.linalg.norm(J @ cmd))
        commands.append(cmd)
        targets.append(target)
        scales.append(s)
        q = q + cmd * DT
    commands = np.asarray(commands)
    _check_within(commands, LIMITS)
    assert max(twist) < 1e-10  # a scaled unit null-space vector: no EE twist (Eq. 15)
    scales, targets = np.asarray(scales), np.asarray(targets)
    # where Eq. 18 is feasible (after a peak held below the velocity limit, before the zero crossing
    # where joint 1 would need 0.91 ddq_max) it is followed exactly
    phase = np.arange(len(scales)) * DT % 0.5
    mid = (phase > 0.34) & (phase < 0.44) & (np.arange(len(scales)) * DT < 2.0)
    np.testing.assert_allclose(scales[mid], targets[mid], atol=1e-9)
    # held below the velocity limit at the peaks, and at rest at the end
    assert np.max(np.abs(scales)) < 3.0
    assert abs(scales[-1]) < 1e-9 and shaper.rate == pytest.approx(0.0, abs=1e-6)


def test_nullspace_scale_leaves_the_mpc_its_share():
    """An MPC command accelerating joint 1 at 0.6 ddq_max: the sum stays within the acceleration limit."""
    model = RobotModel()
    n = NullSpaceMotion(NullSpaceSettings(alpha=3.0, period=1.0))
    n.reset(0.0, 1.0)
    unit = n.compute(0.0, model.jacobian(Q_EXP1)).unit
    shaper = NullSpaceScaleLimiter(LIMITS)
    a_mpc = np.zeros(7)
    a_mpc[0] = 0.6 * PANDA_LIMITS.ddq_max[0]
    commands = []
    for k in range(300):
        t = k * DT
        # the MPC ramps its acceleration in within the jerk limit, then holds it
        mpc = a_mpc * (t * t / 0.02 if t < 0.01 else t - 0.005)
        s = shaper.step(3.0 * math.sin(2 * math.pi * t), unit, np.zeros(7), mpc)
        commands.append(mpc + unit * s)
    _check_within(np.asarray(commands), LIMITS)


def test_command_limits_refuse_bad_scales():
    with pytest.raises(ValueError, match="acceleration_scale"):
        CommandLimits.from_limits(acceleration_scale=1.5)
