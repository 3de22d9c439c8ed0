"""One proxsuite dense QP, created once, updated and warm-started every step.

``min 1/2 x^T H x + g^T x  s.t.  C x <= u`` with a fixed number of inequality rows: unused rows
are padded as ``0 x <= 1`` so the problem size never changes and no solver is re-created. The
preconditioner is computed once at ``init`` and kept by default (``update_preconditioner=False``:
measured 3-4x faster per solve on the Cartesian problem with the same accuracy); the null-space
problem, whose rows differ by orders of magnitude, re-equilibrates each solve. The
optional ``record`` list receives a copy of each solved problem (for ``pandahrc bench cbf-qp``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import proxsuite

_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
_LOWER = -1e20  # proxsuite's one-sided rows: l = -inf


class QPResult(NamedTuple):
    """The solver's answer; ``ok`` also checks the rows with ``tolerance``."""

    x: np.ndarray  # minimiser (n,)
    status: str  # proxsuite status name, lower case without prefix (e.g. "solved", "primal_infeasible")
    iterations: int
    violation: float  # max(C x - u) over the used rows (<= 0 when feasible)
    ok: bool  # status solved, finite, violation <= tolerance


class RecordedProblem(NamedTuple):
    H: np.ndarray
    g: np.ndarray
    C: np.ndarray
    u: np.ndarray
    x: np.ndarray  # proxsuite's solution


class WarmStartedQP:
    """``proxsuite.proxqp.dense.QP(n, 0, n_in)``, ``init`` once, then ``update`` + ``solve``."""

    def __init__(
        self,
        H: np.ndarray,
        n_in: int,
        eps_abs: float = 1e-9,
        max_iter: int = 60,
        record: list[RecordedProblem] | None = None,
        update_preconditioner: bool = False,
    ) -> None:
        self.n = H.shape[0]
        self.n_in = n_in
        self.H = np.ascontiguousarray(H, dtype=float)
        self.g = np.zeros(self.n)
        self.C = np.zeros((n_in, self.n))
        self.u = np.ones(n_in)
        self.l = np.full(n_in, _LOWER)
        self.qp = proxsuite.proxqp.dense.QP(self.n, 0, n_in)
        s = self.qp.settings
        s.eps_abs = eps_abs
        s.eps_rel = 0.0
        s.max_iter = max_iter
        s.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self.qp.init(self.H, self.g, None, None, self.C, self.l, self.u)
        self.record = record
        self.update_preconditioner = update_preconditioner
        self.solves = 0

    def solve(
        self, rows: np.ndarray, bounds: np.ndarray, g: np.ndarray | None = None, tolerance: float = 1e-6
    ) -> QPResult:
        """Solve with ``rows`` (k, n) ``x <= bounds`` (k,), k <= n_in; ``g`` defaults to zero."""
        k = rows.shape[0]
        if k > self.n_in:
            raise ValueError(f"{k} constraint rows but the QP was created with {self.n_in}")
        self.C[:k] = rows
        self.C[k:] = 0.0
        self.u[:k] = bounds
        self.u[k:] = 1.0
        if g is not None:
            self.g[:] = g
        if not (np.isfinite(rows).all() and np.isfinite(bounds).all() and np.isfinite(self.g).all()):
            return QPResult(np.zeros(self.n), "non_finite_input", 0, float("inf"), False)
        self.qp.update(
            None, self.g, None, None, self.C, None, self.u, update_preconditioner=self.update_preconditioner
        )
        self.qp.solve()
        self.solves += 1
        res = self.qp.results
        x = res.x.copy()
        info = res.info
        solved = info.status == _SOLVED
        status = "solved" if solved else info.status.name.removeprefix("PROXQP_").lower()
        violation = float((rows @ x - bounds).max()) if k else -np.inf
        ok = solved and bool(np.isfinite(x).all()) and violation <= tolerance
        if self.record is not None and ok:
            self.record.append(
                RecordedProblem(self.H.copy(), self.g.copy(), rows.copy(), bounds.copy(), x.copy())
            )
        return QPResult(x, status, int(info.iter), violation, ok)
