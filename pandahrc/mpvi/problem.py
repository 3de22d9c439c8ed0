"""The MPVI optimization problem (Paper VI Eq. 44) in the error variables of Eqs. 56-62, on proxsuite or daqp.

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
dimension set, ``update``-d with the new rows and bounds (the Hessian only after a model change)
and warm-started from the last solution and its inequality duals, both rounded to the grid below
and passed to ``solve`` explicitly (cold after a set-up or a failure); a failed warm-started
solve is retried once from no initial guess (a distant warm start can end in a false
infeasibility certificate).

Cost per call (structure used): ``X^r`` for all h steps, positions and impedance variable, is one
(2 h m) x ((2 + h) m) matrix-vector product of the cached map with ``[e_p, e_v, U^r]`` (the
Toeplitz ``M_p``, the closed-form ``N_p`` and the modal basis folded in); the barrier rows are the
cached Toeplitz rows ``-(P + V/gamma)_j`` scaled per modal axis by ``n_j^T V``, and their norms
follow from the cached row norms without forming the rows first.

``solver="daqp"`` solves the same QP with daqp's dual active-set method (Arnström, Bemporad and
Axehill, IEEE TAC 2022) instead: one ``daqp.Model``, created with the problem and set up on the
first solve (again after :meth:`MpviProblem.reset`), ``update``-d with the rows and bounds (the
Hessian after a model change) and solved from its last working set; a failed solve is
retried once from an empty working set. ``max_correction`` becomes daqp's simple bounds (the
first ``m h`` entries of its bounds), its ``primal_tol`` is ``eps``. An active-set solve ends on
the exact minimiser of its working set; proxsuite's solution lies up to its tolerance off it
(``bench mpvi-qp``: up to 7.5e-5 N at ``eps`` 1e-6 on a short recording), so the rounded
solutions below differ by one grid step now and then and a run on daqp has its own digest
(``test/test_mpvi_problem.py``: the same QPs at ``eps`` 1e-10 agree within one step of 1e-8 N).

The effective input during the current control period is ``u_0 = u^r_0 - u_tilde_0``: the force
added to the reference impedance force is ``-V u_tilde_0`` ("first input applied").

The solution is rounded to a grid :data:`QUANTUM_OVER_TOLERANCE` times the solver's absolute
tolerance (1e-4 N with the default ``solver_eps`` 1e-9, far below any force the robot resolves):
proxsuite's dense solve returns results that differ in the last bits for the same problem depending
on where its workspace lands in memory (SIMD alignment), and now and then by up to its solution
error when such a difference moves the iteration at which it stops. Its own warm start from its
previous result (``WARM_START_WITH_PREVIOUS_RESULT``) would carry those bits into the next solve,
and a run's digest would depend on the process (with it, ``mpvi_free_motion``'s γ = 1 run ends in
one of two digests, by one rounding flip thousands of steps in); warm-started from the rounded
solution and duals, every solve in every process starts from the same numbers. That error is not the
tolerance: on 1918 recorded MPVI problems proxsuite's warm-started solutions lie up to ~200-450
``eps_abs`` from the exact ones (daqp's), cold ones up to ~1e4-3e4 ``eps_abs`` (``pandahrc bench
mpvi-qp``). Rounding on a grid coarser than that error makes the command stream independent of both
unless a value lies that close to a rounding boundary, so runs repeat bit for bit in any process
(the scenario digests, ``--via nodes`` against ``--via direct``). A grid below the warm error does
not: at ``solver_eps`` 1e-6 with a 1e-4 N grid (100 ``eps_abs``) the full ``mpvi_guidance`` with the
hand protected gives two digests in two processes.
"""

from __future__ import annotations

import math
import time
from enum import IntEnum
from typing import NamedTuple

import daqp
import numpy as np
import proxsuite

from pandahrc.mpvi.condensing_kernel import build_condensed, condense
from pandahrc.mpvi.impedance_model import ModalModel
from pandahrc.mpvi.prediction import CondensedPrediction, Prediction
from pandahrc.safety.qp_solver import DAQP_INF, DAQP_MAX_ITER, QP_SOLVERS

_INF = 1e20
QUANTUM_OVER_TOLERANCE = 1e5
"""The QP solution's rounding grid in units of the solver's tolerance (see the module docstring)."""
_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
_PRIMAL_INFEASIBLE = proxsuite.proxqp.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE
_NO_GUESS = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
_WARM_START = proxsuite.proxqp.InitialGuess.WARM_START


class QpStatus(IntEnum):
    SOLVED = 0  # the solver solved Eq. 44 with active constraints
    UNCONSTRAINED = 1  # U_tilde = 0 feasible, hence optimal: reference impedance behaviour
    INFEASIBLE = 2  # the solver reported primal infeasibility -> fallback
    NOT_CONVERGED = 3  # iteration limit or other failure -> fallback
    ONE_STEP = 4  # the command came from the 1-step law (the baseline)


class MpviSolution(NamedTuple):
    correction: np.ndarray  # (m,) -V u_tilde_0: force added to the reference impedance force [N]
    status: QpStatus
    iterations: int  # solver iterations (0 when skipped)
    solve_time: float  # wall time of the solver's set-up/update + solve [s] (0 when skipped)
    reference_positions: np.ndarray  # (h, m) rho^r_{k+j} of the reference behaviour X^r, j = 1..h [m]
    modal_deviation: np.ndarray  # (m, h) U_tilde per modal axis [N] (zeros when skipped / failed)


class MpviProblem:
    """Eq. 44 for ``dim`` axes, horizon ``h``, ``n_obstacles`` spheres (h rows + 1 current-state row each).

    Everything that depends on the model only (the condensed matrices, the Hessian, the map from
    the current error and the predicted force to ``X^r``) is built once per model object: pass the
    same :class:`ModalModel` object again and nothing is rebuilt (the controller keeps it while
    ``W`` stays within its ``model_tolerance``). Per call only ``X^r``, the barrier rows and the
    bounds are computed, into preallocated arrays, and the QP is ``update``-d (never re-created).
    """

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
        compiled: bool = True,
        solver: str = "proxsuite",
    ) -> None:
        if solver not in QP_SOLVERS:
            raise ValueError(f"MpviProblem solver must be one of {list(QP_SOLVERS)}, got {solver!r}")
        if (
            int(dim) < 1
            or int(horizon) < 1
            or not (math.isfinite(step) and step > 0.0)
            or int(n_obstacles) < 0
        ):
            raise ValueError(
                f"MpviProblem needs dim >= 1, horizon >= 1, step > 0 s and n_obstacles >= 0, "
                f"got {dim}, {horizon}, {step}, {n_obstacles}"
            )
        self.dim, self.horizon, self.step = int(dim), int(horizon), float(step)
        self.compiled = bool(compiled)  # condensing_kernel.build_condensed and condense (False: numpy)
        self.n_obstacles = int(n_obstacles)
        self.instant = bool(instant_constraint)
        self.instant_gain = instant_gain  # decay rate of psi allowed by the current-state row; None: gamma
        self.instant_margin = float(instant_margin)  # the current-state row keeps psi >= this [m]
        self.prediction = CondensedPrediction(horizon, step)
        self.q_position = self.q_velocity = self.r_input = self.gamma = 0.0
        self._model: ModalModel | None = None  # the model the cached matrices were built for
        self.set_weights(q_position, q_velocity, r_input, gamma)
        m, h = self.dim, self.horizon
        n = m * h
        self.rows_per_obstacle = h + (1 if self.instant else 0)
        n_in = self.n_obstacles * self.rows_per_obstacle
        self.box = math.isfinite(max_correction)
        self.max_correction = float(max_correction)
        self.solver = solver
        self._qp: proxsuite.proxqp.dense.QP | None = None
        self._daqp: daqp.Model | None = None  # created here, set up on the first solve (needs H)
        self._decimals = 0
        if n_in > 0 and solver == "daqp":
            self._daqp = daqp.Model()
            self._daqp.settings = {"primal_tol": float(eps), "iter_limit": DAQP_MAX_ITER}
            self._decimals = max(0, round(-math.log10(QUANTUM_OVER_TOLERANCE * float(eps))))
        elif n_in > 0:
            self._qp = proxsuite.proxqp.dense.QP(n, 0, n_in, self.box)
            s = self._qp.settings
            s.eps_abs = float(eps)
            self._decimals = max(0, round(-math.log10(QUANTUM_OVER_TOLERANCE * float(eps))))
            s.eps_rel = 0.0
            s.max_iter = int(max_iter)
            s.initial_guess = _NO_GUESS  # a warm start is passed to each solve (_solve_qp)
            s.verbose = False
        self._initialized = False
        self._warm: tuple[np.ndarray, np.ndarray] | None = None  # proxsuite: last (x, z), rounded
        # model-dependent (filled by _build)
        self._H4 = np.zeros((m, h, m, h))
        self._H = self._H4.reshape(n, n)
        self._axes = np.arange(m)
        self._eye = np.eye(h)
        self._pred: Prediction | None = None
        # [e_p, e_v, U^r, rho_d_1..h, rho_d_dot_1..h] (base) -> [rho^r; rho^r + rho_dot^r / gamma] (base)
        self._map = np.zeros((2 * h * m, (2 + 3 * h) * m))
        self._neg_St = np.zeros((h, m, h))  # -(P + V/gamma) rows per step j and modal axis
        self._St2 = np.zeros((h, m))  # squared norms of those rows
        self._basis = np.eye(m)
        self._VL = np.zeros((m, m))  # V diag(lambda) / gamma
        self._W_gamma = np.zeros((m, m))  # W / gamma
        self._fref_gains = np.zeros(3)  # [k, d, 1]: F_ref + u^r_0 from [e_p, e_v, u^r_0]
        self._hessian_dirty = True
        self._hessian_filled = False  # _H already holds the current model's Hessian (compiled build)
        # per-call work arrays
        self._Z = np.zeros((2 + 3 * h, m))
        self._E = np.zeros((2 * h, m))
        self._rho_r = np.zeros((h, m))
        self._w_r = np.zeros((h, m))
        self._g = np.zeros(n)
        self._lower = np.full(n_in, -_INF)
        self._C = np.zeros((n_in, n))
        self._C3 = self._C.reshape(n_in, m, h)
        self._upper = np.zeros(n_in)
        self._normals = np.zeros((max(self.n_obstacles, 1), h, m))
        self._instant_normals = np.zeros((max(self.n_obstacles, 1), m))
        self._box_l = np.full(n, -self.max_correction) if self.box else None
        self._box_u = np.full(n, self.max_correction) if self.box else None
        # daqp's bounds: [box; rows] with the box as its simple bounds (none without a box)
        n_box = n if self.box else 0
        self._daqp_upper = np.full(n_box + n_in, self.max_correction)
        self._daqp_lower = np.full(n_box + n_in, -DAQP_INF)
        self._daqp_lower[:n_box] = -self.max_correction
        self._daqp_rows = self._daqp_upper[n_box:]
        self._daqp_cold = np.zeros(n_box + n_in, dtype=np.int32)  # an empty working set
        self._zero_dev = np.zeros((m, h))
        self.builds = 0  # model-dependent rebuilds so far
        self.retries = 0  # cold restarts after a failed warm-started solve
        self.last_build_time = 0.0  # wall time of the last model-dependent build [s] (0: cached)
        # set to a list to record (H, C, u) of every solved problem (benchmarks)
        self.recorded: list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None
        self._no_lin = np.zeros((h, m))  # placeholder for linearize_at=None (compiled path)
        self._fixed_centers = np.zeros((self.n_obstacles, m))  # center_velocities=None (compiled path)

    def _condense(
        self,
        rho: np.ndarray,
        rho_dot: np.ndarray,
        ref_positions: np.ndarray,
        ref_velocities: np.ndarray,
        force_prediction: np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray,
        linearize_at: np.ndarray | None,
        center_velocities: np.ndarray,
    ) -> float:
        """:func:`pandahrc.mpvi.condensing_kernel.condense` (fills ``_E``, ``_C``, ``_upper``)."""
        return condense(
            self._map,
            self._Z,
            rho,
            rho_dot,
            ref_positions,
            ref_velocities,
            force_prediction,
            centers,
            radii,
            center_velocities,
            self._no_lin if linearize_at is None else linearize_at,
            linearize_at is None,
            self._neg_St,
            self._St2,
            self._basis,
            self._VL,
            self._W_gamma,
            self._fref_gains,
            self.gamma,
            self.gamma if self.instant_gain is None else float(self.instant_gain),
            self.instant,
            self.instant_margin,
            self._E,
            self._normals,
            self._instant_normals,
            self._C,
            self._upper,
        )

    def set_weights(self, q_position: float, q_velocity: float, r_input: float, gamma: float) -> None:
        """Cost weights and gamma (same dimensions: no new solver; the next call rebuilds)."""
        new = (float(q_position), float(q_velocity), float(r_input), float(gamma))
        weights = new[:3]
        finite = all(math.isfinite(v) for v in new)
        if not (finite and min(weights) >= 0.0 and max(weights) > 0.0 and new[3] > 0.0):
            # as MpviParameters.validate: weights >= 0 and not all 0 (a cost), gamma > 0 (Eq. 28)
            raise ValueError(
                f"MPVI weights need Q, R >= 0, not all 0, and gamma > 0, "
                f"got Q {new[:2]}, R {new[2]}, gamma {new[3]}"
            )
        if new != (self.q_position, self.q_velocity, self.r_input, self.gamma):
            self.q_position, self.q_velocity, self.r_input, self.gamma = new
            self._model = None

    def condensed(self, model: ModalModel) -> Prediction:
        """Eq. 50 for ``model`` (built once per model object, see the class docstring)."""
        self.last_build_time = 0.0
        if model is not self._model or self._pred is None:
            self._build(model)
        assert self._pred is not None
        return self._pred

    def _build(self, model: ModalModel) -> None:
        """Everything of Eqs. 47, 50, 55 and 62 that depends on the model only."""
        t0 = time.perf_counter()
        m, h, gamma = self.dim, self.horizon, self.gamma
        if self.compiled:
            pred = Prediction(
                np.empty((m, h, h)),
                np.empty((m, h, h)),
                np.empty((m, h + 1)),
                np.empty((m, h + 1)),
                model.stiffness * model.mobility,
                model.damping * model.mobility,
            )
            V = np.ascontiguousarray(model.basis, dtype=float)
            build_condensed(
                np.ascontiguousarray(model.mobility, dtype=float),
                V,
                float(model.stiffness),
                float(model.damping),
                gamma,
                self.step,
                self.q_position,
                self.q_velocity,
                self.r_input,
                pred.alpha,
                pred.beta,
                pred.position,
                pred.velocity,
                self._map,
                self._neg_St,
                self._St2,
                self._VL,
                self._W_gamma,
                self._H,
            )
            self._basis = V
            self._fref_gains = np.array([model.stiffness, model.damping, 1.0])
            self._pred = pred
            self._model = model
            self._hessian_dirty = True
            self._hessian_filled = True
            self.builds += 1
            self.last_build_time = time.perf_counter() - t0
            return
        pred = self.prediction.build(model)
        V = model.basis
        al, be = pred.alpha[:, 1:], pred.beta[:, 1:]
        a, b = pred.a[:, None], pred.b[:, None]
        # modal response of [pos; pos + vel / gamma] at steps 1..h to [eps_0, eps_dot_0, U^r_0..h-1]:
        # N_p (free response, Eq. 50, closed form alpha I + beta A) and M_p (forced)
        G = np.zeros((m, 2 * h, 2 + h))
        G[:, :h, 0], G[:, :h, 1], G[:, :h, 2:] = al, be, pred.position
        G[:, h:, 0] = al - a * be / gamma
        G[:, h:, 1] = be + (al - b * be) / gamma
        G[:, h:, 2:] = pred.position + pred.velocity / gamma
        # in base coordinates: eps[r, a] = sum_{k, b} Z[k, b] sum_i V[a, i] G[i, r, k] V[b, i]; then
        # rho^r = rho_d - eps_pos and rho^r + rho_dot^r / gamma = rho_d + rho_d_dot / gamma - eps_w
        n_z = (2 + h) * m
        mp = self._map
        mp[:] = 0.0
        mp[:, :n_z] = -np.einsum("ai,irk,bi->rakb", V, G, V).reshape(2 * h * m, n_z)
        eye = np.eye(h * m)
        mp[: h * m, n_z : n_z + h * m] = eye
        mp[h * m :, n_z : n_z + h * m] = eye
        mp[h * m :, n_z + h * m :] = eye / gamma
        St = G[:, h:, 2:].transpose(1, 0, 2)  # (h, m, h): rows (P + V/gamma)_j per axis
        np.negative(St, out=self._neg_St)
        self._St2[:] = np.einsum("jil,jil->ji", St, St)
        self._basis = np.ascontiguousarray(V)
        self._VL = V * (model.mobility / gamma)
        self._W_gamma = self._VL @ V.T
        self._fref_gains = np.array([model.stiffness, model.damping, 1.0])
        self._pred = pred
        self._model = model
        self._hessian_dirty = True
        self._hessian_filled = False
        self.builds += 1
        self.last_build_time = time.perf_counter() - t0

    def hessian(self, pred: Prediction) -> np.ndarray:
        """``F = M_p^T Q_p M_p + R_p`` (Eq. 62), block diagonal over the modal axes: (m h, m h)."""
        P, V = pred.position, pred.velocity
        blocks = (
            self.q_position * (P.transpose(0, 2, 1) @ P)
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
        center_velocities: np.ndarray | None = None,
    ) -> MpviSolution:
        """One solve of Eq. 44.

        ``rho``, ``rho_dot``: current position and velocity (m,); ``ref_positions``/``ref_velocities``:
        ``rho_d``, ``rho_d_dot`` at ``t_k + j T``, j = 0..h (h + 1, m); ``force_prediction``: ``U^r`` =
        predicted external force at ``t_k + j T``, j = 0..h-1 (h, m); ``centers`` (n_obs, m), ``radii``
        (n_obs,): safety spheres; ``linearize_at`` (h, m): positions whose rays define step j's tangent
        plane (None: the reference prediction ``X^r``); ``center_velocities`` (n_obs, m): the
        centres' current velocities, which the current-state row's ``h_dot = n^T (rho_dot - c_dot)``
        takes (None: fixed centres, Paper VI's obstacles; the moved spheres of a protected hand
        point move with the EE's rotation, :mod:`pandahrc.mpvi.protection`).
        """
        h, gamma = self.horizon, self.gamma
        self.last_build_time = 0.0
        if model is not self._model:
            self._build(model)
        if self.compiled:
            min_upper = self._condense(
                rho,
                rho_dot,
                ref_positions,
                ref_velocities,
                force_prediction,
                centers,
                radii,
                linearize_at,
                self._fixed_centers if center_velocities is None else center_velocities,
            )
            rho_r = self._E[:h]
            if not self._lower.size or min_upper >= 0.0:
                return self._skipped(rho_r)
            return self._solve_qp(rho_r)
        # reference behaviour X^r (Eq. 47) = N_p x_k + M_p U^r: one product with the cached map
        Z, E = self._Z, self._E
        np.subtract(ref_positions[0], rho, out=Z[0])
        np.subtract(ref_velocities[0], rho_dot, out=Z[1])
        Z[2 : 2 + h] = force_prediction
        Z[2 + h : 2 + 2 * h] = ref_positions[1:]
        Z[2 + 2 * h :] = ref_velocities[1:]
        np.dot(self._map, Z.reshape(-1), out=E.reshape(-1))
        rho_r, w_r = E[:h], E[h:]  # X^r positions and impedance variable rho + rho_dot / gamma
        if not self._lower.size:
            return self._skipped(rho_r)
        lin = rho_r if linearize_at is None else linearize_at
        rows, upper = self.rows_per_obstacle, self._upper
        normals_all, instant_normals = self._normals, self._instant_normals
        g0 = gamma if self.instant_gain is None else self.instant_gain
        for o in range(self.n_obstacles):
            c, R = centers[o], float(radii[o])
            e = normals_all[o]
            np.subtract(lin, c, out=e)
            dist = np.sqrt(np.einsum("ij,ij->i", e, e))
            np.maximum(dist, 1e-12, out=dist)
            e /= dist[:, None]  # unit normals n_j of the rays obstacle -> X^r_j
            lo = o * rows
            b = upper[lo : lo + h]
            np.einsum("ij,ij->i", w_r - c, e, out=b)
            b -= R
            if self.instant:
                r = rho - c
                d0 = max(math.sqrt(float(r @ r)), 1e-12)
                n0 = instant_normals[o]
                np.multiply(r, 1.0 / d0, out=n0)
                vn = float(n0 @ (rho_dot if center_velocities is None else rho_dot - center_velocities[o]))
                psi = d0 - R - self.instant_margin + vn / gamma
                # n0^T W (F_ref + u^r_0) / gamma, F_ref = K e_p + D e_v (the rows of Z)
                f = self._fref_gains @ Z[:3]
                upper[lo + h] = vn + float((n0 @ self._W_gamma) @ f) + g0 * psi
        if float(upper.min()) >= 0.0:
            return self._skipped(rho_r)
        # barrier rows (Eqs. 51-55, 58-59): row j = -(n_j^T V) (P + V/gamma)_j per axis, unit norm
        V = self._basis
        for o in range(self.n_obstacles):
            lo = o * rows
            nV = normals_all[o] @ V  # (h, m)
            scale = 1.0 / np.sqrt(np.maximum(np.einsum("ji,ji,ji->j", nV, nV, self._St2), 1e-24))
            nV *= scale[:, None]
            np.multiply(nV[:, :, None], self._neg_St, out=self._C3[lo : lo + h])
            upper[lo : lo + h] *= scale
            if self.instant:
                row = instant_normals[o] @ self._VL  # n0^T W / gamma in modal coordinates
                s = 1.0 / max(math.sqrt(float(row @ row)), 1e-12)
                self._C[lo + h, 0::h] = row * s
                upper[lo + h] *= s
        return self._solve_qp(rho_r)

    def _solve_qp(self, rho_r: np.ndarray) -> MpviSolution:
        """The solver on the filled rows ``C`` and bounds (warm start, one cold retry)."""
        h, upper, V = self.horizon, self._upper, self._basis
        new_H = self._hessian_dirty
        if new_H and not self._hessian_filled:
            assert self._pred is not None  # set with the model, before any solve
            self.hessian(self._pred)
        self._hessian_dirty = False
        if self.recorded is not None:
            self.recorded.append((self._H.copy(), self._C.copy(), upper.copy()))
        if self.solver == "daqp":
            return self._solve_daqp(rho_r, new_H)
        qp = self._qp
        assert qp is not None
        t0 = time.perf_counter()
        if not self._initialized:
            qp.init(self._H, self._g, None, None, self._C, self._lower, upper, self._box_l, self._box_u)
            self._initialized = True
            self._warm = None
        elif new_H:
            qp.update(H=self._H, C=self._C, u=upper, update_preconditioner=False)
        else:
            qp.update(C=self._C, u=upper, update_preconditioner=False)
        warm = self._warm
        if warm is None:
            qp.settings.initial_guess = _NO_GUESS
            qp.solve()
        else:
            # the last solution and its duals, rounded and passed explicitly: proxsuite's own
            # previous result differs in its last bits between processes on the same problem,
            # and a warm start from it would make the run's digest depend on the process
            qp.settings.initial_guess = _WARM_START
            qp.solve(warm[0], None, warm[1])
        info = qp.results.info
        iters = int(info.iter)
        if info.status != _SOLVED and warm is not None:
            # a warm start from a distant previous result can end in a false infeasibility
            # certificate: retry once from no initial guess before declaring a failure
            qp.settings.initial_guess = _NO_GUESS
            qp.solve()
            info = qp.results.info
            iters += int(info.iter)
            self.retries += 1
        solve_time = time.perf_counter() - t0
        if info.status != _SOLVED:
            self._warm = None
            status = QpStatus.INFEASIBLE if info.status == _PRIMAL_INFEASIBLE else QpStatus.NOT_CONVERGED
            return MpviSolution(np.zeros(self.dim), status, iters, solve_time, rho_r.copy(), self._zero_dev)
        x = np.round(qp.results.x, self._decimals)
        self._warm = (x, np.round(qp.results.z, self._decimals))
        Ut = x.reshape(self.dim, h)
        return MpviSolution(-(V @ Ut[:, 0]), QpStatus.SOLVED, iters, solve_time, rho_r.copy(), Ut)

    def _solve_daqp(self, rho_r: np.ndarray, new_H: bool) -> MpviSolution:
        """daqp on the filled rows ``C`` and bounds (the last working set, one retry from none)."""
        t0 = time.perf_counter()
        self._daqp_rows[:] = self._upper
        model = self._daqp
        assert model is not None  # created with the rows
        flag = 0
        if not self._initialized:
            flag, _ = model.setup(self._H, self._g, self._C, self._daqp_upper, self._daqp_lower)
            self._initialized = flag >= 0
        elif new_H:
            flag = model.update(H=self._H, A=self._C, bupper=self._daqp_upper)
        else:
            flag = model.update(A=self._C, bupper=self._daqp_upper)
        iters = 0
        if flag >= 0:
            x, _, flag, info = model.solve()
            iters = int(info["iterations"])
            if flag != 1:
                # a last working set far from this problem: once more from an empty one
                model.update(sense=self._daqp_cold)
                x, _, flag, info = model.solve()
                iters += int(info["iterations"])
                self.retries += 1
        else:
            self._initialized = False  # a refused set-up or update: set up anew next time
        solve_time = time.perf_counter() - t0
        if flag != 1:
            status = QpStatus.INFEASIBLE if flag == -1 else QpStatus.NOT_CONVERGED
            return MpviSolution(np.zeros(self.dim), status, iters, solve_time, rho_r.copy(), self._zero_dev)
        Ut = np.round(x, self._decimals).reshape(self.dim, self.horizon)
        return MpviSolution(-(self._basis @ Ut[:, 0]), QpStatus.SOLVED, iters, solve_time, rho_r.copy(), Ut)

    def _skipped(self, rho_r: np.ndarray) -> MpviSolution:
        """``U_tilde = 0``: the reference impedance behaviour."""
        return MpviSolution(np.zeros(self.dim), QpStatus.UNCONSTRAINED, 0, 0.0, rho_r.copy(), self._zero_dev)

    def planned_positions(self, model: ModalModel, solution: MpviSolution) -> np.ndarray:
        """``rho_{k+j}`` (h, m) of the optimal plan: ``rho_d - (X^r - M_p U_tilde)`` (Eqs. 49, 56)."""
        pred = self.condensed(model)
        dp = (pred.position @ solution.modal_deviation[:, :, None])[:, :, 0]
        return solution.reference_positions + dp.T @ model.basis.T

    def reset(self) -> None:
        """Forget the warm start (the next solve re-initializes the solver)."""
        self._initialized = False
        self._hessian_dirty = True
