"""Paper II's experiments through the nodes and on the direct loop: same digest, same metrics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pandahrc.contact.detector import ContactDetector
from pandahrc.contact.parameters import ContactParameters
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import Q_READY
from pandahrc.ros.conventions import libfranka_sign
from pandahrc.scenarios.runner import run_scenario
from pandahrc.stages.contact_classifier import ClassifierInput, ContactClassifierStage, parameters_from


def _without_wall_clock(metrics: dict) -> str:
    """The metrics but the classifier's wall-clock step times, as JSON text (NaN equals NaN)."""
    return json.dumps({k: v for k, v in metrics.items() if not k.startswith("step_time")}, sort_keys=True)


def test_the_stage_is_the_detector_on_what_the_node_reads() -> None:
    """The wrench in libfranka's sign (as on the topic) flipped onto the robot, J(q) dq as the velocity."""
    values = {"F_th": 0.3, "mode": "robust", "sample_period": 0.001, "transport": "fast"}
    stage = ContactClassifierStage(values)
    assert stage.params == ContactParameters(F_th=0.3, mode="robust")
    detector, model = ContactDetector(ContactParameters(F_th=0.3, mode="robust")), RobotModel()
    rng = np.random.default_rng(4)
    q, dq = np.asarray(Q_READY, dtype=float), np.array([0.0, 0.1, 0.0, -0.1, 0.0, 0.1, 0.0])
    labels = []
    for k in range(1500):
        on_robot = np.concatenate([[0.0, 0.0, 12.0 * (k >= 700)], [0.0, 0.0, 0.0]]) + 0.01 * rng.normal(
            size=6
        )
        out = stage.step(ClassifierInput(k * 1_000_000, libfranka_sign(on_robot), q, dq))
        ref = detector.step(k * 1_000_000, on_robot[:3], (model.jacobian(q) @ dq)[:3], on_robot[3:])
        assert out.state == ref.state
        np.testing.assert_array_equal(out.spectrum, ref.spectrum)
        np.testing.assert_array_equal(out.force, on_robot[:3])
        if out.event is not None:
            assert ref.event is not None and out.event.detection_time_ns == ref.event.detection_time_ns
            labels.append(out.event.state.name)
    assert labels and labels[0] in ("COLL", "COOP")  # the 12 N step is detected and labelled
    assert (stage.steps, stage.first_ns, stage.last_ns) == (1500, 0, 1499 * 1_000_000)
    with pytest.raises(ValueError, match="Nyquist"):
        stage.configure({"w_max": 600.0})
    assert stage.params.w_max == 100.0  # refused: nothing changed
    with pytest.raises(ValueError, match="1/\\(N h\\)"):
        parameters_from({"w_min": 1.0})


SHORT = ["episode.duration=1.2"]  # the grip at 1.08 s, the label 35 ms later


def test_cooperation_same_digest_and_metrics_both_ways() -> None:
    direct = run_scenario("contact_peg_cooperation", overrides=SHORT, progress=False, via="direct")
    nodes = run_scenario("contact_peg_cooperation", overrides=SHORT, progress=False)
    assert (direct["via"], nodes["via"]) == ("direct", "nodes")
    assert direct["digest"] == nodes["digest"] and direct["digest"]
    assert _without_wall_clock(direct["metrics"]) == _without_wall_clock(nodes["metrics"])
    m = direct["metrics"]
    # the classifier (embedded sensors only) labels the person's push a cooperation, in time
    assert (m["truth"], m["detected"], m["label"]) == ("cooperation", True, "cooperation"), m["events"]
    assert 0.0 < m["detection_delay"] <= 0.133  # Paper II's mean cooperation delay
    assert m["false_detections"] == 0 and not m["reflex"]
    assert [(e["from"], e["to"]) for e in m["events"]] == [("FREE", "COOP")]
    assert m["episode"]["body"] == "panda_link6" and m["episode"]["first_contact"] is None
    assert direct["sim_duration"] == pytest.approx(1.2)


@pytest.mark.slow
def test_cooperation_while_collided_same_both_ways() -> None:
    """The person reacts to the peg stuck on the box (ground-truth contact) and helps: COLL -> COOP."""
    short = ["episode.duration=3.1"]
    direct = run_scenario("contact_coop_during_collision", overrides=short, progress=False, via="direct")
    nodes = run_scenario("contact_coop_during_collision", overrides=short, progress=False)
    assert direct["digest"] == nodes["digest"]
    assert _without_wall_clock(direct["metrics"]) == _without_wall_clock(nodes["metrics"])
    m = direct["metrics"]
    assert (m["label"], m["collision"]["label"]) == ("cooperation", "collision"), m["events"]
    assert [e["to"] for e in m["events"]] == ["COLL", "COOP"]
    first = m["episode"]["first_contact"]
    assert (
        first == m["collision"]["onset"] and m["episode"]["grip_onset"] > first + m["episode"]["engage_after"]
    )


@pytest.mark.slow
def test_campaign_says_how_it_ran(tmp_path) -> None:
    from pandahrc.cli.main import main

    out = tmp_path / "contact.json"
    args = ["bench", "contact", "--episodes", "4", "--no-tune", "--quiet", "--timing-samples", "100"]
    assert main([*args, "--json", str(out)]) == 0
    summary = json.loads(out.read_text())
    assert summary["via"] == "direct" and summary["episodes"] == 4 and summary["reflex_episodes"] == 0
    assert main([*args, "--via", "nodes", "--jobs", "2", "--json", str(out)]) == 2  # one DDS domain
