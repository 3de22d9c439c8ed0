"""Simulated human operators for pHRI experiments (no rclpy).

A person holds one robot link at one point and guides it: a hand target moving by minimum
jerk toward an intent, coupled to the grip point through an arm impedance, with reaction
delay, 8-12 Hz physiological tremor and grip onset/release ramps. Populations of operators
(experienced ... inexperienced) are YAML profiles (``config/operators/profiles.yaml``); every
draw comes from the ``numpy.random.Generator`` you pass, so runs are reproducible.

Use (offline, with :class:`pandahrc.plant.simulated_panda.SimulatedPanda`)::

    from pandahrc.operator import HumanOperator, body_pose, grip_point, load_profiles

    profile = load_profiles()["operator_3"]
    rng = np.random.default_rng(seed)
    point = grip_point(plant.mj_model, "panda_link5", rng)        # or any point in the body frame
    op = HumanOperator(profile, rng, body="panda_link5", point_in_body=point)
    t_onset = op.engage(t, intent_position=[0.45, 0.1, 0.35])     # world target of the grip point
    ...
    pose = body_pose(model, state.q, state.dq, op.body)           # pinocchio, per sample
    force, torque = op.wrench(t, state, pose)                     # on the robot; torque about body origin
    plant.apply_wrench(op.body, force, torque)
    ...
    op.release(t)                                                 # ramps down after a reaction delay

``op.grip_onset`` is the ground-truth start of the cooperation, ``op.engaged_at(t)`` whether
the hand acts, ``op.last`` the last :class:`OperatorWrench` (grip level, hand target, point).
The ``human_operator`` node (:mod:`pandahrc.nodes.human_operator`) wraps the same class and
publishes ``/hardware/applied_wrench`` answering each joint state (lockstep-ready).
"""

from pandahrc.operator.body_pose import BodyPose, body_pose
from pandahrc.operator.grip_point import grip_point
from pandahrc.operator.human_operator import HumanOperator, OperatorWrench
from pandahrc.operator.minimum_jerk import minimum_jerk
from pandahrc.operator.profile import ArmDraw, OperatorProfile, ProfileError, Span, load_profiles
from pandahrc.operator.tremor import Tremor

__all__ = [
    "ArmDraw",
    "BodyPose",
    "HumanOperator",
    "OperatorProfile",
    "OperatorWrench",
    "ProfileError",
    "Span",
    "Tremor",
    "body_pose",
    "grip_point",
    "load_profiles",
    "minimum_jerk",
]
