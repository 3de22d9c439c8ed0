"""A description of the machine a benchmark ran on (goes into every benchmark JSON)."""

from __future__ import annotations

import os
import platform
import threading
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


# the fields of /proc/stat's "cpu" line, in order (proc(5)); guest time is already in user
_STAT_FIELDS = ("user", "nice", "system", "idle", "iowait", "irq", "softirq", "steal")


def cpu_ticks(path: str = "/proc/stat") -> dict[str, int] | None:
    """The machine's CPU time by kind since boot [clock ticks, all CPUs], or None off Linux."""
    try:
        with open(path) as f:
            first = f.readline().split()
    except OSError:
        return None
    if not first or first[0] != "cpu":
        return None
    values = [int(v) for v in first[1 : 1 + len(_STAT_FIELDS)] if v.isdigit()]
    if len(values) < len(_STAT_FIELDS):
        return None
    return dict(zip(_STAT_FIELDS, values, strict=True))


class CpuSteal:
    """The share of the machine's CPU time its hypervisor gave to others over a span.

    A virtual machine's vCPU can be descheduled by the host ("steal" in ``/proc/stat``); a 1 kHz
    loop then misses deadlines that no setting inside the machine can prevent, so every realtime
    figure carries this beside the load average.
    """

    def __init__(self, path: str = "/proc/stat") -> None:
        self._path = path
        self._start = cpu_ticks(path)

    def fraction(self) -> float | None:
        """Steal ticks over all ticks since construction (None if unreadable or no time passed)."""
        end = cpu_ticks(self._path)
        if self._start is None or end is None:
            return None
        return _steal_between(self._start, end)


def _steal_between(a: dict[str, int], b: dict[str, int]) -> float | None:
    total = sum(b.values()) - sum(a.values())
    return None if total <= 0 else (b["steal"] - a["steal"]) / total


class StealSampler:
    """The steal of every ``period`` s of a run, to tell a burst from a steady share.

    A realtime reflex needs ~20 ms without a command; a run's mean steal of 1 % can hide one
    second at 30 %. :meth:`start` samples ``/proc/stat`` in a daemon thread (one read a period);
    :meth:`summary` gives the worst period, how many periods were above 5 % and every period's
    steal in order (to set against the time of a reflex).
    """

    def __init__(self, period: float = 1.0, path: str = "/proc/stat") -> None:
        self.period = float(period)
        self._path = path
        self._last = cpu_ticks(path)
        self.fractions: list[float] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def sample(self) -> None:
        """Close one period: the steal since the last sample."""
        now = cpu_ticks(self._path)
        if now is None or self._last is None:
            return
        fraction = _steal_between(self._last, now)
        self._last = now
        if fraction is not None:
            self.fractions.append(fraction)

    def start(self) -> StealSampler:
        def run() -> None:
            while not self._stop.wait(self.period):
                self.sample()

        self._thread = threading.Thread(target=run, name="steal-sampler", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()

    def summary(self) -> dict[str, Any]:
        f = self.fractions
        return {
            "cpu_steal_period_s": self.period,
            "cpu_steal_worst_period": max(f) if f else None,
            "cpu_steal_periods_over_5_percent": sum(x > 0.05 for x in f),
            "cpu_steal_periods": len(f),
            "cpu_steal_by_period": [round(x, 4) for x in f],
        }


def finish_machine_info(info: dict[str, Any], steal: CpuSteal) -> None:
    """Add the load average at the end and the CPU steal over the run to ``machine_info()``."""
    try:
        info["load_average_1min_at_end"] = os.getloadavg()[0]
    except OSError:
        info["load_average_1min_at_end"] = float("nan")
    info["cpu_steal_fraction"] = steal.fraction()
