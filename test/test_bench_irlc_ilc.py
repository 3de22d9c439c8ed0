"""``pandahrc bench irlc-ilc``: the per-run and side-by-side figures, one real short campaign, refusals."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pandahrc.bench.irlc_ilc import first_completion, run_figures, summarize
from pandahrc.experiments.learning.tasks import TaskError, load_task

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "bags" / "demo_peg_in_hole"


def _run(method, seed, completed, dF, V=None, reflex=None, h=None):
    n = len(completed)
    return {
        "method": method,
        "h_cutoff_hz": h,
        "seed": seed,
        "completed": completed,
        "reflex": reflex or [False] * n,
        "V": V or [float(n - i) for i in range(n)],
        "dF_mean": dF,
    }


def test_first_completion_and_what_follows_it():
    assert first_completion([False, False, True, False]) == 2
    assert first_completion([False, False]) is None
    f = run_figures(
        _run(
            "ilc",
            0,
            [False, True, False, True, False],
            [0, 0.8, 1.5, 2.0, 2.5],
            V=[3.0, 1.0, 1.2, 0.9, 0.8],
            reflex=[False, False, False, False, True],
            h=1.0,
        )
    )
    assert f == {
        "first_completion": 1,
        "later_iterations": 3,
        "later_completed": 1,
        "reflexes": 1,
        "V_decreasing_until_completion": True,  # 3.0 > 1.0; the rise after completion is not judged
        "dF_mean_at_completion": 0.8,
    }
    never = run_figures(_run("irlc", 0, [False, False, False], [0, 1, 2], V=[3.0, 2.0, 2.5]))
    assert never["first_completion"] is None and never["dF_mean_at_completion"] is None
    assert never["V_decreasing_until_completion"] is False  # judged over every iteration


def test_summary_compares_each_ilc_configuration_with_irlc_on_the_same_seeds():
    runs = [
        _run("irlc", 0, [False, False, True], [0, 0.5, 0.6]),
        _run("irlc", 1, [False, True, True], [0, 0.5, 0.7]),
        _run("ilc", 0, [False, True, False], [0, 2.4, 3.0], h=1.0),
        _run("ilc", 1, [False, False, False], [0, 2.0, 3.0], h=1.0),
        _run("ilc", 0, [False, False, True], [0, 1.0, 1.2], h=0.3),
        _run("ilc", 1, [False, True, True], [0, 2.0, 1.0], h=0.3),
    ]
    s = summarize(runs)
    assert set(s["configs"]) == {"irlc", "ilc f_H=1 Hz", "ilc f_H=0.3 Hz"}
    irlc = s["configs"]["irlc"]
    assert irlc["first_completion"] == [2, 1] and irlc["first_completion_median"] == 1.5
    assert irlc["kept_after_first_completion"] == 1.0  # seed 1's iteration 2
    ilc1 = s["comparisons"]["ilc f_H=1 Hz"]
    # seed 0: ILC first at 1 < IRLC's 2 (not later), |dF| 2.4 / 0.6; seed 1: the ILC never completes
    assert ilc1["ilc_later_than_irlc"] == 1 and ilc1["seeds_compared"] == 2
    assert ilc1["dF_ratio_ilc_to_irlc"] == pytest.approx([4.0])
    assert ilc1["dF_ratio_at_least_target"] == 1
    assert s["configs"]["ilc f_H=1 Hz"]["never_completed"] == 1
    ilc03 = s["comparisons"]["ilc f_H=0.3 Hz"]
    assert ilc03["ilc_later_than_irlc"] == 0  # 2 vs 2 and 1 vs 1 are not later
    assert ilc03["dF_ratio_ilc_to_irlc"] == pytest.approx([1.2 / 0.6, 2.0 / 0.5])
    assert ilc03["dF_ratio_mean"] == pytest.approx(3.0)


def test_task_overrides_merge_and_are_checked():
    task = load_task("peg_in_hole")
    faster = task.with_overrides({"ilc": {"h_cutoff_hz": 3.0}})
    assert faster.ilc_options["h_cutoff_hz"] == 3.0
    assert faster.ilc_options["q_cutoff_hz"] == task.ilc_options["q_cutoff_hz"]  # merged, not replaced
    assert task.ilc_options["h_cutoff_hz"] == 1.0  # the original is untouched
    with pytest.raises(TaskError, match="ilc.models"):
        task.with_overrides({"ilc": {"models": {"translation": "guess"}}})


def _bench(*args: str, timeout: float = 300.0) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(
        [sys.executable, "-m", "pandahrc.cli.main", "bench", "irlc-ilc", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=str(REPO),
    )


@pytest.mark.slow
def test_short_campaign_writes_json_and_figure(tmp_path: Path) -> None:
    out, png = tmp_path / "b.json", tmp_path / "b.png"
    # the first 3 s of the demonstration (free motion, no box): both methods must cut the lag
    r = _bench(
        "--duration",
        "3",
        "--iterations",
        "2",
        "--seeds",
        "0",
        "--h-cutoff",
        "1",
        "3",
        "--jobs",
        "2",
        "--json",
        str(out),
        "--figure",
        str(png),
        "--no-progress",
    )
    assert r.returncode == 0, r.stderr
    result = json.loads(out.read_text())
    assert set(result["configs"]) == {"irlc", "ilc f_H=1 Hz", "ilc f_H=3 Hz"}
    assert len(result["runs"]) == 3 and result["paper"]["ilc_first_completion"] == 14
    assert result["via"] == "direct"
    # one plant seed, one demonstration: iteration 0 (the demonstration itself) is the same run
    assert len({run["digest"][0] for run in result["runs"]}) == 1
    for run in result["runs"]:
        assert len(run["tracking_error"]) == 2
        assert run["tracking_error"][1] < 0.7 * run["tracking_error"][0], run["method"]
        assert run["dF_mean"][0] == 0.0 and run["dF_mean"][1] > 0.0
    ilc = {run["h_cutoff_hz"]: run for run in result["runs"] if run["method"] == "ilc"}
    # a higher H cut-off learns more per iteration (Eq. 37: 1 - G L = H on the model)
    assert ilc[3.0]["tracking_error"][1] < ilc[1.0]["tracking_error"][1]
    assert png.stat().st_size > 10_000 and "vs irlc" in r.stdout


@pytest.mark.slow
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--task", "peg_in_hole_stiffer"], "starts from the reference learned"),
        (["--h-cutoff", "1", "1"], "repeated"),
        (["--h-cutoff", "600"], "h_cutoff_hz must be in"),
        (["--demo", "/nonexistent/bag"], "bag"),
        (["--task", "no_such_task"], "no task"),
        (["--iterations", "0"], "integer >= 1"),
        (["--via", "nodes", "--jobs", "2"], "use --jobs 1"),
    ],
)
def test_bad_input_is_refused_in_one_line(args, message):
    r = _bench(*args, "--no-progress", timeout=60.0)
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr
