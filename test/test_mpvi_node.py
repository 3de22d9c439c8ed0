"""The mpvi_controller node on loopback DDS: answers states, publishes status, refuses bad parameters."""

import os

# DDS domain: the session-wide one from conftest.py (one per test run)
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import numpy as np  # noqa: E402
from conftest import spin_until  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from pandahrc.mpvi import QpStatus  # noqa: E402
from pandahrc.nodes.composition import make_executor  # noqa: E402
from pandahrc.nodes.hardware_node import HardwareNode  # noqa: E402
from pandahrc.nodes.mpvi_controller import STATUS_LABELS, MpviControllerNode  # noqa: E402
from pandahrc.ros.transport import STATE_QOS  # noqa: E402


def _set(node, ex, params):
    client = node.create_client(SetParameters, "/mpvi_controller/set_parameters")
    assert client.wait_for_service(timeout_sec=5.0)
    fut = client.call_async(SetParameters.Request(parameters=[p.to_parameter_msg() for p in params]))
    assert spin_until(ex, fut.done, 5.0)
    return fut.result().results[0]


def test_node_answers_states_and_refuses_bad_parameters(ros):
    hw = HardwareNode(use_global_arguments=False)
    p0 = hw.plant.state.ee_position.copy()
    # an obstacle 4 cm beside the held EE: the EE starts 1 cm inside the safety sphere (D_s = 5 cm)
    obstacle = (p0 + np.array([0.0, 0.04, 0.0])).tolist() + [0.0]
    ctrl = MpviControllerNode(
        use_global_arguments=False, parameter_overrides=[Parameter("obstacles", value=obstacle)]
    )
    tester = ros.create_node("mpvi_tester")
    status = []
    tester.create_subscription(Float64MultiArray, "/mpvi_controller/status", status.append, STATE_QOS)
    ex = make_executor()
    for n in (hw, ctrl, tester):
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: hw.plant.time_ns >= 500_000_000 and len(status) > 50, 30.0)
        assert hw.plant.state.control_command_success_rate == 1.0  # every state answered in lockstep
        last = status[-1]
        assert last.layout.dim[0].label == STATUS_LABELS and len(last.data) == 18
        assert status[0].data[9] < -0.009  # h (Eq. 25) at the start: 1 cm inside
        h = last.data[9]
        assert np.isclose(h, np.linalg.norm(hw.plant.state.ee_position - obstacle[:3]) - 0.05, atol=2e-3)
        assert h > -1e-3  # MPVI pushed the EE out to the safety sphere (from 1 cm inside)
        assert any(int(m.data[13]) == int(QpStatus.SOLVED) for m in status)
        # the correction is along -y (away from the obstacle) and F = F_ref + correction
        solved = next(m for m in status if int(m.data[13]) == int(QpStatus.SOLVED))
        assert solved.data[7] < 0.0
        np.testing.assert_allclose(
            np.array(solved.data[0:3]), np.array(solved.data[3:6]) + solved.data[6:9], atol=1e-9
        )

        problem = ctrl.law._problem
        for bad, reason in (
            (Parameter("horizon", value=0), "horizon must be an integer >= 1"),
            (Parameter("safety_distance", value=-0.05), "D_s must be > 0"),
            (Parameter("r_input", value=-1.0), "r_input must be >= 0"),
            (Parameter("predictor", value="quadratic"), "predictor must be one of"),
            (Parameter("obstacles", value=[0.1, 0.2, 0.3]), "multiple of 4"),
            (Parameter("solver", value="osqp"), "must be one of ['proxsuite', 'daqp'], got 'osqp'"),
        ):
            result = _set(tester, ex, [bad])
            assert not result.successful
            assert reason in result.reason, result.reason
        assert ctrl.law._problem is problem and ctrl.law.params.horizon == 10  # nothing changed

        ok = _set(tester, ex, [Parameter("horizon", value=5)])
        assert ok.successful
        assert ctrl.law._problem is not problem and ctrl.law._problem.horizon == 5
        t_switch = hw.plant.time_ns
        n_status = len(status)
        assert spin_until(
            ex, lambda: hw.plant.time_ns >= t_switch + 100_000_000 and len(status) > n_status, 20.0
        )
        assert hw.plant.state.control_command_success_rate == 1.0

        # daqp: a new QP on it (cold), every state still answered
        problem = ctrl.law._problem
        assert _set(tester, ex, [Parameter("solver", value="daqp")]).successful
        assert ctrl.law._problem is not problem and ctrl.law._problem.solver == "daqp"
        t_switch = hw.plant.time_ns
        assert spin_until(ex, lambda: hw.plant.time_ns >= t_switch + 100_000_000, 20.0)
        assert hw.plant.state.control_command_success_rate == 1.0 and ctrl.law.fallbacks == 0
    finally:
        for n in (hw, ctrl, tester):
            ex.remove_node(n)
            n.destroy_node()
