"""Cartesian (operational-space) inertia and Coriolis matrices, Paper III Eqs. 3-4.

For the actuated joints ``a`` (all 7, or the 6 that remain when joint 7 is held as in
Paper III Sec. 4.1) with Jacobian ``J_a``, inertia ``M_a``, Coriolis matrix ``C_a``::

    M_xi = (J_a M_a^-1 J_a^T)^-1                           (= J^-T M J^-1, Eq. 3, when square)
    Jbar = M_a^-1 J_a^T M_xi                               (dynamically consistent inverse; J^-1 when square)
    C_xi = Jbar^T C_a Jbar - M_xi dJ_a Jbar                (= J^-T (C - M J^-1 dJ) J^-1, Eq. 4, when square)

With a held joint the remaining robot is exactly the 6-DOF one of the paper (the held joint's
inertia rides on link 6, which is what the 6x6 block ``M_a`` is).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pandahrc.model.dynamics import RobotModel


class CartesianTerms(NamedTuple):
    """Operational-space terms at one state (base frame, EE ``panda_hand_tcp``)."""

    M_xi: np.ndarray  # (6, 6) (J_a M_a^-1 J_a^T)^-1 [kg; kg m; kg m^2]
    C_xi: np.ndarray  # (6, 6) Jbar^T C_a Jbar - M_xi dJ_a Jbar [Ns/m ...]


class CartesianDynamics:
    """Evaluates :class:`CartesianTerms` with pinocchio; ``held`` joints are removed (locked)."""

    def __init__(self, model: RobotModel | None = None, held: tuple[int, ...] = ()) -> None:
        self.model = model or RobotModel()
        mask = np.ones(self.model.nv, dtype=bool)
        for idx in held:
            mask[idx] = False
        self.active = np.flatnonzero(mask)
        if self.active.size < 6:
            raise ValueError("the Cartesian terms need at least 6 actuated joints")

    def compute(self, q: np.ndarray, dq: np.ndarray) -> CartesianTerms:
        """Eqs. 3-4 at ``(q, dq)`` (held joints' velocities are taken as given, normally 0)."""
        m = self.model
        dyn = m.compute(q, dq, coriolis_matrix=True)
        pin.computeJointJacobiansTimeVariation(m.model, m.data, q, dq)
        dJ = pin.getFrameJacobianTimeVariation(
            m.model, m.data, m.ee_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        a = self.active
        J = dyn.J[:, a]
        M = dyn.M[np.ix_(a, a)]
        assert dyn.C is not None
        C = dyn.C[np.ix_(a, a)]
        Minv_JT = np.linalg.solve(M, J.T)
        M_xi = np.linalg.inv(J @ Minv_JT)
        M_xi = 0.5 * (M_xi + M_xi.T)
        Jbar = Minv_JT @ M_xi
        C_xi = Jbar.T @ C @ Jbar - M_xi @ dJ[:, a] @ Jbar
        return CartesianTerms(M_xi, C_xi)
