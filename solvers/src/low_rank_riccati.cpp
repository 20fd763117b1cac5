/// \file
/// RADI for the continuous filter Riccati equation (low_rank_riccati.hpp; the recursion and its
/// derivation are in docs/riccati.md, "Low-rank form: RADI"): argument checks, the loop over
/// the shifts (real steps, complex pairs in two conjugate sub-steps), compression and the
/// residual of the result.

#include "covprop/solvers/low_rank_riccati.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <memory>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/solvers/internal/lr_adi_solver.hpp"
#include "covprop/solvers/internal/lr_chunked_factor.hpp"
#include "low_rank_riccati_internal.hpp"

namespace covprop {

namespace {

using internal::LrFactor;
using internal::LrShiftedSystem;
using internal::lr::ChunkedFactor;
using internal::lr::Clock;
using internal::lr::Gram;
using internal::lr::Num;
using internal::lr::Since;
using Complex = std::complex<double>;
using CMatrix = Eigen::MatrixXcd;

bool AllFinite(const SparseMatrix& M) {
  for (Eigen::Index k = 0; k < M.nonZeros(); ++k)
    if (!std::isfinite(M.valuePtr()[k])) return false;
  return true;
}

bool IsSymmetric(const SparseMatrix& M, double tol) {
  const SparseMatrix D = M - SparseMatrix(M.transpose());
  double dmax = 0.0, mmax = 0.0;
  for (Eigen::Index k = 0; k < D.nonZeros(); ++k) dmax = std::max(dmax, std::abs(D.valuePtr()[k]));
  for (Eigen::Index k = 0; k < M.nonZeros(); ++k) mmax = std::max(mmax, std::abs(M.valuePtr()[k]));
  return dmax <= tol * mmax;
}

Matrix TimesE(const SparseMatrix* E, const Matrix& F) {
  if (!E) return F;
  Matrix out(E->rows(), F.cols());
  internal::lr::SparseTimesDense(*E, F, out);
  return out;
}
CMatrix TimesE(const SparseMatrix* E, const CMatrix& F) {
  if (!E) return F;
  const Matrix re = *E * Matrix(F.real()), im = *E * Matrix(F.imag());
  CMatrix out(F.rows(), F.cols());
  out.real() = re;
  out.imag() = im;
  return out;
}

// One RADI step from X = (A + s E)^-1 [W, E K] (docs/riccati.md): the Sherman-Morrison-Woodbury
// formula turns it into V = (A - E K C_r + s E)^-1 W, then the new block F of Z, K and W.
template <class Mat>
void Update(const Mat& X, double alpha, const Mat& Cr, const SparseMatrix* E, Mat* W, Mat* K,
            Mat* F) {
  const Eigen::Index m = W->cols(), q = K->cols();
  const auto XW = X.leftCols(m);
  const auto XK = X.rightCols(q);
  Mat S = Mat::Identity(q, q);
  S.noalias() -= Cr * XK;
  const Mat G = S.partialPivLu().solve(Mat(Cr * XW));  // C_r V
  Mat V = XW;
  V.noalias() += XK * G;
  Mat Y = Mat::Identity(m, m);
  Y.noalias() += G.adjoint() * G;
  const Eigen::LLT<Mat> llt(Y);  // I + G^H G = L L^H, positive definite
  const double ra = std::sqrt(alpha);
  *F = ra * V;
  llt.matrixU().template solveInPlace<Eigen::OnTheRight>(*F);  // F = sqrt(a) V L^-H
  Mat CF = ra * G;
  llt.matrixU().template solveInPlace<Eigen::OnTheRight>(CF);  // C_r F
  K->noalias() += *F * CF.adjoint();
  Mat EF = TimesE(E, *F);
  llt.matrixL().template solveInPlace<Eigen::OnTheRight>(EF);  // E F L^-1
  W->noalias() += ra * EF;
}

class Radi {
 public:
  Radi(const SparseMatrix& A, const Matrix& B, const Matrix& Cr, const SparseMatrix* E,
       const LowRankRiccatiOptions& opt, LowRankRiccatiSummary* s)
      : A_(A), B_(B), Cr_(Cr), E_(E), opt_(opt), s_(*s) {}

  Status Run(Matrix* Zout);

 private:
  Status Fail(Status st, const std::string& why) {
    s_.status = st;
    s_.message = why;
    return st;
  }
  Status GetFactor(Complex p, std::unique_ptr<LrFactor>* f, Complex* used);
  void RealStep(const LrFactor& f, double s, ChunkedFactor* Z);
  void PairStep(const LrFactor& f, Complex s, ChunkedFactor* Z);
  void Compress(double est, ChunkedFactor* Z, Matrix* Zout);
  void ReportResidual(const Matrix& Z, double wres);

  const SparseMatrix& A_;
  const Matrix& B_;
  const Matrix& Cr_;
  const SparseMatrix* E_;
  const LowRankRiccatiOptions& opt_;
  LowRankRiccatiSummary& s_;
  std::unique_ptr<LrShiftedSystem> sys_;
  Matrix W_, K_;  // residual factor (n x m) and K = P C_r^T (n x q)
  double nq_ = 0.0;
  bool unstable_ritz_ = false;
};

Status Radi::GetFactor(Complex p, std::unique_ptr<LrFactor>* f, Complex* used) {
  // A shift on an eigenvalue of (A, E) makes A + s E singular: FactorShift moves it off.
  std::string msg;
  const auto t0 = Clock::now();
  const Status st = sys_->FactorShift(p, f, used, &s_.factorizations, &msg);
  s_.seconds_factorization += Since(t0);
  if (st == Status::kSuccess) {
    if (*used != p)
      s_.warnings.push_back("shift " + Num(p) + " made A + s E singular; used " + Num(*used));
    return Status::kSuccess;
  }
  if (st != Status::kSingular)
    return Fail(Status::kNumericalFailure, "factorization of A + s E failed: " + msg);
  return Fail(Status::kSingular, "A + s E is singular for the shift s = " + Num(p) +
                                     " and a perturbed one: " + msg);
}

void Radi::RealStep(const LrFactor& f, double s, ChunkedFactor* Z) {
  const Eigen::Index m = W_.cols(), q = K_.cols();
  Matrix rhs(W_.rows(), m + q), X, F;
  rhs.leftCols(m) = W_;
  rhs.rightCols(q) = TimesE(E_, K_);
  f.Solve(rhs, &X);
  Update<Matrix>(X, -2.0 * s, Cr_, E_, &W_, &K_, &F);
  Z->Append(F, 1.0);
  s_.iterations += 1;
}

// The pair (s, conj s): two complex sub-steps; after both, W, K and Z Z^T are real again
// (docs/riccati.md), so their real parts are kept and Z gains [Re F1, Im F1, Re F2, Im F2]
// (F F^H = Re F Re F^T + Im F Im F^T for the real sum; the compression removes the excess).
void Radi::PairStep(const LrFactor& f, Complex s, ChunkedFactor* Z) {
  const Eigen::Index n = W_.rows(), m = W_.cols(), q = K_.cols();
  const double alpha = -2.0 * s.real();
  const CMatrix Crc = Cr_.cast<Complex>();
  CMatrix Wc = W_.cast<Complex>(), Kc = K_.cast<Complex>(), X, F1, F2;
  Matrix rhs(n, m + q);
  rhs.leftCols(m) = W_;
  rhs.rightCols(q) = TimesE(E_, K_);
  f.Solve(rhs, &X);
  Update<CMatrix>(X, alpha, Crc, E_, &Wc, &Kc, &F1);
  // (A + conj(s) E)^-1 Y = conj((A + s E)^-1 conj(Y)), with conj(Y) solved as two real parts.
  CMatrix rhs2(n, m + q);
  rhs2.leftCols(m) = Wc;
  rhs2.rightCols(q) = TimesE(E_, Kc);
  Matrix parts(n, 2 * (m + q));
  parts.leftCols(m + q) = rhs2.real();
  parts.rightCols(m + q) = -rhs2.imag();
  CMatrix Y;
  f.Solve(parts, &Y);
  X = (Y.leftCols(m + q) + Complex(0.0, 1.0) * Y.rightCols(m + q)).conjugate();
  Update<CMatrix>(X, alpha, Crc, E_, &Wc, &Kc, &F2);
  W_ = Wc.real();
  K_ = Kc.real();
  Z->Append(Matrix(F1.real()), 1.0);
  Z->Append(Matrix(F1.imag()), 1.0);
  Z->Append(Matrix(F2.real()), 1.0);
  Z->Append(Matrix(F2.imag()), 1.0);
  s_.iterations += 2;
}

void Radi::Compress(double est, ChunkedFactor* Z, Matrix* Zout) {
  const auto t0 = Clock::now();
  if (!opt_.compress || Z->cols == 0) {
    *Zout = Z->Assemble();
    Z->Release();
    s_.seconds_compression = Since(t0);
    return;
  }
  Gram gram;
  gram.Update(*Z);
  const Eigen::SelfAdjointEigenSolver<Matrix> es(gram.G);
  const Vector l = es.eigenvalues().cwiseAbs();  // ascending (rounding may make tiny ones < 0)
  // Dropping Delta P (||Delta P||_F = d) changes the residual by at most
  // 2 ||A - E K C_r||_2 ||E||_2 d + ||E||_2^2 ||C_r||_2^2 d^2 (docs/riccati.md).
  const double ne = E_ ? internal::radi::SpectralNormBound(*E_) : 1.0;
  const double ncr = Cr_.norm();
  const double nacl = internal::radi::SpectralNormBound(A_) + ne * K_.norm() * ncr;
  const double budget =
      std::max(opt_.compression_fraction * opt_.tolerance, 0.5 * (opt_.tolerance - est)) * nq_;
  Eigen::Index drop = 0;
  double d2 = 0.0;
  while (drop < l.size()) {
    const double next = d2 + l(drop) * l(drop), d = std::sqrt(next);
    if (2.0 * nacl * ne * d + ne * ne * ncr * ncr * next > budget) break;
    d2 = next;
    ++drop;
  }
  const Eigen::Index keep = l.size() - drop;
  Z->Times(es.eigenvectors().rightCols(keep), Zout);
  Z->Release();
  s_.seconds_compression = Since(t0);
}

void Radi::ReportResidual(const Matrix& Z, double wres) {
  const auto t0 = Clock::now();
  LowRankRiccatiResidual r;
  if (opt_.exact_residual) {
    r = internal::radi::ResidualNorms(A_, B_, Cr_, Z, E_);
    s_.exact_residual = true;
  } else {
    // The terms from Gram matrices (no QR); the residual is the RADI value ||W^T W||_F.
    const Matrix AZ = A_ * Z, EZ = TimesE(E_, Z);
    const Matrix Ga = AZ.transpose() * AZ, Ge = EZ.transpose() * EZ;
    const Matrix EK = EZ * (Cr_ * Z).transpose();
    r.residual = wres;
    r.lyapunov_term = std::sqrt(std::max(0.0, Ga.cwiseProduct(Ge).sum()));
    r.gain_term = (EK.transpose() * EK).norm();
    r.q_term = nq_;
  }
  s_.relative_residual = r.Relative();
  s_.rhs_relative_residual = nq_ > 0 ? r.residual / nq_ : r.residual;
  if (s_.exact_residual && s_.rhs_relative_residual > opt_.tolerance)
    s_.warnings.push_back("the residual of the result " + Num(s_.rhs_relative_residual) +
                          " exceeds the tolerance although the RADI value met it (rounding)");
  s_.seconds_residual = Since(t0);
}

Status Radi::Run(Matrix* Zout) {
  const Eigen::Index n = A_.rows(), m = B_.cols(), q = Cr_.rows();
  nq_ = (B_.transpose() * B_).norm();
  s_.symmetric = IsSymmetric(A_, opt_.symmetry_tolerance) &&
                 (!E_ || IsSymmetric(*E_, opt_.symmetry_tolerance));
  if (nq_ == 0.0) {  // B = 0: P = 0 satisfies the equation
    *Zout = Matrix::Zero(n, 0);
    s_.factorization = "none";
    s_.exact_residual = true;
    s_.relative_residual = s_.rhs_relative_residual = 0.0;
    return Status::kSuccess;
  }
  sys_ = std::make_unique<LrShiftedSystem>(A_, E_, s_.symmetric, opt_.allow_cholesky);

  auto t0 = Clock::now();
  std::vector<Complex> shifts;
  if (!opt_.shifts.empty()) {
    for (Complex p : opt_.shifts) shifts.push_back(p.imag() < 0 ? std::conj(p) : p);
  } else if (internal::radi::PenzlShifts(sys_.get(), A_, E_, s_.symmetric, opt_, &s_,
                                         &shifts) != Status::kSuccess) {
    return s_.status;
  }
  for (const Complex& z : s_.ritz_values) unstable_ritz_ = unstable_ritz_ || z.real() >= 0.0;
  s_.seconds_shifts = Since(t0);

  t0 = Clock::now();
  W_ = B_;
  K_ = Matrix::Zero(n, q);
  ChunkedFactor Z(n, m);
  std::vector<std::unique_ptr<LrFactor>> cache(shifts.size());
  std::vector<Complex> cache_used(shifts.size());
  const double w0 = nq_;
  bool converged = false;
  std::size_t next = 0;
  while (s_.iterations < opt_.max_iterations) {
    if (CancellationRequested()) return Fail(Status::kCancelled, "cancelled");
    if (next == shifts.size()) next = 0;
    if (!cache[next] && GetFactor(shifts[next], &cache[next], &cache_used[next]) !=
                            Status::kSuccess)
      return s_.status;
    const Complex s = cache_used[next];
    s_.shifts.push_back(s);
    if (s.imag() == 0.0) RealStep(*cache[next], s.real(), &Z);
    else PairStep(*cache[next], s, &Z);
    ++next;
    if (!W_.allFinite() || !K_.allFinite() || !Z.Trailing(s.imag() == 0.0 ? m : 4 * m).allFinite())
      return Fail(Status::kNumericalFailure, "non-finite values in the RADI iteration");
    const double wnorm = (W_.transpose() * W_).norm();
    s_.residual_history.push_back(wnorm / nq_);
    if (wnorm / nq_ <= opt_.tolerance) {
      converged = true;
      break;
    }
    if (wnorm > 1e8 * w0)
      return Fail(Status::kNumericalFailure,
                  "the RADI residual grows without bound (no stabilizing solution?)");
  }
  cache.clear();
  s_.seconds_iteration = Since(t0);
  s_.columns_before_compression = static_cast<int>(Z.cols);
  s_.factorization = sys_->Used();
  sys_.reset();
  if (!converged)
    return Fail(Status::kNotConverged,
                "no convergence in " + std::to_string(s_.iterations) + " iterations (residual " +
                    Num(s_.residual_history.empty() ? 1.0 : s_.residual_history.back()) +
                    ", tolerance " + Num(opt_.tolerance) + ")" +
                    (unstable_ritz_ ? "; A is not stable and the equation may have no "
                                      "stabilizing solution"
                                    : ""));
  const double est = s_.residual_history.back();
  Compress(est, &Z, Zout);
  ReportResidual(*Zout, est * nq_);
  return Status::kSuccess;
}

std::string Size(Eigen::Index r, Eigen::Index c) {
  return std::to_string(r) + " x " + std::to_string(c);
}

}  // namespace

LowRankRiccatiSummary SolveLowRankRiccati(EquationKind kind, const SparseMatrix& A,
                                          const Matrix& B, const Matrix& C, const Matrix& R,
                                          Matrix* Z, const LowRankRiccatiOptions& options,
                                          const SparseMatrix* E) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("LowRankRiccatiOptions: " + why);
  if (kind != EquationKind::kContinuous) throw InputError("low-rank form: continuous only");
  if (!Z) throw InputError("low-rank Riccati: Z must not be null");
  const Eigen::Index n = A.rows();
  if (A.cols() != n) throw InputError("A must be square, it is " + Size(A.rows(), A.cols()));
  if (n == 0) throw InputError("A is empty");
  if (B.rows() != n)
    throw InputError("B is " + Size(B.rows(), B.cols()) + " but A is " + Size(n, n));
  if (B.cols() == 0) throw InputError("B has no columns");
  if (C.cols() != n)
    throw InputError("C is " + Size(C.rows(), C.cols()) + " but A is " + Size(n, n));
  if (C.rows() == 0) throw InputError("C has no rows");
  if (R.rows() != C.rows() || R.cols() != C.rows())
    throw InputError("R is " + Size(R.rows(), R.cols()) + " but C has " +
                     std::to_string(C.rows()) + " rows");
  if (E && (E->rows() != n || E->cols() != n))
    throw InputError("E is " + Size(E->rows(), E->cols()) + " but A is " + Size(n, n));
  if (!AllFinite(A) || (E && !AllFinite(*E)) || !B.allFinite() || !C.allFinite() ||
      !R.allFinite())
    throw InputError("low-rank Riccati: non-finite entries in A, B, C, R or E");

  LowRankRiccatiSummary summary;
  summary.n = static_cast<int>(n);
  summary.m = static_cast<int>(B.cols());
  summary.p = static_cast<int>(C.rows());
  summary.generalized = E != nullptr;
  const Matrix Cr = internal::radi::WhitenedMeasurements(C, R, &summary.warnings);
  const auto t0 = Clock::now();
  try {
    Radi radi(A, B, Cr, E, options, &summary);
    summary.status = radi.Run(Z);
  } catch (const std::bad_alloc&) {
    summary.status = Status::kOutOfMemory;
    summary.message = "out of memory";
  }
  if (summary.status != Status::kSuccess) Z->resize(0, 0);
  summary.rank = static_cast<int>(Z->cols());
  summary.seconds = Since(t0);
  return summary;
}

}  // namespace covprop
