"""What the classifier reads from the recent embedded-sensor signals, live or replayed.

All functions take a :class:`Signals` source (:class:`pandahrc.contact.history.SignalHistory`
live, :class:`pandahrc.contact.history.RecordedSignals` offline), so the detector and the replay
compute identical numbers.

- :func:`take_snapshot`: the state at the contact time (Alg. 1 L. 4/10 backward search, Alg. 2
  inputs), both modes;
- :func:`stopping_rate`: robust mode's stop test, how abruptly the EE was stopped after the contact
  time;
- :func:`window_energy`: robust mode's re-arm test, the energy the external force gave the robot
  over the last ``energy_window``;
- :func:`off_tool_moment`: robust mode's re-arm test, the part of a wrench change that no contact
  within ``tool_radius`` of the TCP can produce.

Why the robust tests hold physically (the EE force ``F`` ON the robot, EE velocity ``v``):

- a static obstacle is passive: the power it delivers, ``F . v``, is never positive for long
  (an elastic rebound returns at most what the impact absorbed); a person moving the robot with
  the force, ``F . v > 0``, does give it energy (Paper II's A1, integrated over time instead of a
  sign at one instant);
- a rigid obstacle ends the motion into it within milliseconds (the impact), while a hand, being
  compliant and building its force over tens of milliseconds, brakes the robot gradually;
- a force ``dF`` at a point ``r`` from the TCP has the moment ``dM = r x dF``, so
  ``|dM| <= |r| |dF|``; a contact on the tool (``|r| <= tool_radius``) cannot raise
  ``|dM| - tool_radius |dF|`` above zero, a hand on an upper link can.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from pandahrc.contact.classifier import ContactSnapshot, off_tool_moment
from pandahrc.contact.onset import find_onset, forward_rate
from pandahrc.contact.parameters import ContactParameters

__all__ = [
    "Signals",
    "history_capacity",
    "latest_wrench",
    "off_tool_moment",
    "stopping_rate",
    "take_snapshot",
    "window_energy",
]


class Signals(Protocol):
    """The last samples in time order: (time_ns, force (n, 3), velocity (n, 3), moment (n, 3) | None)."""

    def recent(self, length: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]: ...


def history_capacity(params: ContactParameters) -> int:
    """Samples the detector keeps: the backward search span and the robust tests' windows."""
    p = params
    search = p.samples(p.onset_lookback) + 2 * p.samples(p.stop_window)  # t_c - window .. t_c + window
    return max(p.N, search, p.samples(p.energy_window)) + 1


def take_snapshot(
    params: ContactParameters, signals: Signals, axes: np.ndarray, search_axis: int
) -> ContactSnapshot:
    """Backward search along ``search_axis`` over the last ``min(onset_lookback, N h)``; the state there."""
    p = params
    times, force, velocity, moment = signals.recent(p.samples(min(p.onset_lookback, p.N * p.h)) + 1)
    flat = p.samples(p.derivative_window)
    onset = find_onset(force[:, search_axis], p.onset_tolerance, flat)
    k = onset.index
    return ContactSnapshot(
        contact_time_ns=int(times[k]),
        force_rate=forward_rate(force, k, flat, p.h),
        force_change=force[-1] - force[k],
        velocity=velocity[k].copy(),
        triggered=np.asarray(axes, dtype=bool).copy(),
        moment_change=None if moment is None else moment[-1] - moment[k],
    )


def stopping_rate(params: ContactParameters, signals: Signals, contact_time_ns: int) -> tuple[float, bool]:
    """Largest deceleration of the EE along its motion at ``t_c``, over its speed [1/s]; window complete?

    With ``v0 = v(t_c)``, ``u0 = v0 / |v0|``, the pre-contact acceleration ``a0`` (velocity change
    over the ``stop_window`` before ``t_c``: the robot's own planned motion) and the deceleration
    ``d(t) = -[(v(t) - v(t - L h)) / (L h) - a0] . u0`` (``L h`` = ``stop_difference``), the rate is
    ``max d(t) / |v0|`` over ``t`` in ``(t_c, t_c + stop_window]`` seen so far: an obstacle that
    stops the EE in ``T`` seconds gives about ``1/T``. ``nan`` if the EE was at rest at ``t_c``
    (below ``velocity_floor``).
    """
    p = params
    m = p.samples(p.stop_window)
    d = p.samples(p.stop_difference)
    latest = int(signals.recent(1)[0][-1])
    span = int(round((latest - contact_time_ns) * 1e-9 / p.h)) + m + 1
    times, _, velocity, _ = signals.recent(max(span, 2))
    kc = min(int(np.searchsorted(times, contact_time_ns)), len(times) - 1)
    v0 = velocity[kc]
    speed = float(np.linalg.norm(v0))
    complete = len(times) - 1 >= kc + m
    if speed < p.velocity_floor:
        return float("nan"), complete
    u0 = v0 / speed
    kb = max(kc - m, 0)
    a0 = (velocity[kc] - velocity[kb]) @ u0 / ((kc - kb) * p.h) if kc > kb else 0.0
    along = velocity[kc : min(kc + m, len(times) - 1) + 1] @ u0
    if along.size <= d:
        return 0.0, complete
    acc = (along[d:] - along[:-d]) / (d * p.h) - a0
    return max(0.0, -float(acc.min())) / speed, complete


def window_energy(params: ContactParameters, signals: Signals) -> float:
    """``sum F . v h`` over the last ``energy_window``: energy the external force gave the robot [J]."""
    _, force, velocity, _ = signals.recent(params.samples(params.energy_window))
    return float(np.einsum("ij,ij->", force, velocity)) * params.h


def latest_wrench(signals: Signals) -> tuple[np.ndarray, np.ndarray | None]:
    """The newest force [N] and moment [Nm] (None when no moment is measured), copies."""
    _, force, _, moment = signals.recent(1)
    return force[-1].copy(), None if moment is None else moment[-1].copy()
