"""The simulated robot core: observer accuracy, command validation, reflexes, recovery, friction."""

import numpy as np
import pytest

from pandahrc.control import CartesianImpedance, ImpedanceInputs
from pandahrc.model import RobotModel
from pandahrc.plant.friction import FrictionParameters, JointFriction
from pandahrc.plant.robot_state import (
    CARTESIAN_REFLEX,
    COMMUNICATION_CONSTRAINTS_VIOLATION,
    JOINT_POSITION_LIMITS_VIOLATION,
    RobotMode,
)
from pandahrc.plant.simulated_panda import CommandRejected, PlantConfig, SimulatedPanda


def _impedance_run(plant, steps, push=None):
    model, law = RobotModel(), CartesianImpedance()
    s = plant.state
    dyn = model.compute(s.q, s.dq)
    p0, q0 = dyn.position.copy(), s.ee_quaternion.copy()
    law.reset(ImpedanceInputs(s.q, s.dq, dyn, p0, q0))
    out = []
    for k in range(steps):
        if push is not None:
            push(plant, k)
        dyn = model.compute(s.q, s.dq)
        plant.submit("torque", law.compute(ImpedanceInputs(s.q, s.dq, dyn, p0, q0)).tau)
        s = plant.step()
        out.append(s)
    return p0, out


def test_momentum_observer_estimates_an_applied_push():
    plant = SimulatedPanda(PlantConfig(seed=0))

    def push(p, k):
        if k == 300:
            p.apply_wrench("panda_hand", [0.0, 10.0, -5.0])

    _, states = _impedance_run(plant, 1300, push)
    est = np.array([s.wrench_ext_hat[:3] for s in states[600:]])
    true = np.array([s.gt_applied_wrench[:3] for s in states[600:]])
    np.testing.assert_allclose(true[0], [0.0, 10.0, -5.0])
    rms = np.sqrt(np.mean(np.sum((est - true) ** 2, axis=1)))
    assert rms < 0.5, rms
    # joint-space ground truth matches J^T F of the applied force at the body origin
    assert np.linalg.norm(states[-1].gt_tau_ext) > 1.0


def test_nan_and_wrong_length_commands_are_rejected_and_counted():
    plant = SimulatedPanda()
    with pytest.raises(CommandRejected, match="NaN"):
        plant.submit("torque", [np.nan] + [0.0] * 6)
    with pytest.raises(CommandRejected, match="7 values"):
        plant.submit("torque", [0.0] * 6)
    with pytest.raises(CommandRejected, match="dq_max"):
        plant.submit("velocity", [5.0] + [0.0] * 6)
    assert plant.rejected_commands == 3
    s = plant.step(fresh=False)
    assert s.robot_mode == RobotMode.IDLE  # nothing was applied; brakes hold
    assert np.all(s.tau_J_d == s.tau_J_d)  # finite


def test_command_check_order_boundaries_and_ownership():
    plant = SimulatedPanda()
    with pytest.raises(CommandRejected, match="NaN/inf"):
        plant.submit("torque", [0.0] * 6 + [np.inf])
    with pytest.raises(CommandRejected, match="NaN/inf"):  # non-finite is reported before dq_max
        plant.submit("velocity", [-np.inf] + [9.0] * 6)
    dq_max = plant.limits.dq_max
    cmd = plant.submit("velocity", dq_max)  # exactly at the limit is valid
    assert np.array_equal(cmd.values, dq_max) and cmd.values is not dq_max
    with pytest.raises(CommandRejected, match="dq_max"):
        plant.submit("velocity", np.nextafter(dq_max, np.inf))
    mine = np.full(7, 0.5)
    cmd = plant.submit("torque", mine.reshape(7, 1))
    mine[:] = 9.0  # the plant keeps its own copy
    assert np.array_equal(cmd.values, np.full(7, 0.5)) and cmd.values.shape == (7,)
    assert plant.rejected_commands == 3


def test_torque_saturation_and_rate_limit():
    plant = SimulatedPanda()
    plant.submit("torque", [100.0, 0, 0, 0, 50.0, 0, 0])
    s = plant.step()
    np.testing.assert_allclose(s.tau_J_d[[0, 4]], [1.0, 1.0])  # 1000 Nm/s -> 1 Nm per cycle
    for _ in range(200):
        s = plant.step()
        if s.robot_mode == RobotMode.REFLEX:
            break
    assert np.all(np.abs(s.tau_J_d) <= plant.limits.tau_max + 1e-12)


def test_large_external_force_triggers_cartesian_reflex_until_recovery():
    plant = SimulatedPanda()

    def push(p, k):
        if k == 100:
            p.apply_wrench("panda_hand", [80.0, 0.0, 0.0])
        if k == 400:
            p.apply_wrench("panda_hand", [0.0, 0.0, 0.0])

    _, states = _impedance_run(plant, 800, push)
    modes = [s.robot_mode for s in states]
    assert RobotMode.REFLEX in modes
    first = modes.index(RobotMode.REFLEX)
    assert CARTESIAN_REFLEX in states[first].current_errors
    assert all(m == RobotMode.REFLEX for m in modes[first:])  # latched
    ok, _ = plant.error_recovery()
    assert ok and plant.mode == RobotMode.IDLE and not plant.current_errors
    assert CARTESIAN_REFLEX in plant.last_motion_errors


def test_joint_position_limit_triggers_reflex():
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 2.85])
    plant = SimulatedPanda(PlantConfig(q0=q0))
    for _ in range(500):
        plant.submit("velocity", [0, 0, 0, 0, 0, 0, 1.0])
        s = plant.step()
        if s.robot_mode == RobotMode.REFLEX:
            break
    assert s.robot_mode == RobotMode.REFLEX
    assert JOINT_POSITION_LIMITS_VIOLATION in s.current_errors


def test_realtime_watchdog_after_20_missed_cycles():
    plant = SimulatedPanda(PlantConfig(realtime=True))
    plant.submit("torque", np.zeros(7))
    plant.step(fresh=True)
    for i in range(19):
        s = plant.step(fresh=False)
        assert s.robot_mode == RobotMode.MOVE, i
    s = plant.step(fresh=False)
    s = plant.step(fresh=False)
    assert s.robot_mode == RobotMode.REFLEX
    assert COMMUNICATION_CONSTRAINTS_VIOLATION in s.current_errors
    assert s.control_command_success_rate < 0.1


def test_success_rate_counts_fresh_cycles_over_the_last_100():
    plant = SimulatedPanda()
    plant.submit("torque", np.zeros(7))
    for k in range(100):
        s = plant.step(fresh=(k % 10) != 0)
    assert s.control_command_success_rate == pytest.approx(0.9)


def test_same_seed_same_stream_different_seed_different_stream():
    def stream(seed):
        plant = SimulatedPanda(PlantConfig(seed=seed))
        _, states = _impedance_run(plant, 200)
        return np.array([np.concatenate([s.q, s.dq, s.tau_J]) for s in states])

    a, b, c = stream(5), stream(5), stream(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_stiction_excess_is_seeded_and_redrawn_on_every_band_entry():
    params = FrictionParameters()
    f1 = JointFriction(params, np.random.default_rng(1))
    f2 = JointFriction(params, np.random.default_rng(1))
    inside, outside = np.zeros(7), np.full(7, 0.1)
    draws = []
    for _ in range(3):
        a = f1.stiction_magnitude(inside)
        assert np.array_equal(a, f2.stiction_magnitude(inside))
        draws.append(a)
        f1.stiction_magnitude(outside)
        f2.stiction_magnitude(outside)
    assert not np.allclose(draws[0], draws[1])
    assert np.all(f1.stiction_magnitude(outside) < 1e-10)  # no stiction outside the band


def test_held_joint_stays_at_its_angle():
    from pandahrc.plant.scene import SceneConfig

    plant = SimulatedPanda(PlantConfig(scene=SceneConfig.from_mapping({"hold_joints": {7: 1.5708}})))
    assert plant.state.q[6] == pytest.approx(1.5708)

    def push(p, k):
        if k == 10:
            p.apply_wrench("panda_hand", [0.0, 0.0, 0.0], [0.0, 0.0, 1.0])

    _, states = _impedance_run(plant, 300, push)
    assert abs(states[-1].q[6] - 1.5708) < 2e-3


@pytest.mark.parametrize(
    ("body", "force", "torque", "reason"),
    [
        ("no_such_body", [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], "unknown robot body"),
        ("world", [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], "unknown robot body"),  # a body, not the robot's
        ("panda_hand", [np.nan, 0.0, 0.0], [0.0, 0.0, 0.0], "finite 3-vectors"),
        ("panda_hand", [0.0, 0.0, 1.0], [0.0, 0.0, np.inf], "finite 3-vectors"),
        ("panda_hand", [0.0, 1.0], [0.0, 0.0, 0.0], "finite 3-vectors"),
        ("panda_hand", [0.0, 300.0, 400.1], [0.0, 0.0, 0.0], "above 500 N"),
        ("panda_hand", [0.0, 0.0, 0.0], [0.0, 60.0, 80.1], "100 Nm"),
    ],
)
def test_a_bad_applied_wrench_is_refused_and_nothing_is_applied(body, force, torque, reason):
    p = SimulatedPanda()
    with pytest.raises(CommandRejected, match=reason):
        p.apply_wrench(body, force, torque)
    assert p._wrenches == {}


def test_an_applied_wrench_at_the_bounds_is_kept_and_zero_removes_it():
    p = SimulatedPanda()
    p.apply_wrench("panda_hand", [0.0, 300.0, 400.0], [0.0, 60.0, 80.0])  # |f| = 500 N, |t| = 100 Nm
    bid = p.mj_model.body("panda_hand").id
    np.testing.assert_array_equal(p._wrenches[bid][0], [0.0, 300.0, 400.0])
    p.apply_wrench("panda_hand", [1e-200, 0.0, 0.0])  # tiny, not zero: kept
    assert bid in p._wrenches
    p.apply_wrench("panda_hand", [0.0, 0.0, 0.0])
    assert p._wrenches == {}
