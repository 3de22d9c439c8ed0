"""contact_classifier and human_operator on real (loopback) DDS, composed with the hardware node.

Lockstep chain: hardware (waits for torque and applied wrench) + impedance controller + human
operator + classifier. The operator grabs the hand and pushes; the classifier must publish its
state every step, report the cooperation, refuse invalid parameters with the reason, and never
subscribe to ground truth.
"""

import os

import pytest
from conftest import side_domain, spin_until
from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from std_msgs.msg import UInt8

from pandahrc.nodes.cartesian_impedance_controller import CartesianImpedanceControllerNode
from pandahrc.nodes.composition import make_executor
from pandahrc.nodes.contact_classifier import ContactClassifierNode
from pandahrc.nodes.hardware_node import HardwareNode
from pandahrc.nodes.human_operator import HumanOperatorNode
from pandahrc.ros import topics
from pandahrc.ros.transport import STATE_QOS


@pytest.fixture(scope="module", autouse=True)
def _domain():
    """This suite's DDS domain (70-72), restored afterwards."""
    old = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = side_domain(4)
    yield
    if old is None:
        os.environ.pop("ROS_DOMAIN_ID", None)
    else:
        os.environ["ROS_DOMAIN_ID"] = old


def _set(node, ex, params):
    client = node.create_client(SetParameters, "/contact_classifier/set_parameters")
    assert client.wait_for_service(timeout_sec=5.0)
    fut = client.call_async(SetParameters.Request(parameters=[p.to_parameter_msg() for p in params]))
    assert spin_until(ex, fut.done, 5.0)
    return fut.result().results[0]


def _pushed_robot(*hardware_parameters):
    """Lockstep hardware (waiting for the operator's wrench), the impedance controller and an
    operator who grabs the hand at 0.15 s and pushes 10 cm along y."""
    hw = HardwareNode(
        parameter_overrides=[Parameter("wait_for_applied_wrench", value=True), *hardware_parameters],
        use_global_arguments=False,
    )
    ctrl = CartesianImpedanceControllerNode(use_global_arguments=False)
    op = HumanOperatorNode(
        parameter_overrides=[
            Parameter("profile", value="operator_4"),
            Parameter("seed", value=3),
            Parameter("engage_at", value=0.15),
            Parameter("displacement", value=[0.0, 0.1, 0.0]),
        ],
        use_global_arguments=False,
    )
    return hw, ctrl, op


@pytest.mark.timeout(60)
def test_classifier_chain_on_dds(ros):
    hw, ctrl, op = _pushed_robot()
    clf = ContactClassifierNode(
        parameter_overrides=[Parameter("F_th", value=0.1)], use_global_arguments=False
    )
    tester = ros.create_node("tester")
    states: list[int] = []
    events: list[DiagnosticStatus] = []
    tester.create_subscription(UInt8, "/contact_classifier/state", lambda m: states.append(m.data), STATE_QOS)
    tester.create_subscription(DiagnosticStatus, "/contact_classifier/event", events.append, 50)
    ex = make_executor()
    nodes = (hw, ctrl, op, clf, tester)
    for n in nodes:
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: hw.plant.time_ns >= 700_000_000, 45.0), hw.plant.time_ns
        # one detector step per hardware cycle from the first wrench on (the hardware node starts
        # publishing a topic once it has seen its subscriber, within 200 cycles)
        assert clf.first_ns is not None and clf.first_ns <= 201_000_000
        assert clf.steps == (clf._last_ns - clf.first_ns) // 1_000_000 + 1
        assert clf.steps >= 490
        assert len(states) >= clf.steps - 50 and set(states) <= {0, 1, 2}
        # the push was applied through the hardware node and classified as a cooperation
        assert op.operator.grip_onset is not None and op.operator.grip_onset < 0.7
        assert hw.plant.state.gt_applied_wrench[:3].any()
        coop = [e for e in events if e.message.endswith("->COOP")]
        assert coop, [e.message for e in events]
        values = {kv.key: kv.value for kv in coop[0].values}
        assert values["label"] == "cooperation"
        assert float(values["detection_time"]) >= op.operator.grip_onset
        assert float(values["contact_time"]) <= float(values["detection_time"])
        assert values["reason"] in ("a1", "not eq6")  # paper mode: what decided the label

        # only embedded-sensor topics, nothing under /ground_truth
        subs = {name for name, _ in clf.get_subscriber_names_and_types_by_node("contact_classifier", "/")}
        assert subs == {topics.EXTERNAL_WRENCH, topics.JOINT_STATES}, subs
        for name, _ in tester.get_topic_names_and_types():
            if name.startswith(topics.GROUND_TRUTH_NS):
                readers = tester.get_subscriptions_info_by_topic(name)
                assert all(r.node_name != "contact_classifier" for r in readers), name

        # live reconfiguration: refused with the reason, nothing changed; valid values applied
        before = clf.detector.params
        for bad, reason in (
            (Parameter("w_max", value=600.0), "Nyquist"),
            (Parameter("w_min", value=1.0), "1/(N h)"),
            (Parameter("N", value=1), ">= 2"),
            (Parameter("F_th", value=float("nan")), "finite"),
            (Parameter("mode", value="magic"), "one of"),
            (Parameter("rise_lag", value=0.5), "must not exceed rearm_settle"),
            (Parameter("stop_rate", value=-1.0), "must be in [0.0"),
        ):
            result = _set(tester, ex, [bad])
            assert not result.successful, bad.name
            assert reason in result.reason, result.reason
        assert clf.detector.params == before
        ok = _set(tester, ex, [Parameter("mode", value="robust"), Parameter("stop_rate", value=14.0)])
        assert ok.successful, ok.reason
        assert (clf.detector.params.mode, clf.detector.params.stop_rate) == ("robust", 14.0)
        # N = 100 makes w_min = 10 Hz exactly 1/(N h): accepted, the window restarts
        ok = _set(tester, ex, [Parameter("N", value=100)])
        assert ok.successful, ok.reason
        assert clf.detector.params.N == 100 and clf.detector.spectrum.N == 100
        bad = _set(tester, ex, [Parameter("w_min", value=5.0)])  # now below 1/(N h) = 10 Hz
        assert not bad.successful and "1/(N h)" in bad.reason
    finally:
        for n in nodes:
            ex.remove_node(n)
            n.destroy_node()


@pytest.mark.timeout(90)
def test_polled_inputs_give_the_per_message_results(ros):
    """``poll_period`` > 0 takes the same inputs in batches: the same steps and the same events as
    the classifier that steps on each message, side by side on one hardware."""
    hw, ctrl, op = _pushed_robot(Parameter("max_sim_time", value=0.8))
    each = ContactClassifierNode(
        parameter_overrides=[Parameter("F_th", value=0.1)], use_global_arguments=False
    )
    polled = ContactClassifierNode(
        "contact_classifier_polled",
        parameter_overrides=[Parameter("F_th", value=0.1), Parameter("poll_period", value=0.01)],
        use_global_arguments=False,
    )
    ex = make_executor()
    nodes = (hw, ctrl, op, each, polled)
    for n in nodes:
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: hw.finished, 60.0), hw.plant.time_ns
        assert spin_until(ex, lambda: polled._last_ns == each._last_ns, 5.0), (polled._last_ns, each._last_ns)
        assert each.steps >= 550 and polled.steps == each.steps
        assert polled.first_ns == each.first_ns
        assert [_event_key(e) for e in polled.events] == [_event_key(e) for e in each.events]
        assert polled.events, "the push was classified"
        # the polled classifier's inputs live on a companion node that no executor spins
        subs = {
            n
            for n, _ in polled.get_subscriber_names_and_types_by_node("contact_classifier_polled_inputs", "/")
        }
        assert subs == {topics.EXTERNAL_WRENCH, topics.JOINT_STATES}, subs
        (result,) = polled.set_parameters([Parameter("poll_period", value=0.0)])
        assert not result.successful and "read-only" in result.reason
    finally:
        for n in nodes:
            ex.remove_node(n)
            n.destroy_node()


def _event_key(e):
    label = e.classification.label if e.classification is not None else None
    return (
        e.previous,
        e.state,
        e.detection_time_ns,
        e.contact_time_ns,
        e.directions.tolist(),
        e.spectrum.tolist(),
        label,
    )
