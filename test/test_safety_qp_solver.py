"""The filters' QP backends (pandahrc.safety.qp_solver): daqp behind proxsuite's interface.

Both solve ``min 1/2 x^T H x + g^T x  s.t.  C x <= u`` warm-started, one QP per row count, on the
filters' sizes: the Cartesian filter's 6 variables with pure-force rows (Paper IV Eq. 47, up to
24 rows with the hand capsules), the null-space filter's 2 variables with ``H = diag(1, beta^2)``
and at most 5 unit rows (Paper V Eq. 45 after merging). daqp ends on the exact minimiser of its
working set; proxsuite with the duality-gap test within ~1e-8 of it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import quadprog
from reduced_qp import reduced_problem

from pandahrc.geometry import Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import Q_READY
from pandahrc.safety.cartesian_filter import CartesianFilterInputs, CartesianSafetyFilter
from pandahrc.safety.nullspace_filter import NullspaceSafetyFilter
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import CartesianFilterParameters, NullspaceFilterParameters
from pandahrc.safety.qp_solver import (
    DAQP_STATUS,
    QP_SOLVERS,
    TWO_VARIABLE_QP_SOLVERS,
    DaqpQP,
    TwoVariableQP,
    WarmStartedQP,
    daqp_status,
    dense_qp,
)

MODEL = RobotModel()


def _drifting_rows(rng: np.random.Generator, rows: np.ndarray, n_force: int) -> np.ndarray:
    """The next step's rows: a small drift of the last ones (the filters' problems vary slowly)."""
    out = rows + rng.normal(0.0, 0.05, rows.shape)
    out[:, n_force:] = 0.0
    return out


@pytest.mark.parametrize(("n", "n_force", "n_in"), [(6, 3, 8), (6, 3, 24)])
def test_daqp_agrees_with_proxsuite_on_cartesian_sized_problems(n, n_force, n_in):
    """Slowly varying feasible problems (a drifting point ``x_f`` satisfies every row, ``x = 0``
    does not) with jumps between row counts and ``g`` given now and then, both warm-started:
    daqp solves every one to quadprog's exact active-set minimiser (1e-12); proxsuite is within
    1e-8 of it on all but a handful, where its residual test (``eps_abs`` 1e-9) stopped up to
    3e-8 from the minimiser (measured 2.7e-8 on 4 of 1500 with 8 rows, 1.4e-8 on 1 with 24)."""
    rng = np.random.default_rng(n_in)
    prox, dq = WarmStartedQP(np.eye(n), n_in), DaqpQP(np.eye(n), n_in)
    rows = rng.normal(size=(n_in, n))
    rows[:, n_force:] = 0.0
    x_f = np.zeros(n)
    distances = []
    for step in range(1500):
        rows = _drifting_rows(rng, rows, n_force)
        x_f[:n_force] = np.clip(x_f[:n_force] + rng.normal(0.0, 0.05, n_force), -1.0, 1.0)
        k = int(rng.integers(1, n_in + 1)) if step % 50 == 0 else max(1, n_in // 2)
        bounds = rows[:k] @ x_f + rng.uniform(0.0, 0.3, k)
        g = rng.normal(size=n) if step % 7 == 0 else None
        a, b = prox.solve(rows[:k], bounds, g), dq.solve(rows[:k], bounds, g)
        assert b.ok and b.status == "solved" and b.violation <= 1e-9, (b.status, b.violation)
        exact = quadprog.solve_qp(np.eye(n), -(np.zeros(n) if g is None else g), -rows[:k].T, -bounds)[0]
        np.testing.assert_allclose(b.x, exact, rtol=0.0, atol=1e-12)
        if a.ok:
            distances.append(float(np.abs(a.x - b.x).max()))
    d = np.asarray(distances)
    assert d.size >= 1480 and dq.solves == 1500 and dq.cold_retries == 0
    assert np.count_nonzero(d > 1e-8) <= 5 and d.max() <= 3e-8, (np.count_nonzero(d > 1e-8), d.max())


def test_daqp_agrees_with_proxsuite_on_the_nullspace_filters_reduced_qp():
    """``_solve_reduced`` (merged parallel rows, tank, positivity; unit rows; solutions up to 1e7)
    on both solvers against quadprog on the unmerged problem: daqp's minimiser is the exact one
    (1e-12 relative) wherever quadprog finds one, and daqp solves wherever proxsuite does;
    proxsuite is within 1e-8 relative of it on all but ~1 % (measured: 2 of 224 at up to 4e-7,
    inside the 1e-6 its own tests allow), where its residual test stopped short."""
    rng = np.random.default_rng(4)
    filters = {s: NullspaceSafetyFilter(NullspaceFilterParameters(beta=1.5, solver=s)) for s in QP_SOLVERS}
    assert isinstance(filters["daqp"].qp, DaqpQP) and isinstance(filters["proxsuite"].qp, WarmStartedQP)
    H, min_gain = filters["daqp"].H, filters["daqp"].params.min_gain
    relative, daqp_only, infeasible = [], 0, 0
    for _ in range(600):
        args, C, u = reduced_problem(rng, min_gain)
        a, d = (filters[s]._solve_reduced(*args) for s in ("proxsuite", "daqp"))
        try:
            exact = quadprog.solve_qp(H, np.zeros(2), -C.T, -u)[0]
        except ValueError:  # quadprog: infeasible (or, at 1e7, it thinks so)
            exact = None
        assert d.ok or not a.ok, (a.status, d.status)
        if d.ok and exact is not None:
            scale = max(1.0, float(np.abs(exact).max()))
            np.testing.assert_allclose(d.x, exact, rtol=0.0, atol=1e-12 * scale)
        if a.ok:
            relative.append(float(np.abs(a.x - d.x).max()) / max(1.0, float(np.abs(d.x).max())))
        elif d.ok:
            daqp_only += 1
        else:
            assert exact is None and d.status == "primal_infeasible", d.status
            infeasible += 1
    r = np.asarray(relative)
    assert r.size > 200 and infeasible > 300 and daqp_only <= 5
    assert np.count_nonzero(r > 1e-8) <= 0.01 * r.size and r.max() <= 1e-6, (
        np.count_nonzero(r > 1e-8),
        r.max(),
    )


def test_cartesian_filter_on_daqp_follows_the_proxsuite_filter_on_closed_loop_inputs():
    """One filter per solver on the same inputs, an obstacle pair approached for 1.5 s (the
    proxsuite filter's torque drives the robot): same activity, du within 1e-8 N."""
    q = Q_READY.copy()
    q[6] = -np.pi / 2
    dq = np.zeros(7)
    p0 = MODEL.compute(q, dq).position
    params = {s: CartesianFilterParameters(solver=s) for s in QP_SOLVERS}
    flt = {s: CartesianSafetyFilter(params[s]) for s in QP_SOLVERS}
    obstacles = (
        MovingObstacle(Sphere("a", p0 + [0.0, 0.0, -0.09], 0.0)),
        MovingObstacle(Sphere("b", p0 + [0.06, 0.04, -0.08], 0.0)),
    )
    push = np.array([0.0, 0.0, -8.0, 0.0, 0.0, 0.0])  # toward both: both rows become active
    dt, active = 1e-3, 0
    for _ in range(1500):
        dyn = MODEL.compute(q, dq, drift=True)
        tau_nom = dyn.J.T @ push - 2.0 * dq
        inputs = CartesianFilterInputs(q, dq, dyn, tau_nom, np.zeros(7), obstacles)
        a, b = flt["proxsuite"].compute(inputs), flt["daqp"].compute(inputs)
        assert (a.active, a.fallback, a.qp_status) == (b.active, b.fallback, b.qp_status)
        np.testing.assert_allclose(b.correction, a.correction, rtol=0.0, atol=1e-8)
        active += a.active
        ddq = np.linalg.solve(dyn.M, a.tau - dyn.coriolis)
        dq = dq + dt * ddq
        q = q + dt * dq
    assert active > 300 and flt["daqp"].qp.solves == flt["proxsuite"].qp.solves == active
    assert flt["daqp"].fallback_count == 0


def test_infeasible_rows_are_reported_and_the_next_problem_solves():
    qp = DaqpQP(np.eye(2), 4)
    bad = qp.solve(np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([-1.0, -1.0]))  # x <= -1 and x >= 1
    assert not bad.ok and bad.status == "primal_infeasible" and bad.violation > 0.5
    assert qp.cold_retries == 1  # retried from an empty working set before it was reported
    ok = qp.solve(np.array([[1.0, 0.0]]), np.array([-1.0]))  # projection of 0 onto x <= -1
    assert ok.ok and ok.status == "solved"
    np.testing.assert_allclose(ok.x, [-1.0, 0.0], rtol=0.0, atol=1e-15)
    nan = qp.solve(np.array([[math.nan, 0.0]]), np.array([-1.0]))
    assert not nan.ok and nan.status == "non_finite_input" and qp.solves == 2
    with pytest.raises(ValueError, match="5 constraint rows"):
        qp.solve(np.zeros((5, 2)), np.zeros(5))


def test_cartesian_filter_on_daqp_falls_back_on_an_infeasible_qp():
    """Two obstacles on opposite sides inside D_s (test_safety_fallback's case) on daqp."""
    q = Q_READY.copy()
    q[6] = -np.pi / 2
    dq = np.zeros(7)
    dyn = MODEL.compute(q, dq, drift=True)
    p = dyn.position
    obstacles = (
        MovingObstacle(Sphere("a", p + [0.03, 0.0, 0.0], 0.0)),
        MovingObstacle(Sphere("b", p - [0.03, 0.0, 0.0], 0.0)),
    )
    flt = CartesianSafetyFilter(CartesianFilterParameters(solver="daqp"))
    out = flt.compute(CartesianFilterInputs(q, dq, dyn, np.full(7, 1.0), np.zeros(7), obstacles))
    assert out.fallback and out.qp_status == "primal_infeasible" and flt.fallback_count == 1
    assert flt.fallback.counter.reasons["primal_infeasible"] == 1


def test_g_defaults_to_zero_and_a_recorded_problem_holds_the_solution():
    record: list = []
    qp = dense_qp("daqp", np.diag([1.0, 4.0]), 2, record=record)
    rows, bounds = np.array([[1.0, 0.0]]), np.array([-1.0])
    assert qp.solve(rows, bounds, g=np.array([0.0, 2.0])).x[1] == pytest.approx(-0.5, abs=1e-15)
    np.testing.assert_allclose(qp.solve(rows, bounds).x, [-1.0, 0.0], rtol=0.0, atol=1e-15)  # g back to 0
    assert len(record) == 2 and record[0].g.tolist() == [0.0, 2.0] and record[1].g.tolist() == [0.0, 0.0]
    np.testing.assert_array_equal(record[1].x, [-1.0, 0.0])
    unconstrained = qp.solve(np.zeros((0, 2)), np.zeros(0), g=np.array([1.0, -4.0]))
    assert unconstrained.ok and unconstrained.violation == -math.inf
    np.testing.assert_allclose(unconstrained.x, [-1.0, 1.0], rtol=0.0, atol=1e-15)


def test_closed_form_agrees_with_daqp_on_the_nullspace_filters_reduced_qp():
    """The same merged problems as above: the two-variable closed form solves exactly where daqp
    solves (1e-12 relative) and refuses exactly where daqp finds the rows infeasible."""
    rng = np.random.default_rng(4)
    filters = {
        s: NullspaceSafetyFilter(NullspaceFilterParameters(beta=1.5, solver=s))
        for s in ("daqp", "closed_form")
    }
    assert isinstance(filters["closed_form"].qp, TwoVariableQP)
    solved = refused = 0
    for _ in range(600):
        args, _, _ = reduced_problem(rng, filters["daqp"].params.min_gain)
        d, c = (filters[s]._solve_reduced(*args) for s in ("daqp", "closed_form"))
        assert c.ok == d.ok, (c.status, d.status)
        if c.ok:
            scale = max(1.0, float(np.abs(d.x).max()))
            np.testing.assert_allclose(c.x, d.x, rtol=0.0, atol=1e-12 * scale)
            solved += 1
        else:
            assert c.status == d.status == "primal_infeasible"
            refused += 1
    assert solved > 200 and refused > 300, (solved, refused)


def test_closed_form_interface():
    qp = TwoVariableQP(np.diag([1.0, 4.0]), 3, record=[])
    res = qp.solve(np.array([[-1.0, 0.0]]), np.array([-2.0]), g=np.array([0.0, -8.0]))
    assert res.ok and res.status == "solved" and res.iterations == 1 and np.allclose(res.x, [2.0, 2.0])
    assert qp.record is not None and qp.record[-1].g.tolist() == [0.0, -8.0]
    res = qp.solve(np.array([[-1.0, 0.0]]), np.array([-2.0]))  # g back to zero
    assert np.allclose(res.x, [2.0, 0.0])
    assert qp.solve(np.array([[np.nan, 0.0]]), np.array([1.0])).status == "non_finite_input"
    bad = qp.solve(np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([-1.0, -1.0]))
    assert not bad.ok and bad.status == "primal_infeasible" and qp.solves == 4
    with pytest.raises(ValueError, match="4 constraint rows but the QP was created with 3"):
        qp.solve(np.zeros((4, 2)), np.ones(4))
    with pytest.raises(ValueError, match=r"two variables; this one has H of shape \(3, 3\)"):
        dense_qp("closed_form", np.eye(3), 1)
    with pytest.raises(ValueError, match="symmetric positive definite"):
        TwoVariableQP(np.diag([1.0, -1.0]), 1)


def test_solver_names():
    assert QP_SOLVERS == ("proxsuite", "daqp")
    assert TWO_VARIABLE_QP_SOLVERS == ("proxsuite", "daqp", "closed_form")
    assert isinstance(dense_qp("proxsuite", np.eye(2), 1), WarmStartedQP)
    assert isinstance(dense_qp("closed_form", np.eye(2), 1), TwoVariableQP)
    with pytest.raises(
        ValueError, match=r"solver must be one of \['proxsuite', 'daqp', 'closed_form'\], got 'osqp'"
    ):
        dense_qp("osqp", np.eye(2), 1)
    assert [daqp_status(f) for f in (1, -1, -4)] == ["solved", "primal_infeasible", "max_iter_reached"]
    assert daqp_status(-42) == "daqp_exit_-42" and set(DAQP_STATUS) == {2, 1, -1, -2, -3, -4, -5, -6, -7, -8}
    reasons = CartesianFilterParameters(solver="osqp").validate()
    assert reasons == ["solver must be one of ['proxsuite', 'daqp'], got 'osqp'"]
    assert NullspaceFilterParameters(solver="").validate() == [
        "solver must be one of ['proxsuite', 'daqp', 'closed_form'], got ''"
    ]
    assert NullspaceFilterParameters(solver="closed_form").validate() == []
    assert CartesianFilterParameters(solver="closed_form").validate() == [
        "solver closed_form solves QPs in two variables only (the null-space filter's); "
        "use one of ['proxsuite', 'daqp']"
    ]
