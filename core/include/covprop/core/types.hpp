#pragma once
/// \file
/// Basic matrix types shared by every covprop unit.

#include <Eigen/Core>

namespace covprop {

/// Dense, column-major double matrix (what LAPACK and the Matrix Market `array` format use).
using Matrix = Eigen::MatrixXd;
/// Dense double column vector.
using Vector = Eigen::VectorXd;
/// Complex vector (eigenvalues).
using ComplexVector = Eigen::VectorXcd;

}  // namespace covprop
