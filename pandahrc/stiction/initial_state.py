"""Initial state of each MPC re-solve: open loop or closed loop (Paper I Secs. 1, 2.2).

The new plan starts at ``t_k``; it is computed during the planned computation delay
``d = t_k - t_s`` from data sampled at ``t_s``.

- Open loop (OL, Ghazaei Ardakani et al. 2019): ``x_k`` = the current plan's state at ``t_k``.
- Closed loop (CL): joint *position* sensor feedback. The measured ``q(t_s)`` is propagated to
  ``t_k`` with the model (Eqs. 7, 9) driven by the inputs already committed (the current plan):
  ``q_k = q(t_s) + q_plan(t_k) - q_plan(t_s)``; velocity and acceleration are the plan's at
  ``t_k`` (the paper feeds back positions only, and the plan's velocity is what the robot's
  velocity interface is tracking, so the reference stays continuous at the hand-over).

With ``linear_velocity`` (the stream sends node velocities linearly interpolated, see
:meth:`JointPlan.velocity_linear`) the velocity of ``x_k`` is the streamed one, so the reference
stays continuous at the hand-over; the position stays the plan's (OL) — the mismatch between
the streamed velocity's integral and the FOH plan is what OL accumulates and CL removes.

When null-space motion is added the measured ``q`` contains the null-space displacement, so CL
lets the MPC absorb it, which is the point of Sec. 2.2.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np

from pandahrc.stiction.plan import JointPlan


class InitialState(StrEnum):
    OPEN_LOOP = "OL"
    CLOSED_LOOP = "CL"


def estimate_initial_state(
    strategy: InitialState,
    plan: JointPlan,
    t_k: float,
    q_measured: np.ndarray | None = None,
    t_measured: float | None = None,
    linear_velocity: bool = False,
) -> np.ndarray:
    """``x_k`` (3, 7) = [q; dq; ddq] at ``t_k`` for the next solve."""
    at_k = plan.sample(t_k)
    x = np.stack([at_k.q, plan.velocity_linear(t_k) if linear_velocity else at_k.dq, at_k.ddq])
    if InitialState(strategy) is InitialState.CLOSED_LOOP:
        if q_measured is None or t_measured is None:
            raise ValueError("closed loop needs the measured joints and their time")
        x[0] = np.asarray(q_measured, dtype=float) + (at_k.q - plan.sample(t_measured).q)
    return x
