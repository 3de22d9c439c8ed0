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

Pass-through: when ``z = 0`` satisfies every row the QP optimum is ``z = 0`` exactly and the
nominal torque is returned unchanged (the solver is not run). The tank books, every step,
``E_D = eta/2 (d_n + dd_n) (v_N - alpha Z dq)^2`` (Eq. 39) and
``E_K = 1/2 (dk_n(t_f) - dk_n(t_s)) |dq|^2`` (Eq. 40) with ``alpha`` of Eq. 19.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dposv

from pandahrc.control.base import ControlLaw
from pandahrc.model.dynamics import Dynamics
from pandahrc.safety.barrier import BarrierRow, braking_barrier
from pandahrc.safety.capsules import LinkPoint, RobotCapsules
from pandahrc.safety.energy_tank import EnergyTank, TankUpdate, nullspace_alpha
from pandahrc.safety.fallback import NullspaceShutdownFallback
from pandahrc.safety.nullspace_coordinates import NullspaceTerms, nullspace_terms
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import FallbackParameters, NullspaceFilterParameters
from pandahrc.safety.qp_solver import RecordedProblem, WarmStartedQP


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
    points: tuple[LinkPoint, ...]  # the evaluated closest points
    rows: tuple[BarrierRow, ...]  # their barrier rows (in z)


class NullspaceSafetyFilter(ControlLaw[NullspaceFilterInputs, NullspaceFilterOutputs]):
    """Paper V's SCBF filter on the null-space stiffness and damping."""

    def __init__(
        self,
        params: NullspaceFilterParameters | None = None,
        capsules: RobotCapsules | None = None,
        fallback: FallbackParameters | None = None,
        dt: float = 1e-3,
        record: list[RecordedProblem] | None = None,
    ) -> None:
        self.params = params or NullspaceFilterParameters()
        self.params.check()
        self.capsules = capsules or RobotCapsules()
        self.dt = dt
        self.k_n = float(self.params.nullspace_stiffness)
        self.d_n = float(self.params.damping_value())
        self.tank = EnergyTank(self.params.tank)
        self.fallback = NullspaceShutdownFallback(fallback)
        beta = self.params.beta
        self.H = np.diag([1.0, beta * beta])
        self.n_rows = self.params.max_rows + 3
        self.qp = WarmStartedQP(self.H, self.n_rows, record=record, update_preconditioner=True)
        self._C = np.zeros((self.n_rows, 2))
        self._u = np.zeros(self.n_rows)
        self.dk_prev = 0.0
        self._Z: np.ndarray | None = None
        self._rhs = np.zeros((7, 3))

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
        terms = nullspace_terms(dyn.J, dyn.M, dq, self._Z)
        self._Z = terms.Z
        dq_err = inputs.q_desired - q
        zq = float(terms.Z @ dq_err)
        v_N = terms.velocity
        u_nom = inputs.tau_nominal + inputs.tau_external
        B = np.outer(terms.N, [zq, -v_N])  # dtau per unit z (7, 2)
        rhs = self._rhs
        rhs[:, 0] = u_nom - dyn.coriolis
        rhs[:, 1:] = B
        _, x, info = dposv(dyn.M, rhs)  # M^-1 [u_nom - C dq, B] (Cholesky)
        if info != 0:
            raise np.linalg.LinAlgError(f"inertia matrix not positive definite (dposv info {info})")
        ddq_free = x[:, 0]
        ddq_per_z = x[:, 1:]

        self.capsules.update(q, dq)
        points: list[LinkPoint] = []
        for obs in inputs.obstacles:
            points.extend(self.capsules.closest_points(obs, dq, p.activation_distance))
        if len(points) > p.max_rows:
            points.sort(key=lambda lp: lp.surface_distance)
            points = points[: p.max_rows]
        rows: list[BarrierRow] = []
        obstacles = {o.name: o for o in inputs.obstacles}
        bp = p.barrier
        try:
            for lp in points:
                obs = obstacles[lp.obstacle]
                rows.append(
                    braking_barrier(
                        lp.point - lp.obstacle_point,
                        lp.velocity - obs.velocity,
                        lp.jacobian @ ddq_free + lp.drift - obs.acceleration,
                        lp.jacobian @ ddq_per_z,
                        bp,
                        bp.safety_distance + lp.radius + obs.radius,
                    )
                )
        except ValueError as exc:
            status, fell_back = f"degenerate: {exc}", True

        # tank row (Eqs. 41-43) and positivity (Eq. 44)
        alpha = nullspace_alpha(k_n, d_n, terms.inertia, abs(zq), p.tank) if k_n > 0.0 else 0.0
        s = v_N - alpha * zq
        eta = self.dt
        dq2 = float(dq_err @ dq_err)
        phi = self.tank.phi
        A_T = np.array([0.5 * dq2, -phi * 0.5 * eta * s * s])
        b_T = (
            phi * d_n * 0.5 * eta * s * s
            + 0.5 * self.dk_prev * dq2
            + self.tank.energy
            - p.tank.floor
            - p.tank_margin
        )
        k = len(rows)
        z = np.zeros(2)
        active = False
        if not fell_back and (b_T < 0.0 or any(r.b < 0.0 for r in rows)):
            C, u = self._C, self._u
            for i, r in enumerate(rows):
                C[i] = r.A
                u[i] = r.b
            C[k] = A_T
            u[k] = b_T
            C[k + 1] = (-1.0, 0.0)
            u[k + 1] = k_n - p.min_gain
            C[k + 2] = (0.0, -1.0)
            u[k + 2] = d_n - p.min_gain
            res = self.qp.solve(C[: k + 3], u[: k + 3], tolerance=p.constraint_tolerance)
            iterations = res.iterations
            if res.ok:
                z, status, active = res.x, "solved", True
            else:
                status, fell_back = res.status, True
        solve_time = time.perf_counter() - t0
        solve_cpu = time.thread_time() - c0

        if fell_back:
            z = self.fallback.variation(k_n, d_n, p.min_gain, status)
            active = False
        if fell_back or active:
            tau = inputs.tau_nominal + B @ z
        else:
            tau = inputs.tau_nominal.copy()
        dk, dd = float(z[0]), float(z[1])
        E_D = 0.5 * eta * (d_n + dd) * s * s
        E_K = 0.5 * (dk - self.dk_prev) * dq2
        booking = self.tank.book(E_D, E_K)
        self.dk_prev = dk
        h = np.array([r.h for r in rows])
        return NullspaceFilterOutputs(
            tau=tau,
            variation=z,
            stiffness=k_n + dk,
            damping=d_n + dd,
            h=h,
            h_links=tuple((lp.link, lp.obstacle) for lp in points),
            h_min=float(h.min()) if k else float("inf"),
            surface_distance_min=min((lp.surface_distance for lp in points), default=float("inf")),
            active=active,
            tank=booking,
            qp_status=status,
            qp_iterations=iterations,
            solve_time=solve_time,
            solve_cpu_time=solve_cpu,
            fallback=fell_back,
            nullspace=terms,
            points=tuple(points),
            rows=tuple(rows),
        )
