"""hardware_node on real DDS: bad commands refused and counted, watchdog, reflex and recovery."""

import math
import time

import numpy as np
from conftest import spin_until
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from pandahrc.model.limits import JOINT_NAMES
from pandahrc.nodes.composition import make_executor, spin_paced
from pandahrc.nodes.hardware_node import HardwareNode
from pandahrc.plant.robot_state import RobotMode
from pandahrc.ros import topics
from pandahrc.ros.transport import STATE_QOS


def _hw(**params):
    return HardwareNode(
        parameter_overrides=[Parameter(k, value=v) for k, v in params.items()], use_global_arguments=False
    )


def test_lockstep_nan_command_refused_counted_and_never_applied(ros):
    hw = _hw()
    node = ros.create_node("tester")
    pub = node.create_publisher(JointState, topics.TORQUE_COMMAND, STATE_QOS)
    statuses = []
    node.create_subscription(DiagnosticStatus, topics.HARDWARE_STATUS, statuses.append, STATE_QOS)
    sent = {"n": 0}

    def answer(msg: JointState) -> None:
        cmd = JointState(name=list(JOINT_NAMES))
        cmd.header.stamp = msg.header.stamp
        # every other state gets a NaN command, the others a valid small one
        cmd.effort = [math.nan] + [0.0] * 6 if sent["n"] % 2 else [0.05] * 7
        sent["n"] += 1
        pub.publish(cmd)

    node.create_subscription(JointState, topics.JOINT_STATES, answer, STATE_QOS)
    ex = make_executor()
    ex.add_node(hw)
    ex.add_node(node)
    assert spin_until(ex, lambda: hw.plant.time_ns >= 200_000_000, 20.0)
    assert hw.rejected >= 99
    assert np.all(np.isfinite(hw.plant.state.tau_J_d))
    assert np.all(np.abs(hw.plant.state.tau_J_d) <= 0.05 + 1e-12)
    assert hw.plant.state.control_command_success_rate < 0.6  # refused cycles count as misses
    assert spin_until(
        ex,
        lambda: any(kv.key == "rejected_commands" and int(kv.value) > 0 for s in statuses for kv in s.values),
        5.0,
    )
    for n in (hw, node):
        ex.remove_node(n)
        n.destroy_node()


def test_realtime_watchdog_reflex_and_error_recovery_service(ros):
    from pandahrc.nodes.cartesian_impedance_controller import CartesianImpedanceControllerNode

    hw = _hw(clock_mode="realtime", autostart=False)
    ctrl = CartesianImpedanceControllerNode(use_global_arguments=False)
    node = ros.create_node("tester")
    client = node.create_client(Trigger, topics.ERROR_RECOVERY)
    ex = make_executor()
    for n in (hw, ctrl, node):
        ex.add_node(n)
    assert spin_until(
        ex,
        lambda: (
            hw.pub_joint_states.get_subscription_count() >= 1
            and hw.count_publishers(topics.TORQUE_COMMAND) >= 1
        ),
        5.0,
    )
    hw.start()
    end = time.monotonic() + 0.5
    # a live controller for 0.5 s of wall-clock 1 kHz cycles ...
    spin_paced(ex, [hw], until=lambda: time.monotonic() > end)
    assert hw.cycles > 50  # how many depends on the machine's load; the fraction answered does not
    assert hw.fresh_cycles > 0.5 * hw.cycles
    # ... then the controller dies: 20 ms without a fresh command is a communication violation
    ex.remove_node(ctrl)  # no longer spun: it stops answering
    end = time.monotonic() + 3.0
    spin_paced(ex, [hw], until=lambda: hw.plant.mode == RobotMode.REFLEX or time.monotonic() > end)
    assert hw.plant.mode == RobotMode.REFLEX
    assert "communication_constraints_violation" in hw.plant.current_errors
    assert client.wait_for_service(timeout_sec=5.0)
    fut = client.call_async(Trigger.Request())
    assert spin_until(ex, fut.done, 5.0)
    assert fut.result().success
    assert hw.plant.mode == RobotMode.IDLE and not hw.plant.current_errors
    for n in (hw, node):
        ex.remove_node(n)
        n.destroy_node()
    ctrl.destroy_node()


def test_startup_parameter_out_of_range_is_refused(ros):
    import pytest

    with pytest.raises(ValueError, match="observer_gain"):
        _hw(observer_gain=-5.0)
    with pytest.raises(ValueError, match="clock_mode"):
        _hw(clock_mode="fast")


def test_skipped_cycles_count_only_while_a_controller_is_connected(ros):
    hw = _hw(clock_mode="realtime", autostart=False)
    hw.skip_cycles(7)  # no controller yet: the robot is only read, nothing to skip
    assert hw.run_stats()["cycles_skipped"] == 0 and hw.late_ticks == 0
    hw.cycles = 1  # a controller answered once: the loop is running
    hw.skip_cycles(7)
    hw.skip_cycles(3)
    stats = hw.run_stats()
    assert stats["cycles_skipped"] == 10 and stats["late_ticks"] == 2
    hw.paused = True  # a paused simulator skips nothing
    hw.skip_cycles(5)
    assert hw.run_stats()["cycles_skipped"] == 10
    hw.destroy_node()
