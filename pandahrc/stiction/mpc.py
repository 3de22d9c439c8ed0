"""Point-to-point joint trajectory MPC with a shrinking horizon (Paper I Sec. 2.1, Eqs. 5-14).

Per joint (the seven chains are decoupled, so the 21-state problem of the paper splits into
seven identical-structure QPs with 25 variables each, solved by seven proxsuite solvers created
once and warm-started):

- sampling period ``h = (T_F - t_k) / H`` (Eq. 14), model Eqs. 7-9;
- decision variables ``U_k = [u_k .. u_{k+H-1}]`` (jerk nodes). The FOH needs one more node,
  ``u_{k+H}``, to define ``x_{k+H}`` (Eq. 9); we set it to 0 — after ``T_F`` the joint rests at
  the goal, so the interpolated jerk ends at zero (our reading of the paper's index ranges);
- the initial state ``x_k`` is given (from :mod:`pandahrc.stiction.initial_state`), so
  ``zeta_k = x_k - D u_k`` (Eq. 9) and ``x_j = A^{j-k} x_k + M_j U_k``;
- cost Eq. 10 ``sum_{j=k+1}^{k+H} x_j^T Q x_j + sum_{j=k}^{k+H-1} u_j^T R u_j`` with
  ``Q = diag(0, 1, 1)`` and ``R = 0.001`` per joint (Sec. 3.1);
- hard terminal constraint Eq. 11 ``x_{k+H} = [q_F, 0, 0]``;
- bounds Eqs. 12-13: ``|u| <= dddq_max`` and position/velocity/acceleration boxes at the
  nodes ``k+1 .. k+H-1`` (:class:`pandahrc.stiction.bounds.JointBounds`). Bounds that the
  initial state itself violates are widened to include it (a plan may never need more than
  the robot already does), otherwise the problem would be infeasible from the first node.

Numerics: the variables are scaled to ``w = u T^3`` (``T = H h``) and the velocity and
acceleration rows by ``T`` and ``T^2`` so the problem stays well conditioned from T = 10 s
down to the last 0.1 s metaperiod (h = 4 ms).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import proxsuite

from pandahrc.stiction.bounds import JointBounds
from pandahrc.stiction.foh import foh_model
from pandahrc.stiction.plan import JointPlan


@dataclass(frozen=True)
class MpcSettings:
    """Paper I Sec. 3.1 values by default."""

    horizon: int = 25  # H
    metaperiod: float = 0.1  # re-solve period [s]
    state_weight: tuple[float, float, float] = (0.0, 1.0, 1.0)  # diag of Q~ on [q, dq, ddq]
    input_weight: float = 1e-3  # R per joint
    min_remaining: float = 0.05  # no re-solve when T_F - t_k is below this [s]
    eps_abs: float = 1e-9  # proxsuite absolute tolerance (scaled problem)
    max_iter: int = 2000

    def validate(self) -> None:
        if self.horizon < 2:
            raise ValueError(f"horizon must be >= 2, got {self.horizon}")
        if not self.metaperiod > 0.0:
            raise ValueError(f"metaperiod must be > 0, got {self.metaperiod}")
        if min(self.state_weight) < 0.0 or self.input_weight <= 0.0:
            raise ValueError("Q must be positive semi-definite and R positive definite")


class SolveRequest(NamedTuple):
    """One MPC problem: start the new plan at ``t_k`` from ``x0``, reach ``goal`` at ``t_final``."""

    t_k: float  # plan start [s]
    x0: np.ndarray  # (3, 7) initial state [q; dq; ddq] at t_k
    goal: np.ndarray  # (7,) q_F [rad]
    t_final: float  # T_F [s]
    bounds: JointBounds
    generation: int = 0  # bumped on every mode/goal change; stale answers are discarded


class MpcSolution(NamedTuple):
    request: SolveRequest
    plan: JointPlan | None  # None unless every joint solved
    status: str  # "solved" or the first failing proxsuite status
    solve_time: float  # wall time of matrix build + the seven solves [s]
    iterations: int  # proxsuite iterations summed over joints
    terminal_residual: float  # max |x_H - x_goal| over joints (q [rad], dq, ddq) of the plan


class _Prediction(NamedTuple):
    powers: np.ndarray  # (H+1, 3, 3) A^j
    M: np.ndarray  # (H+1, 3, H) x_j = A^j x0 + M_j U


def prediction_matrices(h: float, horizon: int) -> _Prediction:
    """``x_j = A^j x_0 + M_j U`` for j = 0..H from Eqs. 7 and 9 with ``u_H = 0``.

    Coefficient of ``u_i`` in ``x_j``: ``[i < j] A^{j-1-i} B - [i = 0] A^j D + [i = j] D``.
    """
    m = foh_model(h)
    H = horizon
    powers = np.empty((H + 1, 3, 3))
    powers[0] = np.eye(3)
    for j in range(1, H + 1):
        powers[j] = powers[j - 1] @ m.A
    AB = powers[:, :, :] @ m.B  # (H+1, 3): A^p B
    M = np.zeros((H + 1, 3, H))
    for j in range(H + 1):
        for i in range(min(j, H)):
            M[j, :, i] = AB[j - 1 - i]
        M[j, :, 0] -= powers[j] @ m.D
        if j < H:
            M[j, :, j] += m.D
    return _Prediction(powers, M)


class TrajectoryMPC:
    """Seven warm-started proxsuite QPs (one per joint). Not thread-safe: one owner thread."""

    def __init__(self, settings: MpcSettings | None = None) -> None:
        self.settings = settings or MpcSettings()
        self.settings.validate()
        H = self.settings.horizon
        self.n_in = 3 * (H - 1)
        self._qps = [proxsuite.proxqp.dense.QP(H, 3, self.n_in, box_constraints=True) for _ in range(7)]
        for qp in self._qps:
            qp.settings.eps_abs = self.settings.eps_abs
            qp.settings.eps_rel = 0.0
            qp.settings.max_iter = self.settings.max_iter
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.settings.verbose = False
        self._initialised = False
        self.solve_times: list[float] = []
        self.cold_retries = 0  # solves repeated without warm start

    def solve(self, request: SolveRequest) -> MpcSolution:
        """Build and solve the problem of ``request`` (Eqs. 10-14)."""
        t_start = time.perf_counter()
        s = self.settings
        H = s.horizon
        remaining = request.t_final - request.t_k
        if not remaining > 0.0:
            raise ValueError(f"T_F {request.t_final} must be after t_k {request.t_k}")
        x0 = np.asarray(request.x0, dtype=float)
        goal = np.asarray(request.goal, dtype=float)
        b = request.bounds
        if x0.shape != (3, 7) or goal.shape != (7,):
            raise ValueError("x0 must be (3, 7) and goal (7,)")
        if np.any(goal < b.q_min) or np.any(goal > b.q_max):
            raise ValueError(f"goal {goal.round(4).tolist()} outside the MPC position bounds")
        h = remaining / H  # Eq. 14
        T = remaining
        pred = prediction_matrices(h, H)
        scale_u = T**3  # u = w / scale_u
        row = np.array([1.0, T, T * T])
        Qd = np.asarray(s.state_weight, dtype=float)

        # cost (Eq. 10) in w, shared by all joints
        Ms = pred.M[1:] / scale_u  # (H, 3, H)
        hess = np.einsum("jki,k,jkl->il", Ms, Qd, Ms) + (s.input_weight / scale_u**2) * np.eye(H)
        norm = 1.0 / float(np.max(np.diag(hess)))
        hess *= norm
        free = np.einsum("jab,bn->jan", pred.powers, x0)  # (H+1, 3, 7) free response A^j x0
        grad = norm * np.einsum("jki,k,jkn->ni", Ms, Qd, free[1:])  # (7, H)

        # terminal constraint (Eq. 11), rows scaled
        A_eq = Ms[-1] * row[:, None]
        x_goal = np.zeros((3, 7))
        x_goal[0] = goal
        b_eq = (x_goal - free[H]) * row[:, None]  # (3, 7)

        # state bounds (Eq. 13) at nodes 1..H-1, widened to contain x0
        lo = np.stack(
            [
                np.minimum(b.q_min, x0[0]),
                -np.maximum(b.dq_max, np.abs(x0[1])),
                -np.maximum(b.ddq_max, np.abs(x0[2])),
            ]
        )  # (3, 7)
        hi = np.stack(
            [
                np.maximum(b.q_max, x0[0]),
                np.maximum(b.dq_max, np.abs(x0[1])),
                np.maximum(b.ddq_max, np.abs(x0[2])),
            ]
        )
        C = (Ms[:-1] * row[None, :, None]).reshape(self.n_in, H)
        l_in = ((lo[None] - free[1:H]) * row[None, :, None]).reshape(self.n_in, 7)
        u_in = ((hi[None] - free[1:H]) * row[None, :, None]).reshape(self.n_in, 7)
        box = b.dddq_max * scale_u  # (7,)

        status = "solved"
        iterations = 0
        U = np.zeros((H + 1, 7))
        for i, qp in enumerate(self._qps):
            args = dict(
                H=hess,
                g=grad[i],
                A=A_eq,
                b=b_eq[:, i],
                C=C,
                l=l_in[:, i],
                u=u_in[:, i],
                l_box=-np.full(H, box[i]),
                u_box=np.full(H, box[i]),
            )
            if self._initialised:
                qp.update(**args, update_preconditioner=True)
            else:
                qp.init(**args)
            qp.solve()
            if qp.results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
                # a warm start from the last solved problem (other h, other scaling) can produce a bogus
                # infeasibility certificate after one iteration: retry from the equality-constrained guess
                self.cold_retries += 1
                qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
                qp.solve()
                qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            info = qp.results.info
            iterations += int(info.iter)
            if info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED and status == "solved":
                status = str(info.status).split(".")[-1]
            U[:H, i] = qp.results.x / scale_u
        self._initialised = True
        plan = None
        residual = float("inf")
        if status == "solved":
            plan = JointPlan.from_inputs(request.t_k, h, x0, U, goal)
            residual = float(np.max(np.abs(plan.x[-1] - x_goal)))
        elapsed = time.perf_counter() - t_start
        self.solve_times.append(elapsed)
        return MpcSolution(request, plan, status, elapsed, iterations, residual)
