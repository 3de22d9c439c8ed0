"""The cbf_safety_filter node on real (loopback) DDS, composed with the hardware node and the
impedance controller: bit-identical pass-through, a moving obstacle topic honoured, refusals."""

from __future__ import annotations

import math
import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
# DDS domain: the session-wide one from conftest.py (one per test run)

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from conftest import spin_until  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from pandahrc.model.limits import JOINT_NAMES, Q_READY  # noqa: E402
from pandahrc.nodes.cartesian_impedance_controller import CartesianImpedanceControllerNode  # noqa: E402
from pandahrc.nodes.cbf_safety_filter import STATE_LABELS, CbfSafetyFilterNode  # noqa: E402
from pandahrc.nodes.composition import make_executor  # noqa: E402
from pandahrc.nodes.hardware_node import HardwareNode  # noqa: E402
from pandahrc.ros import topics  # noqa: E402
from pandahrc.ros.conventions import stamp_to_ns  # noqa: E402
from pandahrc.ros.transport import STATE_QOS  # noqa: E402
from pandahrc.safety.barrier import barrier_value  # noqa: E402
from pandahrc.safety.qp_solver import DaqpQP, TwoVariableQP, WarmStartedQP  # noqa: E402

NOMINAL = "/cbf_safety_filter/nominal_torque"


@pytest.fixture
def chain(ros):
    made = []

    def build(filter_params):
        hw = HardwareNode(use_global_arguments=False)
        ctrl = CartesianImpedanceControllerNode(
            use_global_arguments=False,
            cli_args=["--ros-args", "-r", f"{topics.TORQUE_COMMAND}:={NOMINAL}"],
            parameter_overrides=[Parameter("translational_stiffness", value=250.0)],
        )
        flt = CbfSafetyFilterNode(use_global_arguments=False, parameter_overrides=filter_params)
        tester = ros.create_node("cbf_tester")
        rec = {"nominal": {}, "filtered": {}, "state": []}
        tester.create_subscription(
            JointState,
            NOMINAL,
            lambda m: rec["nominal"].__setitem__(stamp_to_ns(m.header.stamp), list(m.effort)),
            STATE_QOS,
        )
        tester.create_subscription(
            JointState,
            topics.TORQUE_COMMAND,
            lambda m: rec["filtered"].__setitem__(stamp_to_ns(m.header.stamp), list(m.effort)),
            STATE_QOS,
        )
        tester.create_subscription(
            Float64MultiArray,
            "/cbf_safety_filter/state",
            lambda m: rec["state"].append(list(m.data)),
            STATE_QOS,
        )
        ex = make_executor()
        for n in (hw, ctrl, flt, tester):
            ex.add_node(n)
        made.append((ex, (hw, ctrl, flt, tester)))
        return hw, flt, tester, ex, rec

    yield build
    for ex, nodes in made:
        for n in nodes:
            ex.remove_node(n)
            n.destroy_node()


def _set(node, ex, params):
    client = node.create_client(SetParameters, "/cbf_safety_filter/set_parameters")
    assert client.wait_for_service(timeout_sec=5.0)
    fut = client.call_async(SetParameters.Request(parameters=[p.to_parameter_msg() for p in params]))
    assert spin_until(ex, fut.done, 5.0)
    return fut.result().results[0]


def test_disabled_and_far_obstacle_pass_through_bit_identical(chain):
    hw, flt, tester, ex, rec = chain(
        [Parameter("enabled", value=False), Parameter("sphere_obstacles", value=[2.0, 2.0, 2.0, 0.1])]
    )
    assert spin_until(ex, lambda: hw.plant.time_ns >= 200_000_000, 30.0)
    common = sorted(set(rec["nominal"]) & set(rec["filtered"]))
    assert len(common) > 150
    assert all(rec["nominal"][k] == rec["filtered"][k] for k in common)  # exact equality of floats
    assert hw.plant.state.control_command_success_rate == 1.0  # the chain runs lockstep through the filter
    # enabled with a far obstacle: still bit-identical, and the filter evaluates h
    assert _set(tester, ex, [Parameter("enabled", value=True)]).successful
    t_on = hw.plant.time_ns
    rec["state"].clear()
    assert spin_until(ex, lambda: hw.plant.time_ns >= t_on + 200_000_000, 30.0)
    later = [k for k in sorted(set(rec["nominal"]) & set(rec["filtered"])) if k > t_on + 10_000_000]
    assert len(later) > 150
    assert all(rec["nominal"][k] == rec["filtered"][k] for k in later)
    h_min = rec["state"][-1][STATE_LABELS.index("h_min")]
    assert math.isfinite(h_min) and h_min > 5.0


def test_moving_obstacle_topic_is_honoured_and_bad_parameters_refused(chain):
    hw, flt, tester, ex, rec = chain(
        [
            Parameter("mode", value="cartesian"),
            Parameter("sphere_obstacles", value=[2.0, 2.0, 2.0, 0.0]),
            Parameter("obstacle_names", value=["egg"]),
        ]
    )
    pub = tester.create_publisher(MarkerArray, "/cbf_safety_filter/obstacles", 10)
    assert spin_until(ex, lambda: hw.plant.time_ns >= 100_000_000 and pub.get_subscription_count() > 0, 30.0)
    ee = hw.plant.state.ee_position.copy()

    def move(center):
        m = Marker()
        m.ns, m.type, m.action = "egg", Marker.SPHERE, Marker.ADD
        m.header.stamp = tester.get_clock().now().to_msg()
        m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(c) for c in center)
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = 0.0
        pub.publish(MarkerArray(markers=[m]))

    # 1) 0.2 m below the hand: h follows the new pose (Eq. 31 at rest: sqrt(2 a_br (d - D_s)))
    target = ee - np.array([0.0, 0.0, 0.2])
    move(target)
    expected = barrier_value(ee - target, np.zeros(3), 0.05, 10.0)
    assert spin_until(ex, lambda: rec["state"] and abs(rec["state"][-1][0] - expected) < 0.05, 10.0), rec[
        "state"
    ][-1][0]
    # 2) inside D_s (3 cm below the TCP): the constraint acts, the command differs from the nominal
    move(ee - np.array([0.0, 0.0, 0.03]))
    t_move = hw.plant.time_ns
    assert spin_until(
        ex, lambda: rec["state"] and rec["state"][-1][STATE_LABELS.index("active")] == 1.0, 10.0
    )
    # 100 ms of simulated time from when the constraint is seen acting (the lockstep plant may
    # have run on while the marker was on its way: measuring from t_move raced with that)
    t_active = hw.plant.time_ns
    assert spin_until(ex, lambda: hw.plant.time_ns >= t_active + 100_000_000, 20.0)
    changed = [
        k
        for k in set(rec["nominal"]) & set(rec["filtered"])
        if k > t_move and rec["nominal"][k] != rec["filtered"][k]
    ]
    assert len(changed) > 20
    # the filter pushes the hand up, away from the obstacle below it
    assert hw.plant.state.ee_position[2] > ee[2] + 1e-3

    # 3) refusals with reasons; nothing changes
    before = flt.cartesian.params
    for bad, reason in (
        (Parameter("braking_acceleration", value=-1.0), "a_br"),
        (Parameter("exponent", value=2), "odd"),
        (Parameter("safety_distance", value=0.0), "D_s"),
        (Parameter("gamma", value=0.0), "gamma"),
        (Parameter("tank_floor", value=-0.1), "floor"),
        (Parameter("sphere_obstacles", value=[0.0, 0.0, 0.5]), "values"),
        (Parameter("mode", value="sideways"), "one of"),
        (Parameter("protected_geometry", value="elbow"), "one of"),
        (Parameter("protection_clearance", value=-0.01), "must be in [0.0, 1.0]"),
        (
            Parameter("solver", value="osqp"),
            "must be one of ['proxsuite', 'daqp', 'closed_form'], got 'osqp'",
        ),
        (Parameter("solver", value="closed_form"), "two variables only (the null-space filter's)"),
    ):
        result = _set(tester, ex, [bad])
        assert not result.successful, bad.name
        assert reason in result.reason, result.reason
    assert flt.cartesian.params is before

    # 4) the hand and finger capsules: one barrier row each for the one obstacle
    assert _set(tester, ex, [Parameter("protected_geometry", value="hand")]).successful
    assert flt.cartesian.params.protected.name == "hand"
    rec["state"].clear()
    assert spin_until(ex, lambda: len(rec["state"]) > 5, 10.0)
    assert len(rec["state"][-1]) == len(STATE_LABELS) + 3

    # 5) the QPs on daqp: both filters rebuilt on it, the obstacle still acted on
    assert _set(tester, ex, [Parameter("solver", value="daqp")]).successful
    assert isinstance(flt.cartesian.qp, DaqpQP) and isinstance(flt.nullspace.qp, DaqpQP)
    solves = flt.cartesian.qp.solves
    assert spin_until(ex, lambda: flt.cartesian.qp.solves > solves + 20, 20.0)
    assert flt.fallback_count == 0

    # 6) the null-space filter alone takes its QP in closed form; the Cartesian one is not run
    assert _set(tester, ex, [Parameter("mode", value="nullspace")]).successful
    assert _set(tester, ex, [Parameter("solver", value="closed_form")]).successful
    assert isinstance(flt.nullspace.qp, TwoVariableQP) and isinstance(flt.cartesian.qp, WarmStartedQP)
    result = _set(tester, ex, [Parameter("mode", value="both")])
    assert not result.successful and "two variables only" in result.reason


def test_polled_state_gives_the_per_message_commands(ros):
    """``poll_state`` true (the default) takes the joint states and external torques when the nominal
    arrives; a second filter with ``false`` (a callback per message) on the same nominals, with the
    obstacle 3 cm below the hand so the constraint acts, publishes the same torques, bit for bit."""
    hw = HardwareNode(use_global_arguments=False)
    ee = hw.plant.state.ee_position
    obstacle = [float(ee[0]), float(ee[1]), float(ee[2] - 0.03), 0.0]
    ctrl = CartesianImpedanceControllerNode(
        use_global_arguments=False,
        cli_args=["--ros-args", "-r", f"{topics.TORQUE_COMMAND}:={NOMINAL}"],
        parameter_overrides=[Parameter("translational_stiffness", value=250.0)],
    )
    params = [Parameter("sphere_obstacles", value=obstacle)]
    polled = CbfSafetyFilterNode(use_global_arguments=False, parameter_overrides=params)
    each = CbfSafetyFilterNode(
        "cbf_each",
        use_global_arguments=False,
        cli_args=[
            "--ros-args",
            "-r",
            f"~/nominal_torque:={NOMINAL}",
            "-r",
            f"{topics.TORQUE_COMMAND}:=/cbf_each/cmd",
        ],
        parameter_overrides=[*params, Parameter("poll_state", value=False)],
    )
    assert polled.get_parameter("poll_state").value and polled._polled is not None and each._polled is None
    tester = ros.create_node("cbf_tester")
    got: dict[str, dict[int, list[float]]] = {"polled": {}, "each": {}}
    for key, topic in (("polled", topics.TORQUE_COMMAND), ("each", "/cbf_each/cmd")):
        tester.create_subscription(
            JointState,
            topic,
            lambda m, key=key: got[key].__setitem__(stamp_to_ns(m.header.stamp), list(m.effort)),
            STATE_QOS,
        )
    nodes = (hw, ctrl, polled, each, tester)
    ex = make_executor()
    for n in nodes:
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: hw.plant.time_ns >= 300_000_000, 60.0)
        assert spin_until(
            ex, lambda: each.filtered + each.pass_through == polled.filtered + polled.pass_through
        )
        common = sorted(set(got["polled"]) & set(got["each"]))
        assert len(common) > 250
        assert all(got["polled"][k] == got["each"][k] for k in common)  # exact equality of floats
        assert polled.filtered > 50 and polled.filtered == each.filtered  # the constraint acted
        assert hw.plant.state.control_command_success_rate == 1.0
    finally:
        for n in nodes:
            ex.remove_node(n)
            n.destroy_node()


@pytest.mark.parametrize("poll_state", [True, False])
def test_a_nominal_before_its_state_waits_and_order_is_kept(ros, poll_state):
    """Two nominals published before their joint states: each is answered once its state is there,
    in stamp order, on both deliveries (the polled one looks again every RETRY_PERIOD)."""
    flt = CbfSafetyFilterNode(
        use_global_arguments=False,
        parameter_overrides=[
            Parameter("sphere_obstacles", value=[2.0, 2.0, 2.0, 0.1]),
            Parameter("poll_state", value=poll_state),
        ],
    )
    tester = ros.create_node("cbf_tester")
    nominal = tester.create_publisher(JointState, NOMINAL, STATE_QOS)
    states = tester.create_publisher(JointState, topics.JOINT_STATES, STATE_QOS)
    answered: list[int] = []
    tester.create_subscription(
        JointState, topics.TORQUE_COMMAND, lambda m: answered.append(stamp_to_ns(m.header.stamp)), STATE_QOS
    )
    ex = make_executor()
    for n in (flt, tester):
        ex.add_node(n)

    def message(stamp_ns: int, with_state: bool) -> JointState:
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        if with_state:
            m.name = list(JOINT_NAMES)
            m.position, m.velocity, m.effort = list(Q_READY), [0.0] * 7, [0.0] * 7
        else:
            m.effort = [0.1] * 7
        return m

    try:
        assert spin_until(
            ex,
            lambda: (
                nominal.get_subscription_count() > 0
                and states.get_subscription_count() > 0
                and tester.count_publishers(topics.TORQUE_COMMAND) > 0
            ),
            10.0,
        )
        for stamp in (1_000_000, 2_000_000):
            nominal.publish(message(stamp, False))
        spin_until(ex, lambda: False, 0.1)
        assert answered == [] and len(flt._pending) == 2  # both wait for their states
        for stamp in (1_000_000, 2_000_000):
            states.publish(message(stamp, True))
        assert spin_until(ex, lambda: len(answered) == 2, 5.0), answered
        assert answered == [1_000_000, 2_000_000] and not flt._pending
    finally:
        for n in (flt, tester):
            ex.remove_node(n)
            n.destroy_node()


def test_a_lockstep_resend_is_answered_without_stepping_the_filter(ros):
    """The hardware republishes an unanswered state after ``resend_timeout``; the filter answers a
    nominal it has already stepped with the same torque and does not step again (its tank and
    warm starts would move on). With resends after 1 ms of wall time the robot's joint states are
    those of a run without resends, bit for bit, the constraint acting (obstacle 3 cm below the
    hand)."""

    def run(resend_timeout: float) -> tuple[str, int, int]:
        hw = HardwareNode(
            use_global_arguments=False,
            parameter_overrides=[Parameter("resend_timeout", value=resend_timeout)],
        )
        ee = hw.plant.state.ee_position
        ctrl = CartesianImpedanceControllerNode(
            use_global_arguments=False,
            cli_args=["--ros-args", "-r", f"{topics.TORQUE_COMMAND}:={NOMINAL}"],
            parameter_overrides=[Parameter("translational_stiffness", value=250.0)],
        )
        obstacle = [float(ee[0]), float(ee[1]), float(ee[2] - 0.03), 0.0]
        flt = CbfSafetyFilterNode(
            use_global_arguments=False, parameter_overrides=[Parameter("sphere_obstacles", value=obstacle)]
        )
        nodes = (hw, ctrl, flt)
        ex = make_executor()
        for n in nodes:
            ex.add_node(n)
        try:
            assert spin_until(ex, lambda: hw.plant.time_ns >= 300_000_000, 60.0)
            stepped = flt.filtered + flt.pass_through
            return hw.digest(), hw.states_published - hw.plant.time_ns // 1_000_000, stepped
        finally:
            for n in nodes:
                ex.remove_node(n)
                n.destroy_node()

    digest, _, _ = run(0.05)
    digest_resent, resends, stepped = run(0.001)
    assert resends >= 1  # the stress worked: states were published again
    assert digest_resent == digest
    assert stepped <= 302  # one step per state (the last ones may still be in flight)
