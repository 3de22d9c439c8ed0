"""The machine description every benchmark JSON carries."""

from __future__ import annotations

from pathlib import Path

from pandahrc.bench.machine import cpuinfo, machine_info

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
