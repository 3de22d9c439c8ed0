"""Velocity commands kept inside the Panda's velocity, acceleration and jerk limits (Paper I Sec. 2.2).

Paper I shrinks the MPC's bounds by the null-space share so that ``dq_ref = dq_MPC + dq_NS``
(Eq. 19) "never exceeds the joint limits". Eq. 18 itself is not checked against anything: it
starts at its steepest slope (an acceleration step from 0 to ``alpha 2 pi / T |n_i|`` in one
cycle), and a velocity budget that clips it at the peaks steps the acceleration back to 0. The
Panda's joint-trajectory requirements (Franka docs ``control_parameters.rst``) bound the
*command's* velocity, acceleration and jerk, and ask for ``ddq_c = 0`` at the start. Two layers
here keep the command inside those limits, scaled down by :class:`CommandLimits`:

- :class:`NullSpaceScaleLimiter` shapes the scalar ``s`` of ``dq_NS = n s`` (Eq. 18's
  ``alpha sin(2 pi t / T)``) so that, on every joint, ``dq_MPC + n s`` respects the velocity
  limit (with a braking margin), the acceleration limit minus the MPC's share (the MPC command's
  own rate this cycle, plus the turning of ``n``), and the jerk limit. One scalar for all joints:
  the motion stays in the null space (Eq. 17) when it is slowed down.
- :class:`JointRateLimiter` is the last per-joint guard on the whole command (like libfranka's
  ``limitRate``), for what a scalar cannot absorb: the steps of a held unit vector re-sampled
  every k ms, and MPC plan hand-overs.

Both follow their target with the same discrete law: feed-forward of the target's rate plus a
time-optimal catch-up ``phi(e)`` (:func:`braking_rate`) that can always be braked with half the
jerk budget, clipped into the feasible rates in priority order (hard velocity, acceleration,
velocity braking curve, jerk). When the target is feasible the output equals it exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pandahrc.model.limits import PANDA_LIMITS, JointLimits

DT = 1e-3  # robot cycle [s]
_EPS_N = 1e-9  # |n_i| below this: the joint does not constrain the null-space scale


def braking_rate(distance: np.ndarray | float, jerk: np.ndarray | float, dt: float = DT) -> np.ndarray:
    """Signed rate ``r`` with ``r dt + r |r| / (2 J) = d``: the fastest rate from which ``d`` can be
    covered in the next cycle and the rate then braked to zero with jerk ``J``.

    ``r = sign(d) J (sqrt(dt^2 + 2 |d| / J) - dt)``; ``r ~ d / dt`` for small ``d`` (dead-beat).
    """
    d = np.asarray(distance, dtype=float)
    j = np.asarray(jerk, dtype=float)
    return np.sign(d) * j * (np.sqrt(dt * dt + 2.0 * np.abs(d) / j) - dt)


def _narrow(
    lo: np.ndarray, hi: np.ndarray, c_lo: np.ndarray, c_hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Intersect ``[lo, hi]`` with the lower-priority ``[c_lo, c_hi]`` (element-wise).

    Where the two do not overlap, the result collapses to the point of ``[lo, hi]`` nearest the
    new interval (the higher priority wins, the lower one is violated as little as possible);
    an empty ``[c_lo, c_hi]`` is ignored.
    """
    valid = c_lo <= c_hi
    below = valid & (c_hi < lo)
    above = valid & (c_lo > hi)
    new_lo = np.where(valid, np.maximum(lo, c_lo), lo)
    new_hi = np.where(valid, np.minimum(hi, c_hi), hi)
    new_lo = np.where(below, lo, np.where(above, hi, new_lo))
    new_hi = np.where(below, lo, np.where(above, hi, new_hi))
    return new_lo, new_hi


def _feasible(lows: np.ndarray, highs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows of interval bounds (classes x elements, highest priority first) -> one interval per element.

    The plain intersection when it is non-empty (the usual case); otherwise narrowed class by class
    in priority order (:func:`_narrow`).
    """
    lo = lows.max(axis=0)
    hi = highs.min(axis=0)
    if np.all(lo <= hi):
        return lo, hi
    lo, hi = lows[0].copy(), highs[0].copy()
    for c_lo, c_hi in zip(lows[1:], highs[1:], strict=True):
        lo, hi = _narrow(lo, hi, c_lo, c_hi)
    return lo, hi


def _braking_rate_scalar(distance: float, jerk: float, dt: float = DT) -> float:
    """:func:`braking_rate` for one float (this runs every cycle)."""
    if distance == 0.0:
        return 0.0
    r = jerk * (math.sqrt(dt * dt + 2.0 * abs(distance) / jerk) - dt)
    return r if distance > 0.0 else -r


def _rates_ok(
    prev: np.ndarray,
    u: np.ndarray,
    u_prev: np.ndarray,
    bounds: np.ndarray,
    inv_2jb: np.ndarray,
    dt: float,
    buf: np.ndarray,
) -> bool:
    """``command = prev + u dt`` within the velocity limit and braking curve, ``|u| <= a``, ``|du| <= j dt``.

    ``bounds`` (4, 7) holds ``[v; a; v; j dt]``; ``buf`` is a (4, 7) scratch array (one reduction
    instead of four, no allocations: this runs every cycle).
    """
    np.multiply(u, dt, out=buf[0])
    buf[0] += prev  # the command
    np.abs(u, out=buf[1])
    np.multiply(buf[1], u, out=buf[2])
    buf[2] *= inv_2jb
    buf[2] += buf[0]  # command + u |u| / (2 j_b): where braking from u would end
    np.subtract(u, u_prev, out=buf[3])
    np.abs(buf, out=buf)
    buf -= bounds
    return bool(buf.max() <= 0.0)


@dataclass(frozen=True)
class CommandLimits:
    """Per-joint bounds (7,) on the velocity command, its rate and the rate's rate (SI)."""

    velocity: np.ndarray  # rad/s
    acceleration: np.ndarray  # rad/s^2
    jerk: np.ndarray  # rad/s^3

    @classmethod
    def from_limits(
        cls,
        limits: JointLimits = PANDA_LIMITS,
        velocity_scale: float = 0.98,
        acceleration_scale: float = 0.85,
        jerk_scale: float = 0.9,
    ) -> CommandLimits:
        """Scaled Panda limits. ``acceleration_scale`` < 1 leaves room for the robot's velocity loop,
        which overshoots a commanded acceleration step (the simulated PI loop by up to ``e^-2`` = 13.5 %).
        """
        for name, v in (
            ("velocity_scale", velocity_scale),
            ("acceleration_scale", acceleration_scale),
            ("jerk_scale", jerk_scale),
        ):
            if not 0.0 < v <= 1.0:
                raise ValueError(f"{name} must be in (0, 1], got {v}")
        return cls(
            limits.dq_max * velocity_scale, limits.ddq_max * acceleration_scale, limits.dddq_max * jerk_scale
        )


class JointRateLimiter:
    """Per-joint velocity command within velocity (with braking), acceleration and jerk limits.

    ``step(target)`` once per cycle returns the command; it equals ``target`` whenever following it
    is feasible, else it is the feasible command nearest the time-optimal catch-up.
    """

    def __init__(self, limits: CommandLimits, dt: float = DT) -> None:
        self.limits = limits
        self.dt = dt
        self.command = np.zeros(7)
        self.rate = np.zeros(7)  # (command - previous command) / dt
        self._target = np.zeros(7)
        self._jb = 0.5 * limits.jerk  # jerk of the braking curve and of the catch-up
        self._jb2 = np.concatenate((self._jb, self._jb))
        self._jdt = limits.jerk * dt
        self._lows = np.empty((4, 7))
        self._highs = np.empty((4, 7))
        self._lows[1], self._highs[1] = -limits.acceleration, limits.acceleration
        self._buf = np.empty((4, 7))
        self._bounds = np.stack((limits.velocity, limits.acceleration, limits.velocity, self._jdt))
        self._inv_2jb = 0.5 / self._jb
        self._on_track = True  # the last command was its target

    def reset(self, command: np.ndarray) -> None:
        """The previous cycle commanded ``command`` at rest (zero rate) and that was its target."""
        self.command = np.asarray(command, dtype=float).copy()
        self.rate = np.zeros(7)
        self._target = self.command.copy()
        self._on_track = True

    def step(self, target: np.ndarray) -> tuple[np.ndarray, bool]:
        """This cycle's command and whether it differs from ``target``."""
        v, dt = self.limits.velocity, self.dt
        target = np.asarray(target, dtype=float)
        c, r = self.command, self.rate
        if self._on_track:
            desired = (target - c) / dt
            if _rates_ok(c, desired, r, self._bounds, self._inv_2jb, dt, self._buf):
                self.rate = desired
                self.command = target.copy()
                self._target = self.command
                return target.copy(), False
        else:
            desired = (target - self._target) / dt + braking_rate(self._target - c, self._jb, dt)
        brake = braking_rate(np.concatenate((v - c, v + c)), self._jb2, dt)
        lows, highs = self._lows, self._highs
        lows[0], highs[0] = (-v - c) / dt, (v - c) / dt  # hard velocity
        lows[2], highs[2] = -brake[7:], brake[:7]  # velocity braking curve
        lows[3], highs[3] = r - self._jdt, r + self._jdt  # jerk
        lo, hi = _feasible(lows, highs)
        rate = np.minimum(np.maximum(desired, lo), hi)
        return self._advance(c, rate, target, bool(np.any(rate != desired)))

    def _advance(
        self, c: np.ndarray, rate: np.ndarray, target: np.ndarray, limited: bool
    ) -> tuple[np.ndarray, bool]:
        # on track (previous command == previous target) and not limited: exactly the target
        command = c + rate * self.dt
        if not limited:
            command = np.where(self._target == c, target, command)
        self.rate = (command - c) / self.dt
        self.command = command
        self._target = target.copy()
        self._on_track = not bool(np.any(self._target != command))
        return command.copy(), limited or not self._on_track


class NullSpaceScaleLimiter:
    """The scale ``s`` of ``dq_NS = n s`` (Eq. 18) shaped so that ``dq_MPC + n s`` stays inside the limits.

    Per joint ``i`` the command's rate is ``u_i = dm_i + dn_i s + n_i ds`` (``dm`` = the MPC command's
    rate this cycle, ``dn`` = the unit vector's turning rate, both given); ``ds`` is chosen in the
    intersection over joints of, in priority order: ``|m_i + n_i s| <= v_i``; ``|u_i| <= a_i`` (the
    acceleration limit minus the MPC's and the turning's share); the braking curve
    ``c_i + u_i |u_i| / j_i <= v_i``; ``|u_i - u_i,prev| <= j_i dt``. The catch-up towards Eq. 18
    uses half the smallest ``j_i / |n_i|``.
    """

    def __init__(self, limits: CommandLimits, dt: float = DT) -> None:
        self.limits = limits
        self.dt = dt
        self.scale = 0.0
        self.rate = 0.0  # ds/dt of the last cycle [rad/s^2]
        self._target = 0.0
        self._mpc: np.ndarray | None = None
        self._u = np.zeros(7)
        self._jb2 = 0.5 * np.concatenate((limits.jerk, limits.jerk))
        self._jdt = limits.jerk * dt
        self._lows = np.empty((4, 7))
        self._highs = np.empty((4, 7))
        self._lows[1], self._highs[1] = -limits.acceleration, limits.acceleration
        self._buf = np.empty((4, 7))
        self._bounds = np.stack((limits.velocity, limits.acceleration, limits.velocity, self._jdt))
        self._inv_2jb = 1.0 / limits.jerk  # 1 / (2 j_b), j_b = j / 2

    @property
    def at_rest(self) -> bool:
        return self.scale == 0.0 and self.rate == 0.0 and self._target == 0.0

    def reset(self, scale: float, dq_mpc: np.ndarray | None) -> None:
        """The previous cycle output ``scale`` at zero rate, with ``dq_mpc`` (None: unknown) as MPC part."""
        self.scale = float(scale)
        self.rate = 0.0
        self._target = float(scale)
        self._mpc = None if dq_mpc is None else np.asarray(dq_mpc, dtype=float).copy()
        self._u = np.zeros(7)

    def follow(self, dq_mpc: np.ndarray) -> None:
        """A cycle without null-space motion (``s`` = 0): keep track of the MPC command and its rate."""
        m = np.asarray(dq_mpc, dtype=float)
        self._u = (m - self._mpc) / self.dt if self._mpc is not None else np.zeros(7)
        self._mpc = m.copy()
        self.scale = self.rate = self._target = 0.0

    def step(self, target: float, unit: np.ndarray, unit_rate: np.ndarray, dq_mpc: np.ndarray) -> float:
        """This cycle's scale ``s`` [rad/s] for the Eq. 18 value ``target`` and the held unit vector."""
        L, dt = self.limits, self.dt
        n = np.asarray(unit, dtype=float)
        m = np.asarray(dq_mpc, dtype=float)
        v = L.velocity
        s0 = self.scale
        dm = (m - self._mpc) / dt if self._mpc is not None else np.zeros(7)
        exo = dm + np.asarray(unit_rate, dtype=float) * s0  # rate of the command with ds = 0
        prev = m + n * s0 - exo * dt  # so that command = prev + u dt
        desired = (target - self._target) / dt
        on_track = self._target == s0
        if not on_track:  # catching up: with half the smallest jerk available along n
            j_scale = 0.5 * float((L.jerk / np.maximum(np.abs(n), _EPS_N)).min())
            desired += _braking_rate_scalar(self._target - s0, j_scale, dt)
        u = exo + n * desired
        if _rates_ok(prev, u, self._u, self._bounds, self._inv_2jb, dt, self._buf):
            return self._advance(desired, target, m, u, exact=on_track)
        abs_n = np.abs(n)
        brake = braking_rate(np.concatenate((v - prev, v + prev)), self._jb2, dt)
        lows, highs = self._lows, self._highs  # feasible joint rates u per class
        lows[0], highs[0] = (-v - prev) / dt, (v - prev) / dt  # |command| <= v
        lows[2], highs[2] = -brake[7:], brake[:7]
        lows[3], highs[3] = self._u - self._jdt, self._u + self._jdt
        # u = exo + n ds  ->  a ds interval per joint and class; intersect over the joints
        active = abs_n > _EPS_N
        n_safe = np.where(active, n, 1.0)
        a = (lows - exo) / n_safe
        b = (highs - exo) / n_safe
        k_lo, k_hi = np.minimum(a, b), np.maximum(a, b)
        if not active.all():
            k_lo[:, ~active], k_hi[:, ~active] = -np.inf, np.inf
        lo, hi = _feasible(k_lo.max(axis=1)[:, None], k_hi.min(axis=1)[:, None])
        ds = min(max(desired, float(lo[0])), float(hi[0]))
        return self._advance(ds, target, m, exo + n * ds)

    def _advance(
        self, ds: float, target: float, dq_mpc: np.ndarray, u: np.ndarray, exact: bool = False
    ) -> float:
        # exact: on track and not limited, so the scale is Eq. 18's value itself (no rounding drift)
        self.scale = float(target) if exact else self.scale + ds * self.dt
        self.rate = ds
        self._target = float(target)
        self._mpc = dq_mpc.copy()
        self._u = u
        return self.scale
