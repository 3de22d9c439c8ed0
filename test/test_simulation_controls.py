"""hardware_node simulation controls on loopback DDS: pause, step N cycles, speed factor; lockstep refuses."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import spin_until
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from pandahrc.nodes import composition
from pandahrc.nodes.composition import make_executor, spin_paced
from pandahrc.nodes.hardware_node import HardwareNode
from pandahrc.plant.robot_state import RobotMode
from pandahrc.plant.simulated_panda import DT_NS
from pandahrc.ros import topics
from pandahrc.ros.transport import STATE_QOS


def _hw(**params) -> HardwareNode:
    return HardwareNode(
        parameter_overrides=[Parameter(k, value=v) for k, v in params.items()], use_global_arguments=False
    )


def _state_stamps(tester) -> list[int]:
    """The stamps [ns] of every joint state ``tester`` receives, appended as they come."""
    stamps: list[int] = []
    tester.create_subscription(
        JointState,
        topics.JOINT_STATES,
        lambda m: stamps.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
        STATE_QOS,
    )
    return stamps


def _count_ticks(hw) -> dict[str, int]:
    """Count the paced loop's calls of ``hw.realtime_tick`` in the returned ``["n"]``."""
    ticks = {"n": 0}
    tick = hw.realtime_tick

    def counted() -> None:
        ticks["n"] += 1
        tick()

    hw.realtime_tick = counted
    return ticks


def _call(ex, client, request, hw=None):
    """Call a service over DDS; with ``hw`` the realtime loop keeps ticking meanwhile."""
    assert client.wait_for_service(timeout_sec=5.0)
    fut = client.call_async(request)
    if hw is None:
        assert spin_until(ex, fut.done, 5.0)
    else:
        end = time.monotonic() + 5.0
        spin_paced(ex, [hw], until=lambda: fut.done() or time.monotonic() > end)
    assert fut.done()
    return fut.result()


@pytest.mark.slow
def test_realtime_pause_step_resume_with_a_live_controller(ros):
    from pandahrc.nodes.cartesian_impedance_controller import CartesianImpedanceControllerNode

    # at a tenth of real time the controller has 10 ms of wall time per cycle on a loaded machine
    hw = _hw(clock_mode="realtime", autostart=False, step_count=5, speed_factor=0.1)
    ctrl = CartesianImpedanceControllerNode(use_global_arguments=False)
    tester = ros.create_node("sim_controls_tester")
    stamps = _state_stamps(tester)
    pause = tester.create_client(SetBool, topics.PAUSE)
    step = tester.create_client(Trigger, topics.STEP)
    ex = make_executor()
    for n in (hw, ctrl, tester):
        ex.add_node(n)
    assert spin_until(
        ex,
        lambda: (
            hw.pub_joint_states.get_subscription_count() >= 2
            and hw.count_publishers(topics.TORQUE_COMMAND) >= 1
        ),
        5.0,
    )
    hw.start()
    spin_paced(ex, [hw], until=lambda: hw.cycles >= 50)

    # stepping while running is refused with the reason
    r = _call(ex, step, Trigger.Request(), hw)
    assert not r.success and "paused" in r.message

    r = _call(ex, pause, SetBool.Request(data=True), hw)
    assert r.success and r.message.startswith("paused at t=")
    frozen, cycles, fresh = hw.plant.time_ns, hw.cycles, hw.fresh_cycles
    spin_until(ex, lambda: False, 0.3)  # deliver what was in flight before the pause
    published = len(stamps)
    # 50 more ticks of the paced loop while paused: nothing steps, nothing is published
    ticks = _count_ticks(hw)
    spin_paced(ex, [hw], until=lambda: ticks["n"] >= 50)
    assert hw.plant.time_ns == frozen and hw.cycles == cycles
    assert len(stamps) == published and max(stamps) <= frozen

    # one step call: exactly step_count cycles, each state answered by the controller
    r = _call(ex, step, Trigger.Request(), hw)
    assert r.success and "advancing 5 cycle(s)" in r.message
    ticks["n"] = 0
    spin_paced(ex, [hw], until=lambda: ticks["n"] >= 50)
    assert hw.plant.time_ns == frozen + 5 * DT_NS and hw.cycles == cycles + 5
    assert hw.fresh_cycles == fresh + 5
    spin_until(ex, lambda: False, 0.3)
    assert sorted(s for s in stamps if s > frozen) == [frozen + k * DT_NS for k in range(1, 6)]

    # a pause is not a communication loss: the controller answered every cycle, no reflex on resume
    r = _call(ex, pause, SetBool.Request(data=False), hw)
    assert r.success and r.message.startswith("running at t=")
    spin_paced(ex, [hw], until=lambda: hw.cycles >= cycles + 55)
    assert hw.plant.time_ns >= frozen + 55 * DT_NS
    assert hw.plant.mode != RobotMode.REFLEX and not hw.plant.current_errors, (
        hw.plant.current_errors,
        hw.fresh_cycles,
        hw.cycles,
        frozen,
    )
    for n in (hw, ctrl, tester):
        ex.remove_node(n)
        n.destroy_node()


def test_speed_factor_sets_the_tick_period_and_is_range_checked(ros):
    hw = _hw(clock_mode="realtime", autostart=False)
    assert hw.tick_period == pytest.approx(1e-3)
    assert hw.set_parameters([Parameter("speed_factor", value=0.5)])[0].successful
    assert hw.tick_period == pytest.approx(2e-3)
    for bad in (20.0, 0.01, float("nan")):
        result = hw.set_parameters([Parameter("speed_factor", value=bad)])[0]
        assert not result.successful and "speed_factor" in result.reason
    assert hw.speed_factor == 0.5
    with pytest.raises(ValueError, match="speed_factor"):
        _hw(clock_mode="realtime", speed_factor=11.0)
    hw.destroy_node()


class _Ticker:
    def __init__(self, period: float) -> None:
        self.tick_period = period
        self.ticks = 0

    def realtime_tick(self) -> None:
        self.ticks += 1


class _IdleExecutor:
    def spin_once(self, timeout_sec: float = 0.0) -> None:
        pass


@pytest.mark.parametrize(("speed", "ticks"), [(0.5, 50), (1.0, 100), (4.0, 400)])
def test_spin_paced_ticks_at_the_speed_factor(ros, monkeypatch, speed, ticks):
    """A clock that advances 10 us per read: 100 ms of it gives 100 ms * speed / 1 ms ticks."""
    clock = {"t": 0.0}

    def perf_counter() -> float:
        clock["t"] += 1e-5
        return clock["t"]

    monkeypatch.setattr(composition.time, "perf_counter", perf_counter)
    node = _Ticker(1e-3 / speed)
    spin_paced(_IdleExecutor(), [node], until=lambda: clock["t"] >= 0.1)
    assert abs(node.ticks - ticks) <= 10  # `until` is read every 10 ticks


class _StallingTicker(_Ticker):
    """Ticks on a fake clock; the tick numbered ``stall_at`` takes ``stall`` seconds; every state
    is answered at once (``answers``) or never."""

    def __init__(self, clock: dict[str, float], stall_at: int, stall: float, answers: bool) -> None:
        super().__init__(1e-3)
        self.clock, self.stall_at, self.stall, self.answers = clock, stall_at, stall, answers
        self.times: list[float] = []
        self.skipped: list[int] = []

    def realtime_tick(self) -> None:
        self.times.append(self.clock["t"])
        self.ticks += 1
        if self.ticks == self.stall_at:
            self.clock["t"] += self.stall

    def answered(self) -> bool:
        return self.answers

    def skip_cycles(self, n: int) -> None:
        self.skipped.append(n)


class _WaitingExecutor:
    """No events ever arrive: a wait lasts its whole timeout on the fake clock."""

    def __init__(self, clock: dict[str, float]) -> None:
        self.clock = clock

    def spin_once(self, timeout_sec: float = 0.0) -> None:
        self.clock["t"] += timeout_sec


def _run_stalling(
    monkeypatch, stall: float, answers: bool, ticks: int, spin_margin: float | None = None
) -> _StallingTicker:
    """``spin_margin`` None: the loop always polls; 0: it only waits (on a :class:`_WaitingExecutor`)."""
    clock = {"t": 0.0}

    def perf_counter() -> float:
        clock["t"] += 1e-5
        return clock["t"]

    monkeypatch.setattr(composition.time, "perf_counter", perf_counter)
    node = _StallingTicker(clock, stall_at=10, stall=stall, answers=answers)
    executor = _IdleExecutor() if spin_margin is None else _WaitingExecutor(clock)
    spin_paced(executor, [node], until=lambda: node.ticks >= ticks, spin_margin=spin_margin)
    return node


def test_a_late_tick_catches_up_only_as_fast_as_the_states_are_answered(ros, monkeypatch):
    """25 ms late: answered at once, the missed cycles run back to back and the schedule is
    kept; never answered, every state still gets a whole period (no burst of misses)."""
    quick = _run_stalling(monkeypatch, 0.025, answers=True, ticks=60)
    gaps = np.diff(quick.times)[10:]  # from the tick after the stalled one
    assert quick.skipped == []
    assert (gaps[:20] < 0.2e-3).all()  # the 24 missed cycles, caught up
    assert np.median(gaps[30:]) == pytest.approx(1e-3, abs=0.05e-3)  # then on schedule again
    assert quick.times[-1] == pytest.approx(59e-3, abs=0.5e-3)  # tick 60 on time: the stall made up

    dead = _run_stalling(monkeypatch, 0.025, answers=False, ticks=40)
    gaps = np.diff(dead.times)[10:]
    assert dead.skipped == []
    assert gaps.min() >= 1e-3  # one period per state, behind the schedule by the stall


def test_a_loop_that_only_waits_catches_up_as_fast_as_one_that_polls(ros, monkeypatch):
    """``spin_margin`` 0: a due tick's remaining executor turns do not wait for a timeout, so
    the 24 cycles missed in a 25 ms stall still run back to back and the schedule is kept."""
    node = _run_stalling(monkeypatch, 0.025, answers=True, ticks=60, spin_margin=0.0)
    gaps = np.diff(node.times)[10:]
    assert node.skipped == []
    assert (gaps[:20] < 0.2e-3).all()
    assert np.median(gaps[30:]) == pytest.approx(1e-3, abs=0.05e-3)
    assert node.times[-1] == pytest.approx(59e-3, abs=0.5e-3)


def test_a_tick_too_late_to_catch_up_skips_the_cycles_and_says_so(ros, monkeypatch):
    node = _run_stalling(monkeypatch, 0.2, answers=True, ticks=30)
    assert node.skipped == [199]
    assert np.diff(node.times)[10:].min() > 0.9e-3  # the schedule restarts from the late tick


def test_a_hardware_started_paused_publishes_nothing_until_resumed(ros):
    hw = _hw(clock_mode="realtime", start_paused=True, speed_factor=0.5)
    tester = ros.create_node("sim_controls_start_paused")
    stamps = _state_stamps(tester)
    pause = tester.create_client(SetBool, topics.PAUSE)
    ex = make_executor()
    for n in (hw, tester):
        ex.add_node(n)
    assert spin_until(ex, lambda: hw.pub_joint_states.get_subscription_count() >= 1, 5.0)
    assert hw.paused
    ticks = _count_ticks(hw)
    spin_paced(ex, [hw], until=lambda: ticks["n"] >= 50)
    spin_until(ex, lambda: False, 0.2)
    assert stamps == [] and hw.cycles == 0 and hw.plant.time_ns == 0
    r = _call(ex, pause, SetBool.Request(data=False), hw)
    assert r.success and r.message == "running at t=0.000 s"
    ticks["n"] = 0
    spin_paced(ex, [hw], until=lambda: ticks["n"] >= 50)
    spin_until(ex, lambda: len(stamps) >= 10, 2.0)
    # resumed, with no controller yet: the robot is only read, every tick
    assert len(stamps) >= 10 and set(stamps) == {0} and hw.cycles == 0
    for n in (hw, tester):
        ex.remove_node(n)
        n.destroy_node()


def test_lockstep_refuses_pause_step_and_speed_factor_with_the_reason(ros):
    hw = _hw()
    tester = ros.create_node("sim_controls_lockstep")
    ex = make_executor()
    for n in (hw, tester):
        ex.add_node(n)
    for client, request in (
        (tester.create_client(SetBool, topics.PAUSE), SetBool.Request(data=True)),
        (tester.create_client(Trigger, topics.STEP), Trigger.Request()),
    ):
        r = _call(ex, client, request)
        assert not r.success and "clock_mode realtime only" in r.message
    result = hw.set_parameters([Parameter("speed_factor", value=2.0)])[0]
    assert not result.successful and "clock_mode realtime only" in result.reason
    assert hw.speed_factor == 1.0 and not hw.paused
    with pytest.raises(ValueError, match="speed_factor"):
        _hw(speed_factor=2.0)
    with pytest.raises(ValueError, match="start_paused.*clock_mode realtime only"):
        _hw(start_paused=True)
    for n in (hw, tester):
        ex.remove_node(n)
        n.destroy_node()


def test_polling_under_sched_fifo_on_one_cpu_is_refused_with_the_reason(ros, monkeypatch):
    """Polling between ticks under SCHED_FIFO on one CPU keeps the process's own DDS threads off
    it; the default only waits and runs there; on more CPUs polling runs (with a warning)."""
    from pandahrc.nodes import hardware_node

    monkeypatch.setattr(hardware_node, "realtime_policy", lambda: "SCHED_FIFO")
    monkeypatch.setattr(hardware_node.os, "sched_getaffinity", lambda pid: {1})
    with pytest.raises(ValueError, match=r"'spin_margin' 0.001 polls .* on one CPU.*spin_margin:=0"):
        _hw(clock_mode="realtime", spin_margin=0.001)
    hw = _hw(clock_mode="realtime")
    assert hw.spin_margin == 0.0
    hw.destroy_node()
    lockstep = _hw(spin_margin=0.001)  # lockstep is not paced: nothing polls
    lockstep.destroy_node()
    monkeypatch.setattr(hardware_node.os, "sched_getaffinity", lambda pid: {0, 1})
    hw = _hw(clock_mode="realtime", spin_margin=0.001)
    assert hw.spin_margin == 0.001
    hw.destroy_node()


def _cli(ex, hw, *words: str) -> subprocess.CompletedProcess:
    """``pandahrc sim ...`` in its own process while this one keeps the hardware ticking."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "pandahrc.cli.main", "sim", *words],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    end = time.monotonic() + 120.0
    spin_paced(ex, [hw], until=lambda: proc.poll() is not None or time.monotonic() > end)
    out, err = proc.communicate(timeout=30)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.slow
def test_pandahrc_sim_pauses_steps_resumes_and_sets_the_speed(ros):
    hw = _hw(clock_mode="realtime", speed_factor=0.5)  # no controller: the brake holds the robot
    ex = make_executor()
    ex.add_node(hw)
    try:
        r = _cli(ex, hw, "step", "3")
        assert r.returncode == 2 and "paused" in r.stderr and r.stderr.count("\n") == 1, r.stderr
        r = _cli(ex, hw, "pause")
        assert r.returncode == 0 and r.stdout.startswith("paused at t="), r.stderr
        frozen = hw.plant.time_ns
        r = _cli(ex, hw, "step", "3")
        assert r.returncode == 0 and "advancing 3 cycle(s)" in r.stdout, r.stderr
        spin_paced(ex, [hw], until=lambda: hw.plant.time_ns >= frozen + 3 * DT_NS)
        r = _cli(ex, hw, "speed", "2")
        assert r.returncode == 0 and hw.speed_factor == 2.0 and hw.step_count == 3
        assert hw.plant.time_ns == frozen + 3 * DT_NS  # still paused after the three cycles
        r = _cli(ex, hw, "speed", "50")
        assert r.returncode == 2 and "speed_factor refused" in r.stderr and hw.speed_factor == 2.0
        r = _cli(ex, hw, "resume")
        assert r.returncode == 0 and r.stdout.startswith("running at t=")
        assert hw.plant.time_ns > frozen + 3 * DT_NS
    finally:
        ex.remove_node(hw)
        hw.destroy_node()
