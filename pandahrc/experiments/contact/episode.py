"""One simulated peg-in-hole episode on the one closed loop, or through the real nodes.

The robot follows a reference trajectory (:mod:`pandahrc.experiments.contact.peg_in_hole`) with
the ``cartesian_impedance_controller`` (Paper II Sec. 3.1: K = 150 N/m, 10 Nm/rad, D = 2 sqrt(K);
the reference sampled at every cycle's stamp on its ``~/reference_trajectory``), the
``contact_classifier`` reads the robot's embedded sensors, and a scripted person
(:mod:`pandahrc.experiments.contact.operator`) may grab a link and push/pull. ``via="direct"``
runs these stages on :func:`pandahrc.experiments.closed_loop.run_closed_loop`, ``via="nodes"``
the real nodes composed over loopback DDS (:func:`pandahrc.scenarios.chain.run_chain`); the same
spec gives the same joint-state stream and the same record both ways.

The record holds what the classifier read (estimated wrench ON the robot, EE velocity
``(J dq)[:3]``), its events, and the ground truth for scoring: contact (a non-zero
``/ground_truth/contact_wrench``), contact force, the person's grip level and force. It ends
where the protocol ends the episode: at the first reflex, or once the hand has let go
(``post_release`` after the grip is back at zero).

Episode kinds (the paper's protocol): ``free`` (an ideal trajectory, nobody touches),
``collision`` (a flawed trajectory hits the box), ``coop_free`` (an operator intervenes in free
motion) and ``coop_collision`` (the operator reacts to a collision and helps/pulls the peg).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from pandahrc.contact.parameters import ContactParameters
from pandahrc.contact.state_machine import ContactEvent
from pandahrc.experiments.contact.links import PersonLink, ReflexLog
from pandahrc.experiments.contact.operator import PegOperatorStage, PersonPlan
from pandahrc.experiments.contact.peg_in_hole import (
    PegInHoleTask,
    ReferenceTrajectory,
    make_trajectory,
    solve_ik,
)
from pandahrc.model.dynamics import RobotModel
from pandahrc.operator.grip_point import grip_point
from pandahrc.operator.human_operator import HumanOperator
from pandahrc.operator.profile import OperatorProfile
from pandahrc.plant.simulated_panda import DT_NS, PlantConfig, SimulatedPanda
from pandahrc.ros import topics
from pandahrc.stages.contact_classifier import ClassifierOutput

KINDS = ("free", "collision", "coop_free", "coop_collision")
#: Links an operator may hold, and how often (the paper: "throughout all the links").
GRIP_BODIES = ("panda_hand", "panda_link7", "panda_link6", "panda_link5", "panda_link4", "panda_link3")
GRIP_WEIGHTS = (0.25, 0.2, 0.15, 0.2, 0.1, 0.1)
#: What the operator wants: help (toward above the hole), deflect (sideways of the motion), lift (up).
PURPOSES = ("help", "deflect", "lift")
PURPOSE_WEIGHTS = (0.4, 0.4, 0.2)


@dataclass(frozen=True)
class EpisodeSpec:
    kind: str
    trajectory: str
    start: int
    seed: int
    profile: str | None = None
    body: str | None = None  # None: drawn from GRIP_BODIES
    purpose: str | None = None  # None: drawn from PURPOSES
    engage_after: float | None = None  # coop_free: decision time [s]; coop_collision: after the collision [s]
    hold: float | None = None  # grip duration before the release decision [s]
    duration: float = 3.2  # simulated seconds (at most)
    post_release: float | None = None  # end this long after the grip is back at zero [s]; None: by kind

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


class TruthEvent(NamedTuple):
    time: float  # onset [s]
    label: str  # "collision" | "cooperation"
    peak_force: float  # collision: max |gt contact force| in its first 0.3 s; cooperation: max |F_op| [N]
    detail: str  # env geom / operator body


@dataclass
class EpisodeRecord:
    """Signals at 1 kHz (row k = state after k steps) and ground truth."""

    spec: EpisodeSpec
    time_ns: np.ndarray  # (T,) [ns]
    force: np.ndarray  # (T, 3) estimated force ON the robot, base frame [N]
    velocity: np.ndarray  # (T, 3) (J dq)[:3] from encoders [m/s]
    contact: np.ndarray  # (T,) bool: ground truth robot-environment contact
    contact_force: np.ndarray  # (T,) |gt contact force at EE| [N]
    grip: np.ndarray  # (T,) operator grip level in [0, 1]
    operator_force: np.ndarray  # (T,) |F_op| [N]
    truth: list[TruthEvent] = field(default_factory=list)
    reflex: bool = False
    info: dict[str, Any] = field(default_factory=dict)
    moment: np.ndarray | None = None  # (T, 3) estimated moment ON the robot about the TCP, base frame [Nm]
    digest: str = ""  # sha256 of the joint-state stream of the run
    events: list[ContactEvent] = field(default_factory=list)  # the classifier's, in the loop
    step_times: np.ndarray | None = None  # (T,) wall time of each classifier step [s]

    @property
    def time(self) -> np.ndarray:
        return self.time_ns * 1e-9


VIAS = ("direct", "nodes")
IMPEDANCE = "cartesian_impedance_controller"
CLASSIFIER = "contact_classifier"
#: scenario ``plant`` keys and the hardware node parameters they set
_HARDWARE_KEYS = (
    "observer_gain",
    "observer_cutoff_hz",
    "torque_noise_std",
    "torque_thresholds_upper",
    "force_thresholds_upper",
    "friction_model_scale",
    "sensing",
)


def _floats(value: Any) -> Any:
    return [float(v) for v in value] if isinstance(value, (list, tuple, np.ndarray)) else value


def impedance_values(impedance: Mapping[str, Any] | None) -> dict[str, Any]:
    """The impedance node's parameters of a scenario's ``impedance`` block (Paper II Sec. 3.1 defaults)."""
    spec = dict(impedance or {})
    unknown = sorted(set(spec) - {"stiffness", "damping", "nullspace_stiffness"})
    if unknown:
        raise ValueError(f"unknown impedance option(s) {unknown}")
    values: dict[str, Any] = {
        "stiffness": _floats(spec.get("stiffness", [150.0] * 3 + [10.0] * 3)),
        "nullspace_stiffness": float(spec.get("nullspace_stiffness", 0.5)),
    }
    if spec.get("damping") is not None:
        values["damping"] = _floats(spec["damping"])
    return values


def classifier_values(params: ContactParameters) -> dict[str, Any]:
    """The classifier node's parameters of ``params`` (``h`` is ``sample_period``)."""
    return {("sample_period" if k == "h" else k): v for k, v in params.as_dict().items()}


class EpisodeWorld:
    """The reusable parts of a campaign: task, IK of the start poses, the node settings."""

    def __init__(
        self,
        task: PegInHoleTask,
        plant: Mapping[str, Any] | None,
        scene: Mapping[str, Any] | None,
        impedance: Mapping[str, Any] | None = None,
        params: ContactParameters | None = None,
    ) -> None:
        self.task = task
        self.plant_spec = dict(plant or {})
        unknown = sorted(set(self.plant_spec) - set(_HARDWARE_KEYS))
        if unknown:
            raise ValueError(f"plant option(s) {unknown} are not hardware_node parameters")
        self.scene_spec = dict(scene or {})
        self.impedance = impedance_values(impedance)
        self.params = (params or ContactParameters()).checked()
        self.model = RobotModel()
        self.person_model = RobotModel()  # the person's view of the links it holds
        self.q_starts = [solve_ik(self.model, s) for s in task.starts]
        self._mj_model: Any = None

    def hardware_values(self, q0: np.ndarray, seed: int) -> dict[str, Any]:
        """The hardware node's parameters of an episode (lockstep; the scene is the run's)."""
        values = {k: _floats(v) for k, v in self.plant_spec.items()}
        return {**values, "q0": _floats(q0), "seed": int(seed)}

    def mj_model(self) -> Any:
        """The plant's MuJoCo model (where a hand can hold a link)."""
        if self._mj_model is None:
            cfg = PlantConfig.from_mapping({"q0": self.q_starts[0].tolist()}, scene=self.scene_spec)
            self._mj_model = SimulatedPanda(cfg).mj_model
        return self._mj_model


class _ClassifierTap:
    """Wraps the classifier stage's ``step``: what it read and said at every stamp, and its wall time."""

    def __init__(self) -> None:
        self.outputs: list[ClassifierOutput] = []
        self.times: list[float] = []

    def attach(self, stage: Any) -> None:
        step = stage.step
        clock = time.perf_counter

        def tapped(inputs: Any) -> Any:
            t0 = clock()
            out = step(inputs)
            self.times.append(clock() - t0)
            self.outputs.append(out)
            return out

        stage.step = tapped


def _draw_person(
    world: EpisodeWorld,
    spec: EpisodeSpec,
    profiles: Mapping[str, OperatorProfile] | None,
    rng: np.random.Generator,
    reference: ReferenceTrajectory,
) -> PersonPlan:
    """The person's draws, in the episode generator's order (all from ``spec.seed``)."""
    operator: HumanOperator | None = None
    if spec.kind in ("coop_free", "coop_collision"):
        if profiles is None or spec.profile is None or spec.profile not in profiles:
            raise ValueError(f"episode needs operator profile {spec.profile!r}")
        body = spec.body or str(rng.choice(GRIP_BODIES, p=GRIP_WEIGHTS))
        point = grip_point(world.mj_model(), body, rng)
        operator = HumanOperator(profiles[spec.profile], rng, body, point)
    purpose = spec.purpose or str(rng.choice(PURPOSES, p=PURPOSE_WEIGHTS))
    engage_after = spec.engage_after
    if engage_after is None:
        engage_after = rng.uniform(0.3, 0.9) if spec.kind == "coop_free" else rng.uniform(0.4, 0.8)
    hold = spec.hold if spec.hold is not None else rng.uniform(0.6, 1.0)
    return PersonPlan(
        spec.kind, operator, purpose, float(engage_after), float(hold), reference, world.task, rng
    )


def _sampled_reference(
    reference: ReferenceTrajectory, last_ns: int
) -> tuple[list[int], list[tuple[np.ndarray, np.ndarray]]]:
    """The reference at every cycle's stamp until it holds its end (the lookup holds the last pose)."""
    end_ns = min(last_ns, int(np.ceil(reference.duration * 1000.0)) * DT_NS)
    times = list(range(0, end_ns + 1, DT_NS))
    return times, [(reference.position(t * 1e-9), reference.orientation) for t in times]


def run_episode(
    world: EpisodeWorld,
    spec: EpisodeSpec,
    profiles: Mapping[str, OperatorProfile] | None = None,
    via: str = "direct",
    transport: str = "fast",
    bag: str | None = None,
) -> EpisodeRecord:
    """Simulate ``spec``; deterministic for a given spec (all draws from ``spec.seed``), the same
    ``via="direct"`` and ``via="nodes"``; ``bag``: with ``nodes``, record every topic there (MCAP)."""
    if spec.kind not in KINDS:
        raise ValueError(f"episode kind {spec.kind!r} not in {KINDS}")
    if via not in VIAS:
        raise ValueError(f"via must be nodes or direct, got {via!r}")
    if bag is not None and via != "nodes":
        raise ValueError("--via direct has no topics to record; run it --via nodes")
    rng = np.random.default_rng(spec.seed)
    task = world.task
    q0 = world.q_starts[spec.start % len(world.q_starts)]
    plant_seed = int(rng.integers(2**31))
    start = task.starts[spec.start % len(task.starts)]
    reference = make_trajectory(task, spec.trajectory, start, rng)
    person = PegOperatorStage(_draw_person(world, spec, profiles, rng, reference), world.person_model)
    n = int(round(spec.duration * 1000))  # states 0 .. n-1, each answered
    ref_times, ref_poses = _sampled_reference(reference, (n - 1) * DT_NS)
    tap = _ClassifierTap()
    hardware = world.hardware_values(q0, plant_seed)
    nodes: list[tuple[str, Mapping[str, Any]]] = [
        (IMPEDANCE, world.impedance),
        (CLASSIFIER, classifier_values(world.params)),
    ]
    duration = (n - 1) * 1e-3
    if via == "direct":
        from pandahrc.experiments.closed_loop import run_closed_loop, scene_parameter

        def prepare(stages: dict[str, Any]) -> None:
            stages[IMPEDANCE].set_reference(ref_times, ref_poses)
            tap.attach(stages[CLASSIFIER])

        log = ReflexLog()
        hw_values = {**hardware, "scene": scene_parameter(world.scene_spec), "clock_mode": "lockstep"}
        trace, hw = run_closed_loop(
            hw_values, nodes, duration, prepare=prepare, inputs=[PersonLink(person), log]
        )
        series, digest, reflexes = trace.series, trace.digest, log.entered
    else:
        from pandahrc.experiments.contact.input_node import reference_path

        path = reference_path(ref_times, ref_poses)
        series, digest, reflexes = _run_nodes(
            world, hardware, nodes, duration, person, tap, path, transport, bag
        )
    return _record(spec, n, person, tap, series, digest, reflexes, reference, task)


def _run_nodes(
    world: EpisodeWorld,
    hardware: dict[str, Any],
    nodes: list[tuple[str, Mapping[str, Any]]],
    duration: float,
    person: PegOperatorStage,
    tap: _ClassifierTap,
    reference: Any,
    transport: str,
    bag: str | None,
) -> tuple[dict[str, Any], str, list[int]]:
    """The episode through the real nodes: the chain's probe series, digest and reflex stamps."""
    from pandahrc.experiments.contact.input_node import EpisodeInputNode
    from pandahrc.scenarios.chain import run_chain
    from pandahrc.scenarios.context import ScenarioContext

    seed = int(hardware.pop("seed"))
    spec = {
        "kind": "chain",
        "duration": duration,
        "scene": dict(world.scene_spec),
        "hardware": {**hardware, "wait_for_applied_wrench": True},
        "nodes": [{"type": t, "parameters": {k: v for k, v in p.items() if v != []}} for t, p in nodes],
    }
    ctx = ScenarioContext("contact_episode", spec, "lockstep", seed, bag, False, None, transport)
    got: dict[str, Any] = {}

    def extra_nodes() -> list[Any]:  # made once rclpy is up
        got["inputs"] = EpisodeInputNode(person, reference, transport == "fast", use_global_arguments=False)
        return [got["inputs"]]

    def prepare(by_name: dict[str, Any]) -> None:
        controller = by_name[IMPEDANCE]
        got["inputs"].delivered = lambda: controller.stage.has_reference
        tap.attach(by_name[CLASSIFIER].stage)

    def collect(by_name: dict[str, Any], probe: Any, hw: Any) -> None:
        got["series"] = probe.series
        got["reflexes"] = [int(round(e["time"] * 1e9)) for e in hw.reflex_events]

    outcome = run_chain(ctx, collect=collect, prepare=prepare, extra_nodes=extra_nodes)
    return got["series"], outcome.digest or "", got["reflexes"]


def _record(
    spec: EpisodeSpec,
    n: int,
    person: PegOperatorStage,
    tap: _ClassifierTap,
    series: dict[str, Any],
    digest: str,
    reflexes: list[int],
    reference: ReferenceTrajectory,
    task: PegInHoleTask,
) -> EpisodeRecord:
    """The episode's record from the run: the first ``n`` states, cut where the protocol ends it."""
    outputs = tap.outputs[:n]
    time_ns = np.array([o.stamp_ns for o in outputs], dtype=np.int64)
    expected = np.arange(n, dtype=np.int64) * DT_NS
    t_gt, contact_wrench = series[topics.GT_CONTACT_WRENCH].arrays()
    gt_ns = np.rint(t_gt[:n] * 1e9).astype(np.int64)
    stamps = np.asarray(person.stamps[:n], dtype=np.int64)
    for what, got in (("classifier", time_ns), ("ground truth", gt_ns), ("person", stamps)):
        if not np.array_equal(got, expected):
            raise RuntimeError(f"the {what} did not see every state of the episode ({len(got)} of {n})")
    op = person.plan.operator
    keep = n
    release_end = None if op is None else op.release_end
    if release_end is not None:
        post = spec.post_release
        if post is None:
            # coop_collision ends as the hand lets go: after a release the compliant robot springs back
            # onto the obstacle while the cooperation is still in the window (a COOP -> collision
            # transition, outside Algorithm 1 and the paper's protocol, Sec. 5)
            post = 0.6 if spec.kind == "coop_free" else 0.0
        after = np.flatnonzero(time_ns * 1e-9 >= release_end + post)
        if after.size:
            keep = int(after[0]) + 1
    reflex = bool(reflexes) and reflexes[0] <= time_ns[keep - 1]
    if reflex:
        keep = int(np.searchsorted(time_ns, reflexes[0])) + 1
    rows = outputs[:keep]
    contact_wrench = contact_wrench[:keep]
    record = EpisodeRecord(
        spec,
        time_ns[:keep],
        np.array([o.force for o in rows]).reshape(-1, 3),
        np.array([o.velocity for o in rows]).reshape(-1, 3),
        np.any(contact_wrench != 0.0, axis=1),
        np.linalg.norm(contact_wrench[:, :3], axis=1),
        np.asarray(person.grip[:keep]),
        np.asarray(person.force[:keep]),
        reflex=reflex,
        moment=np.array([o.moment for o in rows]).reshape(-1, 3),
        digest=digest,
        events=[o.event for o in rows if o.event is not None],
        step_times=np.asarray(tap.times[:keep]),
    )
    record.truth = truth_events(record, op)
    record.info = {
        "body": None if op is None else op.body,
        "purpose": person.plan.purpose if op is not None else None,
        "engage_after": person.plan.engage_after if op is not None else None,
        "hold": person.plan.hold if op is not None else None,
        "first_contact": person.first_contact,
        "grip_onset": None if op is None else op.grip_onset,
        "reference_offset": (reference.waypoints[1][:2] - task.hole).tolist(),
    }
    return record


def truth_events(
    rec: EpisodeRecord, operator: HumanOperator | None, merge_gap: float = 0.5, tail: float = 0.5
) -> list[TruthEvent]:
    """Collision onsets (contact flags, gaps < ``merge_gap`` merged) and the cooperation onset.

    A collision that starts while the operator holds the robot, or within ``tail`` after the
    grip is released, is labelled ``collision_during_cooperation``: Algorithm 1 has no COOP ->
    COLL transition (Paper II Sec. 5), so it is reported apart from the confusion matrix.
    """
    t = rec.time
    events: list[TruthEvent] = []
    on = np.flatnonzero(rec.contact)
    held = np.flatnonzero(rec.grip > 0.0)
    coop_from = float(t[held[0]]) if held.size else np.inf
    coop_to = float(t[held[-1]]) + tail if held.size else -np.inf
    if on.size:
        starts = [on[0]]
        for a, b in zip(on[:-1], on[1:], strict=True):
            if (b - a) * 1e-3 > merge_gap:
                starts.append(b)
        for i in starts:
            j = min(len(t), i + 300)
            label = "collision_during_cooperation" if coop_from <= t[i] <= coop_to else "collision"
            events.append(TruthEvent(float(t[i]), label, float(rec.contact_force[i:j].max()), ""))
    if operator is not None and operator.grip_onset is not None and operator.grip_onset <= t[-1]:
        events.append(
            TruthEvent(
                float(operator.grip_onset), "cooperation", float(rec.operator_force.max()), operator.body
            )
        )
    events.sort(key=lambda e: e.time)
    return events
