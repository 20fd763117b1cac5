// Low-rank Riccati (RADI, covprop/solvers/low_rank_riccati.hpp) against a closed form, against
// the dense SolveRiccati on random sparse problems (with and without E, real and complex shifts,
// an unstable but detectable A) and on the rail model (n = 371, tests/data/rail371), plus the
// low-rank residual formula, the failure paths and the options' validation. Every residual the
// tests compare with is formed densely by the test itself.

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/SparseCore>

#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/matrix_market.hpp"
#include "covprop/solvers/low_rank_riccati.hpp"
#include "covprop/solvers/riccati.hpp"
#include "test_paths.hpp"

namespace covprop {
namespace {

constexpr EquationKind kC = EquationKind::kContinuous;

struct Problem {
  SparseMatrix A, E;
  Matrix B, C, R;
  bool has_e = false;
  const SparseMatrix* Ep() const { return has_e ? &E : nullptr; }
};

// Dense relative residual of docs/conventions.md#riccati-equations (descriptor form).
double DenseRelativeResidual(const Problem& p, const Matrix& P) {
  const Matrix A = Matrix(p.A);
  const Matrix E = p.has_e ? Matrix(p.E) : Matrix::Identity(A.rows(), A.cols());
  const Matrix APE = A * P * E.transpose();
  const Matrix EPC = E * P * p.C.transpose();
  const Matrix gain = EPC * p.R.llt().solve(EPC.transpose());
  const Matrix Q = p.B * p.B.transpose();
  const Matrix res = APE + APE.transpose() - gain + Q;
  return res.norm() / (2.0 * APE.norm() + gain.norm() + Q.norm());
}

Matrix DenseSolution(const Problem& p) {
  Matrix P;
  const Matrix Ed = Matrix(p.E);
  const RiccatiSummary s = SolveRiccati(kC, Matrix(p.A), p.C, p.B * p.B.transpose(), p.R, &P, {},
                                        nullptr, p.has_e ? &Ed : nullptr);
  EXPECT_EQ(s.status, Status::kSuccess) << s.message;
  return P;
}

// Random sparse A = S - shift I (about 4 entries per row, Gershgorin-stable unless `unstable`
// modes are added), dense B, C with N(0, 1) entries, R = D D^T + I.
Problem RandomProblem(int n, int m, int q, unsigned seed, bool with_e, bool symmetric = false) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> N01;
  std::uniform_int_distribution<int> col(0, n - 1);
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      const int j = col(gen);
      const double v = N01(gen);
      t.emplace_back(i, j, v);
      if (symmetric) t.emplace_back(j, i, v);
    }
  SparseMatrix S(n, n);
  S.setFromTriplets(t.begin(), t.end());
  double rowmax = 0.0;
  for (int i = 0; i < n; ++i) rowmax = std::max(rowmax, Matrix(S).row(i).cwiseAbs().sum());
  Problem p;
  SparseMatrix I(n, n);
  I.setIdentity();
  p.A = S - (rowmax + 0.5) * I;
  p.A.makeCompressed();
  if (with_e) {
    std::vector<Eigen::Triplet<double>> te;
    for (int i = 0; i < n; ++i) {
      te.emplace_back(i, i, 2.0 + 0.5 * std::abs(N01(gen)));
      if (i + 1 < n) {
        const double v = 0.3 * N01(gen);
        te.emplace_back(i, i + 1, v);
        te.emplace_back(i + 1, i, symmetric ? v : 0.3 * N01(gen));
      }
    }
    p.E.resize(n, n);
    p.E.setFromTriplets(te.begin(), te.end());
    p.E.makeCompressed();
    p.has_e = true;
  }
  p.B = Matrix(n, m);
  p.C = Matrix(q, n);
  Matrix D(q, q);
  for (Eigen::Index k = 0; k < p.B.size(); ++k) p.B.data()[k] = N01(gen);
  for (Eigen::Index k = 0; k < p.C.size(); ++k) p.C.data()[k] = N01(gen);
  for (Eigen::Index k = 0; k < D.size(); ++k) D.data()[k] = N01(gen);
  p.R = D * D.transpose() + Matrix::Identity(q, q);
  return p;
}

Problem Rail371() {
  const std::string dir = std::string(COVPROP_TEST_DATA_DIR) + "/rail371/";
  Problem p;
  p.A = ReadMatrixMarketSparse(dir + "rail_371_A.mtx");
  p.E = ReadMatrixMarketSparse(dir + "rail_371_E.mtx");
  p.B = ReadMatrixMarket(dir + "rail_371_B.mtx");
  p.C = ReadMatrixMarket(dir + "rail_371_C.mtx");
  p.R = Matrix::Identity(p.C.rows(), p.C.rows());
  p.has_e = true;
  return p;
}

LowRankRiccatiSummary Solve(const Problem& p, Matrix* Z, const LowRankRiccatiOptions& o = {}) {
  return SolveLowRankRiccati(kC, p.A, p.B, p.C, p.R, Z, o, p.Ep());
}

bool AnyComplex(const std::vector<std::complex<double>>& shifts) {
  for (const auto& s : shifts)
    if (s.imag() != 0.0) return true;
  return false;
}

// Checks Z against the dense stabilizing solution: relative difference, dense residual, and
// the summary's low-rank residual against the dense one.
void ExpectMatchesDense(const Problem& p, const LowRankRiccatiOptions& o, double diff_tol,
                        bool* complex_shifts = nullptr) {
  Matrix Z;
  const LowRankRiccatiSummary s = Solve(p, &Z, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
  EXPECT_TRUE(s.message.empty());
  EXPECT_EQ(Z.rows(), p.A.rows());
  EXPECT_EQ(s.rank, Z.cols());
  const Matrix P = DenseSolution(p);
  const Matrix X = Z * Z.transpose();
  EXPECT_LE((X - P).norm() / P.norm(), diff_tol) << s.FullReport();
  const double dense_res = DenseRelativeResidual(p, X);
  EXPECT_LE(dense_res, 1e-12) << s.FullReport();
  // The low-rank residual agrees with the dense one to rounding (both tiny).
  EXPECT_NEAR(s.relative_residual, dense_res, 1e-13);
  EXPECT_LE(s.rhs_relative_residual, o.tolerance * 1.0001);
  if (complex_shifts) *complex_shifts = AnyComplex(s.shifts);
}

TEST(LowRankRiccati, ScalarClosedForm) {
  // 2 a e P - e^2 c^2 P^2 / r + b^2 = 0: P = r (a e + |e| sqrt(a^2 + c^2 b^2 / r)) / (e^2 c^2).
  const double a = -2.0, e = 1.5, c = 0.7, r = 0.3, b = 1.1;
  const double exact = r * (a * e + std::abs(e) * std::sqrt(a * a + c * c * b * b / r)) /
                       (e * e * c * c);
  Problem p;
  p.A.resize(1, 1);
  p.A.insert(0, 0) = a;
  p.E.resize(1, 1);
  p.E.insert(0, 0) = e;
  p.has_e = true;
  p.B = Matrix::Constant(1, 1, b);
  p.C = Matrix::Constant(1, 1, c);
  p.R = Matrix::Constant(1, 1, r);
  LowRankRiccatiOptions o;
  o.tolerance = 1e-14;
  Matrix Z;
  const LowRankRiccatiSummary s = Solve(p, &Z, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
  ASSERT_EQ(Z.rows(), 1);
  EXPECT_NEAR((Z * Z.transpose())(0, 0), exact, 1e-14 * exact);
  // E = I: a P + P a - c^2 P^2 / r + b^2 = 0.
  p.has_e = false;
  const double exact_i = r * (a + std::sqrt(a * a + c * c * b * b / r)) / (c * c);
  const LowRankRiccatiSummary si = Solve(p, &Z, o);
  ASSERT_EQ(si.status, Status::kSuccess) << si.FullReport();
  EXPECT_NEAR((Z * Z.transpose())(0, 0), exact_i, 1e-14 * exact_i);
  EXPECT_FALSE(si.generalized);
}

TEST(LowRankRiccati, RandomSparseAgainstDense) {
  LowRankRiccatiOptions o;
  o.tolerance = 1e-13;
  bool saw_complex = false;
  for (unsigned seed = 1; seed <= 3; ++seed) {
    for (bool with_e : {false, true}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + (with_e ? " with E" : " E = I"));
      bool cs = false;
      ExpectMatchesDense(RandomProblem(60, 3, 2, seed, with_e), o, 1e-10, &cs);
      saw_complex = saw_complex || cs;
    }
  }
  // The nonsymmetric draws have complex Ritz values: the complex-pair step ran.
  EXPECT_TRUE(saw_complex);
}

TEST(LowRankRiccati, SymmetricWithEUsesCholesky) {
  LowRankRiccatiOptions o;
  o.tolerance = 1e-13;
  const Problem p = RandomProblem(50, 2, 3, 7, true, true);
  ExpectMatchesDense(p, o, 1e-10);
  Matrix Z;
  const LowRankRiccatiSummary s = Solve(p, &Z, o);
  EXPECT_TRUE(s.symmetric);
  EXPECT_FALSE(AnyComplex(s.shifts));
}

TEST(LowRankRiccati, GivenComplexAndRealShifts) {
  LowRankRiccatiOptions o;
  o.tolerance = 1e-13;
  o.shifts = {{-3.0, 2.0}, {-8.0, 0.0}, {-1.5, -0.5}};
  const Problem p = RandomProblem(40, 2, 2, 11, true);
  bool cs = false;
  ExpectMatchesDense(p, o, 1e-10, &cs);
  EXPECT_TRUE(cs);
}

TEST(LowRankRiccati, UnstableButDetectable) {
  // Two unstable modes of A, seen by the measurements: the stabilizing solution exists and RADI
  // (mirrored shifts) finds it.
  Problem p = RandomProblem(40, 2, 3, 5, false);
  for (int i = 0; i < 2; ++i) p.A.coeffRef(i, i) = std::abs(p.A.coeffRef(i, i)) * 0.5;
  const Eigen::EigenSolver<Matrix> eig{Matrix(p.A), false};
  ASSERT_GT(eig.eigenvalues().real().maxCoeff(), 0.0);  // A really is unstable
  LowRankRiccatiOptions o;
  o.tolerance = 1e-13;
  Matrix Z;
  const LowRankRiccatiSummary s = Solve(p, &Z, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
  const Matrix P = DenseSolution(p);
  EXPECT_LE((Z * Z.transpose() - P).norm() / P.norm(), 1e-9);
  EXPECT_LE(DenseRelativeResidual(p, Z * Z.transpose()), 1e-12) << s.FullReport();
}

TEST(LowRankRiccati, Rail371AgainstDense) {
  const Problem p = Rail371();
  ASSERT_EQ(p.A.rows(), 371);
  ASSERT_EQ(p.C.rows(), 6);
  ASSERT_EQ(p.B.cols(), 7);
  LowRankRiccatiOptions o;
  o.tolerance = 1e-12;
  Matrix Z;
  const LowRankRiccatiSummary s = Solve(p, &Z, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
  EXPECT_TRUE(s.symmetric);
  EXPECT_EQ(s.factorization, "cholmod");
  EXPECT_LT(s.rank, 371);
  const Matrix P = DenseSolution(p);
  const Matrix X = Z * Z.transpose();
  EXPECT_LE((X - P).norm() / P.norm(), 1e-8) << s.FullReport();
  const double dense_res = DenseRelativeResidual(p, X);
  EXPECT_LE(dense_res, 1e-12);
  EXPECT_NEAR(s.relative_residual, dense_res, 1e-13);
  EXPECT_LE(s.rhs_relative_residual, 1e-12);
}

TEST(LowRankRiccati, ResidualNormsMatchDenseFormation) {
  const Problem p = RandomProblem(30, 2, 2, 3, true);
  std::mt19937 gen(9);
  std::normal_distribution<double> N01;
  Matrix Z(30, 5);
  for (Eigen::Index k = 0; k < Z.size(); ++k) Z.data()[k] = N01(gen);
  const LowRankRiccatiResidual r = LowRankRiccatiResidualNorms(p.A, p.B, p.C, p.R, Z, &p.E);
  const Matrix A = Matrix(p.A), E = Matrix(p.E), P = Z * Z.transpose();
  const Matrix APE = A * P * E.transpose();
  const Matrix EPC = E * P * p.C.transpose();
  const Matrix gain = EPC * p.R.inverse() * EPC.transpose();
  const Matrix Q = p.B * p.B.transpose();
  EXPECT_NEAR(r.residual, (APE + APE.transpose() - gain + Q).norm(), 1e-12 * gain.norm());
  EXPECT_NEAR(r.lyapunov_term, APE.norm(), 1e-12 * APE.norm());
  EXPECT_NEAR(r.gain_term, gain.norm(), 1e-12 * gain.norm());
  EXPECT_NEAR(r.q_term, Q.norm(), 1e-12 * Q.norm());
  EXPECT_NEAR(r.Relative(), DenseRelativeResidual(p, P), 1e-12);
}

TEST(LowRankRiccati, InexactResidualAndNoCompression) {
  const Problem p = RandomProblem(50, 2, 2, 4, true);
  LowRankRiccatiOptions o;
  o.tolerance = 1e-12;
  o.exact_residual = false;
  o.compress = false;
  Matrix Z;
  const LowRankRiccatiSummary s = Solve(p, &Z, o);
  ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
  EXPECT_FALSE(s.exact_residual);
  EXPECT_EQ(s.rank, s.columns_before_compression);
  const double dense_res = DenseRelativeResidual(p, Z * Z.transpose());
  EXPECT_LE(dense_res, 1e-12);
  // The RADI value W^T W is the residual in exact arithmetic.
  EXPECT_NEAR(s.relative_residual, dense_res, 1e-13);
}

TEST(LowRankRiccati, ZeroNoiseGivesZero) {
  Problem p = RandomProblem(20, 2, 2, 2, false);
  p.B.setZero();
  Matrix Z;
  const LowRankRiccatiSummary s = Solve(p, &Z);
  EXPECT_EQ(s.status, Status::kSuccess);
  EXPECT_EQ(Z.rows(), 20);
  EXPECT_EQ(Z.cols(), 0);
  EXPECT_EQ(s.rank, 0);
}

TEST(LowRankRiccati, NotConverged) {
  const Problem p = RandomProblem(60, 3, 2, 1, true);
  LowRankRiccatiOptions o;
  o.max_iterations = 2;
  Matrix Z;
  const LowRankRiccatiSummary s = Solve(p, &Z, o);
  EXPECT_EQ(s.status, Status::kNotConverged);
  EXPECT_NE(s.message.find("no convergence"), std::string::npos) << s.message;
  EXPECT_EQ(Z.size(), 0);
  EXPECT_LE(s.iterations, 3);  // a complex pair may finish the second iteration
  EXPECT_GT(s.residual_history.back(), o.tolerance);
}

TEST(LowRankRiccati, UndetectableUnstableModeStops) {
  // An unstable mode that C does not see and B drives: no stabilizing solution. The iteration
  // must end (cap or divergence) with a status and a message, never loop.
  Problem p;
  const int n = 6;
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) t.emplace_back(i, i, i == 0 ? 0.7 : -1.0 - i);
  p.A.resize(n, n);
  p.A.setFromTriplets(t.begin(), t.end());
  p.B = Matrix::Ones(n, 1);
  p.C = Matrix::Zero(1, n);
  p.C(0, 3) = 1.0;
  p.R = Matrix::Identity(1, 1);
  LowRankRiccatiOptions o;
  o.max_iterations = 50;
  Matrix Z;
  const LowRankRiccatiSummary s = Solve(p, &Z, o);
  EXPECT_NE(s.status, Status::kSuccess);
  EXPECT_FALSE(s.message.empty());
  EXPECT_LE(s.iterations, 50);
  EXPECT_EQ(Z.size(), 0);
}

TEST(LowRankRiccati, Cancelled) {
  const Problem p = RandomProblem(30, 2, 2, 1, false);
  RequestCancellation();
  Matrix Z;
  const LowRankRiccatiSummary s = Solve(p, &Z);
  ResetCancellation();
  EXPECT_EQ(s.status, Status::kCancelled);
  EXPECT_EQ(Z.size(), 0);
}

TEST(LowRankRiccati, BadInput) {
  const Problem p = RandomProblem(10, 2, 2, 1, true);
  Matrix Z;
  auto throws = [&](const SparseMatrix& A, const Matrix& B, const Matrix& C, const Matrix& R,
                    const SparseMatrix* E, const std::string& needle) {
    try {
      SolveLowRankRiccati(kC, A, B, C, R, &Z, {}, E);
      ADD_FAILURE() << "no InputError for " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  throws(p.A, Matrix::Ones(9, 2), p.C, p.R, &p.E, "B is 9 x 2");
  throws(p.A, p.B, Matrix::Ones(2, 9), p.R, &p.E, "C is 2 x 9");
  throws(p.A, p.B, p.C, Matrix::Identity(3, 3), &p.E, "R is 3 x 3");
  SparseMatrix E9(9, 9);
  throws(p.A, p.B, p.C, p.R, &E9, "E is 9 x 9");
  SparseMatrix Arect(10, 9);
  throws(Arect, p.B, p.C, p.R, nullptr, "A must be square");
  Matrix Bnan = p.B;
  Bnan(3, 1) = std::numeric_limits<double>::quiet_NaN();
  throws(p.A, Bnan, p.C, p.R, &p.E, "non-finite");
  SparseMatrix Ainf = p.A;
  Ainf.coeffRef(2, 2) = std::numeric_limits<double>::infinity();
  throws(Ainf, p.B, p.C, p.R, &p.E, "non-finite");
  Matrix Rindef = Matrix::Identity(2, 2);
  Rindef(1, 1) = -1.0;
  throws(p.A, p.B, p.C, Rindef, &p.E, "R must be symmetric positive definite");
  Matrix Rsing = Matrix::Ones(2, 2);
  throws(p.A, p.B, p.C, Rsing, &p.E, "R must be symmetric positive definite");
  Matrix Rasym = Matrix::Identity(2, 2);
  Rasym(0, 1) = 0.5;
  throws(p.A, p.B, p.C, Rasym, &p.E, "R must be symmetric");
  EXPECT_THROW(SolveLowRankRiccati(EquationKind::kDiscrete, p.A, p.B, p.C, p.R, &Z),
               InputError);
  try {
    SolveLowRankRiccati(EquationKind::kDiscrete, p.A, p.B, p.C, p.R, &Z);
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "low-rank form: continuous only");
  }
  EXPECT_THROW(SolveLowRankRiccati(kC, p.A, p.B, p.C, p.R, nullptr), InputError);
  // InputError is a std::invalid_argument.
  EXPECT_THROW(SolveLowRankRiccati(kC, p.A, Bnan, p.C, p.R, &Z), std::invalid_argument);
}

TEST(LowRankRiccati, OptionsValidation) {
  EXPECT_TRUE(LowRankRiccatiOptions{}.IsValid(nullptr));
  std::string untouched = "kept";
  EXPECT_TRUE(LowRankRiccatiOptions{}.IsValid(&untouched));
  EXPECT_EQ(untouched, "kept");
  struct Case {
    void (*set)(LowRankRiccatiOptions*);
    const char* field;
  };
  const Case cases[] = {
      {[](LowRankRiccatiOptions* o) { o->tolerance = 0.0; }, "tolerance"},
      {[](LowRankRiccatiOptions* o) { o->tolerance = std::nan(""); }, "tolerance"},
      {[](LowRankRiccatiOptions* o) { o->max_iterations = 0; }, "max_iterations"},
      {[](LowRankRiccatiOptions* o) { o->shifts = {{0.5, 0.0}}; }, "shifts"},
      {[](LowRankRiccatiOptions* o) { o->shifts = {{-1.0, INFINITY}}; }, "shifts"},
      {[](LowRankRiccatiOptions* o) { o->num_shifts = 0; }, "num_shifts"},
      {[](LowRankRiccatiOptions* o) { o->arnoldi_steps_plus = 0; }, "arnoldi_steps_plus"},
      {[](LowRankRiccatiOptions* o) { o->arnoldi_steps_minus = -1; }, "arnoldi_steps_minus"},
      {[](LowRankRiccatiOptions* o) { o->compression_fraction = 1.5; }, "compression_fraction"},
      {[](LowRankRiccatiOptions* o) { o->symmetry_tolerance = -1.0; }, "symmetry_tolerance"},
  };
  const Problem p = RandomProblem(10, 1, 1, 1, false);
  for (const Case& c : cases) {
    LowRankRiccatiOptions o;
    c.set(&o);
    std::string why;
    EXPECT_FALSE(o.IsValid(&why)) << c.field;
    EXPECT_EQ(why.rfind(c.field, 0), 0u) << why;
    Matrix Z;
    try {
      Solve(p, &Z, o);
      ADD_FAILURE() << "invalid options accepted: " << c.field;
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), "LowRankRiccatiOptions: " + why);
    }
  }
}

TEST(LowRankRiccati, Reports) {
  const Problem p = RandomProblem(20, 2, 2, 1, false);
  Matrix Z;
  const LowRankRiccatiSummary s = Solve(p, &Z);
  ASSERT_EQ(s.status, Status::kSuccess);
  const std::string brief = s.BriefReport();
  EXPECT_EQ(brief.find('\n'), std::string::npos);
  EXPECT_NE(brief.find("success"), std::string::npos);
  EXPECT_NE(brief.find("rank " + std::to_string(s.rank)), std::string::npos);
  EXPECT_NE(s.FullReport().find("residual history"), std::string::npos);
}

}  // namespace
}  // namespace covprop
