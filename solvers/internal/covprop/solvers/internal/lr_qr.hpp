#pragma once
/// \file
/// Internal: the triangular factor of a tall matrix, for the exact low-rank residuals
/// (solvers/src/low_rank_qr.cpp; docs/low-rank-adi.md, "Exact residual").

#include "covprop/core/types.hpp"

namespace covprop::internal::lr {

/// The c x c upper triangle T of the Householder QR factorization U = Q T of the n x c matrix
/// U (destroyed); rows of T beyond n are zero when c > n. False when LAPACK reports an error.
bool HouseholderTriangle(Matrix* U, Matrix* T);

}  // namespace covprop::internal::lr
