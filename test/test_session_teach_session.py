"""teach_session, shortened: every stage does what it should and every output lands in one folder.

The real chain (hardware, impedance controller, safety filter, classifier, person, supervisor)
runs composed in lockstep on loopback DDS and records every topic; IRLC executes the
demonstration once (the demo runs three executions) and the video is tiny. Nothing is mocked.
"""

import json
from pathlib import Path

import pytest

from pandahrc.bags.reader import BagReader
from pandahrc.cli.main import main

pytestmark = pytest.mark.slow  # the whole chain for ~13 s of simulated time, then IRLC and a video

SHORT = [
    "duration=13.0",  # the default timeline ends the demonstration at ~12 s; 16 s in the demo
    "irlc.iterations=1",  # the demonstration's replay only (the demo runs 3)
    "video.fps=4",
    "video.size=[96, 128]",
]


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    out = tmp_path_factory.mktemp("teach") / "run"
    args = ["scenario", "run", "teach_session", "--output", str(out), "--quiet"]
    for s in SHORT:
        args += ["--set", s]
    assert main(args) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_every_stage_did_what_it_should(session):
    _, summary = session
    m = summary["metrics"]
    assert m["checks"] == {
        "collision_labelled_collision": True,
        "guidance_labelled_cooperation": True,
        "h_nonnegative_all_obstacles": True,
        "no_obstacle_touched": True,
        "peg_inserted_after_irlc": True,
    }
    assert m["all_stages_ok"] is True
    col = m["stage1_task"]["collision"]
    assert col["label"] == "collision" and 0.0 <= col["delay"] < 0.1  # Paper II: collisions within ms
    guide = m["stage2_guidance"]
    assert guide["cooperation"]["label"] == "cooperation"
    assert guide["cooperation"]["detection_time"] > guide["grab_decision_at"]
    sf = m["stage2_guidance"]["safety_filter"]
    assert sf["active_time"] > 0.0  # the drift toward the camera engaged the Cartesian barrier
    assert sf["max_translational_stiffness"] > 5.0  # ... by stiffening the (teaching, K = 5) robot
    assert sf["tank_energy_min"] > 0.1 - 1e-9  # the tank never went below its floor
    assert all(c > 0.0 for c in m["stage2_guidance"]["clearance_min"].values())
    # no robot geom (the held peg included) touched a protected object in the simulator
    assert m["stage2_guidance"]["contact_time"] == {"camera": 0.0, "head": 0.0}
    assert m["stage2_guidance"]["protected_geometry"] == "hand+tool"  # the hand, fingers and peg
    # the teaching gains were accepted by both nodes through their parameter services
    changes = {(g["what"], g["accepted"]) for g in m["stage2_guidance"]["gain_changes"]}
    assert ("teach:controller", True) in changes and ("teach:safety_filter", True) in changes
    assert m["stage3_irlc"]["executions"] == 1 and m["stage3_irlc"]["completed"]
    assert len(summary["headline"]) == 5


def test_outputs_in_one_folder(session):
    out, summary = session
    topics = BagReader(out / "bag").topics
    for name in (
        "/contact_classifier/event",
        "/cbf_safety_filter/state",
        "/joint_states",
        "/human_operator/engage",
        "/cartesian_impedance_controller/reference_trajectory",
    ):
        assert name in topics, name
    figures = sorted(p.name for p in (out / "report").glob("*.png"))
    assert "teach_session.png" in figures and len(figures) > 3
    video = summary["video"]
    if video["written"]:
        path = Path(video["path"])
        assert path.parent == out and path.name in ("teach_session.mp4", "teach_session.gif")
        assert path.stat().st_size > 1000
    else:  # no GL on this machine: the reason names what to install, no traceback
        assert "apt" in video["reason"] or "install" in video["reason"]


def test_the_demo_bag_carries_the_viewer_topics_and_every_channel_decodes(session):
    """What Foxglove or RViz needs to show the robot moving: the description, the transforms from
    the joint states, the markers; every message of every channel decodes in both readers."""
    from bag_checks import decode_every_channel

    out, _ = session
    keep = {"/robot_description", "/tf_static", "/hardware/markers", "/cbf_safety_filter/markers"}
    counts, types, decoded = decode_every_channel(out / "bag", keep)
    assert types["/robot_description"] == "std_msgs/msg/String" and counts["/robot_description"] == 1
    assert "<robot" in decoded["/robot_description"][0].data
    assert types["/tf"] == types["/tf_static"] == "tf2_msgs/msg/TFMessage" and counts["/tf_static"] == 1
    assert counts["/tf"] >= 100 * 12.0  # 100 Hz of simulated time from /joint_states
    assert types["/hardware/markers"] == "visualization_msgs/msg/MarkerArray"
    scene = {m.text for a in decoded["/hardware/markers"] for m in a.markers if m.ns == "scene"}
    assert {"hole_wall_px", "camera", "head", "peg"} <= scene, scene
    states = {m.color.r for a in decoded["/hardware/markers"] for m in a.markers if m.ns == "contact"}
    assert len(states) >= 2  # the contact sphere changed colour with the classifier's labels
    # the safety filter's shells: camera and head at radius + D_s, amber while the filter corrects
    shells = [m for a in decoded["/cbf_safety_filter/markers"] for m in a.markers]
    assert types["/cbf_safety_filter/markers"] == "visualization_msgs/msg/MarkerArray"
    diameters = {m.text: round(m.scale.x, 6) for m in shells}
    assert diameters == {"camera": round(2 * (0.05 + 0.05), 6), "head": round(2 * (0.10 + 0.05), 6)}
    from pandahrc.ros.markers import SAFETY_COLOURS

    colours = {(round(m.color.r, 3), round(m.color.g, 3)) for m in shells}
    assert tuple(round(c, 3) for c in SAFETY_COLOURS["active"][:2]) in colours
    assert tuple(round(c, 3) for c in SAFETY_COLOURS["inactive"][:2]) in colours
