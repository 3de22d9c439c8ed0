"""The MPVI optimization problem (Paper VI Eq. 44) in the error variables of Eqs. 56-62, on proxsuite.

Decision variable: ``U_tilde = U^r - U`` (Eq. 56), the deviation of the effective input from the
predicted human force ``U^r`` (Eq. 46), stacked per modal axis (``m h`` values). The reference
behaviour ``X^r`` (Eq. 47) is the impedance response to ``U^r`` from the current state, so
``x_tilde_k = 0`` and, with Eq. 60, ``X_tilde = M_p U_tilde``:

    min  U_tilde^T (M_p^T Q_p M_p + R_p) U_tilde                              (Eqs. 57, 61-62)
    s.t. h_lin,j(X^r_j) + n_j^T V [(M_p U_tilde)_pos,j + (M_p U_tilde)_vel,j / gamma] >= 0,  j = 1..h
                                                                              (Eqs. 43, 51-55, 58-59)

with ``h_lin,j`` the linearized barrier of :mod:`pandahrc.mpvi.barrier` (Eq. 36) and ``n_j`` the
unit normal of step j's linearization ray. The Hessian is block diagonal (one ``h x h`` block per
modal axis) and each constraint row is ``-n_j^T V`` times the Toeplitz rows ``(P + V/gamma)_j``.

Current-state row (an addition to Eq. 43, ``instant_constraint``): Eq. 43 samples the state every
``T_s = 0.1 s`` while the QP is re-solved every 1 ms, so nothing constrains the state between
``t_k`` and ``t_k + T_s``; the receding horizon can then hover inside the sphere with a plan that
"will be outside in 0.1 s". One more row per obstacle keeps the Eq. 36 variable
``psi = h + h_dot / gamma`` (linearized at the current ray, where ``h_lin = h`` of Eq. 25) from
decreasing faster than ``gamma_0 (psi - margin)`` under the first input:
``n^T rho_dot + n^T rho_ddot / gamma + gamma_0 (psi - margin) >= 0``,
``rho_ddot = W (F_ref + u^r_0) - W V u_tilde_0``
(conservative: ``h_ddot = n^T rho_ddot + |rho_dot_tangential|^2 / |rho - rho_obs| >= n^T rho_ddot``).
A model error ``da`` [m/s^2] of the acceleration along ``n`` leaves ``h >= margin - da / (gamma gamma_0)``
in steady state, hence the small ``margin`` (1 mm) and ``gamma_0 = 100/s`` by default.

If ``U_tilde = 0`` is feasible it is optimal (zero gradient, positive definite Hessian): the
solver is skipped (status ``UNCONSTRAINED``, the reference impedance behaviour). Rows are scaled
to unit norm (same feasible set, better conditioned). The proxsuite QP is created once per
dimension set and warm-started from its previous result; a failed warm-started solve is retried
once from no initial guess (a distant warm start can end in a false infeasibility certificate). The condensed
matrices and the Hessian depend on the modal mobilities only; they are rebuilt when a
mobility changed by more than ``model_tolerance`` (relative) since the last build (0: every call).

The effective input during the current control period is ``u_0 = u^r_0 - u_tilde_0``: the force
added to the reference impedance force is ``-V u_tilde_0`` ("first input applied").
"""

from __future__ import annotations

import math
import time
from enum import IntEnum
from typing import NamedTuple

import numpy as np
import proxsuite

from pandahrc.mpvi.impedance_model import ModalModel
from pandahrc.mpvi.prediction import CondensedPrediction, Prediction

_INF = 1e20
_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
_PRIMAL_INFEASIBLE = proxsuite.proxqp.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE


class QpStatus(IntEnum):
    SOLVED = 0  # proxsuite solved Eq. 44 with active constraints
    UNCONSTRAINED = 1  # U_tilde = 0 feasible, hence optimal: reference impedance behaviour
    INFEASIBLE = 2  # proxsuite reported primal infeasibility -> fallback
    NOT_CONVERGED = 3  # iteration limit or other failure -> fallback
    ONE_STEP = 4  # the command came from the 1-step law (the baseline)


class MpviSolution(NamedTuple):
    correction: np.ndarray  # (m,) -V u_tilde_0: force added to the reference impedance force [N]
    status: QpStatus
    iterations: int  # proxsuite iterations (0 when skipped)
    solve_time: float  # wall time of qp.init/update + qp.solve [s] (0 when skipped)
    reference_positions: np.ndarray  # (h, m) rho^r_{k+j} of the reference behaviour X^r, j = 1..h [m]
    modal_deviation: np.ndarray  # (m, h) U_tilde per modal axis [N] (zeros when skipped / failed)


class MpviProblem:
    """Eq. 44 for ``dim`` axes, horizon ``h``, ``n_obstacles`` spheres (h rows + 1 current-state row each)."""

    def __init__(
        self,
        dim: int,
        horizon: int,
        step: float,
        n_obstacles: int,
        *,
        q_position: float = 1.0,
        q_velocity: float = 1.0,
        r_input: float = 0.1,
        gamma: float = 5.0,
        max_correction: float = math.inf,
        eps: float = 1e-6,
        max_iter: int = 100,
        instant_constraint: bool = True,
        instant_gain: float | None = None,
        instant_margin: float = 0.0,
        model_tolerance: float = 0.0,
    ) -> None:
        self.dim, self.horizon, self.step = int(dim), int(horizon), float(step)
        self.n_obstacles = int(n_obstacles)
        self.instant = bool(instant_constraint)
        self.instant_gain = instant_gain  # decay rate of psi allowed by the current-state row; None: gamma
        self.instant_margin = float(instant_margin)  # the current-state row keeps psi >= this [m]
        self.model_tolerance = float(model_tolerance)
        self.prediction = CondensedPrediction(horizon, step)
        self.q_position = self.q_velocity = self.r_input = self.gamma = 0.0
        self.set_weights(q_position, q_velocity, r_input, gamma)
        h = self.horizon
        n = self.dim * h
        self.rows_per_obstacle = h + (1 if self.instant else 0)
        n_in = self.n_obstacles * self.rows_per_obstacle
        self.box = math.isfinite(max_correction)
        self.max_correction = float(max_correction)
        self._qp: proxsuite.proxqp.dense.QP | None = None
        if n_in > 0:
            self._qp = proxsuite.proxqp.dense.QP(n, 0, n_in, self.box)
            s = self._qp.settings
            s.eps_abs = float(eps)
            s.eps_rel = 0.0
            s.max_iter = int(max_iter)
            s.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            s.verbose = False
        self._initialized = False
        self._H4 = np.zeros((self.dim, h, self.dim, h))
        self._H = self._H4.reshape(n, n)
        self._axes = np.arange(self.dim)
        self._g = np.zeros(n)
        self._lower = np.full(n_in, -_INF)
        self._C = np.zeros((n_in, n))
        self._upper = np.zeros(n_in)
        self._box_l = np.full(n, -self.max_correction) if self.box else None
        self._box_u = np.full(n, self.max_correction) if self.box else None
        self._eye = np.eye(h)
        self._pred: Prediction | None = None
        self._PV = np.zeros((self.dim, 2 * h, h))
        self._alpha2 = np.zeros((self.dim, 2 * h))
        self._beta2 = np.zeros((self.dim, 2 * h))
        self._zero = np.zeros((self.dim, h))
        self._instant_rows = np.zeros((max(self.n_obstacles, 1), self.dim))
        self._S_t: np.ndarray | None = None
        self._built_for: np.ndarray | None = None
        self._hessian_dirty = True
        self.builds = 0  # condensed-matrix rebuilds so far
        self.retries = 0  # cold restarts after a failed warm-started solve
        self.last_build_time = 0.0  # wall time of the last condensed-matrix build [s] (0: cached)
        # set to a list to record (H, C, u) of every solved problem (benchmarks)
        self.recorded: list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None

    def set_weights(self, q_position: float, q_velocity: float, r_input: float, gamma: float) -> None:
        """Cost weights and gamma (same dimensions: no new solver)."""
        new = (float(q_position), float(q_velocity), float(r_input), float(gamma))
        if new != (self.q_position, self.q_velocity, self.r_input, self.gamma):
            self.q_position, self.q_velocity, self.r_input, self.gamma = new
            self._built_for = None

    def condensed(self, model: ModalModel) -> Prediction:
        """Eq. 50 for ``model`` (cached while the mobilities stay within ``model_tolerance``)."""
        lam = model.mobility
        self.last_build_time = 0.0
        cached = self._built_for is not None and self._pred is not None and self.model_tolerance > 0.0
        if cached and np.all(np.abs(lam - self._built_for) <= self.model_tolerance * self._built_for):
            return self._pred
        t0 = time.perf_counter()
        pred = self.prediction.build(model)
        self._pred = pred
        self._S_t = (pred.position + pred.velocity / self.gamma).transpose(1, 0, 2)  # (h, m, h)
        self._PV = np.concatenate([pred.position, pred.velocity], axis=1)  # (m, 2h, h)
        self._alpha2 = np.concatenate([pred.alpha[:, 1:], pred.alpha[:, 1:]], axis=1)  # (m, 2h)
        self._beta2 = np.concatenate([pred.beta[:, 1:], pred.beta[:, 1:]], axis=1)
        self._built_for = lam.copy()
        self._hessian_dirty = True
        self.builds += 1
        self.last_build_time = time.perf_counter() - t0
        return pred

    def hessian(self, pred: Prediction) -> np.ndarray:
        """``F = M_p^T Q_p M_p + R_p`` (Eq. 62), block diagonal over the modal axes: (m h, m h)."""
        P, V = pred.position, pred.velocity
        Pt = P.transpose(0, 2, 1)
        blocks = (
            self.q_position * (Pt @ P)
            + self.q_velocity * (V.transpose(0, 2, 1) @ V)
            + self.r_input * self._eye
        )
        self._H4[self._axes, :, self._axes, :] = blocks
        self._hessian_dirty = False
        return self._H

    def solve(
        self,
        model: ModalModel,
        rho: np.ndarray,
        rho_dot: np.ndarray,
        ref_positions: np.ndarray,
        ref_velocities: np.ndarray,
        force_prediction: np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray,
        linearize_at: np.ndarray | None,
    ) -> MpviSolution:
        """One solve of Eq. 44.

        ``rho``, ``rho_dot``: current position and velocity (m,); ``ref_positions``/``ref_velocities``:
        ``rho_d``, ``rho_d_dot`` at ``t_k + j T``, j = 0..h (h + 1, m); ``force_prediction``: ``U^r`` =
        predicted external force at ``t_k + j T``, j = 0..h-1 (h, m); ``centers`` (n_obs, m), ``radii``
        (n_obs,): safety spheres; ``linearize_at`` (h, m): positions whose rays define step j's tangent
        plane (None: the reference prediction ``X^r``).
        """
        h, gamma = self.horizon, self.gamma
        V = model.basis
        pred = self.condensed(model)
        e_p = ref_positions[0] - rho
        e_v = ref_velocities[0] - rho_dot
        # reference behaviour X^r (Eq. 47): N_p x_k + M_p U^r, per modal axis (positions and velocities)
        p0 = (V.T @ e_p)[:, None]
        v0 = (V.T @ e_v)[:, None]
        forced = (self._PV @ (force_prediction @ V).T[:, :, None])[:, :, 0]  # (m, 2h)
        free = self._alpha2 * np.concatenate([p0, v0], axis=1).repeat(h, axis=1)
        free += self._beta2 * np.concatenate(
            [v0, -pred.a[:, None] * p0 - pred.b[:, None] * v0], axis=1
        ).repeat(h, axis=1)
        eps = (free + forced).T @ V.T  # (2h, m): modal -> base axes
        rho_r = ref_positions[1:] - eps[:h]  # (h, m) absolute positions of X^r
        w_r = rho_r + (ref_velocities[1:] - eps[h:]) / gamma  # impedance variable rho + rho_dot/gamma
        zero = self._zero
        if self._qp is None:
            return MpviSolution(np.zeros(self.dim), QpStatus.UNCONSTRAINED, 0, 0.0, rho_r, zero)
        lin = rho_r if linearize_at is None else linearize_at
        rows = self.rows_per_obstacle
        normals_all = []
        for o in range(self.n_obstacles):
            c = centers[o]
            e = lin - c
            normals = e / np.maximum(np.sqrt((e * e).sum(axis=1)), 1e-12)[:, None]  # (h, m)
            normals_all.append(normals)
            lo = o * rows
            self._upper[lo : lo + h] = ((w_r - c) * normals).sum(axis=1) - radii[o]
            if self.instant:
                r = rho - c
                dist = max(math.sqrt(float(r @ r)), 1e-12)
                n0 = r / dist
                f_ref = model.stiffness * e_p + model.damping * e_v + force_prediction[0]
                n0V = n0 @ V
                vn = float(n0 @ rho_dot)
                psi = dist - radii[o] - self.instant_margin + vn / gamma
                g0 = gamma if self.instant_gain is None else self.instant_gain
                # n0^T W (F_ref + u^r_0) = (n0^T V) diag(lambda) (V^T (F_ref + u^r_0))
                self._upper[lo + h] = vn + float(n0V @ (model.mobility * (V.T @ f_ref))) / gamma + g0 * psi
                self._instant_rows[o] = n0V * model.mobility / gamma
        if float(self._upper.min()) >= 0.0:
            return MpviSolution(np.zeros(self.dim), QpStatus.UNCONSTRAINED, 0, 0.0, rho_r, zero)
        St = self._S_t
        n_var = self.dim * h
        for o, normals in enumerate(normals_all):
            lo = o * rows
            self._C[lo : lo + h] = -((normals @ V)[:, :, None] * St).reshape(h, n_var)
            if self.instant:
                self._C[lo + h, 0::h] = self._instant_rows[o]
        scale = 1.0 / np.maximum(np.sqrt(np.einsum("ij,ij->i", self._C, self._C)), 1e-12)  # unit rows
        self._C *= scale[:, None]
        self._upper *= scale
        qp = self._qp
        new_H = self._hessian_dirty
        H = self.hessian(pred) if new_H else self._H
        if self.recorded is not None:
            self.recorded.append((H.copy(), self._C.copy(), self._upper.copy()))
        t0 = time.perf_counter()
        if new_H:
            if not self._initialized:
                qp.init(H, self._g, None, None, self._C, self._lower, self._upper, self._box_l, self._box_u)
                self._initialized = True
            else:
                qp.update(H=H, C=self._C, u=self._upper, update_preconditioner=False)
        elif not self._initialized:
            qp.init(self._H, self._g, None, None, self._C, self._lower, self._upper, self._box_l, self._box_u)
            self._initialized = True
        else:
            qp.update(C=self._C, u=self._upper, update_preconditioner=False)
        qp.solve()
        info = qp.results.info
        iters = int(info.iter)
        if info.status != _SOLVED:
            # a warm start from a distant previous result can end in a false infeasibility
            # certificate: retry once from no initial guess before declaring a failure
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
            qp.solve()
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            info = qp.results.info
            iters += int(info.iter)
            self.retries += 1
        solve_time = time.perf_counter() - t0
        if info.status != _SOLVED:
            status = QpStatus.INFEASIBLE if info.status == _PRIMAL_INFEASIBLE else QpStatus.NOT_CONVERGED
            return MpviSolution(np.zeros(self.dim), status, iters, solve_time, rho_r, zero)
        Ut = qp.results.x.reshape(self.dim, h)
        return MpviSolution(-(V @ Ut[:, 0]), QpStatus.SOLVED, iters, solve_time, rho_r, Ut)

    def planned_positions(self, model: ModalModel, solution: MpviSolution) -> np.ndarray:
        """``rho_{k+j}`` (h, m) of the optimal plan: ``rho_d - (X^r - M_p U_tilde)`` (Eqs. 49, 56)."""
        pred = self._pred if self._pred is not None else self.prediction.build(model)
        dp = (pred.position @ solution.modal_deviation[:, :, None])[:, :, 0]
        return solution.reference_positions + dp.T @ model.basis.T

    def reset(self) -> None:
        """Forget the warm start (the next solve re-initializes the solver)."""
        self._initialized = False
        self._hessian_dirty = True
