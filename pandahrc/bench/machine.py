"""A description of the machine a benchmark ran on (goes into every benchmark JSON)."""

from __future__ import annotations

import os
import platform
from typing import Any

# /proc/cpuinfo fields that tell two VMs with the same model name apart ("AMD EPYC" covers
# several generations whose single-core speed differs by 2-3x)
_CPUINFO_FIELDS = {
    "model name": "cpu",
    "cpu family": "cpu_family",
    "model": "cpu_model",
    "cpu MHz": "cpu_mhz",
}


def cpuinfo(path: str = "/proc/cpuinfo") -> dict[str, Any]:
    """The first processor's model name, family, model and clock; what the file lacks is left out."""
    found: dict[str, Any] = {}
    try:
        with open(path) as f:
            for line in f:
                if not line.strip():
                    break  # the first processor's block is enough
                key, _, value = line.partition(":")
                name = _CPUINFO_FIELDS.get(key.strip())
                if name is not None and name not in found:
                    value = value.strip()
                    if name == "cpu_mhz":
                        try:
                            found[name] = float(value)
                        except ValueError:
                            continue
                    elif name in ("cpu_family", "cpu_model"):
                        found[name] = int(value) if value.isdigit() else value
                    else:
                        found[name] = value
    except OSError:
        pass
    return found


def machine_info() -> dict[str, Any]:
    cpu = cpuinfo()
    try:
        load = os.getloadavg()
    except OSError:
        load = (float("nan"),) * 3
    return {
        "cpu": cpu.pop("cpu", platform.processor() or ""),
        **cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "load_average_1min_at_start": load[0],
    }
