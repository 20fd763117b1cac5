#pragma once
/// \file
/// Residuals in double-double arithmetic (error-free transformations with FMA), for iterative
/// refinement: the residual of a nearly exact solution is computed with ~106 bits, then rounded.

#include "covprop/core/types.hpp"

namespace covprop {

/// \f$R = A P B^T + B P A^T + Q\f$ (continuous; B = I for the standard form, pass nullptr).
Matrix ContinuousResidualExtended(const Matrix& A, const Matrix& P, const Matrix& Q,
                                  const Matrix* E = nullptr);
/// \f$R = A P A^T - E P E^T + Q\f$ (discrete; E = I when nullptr).
Matrix DiscreteResidualExtended(const Matrix& A, const Matrix& P, const Matrix& Q,
                                const Matrix* E = nullptr);
/// \f$W = A B\f$ in double-double; result split into hi + lo (W = hi + lo to ~106 bits).
void ProductExtended(const Matrix& A, const Matrix& B, Matrix* hi, Matrix* lo);

}  // namespace covprop
