"""``mpvi_controller``: model predictive variable impedance (Paper VI) as a torque controller node.

Subscribes ``/joint_states`` and answers every state with a torque command stamped like it
(lockstep-ready; a resent state gets the same answer): ``tau = J^T F + null-space posture + C dq``
with ``F`` the reference impedance force plus the MPVI correction, computed by
:class:`pandahrc.stages.mpvi_controller.MpviStage` (:class:`pandahrc.mpvi.MpviController`; with
``mode = one_step`` the 1-step SCBF baseline of Paper IV in the same shell).

Inputs:

- ``/franka_robot_state_broadcaster/external_wrench_in_base_frame`` (WrenchStamped, libfranka sign:
  flipped once with :func:`pandahrc.ros.conventions.libfranka_sign` to the force ON the robot);
- ``~/equilibrium_pose`` (PoseStamped): a fixed reference; ``~/reference_trajectory``
  (nav_msgs/Path): the time-indexed reference ``rho_d(t)``, linear between pose stamps (sim time),
  orientation of the latest pose; a new message replaces the previous reference;
- ``~/obstacles`` (Float64MultiArray ``[x, y, z, radius] * n``, base frame): replaces the
  ``obstacles`` parameter's spheres (a tracked head moves); a different count rebuilds the QP.

Outputs (per state): the torque command on ``/hardware/torque_command``; ``~/status``
(Float64MultiArray, labels in ``layout.dim[0].label``, see :data:`STATUS_LABELS`);
``~/predicted_external_force``
(Float64MultiArray, ``h_p x 3``: ``F_hat(t + j T_s | t)``, j = 0..h_p-1 [N]).

Protected geometry (``protected_geometry``, :mod:`pandahrc.mpvi.protection`): ``tcp`` is Paper VI's
EE point; ``hand`` the capsules of link 7, the hand and both fingers (beyond the paper: an obstacle
beside the palm, a finger or the wrist is not seen by the EE barrier), ``R_i = r_i + r_o +
protection_clearance``, and ``h`` on ``~/status`` is the minimum over those.

Parameters: :data:`PARAMETERS`, all reconfigurable at run time; a set is refused with the
reasons of :meth:`pandahrc.mpvi.MpviParameters.validate` (horizon < 1, negative weights,
``D_s <= 0``, unknown predictor...). A change of horizon (or of anything else that changes the QP's
dimensions, or of ``solver``: proxsuite, the default, or daqp) builds the new QP in the parameter
callback and swaps it in; the 1 kHz state callback never creates a solver (it sets up proxsuite's
``init`` or daqp's ``setup`` on the first active step).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nav_msgs.msg import Path
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from pandahrc.mpvi.controller import MpviController
from pandahrc.mpvi.parameters import LINEARIZATIONS, PREDICTORS, PROTECTED_GEOMETRIES
from pandahrc.nodes.step_times import StepTimes
from pandahrc.ros import topics
from pandahrc.ros.codecs import (
    Float64MultiArrayCodec,
    JointStateCodec,
    JointStateSample,
    PoseSample,
    PoseStampedCodec,
    WrenchSample,
    WrenchStampedCodec,
    pose_sample,
)
from pandahrc.ros.conventions import (
    BASE_FRAME,
    MessageRejected,
    joint_vector,
    libfranka_sign,
    pose_vectors,
    wrench_vector,
)
from pandahrc.ros.parameters import (
    Check,
    ParameterSpec,
    declare_parameters,
    finite_in,
    integer_in,
    one_of,
    stated,
)
from pandahrc.ros.transport import STATE_QOS, TRANSPORT_PARAMETER, Outlet, subscribe
from pandahrc.safety.qp_solver import QP_SOLVERS
from pandahrc.stages.mpvi_controller import (
    MAX_OBSTACLES,
    MpviCommand,
    MpviInput,
    MpviStage,
    obstacle_array_reason,
)

STATUS_LABELS = (
    "F_x,F_y,F_z,F_ref_x,F_ref_y,F_ref_z,dF_x,dF_y,dF_z,h,F_hat_end_x,F_hat_end_y,F_hat_end_z,"
    "qp_status,solve_time,step_time,iterations,fallbacks"
)
"""``~/status``: commanded force F [N], reference impedance force F_ref [N], correction F - F_ref [N],
h (Eq. 25) [m], predicted external force at the last horizon step [N], QP status
(:class:`pandahrc.mpvi.QpStatus`), proxsuite solve time [s], whole step time [s], iterations, fallbacks."""


def _magnitude(hi: float) -> Check:
    """A finite number in ``[-hi, hi]``; the sign and open bounds are :meth:`MpviParameters.validate`'s."""
    return finite_in(-hi, hi)


def _obstacle_array_reason(v: Any) -> str | None:
    return obstacle_array_reason(list(v))


_obstacle_array = stated(
    _obstacle_array_reason,
    f"[x, y, z, radius] per obstacle, at most {MAX_OBSTACLES} obstacles, finite values in [-10, 10] m",
)


PARAMETERS = (
    ParameterSpec(
        "mode", "mpvi", "mpvi (Paper VI) or one_step (the Paper IV baseline)", one_of("mpvi", "one_step")
    ),
    ParameterSpec(
        "horizon",
        10,
        "h_p = h_c prediction steps (rebuilds the QP)",
        integer_in(1, 200, "the QP grows with the horizon"),
    ),
    ParameterSpec("step", 0.1, "T_s prediction step [s]", _magnitude(1.0)),
    ParameterSpec("q_position", 1.0, "Q weight on the position error [1/m^2]", _magnitude(1e6)),
    ParameterSpec("q_velocity", 1.0, "Q weight on the velocity error [s^2/m^2]", _magnitude(1e6)),
    ParameterSpec("r_input", 0.1, "R weight on the input deviation [1/N^2]", _magnitude(1e6)),
    ParameterSpec("gamma", 5.0, "gamma of Eq. 28 [1/s]", _magnitude(10000.0)),
    ParameterSpec("safety_distance", 0.05, "D_s from the obstacle surface [m]", _magnitude(1.0)),
    ParameterSpec("obstacles", [], "spheres [x, y, z, radius] * n, base frame [m]", _obstacle_array),
    ParameterSpec(
        "protected_geometry",
        "tcp",
        "tcp (Paper VI's EE point, R = radius + safety_distance) | hand (link 7, hand and finger "
        "capsules, one sphere row block per obstacle each, R_i = r_i + radius + protection_clearance; "
        "rebuilds the QP)",
        one_of(*PROTECTED_GEOMETRIES),
    ),
    ParameterSpec(
        "protection_clearance",
        0.0,
        "protected_geometry hand: surface distance kept to every obstacle [m] in [0, 1]",
        finite_in(0.0, 1.0),
    ),
    ParameterSpec("predictor", "linear", f"human-force model {list(PREDICTORS)}", one_of(*PREDICTORS)),
    ParameterSpec("slope_samples", 10, "N_r of Eq. 77", integer_in(2, 1000)),
    ParameterSpec(
        "slope_sample_period", 0.01, "spacing (block mean) of the N_r samples [s]", _magnitude(1.0)
    ),
    ParameterSpec(
        "linearization",
        "reference",
        f"barrier linearization ray {list(LINEARIZATIONS)}",
        one_of(*LINEARIZATIONS),
    ),
    ParameterSpec(
        "max_correction", 0.0, "bound per modal force-correction component [N]; 0 = none", _magnitude(10000.0)
    ),
    ParameterSpec("instant_constraint", True, "current-state barrier row (see pandahrc.mpvi.problem)"),
    ParameterSpec("instant_gain", 100.0, "gamma_0 of the current-state row [1/s]", _magnitude(10000.0)),
    ParameterSpec("instant_margin", 0.001, "margin of the current-state row [m]", _magnitude(1.0)),
    ParameterSpec(
        "model_tolerance",
        1e-3,
        "relative change of W (max norm) that re-evaluates the LPV model",
        _magnitude(1.0),
    ),
    ParameterSpec("translational_stiffness", 150.0, "K_t [N/m]", _magnitude(5000.0)),
    ParameterSpec("rotational_stiffness", 10.0, "K_r [Nm/rad]", _magnitude(300.0)),
    ParameterSpec("translational_damping", 0.0, "D_t [Ns/m]; 0 = 2 sqrt(K_t)", _magnitude(1000.0)),
    ParameterSpec("rotational_damping", 0.0, "D_r [Nms/rad]; 0 = 2 sqrt(K_r)", _magnitude(100.0)),
    ParameterSpec("nullspace_stiffness", 0.5, "k_n [Nm/rad]", _magnitude(100.0)),
    ParameterSpec("delta_tau_max", 1.0, "torque change limit per 1 ms cycle [Nm]", finite_in(1e-6, 10.0)),
    ParameterSpec(
        "baseline_braking_acceleration", 10.0, "a_br of Paper IV Eq. 31 [m/s^2]", _magnitude(1000.0)
    ),
    ParameterSpec("baseline_exponent", 1, "Z of Paper IV kappa = gamma h^Z (odd)", integer_in(1, 99)),
    ParameterSpec(
        "baseline_realization",
        "compliance",
        "1-step force: compliance (Paper IV Eqs. 48-51, clipped to K' >= f K, dD >= 0) or force",
        one_of("compliance", "force"),
    ),
    ParameterSpec(
        "baseline_max_gain_factor", 10.0, "compliance realization: K' <= f K, D' <= f D", _magnitude(100.0)
    ),
    ParameterSpec(
        "baseline_min_stiffness_fraction", 0.05, "compliance realization: K' >= f K", _magnitude(1.0)
    ),
    ParameterSpec(
        "reference_velocity_feedforward",
        False,
        "damping on rho_d_dot - rho_dot (true) or on rho_dot as Paper VI Eq. 7 (false)",
    ),
    ParameterSpec(
        "solver",
        "proxsuite",
        "QP solver of Eq. 44: proxsuite (the default) | daqp (dual active set); a change builds a new "
        "QP (cold)",
        one_of(*QP_SOLVERS),
    ),
    TRANSPORT_PARAMETER,
)


class MpviControllerNode(Node):
    """Subscribe, :meth:`MpviStage.step`, publish; parameters and targets go to the stage."""

    def __init__(self, name: str = "mpvi_controller", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._values = declare_parameters(self, PARAMETERS, self._apply)
        self.stage = MpviStage(self._values)  # ValueError at start-up: refused
        self._force = np.zeros(3)
        self._last: MpviCommand | None = None  # the last answer (a resent state gets it again)
        self.step_times = StepTimes()
        self.refused_messages = 0

        fast = self._values["transport"] == "fast"
        self.pub = Outlet(self, JointStateCodec(0, 0, 7), topics.TORQUE_COMMAND, STATE_QOS, fast)
        status = Float64MultiArrayCodec(18, ((STATUS_LABELS, 18, 18),))
        self.pub_status = Outlet(self, status, "~/status", STATE_QOS, fast)
        self.pub_prediction = Outlet(
            self, _prediction_codec(self.law.params.horizon), "~/predicted_external_force", STATE_QOS, fast
        )
        subscribe(
            self,
            JointStateCodec(7, 7, 7),
            topics.JOINT_STATES,
            self._on_state,
            STATE_QOS,
            fast,
            lambda reason: self._refuse("joint state", MessageRejected(reason)),
        )
        subscribe(
            self,
            WrenchStampedCodec(BASE_FRAME),
            topics.EXTERNAL_WRENCH,
            self._on_wrench,
            STATE_QOS,
            fast,
            lambda reason: self._refuse("external wrench", MessageRejected(reason)),
        )
        subscribe(
            self,
            PoseStampedCodec(BASE_FRAME),
            "~/equilibrium_pose",
            self._on_equilibrium,
            20,
            fast,
            lambda reason: self._refuse("equilibrium pose", MessageRejected(reason)),
        )
        self.create_subscription(Path, "~/reference_trajectory", self._on_reference, 5)
        self.create_subscription(Float64MultiArray, "~/obstacles", self._on_obstacles, 20)

    @property
    def law(self) -> MpviController:
        """The stage's control law (MPVI or the 1-step baseline)."""
        return self.stage.law

    # -- parameters (outside the 1 kHz path) ------------------------------------------------
    def _apply(self, changed: dict[str, Any]) -> None:
        if hasattr(self, "stage"):
            self.stage.configure(changed)  # raises ValueError with the reasons; nothing changes then
            horizon = self.law.params.horizon
            if getattr(self.pub_prediction.codec, "length", None) != 3 * horizon:
                self.pub_prediction.set_codec(_prediction_codec(horizon))
        self._values = {**self._values, **changed}

    # -- inputs -----------------------------------------------------------------------------
    def _refuse(self, what: str, exc: Exception) -> None:
        self.refused_messages += 1
        self.get_logger().warning(f"{what} refused: {exc}", throttle_duration_sec=1.0)

    def _on_wrench(self, msg: WrenchSample) -> None:
        try:
            self._force = libfranka_sign(wrench_vector(msg)[:3])  # force ON the robot
        except MessageRejected as exc:
            self._refuse("external wrench", exc)

    def _on_equilibrium(self, msg: PoseSample) -> None:
        try:
            self.stage.set_equilibrium(*pose_vectors(msg))
        except MessageRejected as exc:
            self._refuse("equilibrium pose", exc)

    def _on_reference(self, msg: Path) -> None:
        try:
            if not msg.poses:
                raise MessageRejected("empty path")
            times, positions, orientations = [], [], []
            for ps in msg.poses:
                sample = pose_sample(ps)
                p, q = pose_vectors(sample)
                times.append(sample.stamp_ns)
                positions.append(p)
                orientations.append(q)
            self.stage.set_reference(times, positions, orientations)
        except (MessageRejected, ValueError) as exc:
            self._refuse("reference trajectory", exc)

    def _on_obstacles(self, msg: Float64MultiArray) -> None:
        try:
            self.stage.set_obstacles(list(msg.data))
        except ValueError as exc:
            self._refuse("obstacles", exc)

    # -- the cycle ------------------------------------------------------------------------------
    def _on_state(self, msg: JointStateSample) -> None:
        try:
            q = joint_vector(msg, "position")
            dq = joint_vector(msg, "velocity")
        except MessageRejected as exc:
            self._refuse("joint state", exc)
            return
        if self._last is not None and msg.stamp_ns == self._last.stamp_ns:
            self.pub.publish(self._last.stamp_ns, effort=self._last.tau)  # a lockstep resend: same answer
            return
        out = self._last = self.stage.step(MpviInput(msg.stamp_ns, q, dq, self._force))
        self.pub.publish(out.stamp_ns, effort=out.tau)
        self.pub_status.publish(out.status())
        self.pub_prediction.publish(out.law.predicted_force.reshape(-1))
        self.step_times.append(out.law.step_time)


def _prediction_codec(horizon: int) -> Float64MultiArrayCodec:
    """``~/predicted_external_force``: the horizon's predicted force, ``horizon x 3`` row-major [N]."""
    dims = (("horizon_step", horizon, 3 * horizon), ("F_x,F_y,F_z", 3, 3))
    return Float64MultiArrayCodec(3 * horizon, dims)


def main(args: list[str] | None = None) -> None:
    from pandahrc.nodes.composition import run_single

    run_single(MpviControllerNode, args)
