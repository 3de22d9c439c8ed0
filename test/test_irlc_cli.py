"""``pandahrc irlc run``: a short learning run end to end, and clean failures for unusable bags."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pandahrc.learning.demonstration_bag import DEMO_TOPIC
from pandahrc.learning.pose_bag import PoseBagWriter, read_poses

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "bags" / "demo_peg_in_hole"
KEYS = {
    "iteration",
    "completed",
    "tracking_error",
    "V",
    "dV",
    "dF_mean",
    "dF_max",
    "conditions_hold",
    "wall_time",
}


def _cli(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return subprocess.run(
        [sys.executable, "-m", "pandahrc.cli.main", "irlc", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=str(REPO),
    )


@pytest.mark.slow
def test_short_run_writes_bags_and_summary(tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = _cli(
        "run",
        "--demo",
        str(DEMO),
        "--task",
        "peg_in_hole",
        "--iterations",
        "2",
        "--duration",
        "2.5",
        "--seed",
        "4",
        "--out",
        str(out),
        "--no-progress",
    )
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    its = summary["iterations"]
    assert [r["iteration"] for r in its] == [0, 1]
    for r in its:
        assert set(r) >= KEYS
        assert r["completed"] is False  # 2.5 s of the demonstration never reaches the hole
        assert r["tracking_error"] > 0 and r["V"] > 0 and r["wall_time"] > 0
    assert its[0]["dV"] is None and its[0]["dF_mean"] == 0.0
    assert its[1]["V"] < its[0]["V"] and its[1]["dV"] == pytest.approx(its[1]["V"] - its[0]["V"])
    assert its[1]["tracking_error"] < its[0]["tracking_error"]
    assert its[1]["dF_max"] >= its[1]["dF_mean"] > 0
    assert summary["method"] == "irlc" and summary["dof"] == 6 and summary["completed_at"] is None
    assert summary["via"] == "direct" and len({r["digest"] for r in its}) == 2
    for i in (0, 1):
        bag = out / f"iteration_{i:02d}"
        pose = read_poses(bag, DEMO_TOPIC)
        ref = read_poses(bag, "/cartesian_impedance_controller/equilibrium_pose")
        assert len(pose.stamps_ns) == len(ref.stamps_ns) == 2500 // 4 + 1
    assert "iteration 1:" in res.stdout


@pytest.mark.slow
def test_short_ilc_run_reports_its_identified_models(tmp_path: Path) -> None:
    from pandahrc.experiments.learning.execution import execute_reference
    from pandahrc.experiments.learning.tasks import load_task
    from pandahrc.learning.demonstration_bag import load_demonstration

    out = tmp_path / "ilc"
    res = _cli(
        "run",
        "--via",
        "nodes",
        "--demo",
        str(DEMO),
        "--task",
        "peg_in_hole",
        "--method",
        "ilc",
        "--iterations",
        "2",
        "--duration",
        "2.5",
        "--seed",
        "4",
        "--out",
        str(out),
        "--no-progress",
    )
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "ilc" and summary["completed_iterations"] == []
    assert summary["via"] == "nodes"
    its = summary["iterations"]
    # iteration 0 executes the demonstration itself: the direct closed loop gives the same stream
    direct = execute_reference(load_task("peg_in_hole"), load_demonstration(DEMO).first(2.5), 4)
    assert its[0]["digest"] == direct.digest
    assert its[1]["tracking_error"] < its[0]["tracking_error"]
    assert its[1]["dF_reference_max"] >= its[1]["dF_reference_mean"] > 0
    assert its[0]["dF_reference_mean"] == 0.0
    ilc = summary["ilc"]
    # the large move to the hole identifies the translational Eq. 36; the rotations only follow it
    # through the coupling of M_xi, so their Eq. 36 comes from the impedance behaviour (Eq. 9)
    tr, rot = ilc["translation"], ilc["rotation"]
    assert tr["source"] == "fit" and tr["fit_vaf"] > 0.95 and tr["omega_n"] == tr["fit_omega_n"]
    assert 2.0 < tr["omega_n"] < 6.0 and 0.4 < tr["delta"] < 1.2  # paper: 3.78 rad/s, 0.64
    assert rot["source"] == "impedance" and rot["omega_n"] == rot["impedance_omega_n"]
    assert 1.5 < rot["omega_n"] < 4.0 and rot["delta"] > 1.0  # overdamped, as the paper's 2.58 rad/s, 1.44
    assert ilc["translation"]["eq38_holds"] and ilc["rotation"]["eq38_holds"]


def _bad_bag_checks(res: subprocess.CompletedProcess[str], out: Path, needle: str) -> None:
    assert res.returncode == 2
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("pandahrc: error: "), res.stderr
    assert needle in lines[0]
    assert "Traceback" not in res.stderr
    assert not (out / "summary.json").exists()
    assert not out.exists() or not any(out.iterdir())


def test_demo_without_pose_topic_fails_cleanly(tmp_path: Path) -> None:
    with PoseBagWriter(tmp_path / "wrong", ["/some/other_pose"]) as bag:
        for k in range(300):
            bag.write("/some/other_pose", k * 4_000_000, [0.3, 0.0, 0.5], [0.0, 0.0, 0.0, 1.0])
    out = tmp_path / "run"
    res = _cli("run", "--demo", str(tmp_path / "wrong"), "--task", "peg_in_hole", "--out", str(out))
    _bad_bag_checks(res, out, DEMO_TOPIC)


def test_truncated_demo_fails_cleanly(tmp_path: Path) -> None:
    src = next(DEMO.glob("*.mcap"))
    data = src.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    out = tmp_path / "run"
    res = _cli("run", "--demo", str(cut), "--task", "peg_in_hole", "--out", str(out))
    _bad_bag_checks(res, out, "damaged")


def test_unknown_task_and_used_output_folder(tmp_path: Path) -> None:
    res = _cli("run", "--demo", str(DEMO), "--task", "no_such_task", "--out", str(tmp_path / "a"))
    assert res.returncode == 2 and "no task 'no_such_task'" in res.stderr and "Traceback" not in res.stderr
    used = tmp_path / "used"
    used.mkdir()
    (used / "summary.json").write_text("{}")
    res = _cli("run", "--demo", str(DEMO), "--task", "peg_in_hole", "--out", str(used))
    assert res.returncode == 2 and "not empty" in res.stderr
    assert (used / "summary.json").read_text() == "{}"
