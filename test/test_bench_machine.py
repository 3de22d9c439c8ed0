"""The machine description every benchmark JSON carries."""

from __future__ import annotations

import time
from pathlib import Path

from pandahrc.bench.machine import (
    CpuSteal,
    StealSampler,
    cpu_ticks,
    cpuinfo,
    finish_machine_info,
    machine_info,
)

_TWO_PROCESSORS = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 26
model\t\t: 2
model name\t: AMD EPYC
cpu MHz\t\t: 2596.120

processor\t: 1
cpu family\t: 25
model\t\t: 1
model name\t: Other
cpu MHz\t\t: 1000.000
"""


def test_cpuinfo_reads_the_first_processor_only(tmp_path: Path) -> None:
    path = tmp_path / "cpuinfo"
    path.write_text(_TWO_PROCESSORS)
    assert cpuinfo(str(path)) == {
        "cpu": "AMD EPYC",
        "cpu_family": 26,
        "cpu_model": 2,
        "cpu_mhz": 2596.12,
    }


def test_cpuinfo_leaves_out_what_it_cannot_read(tmp_path: Path) -> None:
    path = tmp_path / "cpuinfo"
    path.write_text("model name\t: X\ncpu MHz\t\t: fast\n")
    assert cpuinfo(str(path)) == {"cpu": "X"}
    assert cpuinfo(str(tmp_path / "missing")) == {}


def test_machine_info_has_the_keys_the_docs_quote() -> None:
    info = machine_info()
    for key in ("cpu", "cores", "python", "platform", "load_average_1min_at_start"):
        assert key in info


def _stat(path: Path, user: int, idle: int, steal: int) -> None:
    path.write_text(f"cpu  {user} 0 10 {idle} 0 0 0 {steal} 0 0\ncpu0 1 2 3 4 5 6 7 8 9 10\n")


def test_cpu_steal_is_the_hypervisors_share_of_the_span(tmp_path: Path) -> None:
    path = tmp_path / "stat"
    _stat(path, user=100, idle=1000, steal=5)
    assert cpu_ticks(str(path)) == {
        "user": 100,
        "nice": 0,
        "system": 10,
        "idle": 1000,
        "iowait": 0,
        "irq": 0,
        "softirq": 0,
        "steal": 5,
    }
    steal = CpuSteal(str(path))
    assert steal.fraction() is None  # no time passed
    _stat(path, user=160, idle=1030, steal=15)  # 60 + 30 + 10 ticks, 10 of them stolen
    assert steal.fraction() == 0.1


def test_cpu_steal_unreadable_gives_none(tmp_path: Path) -> None:
    assert cpu_ticks(str(tmp_path / "missing")) is None
    (tmp_path / "stat").write_text("intr 1 2 3\n")
    assert cpu_ticks(str(tmp_path / "stat")) is None
    assert CpuSteal(str(tmp_path / "missing")).fraction() is None


def test_finish_machine_info_adds_the_end_load_and_the_steal() -> None:
    info = machine_info()
    finish_machine_info(info, CpuSteal())
    assert "load_average_1min_at_end" in info
    steal = info["cpu_steal_fraction"]
    assert steal is None or 0.0 <= steal <= 1.0


def test_steal_sampler_keeps_each_period_and_finds_the_burst(tmp_path: Path) -> None:
    path = tmp_path / "stat"
    _stat(path, user=0, idle=0, steal=0)
    sampler = StealSampler(period=1.0, path=str(path))
    for user, idle, steal in ((100, 100, 0), (150, 120, 30), (250, 220, 30)):
        _stat(path, user=user, idle=idle, steal=steal)
        sampler.sample()
    # 10 system ticks stay constant, so each period's total is its user + idle + steal change
    assert sampler.fractions == [0.0, 30 / 100, 0.0]
    assert sampler.summary() == {
        "cpu_steal_period_s": 1.0,
        "cpu_steal_worst_period": 0.3,
        "cpu_steal_periods_over_5_percent": 1,
        "cpu_steal_periods": 3,
        "cpu_steal_by_period": [0.0, 0.3, 0.0],
    }


def test_steal_sampler_thread_samples_until_stopped() -> None:
    sampler = StealSampler(period=0.01).start()
    time.sleep(0.1)
    sampler.stop()
    n = len(sampler.fractions)
    if cpu_ticks() is not None:
        assert n >= 1
    time.sleep(0.05)
    assert len(sampler.fractions) == n  # stopped
