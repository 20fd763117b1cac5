#pragma once
/// \file
/// Internal: sparse factorizations of alpha A + beta E for the low-rank ADI method.
///
/// A and E are merged onto one union pattern once, so that one symbolic analysis (CHOLMOD
/// for symmetric definite combinations, UMFPACK otherwise; real and complex UMFPACK analyses
/// created on first use) serves every shift; each shift then costs one numeric factorization.

#include <complex>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/SparseCore>

#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"

namespace covprop::internal {

/// One numeric factorization of alpha A + beta E (beta complex for complex shifts).
class LrFactor {
 public:
  virtual ~LrFactor() = default;
  /// X = (alpha A + beta E)^{-1} R for a real factor (R, X n x k).
  virtual void Solve(const Matrix& R, Matrix* X) const = 0;
  /// X = (alpha A + beta E)^{-1} R for a complex factor; R real.
  virtual void Solve(const Matrix& R, Eigen::MatrixXcd* X) const = 0;
  virtual bool is_complex() const = 0;
  virtual bool is_cholesky() const = 0;
};

/// Factorizes alpha A + beta E on the union pattern of A and E (E = I when not given).
class LrShiftedSystem {
 public:
  /// `symmetric`: A and E are symmetric, so CHOLMOD may be tried for real combinations.
  LrShiftedSystem(const Eigen::SparseMatrix<double>& A, const Eigen::SparseMatrix<double>* E,
                  bool symmetric, bool allow_cholesky);
  ~LrShiftedSystem();
  LrShiftedSystem(const LrShiftedSystem&) = delete;
  LrShiftedSystem& operator=(const LrShiftedSystem&) = delete;

  /// Factorizes alpha A + beta E (real). CHOLMOD is used when symmetric and +-(alpha A + beta E)
  /// is positive definite, UMFPACK LU otherwise. `rcond_floor`: a factorization whose
  /// reciprocal condition estimate is below it counts as singular.
  Status Factor(double alpha, double beta, std::unique_ptr<LrFactor>* factor,
                        std::string* message, double rcond_floor = 1e-14);
  /// Complex: alpha A + beta E with beta complex (UMFPACK zi).
  Status Factor(double alpha, std::complex<double> beta,
                        std::unique_ptr<LrFactor>* factor, std::string* message,
                        double rcond_floor = 1e-14);

  /// Factorizes A + p E for an ADI/RADI shift p (the real form when Im p = 0). A shift on an
  /// eigenvalue of (A, E) makes it singular; then p is moved once by a relative 1e-6 and
  /// factored again. `*used` is the shift factored (p or the moved one); `*factorizations` is
  /// increased by the numeric factorizations made. kSingular when both are singular (message:
  /// the second failure), any other failure as Factor().
  Status FactorShift(std::complex<double> p, std::unique_ptr<LrFactor>* factor,
                     std::complex<double>* used, int* factorizations, std::string* message);

  /// "cholmod", "umfpack" or "cholmod+umfpack": what the factorizations so far used.
  std::string Used() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace covprop::internal
