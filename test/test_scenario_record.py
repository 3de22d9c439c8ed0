"""Recording a composed 1 kHz lockstep scenario loses no message and does not change the physics."""

from pandahrc.bags.info import bag_info
from pandahrc.ros import topics
from pandahrc.scenarios.runner import run_scenario


def test_record_every_topic_loses_nothing_and_keeps_the_digest(tmp_path):
    bag = tmp_path / "push"
    overrides = ["duration=0.6", "script.0.t=0.2", "script.0.duration=0.2"]
    recorded = run_scenario("impedance_push", seed=1, overrides=overrides, record=str(bag))
    plain = run_scenario("impedance_push", seed=1, overrides=overrides)
    assert recorded["digest"] == plain["digest"]  # the recorder only listens
    stats = recorded["recording"]
    assert sum(stats["drops"].values()) == 0
    counts = {t.name: t.count for t in bag_info(bag).topics}
    # every published state (600 stepped + the initial one + any lockstep resend of an
    # unanswered state), on every 1 kHz topic of the chain: the controller and the script
    # answer each state they receive, resends included
    published = recorded["states_published"]
    assert published >= 601
    one_khz = (
        topics.JOINT_STATES,
        topics.CURRENT_POSE,
        topics.EXTERNAL_WRENCH,
        topics.CLOCK,
        topics.EXTERNAL_JOINT_TORQUES,
        topics.DESIRED_JOINT_STATES,
        topics.GT_APPLIED_WRENCH,
        topics.GT_CONTACT_WRENCH,
        topics.GT_EXTERNAL_JOINT_TORQUES,
        topics.GT_FRICTION_TORQUES,
        topics.TORQUE_COMMAND,
        topics.APPLIED_WRENCH,
    )
    for topic in one_khz:
        assert counts[topic] == published, (topic, counts[topic], published)


def test_a_lockstep_chain_writes_its_bag_in_its_own_thread(tmp_path, monkeypatch):
    from pandahrc.bags.writer import BagWriter

    threaded = []
    init = BagWriter.__init__

    def spy(self, *args, **kwargs):
        threaded.append(kwargs.get("threaded", True))
        init(self, *args, **kwargs)

    monkeypatch.setattr(BagWriter, "__init__", spy)
    from pandahrc.bags.recorder import LOCKSTEP_DRAIN_PERIOD, Recorder

    drains = []
    recorder_init = Recorder.__init__

    def recorder_spy(self, *args, **kwargs):
        drains.append(kwargs.get("drain_period"))
        recorder_init(self, *args, **kwargs)

    monkeypatch.setattr(Recorder, "__init__", recorder_spy)
    out = run_scenario(
        "impedance_push",
        seed=1,
        overrides=["duration=0.3", "script.0.t=0.1", "script.0.duration=0.1"],
        record=str(tmp_path / "bag"),
    )
    assert threaded == [False]  # no writer thread to hand the GIL to between the chain's steps
    assert drains == [LOCKSTEP_DRAIN_PERIOD]
    counts = out["recording"]["counts"]
    assert counts["/joint_states"] >= 300 and counts["/clock"] >= 300  # every cycle, none lost
    assert bag_info(tmp_path / "bag").message_count == sum(out["recording"]["counts"].values()) > 0
