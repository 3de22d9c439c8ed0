"""Paper III's experiments through the nodes and on the direct closed loop: the same digest and
the same recorded trajectory; and a short IRLC campaign that learns."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pandahrc.experiments.input_node import StateWithPose
from pandahrc.experiments.learning.campaign import LearningCampaign
from pandahrc.experiments.learning.demonstration import demonstrate
from pandahrc.experiments.learning.execution import execute_reference
from pandahrc.experiments.learning.loop import run_impedance
from pandahrc.experiments.learning.persons import DetentStage
from pandahrc.experiments.learning.tasks import load_task
from pandahrc.learning.demonstration_bag import load_demonstration

REPO = Path(__file__).resolve().parents[1]

# one short guided move (the tip 7 mm down), judged at rest on a coarse threshold so it ends soon
SHORT_GUIDANCE = """
name: short_guidance
extends: peg_in_hole
demonstration:
  start_delay: 0.1
  operator: {move_duration: [0.4, 0.5], release_time: [0.1, 0.2], reaction_delay: [0.05, 0.1]}
  waypoints:
    - {tip: [0.3069, 0.0, 0.430]}
  hold_after: 0.1
  settle_speed: 0.05
  settle_time: 0.05
  max_duration: 3.0
"""


def test_a_guided_demonstration_is_the_same_both_ways(tmp_path: Path) -> None:
    spec = tmp_path / "short_guidance.yaml"
    spec.write_text(SHORT_GUIDANCE)
    task = load_task(spec)
    direct, person_d, _ = demonstrate(task, seed=4, via="direct")
    nodes, person_n, _ = demonstrate(task, seed=4, via="nodes")
    assert direct.digest == nodes.digest and direct.digest
    assert (direct.via, nodes.via) == ("direct", "nodes")
    np.testing.assert_array_equal(direct.t, nodes.t)
    np.testing.assert_array_equal(direct.positions, nodes.positions)
    np.testing.assert_array_equal(direct.quaternions, nodes.quaternions)
    # the person let go and the run ended hold_after later, at the same state both ways
    assert person_d.phase == person_n.phase == "done"
    assert direct.final.time == nodes.final.time == pytest.approx(person_d.end_time, abs=1e-3)
    assert direct.t[-1] < 3.0
    # the person moved the peg tip down toward the way point (zero translational stiffness)
    tip_start = direct.positions[0, 2] - task.hole.tip_offset
    tip_end = direct.positions[-1, 2] - task.hole.tip_offset
    assert tip_start - tip_end > 0.003


def test_an_execution_is_the_same_both_ways() -> None:
    task = load_task("snap_fit")  # its detent is an input stage: the hardware waits for its wrench
    demo = load_demonstration(REPO / "bags" / "demo_snap_fit").first(0.6)
    direct = execute_reference(task, demo, seed=2, via="direct")
    nodes = execute_reference(task, demo, seed=2, via="nodes")
    assert direct.digest == nodes.digest and direct.digest
    assert (direct.via, nodes.via) == ("direct", "nodes")
    for name in ("xi", "force", "positions", "quaternions"):
        np.testing.assert_array_equal(getattr(direct, name), getattr(nodes, name))
    assert direct.result == nodes.result
    assert len(direct.xi) == len(demo) == 601 and len(direct.terms) == 61
    # the robot starts on the reference and follows it (lag of a compliant law, mm)
    assert direct.start_error < 1e-6
    lag = np.linalg.norm(direct.xi[:, :3] - demo.xi[:, :3], axis=1)
    assert 0.0 < lag.max() < 0.01
    with pytest.raises(ValueError, match="via must be nodes or direct"):
        run_impedance(task, 0, {}, 0.01, "offline")


def test_the_detent_pushes_back_until_the_switch_clicks() -> None:
    task = load_task("snap_fit")
    stage = DetentStage(task)
    hole, latch = task.hole, task.spec["latch"]
    down = np.array([1.0, 0.0, 0.0, 0.0])  # hand z axis pointing down (into the slot)

    def at_depth(depth: float, stamp_ns: int) -> np.ndarray:
        tip = np.array([*hole.center, hole.top - depth])
        ee = tip + np.array([0.0, 0.0, hole.tip_offset])
        return stage.step(StateWithPose(stamp_ns, np.zeros(7), np.zeros(7), ee, down)).wrench

    assert not at_depth(0.004, 0).any()  # above the tabs
    half = at_depth(latch["engage_depth"] + 0.5 * latch["click_travel"], 1_000_000)
    np.testing.assert_allclose(half[:3], [0.0, 0.0, 0.5 * latch["peak_force"]], atol=1e-9)  # pushes up
    np.testing.assert_allclose(half[3:], 0.0, atol=1e-12)  # on the hand's axis: no moment
    at_depth(latch["engage_depth"] + latch["click_travel"], 2_000_000)  # click
    assert not at_depth(latch["engage_depth"] + 0.5 * latch["click_travel"], 3_000_000).any()
    assert stage.fixture.latch_time == pytest.approx(2e-3)
    with pytest.raises(ValueError, match="has no detent"):
        DetentStage(load_task("peg_in_hole"))


def test_a_short_irlc_campaign_learns() -> None:
    task = load_task("peg_in_hole")
    demo = load_demonstration(REPO / "bags" / "demo_peg_in_hole").first(1.5)
    camp = LearningCampaign(task, demo, "irlc", seed=1)
    reports = camp.run(3, stop_when_completed=False)
    errors = [r.tracking_error for r in reports]
    V = [r.V for r in reports]
    # Eq. 13 moves the reference ahead of the demonstration: the executed pose comes closer to
    # xi_R every iteration, and V (Eq. 21) falls
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.6 * errors[0]
    assert V[0] > V[1] > V[2]
    assert reports[1].dF_reference_mean > 0.0 and all(r.digest for r in reports)
    assert len({r.digest for r in reports}) == 3  # seed + i: another plant every iteration
    with pytest.raises(ValueError, match="via must be nodes or direct"):
        LearningCampaign(task, demo, "irlc", via="sideways")
