"""Shared fixtures of the pytest suite (run by CTest: python/CMakeLists.txt)."""

import os
import pathlib
import shutil

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def root():
    return ROOT


@pytest.fixture
def cli():
    """The covprop tool of the same build (COVPROP_CLI from CTest, else build/bin/covprop)."""
    path = os.environ.get("COVPROP_CLI") or str(ROOT / "build" / "bin" / "covprop")
    if not (os.path.exists(path) or shutil.which(path)):
        pytest.skip("covprop tool not built")
    return path


def stable_matrix(rng, n, margin=0.5):
    """A random well-conditioned stable (continuous) matrix: eigenvalues with Re <= -margin."""
    A = rng.standard_normal((n, n)) / np.sqrt(n)
    shift = np.max(np.linalg.eigvals(A).real) + margin
    return A - shift * np.eye(n)


def spd_matrix(rng, n):
    B = rng.standard_normal((n, n))
    return B @ B.T / n + np.eye(n)


def continuous_residual(A, Q, P):
    """docs/conventions.md: ‖A P + P Aᵀ + Q‖_F / (2 ‖A‖_F ‖P‖_F + ‖Q‖_F), in NumPy."""
    f = np.linalg.norm
    return f(A @ P + P @ A.T + Q) / (2 * f(A) * f(P) + f(Q))


def discrete_residual(A, Q, P):
    f = np.linalg.norm
    return f(A @ P @ A.T - P + Q) / (f(A) ** 2 * f(P) + f(P) + f(Q))
