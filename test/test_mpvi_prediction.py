"""Condensed prediction (Paper VI Eqs. 49-50) against step-by-step simulation of Eq. 41."""

import numpy as np
import pytest

from pandahrc.mpvi.impedance_model import lpv_matrices, modal_model, zoh, zoh_expm
from pandahrc.mpvi.prediction import CondensedPrediction


def _spd(rng, m, lo=0.2, hi=3.0):
    Q, _ = np.linalg.qr(rng.normal(size=(m, m)))
    return Q @ np.diag(rng.uniform(lo, hi, size=m)) @ Q.T


@pytest.mark.parametrize("mobility", [0.1, 1.0, 4.0])  # under-, critically and over-damped at d = 2 sqrt(k)
def test_closed_form_zoh_equals_matrix_exponential(mobility):
    k, d, T = 150.0, 2.0 * np.sqrt(150.0), 0.1
    model = modal_model(np.diag([mobility, 1.0 + 1e-9, 2.5]), k, d)
    Phi, Gamma = zoh(model, T)
    for i, lam in enumerate(model.mobility):
        A = np.array([[0.0, 1.0], [-k * lam, -d * lam]])
        B = np.array([[0.0], [-lam]])
        Phi_ref, Gamma_ref = zoh_expm(A, B, T)
        np.testing.assert_allclose(Phi[i], Phi_ref, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(Gamma[i], Gamma_ref[:, 0], rtol=1e-9, atol=1e-14)


def test_condensed_prediction_equals_step_by_step_eq41():
    rng = np.random.default_rng(3)
    m, h, T, k, d = 3, 10, 0.1, 150.0, 2.0 * np.sqrt(150.0)
    W = _spd(rng, m)
    x0 = rng.normal(size=2 * m) * [0.05] * m + 0.0  # [d_rho, d_rho_dot]
    x0[m:] = rng.normal(size=m) * 0.1
    U = rng.normal(size=(h, m)) * 5.0  # external force at steps 0..h-1 [N]

    # step by step, full coupled model of Eqs. 10-11, ZOH of Eq. 42 by the matrix exponential
    A, B = lpv_matrices(W, k, d)
    Phi, Gamma = zoh_expm(A, B, T)
    x = x0.copy()
    reference = []
    for j in range(h):
        x = Phi @ x + Gamma @ U[j]  # Eq. 41
        reference.append(x.copy())
    reference = np.array(reference)

    # condensed, per modal axis (Eqs. 49-50), mapped back to the base axes
    model = modal_model(W, k, d)
    V = model.basis
    cp = CondensedPrediction(h, T)
    pred = cp.build(model)
    pos, vel = cp.predict(pred, V.T @ x0[:m], V.T @ x0[m:], (U @ V).T)
    np.testing.assert_allclose(pos.T @ V.T, reference[:, :m], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(vel.T @ V.T, reference[:, m:], rtol=1e-9, atol=1e-12)


def test_dense_matrices_are_the_block_toeplitz_of_eq50():
    model = modal_model(np.diag([0.3, 0.8, 1.7]), 150.0, 24.5)
    h, T = 6, 0.1
    cp = CondensedPrediction(h, T)
    pred = cp.build(model)
    Phi, Gamma = zoh(model, T)
    for axis in range(3):
        Mp, Np = cp.dense_matrices(pred, axis)
        for j in range(h):
            np.testing.assert_allclose(
                Np[2 * j : 2 * j + 2], np.linalg.matrix_power(Phi[axis], j + 1), atol=1e-12
            )
            for col in range(h):
                block = Mp[2 * j : 2 * j + 2, col]
                expected = (
                    np.linalg.matrix_power(Phi[axis], j - col) @ Gamma[axis] if j >= col else np.zeros(2)
                )
                np.testing.assert_allclose(block, expected, atol=1e-14)
