"""The impedance controller node: holds the pose in lockstep; refuses invalid parameters."""

import math

import numpy as np
from conftest import spin_until
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter

from pandahrc.nodes.cartesian_impedance_controller import CartesianImpedanceControllerNode
from pandahrc.nodes.composition import make_executor
from pandahrc.nodes.hardware_node import HardwareNode


def _set(node, ex, target, params):
    client = node.create_client(SetParameters, f"/{target}/set_parameters")
    assert client.wait_for_service(timeout_sec=5.0)
    fut = client.call_async(SetParameters.Request(parameters=[p.to_parameter_msg() for p in params]))
    assert spin_until(ex, fut.done, 5.0)
    return fut.result().results[0]


def test_holds_pose_and_refuses_bad_parameters(ros):
    hw = HardwareNode(use_global_arguments=False)
    ctrl = CartesianImpedanceControllerNode(use_global_arguments=False)
    tester = ros.create_node("tester")
    ex = make_executor()
    for n in (hw, ctrl, tester):
        ex.add_node(n)
    p0 = hw.plant.state.ee_position.copy()
    assert spin_until(ex, lambda: hw.plant.time_ns >= 500_000_000, 20.0)
    assert np.linalg.norm(hw.plant.state.ee_position - p0) < 1e-3
    assert hw.plant.state.control_command_success_rate == 1.0

    before = ctrl.law.gains.stiffness.copy()
    for bad, reason in (
        (Parameter("translational_stiffness", value=-10.0), "range"),
        (Parameter("translational_stiffness", value=math.nan), "nan"),
        (Parameter("stiffness", value=[100.0, 100.0, 100.0]), "6 values"),
        (Parameter("damping", value=[1.0, 1.0, 1.0, 1.0, 1.0, math.inf]), "non-finite"),
    ):
        result = _set(tester, ex, "cartesian_impedance_controller", [bad])
        assert not result.successful
        assert reason in result.reason, result.reason
    np.testing.assert_array_equal(ctrl.law.gains.stiffness, before)  # nothing changed

    ok = _set(
        tester, ex, "cartesian_impedance_controller", [Parameter("translational_stiffness", value=400.0)]
    )
    assert ok.successful
    np.testing.assert_array_equal(ctrl.law.gains.stiffness[:3], [400.0] * 3)
    for n in (hw, ctrl, tester):
        ex.remove_node(n)
        n.destroy_node()
