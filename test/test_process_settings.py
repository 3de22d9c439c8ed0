"""Process settings from the environment: parsed exactly, refused with the variable's name,
applied to this thread (affinity) and the collector (freeze)."""

from __future__ import annotations

import gc
import os
import subprocess
import sys

import pytest

from pandahrc.nodes.process_settings import (
    ProcessSettings,
    apply_scheduling,
    freeze_after_start_up,
    from_environment,
)


def test_defaults_and_values() -> None:
    assert from_environment({}) == ProcessSettings(gc="freeze", cpus=(), rt_priority=0)
    got = from_environment({"PANDAHRC_GC": "default", "PANDAHRC_CPUS": "0", "PANDAHRC_RT_PRIORITY": "10"})
    assert got == ProcessSettings(gc="default", cpus=(0,), rt_priority=10)


@pytest.mark.parametrize(
    ("env", "reason"),
    [
        ({"PANDAHRC_GC": "off"}, "PANDAHRC_GC must be one of freeze, default, got 'off'"),
        ({"PANDAHRC_CPUS": "one"}, "PANDAHRC_CPUS must be CPU indices like 0 or 0,1, got 'one'"),
        ({"PANDAHRC_CPUS": "0,999"}, "got [999]"),
        ({"PANDAHRC_RT_PRIORITY": "x"}, "PANDAHRC_RT_PRIORITY must be an integer 1..99, got 'x'"),
        ({"PANDAHRC_RT_PRIORITY": "0"}, "PANDAHRC_RT_PRIORITY must be 1..99, got 0"),
        ({"PANDAHRC_RT_PRIORITY": "100"}, "PANDAHRC_RT_PRIORITY must be 1..99, got 100"),
    ],
)
def test_refused_with_the_reason(env: dict[str, str], reason: str) -> None:
    with pytest.raises(ValueError) as info:
        from_environment(env)
    assert reason in str(info.value)


def test_affinity_and_freeze_in_a_child_process() -> None:
    code = (
        "import gc, os\n"
        "from pandahrc.nodes.process_settings import *\n"
        "s = from_environment()\n"
        "assert apply_scheduling(s) == []\n"
        "freeze_after_start_up(s)\n"
        "print(sorted(os.sched_getaffinity(0)), gc.get_freeze_count() > 0, applied() == s)\n"
    )
    env = dict(os.environ, PANDAHRC_CPUS="0", PANDAHRC_GC="freeze")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["[0]", "True", "True"]


@pytest.mark.parametrize("freeze", ["freeze_after_start_up(ProcessSettings(gc='freeze'))", "gc.freeze()"])
def test_a_frozen_process_frees_its_cycles_before_the_interpreter_ends(freeze: str) -> None:
    """A proxsuite QP in a reference cycle, frozen with the rest after start-up: the process's end
    collects it (nanobind's leak report stays silent); a bare ``gc.freeze()`` leaves it leaked."""
    code = (
        "import gc\n"
        "import numpy as np, proxsuite\n"
        "from pandahrc.nodes.process_settings import ProcessSettings, freeze_after_start_up\n"
        "class Stage:\n"
        "    def __init__(self):\n"
        "        self.qp = proxsuite.proxqp.dense.QP(2, 0, 0)\n"
        "        self.me = self\n"
        "stage = Stage()\n"
        f"{freeze}\n"
        "del stage\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    leaked = "nanobind: leaked" in out.stderr
    assert leaked == (freeze == "gc.freeze()"), out.stderr


def test_default_gc_leaves_the_collector_alone() -> None:
    before = gc.get_freeze_count()
    freeze_after_start_up(ProcessSettings(gc="default"))
    assert gc.get_freeze_count() == before and gc.isenabled()
    assert apply_scheduling(ProcessSettings(gc="default")) == []


def test_a_node_refuses_a_bad_setting_in_one_line_with_exit_2() -> None:
    env = dict(os.environ, PANDAHRC_GC="sometimes", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run(
        [sys.executable, "-m", "pandahrc.cli.main", "run", "cartesian_impedance_controller"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2
    assert out.stderr.strip() == "error: PANDAHRC_GC must be one of freeze, default, got 'sometimes'"


def test_a_hardware_that_would_poll_under_fifo_on_one_cpu_refuses_in_one_line_with_exit_2() -> None:
    allowed = subprocess.run(
        [sys.executable, "-c", "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"],
        capture_output=True,
    )
    if allowed.returncode != 0:
        pytest.skip("SCHED_FIFO is not permitted here")
    env = dict(
        os.environ, PANDAHRC_RT_PRIORITY="1", PANDAHRC_CPUS="0", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"
    )
    out = subprocess.run(
        [
            *(sys.executable, "-m", "pandahrc.cli.main", "run", "hardware_node", "--ros-args"),
            *("-p", "clock_mode:=realtime", "-p", "spin_margin:=0.001"),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2
    assert out.stderr.strip() == (
        "error: parameter 'spin_margin' 0.001 polls without sleeping, and this process runs SCHED_FIFO "
        "on one CPU: its DDS threads would never run and no command would arrive (set spin_margin:=0, "
        "or give the process more CPUs)"
    )
