"""Filter Riccati equations against SciPy's solve_continuous_are / solve_discrete_are."""

import numpy as np
import pytest
import scipy.linalg as sl
import scipy.sparse as sp

import covprop
from conftest import spd_matrix, stable_matrix


def problem(seed, n=6, p=2):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) / np.sqrt(n)
    C = rng.standard_normal((p, n))
    return A, C, spd_matrix(rng, n), spd_matrix(rng, p), rng


@pytest.mark.parametrize("method", ["auto", "doubling", "newton", "schur"])
def test_continuous_equals_scipy(method):
    A, C, Q, R, _ = problem(1)
    P, s = covprop.solve_riccati(A, C, Q, R, method=method)
    # F P + P Fᵀ − P Cᵀ R⁻¹ C P + Q = 0 is SciPy's equation for a = Fᵀ, b = Cᵀ.
    ref = sl.solve_continuous_are(A.T, C.T, Q, R)
    np.testing.assert_allclose(P, ref, rtol=1e-10)
    assert s.status == "success" and s.method != "auto" and s.relative_residual <= 1e-14
    np.testing.assert_allclose(s.gain, P @ C.T @ np.linalg.inv(R), rtol=1e-10)
    assert s.posterior is None
    assert np.max(np.linalg.eigvals(A - s.gain @ C).real) < 0  # stabilizing


def test_discrete_equals_scipy_gain_posterior():
    A, C, Q, R, _ = problem(2)
    P, s = covprop.riccati("discrete", A, C, Q, R)
    ref = sl.solve_discrete_are(A.T, C.T, Q, R)
    np.testing.assert_allclose(P, ref, rtol=1e-10)
    Sinn = C @ P @ C.T + R
    np.testing.assert_allclose(s.gain, A @ P @ C.T @ np.linalg.inv(Sinn), rtol=1e-10)
    np.testing.assert_allclose(s.posterior, P - P @ C.T @ np.linalg.solve(Sinn, C @ P),
                               rtol=1e-10, atol=1e-12)
    assert s.kind == "discrete" and s.p == 2 and s.n == 6
    assert covprop.riccati_relative_residual("discrete", A, C, Q, R, P) <= 1e-14


def test_cross_covariance_equals_scipy():
    A, C, Q, R, rng = problem(3)
    S = 0.1 * rng.standard_normal((6, 2))
    P, s = covprop.solve_riccati(A, C, Q, R, kind="discrete", S=S)
    ref = sl.solve_discrete_are(A.T, C.T, Q, R, s=S)
    np.testing.assert_allclose(P, ref, rtol=1e-9)
    assert s.cross_covariance


def test_low_rank_riccati_matches_dense():
    n = 120
    A = sp.diags([np.ones(n - 1), -2.0 * np.ones(n), np.ones(n - 1)], [-1, 0, 1]) * 50.0
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, n))
    C[0, -1] = 1.0
    R = np.eye(1)
    Z, s = covprop.solve_riccati_low_rank(A, B, C, R, tolerance=1e-12)
    ref = sl.solve_continuous_are(A.toarray().T, C.T, B @ B.T, R)
    np.testing.assert_allclose(Z @ Z.T, ref, atol=1e-9 * np.abs(ref).max())
    assert s.status == "success" and s.rank == Z.shape[1]


def test_bad_input_and_failure():
    A, C, Q, R, _ = problem(4)
    with pytest.raises(ValueError, match="R"):
        covprop.solve_riccati(A, C, Q, np.eye(3))
    with pytest.raises(ValueError):
        covprop.solve_riccati(A, C, Q, -np.eye(2))  # R not positive definite
    # An unstable mode the measurement does not see: no stabilizing solution.
    A2 = np.diag([1.0, -1.0])
    C2 = np.array([[0.0, 1.0]])
    with pytest.raises(covprop.CovpropError) as info:
        covprop.solve_riccati(A2, C2, np.eye(2), np.eye(1))
    assert info.value.summary.status != "success"
    assert any(m["undetectable"] for m in info.value.summary.modes)
    _, s = covprop.solve_riccati(A2, C2, np.eye(2), np.eye(1), check=False)
    assert s.status == info.value.summary.status
