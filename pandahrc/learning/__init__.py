"""Iterative reference learning for Cartesian impedance control (thesis Paper III), no rclpy.

- :mod:`~pandahrc.learning.irlc`: update law (Eq. 13) with R from Eq. 14, closed form (Eq. 17),
  zeta (Eq. 16), performance index V (Eq. 21) and its change (Eq. 22);
- :mod:`~pandahrc.learning.convergence`: Theorem 3.1's conditions (18)-(20) along a trajectory
  and the model form of dV (Eq. 24), with :mod:`~pandahrc.learning.cartesian_dynamics` (Eqs. 3-4);
- :mod:`~pandahrc.learning.linear_ilc`: the linear ILC baseline (Eqs. 35-38);
- :mod:`~pandahrc.learning.pose_trajectory`, :mod:`~pandahrc.learning.pose_bag` and
  :mod:`~pandahrc.learning.demonstration_bag`: time-indexed poses, their bags and a
  demonstration bag as the reference ``xi_R``.

The experiments (tasks, demonstrations, executions, campaigns) are in
:mod:`pandahrc.experiments.learning`.
"""

from pandahrc.learning.irlc import (
    IrlcGains,
    IterationSignals,
    closed_form_reference,
    irlc_update,
    performance_index,
    performance_index_change,
    zeta_signal,
)
from pandahrc.learning.linear_ilc import IlcFilters, LinearIlc, SecondOrderModel, convergence_criterion
from pandahrc.learning.pose_trajectory import PoseChart, PoseTrajectory

__all__ = [
    "IlcFilters",
    "IrlcGains",
    "IterationSignals",
    "LinearIlc",
    "PoseChart",
    "PoseTrajectory",
    "SecondOrderModel",
    "closed_form_reference",
    "convergence_criterion",
    "irlc_update",
    "performance_index",
    "performance_index_change",
    "zeta_signal",
]
