"""The learning tasks of Paper III Sec. 4 (peg-in-hole, stiffer peg-in-hole, snap-fit), from YAML.

A task file ``config/tasks/<name>.yaml`` holds the plant and scene (MuJoCo geometry: the box
with the hole as world-fixed boxes, the peg as a ``tool`` cylinder in the hand), the impedance
and learning parameters, the ILC filter cut-offs, the completion geometry and the
demonstration plan (see :mod:`pandahrc.experiments.learning.demonstration`).

Completion is judged from the simulator (ground truth, evaluation only; no controller reads it):

- ``peg_in_hole``: the peg tip ``p_tip = p_EE + tip_offset z_hand`` (centre of the flat end)
  ends at least ``insert_depth`` below the box top, and no robot geom touched a box geom (name
  starting with ``contact_prefix``) while the peg's lowest point (``r sin(tilt)`` below the tip
  centre) was less than ``entry_depth`` below the top: the peg did not land on the box top or
  strike the rim before entering the hole (Paper III Sec. 4.2). Contacts with the hole walls once
  the peg is in are allowed.
- ``snap_fit``: the same entry rule with a tighter slot, and the switch latched. The latch is a
  plant-side fixture (:class:`SnapFitFixture`): once the tip is ``engage_depth`` into the slot, the
  switch's tabs push back along the insertion axis with ``F = F_peak s / s_click`` (travel ``s``
  past engagement) until ``s >= s_click``: the detent is overcome, the switch clicks (latches)
  and the force drops to zero. The force acts on the peg tip and is applied to ``panda_hand``
  with its moment about the hand origin.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from pandahrc.control.cartesian_impedance import ImpedanceGains
from pandahrc.control.orientation import matrix_from_quat
from pandahrc.geometry.vectors import cross3
from pandahrc.learning.irlc import IrlcGains
from pandahrc.learning.pose_trajectory import SAMPLE_PERIOD
from pandahrc.model.description import HAND_TO_TCP
from pandahrc.plant.robot_state import RobotMode, RobotState
from pandahrc.plant.sensing.profile import resolve_name
from pandahrc.plant.simulated_panda import PlantConfig
from pandahrc.ros.yaml_values import load_yaml


class TaskError(ValueError):
    """A task that cannot be loaded; the message names the file and field."""


def task_dir() -> Path:
    """``config/tasks`` of the configuration folder the scenarios use."""
    from pandahrc.scenarios.loader import config_dir

    return config_dir() / "tasks"


def list_tasks() -> list[str]:
    return sorted(p.stem for p in task_dir().glob("*.yaml"))


class Wrench(NamedTuple):
    """A wrench on ``panda_hand``: force on the robot, base frame; torque about the hand origin."""

    force: np.ndarray  # (3,) [N]
    torque: np.ndarray  # (3,) [Nm]


class TaskResult(NamedTuple):
    """How one execution ended, from the simulator's ground truth."""

    completed: bool  # inserted to depth without impact (and latched, for snap_fit)
    hit: bool  # a box contact while the tip was above the entry depth
    hit_time: float | None  # s of the first such contact
    final_depth: float  # top - tip z at the end [m] (negative: above the top)
    max_depth: float  # max over the run [m]
    final_lateral: float  # |tip_xy - hole centre| at the end [m]
    latched: bool | None  # snap_fit: the switch clicked; None for peg_in_hole
    latch_time: float | None  # s
    reflex: bool  # the robot went to REFLEX (safety stop)
    first_contact_time: float | None  # s of the first contact of any kind with the box
    entry_lateral: float | None  # |tip_xy - hole centre| when the tip first came within 1 mm of the top [m]
    detail: str  # one-line reason


@dataclass
class HoleGeometry:
    """The ``hole`` block of a task: where the hole is and what completes the task."""

    center: np.ndarray  # (2,) x, y of the hole axis [m]
    top: float  # z of the box top [m]
    half_width: float  # half side of the square hole [m]
    tip_offset: float  # peg tip below the TCP along the hand z axis [m]
    entry_depth: float  # contacts while the peg's lowest point is less deep than this are impacts [m]
    insert_depth: float  # required final depth [m]
    contact_prefix: str  # box geoms' name prefix
    peg_radius: float = 0.0  # radius of the flat peg end [m]; lowest point r sin(tilt) below the centre

    @classmethod
    def from_mapping(cls, spec: Mapping[str, Any]) -> HoleGeometry:
        try:
            return cls(
                center=np.asarray(spec["center"], dtype=float).reshape(2),
                top=float(spec["top"]),
                half_width=float(spec["half_width"]),
                tip_offset=float(spec["tip_offset"]),
                entry_depth=float(spec["entry_depth"]),
                insert_depth=float(spec["insert_depth"]),
                contact_prefix=str(spec.get("contact_prefix", "hole_")),
                peg_radius=float(spec.get("peg_radius", 0.0)),
            )
        except KeyError as exc:
            raise TaskError(f"task 'hole' block needs {exc.args[0]!r}") from None

    def tip(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        """Peg tip position and the hand z axis (insertion direction)."""
        return self.tip_at(state.ee_position, state.ee_quaternion)

    def tip_at(self, ee_position: np.ndarray, ee_quaternion: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The same at an EE pose (position, quaternion [x, y, z, w])."""
        z = matrix_from_quat(ee_quaternion)[:, 2]
        return ee_position + self.tip_offset * z, z


@dataclass
class DetentParameters:
    """The switch's snap-fit latch (``latch`` block of a snap_fit task)."""

    engage_depth: float  # tip depth where the tabs meet the detent [m]
    click_travel: float  # s_click, travel past engagement to overcome the detent [m]
    peak_force: float  # F_peak at s_click [N]
    capture_radius: float  # the tabs are in the slot when |tip_xy - centre| < this [m]

    @classmethod
    def from_mapping(cls, spec: Mapping[str, Any]) -> DetentParameters:
        try:
            out = cls(
                engage_depth=float(spec["engage_depth"]),
                click_travel=float(spec["click_travel"]),
                peak_force=float(spec["peak_force"]),
                capture_radius=float(spec["capture_radius"]),
            )
        except KeyError as exc:
            raise TaskError(f"task 'latch' block needs {exc.args[0]!r}") from None
        if out.click_travel <= 0 or out.peak_force <= 0:
            raise TaskError("latch click_travel and peak_force must be > 0")
        return out


class PegInHoleFixture:
    """Evaluates one execution of a peg-in-hole task (no forces of its own)."""

    def __init__(self, hole: HoleGeometry) -> None:
        self.hole = hole
        self.reset()

    def reset(self) -> None:
        self.hit_time: float | None = None
        self.first_contact_time: float | None = None
        self.entry_lateral: float | None = None
        self.max_depth = -np.inf
        self.reflex = False
        self.reflex_reason = ""
        self._last: RobotState | None = None

    def depth_and_lateral(self, state: RobotState) -> tuple[float, float, np.ndarray, np.ndarray]:
        tip, z = self.hole.tip(state)
        return float(self.hole.top - tip[2]), float(np.linalg.norm(tip[:2] - self.hole.center)), tip, z

    def after_step(self, state: RobotState) -> Wrench | None:
        """Record impacts and depth; returns the fixture's wrench on the hand for the next step."""
        depth, lateral, _, z = self.depth_and_lateral(state)
        lowest = depth + self.hole.peg_radius * float(np.hypot(z[0], z[1]))
        self.max_depth = max(self.max_depth, depth)
        if self.entry_lateral is None and depth >= -1e-3:
            self.entry_lateral = lateral
        if state.gt_contact_bodies and (self.hit_time is None or self.first_contact_time is None):
            prefix = self.hole.contact_prefix
            if any(env.startswith(prefix) for _, env in state.gt_contact_bodies):
                if self.first_contact_time is None:
                    self.first_contact_time = state.time
                if self.hit_time is None and lowest < self.hole.entry_depth:
                    self.hit_time = state.time
        if state.robot_mode == RobotMode.REFLEX and not self.reflex:
            self.reflex = True
            self.reflex_reason = f"{', '.join(sorted(state.current_errors))} at t = {state.time:.3f} s"
        self._last = state
        return None

    def _base(self) -> tuple[bool, float, float]:
        if self._last is None:
            raise RuntimeError("no step evaluated")
        depth, lateral, _, _ = self.depth_and_lateral(self._last)
        inserted = depth >= self.hole.insert_depth
        return inserted, depth, lateral

    def result(self) -> TaskResult:
        inserted, depth, lateral = self._base()
        hit = self.hit_time is not None
        completed = inserted and not hit and not self.reflex
        if completed:
            detail = f"inserted {depth * 1e3:.1f} mm without impact"
        elif self.reflex:
            detail = f"robot reflex: {self.reflex_reason}"
        elif hit:
            detail = f"peg hit the box at t = {self.hit_time:.3f} s"
        else:
            detail = f"not inserted: depth {depth * 1e3:.1f} mm < {self.hole.insert_depth * 1e3:.1f} mm"
        return TaskResult(
            completed,
            hit,
            self.hit_time,
            depth,
            float(self.max_depth),
            lateral,
            None,
            None,
            self.reflex,
            self.first_contact_time,
            self.entry_lateral,
            detail,
        )


class SnapFitFixture(PegInHoleFixture):
    """Peg-in-hole evaluation plus the switch's detent/latch force (see the module doc)."""

    def __init__(self, hole: HoleGeometry, latch: DetentParameters) -> None:
        self.latch = latch
        super().__init__(hole)

    def reset(self) -> None:
        super().reset()
        self.latch_time: float | None = None

    def detent_force(self, depth: float, lateral: float) -> float:
        """Push-back along the insertion axis [N] at tip ``depth`` (0 once latched)."""
        if self.latch_time is not None or lateral > self.latch.capture_radius:
            return 0.0
        s = depth - self.latch.engage_depth
        if s <= 0.0:
            return 0.0
        return self.latch.peak_force * min(s / self.latch.click_travel, 1.0)

    def after_step(self, state: RobotState) -> Wrench | None:
        super().after_step(state)
        return self.detent(state.time, state.ee_position, state.ee_quaternion)

    def detent(self, time: float, ee_position: np.ndarray, ee_quaternion: np.ndarray) -> Wrench | None:
        """The click (latched once the tabs are ``click_travel`` past engagement) and the
        push-back on the hand at EE pose ``(ee_position, ee_quaternion)``; None without one."""
        tip, z = self.hole.tip_at(ee_position, ee_quaternion)
        depth = float(self.hole.top - tip[2])
        lateral = float(np.linalg.norm(tip[:2] - self.hole.center))
        if (
            self.latch_time is None
            and lateral <= self.latch.capture_radius
            and depth - self.latch.engage_depth >= self.latch.click_travel
        ):
            self.latch_time = time  # click
        f = self.detent_force(depth, lateral)
        if f == 0.0:
            return None
        force = -f * z  # against the insertion direction (z_hand points into the slot)
        hand_origin = ee_position - HAND_TO_TCP * z
        return Wrench(force, cross3(tip - hand_origin, force))

    def result(self) -> TaskResult:
        inserted, depth, lateral = self._base()
        hit = self.hit_time is not None
        latched = self.latch_time is not None
        completed = latched and not hit and not self.reflex
        if completed:
            detail = f"switch latched at t = {self.latch_time:.3f} s without impact"
        elif self.reflex:
            detail = f"robot reflex: {self.reflex_reason}"
        elif hit:
            detail = f"switch hit the housing at t = {self.hit_time:.3f} s"
        else:
            detail = f"not latched: max depth {self.max_depth * 1e3:.1f} mm"
        return TaskResult(
            completed,
            hit,
            self.hit_time,
            depth,
            float(self.max_depth),
            lateral,
            latched,
            self.latch_time,
            self.reflex,
            self.first_contact_time,
            self.entry_lateral,
            detail,
        )


Fixture = PegInHoleFixture  # SnapFitFixture is one too


@dataclass
class Task:
    """A loaded task file."""

    name: str
    kind: str  # peg_in_hole | snap_fit
    spec: dict[str, Any] = field(repr=False)
    dof: int = 6

    @property
    def hole(self) -> HoleGeometry:
        return HoleGeometry.from_mapping(self.spec.get("hole") or {})

    def with_overrides(self, overrides: Mapping[str, Any]) -> Task:
        """A copy with ``overrides`` merged into the spec (as ``extends`` does), checked like a file."""
        task = Task(name=self.name, kind=self.kind, spec=_merged(self.spec, overrides), dof=self.dof)
        task.hole  # noqa: B018 - validate as load_task does
        task.ilc_options  # noqa: B018
        return task

    def with_sensing(self, sensing: str | None) -> Task:
        """A copy whose plant uses the sensing profile ``sensing`` (None: as :attr:`sensing`)."""
        return self.with_overrides({"plant": {"sensing": resolve_name(sensing, self.sensing)}})

    @property
    def sensing(self) -> str:
        """The plant's sensing profile: the plant block's ``sensing`` (set by :meth:`with_sensing`),
        else :func:`~pandahrc.plant.sensing.profile.resolve_name` of the task file's ``sensing`` key."""
        chosen = (self.spec.get("plant") or {}).get("sensing")
        return str(chosen) if chosen else resolve_name(None, self.spec.get("sensing"))

    def fixture(self) -> PegInHoleFixture:
        if self.kind == "snap_fit":
            return SnapFitFixture(self.hole, DetentParameters.from_mapping(self.spec.get("latch") or {}))
        return PegInHoleFixture(self.hole)

    @property
    def held_joints(self) -> tuple[int, ...]:
        """0-based indices of joints held by the plant (joint 7 in the 6-DOF case)."""
        holds = self.scene_spec().get("hold_joints") or {}
        return tuple(sorted(int(k) - 1 for k in holds))

    def scene_spec(self) -> dict[str, Any]:
        scene = copy.deepcopy(self.spec.get("scene") or {})
        if self.dof == 7:
            scene.pop("hold_joints", None)
        return scene

    def plant_config(self, seed: int) -> PlantConfig:
        """The simulated robot the hardware node builds from :meth:`hardware_values`."""
        from pandahrc.experiments.closed_loop import checked_values
        from pandahrc.nodes.hardware_node import plant_config_from

        return plant_config_from(checked_values("hardware_node", self.hardware_values(seed)))

    def hardware_values(self, seed: int) -> dict[str, Any]:
        """The ``hardware_node`` parameters of this task's plant (lockstep, seeded ``seed``): the
        plant block's keys are the node's parameters of the same name."""
        from pandahrc.experiments.closed_loop import scene_parameter

        plant = dict(self.spec.get("plant") or {})
        unknown = sorted(set(plant) - set(HARDWARE_PLANT_KEYS))
        if unknown:
            raise TaskError(
                f"task {self.name!r}: plant {', '.join(unknown)} not among the hardware node's "
                f"parameters {', '.join(HARDWARE_PLANT_KEYS)}"
            )
        values: dict[str, Any] = {key: _parameter_value(value) for key, value in plant.items()}
        values.update(seed=int(seed), sensing=self.sensing, clock_mode="lockstep")
        values["scene"] = scene_parameter(self.scene_spec())
        return values

    def impedance_gains(self) -> ImpedanceGains:
        imp = self.spec.get("impedance") or {}
        k = np.asarray(imp.get("stiffness", [150.0] * 3 + [15.0] * 3), dtype=float)
        d = np.asarray(imp.get("damping", [50.0] * 3 + [10.0] * 3), dtype=float)
        ns_key = "nullspace_stiffness_7dof" if self.dof == 7 else "nullspace_stiffness"
        k_ns = float(imp.get(ns_key, 0.0 if self.dof == 6 else 10.0))
        return ImpedanceGains(stiffness=k, damping=d, nullspace_stiffness=k_ns)

    def irlc_gains(self) -> IrlcGains:
        imp = self.impedance_gains()
        learn = self.spec.get("learning") or {}
        return IrlcGains(
            stiffness=imp.stiffness,
            damping=imp.damping_vector(),
            beta=float(learn.get("beta", 0.5)),
            position_gain=np.asarray(learn.get("position_gain", [2.5] * 3 + [0.92] * 3), dtype=float),
            reference_velocity=bool(learn.get("reference_velocity", True)),
        )

    @property
    def ilc_options(self) -> dict[str, Any]:
        """``q_cutoff_hz``, ``h_cutoff_hz`` and ``models`` (per DOF group: ``fit`` or ``impedance``)."""
        ilc = self.spec.get("ilc") or {}
        models = {"translation": "fit", "rotation": "fit", **(ilc.get("models") or {})}
        for group, source in models.items():
            if group not in ("translation", "rotation") or source not in ("fit", "impedance"):
                raise TaskError(
                    f"task {self.name!r}: ilc.models maps translation/rotation to fit or impedance, "
                    f"got {group}: {source}"
                )
        defaults = (("q_cutoff_hz", 50.0), ("h_cutoff_hz", 1.0))
        cutoffs = {key: float(ilc.get(key, default)) for key, default in defaults}
        nyquist = 0.5 / SAMPLE_PERIOD
        for key, value in cutoffs.items():
            if not 0.0 < value < nyquist:
                raise TaskError(
                    f"task {self.name!r}: ilc.{key} must be in (0, {nyquist:g}) Hz, got {value:g}"
                )
        return {**cutoffs, "models": models}

    @property
    def initial_reference_task(self) -> str | None:
        """The task whose last learned reference starts this one (``initial_reference.task``)."""
        ref = self.spec.get("initial_reference") or {}
        return str(ref["task"]) if ref.get("task") else None

    @property
    def demonstration(self) -> dict[str, Any]:
        return dict(self.spec.get("demonstration") or {})

    @property
    def demonstration_task(self) -> str:
        """Which task's demonstration this task replays (itself unless ``demonstration.from``)."""
        return str(self.demonstration.get("from", self.name))


HARDWARE_PLANT_KEYS = (
    "q0",
    "sensing",
    "torque_noise_std",
    "friction_model_scale",
    "observer_gain",
    "observer_cutoff_hz",
    "torque_thresholds_upper",
    "force_thresholds_upper",
)
"""The ``plant`` block's keys a task may set (the hardware node's parameters of those names)."""


def _parameter_value(value: Any) -> Any:
    """A YAML value as a ROS parameter value (numbers in a list as floats)."""
    if isinstance(value, (list, tuple)):
        return [float(v) for v in value]
    return value


def _merged(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``over`` on top of ``base``: mappings merge recursively, everything else is replaced."""
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _merged(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _read_spec(name_or_path: str | Path, seen: tuple[str, ...] = ()) -> tuple[Path, dict[str, Any]]:
    path = Path(name_or_path)
    if path.suffix != ".yaml":
        path = task_dir() / f"{name_or_path}.yaml"
    if not path.is_file():
        raise TaskError(f"no task {str(name_or_path)!r} (known: {', '.join(list_tasks()) or 'none'})")
    with open(path) as f:
        spec = load_yaml(f)
    if not isinstance(spec, dict):
        raise TaskError(f"{path}: a task must be a YAML mapping")
    parent = spec.pop("extends", None)
    if parent:
        if str(parent) in seen:
            raise TaskError(f"{path}: 'extends' loops through {parent!r}")
        _, base = _read_spec(str(parent), (*seen, path.stem))
        base.pop("name", None)
        base.pop("description", None)
        spec = _merged(base, spec)
    return path, spec


def load_task(name_or_path: str | Path, dof: int | None = None) -> Task:
    """A task by name (``config/tasks/<name>.yaml``) or path; ``dof`` 6 or 7 overrides the file's.

    ``extends: <task>`` in a file starts from that task's file (mappings merged, other values
    replaced), so a variant states only what differs.
    """
    path, spec = _read_spec(name_or_path)
    kind = str(spec.get("kind", "peg_in_hole"))
    if kind not in ("peg_in_hole", "snap_fit"):
        raise TaskError(f"{path}: kind must be peg_in_hole or snap_fit, got {kind!r}")
    use_dof = int(dof if dof is not None else spec.get("dof", 6))
    if use_dof not in (6, 7):
        raise TaskError(f"{path}: dof must be 6 (joint 7 held) or 7 (null-space posture), got {use_dof}")
    task = Task(name=str(spec.get("name", path.stem)), kind=kind, spec=spec, dof=use_dof)
    task.hole  # noqa: B018 - validate the hole block now
    task.ilc_options  # noqa: B018 - and the ILC options
    if kind == "snap_fit":
        DetentParameters.from_mapping(spec.get("latch") or {})
    return task
