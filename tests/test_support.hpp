#pragma once
// Shared generators and property checks for the covprop test suite, compiled once in
// tests/support.cpp: their Eigen eigen-solvers are instantiated there, not in every test.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

#include "covprop/core/types.hpp"
#include "test_paths.hpp"

namespace covprop::test {

/// Deterministic standard-normal matrix.
Matrix RandomNormal(Eigen::Index rows, Eigen::Index cols, unsigned seed);

/// Stable continuous-time F: a scaled random matrix (complex pairs included) shifted so that
/// max Re(l) = -0.5 whatever the draw.
Matrix RandomStableContinuous(Eigen::Index n, unsigned seed);

/// Stable discrete-time A: spectral radius about `radius` (< 1).
Matrix RandomStableDiscrete(Eigen::Index n, unsigned seed, double radius = 0.8);

/// Symmetric positive semidefinite Q = B B^T with B n x m, exactly symmetric (a blocked BLAS
/// product B B^T need not be bitwise symmetric, and covprop treats such a Q as non-symmetric).
Matrix RandomPsd(Eigen::Index n, Eigen::Index m, unsigned seed);

/// Smallest eigenvalue of the symmetric part, relative to the largest magnitude.
double RelativeMinEigenvalue(const Matrix& P);

/// ||P - P^T||_F / ||P||_F.
double RelativeAsymmetry(const Matrix& P);

}  // namespace covprop::test
