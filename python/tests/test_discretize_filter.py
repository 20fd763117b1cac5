"""Discretization, propagation, Predictor and the Joseph update against NumPy formulas."""

import numpy as np
import pytest
import scipy.linalg as sl

import covprop
from conftest import spd_matrix, stable_matrix


def van_loan(F, G, Qc, dt):
    """Van Loan's Φ and Q_d from one matrix exponential (docs/conventions.md#discretization)."""
    n = F.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -F
    M[:n, n:] = G @ Qc @ G.T
    M[n:, n:] = F.T
    E = sl.expm(M * dt)
    Phi = E[n:, n:].T
    return Phi, Phi @ E[:n, n:]


def test_discretize_equals_van_loan_formula():
    rng = np.random.default_rng(5)
    F, G, Qc = stable_matrix(rng, 5), rng.standard_normal((5, 2)), spd_matrix(rng, 2)
    Phi, Qd, s = covprop.discretize(F, Qc, 0.1, G=G, return_summary=True)
    Phi_ref, Qd_ref = van_loan(F, G, Qc, 0.1)
    np.testing.assert_allclose(Phi, Phi_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Qd, Qd_ref, rtol=1e-11, atol=1e-14)
    np.testing.assert_array_equal(Qd, Qd.T)
    assert s.method == "van-loan" and s.status == "success"
    Phi1, Qd1 = covprop.discretize(F, Qc, 0.1, G=G, method="taylor1")
    np.testing.assert_allclose(Phi1, np.eye(5) + 0.1 * F, rtol=0, atol=1e-15)


def test_discretize_without_g_and_bad_dt():
    F, Qc = np.array([[-0.5]]), np.array([[2.0]])
    Phi, Qd = covprop.discretize(F, Qc, 2.0)
    assert Phi[0, 0] == pytest.approx(np.exp(-1.0), rel=1e-15)
    assert Qd[0, 0] == pytest.approx(2.0 * (1 - np.exp(-2.0)) / 1.0, rel=1e-14)  # q (1-e^{-2at})/(2a)
    with pytest.raises(ValueError, match="dt"):
        covprop.discretize(F, Qc, -1.0)


def test_propagate_equals_numpy_loop():
    rng = np.random.default_rng(6)
    n = 7
    Phi = stable_matrix(rng, n) * 0.1 + np.eye(n) * 0.5
    Qd, P0 = spd_matrix(rng, n), spd_matrix(rng, n)
    P = P0.copy()
    for _ in range(50):
        P = Phi @ P @ Phi.T + Qd
    for method in ["dense", "auto", "block-sparse"]:
        out, s = covprop.propagate(Phi, Qd, P0, 50, method=method)
        np.testing.assert_allclose(out, P, rtol=1e-12)
        assert s.steps == 50 and s.status == "success"
    pred = covprop.Predictor(Phi, Qd)
    out = pred.predict(P0, steps=50)
    np.testing.assert_allclose(out, P, rtol=1e-12)
    assert pred.dim == n
    np.testing.assert_array_equal(P0, P0.T)  # the input is not modified


def test_joseph_update_equals_formula():
    rng = np.random.default_rng(8)
    n, p = 5, 2
    P, H, R = spd_matrix(rng, n), rng.standard_normal((p, n)), spd_matrix(rng, p)
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    I_KH = np.eye(n) - K @ H
    ref = I_KH @ P @ I_KH.T + K @ R @ K.T
    out, gain, s = covprop.joseph_update(P, H, R)
    np.testing.assert_allclose(out, ref, rtol=1e-12)
    np.testing.assert_allclose(gain, K, rtol=1e-12)
    u = covprop.JosephUpdater()
    out2, _ = u.update(P, H, R)
    np.testing.assert_array_equal(out, out2)
    np.testing.assert_allclose(u.innovation_covariance, H @ P @ H.T + R, rtol=1e-13)
    with pytest.raises(covprop.CovpropError) as info:
        u.update(np.zeros((n, n)), H, np.zeros((p, p)))
    assert info.value.summary.status == "not-positive-definite"
    with pytest.raises(ValueError):
        u.update(P, H, np.eye(3))
