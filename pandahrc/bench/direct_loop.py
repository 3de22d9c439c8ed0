"""The 1 kHz loop without ROS: the Cartesian impedance controller's stage on the plant, timed.

The ``cartesian_impedance_controller`` stage (:class:`~pandahrc.stages.cartesian_impedance.
CartesianImpedanceStage`, the node's parameter defaults) runs on the one closed loop
(:func:`pandahrc.experiments.closed_loop.run_closed_loop`): per state, the stage's step (model
terms, equilibrium filter toward the goal, the law of thesis Eq. 2.31), the plant's
``submit("torque", tau, stamp)`` answering the state and ``step()``. It is the lockstep chain
``hardware_node`` + ``cartesian_impedance_controller`` minus the messages, so the digest (the
hardware node's sha256 of ``q``, ``dq``, ``tau_J`` of every state from the initial one on) is
the one ``pandahrc scenario run`` gives for that chain, ``--via nodes`` or ``--via direct``.

Per cycle, ``time.perf_counter`` spans:

* ``controller``: the stage's whole ``step``;
* ``dynamics`` and ``law``: inside it, the model terms (:meth:`RobotModel.compute`) and the law
  (:meth:`CartesianImpedance.compute`); the rest of ``controller`` is the target filter, the
  stage's own bookkeeping and these two spans' clock reads;
* ``plant``: from the stage's output to the new state: ``submit``, ``step`` and the hardware's
  digest update;
* ``total``: one state to the next, the loop itself included.

The figures are their medians and 99th percentiles in seconds; the real-time factor is
simulated over wall time of the whole run.

``pandahrc bench direct-loop [--sim-time S] [--seed N] [--json FILE]`` prints the spans in
microseconds and writes the figures (seconds), the machine and its load averages as JSON.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pandahrc.cli.argument_types import output_file, positive_float
from pandahrc.plant.robot_state import RobotState
from pandahrc.plant.simulated_panda import DT

CONTROLLER = "cartesian_impedance_controller"
STAGES = ("plant", "controller", "dynamics", "law", "total")


def _stats(times: np.ndarray) -> dict[str, float]:
    return {"median": float(np.median(times)), "p99": float(np.percentile(times, 99))}


class CycleTimes:
    """The spans of :data:`STAGES` for each of ``cycles`` stepped states [s]: wraps the stage's
    ``step``, its model's ``compute`` and its law's ``compute``; :meth:`observe` sees each new
    state (``run_closed_loop(observe=...)``). The last state, answered but never stepped, is
    not a cycle."""

    def __init__(self, cycles: int) -> None:
        self.times = np.zeros((len(STAGES), cycles))
        self.cycles = cycles
        self.k = 0
        self._step_end = 0.0
        self._cycle_start: float | None = None
        self._clock = time.perf_counter

    def _wrap(self, fn: Callable[..., Any], row: int) -> Callable[..., Any]:
        clock, times = self._clock, self.times

        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = clock()
            out = fn(*args, **kwargs)
            if self.k < self.cycles:
                times[row, self.k] += clock() - t0
            return out

        return timed

    def attach(self, stage: Any) -> None:
        stage.model.compute = self._wrap(stage.model.compute, STAGES.index("dynamics"))
        stage.law.compute = self._wrap(stage.law.compute, STAGES.index("law"))
        step = self._wrap(stage.step, STAGES.index("controller"))

        def marked(inputs: Any) -> Any:
            if self._cycle_start is None:
                self._cycle_start = self._clock()
            out = step(inputs)
            self._step_end = self._clock()
            return out

        stage.step = marked

    def observe(self, state: RobotState) -> None:
        t = self._clock()
        assert self._cycle_start is not None
        self.times[STAGES.index("plant"), self.k] = t - self._step_end
        self.times[STAGES.index("total"), self.k] = t - self._cycle_start
        self._cycle_start = t
        self.k += 1


def direct_loop(sim_time: float, seed: int = 0) -> dict[str, Any]:
    """Run ``sim_time`` simulated seconds of the plant and the impedance stage; the spans'
    medians and p99 [s].

    Returns ``{"cycles", "sim_time", "wall_time", "real_time_factor", "digest",
    "reflex_errors"}`` and per span of :data:`STAGES` ``{"median", "p99"}`` in seconds.
    """
    from pandahrc.experiments.closed_loop import run_closed_loop

    if not np.isfinite(sim_time) or sim_time <= 0:
        raise ValueError(f"sim_time must be > 0 s, got {sim_time}")
    cycles = int(round(sim_time / DT))
    timer = CycleTimes(cycles)
    trace, hw = run_closed_loop(
        {"seed": int(seed), "clock_mode": "lockstep"},
        [(CONTROLLER, {})],
        cycles * DT,
        prepare=lambda stages: timer.attach(stages[CONTROLLER]),
        series=(),
        observe=timer.observe,
    )
    sim = hw.plant.time_ns * 1e-9
    result: dict[str, Any] = {
        "cycles": trace.cycles,
        "sim_time": sim,
        "wall_time": trace.wall_time,
        "real_time_factor": sim / trace.wall_time,
        "digest": trace.digest,
        "reflex_errors": sorted(hw.plant.last_motion_errors),
    }
    for i, name in enumerate(STAGES):
        result[name] = _stats(timer.times[i, : timer.k])
    return result


def _percent(fraction: float | None) -> str:
    return "unknown" if fraction is None else f"{100 * fraction:.1f} %"


def handler(args: argparse.Namespace) -> int:
    from pandahrc.bench.machine import CpuSteal, machine_info
    from pandahrc.scenarios.runner import write_summary

    steal = CpuSteal()
    machine = machine_info()
    result = direct_loop(args.sim_time, args.seed)
    result["seed"] = args.seed
    result["machine"] = machine
    result["load_average_1min_at_end"] = os.getloadavg()[0]
    machine["cpu_steal_fraction"] = steal.fraction()
    print(f"{'span':10s} {'median':>9s} {'p99':>9s}   [us per cycle]")
    for name in STAGES:
        print(f"{name:10s} {result[name]['median'] * 1e6:9.1f} {result[name]['p99'] * 1e6:9.1f}")
    print(
        f"{result['cycles']} cycles, real-time factor {result['real_time_factor']:.2f}, "
        f"digest {result['digest'][:16]}, load average (1 min) "
        f"{machine['load_average_1min_at_start']:.2f} at start, "
        f"{result['load_average_1min_at_end']:.2f} at end, "
        f"CPU steal {_percent(machine['cpu_steal_fraction'])}"
    )
    if args.json:
        write_summary(result, args.json)
        print(f"wrote {args.json}")
    return 0


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser(
        "direct-loop",
        help="the Cartesian impedance stage on the plant's closed loop (no ROS): per-cycle times",
    )
    p.add_argument("--sim-time", type=positive_float, default=10.0, help="simulated seconds")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=output_file, default=None, help="write the figures to this JSON file")
    p.set_defaults(func=handler)
