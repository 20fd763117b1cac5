#pragma once
/// \file
/// Internal: the low-rank ADI solver behind SolveLowRankLyapunov, shared by its files
/// (solvers/src/low_rank*.cpp; the file layout is in docs/low-rank-adi.md, "Implementation").

#include <chrono>
#include <complex>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"
#include "covprop/solvers/internal/lr_chunked_factor.hpp"
#include "covprop/solvers/internal/lr_shifted_solver.hpp"
#include "covprop/solvers/internal/lr_sparse_product.hpp"  // SparseTimesDense
#include "covprop/solvers/internal/number_text.hpp"
#include "covprop/solvers/low_rank.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop::internal::lr {

using Complex = std::complex<double>;
using Clock = std::chrono::steady_clock;

inline double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Numbers in messages and reports: reals with 3 significant digits (number_text.hpp), complex
/// numbers with 4.
using internal::Num;
std::string Num(Complex z);

/// The denominator of the contract relative residual (docs/conventions.md) from the norms of
/// A, E, X and B B^T.
inline double Denominator(EquationKind kind, double na, double ne, double np, double nq) {
  return kind == EquationKind::kContinuous ? 2.0 * na * ne * np + nq
                                           : (na * na + ne * ne) * np + nq;
}

/// One solve: Run() iterates the continuous equation (the original, or the Cayley transform of
/// the discrete one) and fills the summary. The steps are in the order Run() takes them.
class AdiSolver {
 public:
  AdiSolver(EquationKind kind, const SparseMatrix& A, const Matrix& B, const SparseMatrix* E,
            const LowRankOptions& options, LowRankSummary* summary)
      : kind_(kind), A0_(A), B0_(B), E0_(E), opt_(options), s_(*summary) {}

  Status Run(Matrix* Z);

 private:
  // The state of the ADI loop: the residual factor W, per-step buffers (allocated once), the
  // shifts being cycled and the factorizations kept for them.
  struct Loop {
    Matrix W, V, EV;
    std::vector<Complex> shifts;
    std::vector<std::unique_ptr<LrFactor>> cache;
    std::vector<Complex> cache_used;  // the shift each cached factor was made for
    std::size_t next = 0;             // index of the next shift
    Eigen::Index cycle_start_cols = 0;  // columns of Z when the current shift cycle began
    double pnorm = 0.0;  // ||X||_F as last computed (X only grows: a lower bound)
    double w0 = 0.0;     // ||W^T W||_F at the start
  };

  Status Fail(Status status, const std::string& message) {
    s_.status = status;
    s_.message = message;
    return status;
  }
  // Ritz value of the (transformed) continuous pencil, shown in the original's terms.
  Complex Original(Complex mu) const {
    return kind_ == EquationKind::kContinuous ? mu : (1.0 + mu) / (1.0 - mu);
  }
  bool UserShifts() const { return !opt_.shifts.empty(); }
  double ResidualMeasure(double wnorm, double pnorm) const {
    const double res = kind_ == EquationKind::kContinuous ? wnorm : 0.5 * wnorm;
    if (!opt_.contract_residual) return nq_ > 0 ? res / nq_ : res;
    const double den = Denominator(kind_, na_, ne_, pnorm, nq_);
    return den > 0 ? res / den : res;
  }

  // ---- the iterated problem (low_rank_adi.cpp) ----
  void SetUpIteratedProblem();

  // ---- shifts (low_rank_shifts.cpp) ----
  Status InitialShifts(std::vector<Complex>* shifts);
  Status CheckStable(const std::vector<Complex>& ritz);
  Status PenzlShifts(std::vector<Complex>* shifts);
  Status ProjectionShifts(const Matrix& Y, bool initial, std::vector<Complex>* shifts);
  // At the end of a cycle: fresh projection shifts from the latest ADI columns and W.
  Status RefreshProjectionShifts(const ChunkedFactor& Z, Loop* loop);

  // ---- the ADI loop (low_rank_adi.cpp) ----
  // Until the measure meets the tolerance (*converged) or the iteration cap; a failure status
  // (non-finite values, growth, a singular shift) stops it early.
  Status Iterate(std::vector<Complex> shifts, ChunkedFactor* Z, Gram* gram, bool* converged);
  // The factorization of A + p E for the next shift (cached, or made into *local); *used is
  // the shift it is for (p, or p nudged off an eigenvalue).
  Status FactorForNextShift(Loop* loop, std::unique_ptr<LrFactor>* local, const LrFactor** f,
                            Complex* used);
  Status GetFactor(Complex p, std::unique_ptr<LrFactor>* f, Complex* used);
  // One ADI step with a real shift p, or with the pair (q, conj q) in real arithmetic: W is
  // updated, the new columns appended to Z.
  void RealShiftStep(const LrFactor& f, double p, Loop* loop, ChunkedFactor* Z);
  void ComplexPairStep(const LrFactor& f, Complex q, Loop* loop, ChunkedFactor* Z);
  // The stopping measure after a step (refreshing ||X||_F from the Gram matrix when the
  // contract measure is near the tolerance).
  double StepMeasure(double wnorm, const ChunkedFactor& Z, Gram* gram, double* pnorm);

  // ---- compression (low_rank_compression.cpp) ----
  // Z (released afterwards) into *Zout, compressed when asked; *pnorm = ||Z^T Z||_F of the
  // ADI factor, *pnorm_out that of the result.
  // When the exact residual takes the identity route (IdentityRoute; *identity), also
  // *dropped = Z V_d, the dropped directions: Z Z^T = Zout Zout^T + dropped dropped^T.
  void Compress(double est, ChunkedFactor* Z, Gram* gram, Matrix* Zout, double* pnorm_adi,
                double* pnorm_result, Matrix* dropped, bool* identity);
  // Whether the exact residual goes the identity route (docs/low-rank-adi.md#exact-residual):
  // a continuous equation iterated with real shifts only, and fewer flops than the QR of
  // [A Z, E Z, B] for `c` ADI columns of which `keep` are kept.
  bool IdentityRoute(Eigen::Index c, Eigen::Index keep) const;
  // How many of the smallest eigen-directions (l ascending) may be dropped: the bound on the
  // change of the stopping measure stays within the compression budget.
  Eigen::Index DirectionsToDrop(const Vector& l, double est, double pnorm) const;

  // ---- the residual of the result (low_rank_residual.cpp) ----
  // With `dropped` (non-null), the identity route, which falls back to the QR when its probe
  // check fails.
  void ReportResidual(const Matrix& Z, double est, double pnorm, double pnorm_out,
                      const Matrix* dropped);
  // ||W W^T - (A D (E D)^T + E D (A D)^T)||_F for D = dropped (the residual of Z Z^T by the ADI
  // identity; from the Gram matrix of [W, A D, E D] when its rounding allows, relative to
  // max(value, floor), else its QR), and in *discrepancy a probabilistic bound on its distance
  // from the directly evaluated residual of Z Z^T (Gaussian probes).
  double IdentityResidualNorm(const Matrix& Z, const Matrix& dropped, double floor,
                              double* discrepancy) const;

  EquationKind kind_;
  const SparseMatrix& A0_;
  const Matrix& B0_;
  const SparseMatrix* E0_;
  const LowRankOptions& opt_;
  LowRankSummary& s_;

  // The continuous problem that is iterated (the original, or its Cayley transform).
  SparseMatrix A_, E_;
  bool has_e_ = false;  // E_ is meaningful (generalized, or discrete after Cayley)
  Matrix B_;
  std::unique_ptr<LrShiftedSystem> sys_;
  // The last ADI residual factor W (R(Z Z^T) = W W^T for the uncompressed Z, in exact
  // arithmetic) and whether every step used a real shift (the identity's premise).
  Matrix w_final_;
  bool real_steps_only_ = true;
  double na_ = 0, ne_ = 1, nq_ = 0;
};

}  // namespace covprop::internal::lr
