#pragma once
/// \file
/// Internal: the read-only matrix argument of the dense solvers' inputs (a Matrix, or a
/// column-major map of foreign memory such as a NumPy buffer, bound without a copy) and the
/// helpers that keep its results bitwise those of a Matrix.

#include <Eigen/Core>

#include "covprop/core/types.hpp"

namespace covprop::internal {

using ConstMatrixRef = Eigen::Ref<const Matrix>;  // (the alias of triangular.hpp, repeated)

/// ||M||_F summed in the order Matrix::norm() uses (one linear pass) when M is contiguous, as
/// every Matrix and every Fortran-ordered buffer is; column by column otherwise.
inline double FrobeniusNorm(const ConstMatrixRef& M) {
  if (M.outerStride() == M.rows())
    return Eigen::Map<const Vector>(M.data(), M.size()).norm();
  return M.norm();
}

}  // namespace covprop::internal
