"""Paper IV: Cartesian compliance variation with an SCBF on the end effector (QP of Eq. 47).

Input ``u`` is the gravity-compensated Cartesian force (Eq. 16) and the nominal is the
impedance force ``k^d`` (Eq. 22); the QP (Eq. 47, ``Q = I_6``) is solved in the correction
``du = u - k^d``, which is the same problem shifted by the constant ``k^d``::

    min 1/2 |du|^2   s.t.   A_j du <= b_j  for every obstacle j          (Eqs. 42-47)
    tau = tau_nom + J^T du                                              (torque w/o gravity)

The rigid-body terms enter through ``Gamma`` and ``Phi`` (Eqs. 35-36). With the Cartesian model of
Eqs. 13-14, ``M_xi^-1 = J M^-1 J^T`` (Eq. 19) and ``M_xi^-1 C_xi xi_dot = J M^-1 C dq - dJ dq``,
so the EE acceleration is ``xi_ddot = J M^-1 (tau_nom + tau_ext - C dq) + dJ dq + M_xi^-1 du``
(no inversion of ``J`` or ``M_xi`` is needed).

- Input gain: ``A_CBF = -drho^T Gamma [I_3, 0_3]`` exactly as Eq. 43, so the minimiser ``du`` is a
  pure force (zero moment); for a pure force ``Gamma = (M_xi^-1)[1:3, 1:3]`` is *exact*.
- Drift: the paper's ``-Phi v`` (Eq. 35, the 3x3 block of ``M_xi^-1 C_xi`` times ``v``) drops the
  terms through the angular velocity and the nominal's moments; here the exact first three rows
  of the acceleration above are used (they reduce to ``-Phi v + Gamma [I_3, 0] u_nom`` when the
  off-diagonal blocks vanish). :func:`cartesian_terms` gives the paper's matrices for reference.

- ``dof = 6`` (Paper IV, joint 7 locked): ``J`` is the 6x6 Jacobian of joints 1-6, ``M``, ``C``
  their blocks; the torque of joint 7 is passed through (the locked joint ignores it).
- ``dof = 7``: the same with the 6x7 Jacobian; ``tau_nom`` may contain any null-space posture
  term, it is left to the nominal (its effect on the EE is part of the drift above).

``tau_ext`` is the observer's external torque (``F_ext`` of Eq. 16 is ``J^-T tau_ext``).
Pass-through: when ``du = 0`` satisfies every row (``b_j >= 0``) the QP optimum is ``du = 0``
exactly, so the nominal torque is returned unchanged (bit for bit) and the solver is not run.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dposv, dsyev

from pandahrc.control.base import ControlLaw
from pandahrc.model.dynamics import Dynamics
from pandahrc.safety.barrier import BarrierRow, braking_barrier
from pandahrc.safety.cartesian_variation import CartesianVariation, CompliancePlanner
from pandahrc.safety.energy_tank import EnergyTank, cartesian_alpha
from pandahrc.safety.fallback import StandstillFallback
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import CartesianFilterParameters, FallbackParameters
from pandahrc.safety.qp_solver import RecordedProblem, WarmStartedQP


class CartesianTerms(NamedTuple):
    """Cartesian rigid-body terms of Paper IV for a square Jacobian (reference implementation)."""

    M_xi: np.ndarray  # J^-T M J^-1 (Eq. 13) [6x6]
    C_xi: np.ndarray  # J^-T (C - M J^-1 dJ) J^-1 (Eq. 14) [6x6]
    Phi: np.ndarray  # (M_xi^-1 C_xi)[1:3, 1:3] (Eq. 35) [1/s]
    Gamma: np.ndarray  # (M_xi^-1)[1:3, 1:3] (Eq. 36) [1/kg]


def cartesian_terms(M: np.ndarray, C: np.ndarray, J: np.ndarray, dJ: np.ndarray) -> CartesianTerms:
    """Eqs. 13-14, 35-36 for a square, full-rank ``J`` (``dJ`` is the Jacobian's time derivative)."""
    J_inv = np.linalg.inv(J)
    M_xi = J_inv.T @ M @ J_inv
    C_xi = J_inv.T @ (C - M @ J_inv @ dJ) @ J_inv
    M_xi_inv = np.linalg.inv(M_xi)
    return CartesianTerms(M_xi, C_xi, (M_xi_inv @ C_xi)[:3, :3], M_xi_inv[:3, :3])


class CartesianFilterInputs(NamedTuple):
    """One cycle's inputs."""

    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s
    dynamics: Dynamics  # at (q, dq); compute(..., drift=True) for dJ dq
    tau_nominal: np.ndarray  # (7,) nominal torque without gravity [Nm]
    tau_external: np.ndarray  # (7,) estimated external torque on the robot [Nm]
    obstacles: tuple[MovingObstacle, ...]
    pose_error: np.ndarray | None = None  # (6,) dxi = xi_d - xi [m; rad] of the nominal impedance; None -> 0


class CartesianFilterOutputs(NamedTuple):
    """One cycle's outputs; every field gives its formula and unit."""

    tau: np.ndarray  # (7,) tau_nom + J^T du, or the fallback torque [Nm]
    correction: np.ndarray  # (6,) du = u - k^d, QP minimiser (Eq. 47-48) [N; Nm]
    h: np.ndarray  # (n_obstacles,) h_j (Eq. 31) [m/s]
    h_min: float  # min_j h_j [m/s] (inf without obstacles)
    clearance_min: float  # min_j (|drho_j| - D_s,j) [m]
    active: bool  # the nominal violated a row, du != 0 (constraint active)
    stiffness: np.ndarray  # (6,) K' (Eq. 49)
    damping: np.ndarray  # (6,) D' (Eq. 50)
    tank_energy: float  # T after this step (Eq. 64) [J]
    lyapunov: float  # V = 1/2 v^T M_xi v + 1/2 dxi^T K dxi - alpha dxi^T M_xi v (Eq. 52) [J]
    qp_status: str  # "inactive", "solved", or the failure that triggered the fallback
    qp_iterations: int
    solve_time: float  # assembly + (QP solve when active) wall time [s]
    solve_cpu_time: float  # the same as thread CPU time (excludes preemption by other processes) [s]
    fallback: bool  # the safe action of pandahrc.safety.fallback was applied
    variation: CartesianVariation | None  # details of Eqs. 48-51 and the tank booking


class CartesianSafetyFilter(ControlLaw[CartesianFilterInputs, CartesianFilterOutputs]):
    """Paper IV's SCBF filter with compliance variation and energy tank."""

    def __init__(
        self,
        params: CartesianFilterParameters | None = None,
        fallback: FallbackParameters | None = None,
        dt: float = 1e-3,
        record: list[RecordedProblem] | None = None,
    ) -> None:
        self.params = params or CartesianFilterParameters()
        self.params.check()
        self.n = self.params.dof
        self.dt = dt
        self.tank = EnergyTank(self.params.tank)
        self.planner = CompliancePlanner(self.params, self.tank, dt)
        self.fallback = StandstillFallback(fallback)
        self.qp = WarmStartedQP(np.eye(6), self.params.max_obstacles, record=record)
        self._rows = np.zeros((self.params.max_obstacles, 6))
        self._bounds = np.zeros(self.params.max_obstacles)
        self._gain = np.zeros((3, 6))
        self._rhs = np.zeros((7, 7))

    def reset(self, inputs: CartesianFilterInputs | None = None) -> None:
        self.planner.reset()
        self.fallback.counter.reset()

    @property
    def fallback_count(self) -> int:
        return self.fallback.counter.count

    def barriers(self, inputs: CartesianFilterInputs) -> tuple[list[BarrierRow], np.ndarray, np.ndarray]:
        """Rows of every obstacle (Eqs. 31, 40-44); also ``M_xi^-1 = J M^-1 J^T`` and the EE twist."""
        n = self.n
        dyn = inputs.dynamics
        J = dyn.J[:, :n]
        rhs = self._rhs
        rhs[:n, :6] = J.T
        rhs[:n, 6] = inputs.tau_nominal[:n] + inputs.tau_external[:n] - dyn.coriolis[:n]
        _, x, info = dposv(dyn.M[:n, :n], rhs[:n])  # M^-1 [J^T, drive] (Cholesky, M in S++)
        if info != 0:
            raise np.linalg.LinAlgError(f"inertia matrix not positive definite (dposv info {info})")
        G = J @ x[:, :6]  # M_xi^-1 (Eq. 19)
        acc = J @ x[:, 6] + dyn.dJ_dq  # EE acceleration at du = 0 [m/s^2; rad/s^2]
        twist = J @ inputs.dq[:n]
        p = dyn.position
        v = twist[:3]
        gain = self._gain
        gain[:, :3] = G[:3, :3]  # Gamma [I_3, 0_3] (Eqs. 36, 43): the correction is a pure force
        rows = []
        bp = self.params.barrier
        a_free = acc[:3]
        for obs in inputs.obstacles:
            rho_o = obs.closest_to_point(p)
            rows.append(
                braking_barrier(
                    p - rho_o,
                    v - obs.velocity,
                    a_free - obs.acceleration,
                    gain,
                    bp,
                    bp.safety_distance + obs.radius,
                )
            )
        return rows, G, twist

    def compute(self, inputs: CartesianFilterInputs) -> CartesianFilterOutputs:
        t0 = time.perf_counter()
        c0 = time.thread_time()
        n = self.n
        if len(inputs.obstacles) > self.params.max_obstacles:
            raise ValueError(f"{len(inputs.obstacles)} obstacles, at most {self.params.max_obstacles}")
        status, iterations, fell_back = "inactive", 0, False
        du = np.zeros(6)
        try:
            rows, G, twist = self.barriers(inputs)
        except (ValueError, np.linalg.LinAlgError) as exc:
            rows, G, twist = [], None, inputs.dynamics.J[:, :n] @ inputs.dq[:n]
            status, fell_back = f"degenerate: {exc}", True
        k = len(rows)
        h = np.array([r.h for r in rows])
        clearance = min((r.clearance for r in rows), default=float("inf"))
        active = False
        if not fell_back and k and min(r.b for r in rows) < 0.0:
            for i, r in enumerate(rows):
                self._rows[i] = r.A
                self._bounds[i] = r.b
            res = self.qp.solve(self._rows[:k], self._bounds[:k], tolerance=self.params.constraint_tolerance)
            iterations = res.iterations
            if res.ok:
                du, status, active = res.x, "solved", True
            else:
                status, fell_back = res.status, True
        solve_time = time.perf_counter() - t0
        solve_cpu = time.thread_time() - c0

        if fell_back:
            tau = inputs.tau_nominal.copy()
            tau[:n] = self.fallback.torque(inputs.dq[:n], inputs.dynamics.coriolis[:n], status)
            du = np.zeros(6)
            active = False
        elif active:
            tau = inputs.tau_nominal.copy()
            tau[:n] += inputs.dynamics.J[:, :n].T @ du
        else:
            tau = inputs.tau_nominal.copy()

        # interpretation (Eqs. 48-51), tank (Eq. 64), strict Lyapunov function (Eq. 52)
        error = np.zeros(6) if inputs.pose_error is None else np.asarray(inputs.pose_error, dtype=float)
        if G is None:
            J = inputs.dynamics.J[:, :n]
            G = J @ dposv(inputs.dynamics.M[:n, :n], J.T)[1]
        eig_min = float(dsyev(G, compute_v=0)[0][0])
        m_max = 1.0 / max(eig_min, 1e-12)  # largest eigenvalue of M_xi = G^-1
        K, D = self.planner.K, self.planner.D
        alpha = cartesian_alpha(K, D, m_max, float(np.linalg.norm(error)), self.params.tank)
        variation = self.planner.step(du, error, twist, alpha)
        Mv = dposv(G, twist)[1]  # M_xi xi_dot
        lyap = 0.5 * float(twist @ Mv) + 0.5 * float(error @ (K * error)) - alpha * float(error @ Mv)
        return CartesianFilterOutputs(
            tau=tau,
            correction=du,
            h=h,
            h_min=float(h.min()) if k else float("inf"),
            clearance_min=clearance,
            active=active,
            stiffness=variation.stiffness,
            damping=variation.damping,
            tank_energy=variation.tank.energy,
            lyapunov=lyap,
            qp_status=status,
            qp_iterations=iterations,
            solve_time=solve_time,
            solve_cpu_time=solve_cpu,
            fallback=fell_back,
            variation=variation,
        )
