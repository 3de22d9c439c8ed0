"""The MPVI QP (Paper VI Eq. 44) against an independent dense construction solved exactly.

The dense problem is built from the coupled model of Eqs. 10-11 (matrix-exponential ZOH, Eq. 42),
the block-Toeplitz ``M_p``/``N_p`` of Eq. 50 by matrix powers, ``F = M_p^T Q_p M_p + R_p`` (Eq. 62)
and the linearized barrier of Eqs. 36-39 at every horizon step (Eq. 43) plus the current-state
row of :mod:`pandahrc.mpvi.problem`, in base (not modal) coordinates, and solved by quadprog
(exact active set). :class:`MpviProblem` works per modal axis with cached matrices.
"""

import numpy as np
import pytest
import quadprog

from pandahrc.mpvi.impedance_model import lpv_matrices, modal_model, zoh_expm
from pandahrc.mpvi.problem import MpviProblem, QpStatus

K, D, T, H = 150.0, 2.0 * np.sqrt(150.0), 0.1, 10
GAMMA, G0, MARGIN = 5.0, 100.0, 0.001


def _spd(rng, m):
    Q, _ = np.linalg.qr(rng.normal(size=(m, m)))
    return Q @ np.diag(rng.uniform(0.3, 3.0, size=m)) @ Q.T


def _dense_solution(W, rho, v, ref_p, ref_v, Ur, c, R):
    """Correction -u_tilde_0 [N] of Eq. 44 built densely in base coordinates (None: unconstrained)."""
    m = rho.size
    A, B = lpv_matrices(W, K, D)
    Phi, Gamma = zoh_expm(A, B, T)
    n = 2 * m
    Mp = np.zeros((n * H, m * H))
    Np = np.zeros((n * H, n))
    for j in range(H):
        Np[j * n : (j + 1) * n] = np.linalg.matrix_power(Phi, j + 1)
        for col in range(j + 1):
            Mp[j * n : (j + 1) * n, col * m : (col + 1) * m] = np.linalg.matrix_power(Phi, j - col) @ Gamma
    x0 = np.concatenate([ref_p[0] - rho, ref_v[0] - v])
    Xr = (Np @ x0 + Mp @ Ur.reshape(-1)).reshape(H, n)  # Eq. 47: reference behaviour
    rho_r = ref_p[1:] - Xr[:, :m]
    vel_r = ref_v[1:] - Xr[:, m:]
    F = Mp.T @ Mp + 0.1 * np.eye(m * H)  # Q = I, R = 0.1 I (Eq. 62)
    rows, bounds = [], []
    for j in range(H):
        nj = (rho_r[j] - c) / np.linalg.norm(rho_r[j] - c)
        # rho_j = rho_r_j + (M_p U~)_pos,j, rho_dot_j = vel_r_j + (M_p U~)_vel,j (Eq. 56, 60)
        sel = np.concatenate([nj, nj / GAMMA]) @ Mp[j * n : (j + 1) * n]
        rows.append(-sel)
        bounds.append(nj @ (rho_r[j] + vel_r[j] / GAMMA - c) - R)
    r0 = rho - c
    n0 = r0 / np.linalg.norm(r0)
    f_ref = K * (ref_p[0] - rho) + D * (ref_v[0] - v) + Ur[0]
    psi = np.linalg.norm(r0) - R - MARGIN + n0 @ v / GAMMA
    row0 = np.zeros(m * H)
    row0[:m] = n0 @ W / GAMMA
    rows.append(row0)
    bounds.append(n0 @ v + n0 @ W @ f_ref / GAMMA + G0 * psi)
    Cm, u = np.array(rows), np.array(bounds)
    if u.min() >= 0.0:
        return None
    x = quadprog.solve_qp(F, np.zeros(m * H), -Cm.T, -u)[0]
    return -x[:m]


@pytest.mark.parametrize("seed", range(6))
def test_condensed_qp_equals_the_dense_construction(seed):
    rng = np.random.default_rng(seed)
    m = 3
    W = _spd(rng, m)
    c, R = np.array([0.4, 0.0, 0.45]), 0.05
    # a state 1-4 cm outside the sphere, the reference pulling through the obstacle
    direction = rng.normal(size=m)
    direction /= np.linalg.norm(direction)
    rho = c + (R + rng.uniform(0.01, 0.04)) * direction
    v = -direction * rng.uniform(0.0, 0.1) + rng.normal(size=m) * 0.01
    times = T * np.arange(H + 1)
    ref_v = np.broadcast_to(-direction * 0.05, (H + 1, m)).copy()
    ref_p = rho - 0.01 * direction + times[:, None] * ref_v
    Ur = rng.normal(size=(H, m)) * 2.0
    problem = MpviProblem(m, H, T, 1, gamma=GAMMA, instant_gain=G0, instant_margin=MARGIN, eps=1e-10)
    model = modal_model(W, K, D)
    sol = problem.solve(model, rho, v, ref_p, ref_v, Ur, c[None], np.array([R]), None)
    expected = _dense_solution(W, rho, v, ref_p, ref_v, Ur, c, R)
    if expected is None:
        assert sol.status == QpStatus.UNCONSTRAINED
        np.testing.assert_array_equal(sol.correction, np.zeros(m))
    else:
        assert sol.status == QpStatus.SOLVED
        np.testing.assert_allclose(sol.correction, expected, atol=1e-5 * max(1.0, np.abs(expected).max()))
    # the same model object again: cached matrices, same answer
    again = problem.solve(model, rho, v, ref_p, ref_v, Ur, c[None], np.array([R]), None)
    np.testing.assert_allclose(again.correction, sol.correction, atol=1e-6)


def test_far_from_the_obstacle_the_solver_is_skipped():
    m = 3
    problem = MpviProblem(m, H, T, 1, gamma=GAMMA, instant_gain=G0, instant_margin=MARGIN)
    model = modal_model(np.diag([0.5, 1.0, 2.0]), K, D)
    rho = np.array([0.0, 0.0, 0.5])
    ref_p = np.broadcast_to(rho, (H + 1, m)).copy()
    sol = problem.solve(
        model,
        rho,
        np.zeros(m),
        ref_p,
        np.zeros((H + 1, m)),
        np.zeros((H, m)),
        np.array([[0.4, 0.0, 0.45]]),
        np.array([0.05]),
        None,
    )
    assert sol.status == QpStatus.UNCONSTRAINED and sol.iterations == 0
    np.testing.assert_array_equal(sol.correction, np.zeros(m))


@pytest.mark.parametrize(("linearize", "moving"), [("reference", False), ("given", False), ("given", True)])
def test_compiled_condensing_equals_the_numpy_path(linearize, moving):
    """condensing_kernel.condense fills the same X^r, rows and bounds as the numpy code (two
    obstacles, current-state rows, both linearization choices, fixed or moving centres); the QP
    then gives the same answer."""
    rng = np.random.default_rng(7)
    m = 3
    compared = 0
    for _ in range(40):
        W = _spd(rng, m)
        centers = np.array([[0.4, 0.0, 0.45], [0.3, 0.1, 0.3]]) + rng.normal(0, 0.02, (2, 3))
        radii = np.array([0.05, 0.08])
        direction = rng.normal(size=m)
        direction /= np.linalg.norm(direction)
        rho = centers[0] + (radii[0] + rng.uniform(0.005, 0.05)) * direction
        v = rng.normal(size=m) * 0.05
        times = T * np.arange(H + 1)
        ref_v = np.broadcast_to(-direction * 0.05, (H + 1, m)).copy()
        ref_p = rho - 0.01 * direction + times[:, None] * ref_v
        Ur = rng.normal(size=(H, m)) * 2.0
        lin = None if linearize == "reference" else rho + rng.normal(0, 0.01, (H, m))
        c_dot = rng.normal(size=(2, m)) * 0.01 if moving else None
        model = modal_model(W, K, D)
        out = []
        for compiled in (True, False):
            problem = MpviProblem(
                m, H, T, 2, gamma=GAMMA, instant_gain=G0, instant_margin=MARGIN, eps=1e-10, compiled=compiled
            )
            sol = problem.solve(model, rho, v, ref_p, ref_v, Ur, centers, radii, lin, c_dot)
            out.append((sol, problem._E.copy(), problem._upper.copy(), problem._C.copy()))
        (a, Ea, ua, Ca), (b, Eb, ub, Cb) = out
        np.testing.assert_allclose(Ea, Eb, atol=1e-12)
        assert a.status == b.status
        if a.status == QpStatus.SOLVED:
            np.testing.assert_allclose(ua, ub, rtol=1e-10, atol=1e-12)
            np.testing.assert_allclose(Ca, Cb, atol=1e-12)
            np.testing.assert_allclose(a.correction, b.correction, atol=1e-6)
            compared += 1
        np.testing.assert_allclose(a.reference_positions, b.reference_positions, atol=1e-12)
    assert compared >= 10  # enough of the cases have an active barrier


def test_compiled_build_equals_the_numpy_build():
    """build_condensed: the same Toeplitz matrices, map, rows and Hessian as the numpy _build."""
    rng = np.random.default_rng(11)
    for _ in range(5):
        model = modal_model(_spd(rng, 3), K, D)
        built = []
        for compiled in (True, False):
            problem = MpviProblem(3, H, T, 1, gamma=GAMMA, q_velocity=0.7, r_input=0.2, compiled=compiled)
            problem._build(model)
            if not compiled:
                problem.hessian(problem._pred)
            built.append(problem)
        a, b = built
        for field in ("position", "velocity", "alpha", "beta", "a", "b"):
            np.testing.assert_allclose(getattr(a._pred, field), getattr(b._pred, field), rtol=1e-12)
        for name in ("_map", "_neg_St", "_St2", "_VL", "_W_gamma", "_H"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize(
    ("weights", "match"),
    [
        ({"r_input": -0.1}, "R >= 0"),
        ({"q_position": 0.0, "q_velocity": 0.0, "r_input": 0.0}, "not all 0"),
        ({"gamma": -1.0}, "gamma > 0"),
        ({"q_position": -1.0}, "Q, R >= 0"),
        ({"q_velocity": float("nan")}, "Q, R >= 0"),
    ],
)
def test_weights_that_break_eq62_or_eq28_are_refused(weights, match):
    with pytest.raises(ValueError, match=match):
        MpviProblem(3, 10, 0.1, 1, **weights)
    problem = MpviProblem(3, 10, 0.1, 1)
    with pytest.raises(ValueError, match=match):
        problem.set_weights(**{"q_position": 1.0, "q_velocity": 1.0, "r_input": 0.1, "gamma": 5.0, **weights})
    assert (problem.q_position, problem.q_velocity, problem.r_input, problem.gamma) == (1.0, 1.0, 0.1, 5.0)


def test_the_weights_mpviparameters_accepts_are_accepted():
    from pandahrc.mpvi.parameters import MpviParameters

    assert not MpviParameters(r_input=0.0).validate()
    problem = MpviProblem(3, 10, 0.1, 1, r_input=0.0)  # Q > 0 alone makes the Hessian definite
    assert problem.r_input == 0.0


def test_sizes_are_checked():
    with pytest.raises(ValueError, match="horizon >= 1"):
        MpviProblem(3, 0, 0.1, 1)
    with pytest.raises(ValueError, match="step > 0"):
        MpviProblem(3, 10, 0.0, 1)


def test_the_current_state_row_takes_the_centres_velocity():
    """h_dot = n^T (rho_dot - c_dot) in the current-state row: fixed centres (None) and zero
    velocities give the same bits; a centre moving toward rho tightens the row, one moving away
    at the same speed loosens it by the same amount (the bound is linear in n^T c_dot)."""
    rng = np.random.default_rng(11)
    m = 3
    W = _spd(rng, m)
    model = modal_model(W, K, D)
    c = np.array([[0.4, 0.0, 0.45]])
    R = np.array([0.05])
    rho = c[0] + np.array([0.0, 0.0, R[0] + 0.004])  # above the centre: n = +z
    ref_p = np.broadcast_to(rho - np.array([0.0, 0.0, 0.02]), (H + 1, m)).copy()
    ref_v = np.zeros((H + 1, m))
    Ur = np.zeros((H, m))
    v = np.array([0.01, -0.02, -0.03])

    def bound(c_dot: np.ndarray | None) -> tuple[float, float]:
        problem = MpviProblem(m, H, T, 1, gamma=GAMMA, instant_gain=G0, instant_margin=MARGIN)
        problem.solve(model, rho, v, ref_p, ref_v, Ur, c, R, None, c_dot)
        row = problem._C[H, 0::H]
        return float(problem._upper[H]), float(np.linalg.norm(row))

    fixed, _ = bound(None)
    assert bound(np.zeros((1, m)))[0] == fixed
    up, scale = bound(np.array([[0.0, 0.0, 0.05]]))  # the centre rises toward rho
    down, _ = bound(np.array([[0.0, 0.0, -0.05]]))
    assert up < fixed < down
    assert scale == pytest.approx(1.0)  # unit rows (the bound scaled with its row)
    assert (fixed - up) == pytest.approx(down - fixed, rel=1e-9)


def _approach(rng, m=3):
    """A state 1-4 cm outside the sphere with the reference pulling through it (as above)."""
    c, R = np.array([0.4, 0.0, 0.45]), 0.05
    direction = rng.normal(size=m)
    direction /= np.linalg.norm(direction)
    rho = c + (R + rng.uniform(0.01, 0.04)) * direction
    v = -direction * rng.uniform(0.0, 0.1) + rng.normal(size=m) * 0.01
    times = T * np.arange(H + 1)
    ref_v = np.broadcast_to(-direction * 0.05, (H + 1, m)).copy()
    ref_p = rho - 0.01 * direction + times[:, None] * ref_v
    return rho, v, ref_p, ref_v, rng.normal(size=(H, m)) * 2.0, c, R


def test_daqp_solves_the_same_qp_as_proxsuite():
    """``solver="daqp"`` on the problems of the dense-construction test and more, one problem object
    per solver kept over all of them (warm starts, a new model each time): the same status, U_tilde
    at most one step of the rounding grid (1e-5 N at eps 1e-10) apart, and within one step of the
    dense optimum."""
    from pandahrc.mpvi.problem import QUANTUM_OVER_TOLERANCE

    grid = QUANTUM_OVER_TOLERANCE * 1e-10
    m = 3
    problems = {
        s: MpviProblem(m, H, T, 1, gamma=GAMMA, instant_gain=G0, instant_margin=MARGIN, eps=1e-10, solver=s)
        for s in ("proxsuite", "daqp")
    }
    solved = 0
    for seed in range(30):
        rng = np.random.default_rng(seed)
        W = _spd(rng, m)
        rho, v, ref_p, ref_v, Ur, c, R = _approach(rng)
        model = modal_model(W, K, D)
        a, b = (
            p.solve(model, rho, v, ref_p, ref_v, Ur, c[None], np.array([R]), None) for p in problems.values()
        )
        assert a.status == b.status
        np.testing.assert_array_equal(a.reference_positions, b.reference_positions)
        if b.status == QpStatus.SOLVED:
            steps = np.rint((b.modal_deviation - a.modal_deviation) / grid)  # both on the grid
            assert np.abs(steps).max() <= 1.0, np.abs(steps).max()
            expected = _dense_solution(W, rho, v, ref_p, ref_v, Ur, c, R)
            np.testing.assert_allclose(b.correction, expected, rtol=0.0, atol=grid)
            assert b.iterations > 0
            solved += 1
    assert solved >= 25 and problems["daqp"].retries == 0


def test_daqp_takes_the_box_as_simple_bounds_and_reports_an_infeasible_box():
    """``max_correction`` is daqp's simple bounds: an active box gives proxsuite's answer; a box too
    small for the barrier rows is infeasible on both (the controller then falls back)."""
    from pandahrc.mpvi.problem import QUANTUM_OVER_TOLERANCE

    rng = np.random.default_rng(2)
    W = _spd(rng, 3)
    model = modal_model(W, K, D)
    rho, v, ref_p, ref_v, Ur, c, R = _approach(rng)
    args = (model, rho, v, ref_p, ref_v, Ur, c[None], np.array([R]), None)
    free = MpviProblem(
        3, H, T, 1, gamma=GAMMA, instant_gain=G0, instant_margin=MARGIN, eps=1e-10, solver="daqp"
    )
    peak = float(np.abs(free.solve(*args).modal_deviation).max())
    assert peak > 0.1
    statuses = set()
    for bound in (0.9 * peak, 1e-3):
        out = []
        for solver in ("proxsuite", "daqp"):
            p = MpviProblem(
                3,
                H,
                T,
                1,
                gamma=GAMMA,
                instant_gain=G0,
                instant_margin=MARGIN,
                eps=1e-10,
                max_correction=bound,
                solver=solver,
            )
            out.append(p.solve(*args))
        a, b = out
        assert a.status == b.status
        statuses.add(b.status)
        if b.status == QpStatus.SOLVED:
            grid = QUANTUM_OVER_TOLERANCE * 1e-10  # the solution's rounding grid at eps 1e-10
            assert float(np.abs(b.modal_deviation).max()) == pytest.approx(0.9 * peak, abs=grid)
            steps = np.rint((b.modal_deviation - a.modal_deviation) / grid)
            assert np.abs(steps).max() <= 1.0, np.abs(steps).max()
        else:
            np.testing.assert_array_equal(b.correction, np.zeros(3))
            assert p.retries == 1  # daqp (built last): retried from an empty working set, then reported
    assert statuses == {QpStatus.SOLVED, QpStatus.INFEASIBLE}


def test_an_unknown_solver_is_refused():
    with pytest.raises(ValueError, match=r"solver must be one of \['proxsuite', 'daqp'\], got 'osqp'"):
        MpviProblem(3, 10, 0.1, 1, solver="osqp")
