"""Dense, factored and low-rank Lyapunov/Stein solves against SciPy and closed forms."""

import numpy as np
import pytest
import scipy.linalg as sl
import scipy.sparse as sp

import covprop
from conftest import continuous_residual, discrete_residual, spd_matrix, stable_matrix

METHODS = ["bartels-stewart", "hammarling", "smith", "doubling", "sign", "block-triangular"]


@pytest.mark.parametrize("n", [1, 5, 30])
def test_continuous_equals_scipy(n):
    rng = np.random.default_rng(n)
    A, Q = stable_matrix(rng, n), spd_matrix(rng, n)
    P, s = covprop.solve_lyapunov(A, Q)
    ref = sl.solve_continuous_lyapunov(A, -Q)
    assert s.status == "success" and s.kind == "continuous" and s.method != "auto"
    np.testing.assert_allclose(P, ref, rtol=1e-11, atol=1e-13 * np.abs(ref).max())
    assert continuous_residual(A, Q, P) <= 1e-14
    assert s.relative_residual <= 1e-14 and s.is_covariance and s.stable and s.n == n


@pytest.mark.parametrize("n", [1, 5, 30])
def test_discrete_equals_scipy(n):
    rng = np.random.default_rng(100 + n)
    A = rng.standard_normal((n, n))
    A *= 0.8 / np.max(np.abs(np.linalg.eigvals(A)))
    Q = spd_matrix(rng, n)
    P, s = covprop.solve_lyapunov(A, Q, kind="discrete")
    ref = sl.solve_discrete_lyapunov(A, Q)
    np.testing.assert_allclose(P, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
    assert discrete_residual(A, Q, P) <= 1e-14 and s.kind == "discrete"


def test_residual_where_scipy_is_worse():
    # Stein equations with the spectral radius near 1: SciPy's solve_discrete_lyapunov leaves
    # residuals of 1e-16 to 1e-14, covprop's refined solve stays near 1e-17.
    rng = np.random.default_rng(11)
    worse = 0
    for _ in range(3):
        n = 30
        A = rng.standard_normal((n, n))
        A *= 0.999 / np.max(np.abs(np.linalg.eigvals(A)))
        Q = spd_matrix(rng, n)
        P, s = covprop.solve_lyapunov(A, Q, kind="discrete")
        ours = discrete_residual(A, Q, P)
        theirs = discrete_residual(A, Q, sl.solve_discrete_lyapunov(A, Q))
        assert ours <= 1e-14 and ours <= theirs
        worse += theirs > 10 * ours
    assert worse >= 2


@pytest.mark.parametrize("method", METHODS)
def test_every_method_solves_the_resonator(method):
    # docs: examples/data/README.md, P = diag(0.092821782178217822, 0.375) for q = 0.3.
    F = np.array([[0.0, 1.0], [-4.04, -0.4]])
    Q = np.diag([0.0, 0.3])
    P, s = covprop.solve_lyapunov(F, Q, method=method)
    assert s.method == method
    np.testing.assert_allclose(P, np.diag([0.092821782178217822, 0.375]), rtol=1e-13, atol=1e-15)


def test_generalized_and_options():
    rng = np.random.default_rng(7)
    n = 6
    A, Q = stable_matrix(rng, n), spd_matrix(rng, n)
    E = np.eye(n) + 0.1 * rng.standard_normal((n, n))
    P, s = covprop.solve_lyapunov(A, Q, E=E, refinement_steps=0, num_threads=1)
    assert s.generalized
    R = A @ P @ E.T + E @ P @ A.T + Q
    assert np.linalg.norm(R) <= 1e-13 * (2 * np.linalg.norm(A) * np.linalg.norm(E) * np.linalg.norm(P))
    assert s.refinement_steps == 0
    assert covprop.relative_residual("continuous", A, Q, P, E) == pytest.approx(s.relative_residual, abs=1e-16)


def test_factor():
    rng = np.random.default_rng(3)
    A, B = stable_matrix(rng, 8), rng.standard_normal((8, 2))
    L, s = covprop.solve_lyapunov_factor(A, B)
    P = sl.solve_continuous_lyapunov(A, -B @ B.T)
    np.testing.assert_allclose(L @ L.T, P, rtol=1e-10, atol=1e-12 * np.abs(P).max())


def test_conventions_spelling():
    P1, _ = covprop.lyap("discrete", [[0.5]], [[3.0]])
    assert P1[0, 0] == pytest.approx(4.0, rel=1e-15)  # 3 / (1 - 0.25)


def test_low_rank_matches_dense():
    n = 200
    main = -2.0 * np.ones(n)
    off = np.ones(n - 1)
    A = sp.diags([off, main, off], [-1, 0, 1], format="csc") * (n + 1) ** 2 / 50.0
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    Z, s = covprop.solve_lyapunov_low_rank(A, B, tolerance=1e-12)
    assert s.status == "success" and s.rank == Z.shape[1] and s.rank < n and s.symmetric
    P = sl.solve_continuous_lyapunov(A.toarray(), -B @ B.T)
    np.testing.assert_allclose(Z @ Z.T, P, atol=1e-10 * np.abs(P).max())
    # another sparse format and a dense A are converted to CSC
    Z2, _ = covprop.solve_lyapunov_low_rank(A.tocsr(), B, tolerance=1e-12)
    np.testing.assert_array_equal(Z, Z2)


def test_bad_input_is_value_error():
    F = np.array([[-1.0, 0.0], [0.0, -2.0]])
    with pytest.raises(ValueError, match=r"^Q must be 2 x 2$"):
        covprop.solve_lyapunov(F, np.eye(3))
    with pytest.raises(ValueError, match="A must be square"):
        covprop.solve_lyapunov(np.ones((2, 3)), np.eye(2))
    with pytest.raises(ValueError, match="not finite|non-finite|NaN|nan"):
        covprop.solve_lyapunov(np.array([[np.nan, 0.0], [0.0, -1.0]]), np.eye(2))
    with pytest.raises(ValueError, match="not finite|non-finite|inf"):
        covprop.solve_lyapunov(F, np.array([[np.inf, 0.0], [0.0, 1.0]]))
    with pytest.raises(ValueError, match="kind: unknown name 'sideways'"):
        covprop.solve_lyapunov(F, np.eye(2), kind="sideways")
    with pytest.raises(ValueError, match="method: unknown name 'magic'"):
        covprop.solve_lyapunov(F, np.eye(2), method="magic")
    with pytest.raises(ValueError, match="^LyapunovOptions: "):
        covprop.solve_lyapunov(F, np.eye(2), max_iterations=-3)
    with pytest.raises(ValueError, match="Q must be a numeric array"):
        covprop.solve_lyapunov(F, "abc")
    with pytest.raises(ValueError, match="3 dimensions"):
        covprop.solve_lyapunov(F, np.zeros((2, 2, 2)))
    with pytest.raises(TypeError, match="unexpected keyword argument 'tolerence'"):
        covprop.solve_lyapunov(F, np.eye(2), tolerence=1e-3)


def test_failure_raises_covprop_error_or_returns_summary():
    F = np.diag([1.0, -1.0])  # λ1 + λ2 = 0: no unique solution
    with pytest.raises(covprop.CovpropError) as info:
        covprop.solve_lyapunov(F, np.eye(2))
    e = info.value
    assert isinstance(e, RuntimeError)
    assert e.summary.status == "no-unique-solution" == e.status
    assert e.summary.message and e.summary.message in str(e)
    assert len(e.summary.offending_eigenvalues) >= 1
    P, s = covprop.solve_lyapunov(F, np.eye(2), check=False)
    assert s.status == "no-unique-solution"
    assert "no-unique-solution" in s.brief_report() and "no-unique-solution" in repr(s)
    assert "success" in covprop.status_names()
