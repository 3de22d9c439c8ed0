"""Paper V: null-space compliance variation with per-link SCBFs (QP of Eq. 45 in z = [dk_n, dd_n]).

The input is the gravity-compensated joint torque ``u = tau + tau_ext - G`` (Eq. 21) and the
nominal ``k^d`` is the Cartesian impedance plus the null-space impedance of Eq. 15. The filter
varies only the null-space gains (Eqs. 24-26)::

    du = dtau_ns = N^T (dk_n Z dq - dd_n v_N) = N^T [Z dq, -v_N] z,   dq = q_D - q      (Eq. 25)
    min 1/2 |W_z z|^2,  W_z = diag(1, beta)                                          (Eqs. 27-28)
    s.t.  A'_BF z <= b'_BF    per link i and obstacle (Eqs. 31-34)
          A_T z <= b_T        tank (Eqs. 41-43)
          -z <= [k_n, d_n] - min_gain   positivity, strict (Eq. 44)

Barrier rows (:func:`pandahrc.safety.barrier.braking_barrier`): ``A_BF,i = -drho_i^T J_i M^-1``
(Eq. 32), ``b_BF,i`` of Eq. 33 with ``d(J_i dq)/dt = dJ_i dq + J_i ddq`` (the printed
``[0, J_i - J_i M^-1 C] x`` is read as ``(dJ_i - J_i M^-1 C) dq``: the ``J_i`` there cannot be
right dimensionally), and ``A' = A_BF N^T [Z dq, -v_N]``, ``b' = b_BF - A_BF k^d`` (Eq. 34) with
``k^d = tau_nom + tau_ext``. Because ``J M^-1 N^T = 0`` the correction causes no EE acceleration:
the main task is not touched (only model error can leak into it).

Pass-through: when ``z = 0`` satisfies every barrier and the tank row the QP optimum is ``z = 0``
exactly and the nominal torque is returned unchanged (the solver is not run; the positivity rows
are not part of this test, as in the reference filter: with a nominal ``k_n < min_gain``, e.g. a
posture task ramped up from 0, the filter passes through). The tank books, every step,
``E_D = eta/2 (d_n + dd_n) (v_N - alpha Z dq)^2`` (Eq. 39) and
``E_K = 1/2 (dk_n(t_f) - dk_n(t_s)) |dq|^2`` (Eq. 40) with ``alpha`` of Eq. 19.

Per step (what ``solve_time`` covers): ``Z``, ``M_N``, ``N``, ``v_N`` and the free joint
acceleration in one compiled call (:func:`pandahrc.safety.nullspace_kernel.nullspace_drive`:
Householder QR of ``J^T``, Cholesky solve; ``M^-1 N^T = Z^T / M_N`` needs none), one pinocchio
call for the joint placements and Jacobians, one compiled call for every link's closest capsule
point, its motion and its barrier scalars (:func:`pandahrc.safety.barrier_kernel.barrier_rows`),
and, when a row is violated at ``z = 0``, the merged QP of :meth:`NullspaceSafetyFilter._solve_reduced`.
The per-point report objects (``rows``, ``points``) are built after the timed part.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np

from pandahrc.control.base import ControlLaw
from pandahrc.model.dynamics import Dynamics
from pandahrc.safety import barrier_kernel as kern
from pandahrc.safety.barrier import BarrierRow
from pandahrc.safety.capsules import LinkPoint, RobotCapsules
from pandahrc.safety.energy_tank import EnergyTank, TankUpdate, nullspace_alpha
from pandahrc.safety.fallback import NullspaceShutdownFallback
from pandahrc.safety.nullspace_coordinates import NullspaceTerms
from pandahrc.safety.nullspace_kernel import (
    INERTIA_NOT_POSITIVE_DEFINITE,
    SINGULAR_JACOBIAN,
    merged_rows,
    nullspace_drive,
    original_violation,
)
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import FallbackParameters, NullspaceFilterParameters
from pandahrc.safety.qp_solver import QPResult, RecordedProblem, dense_qp

_ZERO_ROW = 1e-12  # a QP row of smaller norm is treated as independent of z
_H_LINKS_KEPT = 256  # (link, obstacle) name lists kept for the outputs' h_links (a few per run)


class NullspaceFilterInputs(NamedTuple):
    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s
    dynamics: Dynamics  # at (q, dq)
    tau_nominal: np.ndarray  # (7,) nominal torque without gravity [Nm]
    tau_external: np.ndarray  # (7,) estimated external torque on the robot [Nm]
    q_desired: np.ndarray  # (7,) q_D of Eq. 16 used by the nominal's Eq. 15 [rad]
    obstacles: tuple[MovingObstacle, ...]
    nullspace_stiffness: float | None = None  # the nominal's k_n this cycle [Nm/rad]; None -> parameter
    nullspace_damping: float | None = None  # the nominal's d_n this cycle [Nm s/rad]; None -> parameter


class NullspaceFilterOutputs(NamedTuple):
    """One cycle's outputs; every field gives its formula and unit."""

    tau: np.ndarray  # (7,) tau_nom + N^T (dk_n Z dq - dd_n v_N) [Nm]
    variation: np.ndarray  # (2,) z = [dk_n, dd_n] (Eq. 26) [Nm/rad, Nm s/rad]
    stiffness: float  # k_n' = k_n + dk_n [Nm/rad]
    damping: float  # d_n' = d_n + dd_n [Nm s/rad]
    h: np.ndarray  # h_i of every evaluated (link, obstacle) pair (Eq. 31) [m/s]
    h_links: tuple[tuple[str, str], ...]  # (link, obstacle) of each entry of h
    h_min: float  # min h_i [m/s] (inf when no link is within the activation distance)
    surface_distance_min: float  # min over links of the capsule-obstacle surface distance [m]
    active: bool  # z != 0 (some row was violated by z = 0)
    tank: TankUpdate  # booking of Eq. 38
    qp_status: str  # "inactive", "solved", or the failure that triggered the fallback
    qp_iterations: int
    solve_time: float  # capsule kinematics + assembly + (QP when active) wall time [s]
    solve_cpu_time: float  # the same as thread CPU time (excludes preemption by other processes) [s]
    fallback: bool
    nullspace: NullspaceTerms  # Z, M_N, N, v_N
    points: tuple[LinkPoint, ...]  # the evaluated closest points (``details=True``; else empty)
    rows: tuple[BarrierRow, ...]  # their barrier rows (in z) (``details=True``; else empty)


class NullspaceSafetyFilter(ControlLaw[NullspaceFilterInputs, NullspaceFilterOutputs]):
    """Paper V's SCBF filter on the null-space stiffness and damping."""

    def __init__(
        self,
        params: NullspaceFilterParameters | None = None,
        capsules: RobotCapsules | None = None,
        fallback: FallbackParameters | None = None,
        dt: float = 1e-3,
        record: list[RecordedProblem] | None = None,
        details: bool = False,
    ) -> None:
        self.params = params or NullspaceFilterParameters()
        self.details = details  # fill the outputs' points and rows (reporting, ~50 us a step)
        self.params.check()
        self.capsules = capsules or RobotCapsules()
        self.dt = dt
        self.k_n = float(self.params.nullspace_stiffness)
        self.d_n = float(self.params.damping_value())
        self.tank = EnergyTank(self.params.tank)
        self.fallback = NullspaceShutdownFallback(fallback)
        beta = self.params.beta
        self.H = np.diag([1.0, beta * beta])
        self.n_rows = 5  # merged barrier rows (<= 2), tank, positivity x 2: see _solve_reduced
        self.qp = dense_qp(self.params.solver, self.H, self.n_rows, record=record, duality_gap_rel=1e-14)
        self._C = np.zeros((self.n_rows, 2))
        self._u = np.zeros(self.n_rows)
        self.dk_prev = 0.0
        self._Z: np.ndarray | None = None
        self._rhs = np.zeros(7)  # u_nom - C dq
        self._X = np.zeros((14, 4))
        self._h_links: dict[tuple[tuple[str, ...], bytes], tuple[tuple[str, str], ...]] = {}

    def reset(self, inputs: NullspaceFilterInputs | None = None) -> None:
        self.dk_prev = 0.0
        self._Z = None
        self.tank.reset()
        self.fallback.counter.reset()

    @property
    def fallback_count(self) -> int:
        return self.fallback.counter.count

    def compute(self, inputs: NullspaceFilterInputs) -> NullspaceFilterOutputs:
        t0 = time.perf_counter()
        c0 = time.thread_time()
        p = self.params
        dyn = inputs.dynamics
        q, dq = inputs.q, inputs.dq
        status, iterations, fell_back = "inactive", 0, False
        k_n = self.k_n if inputs.nullspace_stiffness is None else float(inputs.nullspace_stiffness)
        d_n = self.d_n if inputs.nullspace_damping is None else float(inputs.nullspace_damping)
        # the correction's torque is N^T w^T z with w = [Z dq_err, -v_N], and M^-1 N^T = Z^T / M_N
        # (N = Z M / M_N, Eq. 6 with W = M): every barrier row is a multiple of w,
        # A'_i = -(drho_i^T J_i Z^T / M_N) w (Eq. 34), and only the drive needs a Cholesky solve
        dq_err = inputs.q_desired - q
        rhs = self._rhs
        np.subtract(inputs.tau_nominal + inputs.tau_external, dyn.coriolis, out=rhs)  # u_nom - C dq
        Z, N = np.empty(7), np.empty(7)
        X = self._X  # [[dq, ddq_free, M^-1 N^T, 0], [0, 0, 0, dq]] (RobotCapsules.stacked)
        previous = self._Z
        inertia, v_N, zq = nullspace_drive(
            dyn.J, dyn.M, dq, dq_err, rhs, Z if previous is None else previous, previous is not None, Z, N, X
        )
        if inertia == SINGULAR_JACOBIAN:
            raise ValueError("Jacobian is singular: the null space is not one-dimensional")
        if inertia == INERTIA_NOT_POSITIVE_DEFINITE:
            raise np.linalg.LinAlgError("inertia matrix not positive definite (Cholesky failed)")
        terms = NullspaceTerms(Z, inertia, N, v_N)
        self._Z = Z

        self.capsules.update(q, dq)
        bp = p.barrier
        b_min = math.inf
        try:
            rows_k = self.capsules.barrier_rows(inputs.obstacles, X, bp, p.activation_distance, p.max_rows)
        except ValueError as exc:
            rows_k = np.zeros((0, kern.N_COLUMNS))
            status, fell_back = f"degenerate: {exc}", True
        coef, b_rows = rows_k[:, kern.COEF], rows_k[:, kern.B]  # A'_i = c_i w, b'_i
        if len(rows_k):
            b_min = min(b_rows.tolist())

        # tank row (Eqs. 41-43) and positivity (Eq. 44)
        alpha = nullspace_alpha(k_n, d_n, terms.inertia, abs(zq), p.tank) if k_n > 0.0 else 0.0
        s = v_N - alpha * zq
        eta = self.dt
        dq2 = float(dq_err @ dq_err)
        phi = self.tank.phi
        tank_a0, tank_a1 = 0.5 * dq2, -phi * 0.5 * eta * s * s
        b_T = (
            phi * d_n * 0.5 * eta * s * s
            + 0.5 * self.dk_prev * dq2
            + self.tank.energy
            - p.tank.floor
            - p.tank_margin
        )
        z0 = z1 = 0.0
        active = False
        if not fell_back and (b_T < 0.0 or b_min < 0.0):
            res = self._solve_reduced(coef, b_rows, zq, -v_N, tank_a0, tank_a1, b_T, k_n, d_n)
            iterations = res.iterations
            if res.ok:
                z0, z1 = res.x.tolist()
                status, active = "solved", True
            else:
                status, fell_back = res.status, True
        solve_time = time.perf_counter() - t0
        solve_cpu = time.thread_time() - c0

        if fell_back:
            z0, z1 = self.fallback.variation(k_n, d_n, p.min_gain, status).tolist()
            active = False
        z = np.array([z0, z1])
        if fell_back or active:
            tau = inputs.tau_nominal + terms.N * (z0 * zq - z1 * v_N)
        else:
            tau = inputs.tau_nominal.copy()
        E_D = 0.5 * eta * (d_n + z1) * s * s
        E_K = 0.5 * (z0 - self.dk_prev) * dq2
        booking = self.tank.book(E_D, E_K)
        self.dk_prev = z0
        h = rows_k[:, kern.H].copy()
        rows: tuple[BarrierRow, ...] = ()
        points: tuple[LinkPoint, ...] = ()
        if self.details:
            A_all = np.outer(coef, [zq, -v_N])  # A'_i (Eq. 34)
            G_all = -A_all / rows_k[:, kern.DIST, None]
            rows = tuple(
                BarrierRow(
                    r[kern.H],
                    r[kern.DIST],
                    r[kern.CLEAR],
                    r[kern.V_REL],
                    r[kern.HDOT],
                    G_all[i],
                    A_all[i],
                    r[kern.B],
                )
                for i, r in enumerate(rows_k.tolist())
            )
            points = self._link_points(inputs, rows_k)
        names = tuple(o.shape.name for o in inputs.obstacles)
        pairs = rows_k[:, kern.LINK : kern.OBSTACLE + 1].tobytes()  # (link, obstacle) of each row
        h_links = self._h_links.get((names, pairs))
        if h_links is None:
            if len(self._h_links) >= _H_LINKS_KEPT:
                self._h_links.clear()
            links = self.capsules.links
            h_links = self._h_links[(names, pairs)] = tuple(
                (links[int(li)], names[int(oi)])
                for li, oi in rows_k[:, kern.LINK : kern.OBSTACLE + 1].tolist()
            )
        return NullspaceFilterOutputs(
            tau=tau,
            variation=z,
            stiffness=k_n + z0,
            damping=d_n + z1,
            h=h,
            h_links=h_links,
            h_min=float(h.min()) if h.size else float("inf"),
            surface_distance_min=float(rows_k[:, kern.SURFACE].min()) if len(rows_k) else float("inf"),
            active=active,
            tank=booking,
            qp_status=status,
            qp_iterations=iterations,
            solve_time=solve_time,
            solve_cpu_time=solve_cpu,
            fallback=fell_back,
            nullspace=terms,
            points=points,
            rows=rows,
        )

    def _solve_reduced(
        self,
        coef: np.ndarray | list[float],
        b: np.ndarray | list[float],
        w0: float,
        w1: float,
        tank_a0: float,
        tank_a1: float,
        b_T: float,
        k_n: float,
        d_n: float,
    ) -> QPResult:
        """The QP of Eq. 45 with its barrier rows ``c_i w^T z <= b_i`` merged, exactly.

        All barrier rows are multiples of ``w`` (see :meth:`compute`), so with ``w_hat = w / |w|``
        they are equivalent to ``w_hat^T z <= min_{c_i > 0} b_i / (c_i |w|)`` and
        ``-w_hat^T z <= min_{c_i < 0} b_i / (|c_i| |w|)``: at most two unit rows, plus the tank row
        (scaled to unit norm) and the two positivity rows of Eq. 44. Scaling a row by a positive
        number does not change the feasible set, so this is the same QP; unit rows keep proxsuite's
        fixed preconditioner adequate. A row no ``z`` can change (``|row| <= 1e-12``) is dropped
        when satisfied and makes the QP infeasible when violated beyond the tolerance. The solution
        is checked against every original row. The merging and the check are compiled
        (:func:`~pandahrc.safety.nullspace_kernel.merged_rows`,
        :func:`~pandahrc.safety.nullspace_kernel.original_violation`).
        """
        p = self.params
        tol = p.constraint_tolerance
        coef_a = np.asarray(coef, dtype=float)
        b_a = np.asarray(b, dtype=float)
        wn = math.hypot(w0, w1)
        tank_n = math.hypot(tank_a0, tank_a1)
        k_gap, d_gap = k_n - p.min_gain, d_n - p.min_gain
        C, u = self._C, self._u
        m, stuck = merged_rows(
            coef_a, b_a, w0, w1, wn, tank_a0, tank_a1, tank_n, b_T, k_gap, d_gap, _ZERO_ROW, C, u
        )
        if stuck > tol:
            return QPResult(np.zeros(2), "primal_infeasible", 0, stuck, False)
        res = self.qp.solve(C[:m], u[:m], tolerance=tol)
        if not res.ok:
            return res
        z0, z1 = res.x.tolist()
        violation = original_violation(coef_a, b_a, w0, w1, z0, z1, tank_a0, tank_a1, b_T, k_gap, d_gap)
        if violation > tol:
            return QPResult(res.x, "violation", res.iterations, violation, False)
        return QPResult(res.x, res.status, res.iterations, violation, True)

    def _link_points(self, inputs: NullspaceFilterInputs, rows: np.ndarray) -> tuple[LinkPoint, ...]:
        """The evaluated closest points as :class:`LinkPoint` (reporting only, after the QP)."""
        if not len(rows):
            return ()
        links = self.capsules.links
        names = [o.shape.name for o in inputs.obstacles]
        link_idx = rows[:, kern.LINK].astype(int).tolist()
        point = rows[:, kern.POINT]
        Jp = self.capsules.point_jacobians(link_idx, point)
        motion = rows[:, kern.MOTION].reshape(-1, 3, 4)
        rho_o = point - rows[:, kern.DELTA]
        return tuple(
            LinkPoint(
                links[li],
                names[int(rows[i, kern.OBSTACLE])],
                point[i].copy(),
                rho_o[i],
                float(rows[i, kern.RADIUS]),
                float(rows[i, kern.SURFACE]),
                Jp[i],
                motion[i, :, 3].copy(),
                motion[i, :, 0].copy(),
            )
            for i, li in enumerate(link_idx)
        )
