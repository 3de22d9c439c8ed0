"""The teaching session through the nodes and on the direct loop: the same digest and metrics
(but wall-clock figures), from the task run onto the rim, the collision label and the hold,
the person's grab and the cooperation label, to the teaching gains set on the controller and
the safety filter (the filter takes them one state before the controller, as in the chain)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from pandahrc.experiments.closed_loop import run_closed_loop
from pandahrc.experiments.teach.links import ORDER
from pandahrc.scenarios.runner import run_scenario
from pandahrc.stages.teach_supervisor import PoseInput, TeachSupervisorStage

# past the cooperation label (3.84 s) and the gain change; no IRLC, no video
SHORT = ["duration=4.2", "irlc.iterations=0", "video.enabled=false"]
WALL_CLOCK = ("solve_time_median", "wall_time")


def _without_wall_clock(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_wall_clock(v) for k, v in value.items() if k not in WALL_CLOCK}
    if isinstance(value, list):
        return [_without_wall_clock(v) for v in value]
    return value


@pytest.mark.slow
def test_session_same_digest_and_metrics_both_ways() -> None:
    direct = run_scenario("teach_session", overrides=SHORT, progress=False, via="direct")
    nodes = run_scenario("teach_session", overrides=SHORT, progress=False, via="nodes")
    assert (direct["via"], nodes["via"]) == ("direct", "nodes")
    assert direct["digest"] == nodes["digest"] and len(direct["digest"]) == 64
    assert _without_wall_clock(direct["metrics"]) == _without_wall_clock(nodes["metrics"])
    m = direct["metrics"]
    assert m["stage1_task"]["collision_label"] == "collision"
    guide = m["stage2_guidance"]
    assert guide["cooperation_label"] == "cooperation"
    changes = [(g["t"], g["what"], g["accepted"]) for g in guide["gain_changes"]]
    t_coop = guide["cooperation"]["detection_time"]
    # the supervisor reacts to the label at the next state, on both nodes
    assert changes == [
        (pytest.approx(t_coop + 1e-3), "teach:controller", True),
        (pytest.approx(t_coop + 1e-3), "teach:safety_filter", True),
    ]


def test_direct_loop_steps_the_supervisor_between_the_controller_and_the_filter() -> None:
    assert ORDER.index("cartesian_impedance_controller") < ORDER.index("teach_supervisor")
    assert ORDER.index("teach_supervisor") < ORDER.index("cbf_safety_filter")


def _values(**over: Any) -> dict[str, Any]:
    import yaml

    from pandahrc.experiments.closed_loop import checked_values

    script = {
        "task": [{"t": 0.5, "position": [0.4, 0.0, 0.4]}],
        "guidance": [{"position": [0.4, 0.1, 0.4], "hold": 0.2}],
        "grab_delay": 0.1,
    }
    return checked_values("teach_supervisor", {"script": yaml.safe_dump(script), **over})


def test_stage_sends_the_task_reference_on_the_first_pose_then_holds_at_a_collision() -> None:
    stage = TeachSupervisorStage(_values())
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    out = stage.step(PoseInput(0, np.array([0.3, 0.0, 0.5]), quat, 0))
    assert out.reference is not None and len(out.reference.times_ns) == 50  # 10 ms samples to 0.5 s
    assert out.reference.times_ns[-1] == 500_000_000
    assert np.allclose(out.reference.positions[-1], [0.4, 0.0, 0.4])
    assert out.gains is None and out.engage is None and not out.release
    out = stage.step(PoseInput(1_000_000, np.array([0.31, 0.0, 0.5]), quat, 1))  # COLL
    assert out.reference is not None and out.reference.times_ns == (1_000_000,)
    assert np.array_equal(out.reference.positions[0], [0.31, 0.0, 0.5])
    assert stage.script.log.collision_at == pytest.approx(1e-3)


def test_stage_engages_then_sets_teaching_gains_on_cooperation_and_keeps_q_of_the_first_sample() -> None:
    stage = TeachSupervisorStage(_values(teach_stiffness=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]))
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    p = np.array([0.3, 0.0, 0.5])
    stage.step(PoseInput(0, p, quat, 1))  # collision at once
    engage = stage.step(PoseInput(100_000_000, p, quat, 1))  # grab_delay later: the person decides
    assert engage.engage is not None and np.array_equal(engage.engage, [0.4, 0.1, 0.4])
    coop = stage.step(PoseInput(101_000_000, p, quat, 2))
    assert coop.gains is not None and coop.gains.which == "teach"
    assert coop.gains.stiffness == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    stage.joint_state(100_000_000, np.zeros(7))  # another state's q is not the demonstration's
    assert stage.log.demo_q0 is None
    stage.joint_state(101_000_000, np.full(7, 0.5))
    assert np.array_equal(stage.log.demo_q0, np.full(7, 0.5)) and stage.log.demo_t == [0.101]


def test_stage_keeps_one_safety_row_per_state() -> None:
    stage = TeachSupervisorStage(_values())
    stage.step(PoseInput(0, np.array([0.3, 0.0, 0.5]), np.array([1.0, 0.0, 0.0, 0.0]), 0))
    stage.safety_state(["h_min", "h..."], [0.5, 0.5])
    stage.safety_state(["h_min", "h..."], [0.5, 0.5])  # the same state's row, sent again
    assert stage.log.safety_rows == [[0.0, 0.5, 0.5]]


def test_closed_loop_refuses_a_supervisor_without_the_controller() -> None:
    with pytest.raises(ValueError, match="needs the cartesian_impedance_controller"):
        run_closed_loop({}, [("teach_supervisor", _values())], 0.002)


def test_clearance_counts_the_held_peg() -> None:
    from pandahrc.experiments.teach.session import clearances
    from pandahrc.model.dynamics import RobotModel
    from pandahrc.model.limits import Q_READY

    dyn = RobotModel().compute(Q_READY, np.zeros(7))
    axis = dyn.rotation[:, 2]  # the hand's z: the peg points along it, its tip 5 cm past the TCP
    ball = {"name": "ball", "pos": list(dyn.position + 0.08 * axis), "size": [0.01]}
    peg = [0.0, 0.0, 0.0734, 0.0, 0.0, 0.1534, 0.01]  # the peg_in_hole task's, in the hand frame
    q = np.array([Q_READY])
    with_peg = clearances(q, [ball], peg)["ball"]
    assert with_peg == pytest.approx(0.08 - 0.05 - 0.01 - 0.01, abs=1e-6)  # the peg's rounded end
    assert clearances(q, [ball])["ball"] > 0.04  # the fingers end well before the peg's tip
