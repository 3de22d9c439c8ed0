"""A simulated person guiding the robot by one hand on one link.

Model of one engagement (all draws from the profile with the operator's seeded generator):

- decision at ``t_e`` (:meth:`HumanOperator.engage`); the hand acts after the reaction delay,
  ``t_g = t_e + tau_r`` (the cooperation's ground-truth onset, :attr:`HumanOperator.grip_onset`);
- the hand target is ``x_h(t) = x_c(t) + d(t)``:

  * ``d(t)``: minimum jerk from 0 to the executed push ``R_err d*`` in ``T`` s (``R_err``: a
    direction error, rotation about a random axis perpendicular to the push); with an overshoot
    ``o`` it first goes to ``(1 + o) R_err d*`` and corrects back in ``T/2``;
  * ``x_c(t)``, the carrier: with ``engage(t, displacement=d*)`` the hand follows the moving
    grip point with the tracking lag, ``x_c(t) = x_p(t - tau_l)`` (a person guiding a robot
    that is executing its own trajectory, wanting it ``d*`` away from where it would go); with
    ``engage(t, intent_position=x*)`` the carrier is the grip point at ``t_g`` and
    ``d* = x* - x_p(t_g)`` (a person moving the point to a place); with
    ``engage(t, displacement=d*, nominal=f)`` the carrier is the robot's nominal path,
    ``x_c(t) = f(t - tau_l)`` (a person who knows where the robot is meant to go and holds it
    ``d*`` away from there, so the force grows with the displacement through the robot's
    impedance: Paper VI Sec. 6.4);

- the hand is coupled to the grip point through the arm impedance, scaled by the grip level
  ``c(t)`` (raised-cosine ramps: 0 -> 1 in ``T_on`` from ``t_g``; to 0 in ``T_off`` from the
  release decision plus a reaction delay), plus the grasp transient (the hand closing on the
  link with momentum ``J_g`` along the push, a 30 ms half-sine ``(pi J_g / 2 T_g) sin(pi s / T_g)``)
  and the 8-12 Hz physiological tremor ``x_tr`` (:mod:`pandahrc.operator.tremor`):

      F = c(t) [ K_a (x_h + x_tr - x_p) + D_a (v_h + v_tr - v_p) ] + F_grasp(t),   |F| <= force_max

- the wrench handed to the plant: force ``F`` on the robot (base frame) and the torque about the
  body origin ``(x_p - o_body) x F`` (what :meth:`SimulatedPanda.apply_wrench` and the hardware
  node's ``/hardware/applied_wrench`` expect).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from pandahrc.geometry.vectors import cross3
from pandahrc.operator.body_pose import BodyPose
from pandahrc.operator.minimum_jerk import minimum_jerk
from pandahrc.operator.profile import ArmDraw, OperatorProfile
from pandahrc.operator.tremor import Tremor

GRASP_DURATION = 0.03  # s, T_g: length of the grasp contact transient


def _ramp(s: float) -> float:
    """Raised cosine 0 -> 1 on ``s`` in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * s)


def _rotate(vector: np.ndarray, angle: float, rng: np.random.Generator) -> np.ndarray:
    """``vector`` turned by ``angle`` about a random axis perpendicular to it (Rodrigues)."""
    n = float(np.linalg.norm(vector))
    if n == 0.0 or angle == 0.0:
        return vector.copy()
    u = vector / n
    a = rng.normal(size=3)
    a -= (a @ u) * u
    if np.linalg.norm(a) < 1e-9:
        a = cross3(u, (1.0, 0.0, 0.0)) if abs(u[0]) < 0.9 else cross3(u, (0.0, 1.0, 0.0))
    a /= np.linalg.norm(a)
    return n * (np.cos(angle) * u + np.sin(angle) * cross3(a, u))


class OperatorWrench(NamedTuple):
    """What the operator exerts this sample."""

    force: np.ndarray  # (3,) F on the robot, base frame [N]
    torque: np.ndarray  # (3,) (x_p - o_body) x F, about the body origin, base frame [Nm]
    grip: float  # c(t) in [0, 1]
    hand_target: np.ndarray  # (3,) x_h + x_tr [m]
    point: np.ndarray  # (3,) x_p, grip point [m]


class HumanOperator:
    """One hand on one link: :meth:`engage`, :meth:`release`, :meth:`wrench`."""

    def __init__(
        self,
        profile: OperatorProfile,
        rng: np.random.Generator,
        body: str,
        point_in_body: Any = (0.0, 0.0, 0.0),
    ) -> None:
        self.profile = profile
        self.rng = rng
        self.body = body
        self.point_in_body = np.asarray(point_in_body, dtype=float).reshape(3)
        self.draw: ArmDraw | None = None
        self.grip_onset: float | None = None  # t_g: the hand starts acting [s]
        self.release_onset: float | None = None  # the release ramp starts [s]
        self.release_end: float | None = None  # grip back at zero [s]
        self._push: np.ndarray | None = None  # d*, or None with an intent position
        self._target: np.ndarray | None = None  # x*, with an intent position
        self._tracking = True
        self._carrier: np.ndarray | None = None  # fixed carrier (intent-position mode)
        self._nominal: Callable[[float], tuple[np.ndarray, np.ndarray]] | None = None
        self._segments: list[tuple[float, np.ndarray, np.ndarray, float]] = []
        self._grasp_dir = np.zeros(3)
        self._trail: deque[tuple[float, np.ndarray, np.ndarray]] = deque()
        self._tremor: Tremor | None = None
        self._grip_at_release = 1.0
        self.last = OperatorWrench(np.zeros(3), np.zeros(3), 0.0, np.zeros(3), np.zeros(3))

    # -- decisions -------------------------------------------------------------------------
    def engage(
        self,
        t: float,
        intent_position: Any = None,
        *,
        displacement: Any = None,
        nominal: Callable[[float], tuple[np.ndarray, np.ndarray]] | None = None,
    ) -> float:
        """Decide at ``t`` [s] to grab and guide; returns ``t_g``, when the hand starts acting.

        Give either ``intent_position`` (world, m: move the grip point there) or ``displacement``
        (world, m: move the grip point that far from where the robot would otherwise be, the hand
        following the moving point). With ``displacement``, ``nominal(t) -> (x, v)`` (world, m and
        m/s) is where the grip point is meant to be without the person; the hand then follows it
        (lagged by the tracking lag) instead of the grip point. Engaging again while engaged
        re-targets the hand.
        """
        if (intent_position is None) == (displacement is None):
            raise ValueError("engage needs exactly one of intent_position or displacement")
        if nominal is not None and displacement is None:
            raise ValueError("nominal is only used with displacement")
        goal = np.asarray(intent_position if displacement is None else displacement, dtype=float).reshape(3)
        if not np.all(np.isfinite(goal)):
            raise ValueError("intent must be finite")
        draw = self.profile.draw(self.rng)
        start = t + draw.reaction_delay
        retarget = self.engaged_at(t) and self.draw is not None and bool(self._segments)
        self._tracking = displacement is not None
        self._nominal = nominal
        self._push = goal if self._tracking else None
        self._target = None if self._tracking else goal
        if retarget:
            offset = self._offset(start)[0]
            self._segments = []
            self._plan(start, offset, draw)
            return start
        self.draw = draw
        self.grip_onset = start
        self.release_onset = None
        self.release_end = None
        self._segments = []
        self._carrier = None
        self._trail.clear()
        self._tremor = Tremor(draw.tremor_rms, self.rng, self.profile.tremor_band)
        return start

    def release(self, t: float) -> float | None:
        """Decide at ``t`` to let go; returns when the grip reaches zero (None if not engaged)."""
        if self.draw is None or self.grip_onset is None or self.release_onset is not None:
            return None
        delay = self.profile.reaction_delay.draw(self.rng)
        self.release_onset = max(t + delay, self.grip_onset)
        self._grip_at_release = self._grip(self.release_onset)
        self.release_end = self.release_onset + self.draw.release_time
        return self.release_end

    # -- state -----------------------------------------------------------------------------
    def engaged_at(self, t: float) -> bool:
        """The hand is acting on the robot at ``t`` (grip onset reached, release not finished)."""
        if self.grip_onset is None or t < self.grip_onset:
            return False
        return self.release_end is None or t < self.release_end

    def _grip(self, t: float) -> float:
        assert self.draw is not None and self.grip_onset is not None
        if t < self.grip_onset:
            return 0.0
        on = self.draw.onset_time
        level = 1.0 if on <= 0.0 else _ramp((t - self.grip_onset) / on)
        if self.release_onset is not None and t >= self.release_onset:
            off = self.draw.release_time
            fall = 1.0 if off <= 0.0 else _ramp((t - self.release_onset) / off)
            level = self._grip_at_release * (1.0 - fall)
        return float(level)

    def _plan(self, t0: float, origin: np.ndarray, draw: ArmDraw) -> None:
        """Minimum-jerk offset segments from ``origin`` to the executed push."""
        push = self._push if self._push is not None else self._target - self._carrier  # type: ignore[operator]
        executed = _rotate(np.asarray(push, dtype=float), draw.direction_error, self.rng)
        T = draw.move_duration
        if draw.overshoot > 0.0:
            over = (1.0 + draw.overshoot) * executed
            self._segments = [(t0, origin, over, T), (t0 + T, over, executed, 0.5 * T)]
        else:
            self._segments = [(t0, origin, executed, T)]
        n = float(np.linalg.norm(executed - origin))
        if not self._grasp_dir.any():
            self._grasp_dir = (executed - origin) / n if n > 0 else np.zeros(3)

    def _offset(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        seg = self._segments[0]
        for s in self._segments:
            if t >= s[0]:
                seg = s
        t0, a, b, T = seg
        return minimum_jerk(a, b, T, t - t0)

    def _carrier_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        if not self._tracking:
            assert self._carrier is not None
            return self._carrier, np.zeros(3)
        assert self.draw is not None
        when = t - self.draw.tracking_lag
        if self._nominal is not None:
            x, v = self._nominal(when)
            return np.asarray(x, dtype=float), np.asarray(v, dtype=float)
        while len(self._trail) > 1 and self._trail[1][0] <= when:
            self._trail.popleft()
        _, x, v = self._trail[0]
        return x, v

    # -- the wrench --------------------------------------------------------------------------
    def wrench(self, t: float, robot_state: Any, body_pose: BodyPose) -> tuple[np.ndarray, np.ndarray]:
        """Force on the robot [N] and torque about the body origin [Nm], base frame, at ``t`` [s].

        ``body_pose`` is the pose/velocity of :attr:`body` (:func:`pandahrc.operator.body_pose.body_pose`);
        ``robot_state`` is accepted for models that need more of the robot (this one does not; may be None).
        Call once per sample with increasing ``t``.
        """
        del robot_state
        x_p, v_p = body_pose.point(self.point_in_body)
        if not self.engaged_at(t):
            self.last = OperatorWrench(np.zeros(3), np.zeros(3), 0.0, x_p, x_p)
            return self.last.force, self.last.torque
        assert self.draw is not None and self._tremor is not None and self.grip_onset is not None
        self._trail.append((t, x_p.copy(), v_p.copy()))
        if not self._segments:
            self._carrier = x_p.copy()
            self._grasp_dir = np.zeros(3)
            self._plan(self.grip_onset, np.zeros(3), self.draw)
        x_c, v_c = self._carrier_at(t)
        d, dd = self._offset(t)
        x_t, v_t = self._tremor.displacement(t)
        grip = self._grip(t)
        a = self.draw
        x_h, v_h = x_c + d + x_t, v_c + dd + v_t
        force = grip * (a.stiffness * (x_h - x_p) + a.damping * (v_h - v_p))
        s = t - self.grip_onset
        if 0.0 <= s < GRASP_DURATION and a.grasp_impulse > 0.0:
            peak = 0.5 * np.pi * a.grasp_impulse / GRASP_DURATION
            force = force + peak * np.sin(np.pi * s / GRASP_DURATION) * self._grasp_dir
        norm = float(np.linalg.norm(force))
        if norm > self.profile.force_max:
            force *= self.profile.force_max / norm
        torque = cross3(x_p - body_pose.position, force)
        self.last = OperatorWrench(force, torque, grip, x_h, x_p)
        return force, torque
