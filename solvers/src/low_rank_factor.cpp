/// \file
/// Sparse factorizations of alpha A + beta E for the low-rank ADI method (CHOLMOD / UMFPACK).

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <new>
#include <stdexcept>

#include <cholmod.h>
#include <umfpack.h>

#include "covprop/solvers/internal/lr_shifted_solver.hpp"
#include "covprop/core/error.hpp"

namespace covprop::internal {

struct LrShiftedSystem::Impl {
  int n = 0;
  std::vector<int> ap, ai;     // union pattern (CSC, sorted)
  std::vector<double> a, e;    // A and E values on the union pattern
  bool symmetric = false;
  bool allow_cholesky = true;
  bool used_cholmod = false, used_umfpack = false;
  // CHOLMOD: lower triangle of the union pattern, analyzed once.
  std::vector<int> lower_map;  // union positions of the lower-triangle entries
  cholmod_common common;
  bool common_started = false;
  cholmod_sparse* lower = nullptr;
  cholmod_factor* symbolic_chol = nullptr;
  bool cholesky_failed_once = false;  // indefinite once: stop trying for this system
  // cholmod_solve2 solution and workspace, shared by every factor of this system (the solves
  // are sequential): one set of fresh pages per system, not one per shift (12 factors of
  // rail 20209 each faulted their own 3.4 MB in).
  cholmod_dense *solve_x = nullptr, *solve_y = nullptr, *solve_e = nullptr;
  // UMFPACK symbolic analyses (real and complex), made on first use.
  void* symbolic_real = nullptr;
  void* symbolic_complex = nullptr;
  double control[UMFPACK_CONTROL];

  ~Impl() {
    if (symbolic_real) umfpack_di_free_symbolic(&symbolic_real);
    if (symbolic_complex) umfpack_zi_free_symbolic(&symbolic_complex);
    if (common_started) {
      if (solve_x) cholmod_free_dense(&solve_x, &common);
      if (solve_y) cholmod_free_dense(&solve_y, &common);
      if (solve_e) cholmod_free_dense(&solve_e, &common);
      if (symbolic_chol) cholmod_free_factor(&symbolic_chol, &common);
      if (lower) cholmod_free_sparse(&lower, &common);
      cholmod_finish(&common);
    }
  }

  void Combine(double alpha, double beta, std::vector<double>* out) const {
    out->resize(a.size());
    for (size_t k = 0; k < a.size(); ++k) (*out)[k] = alpha * a[k] + beta * e[k];
  }
};

namespace {

class CholmodFactor final : public LrFactor {
 public:
  CholmodFactor(LrShiftedSystem::Impl* sys, cholmod_factor* f, double sign)
      : sys_(sys), f_(f), sign_(sign) {}
  ~CholmodFactor() override { cholmod_free_factor(&f_, &sys_->common); }
  void Solve(const Matrix& R, Matrix* X) const override {
    cholmod_dense b;
    std::memset(&b, 0, sizeof(b));
    b.nrow = static_cast<size_t>(R.rows());
    b.ncol = static_cast<size_t>(R.cols());
    b.nzmax = b.nrow * b.ncol;
    b.d = b.nrow;
    b.x = const_cast<double*>(R.data());
    b.xtype = CHOLMOD_REAL;
    b.dtype = CHOLMOD_DOUBLE;
    // cholmod_solve2 reuses the solution and workspace arrays from call to call (cycled
    // shifts solve hundreds of times): no allocation, no fresh pages per solve.
    cholmod_dense*& x = sys_->solve_x;
    if (!cholmod_solve2(CHOLMOD_A, f_, &b, nullptr, &x, nullptr, &sys_->solve_y, &sys_->solve_e,
                        &sys_->common) ||
        !x)
      throw std::bad_alloc();
    X->resize(R.rows(), R.cols());
    const Eigen::Map<const Matrix, 0, Eigen::OuterStride<>> px(
        static_cast<const double*>(x->x), R.rows(), R.cols(),
        Eigen::OuterStride<>(static_cast<Eigen::Index>(x->d)));
    X->noalias() = sign_ * px;
  }
  void Solve(const Matrix&, Eigen::MatrixXcd*) const override {
    throw std::logic_error("complex solve with a real CHOLMOD factor");
  }
  bool is_complex() const override { return false; }
  bool is_cholesky() const override { return true; }

 private:
  LrShiftedSystem::Impl* sys_;
  cholmod_factor* f_;
  double sign_;  // the factor is of sign * (alpha A + beta E)
};

class UmfpackRealFactor final : public LrFactor {
 public:
  UmfpackRealFactor(LrShiftedSystem::Impl* sys, void* numeric, std::vector<double> values)
      : sys_(sys), numeric_(numeric), values_(std::move(values)) {}
  ~UmfpackRealFactor() override { umfpack_di_free_numeric(&numeric_); }
  void Solve(const Matrix& R, Matrix* X) const override {
    X->resize(R.rows(), R.cols());
    double info[UMFPACK_INFO];
    for (Eigen::Index j = 0; j < R.cols(); ++j) {
      umfpack_di_solve(UMFPACK_A, sys_->ap.data(), sys_->ai.data(), values_.data(),
                       X->col(j).data(), R.col(j).data(), numeric_, sys_->control, info);
    }
  }
  void Solve(const Matrix&, Eigen::MatrixXcd*) const override {
    throw std::logic_error("complex solve with a real UMFPACK factor");
  }
  bool is_complex() const override { return false; }
  bool is_cholesky() const override { return false; }

 private:
  LrShiftedSystem::Impl* sys_;
  void* numeric_;
  std::vector<double> values_;  // UMFPACK's refinement needs the matrix at solve time
};

class UmfpackComplexFactor final : public LrFactor {
 public:
  UmfpackComplexFactor(LrShiftedSystem::Impl* sys, void* numeric, std::vector<double> re,
                       std::vector<double> im)
      : sys_(sys), numeric_(numeric), re_(std::move(re)), im_(std::move(im)) {}
  ~UmfpackComplexFactor() override { umfpack_zi_free_numeric(&numeric_); }
  void Solve(const Matrix&, Matrix*) const override {
    throw std::logic_error("real solve with a complex UMFPACK factor");
  }
  void Solve(const Matrix& R, Eigen::MatrixXcd* X) const override {
    const Eigen::Index n = R.rows();
    X->resize(n, R.cols());
    std::vector<double> xr(n), xi(n), zero(n, 0.0);
    double info[UMFPACK_INFO];
    for (Eigen::Index j = 0; j < R.cols(); ++j) {
      umfpack_zi_solve(UMFPACK_A, sys_->ap.data(), sys_->ai.data(), re_.data(), im_.data(),
                       xr.data(), xi.data(), R.col(j).data(), zero.data(), numeric_,
                       sys_->control, info);
      for (Eigen::Index i = 0; i < n; ++i) (*X)(i, j) = {xr[i], xi[i]};
    }
  }
  bool is_complex() const override { return true; }
  bool is_cholesky() const override { return false; }

 private:
  LrShiftedSystem::Impl* sys_;
  void* numeric_;
  std::vector<double> re_, im_;
};

std::string UmfpackText(int status) {
  switch (status) {
    case UMFPACK_WARNING_singular_matrix: return "the matrix is singular";
    case UMFPACK_ERROR_out_of_memory: return "UMFPACK ran out of memory";
    default: return "UMFPACK status " + std::to_string(status);
  }
}

}  // namespace

LrShiftedSystem::LrShiftedSystem(const Eigen::SparseMatrix<double>& A,
                                 const Eigen::SparseMatrix<double>* E, bool symmetric,
                                 bool allow_cholesky)
    : impl_(std::make_unique<Impl>()) {
  const Eigen::Index n = A.rows();
  if (n > std::numeric_limits<int>::max() / 2)
    throw InputError("low-rank ADI: n is too large for 32-bit sparse indices");
  Eigen::SparseMatrix<double> I;
  if (!E) {
    I.resize(n, n);
    I.setIdentity();
    E = &I;
  }
  // The sums keep the union structure of both operands (Eigen does not prune), so the two
  // value arrays below line up entry by entry.
  Eigen::SparseMatrix<double> av = A + 0.0 * (*E);
  Eigen::SparseMatrix<double> ev = 0.0 * A + (*E);
  av.makeCompressed();
  ev.makeCompressed();
  if (av.nonZeros() != ev.nonZeros())
    throw std::logic_error("low-rank ADI: union patterns of A and E differ");
  Impl& s = *impl_;
  s.n = static_cast<int>(n);
  s.symmetric = symmetric;
  s.allow_cholesky = allow_cholesky;
  s.ap.assign(av.outerIndexPtr(), av.outerIndexPtr() + n + 1);
  s.ai.assign(av.innerIndexPtr(), av.innerIndexPtr() + av.nonZeros());
  s.a.assign(av.valuePtr(), av.valuePtr() + av.nonZeros());
  s.e.assign(ev.valuePtr(), ev.valuePtr() + ev.nonZeros());
  umfpack_di_defaults(s.control);
}

LrShiftedSystem::~LrShiftedSystem() = default;

std::string LrShiftedSystem::Used() const {
  if (impl_->used_cholmod && impl_->used_umfpack) return "cholmod+umfpack";
  if (impl_->used_cholmod) return "cholmod";
  return "umfpack";
}

Status LrShiftedSystem::Factor(double alpha, double beta,
                                       std::unique_ptr<LrFactor>* factor, std::string* message,
                                       double rcond_floor) {
  Impl& s = *impl_;
  std::vector<double> values;
  s.Combine(alpha, beta, &values);
  // CHOLMOD first where it may apply: symmetric, and a definite sign suggested by the diagonal.
  if (s.symmetric && s.allow_cholesky && !s.cholesky_failed_once) {
    if (!s.common_started) {
      cholmod_start(&s.common);
      s.common_started = true;
      s.common.print = 0;
      s.common.error_handler = nullptr;
      // Simplicial unless the factorization is flop-heavy. CHOLMOD's default switch (flops per
      // nonzero of L >= 40) picks supernodal for the 2-D rail models (ratio 40-90), where the
      // supernodes are small and the BLAS calls cost more than they save: measured
      // single-threaded at n = 79841, supernodal factorization 0.27 s and a 7-column solve
      // 47 ms, simplicial 0.07 s and 13 ms. Dense-ish (3-D) problems reach ratios in the
      // thousands and still go supernodal.
      s.common.supernodal_switch = 400.0;
      // Exact room for L (the symbolic column counts are exact): CHOLMOD's default growth room
      // (for later updates, 1.2 x + 5 per column) makes the final packing copy the whole
      // factor into a fresh allocation, a quarter of the factorization time on rail 20209.
      s.common.grow0 = 1.0;
      s.common.grow1 = 1.0;
      s.common.grow2 = 0;
      // Lower triangle of the union pattern.
      std::vector<int> lp(s.n + 1, 0), li;
      for (int j = 0; j < s.n; ++j) {
        for (int k = s.ap[j]; k < s.ap[j + 1]; ++k) {
          if (s.ai[k] >= j) {
            s.lower_map.push_back(k);
            li.push_back(s.ai[k]);
          }
        }
        lp[j + 1] = static_cast<int>(li.size());
      }
      s.lower = cholmod_allocate_sparse(s.n, s.n, li.size(), 1, 1, -1, CHOLMOD_REAL, &s.common);
      if (!s.lower) throw std::bad_alloc();
      std::copy(lp.begin(), lp.end(), static_cast<int*>(s.lower->p));
      std::copy(li.begin(), li.end(), static_cast<int*>(s.lower->i));
      s.symbolic_chol = cholmod_analyze(s.lower, &s.common);
      if (!s.symbolic_chol) throw std::bad_alloc();
    }
    double diag_sum = 0.0;
    for (int j = 0; j < s.n; ++j)
      for (int k = s.ap[j]; k < s.ap[j + 1]; ++k)
        if (s.ai[k] == j) diag_sum += values[k];
    const double sign = diag_sum < 0 ? -1.0 : 1.0;
    double* lx = static_cast<double*>(s.lower->x);
    for (size_t k = 0; k < s.lower_map.size(); ++k) lx[k] = sign * values[s.lower_map[k]];
    cholmod_factor* f = cholmod_copy_factor(s.symbolic_chol, &s.common);
    if (!f) return *message = "CHOLMOD ran out of memory", Status::kOutOfMemory;
    s.common.status = CHOLMOD_OK;
    cholmod_factorize(s.lower, f, &s.common);
    if (s.common.status == CHOLMOD_OK) {
      const double rcond = cholmod_rcond(f, &s.common);
      if (!(rcond >= rcond_floor)) {
        cholmod_free_factor(&f, &s.common);
        *message = "the matrix is singular to working precision (CHOLMOD rcond " +
                   std::to_string(rcond) + ")";
        return Status::kSingular;
      }
      s.used_cholmod = true;
      *factor = std::make_unique<CholmodFactor>(&s, f, sign);
      return Status::kSuccess;
    }
    const int status = s.common.status;
    cholmod_free_factor(&f, &s.common);
    s.common.status = CHOLMOD_OK;
    if (status == CHOLMOD_OUT_OF_MEMORY)
      return *message = "CHOLMOD ran out of memory", Status::kOutOfMemory;
    // Not definite (CHOLMOD_NOT_POSDEF): LU below, and no more Cholesky attempts.
    s.cholesky_failed_once = true;
  }
  double info[UMFPACK_INFO];
  if (!s.symbolic_real) {
    const int st = umfpack_di_symbolic(s.n, s.n, s.ap.data(), s.ai.data(), values.data(),
                                       &s.symbolic_real, s.control, info);
    if (st != UMFPACK_OK) {
      s.symbolic_real = nullptr;
      *message = "UMFPACK symbolic analysis failed: " + UmfpackText(st);
      return st == UMFPACK_ERROR_out_of_memory ? Status::kOutOfMemory
                                               : Status::kNumericalFailure;
    }
  }
  void* numeric = nullptr;
  const int st = umfpack_di_numeric(s.ap.data(), s.ai.data(), values.data(), s.symbolic_real,
                                    &numeric, s.control, info);
  if (st != UMFPACK_OK || !(info[UMFPACK_RCOND] >= rcond_floor)) {
    if (numeric) umfpack_di_free_numeric(&numeric);
    if (st == UMFPACK_ERROR_out_of_memory)
      return *message = UmfpackText(st), Status::kOutOfMemory;
    if (st == UMFPACK_OK || st == UMFPACK_WARNING_singular_matrix) {
      *message = "the matrix is singular to working precision (UMFPACK rcond " +
                 std::to_string(info[UMFPACK_RCOND]) + ")";
      return Status::kSingular;
    }
    *message = UmfpackText(st);
    return Status::kNumericalFailure;
  }
  s.used_umfpack = true;
  *factor = std::make_unique<UmfpackRealFactor>(&s, numeric, std::move(values));
  return Status::kSuccess;
}

Status LrShiftedSystem::FactorShift(std::complex<double> p, std::unique_ptr<LrFactor>* factor,
                                    std::complex<double>* used, int* factorizations,
                                    std::string* message) {
  std::complex<double> q = p;
  Status st = Status::kSingular;
  for (int attempt = 0; attempt < 2; ++attempt) {
    st = q.imag() == 0.0 ? Factor(1.0, q.real(), factor, message)
                         : Factor(1.0, q, factor, message);
    ++*factorizations;
    if (st == Status::kSuccess) {
      *used = q;
      return st;
    }
    if (st != Status::kSingular) return st;
    q = p * (1.0 + 1e-6);
  }
  return st;
}

Status LrShiftedSystem::Factor(double alpha, std::complex<double> beta,
                                       std::unique_ptr<LrFactor>* factor, std::string* message,
                                       double rcond_floor) {
  Impl& s = *impl_;
  std::vector<double> re, im(s.a.size());
  s.Combine(alpha, beta.real(), &re);
  for (size_t k = 0; k < s.e.size(); ++k) im[k] = beta.imag() * s.e[k];
  double info[UMFPACK_INFO];
  if (!s.symbolic_complex) {
    const int st = umfpack_zi_symbolic(s.n, s.n, s.ap.data(), s.ai.data(), re.data(), im.data(),
                                       &s.symbolic_complex, s.control, info);
    if (st != UMFPACK_OK) {
      s.symbolic_complex = nullptr;
      *message = "UMFPACK symbolic analysis failed: " + UmfpackText(st);
      return st == UMFPACK_ERROR_out_of_memory ? Status::kOutOfMemory
                                               : Status::kNumericalFailure;
    }
  }
  void* numeric = nullptr;
  const int st = umfpack_zi_numeric(s.ap.data(), s.ai.data(), re.data(), im.data(),
                                    s.symbolic_complex, &numeric, s.control, info);
  if (st != UMFPACK_OK || !(info[UMFPACK_RCOND] >= rcond_floor)) {
    if (numeric) umfpack_zi_free_numeric(&numeric);
    if (st == UMFPACK_ERROR_out_of_memory)
      return *message = UmfpackText(st), Status::kOutOfMemory;
    if (st == UMFPACK_OK || st == UMFPACK_WARNING_singular_matrix) {
      *message = "the matrix is singular to working precision (UMFPACK rcond " +
                 std::to_string(info[UMFPACK_RCOND]) + ")";
      return Status::kSingular;
    }
    *message = UmfpackText(st);
    return Status::kNumericalFailure;
  }
  s.used_umfpack = true;
  *factor = std::make_unique<UmfpackComplexFactor>(&s, numeric, std::move(re), std::move(im));
  return Status::kSuccess;
}

}  // namespace covprop::internal
