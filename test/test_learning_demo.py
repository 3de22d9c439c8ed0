"""Demonstrations as bags: round trip, refusal of unusable bags, and recording with the simulated operator."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pandahrc.experiments.learning.demonstration import record_demonstration
from pandahrc.experiments.learning.tasks import load_task
from pandahrc.learning.demonstration_bag import DEMO_TOPIC, BagError, DemonstrationError, load_demonstration
from pandahrc.learning.pose_bag import PoseBagWriter, read_poses
from pandahrc.model.dynamics import RobotModel

REPO = Path(__file__).resolve().parents[1]


def _poses(n: int, period_ns: int = 4_000_000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    stamps = 1_000_000_000 + period_ns * np.arange(n, dtype=np.int64)
    t = (stamps - stamps[0]) * 1e-9
    pos = np.column_stack([0.3 + 0.1 * t, 0.02 * np.sin(t), 0.5 - 0.05 * t])
    ang = 0.1 * t
    quat = np.column_stack([np.sin(ang / 2), np.zeros(n), np.zeros(n), np.cos(ang / 2)])
    return stamps, pos, quat


def _write(folder: Path, topic: str, stamps: np.ndarray, pos: np.ndarray, quat: np.ndarray) -> Path:
    with PoseBagWriter(folder, [topic]) as bag:
        for s, p, q in zip(stamps, pos, quat, strict=True):
            bag.write(topic, int(s), p, q)
    return bag.mcap_path


def test_round_trip_keeps_poses_and_timing(tmp_path: Path) -> None:
    stamps, pos, quat = _poses(400)
    _write(tmp_path / "demo", DEMO_TOPIC, stamps, pos, quat)
    assert (tmp_path / "demo" / "metadata.yaml").is_file()
    series = read_poses(tmp_path / "demo", DEMO_TOPIC)
    np.testing.assert_array_equal(series.stamps_ns, stamps)
    np.testing.assert_allclose(series.positions, pos, rtol=0, atol=0)
    np.testing.assert_allclose(series.quaternions, quat, rtol=0, atol=0)
    demo = load_demonstration(tmp_path / "demo")
    assert demo.t0 == pytest.approx(1.0)
    assert len(demo) == (len(stamps) - 1) * 4 + 1  # 1 ms grid, timing kept
    for k in (0, 4, 400, 1596):
        p, q = demo.pose(k)
        np.testing.assert_allclose(p, pos[k // 4], atol=1e-12)
        assert abs(np.dot(q, quat[k // 4])) == pytest.approx(1.0, abs=1e-12)
    head = demo.first(0.5)
    assert len(head) == 501 and head.t0 == demo.t0  # samples 0..500 ms, same grid
    np.testing.assert_array_equal(head.xi, demo.xi[:501])
    assert len(demo.first(60.0)) == len(demo)


def test_missing_pose_topic_is_a_clear_error(tmp_path: Path) -> None:
    stamps, pos, quat = _poses(100)
    _write(tmp_path / "other", "/some/other_pose", stamps, pos, quat)
    with pytest.raises(BagError, match=f"has no topic {DEMO_TOPIC}.*/some/other_pose"):
        load_demonstration(tmp_path / "other")


def test_truncated_bag_is_refused(tmp_path: Path) -> None:
    stamps, pos, quat = _poses(3000)
    mcap = _write(tmp_path / "demo", DEMO_TOPIC, stamps, pos, quat)
    data = mcap.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(BagError, match="damaged"):
        load_demonstration(cut)
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError):
        load_demonstration(garbage)
    with pytest.raises(BagError, match="no such bag"):
        load_demonstration(tmp_path / "missing")


def test_gaps_and_short_demonstrations_are_refused(tmp_path: Path) -> None:
    stamps, pos, quat = _poses(300)
    keep = np.r_[0:100, 130:300]  # 120 ms of lost messages
    _write(tmp_path / "gap", DEMO_TOPIC, stamps[keep], pos[keep], quat[keep])
    with pytest.raises(DemonstrationError, match="gap"):
        load_demonstration(tmp_path / "gap")
    _write(tmp_path / "short", DEMO_TOPIC, stamps[:20], pos[:20], quat[:20])
    with pytest.raises(DemonstrationError, match="lasts"):
        load_demonstration(tmp_path / "short")


def test_writer_never_overwrites_and_aborts_cleanly(tmp_path: Path) -> None:
    stamps, pos, quat = _poses(10)
    _write(tmp_path / "demo", DEMO_TOPIC, stamps, pos, quat)
    with pytest.raises(BagError, match="not empty"):
        PoseBagWriter(tmp_path / "demo", [DEMO_TOPIC])
    with pytest.raises(RuntimeError), PoseBagWriter(tmp_path / "broken", [DEMO_TOPIC]) as bag:
        bag.write(DEMO_TOPIC, 0, pos[0], quat[0])
        raise RuntimeError("interrupted")
    assert not (tmp_path / "broken").exists()


TINY_TASK = """
name: tiny_insert
extends: peg_in_hole
scene:
  objects:
    - {name: hole_wall_px, type: box, size: [0.02375, 0.06, 0.05], pos: [0.34315, 0.0, 0.375]}
    - {name: hole_wall_nx, type: box, size: [0.02375, 0.06, 0.05], pos: [0.27065, 0.0, 0.375]}
    - {name: hole_wall_py, type: box, size: [0.0125, 0.02375, 0.05], pos: [0.3069, 0.03625, 0.375]}
    - {name: hole_wall_ny, type: box, size: [0.0125, 0.02375, 0.05], pos: [0.3069, -0.03625, 0.375]}
    - {name: hole_bottom, type: box, size: [0.0125, 0.0125, 0.04], pos: [0.3069, 0.0, 0.365]}
hole: {center: [0.3069, 0.0], top: 0.425, insert_depth: 0.006}
demonstration:
  operator: {move_duration: [0.8, 1.0]}
  waypoints:
    - {tip: [0.3069, 0.0, 0.430], tolerance: 0.001}
    - {tip: [0.3069, 0.0, 0.415]}
  hold_after: 0.3
"""


@pytest.mark.slow
def test_record_demonstration_with_the_simulated_operator(tmp_path: Path) -> None:
    spec = tmp_path / "tiny_insert.yaml"
    spec.write_text(TINY_TASK)
    task = load_task(spec)
    summary = record_demonstration(task, tmp_path / "demo_tiny", seed=3)
    assert summary.completed and "without impact" in summary.detail
    series = read_poses(tmp_path / "demo_tiny", DEMO_TOPIC)
    assert len(series.stamps_ns) == summary.messages
    assert np.all(np.diff(series.stamps_ns) == 4_000_000)  # record_every: 4 ms
    q0 = np.asarray(task.spec["plant"]["q0"], dtype=float)
    p0, _ = RobotModel().ee_pose(q0)
    np.testing.assert_allclose(series.positions[0], p0, atol=1e-9)  # starts where the task starts
    tip_final = series.positions[-1, 2] - task.hole.tip_offset
    assert tip_final < task.hole.top - task.hole.insert_depth  # ends inserted
    demo = load_demonstration(tmp_path / "demo_tiny")
    assert demo.duration == pytest.approx((series.stamps_ns[-1] - series.stamps_ns[0]) * 1e-9)
    record_demonstration(task, tmp_path / "again", seed=3)  # the seed reproduces the bag
    np.testing.assert_array_equal(read_poses(tmp_path / "again", DEMO_TOPIC).positions, series.positions)


@pytest.mark.parametrize("name", ["peg_in_hole", "snap_fit"])
def test_shipped_demonstrations(name: str) -> None:
    bag = REPO / "bags" / f"demo_{name}"
    demo = load_demonstration(bag)
    task = load_task(name)
    q0 = np.asarray(task.spec["plant"]["q0"], dtype=float)
    p0, _ = RobotModel().ee_pose(q0)
    np.testing.assert_allclose(demo.pose(0)[0], p0, atol=1e-6)
    assert demo.duration > 5.0
    assert sum(f.stat().st_size for f in bag.iterdir()) < 600_000
