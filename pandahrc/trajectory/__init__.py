"""Paper I: MPC point-to-point joint trajectories with null-space motion against joint stiction (no rclpy).

- :mod:`~pandahrc.trajectory.foh` — predictive FOH sampling of the triple integrator (Eqs. 2-9)
- :mod:`~pandahrc.trajectory.plan` — one MPC solution as a continuous joint plan (1 kHz sampling)
- :mod:`~pandahrc.trajectory.bounds` — Eqs. 12-13 bounds from the Panda limits, null-space share
- :mod:`~pandahrc.trajectory.mpc` — shrinking-horizon MPC, seven warm-started proxsuite QPs (Eqs. 10-14)
- :mod:`~pandahrc.trajectory.initial_state` — open-loop / closed-loop initial state (Sec. 2.2)
- :mod:`~pandahrc.trajectory.nullspace` — unit null-space vector, sampled and scaled (Eqs. 15-19)
- :mod:`~pandahrc.trajectory.lead_through` — HRI mode tau = tau_ext, bumpless (Eq. 21)
- :mod:`~pandahrc.trajectory.dual_mode` — Algorithm 1, the per-cycle controller
- :mod:`~pandahrc.trajectory.solver_worker` — re-solves off the control path (thread / inline)
- :mod:`~pandahrc.trajectory.inverse_kinematics` — joint goal from an EE pose (Eq. 1)
- :mod:`~pandahrc.trajectory.friction_estimate` — Eq. 24 friction estimate, velocity-binned spread
- :mod:`~pandahrc.trajectory.hand_guidance` — simple simulated hands (fallback operator, correction push)
- :mod:`~pandahrc.trajectory.offline_loop`, :mod:`~pandahrc.trajectory.scenarios` — offline runs
"""
