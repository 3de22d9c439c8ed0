"""Paper I: MPC point-to-point joint trajectories with null-space motion against joint stiction (no rclpy).

- :mod:`~pandahrc.stiction.foh` — predictive FOH sampling of the triple integrator (Eqs. 2-9)
- :mod:`~pandahrc.stiction.plan` — one MPC solution as a continuous joint plan (1 kHz sampling)
- :mod:`~pandahrc.stiction.bounds` — Eqs. 12-13 bounds from the Panda limits, null-space share
- :mod:`~pandahrc.stiction.mpc` — shrinking-horizon MPC, seven warm-started proxsuite QPs (Eqs. 10-14)
- :mod:`~pandahrc.stiction.initial_state` — open-loop / closed-loop initial state (Sec. 2.2)
- :mod:`~pandahrc.stiction.nullspace` — unit null-space vector, sampled and scaled (Eqs. 15-19)
- :mod:`~pandahrc.stiction.lead_through` — HRI mode tau = tau_ext, bumpless (Eq. 21)
- :mod:`~pandahrc.stiction.dual_mode` — Algorithm 1, the per-cycle controller
- :mod:`~pandahrc.stiction.solver_worker` — re-solves off the control path (thread / inline)
- :mod:`~pandahrc.stiction.friction_estimate` — Eq. 24 friction estimate, velocity-binned spread
"""
