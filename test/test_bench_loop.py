"""bench loop's suite: plain / recorded pairs of the teach_session chain in alternating order, medians."""

from __future__ import annotations

import statistics
from typing import Any

import pytest

from pandahrc.bench.loop import suite


def test_the_suite_alternates_its_pairs_in_new_processes_and_reports_their_medians(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import pandahrc.bench.loop as loop

    order: list[bool] = []
    in_child = loop._suite_run_in_child

    def spy(sim_time: float, record: str | None) -> dict[str, Any]:
        order.append(record is not None)
        return in_child(sim_time, record)

    monkeypatch.setattr(loop, "_suite_run_in_child", spy)
    out = suite(0.3, rounds=3)
    assert order == [False, True, True, False, False, True]  # the order alternates pair by pair
    rounds = out["rounds"]
    assert [r["first"] for r in rounds] == ["plain", "recorded", "plain"]
    assert len(rounds) == 3
    for label in ("plain", "recorded"):
        for key in ("real_time_factor", "wall_time"):
            assert out[label][key] == statistics.median(r[label][key] for r in rounds)
    extras = [r["recorded"]["wall_time"] / r["plain"]["wall_time"] - 1.0 for r in rounds]
    assert [r["recording_extra_wall_time"] for r in rounds] == extras
    assert out["recording_extra_wall_time"] == statistics.median(extras)
    assert out["same_digest"] and out["plain"]["digest"] == out["recorded"]["digest"]
    assert out["recorded"]["messages_recorded"] > 18 * 300  # every 1 kHz topic, 0.3 s


def test_a_failed_run_says_why_in_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    import pandahrc.bench.loop as loop

    monkeypatch.setattr(loop, "_SUITE_CHILD", "import sys; sys.exit('no teach_session here')")
    with pytest.raises(RuntimeError, match=r"failed \(exit 1\): no teach_session here"):
        loop._suite_run_in_child(0.3, None)
