"""stiction_nullspace_controller on real DDS with the hardware node (lockstep, loopback, domain 79-81)."""

import os

import numpy as np
import pytest
from conftest import side_domain, spin_until
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from std_msgs.msg import UInt8

from pandahrc.nodes.composition import make_executor
from pandahrc.nodes.hardware_node import HardwareNode
from pandahrc.nodes.stiction_nullspace_controller import StictionNullspaceControllerNode
from pandahrc.stiction.dual_mode import Mode

Q0 = [0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.79]
GOAL = [0.0, -0.35, 0.0, -1.85, 0.0, 1.50, 0.79]
DOMAIN = int(side_domain(5))


@pytest.fixture
def ros79():
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy

    rclpy.init(args=[], domain_id=DOMAIN)
    try:
        yield rclpy
    finally:
        rclpy.try_shutdown()


def _set(node, ex, target, params):
    client = node.create_client(SetParameters, f"/{target}/set_parameters")
    assert client.wait_for_service(timeout_sec=5.0)
    fut = client.call_async(SetParameters.Request(parameters=[p.to_parameter_msg() for p in params]))
    assert spin_until(ex, fut.done, 5.0)
    return fut.result().results[0]


def _interface(hw):
    cmd = hw.plant._command
    return None if cmd is None else cmd.interface


def test_velocity_commands_flow_and_manual_switch_by_parameter(ros79):
    hw = HardwareNode(
        use_global_arguments=False,
        parameter_overrides=[Parameter("q0", value=Q0), Parameter("scene", value="floor: false")],
    )
    ctrl = StictionNullspaceControllerNode(
        use_global_arguments=False,
        parameter_overrides=[
            Parameter("goal", value=GOAL),
            Parameter("duration", value=2.0),
            Parameter("alpha", value=0.3),
            Parameter("mode_source", value="manual"),
        ],
    )
    tester = ros79.create_node("tester")
    ex = make_executor()
    for n in (hw, ctrl, tester):
        ex.add_node(n)
    try:
        # trajectory mode: velocity commands answer every state, plans come from the worker thread
        assert spin_until(ex, lambda: hw.plant.time_ns >= 500_000_000, 30.0)
        assert _interface(hw) == "velocity"
        assert ctrl.controller.mode == Mode.TRAJECTORY
        assert ctrl.commands_sent["velocity"] >= 500 and ctrl.commands_sent["torque"] == 0
        assert ctrl.controller.stats.plans_installed >= 4
        assert np.max(np.abs(hw.plant.state.dq)) > 0.05  # moving toward the goal
        assert hw.plant.state.control_command_success_rate == 1.0

        # refused parameters change nothing
        bad = _set(tester, ex, "stiction_nullspace_controller", [Parameter("manual_mode", value="dance")])
        assert not bad.successful and "one of" in bad.reason
        bad = _set(tester, ex, "stiction_nullspace_controller", [Parameter("goal", value=[0.0, 1.0, 2.0])])
        assert not bad.successful and "7" in bad.reason

        # manual switch to lead-through by parameter: torque commands (tau = tau_ext)
        ok = _set(
            tester, ex, "stiction_nullspace_controller", [Parameter("manual_mode", value="lead_through")]
        )
        assert ok.successful
        t_switch = hw.plant.time_ns
        assert spin_until(ex, lambda: hw.plant.time_ns >= t_switch + 200_000_000, 30.0)
        assert _interface(hw) == "torque" and ctrl.controller.mode == Mode.LEAD_THROUGH
        assert ctrl.commands_sent["torque"] >= 150
        tau_d = hw.plant.state.tau_J_d
        assert np.all(np.isfinite(tau_d)) and np.max(np.abs(tau_d)) < 5.0

        # and back: velocity commands again, re-planned to reach the goal at T_F
        installed = ctrl.controller.stats.plans_installed
        ok = _set(tester, ex, "stiction_nullspace_controller", [Parameter("manual_mode", value="trajectory")])
        assert ok.successful
        t_back = hw.plant.time_ns
        assert spin_until(ex, lambda: hw.plant.time_ns >= t_back + 300_000_000, 30.0)
        assert _interface(hw) == "velocity" and ctrl.controller.mode == Mode.TRAJECTORY
        assert ctrl.controller.stats.plans_installed > installed
        assert not hw.plant.state.current_errors
    finally:
        for n in (hw, ctrl, tester):
            ex.remove_node(n)
            n.destroy_node()


def test_classifier_coop_switches_automatically(ros79):
    hw = HardwareNode(
        use_global_arguments=False,
        parameter_overrides=[Parameter("q0", value=Q0), Parameter("scene", value="floor: false")],
    )
    ctrl = StictionNullspaceControllerNode(
        use_global_arguments=False,
        parameter_overrides=[
            Parameter("goal", value=GOAL),
            Parameter("duration", value=3.0),
            Parameter("classifier_timeout", value=5.0),
        ],
    )
    tester = ros79.create_node("classifier_stub")
    pub = tester.create_publisher(UInt8, "/contact_classifier/state", 20)
    ex = make_executor()
    for n in (hw, ctrl, tester):
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: hw.plant.time_ns >= 200_000_000, 30.0)
        assert ctrl.controller.mode == Mode.TRAJECTORY
        pub.publish(UInt8(data=2))  # COOP
        assert spin_until(ex, lambda: ctrl.controller.mode == Mode.LEAD_THROUGH, 10.0)
        t = hw.plant.time_ns
        assert spin_until(ex, lambda: hw.plant.time_ns >= t + 50_000_000, 30.0)
        assert _interface(hw) == "torque"
        pub.publish(UInt8(data=0))  # FREE
        assert spin_until(ex, lambda: ctrl.controller.mode == Mode.TRAJECTORY, 10.0)
        t = hw.plant.time_ns
        assert spin_until(ex, lambda: hw.plant.time_ns >= t + 50_000_000, 30.0)
        assert _interface(hw) == "velocity"
    finally:
        for n in (hw, ctrl, tester):
            ex.remove_node(n)
            n.destroy_node()


def test_goal_as_ee_pose_is_solved_off_the_control_path(ros79, monkeypatch):
    import threading

    from geometry_msgs.msg import PoseStamped

    from pandahrc.control.orientation import quat_from_matrix
    from pandahrc.model.dynamics import RobotModel
    from pandahrc.nodes import stiction_nullspace_controller as node_module

    ik_threads: list[str] = []
    solve_redundant = node_module.solve_redundant

    def recording_solve_ik(*args, **kwargs):
        ik_threads.append(threading.current_thread().name)
        return solve_redundant(*args, **kwargs)

    monkeypatch.setattr(node_module, "solve_redundant", recording_solve_ik)

    hw = HardwareNode(
        use_global_arguments=False,
        parameter_overrides=[Parameter("q0", value=Q0), Parameter("scene", value="floor: false")],
    )
    ctrl = StictionNullspaceControllerNode(
        use_global_arguments=False,
        parameter_overrides=[Parameter("duration", value=3.0), Parameter("alpha", value=0.0)],
    )
    tester = ros79.create_node("goal_sender")
    pub = tester.create_publisher(PoseStamped, "/stiction_nullspace_controller/goal_pose", 5)
    ex = make_executor()
    for n in (hw, ctrl, tester):
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: hw.plant.time_ns >= 50_000_000, 30.0)
        assert ctrl.controller.mode == Mode.IDLE and _interface(hw) == "velocity"  # holding still
        p, R = RobotModel().ee_pose(np.asarray(GOAL))
        msg = PoseStamped()
        msg.header.frame_id = "panda_link0"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
        qx, qy, qz, qw = quat_from_matrix(R)
        msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z, msg.pose.orientation.w = (
            float(qx),
            float(qy),
            float(qz),
            float(qw),
        )
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 5.0)
        pub.publish(msg)
        assert spin_until(ex, lambda: ctrl.controller.goal is not None, 15.0)
        p_goal, _ = RobotModel().ee_pose(ctrl.controller.goal)
        assert np.linalg.norm(p_goal - p) < 1e-4  # the IK goal reaches the asked pose
        assert ctrl.controller.mode == Mode.TRAJECTORY
        # the IK ran once, in its own thread, never in the executor's (state callback) thread
        assert ik_threads == ["goal-ik"]
    finally:
        for n in (hw, ctrl, tester):
            ex.remove_node(n)
            n.destroy_node()
