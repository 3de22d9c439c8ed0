"""Hardware and Cartesian impedance as two processes on wall-clock 1 kHz: no reflex, and the
controller answers most cycles (a loose bound below what ``pandahrc bench loop`` measures, not a
timing assertion: the count is of cycles, and the run ends on simulated time)."""

from __future__ import annotations

import pytest
from conftest import side_domain

from pandahrc.bench.loop import processes

SIM_TIME = 4.0


@pytest.mark.slow
def test_two_processes_realtime_without_a_reflex(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_DOMAIN_ID", side_domain(7))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    out = processes("realtime", SIM_TIME)
    assert out.get("error") is None, out
    assert out["cycles"] >= 0.99 * SIM_TIME * 1000
    assert out["reflex_errors"] == []
    # `pandahrc bench loop` measures 0.74-0.94 for this layout on two quiet shared cores (0.999 only
    # with SCHED_FIFO): a bound well below that, so only a broken loop fails it
    assert out["success_rate_overall"] >= 0.5


def test_the_processes_layout_takes_the_callers_settings() -> None:
    """``bench loop``'s processes run uses the caller's PANDAHRC_* settings for both nodes (the
    tail study's variants set their own); a wrong value is refused before anything runs."""
    from pandahrc.bench.loop import caller_variant

    plain = caller_variant({})
    assert (plain.gc, plain.cpus, plain.rt_priority) == ("freeze", {}, 0)
    v = caller_variant({"PANDAHRC_RT_PRIORITY": "10", "PANDAHRC_CPUS": "0", "PANDAHRC_GC": "default"})
    for role in ("hardware", "controller"):
        env = v.environment(role)
        assert (env["PANDAHRC_RT_PRIORITY"], env["PANDAHRC_CPUS"], env["PANDAHRC_GC"]) == (
            "10",
            "0",
            "default",
        )
    with pytest.raises(ValueError, match="PANDAHRC_RT_PRIORITY must be 1..99, got 0"):
        caller_variant({"PANDAHRC_RT_PRIORITY": "0"})
