"""The simulated Panda as a pure-Python core: command in, physics step, state out.

This is what ``hardware_node`` wraps; scenarios and tests can also drive it directly
(offline, no ROS). One call of :meth:`SimulatedPanda.step` is one 1 ms robot cycle:

1. desired torque ``tau_d`` from the active interface (torque command, or the internal
   joint velocity controller), or the brake law in IDLE/REFLEX/USER_STOPPED;
2. saturation ``|tau_d| <= tau_max`` and torque-rate limit ``|d tau_d| <= 1000 Nm/s``;
3. motor torque ``tau_c = tau_d + g_model(q) + tau_f,model(dq)`` (libfranka);
4. MuJoCo step with the true friction (:mod:`pandahrc.plant.friction`), contacts and
   applied wrenches;
5. link-side torque sensor ``tau_J = tau_c + tau_friction + tau_hold + noise``;
   with a sensing profile other than ``ideal`` (:mod:`pandahrc.plant.sensing`), the layer's
   hooks add actuation timing, drifting friction, encoder and torque-sensor errors, and the
   robot's internal model (gravity compensation, observer) carries model errors;
6. momentum observer (:mod:`pandahrc.plant.observer`) -> ``tau_ext_hat_filtered`` and wrench;
7. reflex checks (position/velocity limits, external torque/force above the upper collision
   thresholds; in real-time mode the 20-cycle command watchdog) -> REFLEX, error latched
   until :meth:`error_recovery`.

Commands are validated in :meth:`submit`: NaN/inf or wrong length raise
:class:`CommandRejected` (counted, never applied).

The per-joint arithmetic of a cycle runs in three compiled calls around ``mj_step`` and the
model terms (:mod:`pandahrc.plant.cycle_kernel`), the same operations in the same order as the
numpy formulas, so the cycles are those formulas' to the bit (``test/test_plant_recorded_cycles.py``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple

import mujoco
import numpy as np

from pandahrc.control.orientation import quat_from_matrix
from pandahrc.geometry.vectors import cross3
from pandahrc.model.dynamics import Payload, RobotModel
from pandahrc.model.limits import PANDA_LIMITS, Q_READY
from pandahrc.plant import cycle_kernel as ck
from pandahrc.plant.friction import (
    FrictionCompensation,
    FrictionParameters,
    JointFriction,
    stiction_magnitudes,
)
from pandahrc.plant.observer import MomentumObserver
from pandahrc.plant.robot_state import (
    CARTESIAN_REFLEX,
    COMMUNICATION_CONSTRAINTS_VIOLATION,
    JOINT_POSITION_LIMITS_VIOLATION,
    JOINT_REFLEX,
    JOINT_VELOCITY_VIOLATION,
    RobotMode,
    RobotState,
)
from pandahrc.plant.scene import BuiltScene, SceneConfig, build_scene
from pandahrc.plant.sensing.layer import SensingLayer
from pandahrc.plant.sensing.profile import IDEAL, SensingProfile, load_profile

DT = 1e-3
DT_NS = 1_000_000
#: cycles over which the command success rate is counted (libfranka's 100)
HISTORY = 100
#: damping of the estimated wrench's pseudo-inverse (Paper II Eq. 9)
WRENCH_DAMPING = 0.01

_ZEROS7 = np.zeros(7)
_ZEROS7.flags.writeable = False
_REFLEX_ERRORS = (
    (ck.POSITION_LIMIT, JOINT_POSITION_LIMITS_VIOLATION),
    (ck.VELOCITY_LIMIT, JOINT_VELOCITY_VIOLATION),
    (ck.JOINT_TORQUE, JOINT_REFLEX),
    (ck.CARTESIAN_FORCE, CARTESIAN_REFLEX),
)


def _as_slice(ids: np.ndarray) -> slice | np.ndarray:
    """``ids`` as the equal slice when they are consecutive, else themselves."""
    if ids.size and np.array_equal(ids, np.arange(ids[0], ids[0] + ids.size)):
        return slice(int(ids[0]), int(ids[0]) + ids.size)
    return ids


class CommandRejected(ValueError):
    """A command that is never applied; the message says why."""


class Command(NamedTuple):
    """A joint command answering the state stamped ``stamp_ns``."""

    interface: Literal["torque", "velocity"]
    values: np.ndarray
    stamp_ns: int


@dataclass
class PlantConfig:
    """Everything configurable about the simulated robot (scenario ``plant`` block)."""

    q0: np.ndarray = field(default_factory=lambda: Q_READY.copy())
    seed: int = 0
    scene: SceneConfig = field(default_factory=SceneConfig)
    friction: FrictionParameters = field(default_factory=FrictionParameters)
    friction_model_scale: float = 0.9  # internal compensation = scale x true Coulomb/viscous
    torque_noise_std: float = 0.02  # Nm, white noise on each torque sensor
    observer_gain: float = 150.0  # K_O [1/s]
    observer_cutoff_hz: float = 100.0  # tau_ext_hat_filtered low-pass
    velocity_bandwidth: float = 40.0  # rad/s, internal joint velocity controller
    rate_limit: bool = True
    torque_thresholds_upper: np.ndarray = field(
        default_factory=lambda: np.array([35.0, 35.0, 32.0, 30.0, 29.0, 27.0, 24.0])
    )  # Nm, franka_ros2 defaults; above -> joint_reflex
    force_thresholds_upper: np.ndarray = field(
        default_factory=lambda: np.array([40.0, 40.0, 40.0, 35.0, 35.0, 35.0])
    )  # N / Nm; above -> cartesian_reflex
    watchdog_cycles: int = 20  # real-time mode: cycles without a fresh command -> reflex
    realtime: bool = False
    sensing: str = IDEAL  # sensing profile (config/sensing/profiles.yaml); ideal = no sensing layer

    @classmethod
    def from_mapping(
        cls, spec: Mapping[str, Any] | None, scene: Mapping[str, Any] | None = None
    ) -> PlantConfig:
        """Build from a scenario's ``plant`` block (unknown keys are an error)."""
        spec = dict(spec or {})
        cfg = cls(scene=SceneConfig.from_mapping(scene))
        friction_spec = spec.pop("friction", None) or {}
        if friction_spec:
            base = cfg.friction
            cfg.friction = FrictionParameters(
                coulomb=np.asarray(friction_spec.get("coulomb", base.coulomb), dtype=float),
                viscous=np.asarray(friction_spec.get("viscous", base.viscous), dtype=float),
                stiction_sigma=np.asarray(
                    friction_spec.get("stiction_sigma", base.stiction_sigma), dtype=float
                ),
                stiction_velocity=float(friction_spec.get("stiction_velocity", base.stiction_velocity)),
                tanh_velocity=float(friction_spec.get("tanh_velocity", base.tanh_velocity)),
            )
        for key, value in spec.items():
            if not hasattr(cfg, key) or key == "scene":
                raise ValueError(f"unknown plant option {key!r}")
            current = getattr(cfg, key)
            if isinstance(current, np.ndarray):
                value = np.asarray(value, dtype=float)
                if value.shape != current.shape:
                    raise ValueError(f"plant option {key!r} needs shape {current.shape}, got {value.shape}")
            elif isinstance(current, bool):
                value = bool(value)
            elif isinstance(current, int):
                value = int(value)
            elif isinstance(current, float):
                value = float(value)
            elif isinstance(current, str):
                value = str(value)
            setattr(cfg, key, value)
        cfg.validate()
        return cfg

    def validate(self) -> None:
        if self.q0.shape != (7,) or not np.all(np.isfinite(self.q0)):
            raise ValueError("q0 must be 7 finite joint angles")
        if np.any(self.q0 < PANDA_LIMITS.q_min) or np.any(self.q0 > PANDA_LIMITS.q_max):
            raise ValueError(f"q0 {self.q0.tolist()} outside the Panda joint limits")
        if self.torque_noise_std < 0:
            raise ValueError("torque_noise_std must be >= 0")
        if not 0.0 <= self.friction_model_scale <= 2.0:
            raise ValueError("friction_model_scale must be in [0, 2]")
        load_profile(self.sensing)  # an unknown name raises, listing the known ones


class SimulatedPanda:
    """MuJoCo Panda with franka-like sensing, safety and reflexes. Not thread-safe."""

    def __init__(self, config: PlantConfig | None = None, sensing: SensingProfile | None = None) -> None:
        """``sensing``: a profile object instead of the one ``config.sensing`` names (studies, tests)."""
        self.config = cfg = config or PlantConfig()
        cfg.validate()
        self.scene: BuiltScene = build_scene(cfg.scene)
        self.mj_model = self.scene.model
        self.mj_data = mujoco.MjData(self.mj_model)
        # The robot's internal model: same URDF, but without the plant's payload (model error),
        # and with the sensing profile's inertial errors.
        profile = load_profile(cfg.sensing) if sensing is None else sensing
        self.sensing: SensingLayer | None = None if profile.ideal else SensingLayer(profile, cfg.seed, DT)
        self.model = RobotModel() if self.sensing is None else self.sensing.internal_model()
        self.limits = PANDA_LIMITS
        self.rng = np.random.default_rng(cfg.seed)
        self.friction = JointFriction(cfg.friction, self.rng)
        self.compensation = FrictionCompensation(cfg.friction.scaled(cfg.friction_model_scale))
        self.observer = MomentumObserver(cfg.observer_gain, cfg.observer_cutoff_hz, DT)
        self._dof = self.scene.dof_ids
        self._qpos = self.scene.qpos_ids
        # the arm's entries of qpos/qvel as slices where they are contiguous (views, no gather)
        self._qpos_at = _as_slice(self._qpos)
        self._dof_at = _as_slice(self._dof)
        self._body_names = [self.mj_model.body(i).name for i in range(self.mj_model.nbody)]
        self._geom_body = self.mj_model.geom_bodyid.copy()
        self._robot_bodies = self.scene.robot_body_ids
        self._robot_body_ids = {self._body_names[i]: i for i in self._robot_bodies}  # name -> id
        self._is_robot_body = np.zeros(self.mj_model.nbody, dtype=bool)
        self._is_robot_body[list(self._robot_bodies)] = True
        self._geom_names = [self.mj_model.geom(i).name for i in range(self.mj_model.ngeom)]
        self._held = np.zeros(7, dtype=bool)
        for idx, _ in cfg.scene.hold_joints:
            self._held[idx] = True
        self._held_any = bool(self._held.any())
        self._dof_index = np.full(self.mj_model.nv, 0, dtype=np.int64)
        self._dof_index[self._dof] = np.arange(7)
        self.rejected_commands = 0
        if self.mj_model.opt.jacobian == mujoco.mjtJacobian.mjJAC_SPARSE or (
            self.mj_model.opt.jacobian == mujoco.mjtJacobian.mjJAC_AUTO and self.mj_model.nv >= 60
        ):
            raise ValueError("the plant reads efc_J as a dense Jacobian")
        # the cycle kernel's blocks (rows named in pandahrc.plant.cycle_kernel)
        true, model = cfg.friction, self.compensation.params
        self._P = np.array(
            [
                self.limits.tau_max,
                self.limits.dtau_max * DT,
                true.coulomb,
                true.viscous,
                model.coulomb,
                model.viscous,
                self._held.astype(float),
            ],
            dtype=float,
        )
        self._S = np.array(
            [cfg.velocity_bandwidth, DT, true.stiction_velocity, float(cfg.rate_limit), float(self._held_any)]
        )
        self._L = np.array(
            [self.limits.q_min, self.limits.q_max, self.limits.dq_max, cfg.torque_thresholds_upper],
            dtype=float,
        )
        self._force_thresholds = np.array(cfg.force_thresholds_upper, dtype=float)
        obs = self.observer
        self._K = np.array([obs.gain, obs.dt, obs.alpha, WRENCH_DAMPING])
        self._tanh_dq = np.empty(7)
        self._noise_draws = np.zeros(7)  # the torque sensors' standard normal draws
        self._X = np.zeros((4, 7))  # applied tau_d, velocity integral, dq_d, hold posture
        self._W = np.zeros((8, 7))  # this cycle's torques
        self._tau_d = self._X[ck.X_TAU_D]
        self._vel_integral = self._X[ck.X_VEL_INTEGRAL]
        self._dq_d = self._X[ck.X_DQ_D]
        self._hold_q = self._X[ck.X_HOLD_Q]
        self._xfrc_set = True
        self.reset(cfg.q0)

    # -- lifecycle ---------------------------------------------------------------
    def reset(self, q0: np.ndarray | None = None) -> RobotState:
        """Put the robot at rest at ``q0`` (held joints at their hold angle); sim time 0."""
        mujoco.mj_resetData(self.mj_model, self.mj_data)
        q = np.array(self.config.q0 if q0 is None else q0, dtype=float)
        for idx, angle in self.config.scene.hold_joints:
            q[idx] = angle
        self.mj_data.qpos[self._qpos] = q
        self.mj_data.qvel[:] = 0.0
        mujoco.mj_forward(self.mj_model, self.mj_data)
        if self.sensing is not None:
            q = self.sensing.reset(q)
        self._step_count = 0
        self.mode = RobotMode.IDLE
        self.current_errors: frozenset[str] = frozenset()
        self.last_motion_errors: frozenset[str] = frozenset()
        self._command: Command | None = None
        # fresh-command flags of the last HISTORY cycles, a ring indexed by the cycle count
        self._fresh_history = bytearray(HISTORY)
        self._fresh_count = 0  # sum of _fresh_history
        self._cycles_without_command = 0
        self._X[:] = 0.0
        self._hold_q[:] = q
        self._wrenches: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # body id -> (force, torque)
        dyn = self.model.compute(q, np.zeros(7), coriolis_matrix=True)
        self.observer.reset(dyn, np.zeros(7))
        self._dyn = dyn
        self._state = self._make_state(
            self.mj_data.qpos[self._qpos],
            self.mj_data.qvel[self._dof],
            np.zeros(7),
            np.zeros(7),
            np.zeros(6),
            quat_from_matrix(dyn.rotation),
            np.zeros(7),
            np.zeros(6),
            np.zeros(6),
            np.zeros(7),
            (),
        )
        return self._state

    @property
    def state(self) -> RobotState:
        return self._state

    @property
    def time_ns(self) -> int:
        return self._step_count * DT_NS

    # -- inputs ------------------------------------------------------------------
    def submit(self, interface: str, values: Any, stamp_ns: int | None = None) -> Command:
        """Validate and latch a command (ZOH until the next one). Raises :class:`CommandRejected`."""
        if interface not in ("torque", "velocity"):
            self.rejected_commands += 1
            raise CommandRejected(f"unknown interface {interface!r} (torque|velocity)")
        arr = np.array(values, dtype=float).reshape(-1)  # the plant's own copy
        if arr.shape != (7,):
            self.rejected_commands += 1
            raise CommandRejected(f"{interface} command needs 7 values, got {arr.size}")
        fault = ck.command_fault(arr, self.limits.dq_max, interface == "velocity")
        if fault == ck.NOT_FINITE:
            self.rejected_commands += 1
            raise CommandRejected(f"{interface} command contains NaN/inf: {arr.tolist()}")
        if fault == ck.ABOVE_DQ_MAX:
            self.rejected_commands += 1
            raise CommandRejected(
                f"velocity command exceeds dq_max {self.limits.dq_max.tolist()}: {arr.tolist()}"
            )
        stamp = self._step_count * DT_NS if stamp_ns is None else int(stamp_ns)
        cmd = Command(interface, arr, stamp)  # type: ignore[arg-type]
        if self._command is not None and self._command.interface != cmd.interface:
            self._vel_integral[:] = 0.0
        self._command = cmd
        return cmd

    def apply_wrench(self, body: str, force: Any, torque: Any = (0.0, 0.0, 0.0)) -> None:
        """Apply (until replaced) a wrench on ``body``.

        Force on the robot in the base frame; torque about the body frame origin, base frame.
        """
        bid = self._robot_body_ids.get(body)
        if bid is None:
            raise CommandRejected(f"unknown robot body {body!r}")
        f = np.asarray(force, dtype=float).reshape(-1)
        t = np.asarray(torque, dtype=float).reshape(-1)
        if f.shape != (3,) or t.shape != (3,):
            raise CommandRejected("applied wrench needs finite 3-vectors for force and torque")
        fv, tv = f.tolist(), t.tolist()
        if not all(map(math.isfinite, fv + tv)):
            raise CommandRejected("applied wrench needs finite 3-vectors for force and torque")
        # |f| and |t| as np.linalg.norm computes them (sqrt of the dot product)
        if math.sqrt(float(f @ f)) > 500.0 or math.sqrt(float(t @ t)) > 100.0:
            raise CommandRejected("applied wrench above 500 N / 100 Nm refused")
        if not any(fv) and not any(tv):
            self._wrenches.pop(bid, None)
        else:
            self._wrenches[bid] = (f, t)

    def clear_wrenches(self) -> None:
        self._wrenches.clear()

    def set_object_pose(self, name: str, position: Any, quaternion_xyzw: Any | None = None) -> None:
        """Move a ``movable`` scene object (mocap body)."""
        if name not in self.scene.mocap_ids:
            raise KeyError(f"{name!r} is not a movable scene object ({sorted(self.scene.mocap_ids)})")
        mid = self.scene.mocap_ids[name]
        self.mj_data.mocap_pos[mid] = np.asarray(position, dtype=float)
        if quaternion_xyzw is not None:
            x, y, z, w = np.asarray(quaternion_xyzw, dtype=float)
            self.mj_data.mocap_quat[mid] = [w, x, y, z]

    def error_recovery(self) -> tuple[bool, str]:
        """Clear latched errors (franka ``error_recovery``). Refused while still violating."""
        if self.mode != RobotMode.REFLEX:
            return True, "no error to recover from"
        q = self.mj_data.qpos[self._qpos]
        if np.any(q < self.limits.q_min - 1e-3) or np.any(q > self.limits.q_max + 1e-3):
            return False, "joint position outside limits; move the robot back first"
        self.current_errors = frozenset()
        self.mode = RobotMode.IDLE
        self._command = None
        self._tau_d[:] = 0.0
        self._cycles_without_command = 0
        return True, "errors cleared; robot idle"

    def set_user_stop(self, stopped: bool) -> None:
        if stopped:
            self.mode = RobotMode.USER_STOPPED
            self._hold_q[:] = self.mj_data.qpos[self._qpos]
        elif self.mode == RobotMode.USER_STOPPED:
            self.mode = RobotMode.IDLE
            self._command = None

    # -- the cycle ---------------------------------------------------------------
    def step(self, fresh: bool = True) -> RobotState:
        """Advance one 1 ms cycle. ``fresh``: a new command arrived for this cycle."""
        m, d, cfg = self.mj_model, self.mj_data, self.config
        q = d.qpos[self._qpos_at]  # read before mj_step only
        dq = d.qvel[self._dof_at]
        dyn = self._dyn  # model terms at (q, dq), computed at the end of the last step
        got = fresh and self._command is not None
        slot = self._step_count % HISTORY
        self._fresh_count += got - self._fresh_history[slot]
        self._fresh_history[slot] = got
        self._cycles_without_command = 0 if fresh else self._cycles_without_command + 1

        mode = self.mode
        if (mode == RobotMode.IDLE or mode == RobotMode.MOVE) and self._command is not None:
            self.mode = RobotMode.MOVE
            if cfg.realtime and self._cycles_without_command >= cfg.watchdog_cycles:
                self._trigger_reflex({COMMUNICATION_CONSTRAINTS_VIOLATION}, q)
        law, command = ck.BRAKE, _ZEROS7
        if self.mode == RobotMode.MOVE:
            assert self._command is not None
            law = ck.TORQUE if self._command.interface == "torque" else ck.VELOCITY
            command = self._command.values

        # steps 1-4: desired and motor torque, true friction, into MuJoCo's inputs
        W = self._W
        tanh_dq = self._tanh_dq
        np.tanh(np.divide(dq, cfg.friction.tanh_velocity, out=tanh_dq), out=tanh_dq)
        if self.sensing is not None:
            tau_prev = self._X[ck.X_TAU_D].copy()
        entries = ck.command_torques(
            law,
            command,
            q,
            dq,
            tanh_dq,
            dyn.M,
            dyn.coriolis,
            dyn.g,
            self._P,
            self._S,
            self._X,
            self.friction.state,
            W,
            d.qfrc_applied,
            m.dof_frictionloss,
            self._dof,
        )
        if entries:
            self.friction.redraw()
            stiction_magnitudes(dq, cfg.friction.stiction_velocity, self.friction.state[1], W[ck.W_STICTION])
            m.dof_frictionloss[self._dof] = W[ck.W_STICTION]
        if self.sensing is not None:
            self._sensing_actuation(tau_prev, W, d.qfrc_applied)
        wrenches = self._wrenches
        if self._xfrc_set:  # zero unless nothing was written since the last zeroing
            d.xfrc_applied[:] = 0.0
        for bid, (f, t) in wrenches.items():
            torque_com = t + cross3(d.xpos[bid] - d.xipos[bid], f)
            d.xfrc_applied[bid, :3] = f
            d.xfrc_applied[bid, 3:] = torque_com
        self._xfrc_set = bool(wrenches)
        mujoco.mj_step(m, d)
        self._step_count += 1

        # step 5: what the efc rows did during this step (contacts, dry friction, holds), sensor
        noise_std = cfg.torque_noise_std
        if noise_std > 0:
            self.rng.standard_normal(out=self._noise_draws)
        ck.sensed_torques(
            d.efc_J,
            d.efc_force,
            d.efc_type,
            d.efc_id,
            self._dof,
            self._dof_index,
            self._held_any,
            self._noise_draws,
            noise_std,
            W,
        )

        # steps 6-7: model terms at the new state, observer, wrench, reflexes, derived fields
        q_new = d.qpos[self._qpos_at].copy()
        dq_new = d.qvel[self._dof_at].copy()
        if self.sensing is not None:  # what the encoders and torque sensors read
            q_new, dq_new, W[ck.W_TAU_J] = self.sensing.measure(q_new, dq_new, W[ck.W_TAU_J].copy())
        self._dyn = dyn = self.model.compute(q_new, dq_new, coriolis_matrix=True)
        assert dyn.C is not None  # coriolis_matrix=True
        tau_applied, contacts = self._applied_and_contacts() if wrenches or d.ncon else (_ZEROS7, ())
        tau_J, tau_ext_hat, gt_tau_ext = np.empty(7), np.empty(7), np.empty(7)
        wrench_hat, gt_contact_wrench, quaternion = np.empty(6), np.empty(6), np.empty(4)
        bits = ck.observe(
            dyn.M,
            dyn.C,
            dyn.g,
            dyn.J,
            dyn.rotation,
            q_new,
            dq_new,
            self._K,
            self.observer.state,
            self._L,
            self._force_thresholds,
            tau_applied,
            W,
            tau_J,
            tau_ext_hat,
            wrench_hat,
            quaternion,
            gt_tau_ext,
            gt_contact_wrench,
        )
        if bits and (self.mode == RobotMode.MOVE or self.mode == RobotMode.IDLE):
            self._trigger_reflex({name for bit, name in _REFLEX_ERRORS if bits & bit}, q_new)
        self._state = self._make_state(
            q_new,
            dq_new,
            tau_J,
            tau_ext_hat,
            wrench_hat,
            quaternion,
            gt_tau_ext,
            self._applied_wrench() if wrenches else np.zeros(6),
            gt_contact_wrench,
            W[ck.W_FRICTION].copy(),
            contacts,
        )
        return self._state

    # -- internals -----------------------------------------------------------------
    def _sensing_actuation(self, tau_prev: np.ndarray, W: np.ndarray, qfrc_applied: np.ndarray) -> None:
        """The sensing layer's actuation timing and friction drift on this cycle's torques.

        The applied ``tau_d`` becomes the layer's (a late packet holds ``tau_prev``, a delayed one
        lands between the two), and the true smooth friction gains the drift's excess; both
        shift ``tau_c`` / the smooth-friction row and MuJoCo's ``qfrc_applied`` by the same amount.
        """
        assert self.sensing is not None
        X = self._X
        tau_new = X[ck.X_TAU_D].copy()
        shift = self.sensing.actuate(tau_new, tau_prev) - tau_new
        if self._held_any:
            shift[self._held] = 0.0
        X[ck.X_TAU_D] += shift
        W[ck.W_TAU_C] += shift
        excess = self.sensing.friction_excess(W[ck.W_SMOOTH])
        if excess is not None:
            W[ck.W_SMOOTH] += excess
            shift = shift + excess
        qfrc_applied[self._dof] += shift

    def _trigger_reflex(self, errors: set[str], q: np.ndarray) -> None:
        self.mode = RobotMode.REFLEX
        self.current_errors = frozenset(errors)
        self.last_motion_errors = frozenset(errors)
        self._hold_q[:] = np.clip(q, self.limits.q_min, self.limits.q_max)
        self._command = None

    def _applied_and_contacts(self) -> tuple[np.ndarray, tuple[tuple[str, str], ...]]:
        """Joint torque of the applied wrenches [Nm] and the robot-environment contact pairs."""
        m, d = self.mj_model, self.mj_data
        tau = _ZEROS7
        if self._wrenches:
            tau = np.zeros(7)
            jp = np.zeros((3, m.nv))
            jr = np.zeros((3, m.nv))
            for bid, (f, t) in self._wrenches.items():
                mujoco.mj_jacBody(m, d, jp, jr, bid)
                tau += jp[:, self._dof].T @ f + jr[:, self._dof].T @ t
        if not d.ncon:
            return tau, ()
        geom1, geom2 = d.contact.geom1, d.contact.geom2
        body1, body2 = self._geom_body[geom1], self._geom_body[geom2]
        robot1, robot2 = self._is_robot_body[body1], self._is_robot_body[body2]
        pairs = set()
        for i in np.flatnonzero(robot1 != robot2):  # robot-environment contacts only
            robot_b, env_g = (body1[i], geom2[i]) if robot1[i] else (body2[i], geom1[i])
            pairs.add((self._body_names[robot_b], self._geom_names[env_g]))
        return tau, tuple(sorted(pairs))

    def _applied_wrench(self) -> np.ndarray:
        """The applied wrenches about the EE origin [N; Nm], base frame (ground truth)."""
        applied = np.zeros(6)
        p_ee = self._dyn.position
        d = self.mj_data
        for bid, (f, t) in self._wrenches.items():
            applied[:3] += f
            applied[3:] += t + cross3(d.xpos[bid] - p_ee, f)
        return applied

    def _make_state(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        tau_J: np.ndarray,
        tau_ext_hat: np.ndarray,
        wrench_hat: np.ndarray,
        ee_quaternion: np.ndarray,
        gt_tau_ext: np.ndarray,
        gt_applied_wrench: np.ndarray,
        gt_contact_wrench: np.ndarray,
        gt_friction: np.ndarray,
        contacts: tuple[tuple[str, str], ...],
    ) -> RobotState:
        """The state after a cycle from its fields (fresh arrays, taken over) and the plant's
        bookkeeping (time, applied commands, mode, errors, command success rate)."""
        cycles = self._step_count
        return RobotState(
            time_ns=cycles * DT_NS,
            q=q,
            dq=dq,
            tau_J=tau_J,
            tau_J_d=self._tau_d.copy(),
            dq_d=self._dq_d.copy(),
            tau_ext_hat_filtered=tau_ext_hat,
            wrench_ext_hat=wrench_hat,
            ee_position=self._dyn.position,
            ee_quaternion=ee_quaternion,
            robot_mode=self.mode,
            current_errors=self.current_errors,
            last_motion_errors=self.last_motion_errors,
            control_command_success_rate=self._fresh_count / min(cycles, HISTORY) if cycles else 0.0,
            gt_tau_ext=gt_tau_ext,
            gt_applied_wrench=gt_applied_wrench,
            gt_contact_wrench=gt_contact_wrench,
            gt_friction=gt_friction,
            gt_contact_bodies=contacts,
        )


def plant_from_payload(config: PlantConfig) -> Payload | None:
    """The plant's payload as a :class:`Payload` (for a controller that is told about it)."""
    if config.scene.payload_mass <= 0:
        return None
    return Payload(config.scene.payload_mass, config.scene.payload_com)
