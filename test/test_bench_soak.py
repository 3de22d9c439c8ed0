"""``pandahrc bench soak``: the realtime chain as processes under every kind of injected fault.

A short soak (about 40 s of wall time after the robot first moves, the hardware at speed factor
0.1 so a loaded two-core machine keeps up): the report has every key, every injected fault is
detected and recovered, no reflex happened that was not injected, and the recorder's bag lost
nothing up to its kill.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from conftest import side_domain

from pandahrc.bench.soak import FAULT_KINDS, soak

KEYS = (
    "rss_growth_mb",
    "faults_injected",
    "faults_recovered",
    "unexpected_reflexes",
    "success_rate_outside_faults",
    "bag_messages_lost",
    "time_to_recover_s",
    "commands_refused",
    "machine",
)


@pytest.mark.slow
def test_short_soak_recovers_every_fault(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("ROS_DOMAIN_ID", side_domain(19))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    out = soak(0.6, warmup_s=10.0, fault_period_s=3.0, speed_factor=0.1, progress=False)
    (tmp_path / "soak.json").write_text(json.dumps(out, default=float))
    shutil.rmtree(out["logs"], ignore_errors=True)
    assert all(k in out for k in KEYS), sorted(out)
    # the schedule starts with the controller kill, whatever else fits in the time
    assert out["faults"][0]["kind"] == "controller_kill" and out["faults_injected"] >= 2, out["faults"]
    assert [f["kind"] for f in out["faults"]] == [
        FAULT_KINDS[i % len(FAULT_KINDS)] for i in range(out["faults_injected"])
    ]
    assert out["faults_recovered"] == out["faults_injected"], out["faults"]
    assert out["faults"][0]["errors"] == "communication_constraints_violation"
    assert out["unexpected_reflexes"] == 0, out["reflexes"]
    assert out["bag_messages_lost"] == 0 and out["bag_messages_lost_unknown"] == 0
    bursts = [f for f in out["faults"] if f["kind"] == "bad_commands"]
    assert all(f["refused"] == 20 for f in bursts)
    assert out["commands_refused"] == 20 * len(bursts)
    assert out["process_exits"] == []
