"""One motion of Paper I's controller: the hardware and ``stiction_nullspace_controller``.

``via="nodes"`` runs the real nodes composed over loopback DDS
(:func:`pandahrc.scenarios.chain.run_chain`), ``via="direct"`` the same stages on the direct
closed loop (:func:`pandahrc.experiments.closed_loop.run_closed_loop`); the controller solves
its MPC inline, so both give the same joint-state stream bit for bit. The result holds what
the experiments evaluate: per state the joints and the EE pose, per cycle the command the
controller sent, the final state and the controller's statistics.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from sensor_msgs.msg import JointState

from pandahrc.experiments.closed_loop import StageTap
from pandahrc.plant.robot_state import RobotState
from pandahrc.ros import topics
from pandahrc.stiction.dual_mode import ControllerStats, Mode

NODE = "stiction_nullspace_controller"


@dataclass
class Motion:
    """What one run leaves (arrays over the states before each step, as the cycles saw them)."""

    digest: str
    t: np.ndarray  # (n,) s
    q: np.ndarray  # (n, 7)
    dq: np.ndarray  # (n, 7)
    ee_position: np.ndarray  # (n, 3)
    ee_quaternion: np.ndarray  # (n, 4) [x, y, z, w]
    command: np.ndarray  # (n, 7) rad/s or Nm
    torque_mode: np.ndarray  # (n,) lead-through cycles
    final: RobotState
    stats: ControllerStats
    series: dict[str, Any]  # topic -> Series of every state's row (the probe's or the trace's)
    plant: Any  # the simulated robot after the run (its configuration, compensation)

    def trace(self) -> dict[str, np.ndarray]:
        """The arrays under the names the experiments use."""
        return {
            "t": self.t,
            "q": self.q,
            "dq": self.dq,
            "ee_position": self.ee_position,
            "ee_quaternion": self.ee_quaternion,
            "command": self.command,
            "torque_mode": self.torque_mode,
        }


class _Tap(StageTap):
    """Keeps every command the controller's stage returns."""

    def __init__(self) -> None:
        super().__init__()
        self.commands: list[np.ndarray] = []
        self.torque: list[bool] = []

    def keep(self, inputs: Any, out: Any) -> None:
        self.commands.append(np.asarray(out.command, dtype=float).copy())
        self.torque.append(out.mode == Mode.LEAD_THROUGH)


def run_motion(
    q0: np.ndarray,
    seed: int,
    controller: Mapping[str, Any],
    duration: float,
    via: str,
    scene: Mapping[str, Any] | None = None,
    transport: str = "fast",
    person: Any = None,
    series_topics: tuple[str, ...] = (),
    sensing: str = "ideal",
) -> Motion:
    """``duration`` s from ``q0`` with the controller's parameters ``controller`` (its goal and
    duration start a motion at the first state; ``solver`` is always ``inline``). ``person``: a
    stage answering every state with an applied wrench (the hardware waits for it);
    ``series_topics``: more topics to keep (``Motion.series``); ``sensing``: the plant's sensing
    profile (:mod:`pandahrc.plant.sensing`)."""
    from pandahrc.experiments.closed_loop import PROBE_SERIES

    values = {"mode_source": "manual", **dict(controller), "solver": "inline"}
    hardware: dict[str, Any] = {"q0": [float(v) for v in q0], "sensing": str(sensing)}
    if person is not None:
        hardware["wait_for_applied_wrench"] = True
    keep = tuple(dict.fromkeys((*PROBE_SERIES, *series_topics)))
    tap = _Tap()
    if via == "direct":
        from pandahrc.experiments.closed_loop import run_closed_loop, scene_parameter

        hw_values = {
            "q0": hardware["q0"],
            "seed": int(seed),
            "scene": scene_parameter(scene),
            "clock_mode": "lockstep",
            "sensing": hardware["sensing"],
        }
        trace, hw = run_closed_loop(
            hw_values,
            [(NODE, values)],
            duration,
            prepare=lambda stages: tap.attach(stages[NODE]),
            inputs=[person] if person is not None else None,
            series=keep,
        )
        series, digest, final = trace.series, trace.digest, hw.plant.state
        plant = hw.plant
    elif via == "nodes":
        from pandahrc.scenarios.chain import run_chain
        from pandahrc.scenarios.context import ScenarioContext

        spec = {
            "kind": "chain",
            "duration": duration,
            "scene": dict(scene or {}),
            "hardware": hardware,
            # an empty list cannot be typed as a ROS parameter; empty lists here are the defaults
            "nodes": [{"type": NODE, "parameters": {k: v for k, v in values.items() if v != []}}],
        }
        ctx = ScenarioContext(NODE, spec, "lockstep", int(seed), None, False, None, transport)
        got: dict[str, Any] = {}

        def collect(nodes: dict[str, Any], probe: Any, hw: Any) -> None:
            got.update(series=probe.series, final=hw.plant.state, plant=hw.plant)

        def inputs() -> list[Any]:
            from pandahrc.experiments.input_node import WrenchInputNode

            if person is None:
                return []
            return [
                WrenchInputNode("experiment_person", person, transport == "fast", use_global_arguments=False)
            ]

        from pandahrc.scenarios.chain import PROBE_TOPICS
        from pandahrc.scenarios.probe import READERS

        probe_topics = {**PROBE_TOPICS, **{name: JointState for name in series_topics}}
        outcome = run_chain(
            ctx,
            collect=collect,
            prepare=lambda nodes: tap.attach(getattr(nodes[NODE], "stage")),  # noqa: B009 (a Node)
            extra_nodes=inputs,
            probe_topics={k: v for k, v in probe_topics.items() if k in keep and v in READERS},
        )
        series, digest, final, plant = got["series"], outcome.digest or "", got["final"], got["plant"]
    else:
        raise ValueError(f"via must be nodes or direct, got {via!r}")
    t, joints = series[topics.JOINT_STATES].arrays()
    _, pose = series[topics.CURRENT_POSE].arrays()
    n = len(t) - 1  # the states the plant stepped from (the last one is answered, never stepped)
    return Motion(
        digest=digest,
        t=t[:n],
        q=joints[:n, :7],
        dq=joints[:n, 7:14],
        ee_position=pose[:n, :3],
        ee_quaternion=pose[:n, 3:],
        command=np.asarray(tap.commands[:n]),
        torque_mode=np.asarray(tap.torque[:n], dtype=bool),
        final=final,
        stats=tap.stage.controller.stats,
        series=series,
        plant=plant,
    )
