"""One run of Paper VI's controller: the hardware and ``mpvi_controller``, with scripted inputs.

``ctx.via == "nodes"`` runs the real nodes composed over loopback DDS
(:func:`pandahrc.scenarios.chain.run_chain`), ``"direct"`` the same stage on the direct closed
loop (:func:`pandahrc.experiments.closed_loop.run_closed_loop`); both give the same joint-state
stream bit for bit. The EE starts at ``start`` (initial joints by damped least squares from
``Q_READY``); the reference is the node's ``~/reference_trajectory`` (the path's poses with the
EE orientation at the initial joints), handed to the node before the first state. A scripted
input (an operator's hand, a guidance force) is a stage answering every state with an applied
wrench, in the direct loop as it is and in the chain inside
:class:`~pandahrc.experiments.input_node.WrenchInputNode` (the hardware waits for it).

Metrics (SI): ``h`` is Eq. 25 (``|rho - rho_obs| - R`` [m]; with ``protected_geometry: hand`` the
minimum over the spheres of the link 7, hand and finger capsules, :mod:`pandahrc.mpvi.protection`);
"time at risk" is the time with ``h < risk_margin``; step times are the wall time of the law's
``compute`` (model update, condensing, QP and torque; the rigid-body terms are reported separately
as ``dynamics_time``). Per obstacle (:class:`ObstacleDistances`, after every plant step): the
smallest true distance of the EE point and of the link 7, hand and finger capsules to the obstacle's
body, that of the protected geometry, and the contact time when the obstacle is a scene object.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pandahrc.experiments.closed_loop import StageTap
from pandahrc.experiments.mpvi.start_posture import ee_start_configuration
from pandahrc.geometry import Sphere
from pandahrc.geometry.vectors import cross3
from pandahrc.model.description import HAND_TO_TCP
from pandahrc.model.dynamics import RobotModel
from pandahrc.mpvi.controller import orientation_of
from pandahrc.mpvi.impedance_model import translational_mobility
from pandahrc.mpvi.parameters import MpviParameters, parameters_from_mapping
from pandahrc.mpvi.problem import QpStatus
from pandahrc.mpvi.protection import mpvi_hand_geometry
from pandahrc.mpvi.reference import PathReference
from pandahrc.ros import topics
from pandahrc.safety.capsules import RobotCapsules
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.protected import TCP_RADIUS, protected_geometry, protected_objects
from pandahrc.scenarios.context import ScenarioContext
from pandahrc.scenarios.loader import ScenarioError

NODE = "mpvi_controller"
SERIES = (topics.JOINT_STATES, topics.GT_APPLIED_WRENCH)


@dataclass
class MpviRun:
    """One closed-loop run (arrays over the states the plant stepped from, 1 kHz)."""

    t: np.ndarray  # (n,) [s]
    position: np.ndarray  # (n, 3) EE position rho of the model at the measured q [m]
    h: np.ndarray  # (n,) Eq. 25 [m]
    correction: np.ndarray  # (n, 3) F - F_ref [N]
    force: np.ndarray  # (n, 3) commanded translational force [N]
    force_reference: np.ndarray  # (n, 3) reference impedance force [N]
    force_estimate: np.ndarray  # (n, 3) observer estimate, on the robot [N]
    force_applied: np.ndarray  # (n, 3) ground-truth applied force during each step [N]
    slope: np.ndarray  # (n, 3) r_k of the law's predictor [N/s]
    status: np.ndarray  # (n,) QpStatus
    step_time: np.ndarray  # (n,) law compute wall time [s]
    solve_time: np.ndarray  # (n,) proxsuite wall time [s]
    dynamics_time: np.ndarray  # (n,) RobotModel.compute wall time [s]
    step_cpu_time: np.ndarray  # (n,) law compute thread CPU time [s]
    law_time: np.ndarray  # (n,) model update + condensing + QP wall time [s]
    fallbacks: int
    errors: list[str]  # the errors of the robot's last motion (a reflex stops it)
    digest: str  # sha256 of the joint-state stream (the hardware node's)
    velocity: np.ndarray | None = None  # (n, 3) measured EE velocity J_t dq [m/s] (record_motion)
    mass: np.ndarray | None = None  # (n, 3, 3) (J_t M^-1 J_t^T)^-1, effective TCP mass [kg] (record_motion)
    obstacles: dict[str, dict[str, Any]] | None = None  # per obstacle: ObstacleDistances.records()
    protected_geometry: str = "tcp"


class ObstacleDistances:
    """Per obstacle, the robot's true distances to it along a run, from the plant's states.

    After every plant step (the state's joint positions, within the encoder quantum of the true
    ones): ``tcp_distance`` ``|rho - rho_o| - r_o`` of the EE point (Paper VI's protected point),
    ``hand_distance`` the smallest surface distance ``|c_i - rho_o| - r_i - r_o`` of the capsules
    MPVI's ``hand`` protects, link 7, the hand and both fingers
    (:func:`pandahrc.mpvi.protection.mpvi_hand_geometry`, the geometry MuJoCo collides with),
    ``protected_distance`` that of the protected geometry (``tcp``: the EE point, ``hand``: the
    capsules), and ``contact_time`` the time any robot geom touched the scene object of the
    obstacle's name (the simulator's contacts; ``None`` when it is no colliding scene object: the
    virtual obstacles of Paper VI). Minima over the states at ``0 < t <= t_end``.
    """

    def __init__(
        self,
        obstacles: Sequence[Sphere],
        protected_geometry: str,
        scene_objects: Sequence[str],
        t_end: float,
        model: RobotModel | None = None,
    ) -> None:
        self.model = model or RobotModel()
        self.names = [o.name for o in obstacles]
        self.protected_geometry = protected_geometry
        self._obstacles = tuple(MovingObstacle(o) for o in obstacles)
        self._centers = np.array([o.center for o in obstacles], dtype=float).reshape(-1, 3)
        self._r_o = np.array([float(o.radius) for o in obstacles], dtype=float)
        self._hand = RobotCapsules(self.model, geometry=mpvi_hand_geometry(self.model).primitives)
        self._in_scene = [name in set(scene_objects) for name in self.names]
        self._max_ns = int(round(t_end * 1e9))
        n = len(obstacles)
        self._tcp = np.full(n, np.inf)
        self._hand_d = np.full(n, np.inf)
        self._contact = np.zeros(n, dtype=int)
        self._zeros = np.zeros(7)

    def observe(self, state: Any) -> None:
        """One plant state (``RobotState``); states after ``t_end`` are ignored."""
        if not self.names or not 0 < state.time_ns <= self._max_ns:
            return
        q = np.asarray(state.q, dtype=float)
        rho, _ = self.model.ee_pose(q)
        d = self._centers - rho
        np.minimum(self._tcp, np.sqrt(np.einsum("ij,ij->i", d, d)) - self._r_o, out=self._tcp)
        self._hand.update(q, self._zeros)
        points = self._hand.nearest(self._obstacles)
        for j, dist in zip(points.obstacle, points.surface_distance, strict=True):
            self._hand_d[j] = min(self._hand_d[j], dist)
        touched = {g for _, g in state.gt_contact_bodies}
        for j, name in enumerate(self.names):
            self._contact[j] += int(name in touched)

    def records(self) -> dict[str, dict[str, Any]]:
        """Per obstacle name: ``tcp_distance``, ``hand_distance``, ``protected_distance`` [m],
        ``contact_time`` [s] (None: not a scene object)."""
        out = {}
        for j, name in enumerate(self.names):
            tcp, hand = float(self._tcp[j]), float(self._hand_d[j])
            out[name] = {
                "tcp_distance": tcp,
                "hand_distance": hand,
                "protected_distance": hand if self.protected_geometry == "hand" else tcp,
                "contact_time": float(self._contact[j] * 1e-3) if self._in_scene[j] else None,
            }
        return out


class _Tap(StageTap):
    """Keeps what every cycle of the MPVI stage computed."""

    def __init__(self, record_motion: bool) -> None:
        super().__init__()
        self.record_motion = record_motion
        self.outputs: list[Any] = []
        self.force: list[np.ndarray] = []
        self.slope: list[np.ndarray] = []
        self.velocity: list[np.ndarray] = []
        self.mass: list[np.ndarray] = []

    def keep(self, inputs: Any, out: Any) -> None:
        stage = self.stage
        self.outputs.append(out)
        self.force.append(np.array(inputs.force_ext, dtype=float))
        self.slope.append(np.array(stage.law.predictor.slope, dtype=float))
        if self.record_motion:  # outside the law's timed step
            dyn = stage.dynamics
            self.velocity.append(dyn.J[:3] @ inputs.dq)
            self.mass.append(np.linalg.inv(translational_mobility(dyn.M, dyn.J)))


def vec(value: Any, n: int, what: str) -> np.ndarray:
    """``n`` finite numbers from the spec (a ScenarioError names ``what`` otherwise)."""
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ScenarioError(f"{what} must be {n} finite numbers, got {value!r}")
    return v


def unit(value: Any, what: str) -> np.ndarray:
    """A direction from the spec, normalized; a zero or non-finite one is refused."""
    v = vec(value, 3, what)
    norm = float(np.linalg.norm(v))
    if norm < 1e-9:
        raise ScenarioError(f"{what} must be a non-zero vector, got {value!r}")
    return v / norm


#: ``params`` keys a ``protect`` block declares (the geometry is declared once).
PROTECT_DECLARES = ("safety_distance", "protected_geometry", "protection_clearance")


def _protect_spec(ctx: ScenarioContext) -> dict[str, Any] | None:
    spec = ctx.get("protect")
    if spec is None:
        return None
    spec = {"robot": spec} if isinstance(spec, str) else spec
    if not isinstance(spec, dict):
        raise ScenarioError(f"{ctx.name}: protect must be a mapping or tcp|hand, got {spec!r}")
    return dict(spec)


def obstacle_spheres(ctx: ScenarioContext) -> tuple[Sphere, ...]:
    """The barrier obstacles of an MPVI scenario, as spheres.

    With a ``protect`` block (``{robot: tcp|hand, tcp_radius, clearance, objects: [names]}``) they
    are the named scene objects, with their own position and size (the scene, the barrier and the
    metric see one body); without it the papers' form: the virtual obstacles of ``obstacles``
    (``{name, center, radius}``, radius 0 a point of Paper VI).
    """
    spec = _protect_spec(ctx)
    if spec is None:
        items = ctx.get("obstacles") or []
        return tuple(
            Sphere(str(o.get("name", f"obstacle{i}")), o["center"], float(o.get("radius", 0.0)))
            for i, o in enumerate(items)
        )
    if ctx.get("obstacles"):
        raise ScenarioError(
            f"{ctx.name}: obstacles and protect both declare the obstacles; keep protect.objects "
            "(scene objects) or the papers' virtual obstacles"
        )
    names = [str(n) for n in (spec.get("objects") or [])]
    if not names:
        raise ScenarioError(f"{ctx.name}: protect.objects must name at least one scene object")
    try:
        objects = protected_objects(ctx.get("scene"), names)
    except ValueError as exc:
        raise ScenarioError(f"{ctx.name}: {exc}") from None
    for o in objects:
        if not isinstance(o, Sphere):
            raise ScenarioError(
                f"{ctx.name}: MPVI's barrier (Paper VI Eq. 25) is written for spheres; "
                f"{o.name!r} is a {type(o).__name__}"
            )
    return tuple(o for o in objects if isinstance(o, Sphere))


def protection_changes(ctx: ScenarioContext) -> dict[str, Any]:
    """The :class:`MpviParameters` a ``protect`` block gives ({} without one).

    ``robot: tcp``: the papers' EE point with ``D_s = tcp_radius + clearance``, so Eq. 25's
    ``R = r_o + D_s`` is the object's radius, the TCP sphere's and the kept clearance;
    ``robot: hand``: the link 7, hand and finger capsules with ``R_oi = r_i + r_o + clearance``
    (:mod:`pandahrc.mpvi.protection`), ``D_s`` the same TCP sphere (the current-state margin's
    bound and the "past the obstacle" radius of the guidance scenario).
    """
    spec = _protect_spec(ctx)
    if spec is None:
        return {}
    declared = sorted(set(PROTECT_DECLARES) & set(dict(ctx.get("params") or {})))
    if declared:
        raise ScenarioError(
            f"{ctx.name}: params {declared} are declared by protect (robot, tcp_radius, clearance)"
        )
    try:
        geometry = protected_geometry(spec)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{ctx.name}: {exc}") from None
    robot = "tcp" if geometry.is_tcp_sphere else "hand"
    tcp_radius = float(spec.get("tcp_radius", TCP_RADIUS))
    return {
        "safety_distance": tcp_radius + geometry.clearance,
        "protected_geometry": robot,
        "protection_clearance": 0.0 if robot == "tcp" else geometry.clearance,
    }


def mpvi_parameters(ctx: ScenarioContext) -> MpviParameters:
    """The scenario's ``params`` block as :class:`MpviParameters`, with what ``protect`` declares
    (:func:`protection_changes`); a refused value is a ScenarioError."""
    changes = protection_changes(ctx)
    try:
        params = parameters_from_mapping(ctx.get("params"))
        if changes:
            params = params.with_changes(**changes)
            reasons = params.validate()
            if reasons:
                raise ValueError("; ".join(reasons))
        return params
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{ctx.name}: params: {exc}") from None


def scene_without(ctx: ScenarioContext, names: Sequence[str]) -> dict[str, Any]:
    """The scenario's scene without the objects called ``names`` (a run that must not meet them)."""
    scene = dict(ctx.get("scene") or {})
    scene["objects"] = [o for o in (scene.get("objects") or []) if str(o.get("name")) not in set(names)]
    return scene


def other_realization(name: str) -> str:
    """The 1-step realization not configured (both are run and reported)."""
    return "force" if name == "compliance" else "compliance"


def operator_profile(op_spec: dict[str, Any]) -> Any:
    """``operator.profile`` from the shipped profiles with ``operator.overrides`` of its ranges."""
    from dataclasses import replace as _replace

    from pandahrc.operator import Span, load_profiles

    profiles = load_profiles()
    name = str(op_spec.get("profile", "operator_1"))
    if name not in profiles:
        raise ScenarioError(f"operator.profile {name!r} is not a profile (known: {', '.join(profiles)})")
    profile = profiles[name]
    overrides = dict(op_spec.get("overrides") or {})
    if overrides:
        unknown = sorted(k for k in overrides if not isinstance(getattr(profile, k, None), Span))
        if unknown:
            raise ScenarioError(f"operator.overrides: {unknown} are not profile ranges")
        spans = {k: Span(float(v[0]), float(v[1])) for k, v in overrides.items()}
        profile = _replace(profile, **spans)  # type: ignore[arg-type]  # every key is a Span field (above)
    return profile


class TcpForce:
    """A scripted force at the TCP, ``force(t)`` [N] (base frame), as ``panda_hand``'s wrench
    (torque about the hand origin), answering every state."""

    body = "panda_hand"

    def __init__(self, force: Callable[[float], np.ndarray], model: RobotModel | None = None) -> None:
        self.force = force
        self.model = model or RobotModel()

    def step(self, inputs: Any) -> Any:
        from pandahrc.stages.human_operator import AppliedWrench

        f = self.force(inputs.stamp_ns * 1e-9)
        if not f.any():
            return AppliedWrench(inputs.stamp_ns, self.body, np.zeros(6), 0.0)
        rotation = self.model.compute(inputs.q, inputs.dq).rotation
        arm = rotation[:, 2] * HAND_TO_TCP
        return AppliedWrench(inputs.stamp_ns, self.body, np.concatenate([f, cross3(arm, f)]), 1.0)


def _path_message(times_ns: list[int], positions: np.ndarray, orientation: np.ndarray) -> Any:
    """The reference as the node's ``~/reference_trajectory`` message (nav_msgs/Path, base frame)."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    from pandahrc.ros.conventions import BASE_FRAME

    msg = Path()
    msg.header.frame_id = BASE_FRAME
    for t, p in zip(times_ns, positions, strict=True):
        ps = PoseStamped()
        ps.header.frame_id = BASE_FRAME
        ps.header.stamp.sec, ps.header.stamp.nanosec = divmod(int(t), 1_000_000_000)
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = (float(v) for v in p)
        o = ps.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in orientation)
        msg.poses.append(ps)
    return msg


def run_mpvi(
    ctx: ScenarioContext,
    params: MpviParameters,
    reference: PathReference,
    sim_time: float,
    start: np.ndarray,
    mode: str = "mpvi",
    person: Any = None,
    record_motion: bool = False,
    scene: dict[str, Any] | None = None,
) -> MpviRun:
    """``sim_time`` s of ``mpvi_controller`` (``mode`` mpvi or one_step, ``params`` as its
    parameters) from the EE at ``start`` following ``reference``, on a fresh plant (seed
    ``ctx.seed``, the scenario's ``plant`` block as hardware parameters, its ``scene``), through
    ``ctx.via``. ``person``: a stage answering every state with an applied wrench.
    ``record_motion`` also keeps the measured EE velocity and the effective TCP mass (what the
    ``jerk`` reading of Eq. 77 needs). ``scene``: the plant's scene instead of the scenario's
    (:func:`scene_without`: the unperturbed run of free motion, which passes through the object)."""
    from pandahrc.stages.mpvi_controller import values_from_parameters

    model = RobotModel()
    q0 = ee_start_configuration(model, start)
    orientation = orientation_of(model.compute(q0, np.zeros(7)))
    try:
        values = values_from_parameters(params, mode)
    except ValueError as exc:
        raise ScenarioError(f"{ctx.name}: {exc}") from None
    times_ns = [int(round(float(t) * 1e9)) for t in reference.times]
    positions = reference.positions
    hardware: dict[str, Any] = {**dict(ctx.get("plant") or {}), "q0": [float(v) for v in q0]}
    tap = _Tap(record_motion)
    scene = dict(ctx.get("scene") or {}) if scene is None else scene
    # contacts exist for the objects that collide (a ``collide: false`` object is seen, not touched)
    scene_objects = [str(o.get("name")) for o in (scene.get("objects") or []) if o.get("collide", True)]
    truth = ObstacleDistances(params.obstacles, params.protected_geometry, scene_objects, sim_time, model)
    if ctx.via == "direct":
        from pandahrc.experiments.closed_loop import run_closed_loop, scene_parameter

        def prepare_direct(stages: dict[str, Any]) -> None:
            stage = stages[NODE]
            stage.set_reference(times_ns, list(positions), [orientation] * len(times_ns))
            tap.attach(stage)

        hw_values = {
            **hardware,
            "seed": int(ctx.seed),
            "scene": scene_parameter(scene),
            "clock_mode": "lockstep",
        }
        try:
            trace, hw = run_closed_loop(
                hw_values,
                [(NODE, values)],
                sim_time,
                prepare=prepare_direct,
                inputs=[person] if person is not None else None,
                series=SERIES,
                observe=truth.observe,
            )
        except ValueError as exc:
            raise ScenarioError(f"{ctx.name}: {exc}") from None
        series, digest, plant = trace.series, trace.digest, hw.plant
    elif ctx.via == "nodes":
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import JointState

        from pandahrc.scenarios.chain import run_chain

        if person is not None:
            hardware["wait_for_applied_wrench"] = True
        spec = {
            "kind": "chain",
            "duration": sim_time,
            "scene": scene,
            "hardware": hardware,
            # an empty list cannot be typed as a ROS parameter; empty lists here are the defaults
            "nodes": [{"type": NODE, "parameters": {k: v for k, v in values.items() if v != []}}],
        }
        sub = ScenarioContext(NODE, spec, "lockstep", int(ctx.seed), None, False, None, ctx.transport)
        got: dict[str, Any] = {}

        def prepare_nodes(nodes: dict[str, Any]) -> None:
            node = nodes[NODE]
            # the message the node gets on ~/reference_trajectory, in its own callback, before the first state
            node._on_reference(_path_message(times_ns, positions, orientation))
            tap.attach(node.stage)
            plant = nodes["hardware"].plant
            step = plant.step

            def stepped(*args: Any, **kwargs: Any) -> Any:
                state = step(*args, **kwargs)
                truth.observe(state)
                return state

            plant.step = stepped

        def collect(nodes: dict[str, Any], probe: Any, hw: Any) -> None:
            got.update(series=probe.series, plant=hw.plant)

        def inputs() -> list[Any]:
            from pandahrc.experiments.input_node import WrenchInputNode

            if person is None:
                return []
            return [
                WrenchInputNode(
                    "experiment_person", person, ctx.transport == "fast", use_global_arguments=False
                )
            ]

        outcome = run_chain(
            sub,
            collect=collect,
            prepare=prepare_nodes,
            extra_nodes=inputs,
            probe_topics={topics.JOINT_STATES: JointState, topics.GT_APPLIED_WRENCH: WrenchStamped},
        )
        series, digest, plant = got["series"], outcome.digest or "", got["plant"]
    else:
        raise ValueError(f"via must be nodes or direct, got {ctx.via!r}")
    n = int(round(sim_time * 1000))
    _, applied = series[topics.GT_APPLIED_WRENCH].arrays()
    if len(tap.outputs) < n or applied.shape[0] < n + 1:
        raise RuntimeError(
            f"{ctx.name}: {len(tap.outputs)} cycles and {applied.shape[0]} states recorded, {n} expected"
        )
    outs = [c.law for c in tap.outputs[:n]]
    return MpviRun(
        t=np.arange(n) * 1e-3,
        position=np.array([c.position for c in tap.outputs[:n]]),
        h=np.array([o.h for o in outs]),
        correction=np.array([o.correction for o in outs]),
        force=np.array([o.force[:3] for o in outs]),
        force_reference=np.array([o.force_reference[:3] for o in outs]),
        force_estimate=np.array(tap.force[:n]),
        force_applied=applied[1 : n + 1, :3],  # the state after each step carries its applied wrench
        slope=np.array(tap.slope[:n]),
        status=np.array([int(o.status) for o in outs], dtype=int),
        step_time=np.array([o.step_time for o in outs]),
        solve_time=np.array([o.solve_time for o in outs]),
        dynamics_time=np.array([c.dynamics_time for c in tap.outputs[:n]]),
        step_cpu_time=np.array([o.step_cpu_time for o in outs]),
        law_time=np.array([o.law_time for o in outs]),
        fallbacks=int(outs[-1].fallbacks) if outs else 0,
        errors=sorted(plant.last_motion_errors),
        digest=digest,
        velocity=np.array(tap.velocity[:n]) if record_motion else None,
        mass=np.array(tap.mass[:n]) if record_motion else None,
        obstacles=truth.records(),
        protected_geometry=params.protected_geometry,
    )


def combined(digests: list[str]) -> str:
    """One digest over the runs' joint-state digests, in run order."""
    return hashlib.sha256("".join(digests).encode()).hexdigest()


def stats(values: np.ndarray) -> tuple[float | None, float | None]:
    """Median and 99th percentile (None for no values)."""
    if values.size == 0:
        return None, None
    return float(np.median(values)), float(np.percentile(values, 99))


TIMING_DETAIL = ("step_cpu_time_median", "step_cpu_time_p99", "law_time_median", "law_time_p99")
"""Per-run timing figures passed on to a scenario's top-level metrics."""


def run_summary(run: MpviRun, risk_margin: float, n_eval: int) -> dict[str, Any]:
    """Barrier, correction and step-time figures of one run."""
    solved = run.status == int(QpStatus.SOLVED)
    med, p99 = stats(run.step_time)
    cmed, cp99 = stats(run.step_cpu_time)
    lmed, lp99 = stats(run.law_time)
    smed, sp99 = stats(run.solve_time[solved])
    return {
        "min_h": float(np.min(run.h)),
        "time_at_risk": float(np.sum(run.h[:n_eval] < risk_margin) * 1e-3),
        "time_modified": float(np.sum(np.linalg.norm(run.correction[:n_eval], axis=1) > 0.1) * 1e-3),
        "max_correction": float(np.max(np.linalg.norm(run.correction, axis=1))),
        "step_time_median": med,
        "step_time_p99": p99,
        "step_cpu_time_median": cmed,
        "step_cpu_time_p99": cp99,
        "law_time_median": lmed,  # model update, condensing, QP only (the torque shell excluded)
        "law_time_p99": lp99,
        "solve_time_median": smed,
        "solve_time_p99": sp99,
        "qp_solved_fraction": float(np.mean(solved)),
        "fallbacks": int(run.fallbacks),
        "robot_errors": run.errors,
        **protection_summary(run),
    }


PROTECTION_KEYS = (
    "safety_passed",
    "h_nonnegative",
    "protected_geometry",
    "min_protected_distance",
    "min_tcp_distance",
    "min_hand_distance",
    "contact_time",
    "obstacles",
)
"""Per-run protection figures (:func:`protection_summary`) a scenario passes on for its MPVI run."""


def protection_summary(run: MpviRun) -> dict[str, Any]:
    """The protected geometry and, over the obstacles, the smallest true distances [m] of the
    protected geometry, the EE point and the link 7, hand and finger capsules, the contact time [s] with
    the scene objects among them (None: none is), and the per-obstacle records.

    ``safety_passed``: the run's pass criterion, ``h >= 0`` at every step (the law's own barrier,
    every protected sphere) **and** no robot geom touching any scene object among the obstacles.
    """
    records = run.obstacles or {}
    contacts = [r["contact_time"] for r in records.values() if r["contact_time"] is not None]
    h_nonnegative = bool(run.h.size == 0 or float(np.min(run.h)) >= 0.0)

    def smallest(key: str) -> float | None:
        return min((r[key] for r in records.values()), default=None)

    return {
        "safety_passed": h_nonnegative and not any(contacts),
        "h_nonnegative": h_nonnegative,
        "protected_geometry": run.protected_geometry,
        "min_protected_distance": smallest("protected_distance"),
        "min_tcp_distance": smallest("tcp_distance"),
        "min_hand_distance": smallest("hand_distance"),
        "contact_time": sum(contacts) if contacts else None,
        "obstacles": records,
    }


def runs_through_nodes(fn: Any, default_via: str = "nodes") -> Any:
    """Mark a scenario function as running ``--via nodes|direct`` (the runner's ``ctx.via``)."""
    fn.runs_via = True
    fn.default_via = default_via
    return fn
