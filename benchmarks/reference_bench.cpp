/// \file
/// Reference side of covprop-bench: the test problems, the docs/conventions.md residuals, and the
/// SLICOT SB03MD / LAPACK dgees / BLAS dgemm cases that put covprop's times in context.
///
/// SB03MD solves op(A)^T X + X op(A) = scale C (DICO='C') or op(A)^T X op(A) - X = scale C
/// (DICO='D'). With TRANA='T' (op(A) = A^T) these read A X + X A^T = scale C and
/// A X A^T - X = scale C, so C = -Q gives our F P + P F^T + Q = 0 and P = A P A^T + Q with
/// P = X / scale. Every SB03MD solution is checked against the contract residual once, in
/// set-up; a large residual means the mapping is wrong and the run aborts.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "slicot.hpp"

// Fortran interfaces (SLICOT has no C header). INTEGER and LOGICAL are 32-bit (LP64 BLAS);
// every CHARACTER argument adds a hidden length, passed by value at the end.
extern "C" {
using FortranSelect2 = int (*)(const double*, const double*);


void dgees_(const char* jobvs, const char* sort, FortranSelect2 select, const int* n, double* a,
            const int* lda, int* sdim, double* wr, double* wi, double* vs, const int* ldvs,
            double* work, const int* lwork, int* bwork, int* info, std::size_t jobvs_len,
            std::size_t sort_len);

void dgeev_(const char* jobvl, const char* jobvr, const int* n, double* a, const int* lda,
            double* wr, double* wi, double* vl, const int* ldvl, double* vr, const int* ldvr,
            double* work, const int* lwork, int* info, std::size_t jobvl_len,
            std::size_t jobvr_len);

// SB03OD (SLICOT 5.0): Hammarling's method for the Cholesky factor U of X = op(U)^T op(U) in
// op(A)^T X + X op(A) = -scale^2 op(B)^T op(B) (DICO='C') or
// op(A)^T X op(A) - X = -scale^2 op(B)^T op(B) (DICO='D'); op(K) = K^T when TRANS='T'.
void sb03od_(const char* dico, const char* fact, const char* trans, const int* n, const int* m,
             double* a, const int* lda, double* q, const int* ldq, double* b, const int* ldb,
             double* scale, double* wr, double* wi, double* dwork, const int* ldwork, int* info,
             std::size_t dico_len, std::size_t fact_len, std::size_t trans_len);

// LAPACK: op(A) X + isgn X op(B) = scale C with A, B upper quasi-triangular (Schur forms).
void dtrsyl_(const char* trana, const char* tranb, const int* isgn, const int* m, const int* n,
             const double* a, const int* lda, const double* b, const int* ldb, double* c,
             const int* ldc, double* scale, int* info, std::size_t trana_len,
             std::size_t tranb_len);

void dgetrf_(const int* m, const int* n, double* a, const int* lda, int* ipiv, int* info);

void dgetrs_(const char* trans, const int* n, const int* nrhs, const double* a, const int* lda,
             const int* ipiv, double* b, const int* ldb, int* info, std::size_t trans_len);

#ifndef EIGEN_USE_BLAS
// covprop::covprop makes EIGEN_USE_BLAS public, and then Eigen/src/misc/blas.h declares dgemm_
// (without the hidden lengths, which a one-character argument does not need).
int dgemm_(const char* transa, const char* transb, const int* m, const int* n, const int* k,
           const double* alpha, const double* a, const int* lda, const double* b,
           const int* ldb, const double* beta, double* c, const int* ldc);
#endif

// OpenBLAS only; weak so that another BLAS still links (then the thread count reads 0).
int openblas_get_num_threads(void) __attribute__((weak));
}

namespace covprop::bench {
namespace {

int SelectNone(const double*, const double*) { return 0; }

std::string Sci(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3e", value);
  return text;
}

}  // namespace

/// Set-up check of a baseline: LAPACK/SLICOT success and a contract residual that proves the
/// mapping onto its convention; otherwise the run aborts (no comparison from a wrong solution).
void CheckBaseline(const std::string& name, EquationKind kind, int n, int info, double residual,
                   const std::string& wrong) {
  const std::string what = " the " + KindName(kind) + " problem n=" + std::to_string(n);
  if (info != 0) Fail(name + " failed on" + what + " (info " + std::to_string(info) + ")");
  if (!(residual <= kResidualSanityLimit)) {
    Fail(name + " solution of" + what + " has relative residual " + Sci(residual) +
         " (limit 1e-10): " + wrong + "; no comparison made");
  }
}

/// C = op(X) op(Y) with dgemm (square n x n).
Matrix Gemm(char trans_x, char trans_y, const Matrix& X, const Matrix& Y) {
  const int n = static_cast<int>(X.rows());
  Matrix C(n, n);
  const double one = 1.0;
  const double zero = 0.0;
  dgemm_(&trans_x, &trans_y, &n, &n, &n, &one, X.data(), &n, Y.data(), &n, &zero, C.data(), &n);
  return C;
}

namespace {

/// Normal deviates from mt19937_64 via Box-Muller (reproducible across standard libraries).
class NormalStream {
 public:
  explicit NormalStream(std::uint64_t seed) : engine_(seed) {}
  double Next() {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    // u1 in (0, 1] so that log(u1) is finite; u2 in [0, 1).
    const double u1 = static_cast<double>((engine_() >> 11) + 1) * 0x1p-53;
    const double u2 = static_cast<double>(engine_() >> 11) * 0x1p-53;
    const double radius = std::sqrt(-2.0 * std::log(u1));
    const double angle = 6.283185307179586476925 * u2;
    spare_ = radius * std::sin(angle);
    have_spare_ = true;
    return radius * std::cos(angle);
  }

 private:
  std::mt19937_64 engine_;
  bool have_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace

/// n x n matrix of N(0,1)/sqrt(n) entries, column by column.
Matrix RandomScaled(int n, std::uint64_t seed) {
  NormalStream stream(seed);
  Matrix M(n, n);
  const double scale = 1.0 / std::sqrt(static_cast<double>(n));
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) M(i, j) = scale * stream.Next();
  }
  return M;
}

namespace {

std::uint64_t Seed(int n, int tag) {
  return 0x636F7670726F70ULL ^ (static_cast<std::uint64_t>(n) << 8) ^
         static_cast<std::uint64_t>(tag);
}

double SpectralRadius(const Matrix& M) {
  const int n = static_cast<int>(M.rows());
  Matrix work_a = M;
  std::vector<double> wr(n), wi(n);
  double dummy = 0.0;
  const int one = 1;
  int lwork = -1;
  int info = 0;
  double query = 0.0;
  dgeev_("N", "N", &n, work_a.data(), &n, wr.data(), wi.data(), &dummy, &one, &dummy, &one,
         &query, &lwork, &info, 1, 1);
  lwork = std::max(static_cast<int>(query), 4 * n);
  std::vector<double> work(lwork);
  dgeev_("N", "N", &n, work_a.data(), &n, wr.data(), wi.data(), &dummy, &one, &dummy, &one,
         work.data(), &lwork, &info, 1, 1);
  if (info != 0) Fail("dgeev failed (info " + std::to_string(info) + ") generating a problem");
  double radius = 0.0;
  for (int i = 0; i < n; ++i) radius = std::max(radius, std::hypot(wr[i], wi[i]));
  return radius;
}

std::unique_ptr<Problem> MakeProblem(EquationKind kind, int n) {
  auto problem = std::make_unique<Problem>();
  problem->kind = kind;
  problem->n = n;
  if (kind == EquationKind::kContinuous) {
    // Eigenvalues fill (roughly) the disc of radius 1 about -1.5: stable, well separated from
    // the imaginary axis, so the equation is well conditioned.
    problem->A = RandomScaled(n, Seed(n, 1));
    problem->A.diagonal().array() -= 1.5;
  } else {
    problem->A = RandomScaled(n, Seed(n, 2));
    problem->A *= 0.9 / SpectralRadius(problem->A);
  }
  problem->B = RandomScaled(n, Seed(n, 3));  // the same B for both kinds
  problem->Q = Gemm('N', 'T', problem->B, problem->B);
  // B B^T from dgemm is symmetric up to rounding; make it exactly symmetric so that every
  // solver sees a symmetric Q (no "non-symmetric Q" path).
  problem->Q = 0.5 * (problem->Q + problem->Q.transpose()).eval();
  return problem;
}

// ---------------------------------------------------------------------------------------------
// SB03MD

/// Work arrays of SB03MD sized for every JOB/FACT/DICO combination (more than the minimum,
/// which SLICOT allows and uses for blocking).
struct Sb03mdWork {
  explicit Sb03mdWork(int n)
      : a(n, n), u(n, n), c(n, n), wr(std::max(n, 1)), wi(std::max(n, 1)),
        iwork(std::max(n * n, 1)) {
    Matrix probe = Matrix::Identity(n, n);
    std::vector<int> bwork(std::max(n, 1));
    int sdim = 0;
    int info = 0;
    int lwork = -1;
    double query = 0.0;
    dgees_("V", "N", SelectNone, &n, probe.data(), &n, &sdim, wr.data(), wi.data(), u.data(), &n,
           &query, &lwork, bwork.data(), &info, 1, 1);
    ldwork = std::max({2 * n * n + 2 * n, 3 * n, static_cast<int>(query), 1});
    dwork.resize(ldwork);
  }
  Matrix a, u, c;
  std::vector<double> wr, wi;
  std::vector<int> iwork;
  std::vector<double> dwork;
  int ldwork = 1;
};

struct Sb03mdOutcome {
  int info = 0;
  double scale = 1.0;
  double sep = std::nan("");
  double ferr = std::nan("");
};

/// One SB03MD call on work.a / work.c (and work.u when fact == 'F'); the solution X is left in
/// work.c.
Sb03mdOutcome CallSb03md(EquationKind kind, char job, char fact, int n, Sb03mdWork* work) {
  const char dico = kind == EquationKind::kContinuous ? 'C' : 'D';
  const char trana = 'T';
  Sb03mdOutcome out;
  sb03md_(&dico, &job, &fact, &trana, &n, work->a.data(), &n, work->u.data(), &n, work->c.data(),
          &n, &out.scale, &out.sep, &out.ferr, work->wr.data(), work->wi.data(),
          work->iwork.data(), work->dwork.data(), &work->ldwork, &out.info, 1, 1, 1, 1);
  return out;
}

/// Verified SB03MD solution of one problem: solved once, residual checked, cached.
struct Sb03mdReference {
  Matrix P;
  double relative_residual = 0.0;
  double scale = 1.0;
  Matrix schur;  // Schur form T and vectors U of A (dgees inside SB03MD), for FACT='F'
  Matrix vectors;
};

const Sb03mdReference& VerifiedSb03md(EquationKind kind, int n) {
  static std::map<std::pair<int, int>, std::unique_ptr<Sb03mdReference>> cache;
  auto& slot = cache[{static_cast<int>(kind), n}];
  if (slot) return *slot;
  const Problem& problem = GetProblem(kind, n);
  Sb03mdWork work(n);
  work.a = problem.A;
  work.c = -problem.Q;
  const Sb03mdOutcome out = CallSb03md(kind, 'X', 'N', n, &work);
  CheckBaseline("SB03MD", kind, n, out.info, 0.0, "");
  auto ref = std::make_unique<Sb03mdReference>();
  ref->P = work.c / out.scale;
  ref->scale = out.scale;
  ref->relative_residual = ContractResidual(kind, problem.A, problem.Q, ref->P);
  CheckBaseline("SB03MD", kind, n, 0, ref->relative_residual,
                "the mapping onto SB03MD's convention is wrong");
  ref->schur = work.a;
  ref->vectors = work.u;
  slot = std::move(ref);
  return *slot;
}

/// sb03md/<kind>/n (JOB='X') and sb03md_sep/<kind>/n (JOB='B': solution, sep and error bound).
void RunSb03md(benchmark::State& state, EquationKind kind, char job) {
  const int n = static_cast<int>(state.range(0));
  const Problem& problem = GetProblem(kind, n);
  VerifiedSb03md(kind, n);  // set-up: one solve whose residual proves the mapping (or aborts)
  Sb03mdWork work(n);
  Sb03mdOutcome out;
  for (auto _ : state) {
    // Copies are O(n^2), negligible against the O(n^3) solve, and covprop copies its inputs too.
    work.a = problem.A;
    work.c = -problem.Q;
    out = CallSb03md(kind, job, 'N', n, &work);
    benchmark::DoNotOptimize(work.c.data());
    benchmark::ClobberMemory();
  }
  if (out.info != 0) {
    state.SkipWithError(("SB03MD info " + std::to_string(out.info)).c_str());
    return;
  }
  const Matrix P = work.c / out.scale;
  state.counters["relative_residual"] = ContractResidual(kind, problem.A, problem.Q, P);
  state.counters["scale"] = out.scale;
  state.counters["iterations"] = 0;
  SetNominalFlops(state, n);
  if (job == 'B') {
    state.counters["sep"] = out.sep;
    state.counters["ferr"] = out.ferr;
  }
}

/// sb03md_fact_f/<kind>/n: SB03MD with the Schur factorization supplied (FACT='F'): the
/// transformation U^T C U, the quasi-triangular solve and the back-transformation only.
void RunSb03mdFactored(benchmark::State& state, EquationKind kind) {
  const int n = static_cast<int>(state.range(0));
  const Problem& problem = GetProblem(kind, n);
  const Sb03mdReference& ref = VerifiedSb03md(kind, n);
  Sb03mdWork work(n);
  work.a = ref.schur;  // not modified with FACT='F'
  work.u = ref.vectors;
  Sb03mdOutcome out;
  for (auto _ : state) {
    work.c = -problem.Q;
    out = CallSb03md(kind, 'X', 'F', n, &work);
    benchmark::DoNotOptimize(work.c.data());
    benchmark::ClobberMemory();
  }
  if (out.info != 0) {
    state.SkipWithError(("SB03MD info " + std::to_string(out.info)).c_str());
    return;
  }
  const Matrix P = work.c / out.scale;
  state.counters["relative_residual"] = ContractResidual(kind, problem.A, problem.Q, P);
}

// ---------------------------------------------------------------------------------------------
// SB03OD

struct Sb03odWork {
  explicit Sb03odWork(int n)
      : a(n, n), q(n, n), b(n, n), wr(std::max(n, 1)), wi(std::max(n, 1)) {
    Matrix probe = Matrix::Identity(n, n);
    std::vector<int> bwork(std::max(n, 1));
    int sdim = 0;
    int info = 0;
    int lwork = -1;
    double query = 0.0;
    dgees_("V", "N", SelectNone, &n, probe.data(), &n, &sdim, wr.data(), wi.data(), q.data(), &n,
           &query, &lwork, bwork.data(), &info, 1, 1);
    // The documented minimum is max(1, 4N + min(M, N)); more lets dgees inside block.
    ldwork = std::max({5 * n, static_cast<int>(query), 1});
    dwork.resize(ldwork);
  }
  Matrix a, q, b;
  std::vector<double> wr, wi;
  std::vector<double> dwork;
  int ldwork = 1;
};

/// One SB03OD call (FACT='N', TRANS='T', M = N) on work.a / work.b; returns info, sets *scale.
int CallSb03od(EquationKind kind, int n, Sb03odWork* work, double* scale) {
  const char dico = kind == EquationKind::kContinuous ? 'C' : 'D';
  int info = 0;
  sb03od_(&dico, "N", "T", &n, &n, work->a.data(), &n, work->q.data(), &n, work->b.data(), &n,
          scale, work->wr.data(), work->wi.data(), work->dwork.data(), &work->ldwork, &info, 1,
          1, 1);
  return info;
}

/// P = (U/scale)(U/scale)^T from the upper triangle of work.b.
Matrix Sb03odSolution(const Sb03odWork& work, double scale) {
  const Matrix U = work.b.triangularView<Eigen::Upper>().toDenseMatrix() / scale;
  return Gemm('N', 'T', U, U);
}

/// Set-up check, once per problem: the residual of P = U U^T proves the mapping (or aborts).
void VerifySb03od(EquationKind kind, int n) {
  static std::map<std::pair<int, int>, bool> done;
  bool& ok = done[{static_cast<int>(kind), n}];
  if (ok) return;
  const Problem& problem = GetProblem(kind, n);
  Sb03odWork work(n);
  work.a = problem.A;
  work.b = problem.B;
  double scale = 1.0;
  const int info = CallSb03od(kind, n, &work, &scale);
  CheckBaseline("SB03OD", kind, n, info, 0.0, "");
  CheckBaseline("SB03OD", kind, n, 0,
                ContractResidual(kind, problem.A, problem.Q, Sb03odSolution(work, scale)),
                "the mapping onto SB03OD's convention is wrong");
  ok = true;
}

/// sb03od/<kind>/n: Cholesky factor of P, Schur form included (compare covprop hammarling).
void RunSb03od(benchmark::State& state, EquationKind kind) {
  const int n = static_cast<int>(state.range(0));
  const Problem& problem = GetProblem(kind, n);
  VerifySb03od(kind, n);
  Sb03odWork work(n);
  double scale = 1.0;
  int info = 0;
  for (auto _ : state) {
    work.a = problem.A;
    work.b = problem.B;
    info = CallSb03od(kind, n, &work, &scale);
    benchmark::DoNotOptimize(work.b.data());
    benchmark::ClobberMemory();
  }
  if (info != 0) {
    state.SkipWithError(("SB03OD info " + std::to_string(info)).c_str());
    return;
  }
  const Matrix P = Sb03odSolution(work, scale);
  const Matrix& reference = ReferenceSolution(kind, n);
  state.counters["relative_residual"] = ContractResidual(kind, problem.A, problem.Q, P);
  state.counters["diff_vs_sb03md"] = (P - reference).norm() / reference.norm();
  state.counters["scale"] = scale;
  SetNominalFlops(state, n);
}

// ---------------------------------------------------------------------------------------------
// lapack_trsyl: SciPy's LAPACK route

/// Work arrays of the dgees + dtrsyl route.
struct TrsylWork {
  explicit TrsylWork(int n)
      : t(n, n), z(n, n), c(n, n), lu(n, n), wr(std::max(n, 1)), wi(std::max(n, 1)),
        bwork(std::max(n, 1)), ipiv(std::max(n, 1)) {
    Matrix probe = Matrix::Identity(n, n);
    int sdim = 0;
    int info = 0;
    int query_lwork = -1;
    double query = 0.0;
    dgees_("V", "N", SelectNone, &n, probe.data(), &n, &sdim, wr.data(), wi.data(), z.data(), &n,
           &query, &query_lwork, bwork.data(), &info, 1, 1);
    lwork = std::max({3 * n, static_cast<int>(query), 1});
    work.resize(lwork);
  }
  Matrix t, z, c, lu;
  std::vector<double> wr, wi;
  std::vector<int> bwork, ipiv;
  std::vector<double> work;
  int lwork = 1;
};

/// Solves M P + P M^T + C = 0 by dgees + dtrsyl; returns a LAPACK info (0 on success).
int SolveContinuousTrsyl(const Matrix& M, const Matrix& C, TrsylWork* w, Matrix* P) {
  const int n = static_cast<int>(M.rows());
  int sdim = 0;
  int info = 0;
  w->t = M;
  dgees_("V", "N", SelectNone, &n, w->t.data(), &n, &sdim, w->wr.data(), w->wi.data(),
         w->z.data(), &n, w->work.data(), &w->lwork, w->bwork.data(), &info, 1, 1);
  if (info != 0) return info;
  // T X + X T^T = -Z^T C Z with X = Z^T P Z.
  w->c = -Gemm('T', 'N', w->z, Gemm('N', 'N', C, w->z));
  const int isgn = 1;
  double scale = 1.0;
  dtrsyl_("N", "T", &isgn, &n, &n, w->t.data(), &n, w->t.data(), &n, w->c.data(), &n, &scale,
          &info, 1, 1);
  if (info < 0) return info;  // info = 1 only warns (perturbed eigenvalues), as SciPy accepts
  *P = Gemm('N', 'T', Gemm('N', 'N', w->z, w->c), w->z) / scale;
  return 0;
}

/// One lapack_trsyl solve of our equation of this kind; returns a LAPACK info.
int SolveTrsyl(EquationKind kind, const Problem& problem, TrsylWork* w, Matrix* P) {
  if (kind == EquationKind::kContinuous) return SolveContinuousTrsyl(problem.A, problem.Q, w, P);
  // Bilinear transform: M = (A + I)^{-1} (A - I), C = 2 (A + I)^{-1} Q (A + I)^{-T}.
  const int n = problem.n;
  int info = 0;
  w->lu = problem.A;
  w->lu.diagonal().array() += 1.0;
  dgetrf_(&n, &n, w->lu.data(), &n, w->ipiv.data(), &info);
  if (info != 0) return info;
  Matrix M = problem.A;
  M.diagonal().array() -= 1.0;
  dgetrs_("N", &n, &n, w->lu.data(), &n, w->ipiv.data(), M.data(), &n, &info, 1);
  Matrix Y = problem.Q;  // (A + I)^{-1} Q
  dgetrs_("N", &n, &n, w->lu.data(), &n, w->ipiv.data(), Y.data(), &n, &info, 1);
  Matrix C = Y.transpose();  // Q (A + I)^{-T}, Q symmetric
  dgetrs_("N", &n, &n, w->lu.data(), &n, w->ipiv.data(), C.data(), &n, &info, 1);
  C *= 2.0;
  C = 0.5 * (C + C.transpose()).eval();
  return SolveContinuousTrsyl(M, C, w, P);
}

void VerifyTrsyl(EquationKind kind, int n) {
  static std::map<std::pair<int, int>, bool> done;
  bool& ok = done[{static_cast<int>(kind), n}];
  if (ok) return;
  const Problem& problem = GetProblem(kind, n);
  TrsylWork work(n);
  Matrix P;
  const int info = SolveTrsyl(kind, problem, &work, &P);
  CheckBaseline("lapack_trsyl", kind, n, info, 0.0, "");
  CheckBaseline("lapack_trsyl", kind, n, 0, ContractResidual(kind, problem.A, problem.Q, P),
                "the dgees/dtrsyl route is wrong");
  ok = true;
}

/// lapack_trsyl/<kind>/n: SciPy's solve_continuous/discrete_lyapunov route (dgees + dtrsyl).
void RunTrsyl(benchmark::State& state, EquationKind kind) {
  const int n = static_cast<int>(state.range(0));
  const Problem& problem = GetProblem(kind, n);
  VerifyTrsyl(kind, n);
  TrsylWork work(n);
  Matrix P;
  int info = 0;
  for (auto _ : state) {
    info = SolveTrsyl(kind, problem, &work, &P);
    benchmark::DoNotOptimize(P.data());
    benchmark::ClobberMemory();
  }
  if (info != 0) {
    state.SkipWithError(("lapack_trsyl info " + std::to_string(info)).c_str());
    return;
  }
  const Matrix& reference = ReferenceSolution(kind, n);
  state.counters["relative_residual"] = ContractResidual(kind, problem.A, problem.Q, P);
  state.counters["diff_vs_sb03md"] = (P - reference).norm() / reference.norm();
  SetNominalFlops(state, n);
}

/// dgees/<kind>/n: real Schur form with Schur vectors, the dominant cost of every Schur method.
void RunDgees(benchmark::State& state, EquationKind kind) {
  const int n = static_cast<int>(state.range(0));
  const Problem& problem = GetProblem(kind, n);
  Matrix a(n, n), vs(n, n);
  std::vector<double> wr(n), wi(n);
  std::vector<int> bwork(n);
  int sdim = 0;
  int info = 0;
  int lwork = -1;
  double query = 0.0;
  a = problem.A;
  dgees_("V", "N", SelectNone, &n, a.data(), &n, &sdim, wr.data(), wi.data(), vs.data(), &n,
         &query, &lwork, bwork.data(), &info, 1, 1);
  lwork = std::max(static_cast<int>(query), 3 * n);
  std::vector<double> work(lwork);
  for (auto _ : state) {
    a = problem.A;
    dgees_("V", "N", SelectNone, &n, a.data(), &n, &sdim, wr.data(), wi.data(), vs.data(), &n,
           work.data(), &lwork, bwork.data(), &info, 1, 1);
    benchmark::DoNotOptimize(a.data());
    benchmark::ClobberMemory();
  }
  if (info != 0) state.SkipWithError(("dgees info " + std::to_string(info)).c_str());
}

/// dgemm/n: one n x n product C = A B (2 n^3 flops); reports GFLOP/s.
void RunDgemm(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Problem& problem = GetProblem(EquationKind::kContinuous, n);
  Matrix c(n, n);
  const double one = 1.0;
  const double zero = 0.0;
  for (auto _ : state) {
    dgemm_("N", "N", &n, &n, &n, &one, problem.A.data(), &n, problem.B.data(), &n, &zero,
           c.data(), &n);
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  state.counters["flops"] = benchmark::Counter(2.0 * n * n * static_cast<double>(n),
                                               benchmark::Counter::kIsIterationInvariantRate);
}

/// Arrays of the STREAM-like triad, allocated and first touched once (so that page faults
/// are not timed). Each holds max(2^24, LLC bytes) doubles, i.e. at least 128 MiB and at least
/// 8x the largest cache Google Benchmark reports, so every iteration streams from main memory.
struct StreamArrays {
  std::vector<double> a, b, c;
};

StreamArrays& GetStreamArrays() {
  static StreamArrays arrays = [] {
    std::size_t llc_bytes = 0;
    for (const auto& cache : benchmark::CPUInfo::Get().caches) {
      llc_bytes = std::max(llc_bytes, static_cast<std::size_t>(std::max(cache.size, 0)));
    }
    const std::size_t count = std::max<std::size_t>(std::size_t{1} << 24, llc_bytes);
    StreamArrays s;
    s.a.assign(count, 0.0);
    s.b.assign(count, 1.0);
    s.c.assign(count, 2.0);
    return s;
  }();
  return arrays;
}

/// stream/triad: a = b + s c over arrays far larger than the last-level cache, one thread.
/// Counts 24 bytes per element (read b and c, write a), the STREAM convention, which ignores
/// the write-allocate read of a; the measured rate is therefore a lower bound of what the memory
/// system moves. Counters: bytes (rate, bytes/s), bytes_per_iteration, array_MiB.
void RunStreamTriad(benchmark::State& state) {
  StreamArrays& arrays = GetStreamArrays();
  const std::size_t count = arrays.a.size();
  double* __restrict a = arrays.a.data();
  const double* __restrict b = arrays.b.data();
  const double* __restrict c = arrays.c.data();
  const double scalar = 3.0;
  for (auto _ : state) {
    for (std::size_t i = 0; i < count; ++i) a[i] = b[i] + scalar * c[i];
    benchmark::DoNotOptimize(a);
    benchmark::ClobberMemory();
  }
  // Checked after the loop: every a[i] = 1 + 3 * 2 (a wrong kernel cannot report a rate).
  for (std::size_t i = 0; i < count; i += 4099) {
    if (a[i] != 7.0) Fail("stream/triad computed a wrong value");
  }
  const double bytes = 24.0 * static_cast<double>(count);
  state.counters["bytes"] =
      benchmark::Counter(bytes, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["bytes_per_iteration"] = bytes;
  state.counters["array_MiB"] = 8.0 * static_cast<double>(count) / (1024.0 * 1024.0);
}

}  // namespace

void Fail(const std::string& message) {
  std::fprintf(stderr, "covprop-bench: %s\n", message.c_str());
  std::fflush(stderr);
  std::exit(1);
}

std::string KindName(EquationKind kind) {
  return kind == EquationKind::kContinuous ? "continuous" : "discrete";
}

int BlasThreads() { return openblas_get_num_threads ? openblas_get_num_threads() : 0; }

const Problem& GetProblem(EquationKind kind, int n) {
  static std::map<std::pair<int, int>, std::unique_ptr<Problem>> cache;
  auto& slot = cache[{static_cast<int>(kind), n}];
  if (!slot) slot = MakeProblem(kind, n);
  return *slot;
}

double ContractResidual(EquationKind kind, const Matrix& A, const Matrix& Q, const Matrix& P) {
  const double norm_a = A.norm();
  const double norm_p = P.norm();
  const double norm_q = Q.norm();
  if (kind == EquationKind::kContinuous) {
    // P F^T is formed on its own (not as (F P)^T) so that a non-symmetric P is judged fairly.
    const Matrix R = Gemm('N', 'N', A, P) + Gemm('N', 'T', P, A) + Q;
    const double denominator = 2.0 * norm_a * norm_p + norm_q;
    return denominator > 0.0 ? R.norm() / denominator : R.norm();
  }
  const Matrix AP = Gemm('N', 'N', A, P);
  const Matrix R = Gemm('N', 'T', AP, A) - P + Q;
  const double denominator = norm_a * norm_a * norm_p + norm_p + norm_q;
  return denominator > 0.0 ? R.norm() / denominator : R.norm();
}

benchmark::internal::Benchmark* Configure(benchmark::internal::Benchmark* b,
                                          const std::vector<int>& sizes) {
  for (int n : sizes) b->Arg(n);
  return b->ArgName("n")->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
}

const Matrix& ReferenceSolution(EquationKind kind, int n) { return VerifiedSb03md(kind, n).P; }

Matrix MultiplyABt(const Matrix& X, const Matrix& Y) { return Gemm('N', 'T', X, Y); }

void SetNominalFlops(benchmark::State& state, int n) {
  state.counters["nominal_flops"] =
      benchmark::Counter(NominalLyapunovFlops(n), benchmark::Counter::kIsIterationInvariantRate);
}

void RegisterReferenceBenchmarks(const std::vector<int>& sizes) {
  using benchmark::RegisterBenchmark;
  using benchmark::State;
  for (EquationKind kind : {EquationKind::kContinuous, EquationKind::kDiscrete}) {
    const std::string k = KindName(kind);
    Configure(RegisterBenchmark(("sb03md/" + k).c_str(),
                                [kind](State& s) { RunSb03md(s, kind, 'X'); }),
              sizes);
    Configure(RegisterBenchmark(("sb03md_sep/" + k).c_str(),
                                [kind](State& s) { RunSb03md(s, kind, 'B'); }),
              sizes);
    Configure(RegisterBenchmark(("sb03md_fact_f/" + k).c_str(),
                                [kind](State& s) { RunSb03mdFactored(s, kind); }),
              sizes);
    Configure(RegisterBenchmark(("sb03od/" + k).c_str(),
                                [kind](State& s) { RunSb03od(s, kind); }),
              sizes);
    Configure(RegisterBenchmark(("lapack_trsyl/" + k).c_str(),
                                [kind](State& s) { RunTrsyl(s, kind); }),
              sizes);
    Configure(RegisterBenchmark(("dgees/" + k).c_str(), [kind](State& s) { RunDgees(s, kind); }),
              sizes);
  }
  Configure(RegisterBenchmark("dgemm", RunDgemm), sizes);
  // The machine's memory bandwidth, for the "% of measured bandwidth" figures of the report.
  RegisterBenchmark("stream/triad", RunStreamTriad)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime()
      ->MeasureProcessCPUTime();
}

}  // namespace covprop::bench
