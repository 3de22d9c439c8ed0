"""Dense QPs of the SCBF filters, created once, updated and warm-started every step: proxsuite or daqp.

``min 1/2 x^T H x + g^T x  s.t.  C x <= u`` with ``k <= n_in`` inequality rows. One
``proxsuite.proxqp.dense.QP(n, 0, k)`` is created (and ``init``-ed) per row count ``k`` at
construction, so no solver is ever created in the loop and no row is padded: each step updates
only ``C`` and ``u`` (and ``g`` when given) of the QP of its size and solves it warm-started from
that QP's previous result. (Padding every problem to ``n_in`` rows with ``0 x <= 1`` would cost
~20 % per solve: proxsuite's work grows with the row count.)
The preconditioner is computed once at ``init`` and kept by default (``update_preconditioner=False``:
measured 3-4x faster per solve on the Cartesian problem with the same accuracy); callers whose rows
differ by orders of magnitude should pass unit-norm rows (the null-space filter does) rather than
re-equilibrate each solve. ``check_duality_gap`` (default on) adds proxsuite's duality-gap test
(``eps_abs``) to its primal/dual residual tests: the residual tests alone can stop with an active
row not yet tight (complementarity not reached): measured up to 9e-7 N from daqp's solution on the
recorded Cartesian problems and 1e-4 on unit-row null-space problems; with the gap test 8e-9 and
4e-9, for ~2 us per solve. An absolute gap cannot be certified in double precision once the
objective's terms reach ~1e7 (a solution of ~1e4 on a unit-row problem): ``duality_gap_rel``
adds a relative floor (the null-space filter uses 1e-14, ~50 ulp, far below ``eps_abs`` at the
filters' usual magnitudes). The optional ``record`` list receives a
copy of each solved problem (for ``pandahrc bench cbf-qp``).

A warm start far from the new problem can make proxsuite stop early with a false
``primal_infeasible`` (measured: 76 of 3000 random feasible problems in a row with 3 variables and
<= 4 rows; never seen on the filters' slowly varying problems); a failed solve is therefore
repeated once from a cold start before it is reported (and the filter falls back).

:class:`DaqpQP` is the same interface on daqp (the dual active-set solver of Arnström, Bemporad
and Axehill, IEEE TAC 2022), selected by the filters' ``solver`` parameter (:func:`dense_qp`;
proxsuite stays the default). An active-set solve ends on the exact minimiser of its final
working set (no complementarity tolerance, so no duality-gap test or preconditioner), within
1e-8 of proxsuite on the filters' problems (``test/test_safety_qp_solver.py``).

:class:`TwoVariableQP` (``solver`` ``closed_form``) is the same interface for the null-space
filter's QP in two variables: its exact minimiser by enumerating the active sets, with no
iteration and no solver library.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import daqp
import numpy as np
import proxsuite

from pandahrc.compiled.two_variable_qp import NOT_FINITE, solve_two_variable_qp

_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
MAX_INNER_ITERATIONS = 200  # per outer iteration (proxsuite default 1500)
_LOWER = -1e20  # proxsuite's one-sided rows: l = -inf


class QPResult(NamedTuple):
    """The solver's answer; ``ok`` also checks the rows with ``tolerance``."""

    x: np.ndarray  # minimiser (n,)
    status: str  # "solved", or the solver's failure in lower case (e.g. "primal_infeasible", DAQP_STATUS)
    iterations: int
    violation: float  # max(C x - u) over the used rows (<= 0 when feasible)
    ok: bool  # status solved, finite, violation <= tolerance


class RecordedProblem(NamedTuple):
    H: np.ndarray
    g: np.ndarray
    C: np.ndarray
    u: np.ndarray
    x: np.ndarray  # the solver's solution


class _DenseQP:
    """What both backends share: the problem's size, ``H``, the ``g`` each row count last used and
    the recording; :meth:`_take` checks and loads a step's inputs, :meth:`_keep` records it."""

    n: int
    n_in: int
    H: np.ndarray
    g: np.ndarray
    record: list[RecordedProblem] | None
    _g_set: list[bool]

    def _take(self, rows: np.ndarray, bounds: np.ndarray, g: np.ndarray | None) -> bool:
        """Size check (``ValueError``), ``g`` into :attr:`g` (zero when not given); False when an
        input is not finite."""
        k = rows.shape[0]
        if k > self.n_in:
            raise ValueError(f"{k} constraint rows but the QP was created with {self.n_in}")
        # one reduction instead of three isfinite passes: a NaN or inf anywhere makes the sum
        # non-finite (so can an overflow of huge finite entries: refused too, the safe side)
        total = float(rows.sum()) + float(bounds.sum())
        if g is not None:
            self.g[:] = g
            total += float(self.g.sum())
        elif self._g_set[k]:
            self.g[:] = 0.0
        return math.isfinite(total)

    def _keep(self, g: np.ndarray | None, rows: np.ndarray, bounds: np.ndarray, x: np.ndarray) -> None:
        if self.record is not None:
            g_used = self.g.copy() if g is not None else np.zeros(self.n)
            self.record.append(RecordedProblem(self.H.copy(), g_used, rows.copy(), bounds.copy(), x.copy()))


def _violation(rows: np.ndarray, bounds: np.ndarray, x: np.ndarray) -> float:
    """``max(rows x - bounds)``; NaN anywhere in x makes it NaN, which fails every tolerance test."""
    if rows.shape[0]:
        return float((rows @ x - bounds).max())
    return -math.inf if math.isfinite(float(x.sum())) else math.nan


class WarmStartedQP(_DenseQP):
    """One ``proxsuite.proxqp.dense.QP(n, 0, k)`` per row count ``k = 0..n_in``, ``init`` once."""

    def __init__(
        self,
        H: np.ndarray,
        n_in: int,
        eps_abs: float = 1e-9,
        max_iter: int = 60,
        record: list[RecordedProblem] | None = None,
        update_preconditioner: bool = False,
        check_duality_gap: bool = True,
        duality_gap_rel: float = 0.0,
    ) -> None:
        self.n = H.shape[0]
        self.check_duality_gap = check_duality_gap
        self.duality_gap_rel = duality_gap_rel
        self.n_in = n_in
        self.H = np.ascontiguousarray(H, dtype=float)
        self.g = np.zeros(self.n)
        self._qps = [self._create(k, eps_abs, max_iter) for k in range(n_in + 1)]
        self._g_set = [False] * (n_in + 1)  # QP k holds a non-default g
        self.record = record
        self.update_preconditioner = update_preconditioner
        self.solves = 0
        self.cold_retries = 0  # solves repeated from a cold start after a failed warm-started one

    def _create(self, k: int, eps_abs: float, max_iter: int) -> proxsuite.proxqp.dense.QP:
        qp = proxsuite.proxqp.dense.QP(self.n, 0, k)
        s = qp.settings
        s.eps_abs = eps_abs
        s.eps_rel = 0.0
        s.max_iter = max_iter
        # bound the worst step: proxsuite's default allows 1500 inner iterations per outer one,
        # which on a badly scaled problem stalled a 1 kHz filter for seconds; these problems need
        # a handful, and a capped failure ends in the counted fallback instead
        s.max_iter_in = MAX_INNER_ITERATIONS
        s.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        if self.check_duality_gap:
            s.check_duality_gap = True
            s.eps_duality_gap_abs = eps_abs
            s.eps_duality_gap_rel = self.duality_gap_rel
        if k:
            qp.init(self.H, self.g, None, None, np.zeros((k, self.n)), np.full(k, _LOWER), np.ones(k))
        else:
            qp.init(self.H, self.g, None, None, None, None, None)
        return qp

    def solve(
        self, rows: np.ndarray, bounds: np.ndarray, g: np.ndarray | None = None, tolerance: float = 1e-6
    ) -> QPResult:
        """Solve with ``rows`` (k, n) ``x <= bounds`` (k,), k <= n_in; ``g`` defaults to zero."""
        k = rows.shape[0]
        if not self._take(rows, bounds, g):
            return QPResult(np.zeros(self.n), "non_finite_input", 0, float("inf"), False)
        qp = self._qps[k]
        if g is not None or self._g_set[k]:
            qp.update(
                g=self.g,
                C=rows if k else None,
                u=bounds if k else None,
                update_preconditioner=self.update_preconditioner,
            )
            self._g_set[k] = g is not None
        elif k:
            qp.update(C=rows, u=bounds, update_preconditioner=self.update_preconditioner)
        qp.solve()
        self.solves += 1
        x, status, iterations, violation, ok = self._result(qp, rows, bounds, tolerance)
        if not ok:  # a warm start far from this problem can end in a false infeasibility: retry cold
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
            qp.solve()
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self.cold_retries += 1
            x, status, retry_iterations, violation, ok = self._result(qp, rows, bounds, tolerance)
            iterations += retry_iterations
        if ok:
            self._keep(g, rows, bounds, x)
        return QPResult(x, status, iterations, violation, ok)

    @staticmethod
    def _result(
        qp: proxsuite.proxqp.dense.QP, rows: np.ndarray, bounds: np.ndarray, tolerance: float
    ) -> tuple[np.ndarray, str, int, float, bool]:
        res = qp.results
        x = res.x.copy()
        info = res.info
        solved = info.status == _SOLVED
        status = "solved" if solved else info.status.name.removeprefix("PROXQP_").lower()
        violation = _violation(rows, bounds, x)
        return x, status, int(info.iter), violation, solved and violation <= tolerance


QP_SOLVERS = ("proxsuite", "daqp")
"""The solvers behind :func:`dense_qp` for a QP of any size (the filters' and MPVI's ``solver``)."""

TWO_VARIABLE_QP_SOLVERS = (*QP_SOLVERS, "closed_form")
"""The solvers of a QP in two variables (the null-space filter's Eq. 45): also ``closed_form``,
:class:`TwoVariableQP`."""

DAQP_STATUS = {
    1: "solved",
    2: "soft_optimal",  # soft constraints relaxed: these QPs have none, so never accepted
    -1: "primal_infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "max_iter_reached",
    -5: "non_convex",
    -6: "overdetermined_initial",
    -7: "time_limit",
    -8: "unsupported",
}
"""daqp exit flags (``DAQP_EXIT_*`` of its ``constants.h``) as status names; the names proxsuite
also has (``solved``, ``primal_infeasible``, ``max_iter_reached``) are spelled as proxsuite's, so
a fallback counts the same reason whichever solver ran."""

DAQP_INF = 1e30
"""daqp's infinity (``DAQP_INF``): a bound at or beyond it is no bound."""

DAQP_MAX_ITER = 1000
"""Active-set iterations per daqp solve (each adds or drops one row; the filters' problems need
<= 2 per row, and an exhausted limit is a counted failure, not a stall)."""


def daqp_status(flag: int) -> str:
    """The status name of a daqp exit flag (``daqp_exit_<flag>`` for a flag this table lacks)."""
    return DAQP_STATUS.get(int(flag), f"daqp_exit_{int(flag)}")


class DaqpQP(_DenseQP):
    """:class:`WarmStartedQP`'s interface on one ``daqp.Model`` per row count ``k = 0..n_in``: the
    filters' QPs (Paper IV Eq. 47, Paper V Eq. 45) by a dual active-set method.

    Each model is ``setup`` once at construction (daqp factors ``H`` there); a step ``update``-s
    ``A`` and ``bupper`` (and ``f`` when ``g`` is given or was given last time) of the model of
    its size and solves it from that model's last working set (daqp's warm start). A failed
    solve is repeated once from an empty working set (``sense`` reset) before it is reported.
    ``primal_tol`` is ``eps_abs`` (daqp's default 1e-6 would accept a row violated by that much).

    Cost: ``Model.update`` + ``Model.solve`` is the cheapest correct path of daqp 0.11's Python
    interface. Measured on this shared 2-core machine (medians of 5000 interleaved calls, 6
    variables and 3 rows; the load moved every figure by up to 2x between runs): ``update`` +
    ``solve`` 4-11 us, ``daqp.solve`` (which sets a workspace up on every call) 5.5-20 us; the
    whole :meth:`solve` 16-36 us against 26-54 us for :meth:`WarmStartedQP.solve`, whose
    finite-input test and row-violation test (three small numpy reductions, ~2 us each unloaded)
    it shares. The wheel also exports daqp's C entry points (``daqp_solve``, ``daqp_quadprog``),
    but calling them through ctypes needs the C structs' layouts, which the wheel does not
    publish: a mismatch after an upgrade would read memory silently, to save at most
    ``update``'s ~1.5 us of argument handling.
    """

    def __init__(
        self,
        H: np.ndarray,
        n_in: int,
        eps_abs: float = 1e-9,
        max_iter: int = DAQP_MAX_ITER,
        record: list[RecordedProblem] | None = None,
    ) -> None:
        self.n = H.shape[0]
        self.n_in = n_in
        self.H = np.ascontiguousarray(H, dtype=float)
        self.g = np.zeros(self.n)
        self.record = record
        self._settings = {"primal_tol": float(eps_abs), "iter_limit": int(max_iter)}
        self._models = [self._create(k) for k in range(n_in + 1)]
        self._g_set = [False] * (n_in + 1)  # model k holds a non-default g
        self._cold = [np.zeros(k, dtype=np.int32) for k in range(n_in + 1)]  # empty working sets
        self.solves = 0
        self.cold_retries = 0  # solves repeated from an empty working set after a failed one

    def _create(self, k: int) -> daqp.Model:
        model = daqp.Model()
        model.settings = self._settings
        flag, _ = model.setup(self.H, self.g, np.zeros((k, self.n)), np.ones(k), np.full(k, -DAQP_INF))
        if flag < 0:
            raise ValueError(f"daqp refused the QP set-up (exit flag {flag}: {daqp_status(flag)})")
        return model

    def solve(
        self, rows: np.ndarray, bounds: np.ndarray, g: np.ndarray | None = None, tolerance: float = 1e-6
    ) -> QPResult:
        """Solve with ``rows`` (k, n) ``x <= bounds`` (k,), k <= n_in; ``g`` defaults to zero."""
        k = rows.shape[0]
        if not self._take(rows, bounds, g):  # as WarmStartedQP.solve
            return QPResult(np.zeros(self.n), "non_finite_input", 0, float("inf"), False)
        model = self._models[k]
        if g is not None or self._g_set[k]:
            flag = model.update(f=self.g, A=rows, bupper=bounds) if k else model.update(f=self.g)
            self._g_set[k] = g is not None
        elif k:
            flag = model.update(A=rows, bupper=bounds)
        else:
            flag = 0
        if flag < 0:
            return QPResult(np.zeros(self.n), daqp_status(flag), 0, float("inf"), False)
        self.solves += 1
        x, status, iterations, violation, ok = self._result(model.solve(), rows, bounds, tolerance)
        if not ok and k:
            model.update(sense=self._cold[k])
            self.cold_retries += 1
            x, status, retry_iterations, violation, ok = self._result(model.solve(), rows, bounds, tolerance)
            iterations += retry_iterations
        if ok:
            self._keep(g, rows, bounds, x)
        return QPResult(x, status, iterations, violation, ok)

    @staticmethod
    def _result(
        answer: tuple[np.ndarray, float, int, dict[str, object]],
        rows: np.ndarray,
        bounds: np.ndarray,
        tolerance: float,
    ) -> tuple[np.ndarray, str, int, float, bool]:
        x, _, flag, info = answer
        status = daqp_status(flag)
        violation = _violation(rows, bounds, x)
        iterations = int(info["iterations"])  # type: ignore[call-overload]  # daqp: an int
        return x, status, iterations, violation, flag == 1 and violation <= tolerance


class TwoVariableQP(_DenseQP):
    """:class:`WarmStartedQP`'s interface for a QP in two variables, solved exactly in closed form
    (:func:`pandahrc.compiled.two_variable_qp.solve_two_variable_qp`: the KKT point among the
    unconstrained minimiser, one per row and one per pair of rows). Paper V's QP (Eq. 45) has two
    variables, ``z = [dk_n, dd_n]``, and at most five rows.

    ``iterations`` is the number of rows active at the minimiser (0-2). ``eps_abs`` is the row
    tolerance of a candidate (as daqp's ``primal_tol``) and the multipliers' sign tolerance; the
    caller's ``tolerance`` then checks the result like the other solvers'.
    """

    def __init__(
        self,
        H: np.ndarray,
        n_in: int,
        eps_abs: float = 1e-9,
        record: list[RecordedProblem] | None = None,
    ) -> None:
        self.H = np.ascontiguousarray(H, dtype=float)
        if self.H.shape != (2, 2):
            raise ValueError(
                f"closed_form solves QPs in two variables; this one has H of shape {self.H.shape}"
            )
        if not np.allclose(self.H, self.H.T, rtol=0.0, atol=0.0) or np.any(np.linalg.eigvalsh(self.H) <= 0.0):
            raise ValueError("closed_form needs a symmetric positive definite H")
        self.n = 2
        self.n_in = n_in
        self.g = np.zeros(2)
        self._zero_g = np.zeros(2)
        self.record = record
        self._g_set = [False] * (n_in + 1)
        self._eps = float(eps_abs)
        self._kernel = solve_two_variable_qp
        self.solves = 0
        self.cold_retries = 0  # never: the closed form has no start to retry from

    def solve(
        self, rows: np.ndarray, bounds: np.ndarray, g: np.ndarray | None = None, tolerance: float = 1e-6
    ) -> QPResult:
        """Solve with ``rows`` (k, 2) ``x <= bounds`` (k,), k <= n_in; ``g`` defaults to zero. The
        kernel checks the inputs are finite and measures the rows' violation itself."""
        if rows.shape[0] > self.n_in:
            raise ValueError(f"{rows.shape[0]} constraint rows but the QP was created with {self.n_in}")
        if g is not None:
            self.g[:] = g
        x = np.empty(2)
        self.solves += 1
        flag, active, violation = self._kernel(
            self.H, self._zero_g if g is None else self.g, rows, bounds, self._eps, self._eps, x
        )
        if flag:
            status = "non_finite_input" if flag == NOT_FINITE else "primal_infeasible"
            return QPResult(x, status, 0, violation, False)
        ok = violation <= tolerance
        if ok:
            self._keep(g, rows, bounds, x)
        return QPResult(x, "solved", active, violation, ok)


def dense_qp(
    solver: str,
    H: np.ndarray,
    n_in: int,
    record: list[RecordedProblem] | None = None,
    duality_gap_rel: float = 0.0,
) -> WarmStartedQP | DaqpQP | TwoVariableQP:
    """The filters' QP on ``solver`` (:data:`TWO_VARIABLE_QP_SOLVERS`): :class:`WarmStartedQP`
    (proxsuite, with ``duality_gap_rel``), :class:`DaqpQP` (the active-set solve has no duality-gap
    test) or, for two variables only, :class:`TwoVariableQP`."""
    if solver == "proxsuite":
        return WarmStartedQP(H, n_in, record=record, duality_gap_rel=duality_gap_rel)
    if solver == "daqp":
        return DaqpQP(H, n_in, record=record)
    if solver == "closed_form":
        return TwoVariableQP(H, n_in, record=record)
    raise ValueError(f"solver must be one of {list(TWO_VARIABLE_QP_SOLVERS)}, got {solver!r}")
