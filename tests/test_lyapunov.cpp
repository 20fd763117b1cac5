// The public Lyapunov/Stein façade: seed examples and closed forms, random problems for every
// method, generalized forms, uniqueness and stability analysis, refinement, condition estimate,
// options and error paths.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <iterator>
#include <string>
#include <unsupported/Eigen/KroneckerProduct>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

constexpr EquationKind kC = EquationKind::kContinuous;
constexpr EquationKind kD = EquationKind::kDiscrete;

LyapunovOptions With(LyapunovMethod m) {
  LyapunovOptions o;
  o.method = m;
  return o;
}

const LyapunovMethod kAllMethods[] = {LyapunovMethod::kAuto,       LyapunovMethod::kBartelsStewart,
                                      LyapunovMethod::kHammarling, LyapunovMethod::kSmith,
                                      LyapunovMethod::kDoubling,   LyapunovMethod::kSign};

bool Applies(LyapunovMethod m, EquationKind k) {
  return !(m == LyapunovMethod::kSign && k == kD);
}

Matrix M1(double v) { return Matrix::Constant(1, 1, v); }

// Kronecker-product reference solution (small n only).
Matrix KroneckerSolve(EquationKind kind, const Matrix& A, const Matrix& Q) {
  const Eigen::Index n = A.rows();
  const Matrix I = Matrix::Identity(n, n);
  Matrix K = kind == kC ? Matrix(Eigen::kroneckerProduct(I, A) + Eigen::kroneckerProduct(A, I))
                        : Matrix(Eigen::kroneckerProduct(A, A) - Matrix::Identity(n * n, n * n));
  const Vector q = Eigen::Map<const Vector>(Q.data(), n * n);
  const Vector p = K.fullPivLu().solve(-q);
  return Eigen::Map<const Matrix>(p.data(), n, n);
}

// ---- names and options ----------------------------------------------------------------------

TEST(LyapunovNames, RoundTrip) {
  for (const std::string& name : LyapunovMethodNames()) {
    LyapunovMethod m;
    ASSERT_TRUE(FromString(name, &m)) << name;
    EXPECT_EQ(name, ToString(m));
  }
  LyapunovMethod m;
  EXPECT_FALSE(FromString("Smith", &m));
  EXPECT_FALSE(FromString("", &m));
  EquationKind k;
  EXPECT_TRUE(FromString("discrete", &k));
  EXPECT_EQ(k, kD);
  EXPECT_FALSE(FromString("continous", &k));
  EXPECT_STREQ(ToString(Status::kNoUniqueSolution), "no-unique-solution");
}

TEST(LyapunovOptions, Validation) {
  std::string why;
  EXPECT_TRUE(LyapunovOptions{}.IsValid(&why));
  LyapunovOptions o;
  o.tolerance = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("tolerance"), std::string::npos);
  o = {};
  o.max_iterations = 0;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.cayley_shift = -1;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.cayley_shift = std::nan("");
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.refinement_steps = -2;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.num_threads = -1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("num_threads"), std::string::npos);
  EXPECT_THROW(LyapunovSolver(kC, o), InputError);
  o = {};
  o.estimate_condition = 2;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THROW(LyapunovSolver(kC, o), std::invalid_argument);
}

// The thread count changes where the work runs, not the result: serial and parallel solves
// (the double-double refinement residual runs on TBB) give the same bits.
TEST(LyapunovOptions, ThreadCountDoesNotChangeTheResult) {
  const Matrix A = test::RandomStableContinuous(40, 11);
  const Matrix Q = test::RandomPsd(40, 5, 12);
  LyapunovOptions serial, parallel;
  serial.method = parallel.method = LyapunovMethod::kBartelsStewart;
  serial.refinement_steps = parallel.refinement_steps = 1;
  serial.num_threads = 1;
  parallel.num_threads = 2;
  Matrix P1, P2;
  ASSERT_EQ(SolveLyapunov(kC, A, Q, &P1, serial).status, Status::kSuccess);
  ASSERT_EQ(SolveLyapunov(kC, A, Q, &P2, parallel).status, Status::kSuccess);
  EXPECT_EQ(P1, P2);
}

// ---- seed examples and closed forms ---------------------------------------------------------

// Example 4.7: dx/dt = -x + w, Q = 1: P(inf) = 1/2.
TEST(LyapunovSeed, Example4_7ScalarContinuous) {
  for (LyapunovMethod m : kAllMethods) {
    Matrix P;
    const LyapunovSummary s = SolveLyapunov(kC, M1(-1.0), M1(1.0), &P, With(m));
    ASSERT_EQ(s.status, Status::kSuccess) << ToString(m) << ": " << s.message;
    EXPECT_NEAR(P(0, 0), 0.5, 1e-15) << ToString(m);
    EXPECT_TRUE(s.is_covariance);
    EXPECT_TRUE(s.warnings.empty());
  }
}

// Example 4.9 (docs/references.md#corrections: correct as printed):
// P = q tau / (4 (w^2 + tau^-2)) diag(1, w^2 + tau^-2).
TEST(LyapunovSeed, Example4_9HarmonicResonator) {
  for (double w : {0.5, 2.0, 30.0})
    for (double tau : {0.3, 5.0}) {
      const double q = 0.3, k = w * w + 1.0 / (tau * tau);
      Matrix F(2, 2), Q = Matrix::Zero(2, 2);
      F << 0, 1, -k, -2.0 / tau;
      Q(1, 1) = q;
      Matrix expected = Matrix::Zero(2, 2);
      expected(0, 0) = q * tau / (4 * k);
      expected(1, 1) = q * tau / 4;
      for (LyapunovMethod m : kAllMethods) {
        Matrix P;
        const LyapunovSummary s = SolveLyapunov(kC, F, Q, &P, With(m));
        ASSERT_EQ(s.status, Status::kSuccess) << ToString(m) << ": " << s.message;
        // Smith converges linearly with rate rho(Cayley(F))^2, 0.987 at w = 30, tau = 5: its
        // stopping rule cannot see below rounding noise there (docs/iterative-methods.md).
        const double forward = m == LyapunovMethod::kSmith ? 1e-10 : 1e-13;
        EXPECT_LE((P - expected).norm(), forward * expected.norm()) << ToString(m) << " w=" << w;
        EXPECT_LE(s.relative_residual, 1e-13) << ToString(m);
      }
    }
}

// Problem 4.27: F = Q = G = 1 has the unique solution P = -1/2, which is no covariance.
TEST(LyapunovSeed, Problem4_27UniqueButNotACovariance) {
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kC, M1(1.0), M1(1.0), &P);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_DOUBLE_EQ(P(0, 0), -0.5);
  EXPECT_FALSE(s.stable);
  EXPECT_FALSE(s.is_covariance);
  ASSERT_FALSE(s.warnings.empty());
  EXPECT_NE(s.warnings.front().find("not a steady-state covariance"), std::string::npos);
}

// Problem 4.28: Phi = Q = 1 (discrete) has no solution: l l = 1.
TEST(LyapunovSeed, Problem4_28NoSolution) {
  for (LyapunovMethod m : kAllMethods) {
    Matrix P;
    const LyapunovSummary s = SolveLyapunov(kD, M1(1.0), M1(1.0), &P, With(m));
    EXPECT_EQ(s.status, Status::kNoUniqueSolution) << ToString(m);
    ASSERT_EQ(s.offending_eigenvalues.size(), 1u);
    EXPECT_EQ(s.offending_eigenvalues[0].first, std::complex<double>(1.0, 0.0));
    EXPECT_NE(s.message.find("l_i l_j = 1"), std::string::npos);
  }
}

// Table 4.1: exponentially correlated process dx = -a x + s sqrt(2a) w has variance s^2;
// random walk, random constant and sinusoid have no steady state (no unique solution).
TEST(LyapunovSeed, Table4_1SteadyVariances) {
  const double sigma = 0.7;
  for (double alpha : {1e-3, 0.25, 40.0}) {
    Matrix P;
    const LyapunovSummary s =
        SolveLyapunov(kC, M1(-alpha), M1(2 * alpha * sigma * sigma), &P);
    ASSERT_EQ(s.status, Status::kSuccess);
    EXPECT_NEAR(P(0, 0), sigma * sigma, 1e-15);
  }
  Matrix P;
  EXPECT_EQ(SolveLyapunov(kC, M1(0.0), M1(1.0), &P).status, Status::kNoUniqueSolution);
  EXPECT_EQ(SolveLyapunov(kC, M1(0.0), M1(0.0), &P).status, Status::kNoUniqueSolution);
  const double w0 = 3.0;
  Matrix F(2, 2);
  F << 0, 1, -w0 * w0, 0;
  const LyapunovSummary s = SolveLyapunov(kC, F, Matrix::Zero(2, 2), &P);
  EXPECT_EQ(s.status, Status::kNoUniqueSolution);
  EXPECT_FALSE(s.offending_eigenvalues.empty());
}

// Table 4.2 / Example 4.4: x_k = e^-a x_{k-1} + s sqrt(1 - e^-2a) w: variance s^2; the random
// walk and random constant (Phi = 1) have none.
TEST(LyapunovSeed, Table4_2DiscreteSteadyVariances) {
  const double sigma = 2.5;
  for (double alpha : {0.01, 0.5, 3.0})
    for (LyapunovMethod m : kAllMethods) {
      if (!Applies(m, kD)) continue;
      Matrix P;
      const double phi = std::exp(-alpha);
      const LyapunovSummary s = SolveLyapunov(
          kD, M1(phi), M1(sigma * sigma * (1 - std::exp(-2 * alpha))), &P, With(m));
      ASSERT_EQ(s.status, Status::kSuccess) << ToString(m) << ": " << s.message;
      EXPECT_NEAR(P(0, 0), sigma * sigma, 1e-13 * sigma * sigma) << ToString(m);
    }
  Matrix P;
  EXPECT_EQ(SolveLyapunov(kD, M1(1.0), M1(1.0), &P).status, Status::kNoUniqueSolution);
  EXPECT_EQ(SolveLyapunov(kD, M1(1.0), M1(0.0), &P).status, Status::kNoUniqueSolution);
}

// Example 4.2: second-order Gauss-Markov, H(s) = (a s + b)/(s^2 + 2 z w s + w^2): the output
// variance is (a^2 w^2 + b^2) / (4 z w^3) (integral of the PSD of docs/references.md#corrections).
TEST(LyapunovSeed, Example4_2SecondOrderMarkovVariance) {
  const double wn = 1.7, zeta = 0.3, a = 0.4, b = 2.0;
  Matrix F(2, 2);
  F << 0, 1, -wn * wn, -2 * zeta * wn;
  Vector g(2);
  g << a, b - 2 * a * zeta * wn;
  const Matrix Q = g * g.transpose();
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kC, F, Q, &P);
  ASSERT_EQ(s.status, Status::kSuccess);
  const double expected = (a * a * wn * wn + b * b) / (4 * zeta * wn * wn * wn);
  EXPECT_NEAR(P(0, 0), expected, 1e-14 * expected);
}

// Example 4.8 (docs/references.md#corrections): the eigenvalue -1 gives l l = 1, so the augmented
// 2-state model has
// no unique steady state; the shaping-filter state alone has P22 = 1.
TEST(LyapunovSeed, Example4_8AugmentedHasNoSteadyState) {
  const double e1 = std::exp(-1.0);
  Matrix Phi(2, 2), Q = Matrix::Zero(2, 2);
  Phi << -1, 1, 0, e1;
  Q(1, 1) = 1 - std::exp(-2.0);
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kD, Phi, Q, &P);
  EXPECT_EQ(s.status, Status::kNoUniqueSolution);
  ASSERT_FALSE(s.offending_eigenvalues.empty());
  EXPECT_EQ(s.offending_eigenvalues[0].first, std::complex<double>(-1.0, 0.0));
  const LyapunovSummary s2 = SolveLyapunov(kD, M1(e1), M1(1 - std::exp(-2.0)), &P);
  ASSERT_EQ(s2.status, Status::kSuccess);
  EXPECT_NEAR(P(0, 0), 1.0, 1e-15);
}

// ---- scale awareness -----------------------------------------------------------------------

TEST(LyapunovUniqueness, WidelySpreadEigenvaluesAreSolved) {
  Matrix F = Matrix::Zero(2, 2);
  F(0, 0) = -1e-10;
  F(1, 1) = -1e10;
  const Matrix Q = Matrix::Identity(2, 2);
  for (LyapunovMethod m : {LyapunovMethod::kAuto, LyapunovMethod::kBartelsStewart,
                           LyapunovMethod::kHammarling}) {
    Matrix P;
    const LyapunovSummary s = SolveLyapunov(kC, F, Q, &P, With(m));
    ASSERT_EQ(s.status, Status::kSuccess) << s.message;
    EXPECT_NEAR(P(0, 0) / 5e9, 1.0, 1e-14);
    EXPECT_NEAR(P(1, 1) / 5e-11, 1.0, 1e-14);
    EXPECT_EQ(P(0, 1), 0.0);
  }
  // Discrete analogue: |l| tiny and |l| close to (but not) 1.
  Matrix A = Matrix::Zero(2, 2);
  A(0, 0) = 1e-12;
  A(1, 1) = 0.999;
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kD, A, Q, &P);
  ASSERT_EQ(s.status, Status::kSuccess);
  EXPECT_NEAR(P(1, 1), 1.0 / (1 - 0.999 * 0.999), 1e-9);
}

// Diagonal F / A (decoupled first-order shaping filters) take an O(n^2) elementwise path; it
// must agree with the closed form and with the general path on a permuted-similar problem.
TEST(LyapunovStructure, DiagonalMatchesClosedFormAndGeneralPath) {
  const int n = 40;
  const Matrix Q = test::RandomPsd(n, 5, 17);
  for (EquationKind kind : {kC, kD}) {
    Vector d(n);
    for (int i = 0; i < n; ++i)
      d(i) = kind == kC ? -0.05 - 0.3 * i : std::pow(-1.0, i) * (0.95 - 0.02 * i);
    const Matrix A = d.asDiagonal();
    Matrix P;
    const LyapunovSummary s = SolveLyapunov(kind, A, Q, &P);
    ASSERT_EQ(s.status, Status::kSuccess);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const long double expected =
            kind == kC ? -static_cast<long double>(Q(i, j)) / (static_cast<long double>(d(i)) + d(j))
                       : static_cast<long double>(Q(i, j)) /
                             (1.0L - static_cast<long double>(d(i)) * d(j));
        EXPECT_NEAR(P(i, j), static_cast<double>(expected), 4e-16 * std::abs(double(expected)) + 1e-300);
      }
    // A dense similar problem (orthogonal change of basis) through the Schur path.
    const Matrix V = Eigen::HouseholderQR<Matrix>(test::RandomNormal(n, n, 18)).householderQ();
    Matrix Pd;
    const Matrix Ad = V * A * V.transpose(), Qd = V * Q * V.transpose();
    Matrix Qds = 0.5 * (Qd + Qd.transpose());
    ASSERT_EQ(SolveLyapunov(kind, Ad, Qds, &Pd).status, Status::kSuccess);
    EXPECT_LE((V.transpose() * Pd * V - P).norm(), 1e-11 * P.norm());
  }
}

TEST(LyapunovUniqueness, ReportsOffendingPairs) {
  // Eigenvalues {-1, 1, -2}: the pair (-1, 1) is singular, the others are not.
  Matrix F = Matrix::Zero(3, 3);
  F.diagonal() << -1, 1, -2;
  F(0, 1) = 0.5;
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kC, F, Matrix::Identity(3, 3), &P);
  ASSERT_EQ(s.status, Status::kNoUniqueSolution);
  ASSERT_EQ(s.offending_eigenvalues.size(), 1u);
  const auto [a, b] = s.offending_eigenvalues[0];
  EXPECT_NEAR(std::abs(a + b), 0.0, 1e-15);
  EXPECT_NE(s.message.find("l_i + l_j = 0"), std::string::npos);
}

TEST(LyapunovUniqueness, UnstableButUniqueIsSolvedAndFlagged) {
  Matrix F = test::RandomStableContinuous(6, 5);
  F(0, 0) += 4.0;  // one unstable eigenvalue, no pair sums to zero
  const Matrix Q = test::RandomPsd(6, 6, 6);
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kC, F, Q, &P);
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_FALSE(s.stable);
  EXPECT_FALSE(s.is_covariance);
  EXPECT_LE(s.relative_residual, 1e-14);
  EXPECT_FALSE(s.warnings.empty());
}

// ---- random problems, every method ---------------------------------------------------------

struct RandomCase {
  EquationKind kind;
  LyapunovMethod method;
  int n;
};

std::string Name(const ::testing::TestParamInfo<RandomCase>& info) {
  std::string s = std::string(ToString(info.param.kind)) + "_" + ToString(info.param.method) +
                  "_" + std::to_string(info.param.n);
  for (char& c : s)
    if (c == '-') c = '_';
  return s;
}

class LyapunovRandom : public ::testing::TestWithParam<RandomCase> {};

TEST_P(LyapunovRandom, ResidualSymmetryPsdAgreement) {
  const auto [kind, method, n] = GetParam();
  const unsigned seed = 1000u + static_cast<unsigned>(n) * 7u;
  const Matrix A = kind == kC ? test::RandomStableContinuous(n, seed)
                              : test::RandomStableDiscrete(n, seed, 0.8);
  const Matrix Q = test::RandomPsd(n, std::max(1, n / 2), seed + 1);
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kind, A, Q, &P, With(method));
  ASSERT_EQ(s.status, Status::kSuccess) << s.message;
  EXPECT_LE(s.relative_residual, 1e-13);
  EXPECT_LE(RelativeResidual(kind, A, Q, P), 1e-13);
  EXPECT_LE(test::RelativeAsymmetry(P), 1e-15);
  EXPECT_GE(test::RelativeMinEigenvalue(P), -1e-13);
  EXPECT_TRUE(s.is_covariance);
  // Methods agree with Bartels-Stewart (and with the Kronecker reference for small n).
  LyapunovOptions ref = With(LyapunovMethod::kBartelsStewart);
  Matrix Pref;
  ASSERT_EQ(SolveLyapunov(kind, A, Q, &Pref, ref).status, Status::kSuccess);
  EXPECT_LE((P - Pref).norm(), 1e-11 * Pref.norm());
  if (n <= 12) {
    const Matrix Pk = KroneckerSolve(kind, A, Q);
    EXPECT_LE((P - Pk).norm(), 1e-12 * Pk.norm());
  }
}

std::vector<RandomCase> RandomCases() {
  std::vector<RandomCase> cases;
  for (EquationKind kind : {kC, kD})
    for (LyapunovMethod m : kAllMethods) {
      if (!Applies(m, kind)) continue;
      for (int n : {1, 2, 3, 5, 10, 33, 100, 300}) {
        cases.push_back({kind, m, n});
      }
    }
  return cases;
}

INSTANTIATE_TEST_SUITE_P(AllMethods, LyapunovRandom, ::testing::ValuesIn(RandomCases()), Name);

TEST(LyapunovRandomGeneral, NonSymmetricQIsSolvedAsGiven) {
  for (EquationKind kind : {kC, kD})
    for (LyapunovMethod m : {LyapunovMethod::kBartelsStewart, LyapunovMethod::kSmith,
                             LyapunovMethod::kDoubling, LyapunovMethod::kSign}) {
      if (!Applies(m, kind)) continue;
      const int n = 40;
      const Matrix A = kind == kC ? test::RandomStableContinuous(n, 77)
                                  : test::RandomStableDiscrete(n, 77, 0.7);
      const Matrix Q = test::RandomNormal(n, n, 78);
      Matrix P;
      const LyapunovSummary s = SolveLyapunov(kind, A, Q, &P, With(m));
      ASSERT_EQ(s.status, Status::kSuccess) << ToString(m) << ": " << s.message;
      EXPECT_FALSE(s.symmetric_q);
      EXPECT_FALSE(s.is_covariance);
      EXPECT_LE(s.relative_residual, 1e-13) << ToString(m);
      EXPECT_GT(test::RelativeAsymmetry(P), 1e-3);
      ASSERT_FALSE(s.warnings.empty());
      EXPECT_NE(s.warnings.front().find("not symmetric"), std::string::npos);
    }
  // Hammarling needs a PSD Q and says so.
  Matrix P;
  const LyapunovSummary s =
      SolveLyapunov(kC, test::RandomStableContinuous(5, 1), test::RandomNormal(5, 5, 2), &P,
                    With(LyapunovMethod::kHammarling));
  EXPECT_EQ(s.status, Status::kNotApplicable);
}

TEST(LyapunovRandomGeneral, IndefiniteQGivesWarning) {
  const int n = 8;
  Matrix Q = test::RandomPsd(n, n, 3);
  Q(0, 0) = -50.0;
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kC, test::RandomStableContinuous(n, 4), Q, &P);
  ASSERT_EQ(s.status, Status::kSuccess);
  EXPECT_FALSE(s.is_covariance);
  EXPECT_LE(s.relative_residual, 1e-14);
}

// ---- generalized forms ---------------------------------------------------------------------

TEST(LyapunovGeneralized, AllMethodsSolveTheGeneralizedEquation) {
  for (EquationKind kind : {kC, kD})
    for (LyapunovMethod m : kAllMethods) {
      if (!Applies(m, kind)) continue;
      for (int n : {1, 6, 60}) {
        Matrix E = Matrix::Identity(n, n) + 0.3 * test::RandomNormal(n, n, 90 + n) / std::sqrt(n);
        const Matrix Astd = kind == kC ? test::RandomStableContinuous(n, 91 + n)
                                       : test::RandomStableDiscrete(n, 91 + n, 0.8);
        const Matrix A = E * Astd;  // pencil (A, E) has the spectrum of Astd
        const Matrix Q = test::RandomPsd(n, n, 92 + n);
        Matrix P;
        const LyapunovSummary s = SolveLyapunov(kind, A, Q, &P, With(m), &E);
        ASSERT_EQ(s.status, Status::kSuccess) << ToString(m) << " n=" << n << ": " << s.message;
        EXPECT_TRUE(s.generalized);
        EXPECT_LE(s.relative_residual, 1e-13) << ToString(m) << " n=" << n;
        EXPECT_LE(RelativeResidual(kind, A, Q, P, &E), 1e-13);
        EXPECT_GE(test::RelativeMinEigenvalue(P), -1e-13);
        // Check the residual by hand, independent of RelativeResidual.
        const Matrix R = kind == kC ? Matrix(A * P * E.transpose() + E * P * A.transpose() + Q)
                                    : Matrix(A * P * A.transpose() - E * P * E.transpose() + Q);
        EXPECT_LE(R.norm(), 1e-12 * (A.norm() * E.norm() * P.norm() + Q.norm()));
      }
    }
}

TEST(LyapunovGeneralized, SingularEIsAFailureNotACrash) {
  Matrix E = Matrix::Identity(3, 3);
  E(2, 2) = 0.0;
  Matrix P;
  const LyapunovSummary s =
      SolveLyapunov(kC, test::RandomStableContinuous(3, 1), Matrix::Identity(3, 3), &P, {}, &E);
  EXPECT_EQ(s.status, Status::kNumericalFailure);
  EXPECT_NE(s.message.find("E is singular"), std::string::npos);
}

// ---- refinement and condition --------------------------------------------------------------

// A non-normal, ill-conditioned integer problem with an exactly known solution: F is a
// Jordan-like chain moved out of triangular form by an integer unimodular similarity S, and Q is
// formed from an integer P_true exactly, so the forward error is measurable.
TEST(LyapunovRefinement, ForwardErrorNearMachinePrecisionWhenIllConditioned) {
  struct Case {
    double chain, max_rcond, max_error;
  };
  for (const Case& c : {Case{4.0, 1e-6, 1e-14}, Case{6.0, 1e-8, 1e-12}}) {
    const int n = 8;
    Matrix F = Matrix::Zero(n, n);
    for (int i = 0; i + 1 < n; ++i) F(i, i + 1) = c.chain;
    for (int i = 0; i < n; ++i) F(i, i) = -1.0 - 0.25 * i;
    Matrix S = Matrix::Identity(n, n), Sinv = Matrix::Identity(n, n);
    for (int i = 0; i + 1 < n; ++i) S(i + 1, i) = 1.0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < i; ++j) Sinv(i, j) = ((i - j) % 2 == 0) ? 1.0 : -1.0;
    ASSERT_EQ((S * Sinv - Matrix::Identity(n, n)).norm(), 0.0);
    F = S * F * Sinv;
    Matrix Ptrue(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) Ptrue(i, j) = (i == j) ? 40.0 + i : ((i + j) % 3) - 1.0;
    Ptrue = S * Ptrue * S.transpose();
    const Matrix Q = -(F * Ptrue + Ptrue * F.transpose());  // exact: small integers
    LyapunovOptions plain = With(LyapunovMethod::kBartelsStewart);
    plain.refinement_steps = 0;
    plain.estimate_condition = 1;
    LyapunovOptions refined = plain;
    refined.refinement_steps = 3;
    Matrix P0, P1;
    const LyapunovSummary s0 = SolveLyapunov(kC, F, Q, &P0, plain);
    const LyapunovSummary s1 = SolveLyapunov(kC, F, Q, &P1, refined);
    ASSERT_EQ(s1.status, Status::kSuccess);
    EXPECT_LT(s0.rcond_estimate, c.max_rcond);  // genuinely ill-conditioned
    const double e0 = (P0 - Ptrue).norm() / Ptrue.norm();
    const double e1 = (P1 - Ptrue).norm() / Ptrue.norm();
    EXPECT_GE(s1.refinement_steps, 1);
    EXPECT_LE(e1, c.max_error) << "chain " << c.chain;
    EXPECT_LE(e1, 1e-2 * e0) << "chain " << c.chain;
    EXPECT_LE(s1.relative_residual, 1e-16);
  }
}

TEST(LyapunovCondition, SepOfDiagonalOperatorIsExact) {
  // For F = diag(f), L is diagonal with entries f_i + f_j: sep = min |f_i + f_j|.
  Matrix F = Matrix::Zero(4, 4);
  F.diagonal() << -0.1, -3.0, -0.7, -20.0;
  LyapunovOptions o;
  o.estimate_condition = 1;
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kC, F, Matrix::Identity(4, 4), &P, o);
  ASSERT_EQ(s.status, Status::kSuccess);
  EXPECT_NEAR(s.sep_estimate, 0.2, 1e-14);
  // Discrete: L = diag(a_i a_j - 1): sep = min |a_i a_j - 1|.
  Matrix A = Matrix::Zero(3, 3);
  A.diagonal() << 0.5, -0.9, 0.1;
  const LyapunovSummary d = SolveLyapunov(kD, A, Matrix::Identity(3, 3), &P, o);
  EXPECT_NEAR(d.sep_estimate, 1 - 0.81, 1e-14);
}

TEST(LyapunovCondition, EstimateWithinFactorOfTruth) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const int n = 7;
    const Matrix F = test::RandomStableContinuous(n, seed);
    const Matrix I = Matrix::Identity(n, n);
    const Matrix K = Eigen::kroneckerProduct(I, F) + Eigen::kroneckerProduct(F, I);
    // Exact ||L^{-1}||_1 in the original basis; the estimate works in the Schur basis, where
    // the 1-norm differs by at most a factor n (orthogonal change of basis).
    const Matrix Kinv = K.inverse();
    const double exact = Kinv.cwiseAbs().colwise().sum().maxCoeff();
    LyapunovOptions o;
    o.estimate_condition = 1;
    Matrix P;
    const LyapunovSummary s = SolveLyapunov(kC, F, I, &P, o);
    const double est = 1.0 / s.sep_estimate;
    EXPECT_GT(est, exact / (3.0 * n));
    EXPECT_LT(est, exact * n * 1.0001);
  }
}

// ---- factor interface ----------------------------------------------------------------------

TEST(LyapunovFactor, SolveFactorGivesPsdFactor) {
  for (EquationKind kind : {kC, kD})
    for (LyapunovMethod m : {LyapunovMethod::kAuto, LyapunovMethod::kBartelsStewart,
                             LyapunovMethod::kHammarling, LyapunovMethod::kDoubling}) {
      const int n = 30;
      const Matrix A = kind == kC ? test::RandomStableContinuous(n, 5)
                                  : test::RandomStableDiscrete(n, 5, 0.8);
      const Matrix B = test::RandomNormal(n, 3, 6);
      LyapunovSolver solver(kind, With(m));
      solver.compute(A);
      Matrix L;
      ASSERT_EQ(solver.solveFactor(B, &L), Status::kSuccess) << solver.summary().message;
      const Matrix P = L * L.transpose();
      EXPECT_LE(RelativeResidual(kind, A, B * B.transpose(), P), 1e-13) << ToString(m);
    }
}

TEST(LyapunovFactor, UnstableProblemHasNoRealFactor) {
  LyapunovSolver solver(kC);
  solver.compute(M1(1.0));
  Matrix L;
  EXPECT_EQ(solver.solveFactor(M1(1.0), &L), Status::kNotApplicable);
  EXPECT_NE(solver.summary().message.find("positive semidefinite"), std::string::npos);
}

TEST(LyapunovSolverReuse, OneFactorizationManyRightHandSides) {
  const int n = 50;
  const Matrix F = test::RandomStableContinuous(n, 8);
  LyapunovSolver solver(kC);
  solver.compute(F);
  for (unsigned k = 0; k < 3; ++k) {
    const Matrix Q = test::RandomPsd(n, 4, 100 + k);
    Matrix P;
    ASSERT_EQ(solver.solve(Q, &P), Status::kSuccess);
    EXPECT_LE(RelativeResidual(kC, F, Q, P), 1e-14);
    EXPECT_EQ(solver.info(), Status::kSuccess);
  }
}

// A solver reused for problems of one size keeps its workspace; P may be the Q it replaces.
TEST(LyapunovSolverReuse, SolutionMayOverwriteQ) {
  for (EquationKind kind : {kC, kD})
    for (int n : {1, 7, 150}) {
      const Matrix A = kind == kC ? test::RandomStableContinuous(n, 31)
                                  : test::RandomStableDiscrete(n, 31, 0.8);
      const Matrix Q = test::RandomPsd(n, n, 32);
      LyapunovSolver solver(kind, With(LyapunovMethod::kBartelsStewart));
      solver.compute(A);
      Matrix P;
      ASSERT_EQ(solver.solve(Q, &P), Status::kSuccess);
      Matrix QP = Q;
      ASSERT_EQ(solver.solve(QP, &QP), Status::kSuccess);
      EXPECT_LE((QP - P).norm(), 1e-15 * P.norm()) << n;
      EXPECT_LE(RelativeResidual(kind, A, Q, QP), 1e-13) << n;
    }
  // Upper-triangular and diagonal A skip the Schur form: the in-place paths of those too.
  for (EquationKind kind : {kC, kD}) {
    Matrix T = test::RandomStableDiscrete(6, 5, 0.5).triangularView<Eigen::Upper>();
    if (kind == kC) T.diagonal().array() -= 1.0;
    const Matrix D = Matrix(T.diagonal().asDiagonal());
    for (const Matrix& A : {T, D}) {
      const Matrix Q = test::RandomPsd(6, 6, 9);
      Matrix QP = Q;
      LyapunovSolver solver(kind, With(LyapunovMethod::kBartelsStewart));
      solver.compute(A);
      ASSERT_EQ(solver.solve(QP, &QP), Status::kSuccess);
      EXPECT_LE(RelativeResidual(kind, A, Q, QP), 1e-14);
      const Matrix Pk = KroneckerSolve(kind, A, Q);
      EXPECT_LE((QP - Pk).norm(), 1e-12 * Pk.norm());
    }
  }
}

// compute() and solve() take Eigen::Ref: a map of foreign memory (what the Python package
// passes for a NumPy buffer) is read in place and gives bitwise the Matrix result, for every
// method, the generalized form and a padded (outer-stride) buffer.
TEST(LyapunovSolverInputs, MappedInputsGiveBitwiseTheMatrixResult) {
  using Strided = Eigen::Map<const Matrix, 0, Eigen::OuterStride<>>;
  const Eigen::Index n = 24, ld = 27;  // ld > n: columns padded as in a slice of a bigger array
  for (EquationKind kind : {kC, kD}) {
    const Matrix A = kind == kC ? test::RandomStableContinuous(n, 41)
                                : test::RandomStableDiscrete(n, 41, 0.8);
    const Matrix Q = test::RandomPsd(n, n, 42);
    const Matrix E = Matrix::Identity(n, n) + 0.1 * test::RandomNormal(n, n, 43);
    const Matrix EA = E * A;  // the pencil (E A, E) has the spectrum of A
    std::vector<double> a(A.data(), A.data() + A.size()), q(Q.data(), Q.data() + Q.size());
    std::vector<double> ea(EA.data(), EA.data() + EA.size());
    std::vector<double> padded(ld * n, std::nan(""));  // the padding is never read
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = 0; i < n; ++i) padded[j * ld + i] = Q(i, j);
    const Eigen::Map<const Matrix> a_map(a.data(), n, n), q_map(q.data(), n, n),
        ea_map(ea.data(), n, n);
    const Strided q_padded(padded.data(), n, n, Eigen::OuterStride<>(ld));
    std::vector<LyapunovMethod> methods(std::begin(kAllMethods), std::end(kAllMethods));
    methods.push_back(LyapunovMethod::kBlockTriangular);
    for (LyapunovMethod m : methods) {
      if (!Applies(m, kind)) continue;
      for (bool generalized : {false, true}) {
        if (generalized && m == LyapunovMethod::kBlockTriangular) continue;  // (takes no E)
        LyapunovSolver by_matrix(kind, With(m)), by_map(kind, With(m));
        if (generalized) {
          by_matrix.compute(EA, E);
          by_map.compute(ea_map, E);
        } else {
          by_matrix.compute(A);
          by_map.compute(a_map);
        }
        Matrix P, P_map, P_padded;
        ASSERT_EQ(by_matrix.solve(Q, &P), Status::kSuccess) << ToString(m);
        ASSERT_EQ(by_map.solve(q_map, &P_map), Status::kSuccess);
        const double residual = by_map.summary().relative_residual;
        ASSERT_EQ(by_map.solve(q_padded, &P_padded), Status::kSuccess);
        EXPECT_TRUE(P_map == P) << ToString(m) << " " << generalized;
        EXPECT_TRUE(P_padded == P) << ToString(m) << " " << generalized;
        EXPECT_EQ(residual, by_matrix.summary().relative_residual) << ToString(m);
        EXPECT_LE(by_map.summary().relative_residual, 1e-13) << ToString(m);
      }
    }
  }
}

TEST(LyapunovOptionsEffect, ResidualCanBeSkipped) {
  const int n = 60;
  const Matrix A = test::RandomStableContinuous(n, 12);
  const Matrix Q = test::RandomPsd(n, 3, 13);
  LyapunovOptions with = With(LyapunovMethod::kBartelsStewart), without = with;
  without.compute_residual = false;
  Matrix P1, P2;
  const LyapunovSummary s1 = SolveLyapunov(kC, A, Q, &P1, with);
  const LyapunovSummary s2 = SolveLyapunov(kC, A, Q, &P2, without);
  ASSERT_EQ(s1.status, Status::kSuccess);
  ASSERT_EQ(s2.status, Status::kSuccess);
  EXPECT_LE(s1.relative_residual, 1e-14);
  EXPECT_TRUE(std::isnan(s2.relative_residual));
  EXPECT_EQ(P1, P2);  // the residual only reads P
  EXPECT_TRUE(s2.is_covariance);
}

// The residual of a P that is not the solution, against R formed naively: the symmetric fast
// path (no R formed; discrete products by panels, several panels and a partial one at n = 300)
// and the general path (non-symmetric P) give the same number.
TEST(LyapunovResidual, MatchesNaiveFormulaOnWrongSolutions) {
  for (EquationKind kind : {kC, kD})
    for (int n : {1, 5, 300}) {
      const Matrix A = test::RandomNormal(n, n, 40);
      const Matrix Q = test::RandomPsd(n, n, 41);
      const Matrix G = test::RandomNormal(n, n, 42);
      const Matrix Psym = G + G.transpose();
      for (const Matrix& P : {Psym, G}) {
        const Matrix R = kind == kC ? Matrix(A * P + P * A.transpose() + Q)
                                    : Matrix(A * P * A.transpose() - P + Q);
        const double denom = kind == kC ? 2 * A.norm() * P.norm() + Q.norm()
                                        : A.norm() * A.norm() * P.norm() + P.norm() + Q.norm();
        const double naive = R.norm() / denom;
        ASSERT_GT(naive, 1e-3);
        EXPECT_NEAR(RelativeResidual(kind, A, Q, P), naive, 1e-12 * naive) << n;
      }
    }
}

// The PSD test behind is_covariance: one connected Q, and a Q that is block diagonal after a
// permutation (interleaved components) with one indefinite component.
TEST(LyapunovRandomGeneral, PsdTestByConnectedComponents) {
  const int n = 30;
  const Matrix A = test::RandomStableContinuous(n, 50);
  Matrix P;
  {
    const Matrix Q = test::RandomPsd(n, 2, 51);  // connected, rank 2: PSD, singular
    const LyapunovSummary s = SolveLyapunov(kC, A, Q, &P, With(LyapunovMethod::kBartelsStewart));
    EXPECT_TRUE(s.is_covariance);
  }
  // Components {even states} and {odd states}; the odd one is indefinite only by a small
  // negative eigenvalue, invisible in the diagonal.
  Matrix Qe = test::RandomPsd(n / 2, n / 2, 52), Qo = test::RandomPsd(n / 2, n / 2, 53);
  Eigen::SelfAdjointEigenSolver<Matrix> es(Qo);
  Vector d = es.eigenvalues();
  d(0) = -1e-3 * d.maxCoeff();
  const Matrix Qo_bad = es.eigenvectors() * d.asDiagonal() * es.eigenvectors().transpose();
  ASSERT_GT(Qo_bad.diagonal().minCoeff(), 0.0);
  for (bool bad : {false, true}) {
    Matrix Q = Matrix::Zero(n, n);
    const Matrix& Qodd = bad ? Qo_bad : Qo;
    for (int j = 0; j < n / 2; ++j)
      for (int i = 0; i < n / 2; ++i) {
        Q(2 * i, 2 * j) = Qe(i, j);
        Q(2 * i + 1, 2 * j + 1) = Qodd(i, j);
      }
    Q = (0.5 * (Q + Q.transpose())).eval();
    const LyapunovSummary s = SolveLyapunov(kC, A, Q, &P, With(LyapunovMethod::kBartelsStewart));
    ASSERT_EQ(s.status, Status::kSuccess);
    EXPECT_EQ(s.is_covariance, !bad);
  }
}

// ---- iteration caps and applicability ------------------------------------------------------

TEST(LyapunovIterative, CapsAreRespected) {
  const Matrix A = test::RandomStableDiscrete(20, 3, 0.99);
  const Matrix Q = test::RandomPsd(20, 20, 4);
  LyapunovOptions o = With(LyapunovMethod::kSmith);
  o.max_smith_iterations = 3;
  Matrix P;
  LyapunovSummary s = SolveLyapunov(kD, A, Q, &P, o);
  EXPECT_EQ(s.status, Status::kNotConverged);
  EXPECT_LE(s.iterations, 3);
  EXPECT_FALSE(s.message.empty());
  o = With(LyapunovMethod::kDoubling);
  o.max_iterations = 2;
  s = SolveLyapunov(kD, A, Q, &P, o);
  EXPECT_EQ(s.status, Status::kNotConverged);
}

TEST(LyapunovIterative, SignRefusesDiscreteAndUnstable) {
  Matrix P;
  LyapunovSummary s = SolveLyapunov(kD, M1(0.5), M1(1.0), &P, With(LyapunovMethod::kSign));
  EXPECT_EQ(s.status, Status::kNotApplicable);
  s = SolveLyapunov(kC, M1(2.0), M1(1.0), &P, With(LyapunovMethod::kSign));
  EXPECT_NE(s.status, Status::kSuccess);
  EXPECT_FALSE(s.message.empty());
}

TEST(LyapunovIterative, IterationCountsReported) {
  const Matrix A = test::RandomStableDiscrete(30, 9, 0.9);
  const Matrix Q = test::RandomPsd(30, 30, 10);
  Matrix P;
  const LyapunovSummary smith = SolveLyapunov(kD, A, Q, &P, With(LyapunovMethod::kSmith));
  const LyapunovSummary dbl = SolveLyapunov(kD, A, Q, &P, With(LyapunovMethod::kDoubling));
  ASSERT_EQ(smith.status, Status::kSuccess);
  ASSERT_EQ(dbl.status, Status::kSuccess);
  EXPECT_GT(smith.iterations, 50);
  EXPECT_LT(dbl.iterations, 15);
  EXPECT_EQ(SolveLyapunov(kD, A, Q, &P, With(LyapunovMethod::kBartelsStewart)).iterations, 0);
}

// ---- programmer errors ---------------------------------------------------------------------

TEST(LyapunovErrors, DimensionsAndNonFiniteThrow) {
  LyapunovSolver solver(kC);
  Matrix P;
  EXPECT_THROW(solver.solve(M1(1.0), &P), std::logic_error);
  EXPECT_THROW(solver.compute(Matrix::Zero(2, 3)), std::invalid_argument);
  Matrix bad = Matrix::Identity(2, 2);
  bad(0, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(solver.compute(bad), std::invalid_argument);
  bad(0, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(solver.compute(bad), std::invalid_argument);
  solver.compute(-Matrix::Identity(2, 2));
  EXPECT_THROW(solver.solve(Matrix::Identity(3, 3), &P), std::invalid_argument);
  EXPECT_THROW(solver.solve(bad, &P), std::invalid_argument);
  EXPECT_THROW(solver.compute(-Matrix::Identity(2, 2), Matrix::Identity(3, 3)),
               std::invalid_argument);
  EXPECT_THROW(solver.solveFactor(Matrix::Zero(3, 1), &P), std::invalid_argument);
}

TEST(LyapunovErrors, EmptyProblem) {
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kC, Matrix(0, 0), Matrix(0, 0), &P);
  EXPECT_EQ(s.status, Status::kSuccess);
  EXPECT_EQ(P.size(), 0);
}

TEST(LyapunovErrors, EmptyProblemEveryMethodAndForm) {
  // n = 0 is a valid problem for every method, with or without E, and for solveFactor.
  std::vector<LyapunovMethod> methods(std::begin(kAllMethods), std::end(kAllMethods));
  methods.push_back(LyapunovMethod::kBlockTriangular);
  const Matrix empty(0, 0);
  for (EquationKind kind : {kC, kD}) {
    for (LyapunovMethod m : methods) {
      for (bool generalized : {false, true}) {
        SCOPED_TRACE(std::string(ToString(kind)) + " " + ToString(m) +
                     (generalized ? " with E" : ""));
        LyapunovSolver solver(kind, With(m));
        if (generalized) solver.compute(empty, empty);
        else solver.compute(empty);
        ASSERT_EQ(solver.info(), Status::kSuccess) << solver.summary().message;
        Matrix P = Matrix::Ones(2, 2);
        const Status st = solver.solve(empty, &P);
        const bool applies = Applies(m, kind) &&
                             !(generalized && m == LyapunovMethod::kBlockTriangular);
        EXPECT_EQ(st, applies ? Status::kSuccess : Status::kNotApplicable)
            << solver.summary().message;
        if (st == Status::kSuccess) EXPECT_EQ(P.size(), 0);
        Matrix L = Matrix::Ones(2, 2);
        if (solver.solveFactor(Matrix(0, 1), &L) == Status::kSuccess) EXPECT_EQ(L.size(), 0);
      }
    }
  }
}

TEST(LyapunovReport, ReportsMentionWhatHappened) {
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(kC, M1(1.0), M1(1.0), &P);
  EXPECT_NE(s.BriefReport().find("bartels-stewart"), std::string::npos);
  const std::string full = s.FullReport();
  EXPECT_NE(full.find("relative residual"), std::string::npos);
  EXPECT_NE(full.find("not a steady-state covariance"), std::string::npos);
}

}  // namespace
}  // namespace covprop
