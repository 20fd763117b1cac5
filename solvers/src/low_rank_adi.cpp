/// \file
/// The low-rank ADI iteration (docs/low-rank-adi.md): the iterated continuous problem (the
/// Cayley transform of a discrete one), the loop over the shifts with its real and complex-pair
/// steps, and Run(), which puts shifts, loop, compression and residual together.

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "covprop/solvers/internal/lr_adi_solver.hpp"

namespace covprop::internal::lr {

namespace {

double MaxAbs(const SparseMatrix& M) {
  double m = 0.0;
  for (Eigen::Index k = 0; k < M.nonZeros(); ++k) m = std::max(m, std::abs(M.valuePtr()[k]));
  return m;
}

bool IsSymmetric(const SparseMatrix& M, double tol) {
  const SparseMatrix D = M - SparseMatrix(M.transpose());
  return MaxAbs(D) <= tol * MaxAbs(M);
}

SparseMatrix Identity(Eigen::Index n) {
  SparseMatrix I(n, n);
  I.setIdentity();
  return I;
}

}  // namespace

void AdiSolver::SetUpIteratedProblem() {
  const Eigen::Index n = A0_.rows();
  if (kind_ == EquationKind::kContinuous) {
    A_ = A0_;
    if (E0_) E_ = *E0_;
    has_e_ = E0_ != nullptr;
    B_ = B0_;
  } else {
    // Cayley: (A - E) X (A + E)^T + (A + E) X (A - E)^T + 2 B B^T = 2 (A X A^T - E X E^T + B B^T).
    const SparseMatrix Eo = E0_ ? *E0_ : Identity(n);
    A_ = A0_ - Eo;
    E_ = A0_ + Eo;
    has_e_ = true;
    B_ = std::sqrt(2.0) * B0_;
  }
  A_.makeCompressed();
  if (has_e_) E_.makeCompressed();
  na_ = A0_.norm();
  ne_ = E0_ ? E0_->norm() : 1.0;
  nq_ = (B0_.transpose() * B0_).norm();
  s_.symmetric = IsSymmetric(A_, opt_.symmetry_tolerance) &&
                 (!has_e_ || IsSymmetric(E_, opt_.symmetry_tolerance));
  sys_ = std::make_unique<LrShiftedSystem>(A_, has_e_ ? &E_ : nullptr, s_.symmetric,
                                           opt_.allow_cholesky);
}

Status AdiSolver::Run(Matrix* Zout) {
  const Eigen::Index n = A0_.rows(), m = B0_.cols();
  const auto t_start = Clock::now();
  SetUpIteratedProblem();
  if (nq_ == 0.0) {  // B = 0: X = 0 exactly
    *Zout = Matrix::Zero(n, 0);
    s_.factorization = "none";
    s_.exact_residual = true;
    s_.seconds = Since(t_start);
    return Status::kSuccess;
  }

  // Shifts.
  auto t0 = Clock::now();
  std::vector<Complex> shifts;
  if (InitialShifts(&shifts) != Status::kSuccess) return s_.status;
  s_.seconds_shifts = Since(t0);

  t0 = Clock::now();
  ChunkedFactor Z(n, m);
  Gram gram;
  bool converged = false;
  if (Iterate(std::move(shifts), &Z, &gram, &converged) != Status::kSuccess) return s_.status;
  s_.seconds_iteration = Since(t0);
  s_.columns_before_compression = static_cast<int>(Z.cols);
  s_.factorization = sys_->Used();
  sys_.reset();  // after the factors Iterate cached (gone with its loop state)
  if (!converged) {
    return Fail(Status::kNotConverged,
                "no convergence in " + std::to_string(s_.iterations) +
                    " iterations (residual " +
                    Num(s_.residual_history.empty() ? 0.0 : s_.residual_history.back()) +
                    ", tolerance " + Num(opt_.tolerance) + ")");
  }
  const double est = s_.residual_history.back();
  double pnorm = 0.0, pnorm_out = 0.0;
  Matrix dropped;
  bool identity = false;
  Compress(est, &Z, &gram, Zout, &pnorm, &pnorm_out, &dropped, &identity);
  ReportResidual(*Zout, est, pnorm, pnorm_out, identity ? &dropped : nullptr);
  s_.seconds = Since(t_start);
  return Status::kSuccess;
}

Status AdiSolver::Iterate(std::vector<Complex> shifts, ChunkedFactor* Z, Gram* gram,
                          bool* converged) {
  const Eigen::Index n = A0_.rows(), m = B0_.cols();
  Loop loop;
  loop.W = B_;
  loop.V.resize(n, m);
  loop.EV.resize(n, m);
  loop.cache.resize(shifts.size());
  loop.cache_used.resize(shifts.size());
  loop.shifts = std::move(shifts);
  loop.w0 = (loop.W.transpose() * loop.W).norm();
  *converged = false;
  while (s_.iterations < opt_.max_iterations) {
    if (opt_.cancel.IsCancelled())  // once per iteration: a token or the process-wide request
      return Fail(Status::kCancelled, "cancelled after " + std::to_string(s_.iterations) +
                                          " iterations");
    if (loop.next == loop.shifts.size()) {
      if (opt_.shift_strategy == ShiftStrategy::kProjection && !UserShifts() &&
          RefreshProjectionShifts(*Z, &loop) != Status::kSuccess)
        return s_.status;
      loop.next = 0;
    }
    std::unique_ptr<LrFactor> local;
    const LrFactor* f = nullptr;
    Complex q;
    if (FactorForNextShift(&loop, &local, &f, &q) != Status::kSuccess) return s_.status;
    s_.shifts.push_back(q);
    if (q.imag() != 0.0) real_steps_only_ = false;
    if (q.imag() == 0.0)
      RealShiftStep(*f, q.real(), &loop, Z);
    else
      ComplexPairStep(*f, q, &loop, Z);
    ++loop.next;
    // W and the appended columns (scaled V, or Vr and Vi) are finite together with V.
    if (!loop.W.allFinite() ||
        !(q.imag() == 0.0 ? loop.V.allFinite() : Z->Trailing(2 * m).allFinite()))
      return Fail(Status::kNumericalFailure, "non-finite values in the ADI iteration");
    const double wnorm = (loop.W.transpose() * loop.W).norm();
    const double measure = StepMeasure(wnorm, *Z, gram, &loop.pnorm);
    s_.residual_history.push_back(measure);
    if (measure <= opt_.tolerance) {
      *converged = true;
      w_final_ = std::move(loop.W);
      break;
    }
    if (wnorm > 1e8 * loop.w0)
      return Fail(Status::kUnstable,
                  "the ADI residual grows without bound (the pencil is probably not stable)");
  }
  return Status::kSuccess;
}

Status AdiSolver::FactorForNextShift(Loop* loop, std::unique_ptr<LrFactor>* local,
                                     const LrFactor** f, Complex* used) {
  const std::size_t next = loop->next;
  const Complex p = loop->shifts[next];
  if (loop->cache[next]) {
    *f = loop->cache[next].get();
    *used = loop->cache_used[next];
    return Status::kSuccess;
  }
  *used = p;
  if (GetFactor(p, local, used) != Status::kSuccess) return s_.status;
  *f = local->get();
  if (opt_.cache_factorizations &&
      (UserShifts() || opt_.shift_strategy == ShiftStrategy::kPenzl)) {
    loop->cache[next] = std::move(*local);
    loop->cache_used[next] = *used;
  }
  return Status::kSuccess;
}

Status AdiSolver::GetFactor(Complex p, std::unique_ptr<LrFactor>* f, Complex* used) {
  // A shift on an eigenvalue of (A, E) makes A + p E singular: FactorShift moves it off.
  std::string msg;
  const auto t0 = Clock::now();
  const Status st = sys_->FactorShift(p, f, used, &s_.factorizations, &msg);
  s_.seconds_factorization += Since(t0);
  if (st == Status::kSuccess) {
    if (*used != p)
      s_.warnings.push_back("shift " + Num(p) + " made A + p E singular; used " + Num(*used));
    return Status::kSuccess;
  }
  if (st != Status::kSingular)
    return Fail(Status::kNumericalFailure, "factorization of A + p E failed: " + msg);
  return Fail(Status::kSingular, "A + p E is singular for the shift p = " + Num(p) +
                  " and a perturbed one (the shift hits an eigenvalue): " + msg);
}

void AdiSolver::RealShiftStep(const LrFactor& f, double pr, Loop* loop, ChunkedFactor* Z) {
  Matrix& W = loop->W;
  Matrix& V = loop->V;
  Matrix& EV = loop->EV;
  f.Solve(W, &V);
  if (has_e_) {
    SparseTimesDense(E_, V, EV);
    W.noalias() -= (2.0 * pr) * EV;
  } else {
    W.noalias() -= (2.0 * pr) * V;
  }
  Z->Append(V, std::sqrt(-2.0 * pr));
  s_.iterations += 1;
}

// The pair (q, conj q) in real arithmetic (Benner, Kürschner & Saak 2013).
void AdiSolver::ComplexPairStep(const LrFactor& f, Complex q, Loop* loop, ChunkedFactor* Z) {
  Matrix& W = loop->W;
  Matrix& EV = loop->EV;
  Eigen::MatrixXcd V;
  f.Solve(W, &V);
  const double delta = q.real() / q.imag();
  const double gamma = 2.0 * std::sqrt(-q.real());
  Matrix Vr = V.real() + delta * V.imag();
  Matrix Vi = std::sqrt(delta * delta + 1.0) * V.imag();
  // W <- W - 2 Re(p) E (V + V2) with V2 = conj(V) + 2 delta Im(V) = W + gamma^2 E Vr.
  if (has_e_) {
    SparseTimesDense(E_, Vr, EV);
    W.noalias() += (gamma * gamma) * EV;
  } else {
    W.noalias() += (gamma * gamma) * Vr;
  }
  Z->Append(Vr, gamma);
  Z->Append(Vi, gamma);
  s_.iterations += 2;
}

double AdiSolver::StepMeasure(double wnorm, const ChunkedFactor& Z, Gram* gram, double* pnorm) {
  const Eigen::Index m = B0_.cols();
  double measure = ResidualMeasure(wnorm, *pnorm);
  if (opt_.contract_residual && measure > opt_.tolerance &&
      (measure <= 1e3 * opt_.tolerance || Z.cols - gram->done >= 8 * m)) {
    gram->Update(Z);  // ||X||_F only grows (X_k increases), so a stale value is a safe bound
    *pnorm = gram->FrobeniusNorm();
    measure = ResidualMeasure(wnorm, *pnorm);
  }
  return measure;
}

}  // namespace covprop::internal::lr
