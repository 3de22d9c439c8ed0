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

Protected geometry (``params.protected``, :mod:`pandahrc.safety.protected`): the papers protect
the TCP point only. Given spheres or capsules on robot frames (the hand and both fingers), every
primitive ``i`` adds one row per obstacle through its own Jacobian ``J_i`` (the material point at
the closest point ``rho_i`` of its axis, :class:`pandahrc.safety.capsules.RobotCapsules`)::

    rho_i_ddot = J_i M^-1 (tau_nom + tau_ext - C dq) + dJ_i dq + J_i M^-1 J^T du
    A_i = -drho_i^T (J_i M^-1 J^T)[:, 1:3],   D_s,i = r_i + r_o + clearance

(Eq. 43 with ``Gamma`` replaced by the point's own gain; for the TCP ``J_i M^-1 J^T = M_xi^-1``
and the row is Eq. 43 exactly). The correction stays the pure EE force of Eq. 43, so the QP
(Eq. 47), its interpretation as a stiffness/damping variation and the tank (Eqs. 48-67) are the
papers', only with more rows. This goes beyond Paper IV: its barrier sees one point with a robot
radius, and an object beside the palm or under a finger is not seen by it. A single TCP sphere
runs the paper's arithmetic unchanged (the same numbers bit for bit).

``tau_ext`` is the observer's external torque (``F_ext`` of Eq. 16 is ``J^-T tau_ext``).
Pass-through: when ``du = 0`` satisfies every row (``b_j >= 0``) the QP optimum is ``du = 0``
exactly, so the nominal torque is returned unchanged (bit for bit) and the solver is not run.

``solve_time`` covers one Cholesky solve ``M^-1 [J^T, drive]`` and one product with ``J`` (they
give ``M_xi^-1`` and the free EE acceleration together), the per-obstacle rows in scalar arithmetic
and, when a row is violated, the QP (proxsuite, or daqp with ``params.solver``:
:func:`pandahrc.safety.qp_solver.dense_qp`); the compliance variation, tank and Lyapunov
bookkeeping after it (Eqs. 48-67) are not in it.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dposv, dsyev

from pandahrc.control.base import ControlLaw
from pandahrc.geometry import Sphere
from pandahrc.model.dynamics import Dynamics, RobotModel
from pandahrc.safety import barrier_kernel as kern
from pandahrc.safety.barrier import BarrierRow, barrier_scalars
from pandahrc.safety.capsules import RobotCapsules
from pandahrc.safety.cartesian_variation import CartesianVariation, CompliancePlanner
from pandahrc.safety.energy_tank import EnergyTank, cartesian_alpha_of_extremes
from pandahrc.safety.fallback import StandstillFallback
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import CartesianFilterParameters, FallbackParameters
from pandahrc.safety.qp_solver import RecordedProblem, dense_qp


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
    h: np.ndarray  # (n_obstacles x n_primitives,) h_j (Eq. 31), obstacle-major [m/s]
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
        model: RobotModel | None = None,
    ) -> None:
        """``model`` serves the kinematics of protected primitives other than the TCP sphere."""
        self.params = params or CartesianFilterParameters()
        self.params.check()
        self.n = self.params.dof
        self.dt = dt
        self.tank = EnergyTank(self.params.tank)
        self.planner = CompliancePlanner(self.params, self.tank, dt)
        self.fallback = StandstillFallback(fallback)
        geometry = self.params.protected
        # the papers' TCP row: D_s,eff = tcp radius + r_o + clearance (no geometry: D_s + r_o)
        self._tcp_radius = self.params.barrier.safety_distance if geometry is None else 0.0
        self._clearance = 0.0 if geometry is None else geometry.clearance
        self.capsules: RobotCapsules | None = None
        if geometry is not None and geometry.is_tcp_sphere:
            self._tcp_radius = geometry.tcp_radius
        elif geometry is not None:
            self.capsules = RobotCapsules(model, geometry=geometry.primitives)
            nv = self.capsules.model.nv  # kernel columns: [[dq, M^-1 drive, g_x, 0, g_y, g_z],
            self._X = np.zeros((2 * nv, 6))  # [0, 0, 0, dq, 0, 0]] with g = M^-1 J^T [I_3; 0]
        m = self.params.max_obstacles * self.params.rows_per_obstacle
        self.qp = dense_qp(self.params.solver, np.eye(6), m, record=record)
        self._rows = np.zeros((m, 6))  # A_j (Eq. 43); columns 3-5 stay zero (pure force)
        self._b = np.zeros(m)  # b_j (Eq. 44 shifted by the nominal)
        self._h = np.zeros(m)
        self._hdot = np.zeros(m)
        self._clearance_rows = np.zeros(m)
        self._d = np.zeros(m)
        self._vrel = np.zeros(m)
        self._rhs = np.zeros((self.n, 7), order="F")  # [J^T, drive], Fortran order for LAPACK
        self._zero6 = np.zeros(6)

    def reset(self, inputs: CartesianFilterInputs | None = None) -> None:
        self.planner.reset()
        self.fallback.counter.reset()

    @property
    def fallback_count(self) -> int:
        return self.fallback.counter.count

    def _assemble(self, inputs: CartesianFilterInputs) -> tuple[int, np.ndarray, np.ndarray, float]:
        """Every obstacle's barrier (Eqs. 31, 40-44) into ``self._h`` ... ``self._rows``; returns
        ``(k, G = M_xi^-1, EE twist, min_j b_j)``.

        Per step: one Cholesky solve ``M^-1 [J^T, drive]`` and one product ``J [.]`` give ``M_xi^-1``
        (Eq. 19) and the free EE acceleration together; the per-obstacle arithmetic runs on Python
        floats (:func:`barrier_scalars`) and the row ``A = -drho^T Gamma [I_3, 0_3]`` is three dot
        products written straight into the QP's preallocated rows.
        """
        n = self.n
        dyn = inputs.dynamics
        obstacles = inputs.obstacles
        J = dyn.J[:, :n]
        rhs = self._rhs
        rhs[:, :6] = J.T
        np.subtract(inputs.tau_nominal[:n] + inputs.tau_external[:n], dyn.coriolis[:n], out=rhs[:, 6])
        _, x, info = dposv(dyn.M[:n, :n], rhs)  # M^-1 [J^T, drive] (Cholesky, M in S++)
        if info != 0:
            raise np.linalg.LinAlgError(f"inertia matrix not positive definite (dposv info {info})")
        Y = J @ x  # [M_xi^-1 (Eq. 19), J M^-1 drive]
        twist = J @ inputs.dq[:n]
        if not obstacles:
            return 0, Y[:, :6], twist, math.inf
        if self.capsules is not None:
            k, b_min = self._assemble_primitives(inputs, x)
            return k, Y[:, :6], twist, b_min
        px, py, pz = dyn.position.tolist()
        vx, vy, vz = twist[:3].tolist()
        acc = (Y[:3, 6] + dyn.dJ_dq[:3]).tolist()  # EE acceleration at du = 0 [m/s^2]
        (g00, g01, g02), (g10, g11, g12), (g20, g21, g22) = Y[:3, :3].tolist()  # Gamma (Eq. 36)
        bp = self.params.barrier
        a_br, gamma, Z = bp.braking_acceleration, bp.gamma, int(bp.exponent)
        r_rb, clearance = self._tcp_radius, self._clearance
        rows, hs, bs, hdot, clear = self._rows, self._h, self._b, self._hdot, self._clearance_rows
        b_min = math.inf
        for j, obs in enumerate(obstacles):
            shape = obs.shape
            ox, oy, oz = (
                shape.center if isinstance(shape, Sphere) else obs.closest_to_point(dyn.position)
            ).tolist()
            ov, oa = obs.velocity.tolist(), obs.acceleration.tolist()
            dx, dy, dz = px - ox, py - oy, pz - oz
            h, d, c, v_rel, hd, b = barrier_scalars(
                (dx, dy, dz),
                (vx - ov[0], vy - ov[1], vz - ov[2]),
                (acc[0] - oa[0], acc[1] - oa[1], acc[2] - oa[2]),
                r_rb + obs.radius + clearance,
                a_br,
                gamma,
                Z,
            )
            hs[j], bs[j], hdot[j], clear[j], self._d[j], self._vrel[j] = h, b, hd, c, d, v_rel
            rows[j, 0] = -(dx * g00 + dy * g10 + dz * g20)
            rows[j, 1] = -(dx * g01 + dy * g11 + dz * g21)
            rows[j, 2] = -(dx * g02 + dy * g12 + dz * g22)
            b_min = min(b_min, b)
        return len(obstacles), Y[:, :6], twist, b_min

    def _assemble_primitives(self, inputs: CartesianFilterInputs, x: np.ndarray) -> tuple[int, float]:
        """One row per (obstacle, protected primitive) through the primitive's own Jacobian.

        ``x = M^-1 [J^T, drive]`` (n, 7) from :meth:`_assemble`. The closest axis point of each
        primitive is a material point of its frame; one compiled call
        (:func:`pandahrc.safety.barrier_kernel.barrier_rows`) gives its motion under
        ``[dq, M^-1 drive, M^-1 J^T e_x, (dq), M^-1 J^T e_y, M^-1 J^T e_z]`` (zero rows for a
        locked joint 7, as the TCP row's ``J[:, :6]``), the barrier scalars and the three force
        coefficients of ``A_i``. Returns ``(k, min_i b_i)``.
        """
        n = self.n
        caps = self.capsules
        assert caps is not None
        caps.update(inputs.q, inputs.dq)
        X = self._X
        nv = caps.model.nv
        X[:n, 0] = inputs.dq[:n]
        X[nv : nv + n, 3] = inputs.dq[:n]
        X[:n, 1] = x[:, 6]
        X[:n, 2] = x[:, 0]
        X[:n, 4:6] = x[:, 1:3]
        out = caps.barrier_rows(inputs.obstacles, X, self.params.barrier, safety_distance=self._clearance)
        k = len(out)
        rows = self._rows
        rows[:k, 0] = out[:, kern.COEF]
        rows[:k, 1:3] = caps.extra_coefficients
        self._h[:k] = out[:, kern.H]
        self._b[:k] = out[:, kern.B]
        self._hdot[:k] = out[:, kern.HDOT]
        self._clearance_rows[:k] = out[:, kern.CLEAR]
        self._d[:k] = out[:, kern.DIST]
        self._vrel[:k] = out[:, kern.V_REL]
        return k, float(out[:, kern.B].min())

    def barriers(self, inputs: CartesianFilterInputs) -> tuple[list[BarrierRow], np.ndarray, np.ndarray]:
        """Rows of every obstacle (Eqs. 31, 40-44); also ``M_xi^-1 = J M^-1 J^T`` and the EE twist."""
        k, G, twist, _ = self._assemble(inputs)
        rows = []
        for j in range(k):
            A = self._rows[j].copy()
            d = float(self._d[j])
            rows.append(
                BarrierRow(
                    float(self._h[j]),
                    d,
                    float(self._clearance_rows[j]),
                    float(self._vrel[j]),
                    float(self._hdot[j]),
                    -A / d,
                    A,
                    float(self._b[j]),
                )
            )
        return rows, G, twist

    def compute(self, inputs: CartesianFilterInputs) -> CartesianFilterOutputs:
        t0 = time.perf_counter()
        c0 = time.thread_time()
        n = self.n
        k = len(inputs.obstacles)
        if k > self.params.max_obstacles:
            raise ValueError(f"{k} obstacles, at most {self.params.max_obstacles}")
        status, iterations, fell_back = "inactive", 0, False
        du = self._zero6
        G: np.ndarray | None
        try:
            k, G, twist, b_min = self._assemble(inputs)
        except (ValueError, np.linalg.LinAlgError) as exc:
            k, G, twist, b_min = 0, None, inputs.dynamics.J[:, :n] @ inputs.dq[:n], math.inf
            status, fell_back = f"degenerate: {exc}", True
        active = False
        if b_min < 0.0:  # du = 0 violates a row (k > 0); else the QP optimum is du = 0 exactly
            res = self.qp.solve(self._rows[:k], self._b[:k], tolerance=self.params.constraint_tolerance)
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
            du = self._zero6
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
        K = self.planner.K
        error_norm = math.sqrt(float(error.dot(error)))  # |e|, bit for bit np.linalg.norm's
        alpha = cartesian_alpha_of_extremes(*self.planner.extremes, m_max, error_norm, self.params.tank)
        variation = self.planner.step(du, error, twist, alpha)
        Mv = dposv(G, twist)[1]  # M_xi xi_dot
        lyap = 0.5 * float(twist @ Mv) + 0.5 * float(error @ (K * error)) - alpha * float(error @ Mv)
        h = self._h[:k].copy()
        return CartesianFilterOutputs(
            tau=tau,
            correction=du.copy(),
            h=h,
            h_min=float(h.min()) if k else float("inf"),
            clearance_min=float(self._clearance_rows[:k].min()) if k else float("inf"),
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
