#pragma once
/// \file
/// Declarations shared by the files of the low-rank Riccati solver (low_rank_riccati*.cpp;
/// low_rank_riccati.hpp, docs/riccati.md "Low-rank form: RADI").

#include <complex>
#include <string>
#include <vector>

#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/internal/lr_shifted_solver.hpp"
#include "covprop/solvers/low_rank_riccati.hpp"

namespace covprop::internal::radi {

using Complex = std::complex<double>;

/// Shifts from Penzl's heuristic on the pencil (A, E): Ritz values of E^-1 A and A^-1 E,
/// right-half-plane ones mirrored and doubled (RADI needs Re s < 0, not a stable A), then the min-max
/// choice (a mirrored Ritz value z becomes -2 Re z + i Im z: -conj z would make A + s E
/// singular). `summary` receives the Ritz values, factorizations, warnings and a failure.
Status PenzlShifts(LrShiftedSystem* sys, const SparseMatrix& A, const SparseMatrix* E,
                   bool symmetric, const LowRankRiccatiOptions& options,
                   LowRankRiccatiSummary* summary, std::vector<Complex>* shifts);

/// The residual norms of P = Z Z^T for the whitened C_r = L_R^-1 C (so that
/// C^T R^-1 C = C_r^T C_r).
LowRankRiccatiResidual ResidualNorms(const SparseMatrix& A, const Matrix& B, const Matrix& Cr,
                                     const Matrix& Z, const SparseMatrix* E);

/// C_r = L^-1 C for R = L L^T; InputError when R is not symmetric positive definite.
Matrix WhitenedMeasurements(const Matrix& C, const Matrix& R, std::vector<std::string>* warnings);

/// Upper bound of the spectral norm: min(||M||_F, sqrt(||M||_1 ||M||_inf)).
double SpectralNormBound(const SparseMatrix& M);

}  // namespace covprop::internal::radi
