// The dense Riccati solvers: closed forms (scalar, double integrator, CAREX/DAREX examples),
// the cross-covariance and descriptor forms against the transformed standard problem, every
// method on random stable and unstable-but-detectable problems (an independent long-double
// residual, symmetry, PSD, closed-loop stability, agreement), a navigation model, the failure
// diagnosis and the bad-input paths.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <unsupported/Eigen/KroneckerProduct>
#include <unsupported/Eigen/MatrixFunctions>
#include <cmath>
#include <complex>
#include <string>

#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/solvers/riccati.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

constexpr EquationKind kC = EquationKind::kContinuous;
constexpr EquationKind kD = EquationKind::kDiscrete;
constexpr double kEps = 2.220446049250313e-16;
const RiccatiMethod kMethods[] = {RiccatiMethod::kAuto, RiccatiMethod::kDoubling,
                                  RiccatiMethod::kNewton, RiccatiMethod::kSchur};

using LMatrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

RiccatiOptions With(RiccatiMethod m) {
  RiccatiOptions o;
  o.method = m;
  return o;
}

Matrix M1(double v) { return Matrix::Constant(1, 1, v); }

double NormL(const LMatrix& m) { return static_cast<double>(m.norm()); }

// The relative residual of docs/conventions.md#riccati-equations in long double: independent
// of the library's evaluation, and accurate far below double rounding.
double IndependentResidual(EquationKind kind, const Matrix& A, const Matrix& C, const Matrix& Q,
                           const Matrix& R, const Matrix& P, const Matrix* S = nullptr,
                           const Matrix* E = nullptr) {
  const Eigen::Index n = A.rows(), p = C.rows();
  const LMatrix a = A.cast<long double>(), c = C.cast<long double>(), q = Q.cast<long double>(),
                r = R.cast<long double>(), x = P.cast<long double>();
  const LMatrix e = E ? LMatrix(E->cast<long double>()) : LMatrix::Identity(n, n);
  const LMatrix s = S ? LMatrix(S->cast<long double>()) : LMatrix::Zero(n, p);
  LMatrix res, gain;
  double denom;
  if (kind == kC) {
    const LMatrix X = a * x * e.transpose();
    const LMatrix W = e * x * c.transpose() + s;
    gain = W * r.partialPivLu().solve(LMatrix(W.transpose()));
    res = X + X.transpose() - gain + q;
    denom = 2 * NormL(X) + NormL(gain) + NormL(q);
  } else {
    const LMatrix T = a * x * a.transpose(), T2 = e * x * e.transpose();
    const LMatrix W = a * x * c.transpose() + s;
    const LMatrix M = c * x * c.transpose() + r;
    gain = W * M.partialPivLu().solve(LMatrix(W.transpose()));
    res = T - T2 - gain + q;
    denom = NormL(T) + NormL(gain) + NormL(q) + NormL(T2);
  }
  return NormL(res) / denom;
}

// The residual of the correctly rounded solution: P refined by two Newton steps in long double
// (Kronecker-product solves of the closed-loop equation), then rounded to double. No double P
// can be expected to do much better; for ill-conditioned problems it exceeds 1e-15.
double RoundingFloor(EquationKind kind, const Matrix& A, const Matrix& C, const Matrix& Q,
                     const Matrix& R, const Matrix& P0) {
  const Eigen::Index n = A.rows();
  const LMatrix a = A.cast<long double>(), c = C.cast<long double>(), q = Q.cast<long double>(),
                r = R.cast<long double>(), I = LMatrix::Identity(n, n);
  LMatrix x = P0.cast<long double>();
  for (int step = 0; step < 2; ++step) {
    LMatrix W, M, res, op;
    if (kind == kC) {
      W = x * c.transpose();
      M = r;
      res = a * x + x * a.transpose() + q;
    } else {
      W = a * x * c.transpose();
      M = c * x * c.transpose() + r;
      res = a * x * a.transpose() - x + q;
    }
    const LMatrix K = M.partialPivLu().solve(LMatrix(W.transpose())).transpose();
    res -= K * W.transpose();
    const LMatrix Ac = a - K * c;
    op = kind == kC ? LMatrix(Eigen::kroneckerProduct(I, Ac) + Eigen::kroneckerProduct(Ac, I))
                    : LMatrix(Eigen::kroneckerProduct(Ac, Ac) - LMatrix::Identity(n * n, n * n));
    const Eigen::Matrix<long double, Eigen::Dynamic, 1> v =
        Eigen::Map<const Eigen::Matrix<long double, Eigen::Dynamic, 1>>(res.data(), n * n);
    const Eigen::Matrix<long double, Eigen::Dynamic, 1> d = op.partialPivLu().solve(-v);
    x += Eigen::Map<const LMatrix>(d.data(), n, n);
    x = (0.5L * (x + x.transpose())).eval();
  }
  Matrix rounded = x.cast<double>();
  rounded = (0.5 * (rounded + rounded.transpose())).eval();
  return IndependentResidual(kind, A, C, Q, R, rounded);
}

// Eigenvalues of the closed loop E^{-1}A - K C with the gain formed here from P.
Eigen::VectorXcd ClosedLoopEigenvalues(EquationKind kind, const Matrix& A, const Matrix& C,
                                       const Matrix& R, const Matrix& P, const Matrix* S = nullptr,
                                       const Matrix* E = nullptr) {
  const Eigen::Index n = A.rows(), p = C.rows();
  const Matrix Ei = E ? Matrix(E->inverse()) : Matrix::Identity(n, n);
  const Matrix s = S ? *S : Matrix::Zero(n, p);
  Matrix K;
  if (kind == kC)
    K = (P * C.transpose() + Ei * s) * R.inverse();
  else
    K = Ei * (A * P * C.transpose() + s) * (C * P * C.transpose() + R).inverse();
  return Matrix(Ei * A - K * C).eigenvalues();
}

bool Stable(EquationKind kind, const Eigen::VectorXcd& l) {
  for (Eigen::Index i = 0; i < l.size(); ++i)
    if (kind == kC ? !(l(i).real() < 0) : !(std::abs(l(i)) < 1)) return false;
  return true;
}

// Everything a successful solve must satisfy.
void ExpectSolution(EquationKind kind, const Matrix& A, const Matrix& C, const Matrix& Q,
                    const Matrix& R, const Matrix& P, const RiccatiSummary& s,
                    const Matrix* S = nullptr, const Matrix* E = nullptr,
                    double residual_bound = 1e-15) {
  ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
  EXPECT_NE(s.method, RiccatiMethod::kAuto);
  ASSERT_EQ(P.rows(), A.rows());
  EXPECT_TRUE(P == P.transpose());
  EXPECT_LE(IndependentResidual(kind, A, C, Q, R, P, S, E), residual_bound) << s.FullReport();
  EXPECT_LE(s.relative_residual, 2 * residual_bound) << s.FullReport();
  const Eigen::VectorXcd l = ClosedLoopEigenvalues(kind, A, C, R, P, S, E);
  EXPECT_TRUE(Stable(kind, l)) << l.transpose();
  ASSERT_EQ(s.closed_loop_eigenvalues.size(), A.rows());
  const double bound = kind == kC ? l.real().maxCoeff() : l.cwiseAbs().maxCoeff();
  const double reported = kind == kC ? s.spectral_abscissa : s.spectral_radius;
  EXPECT_NEAR(reported, bound, 1e-8 * (1 + std::abs(bound)));
}

// ---- names and options -------------------------------------------------------------------

TEST(RiccatiNames, RoundTrip) {
  for (const std::string& name : RiccatiMethodNames()) {
    RiccatiMethod m;
    ASSERT_TRUE(FromString(name, &m)) << name;
    EXPECT_EQ(name, ToString(m));
  }
  RiccatiMethod m = RiccatiMethod::kSchur;
  EXPECT_FALSE(FromString("SDA", &m));
  EXPECT_EQ(m, RiccatiMethod::kSchur);
}

TEST(RiccatiOptions, InvalidOptionsAreInputErrors) {
  RiccatiOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.tolerance = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("tolerance"), std::string::npos);
  Matrix P;
  EXPECT_THROW(SolveRiccati(kC, M1(-1), M1(1), M1(1), M1(1), &P, o), InputError);
  o = {};
  o.max_iterations = 0;
  EXPECT_THROW(SolveRiccati(kC, M1(-1), M1(1), M1(1), M1(1), &P, o), InputError);
  o = {};
  o.num_threads = -1;
  EXPECT_THROW(SolveRiccati(kC, M1(-1), M1(1), M1(1), M1(1), &P, o), InputError);
}

// ---- closed forms ---------------------------------------------------------------------------

TEST(RiccatiClosedForm, ScalarContinuous) {
  struct Case { double f, c, q, r; };
  for (const Case& k : {Case{-1, 1, 1, 1}, Case{2, 0.5, 3, 0.1}, Case{-0.01, 10, 1e-4, 4},
                        Case{0, 1, 1, 1}, Case{5, 1, 0, 1}}) {
    const double exact = (k.f + std::sqrt(k.f * k.f + k.q * k.c * k.c / k.r)) * k.r / (k.c * k.c);
    for (RiccatiMethod m : kMethods) {
      Matrix P;
      const RiccatiSummary s = SolveRiccati(kC, M1(k.f), M1(k.c), M1(k.q), M1(k.r), &P, With(m));
      ExpectSolution(kC, M1(k.f), M1(k.c), M1(k.q), M1(k.r), P, s);
      EXPECT_NEAR(P(0, 0), exact, 4 * kEps * exact) << ToString(m) << " f = " << k.f;
      const double K = RiccatiGain(kC, M1(k.f), M1(k.c), M1(k.r), P)(0, 0);
      EXPECT_NEAR(K, exact * k.c / k.r, 8 * kEps * std::abs(K));
      const double closed = -std::sqrt(k.f * k.f + k.q * k.c * k.c / k.r);
      EXPECT_NEAR(s.spectral_abscissa, closed, 1e-12 * std::abs(closed));
      EXPECT_GT(s.forward_error_bound, 0.0);
      EXPECT_LE(std::abs(P(0, 0) - exact) / exact, s.forward_error_bound + 4 * kEps);
    }
  }
}

// P = a^2 P - a^2 c^2 P^2 / (c^2 P + r) + q, i.e. c^2 P^2 + b P - q r = 0, b = r (1 - a^2) - q c^2.
TEST(RiccatiClosedForm, ScalarDiscrete) {
  struct Case { double a, c, q, r; };
  for (const Case& k : {Case{0.5, 1, 1, 1}, Case{1.5, 2, 0.3, 0.7}, Case{0.999, 1, 1e-6, 1},
                        Case{1, 1, 1, 1}, Case{3, 1, 0, 1}, Case{0, 1, 2, 1}}) {
    const double b = k.r * (1 - k.a) * (1 + k.a) - k.q * k.c * k.c;  // 1 - a^2 without cancellation
    const double disc = std::sqrt(b * b + 4 * k.c * k.c * k.q * k.r);
    const double exact = b > 0 ? 2 * k.q * k.r / (b + disc) : (disc - b) / (2 * k.c * k.c);
    for (RiccatiMethod m : kMethods) {
      Matrix P;
      const RiccatiSummary s = SolveRiccati(kD, M1(k.a), M1(k.c), M1(k.q), M1(k.r), &P, With(m));
      ExpectSolution(kD, M1(k.a), M1(k.c), M1(k.q), M1(k.r), P, s);
      EXPECT_NEAR(P(0, 0), exact, 8 * kEps * std::max(exact, 1e-300)) << ToString(m) << " a = " << k.a;
      // Filtered covariance P+ = P r / (c^2 P + r); closed loop a r / (c^2 P + r).
      const Matrix Pf = FilteredCovariance(M1(k.c), M1(k.r), P);
      EXPECT_NEAR(Pf(0, 0), P(0, 0) * k.r / (k.c * k.c * P(0, 0) + k.r), 4 * kEps * P(0, 0));
      EXPECT_NEAR(s.spectral_radius, std::abs(k.a) * k.r / (k.c * k.c * exact + k.r), 1e-12);
    }
  }
}

// Double integrator, position measured: p12 = sqrt(q r), p11 = sqrt(2) q^(1/4) r^(3/4),
// p22 = sqrt(2) q^(3/4) r^(1/4).
TEST(RiccatiClosedForm, DoubleIntegratorPositionMeasurement) {
  const double q = 0.04, r = 9.0;
  Matrix F(2, 2), C(1, 2), Q = Matrix::Zero(2, 2);
  F << 0, 1, 0, 0;
  C << 1, 0;
  Q(1, 1) = q;
  Matrix exact(2, 2);
  exact << std::sqrt(2.0) * std::pow(q, 0.25) * std::pow(r, 0.75), std::sqrt(q * r),
      std::sqrt(q * r), std::sqrt(2.0) * std::pow(q, 0.75) * std::pow(r, 0.25);
  for (RiccatiMethod m : kMethods) {
    Matrix P;
    const RiccatiSummary s = SolveRiccati(kC, F, C, Q, M1(r), &P, With(m));
    ExpectSolution(kC, F, C, Q, M1(r), P, s);
    EXPECT_LE(test::RelativeAsymmetry(P), 0.0);
    EXPECT_LE((P - exact).norm() / exact.norm(), 8 * kEps) << ToString(m);
  }
}

// CAREX 1.1, 1.2 and 2.1 (SLICOT BB01AD; docs/riccati.md#references) in the filter form: F = A^T,
// C = B^T of the regulator equation A^T X + X A - X B R^{-1} B^T X + Q = 0.
TEST(RiccatiClosedForm, CarexExamples) {
  {  // 1.1 (Laub 1979, Ex. 1): X = [2 1; 1 2].
    Matrix A(2, 2), B(2, 1), Q(2, 2), X(2, 2);
    A << 0, 1, 0, 0;
    B << 0, 1;
    Q << 1, 0, 0, 2;
    X << 2, 1, 1, 2;
    Matrix P;
    const RiccatiSummary s = SolveRiccati(kC, A.transpose(), B.transpose(), Q, M1(1), &P);
    ExpectSolution(kC, A.transpose(), B.transpose(), Q, M1(1), P, s);
    EXPECT_LE((P - X).norm() / X.norm(), 8 * kEps);
  }
  {  // 1.2 (Laub 1979, Ex. 2): X = (1 + sqrt 2) [9 6; 6 4].
    Matrix A(2, 2), B(2, 1), Q(2, 2);
    A << 4, 3, -4.5, -3.5;
    B << 1, -1;
    Q << 9, 6, 6, 4;
    const Matrix X = (1 + std::sqrt(2.0)) * Q;
    for (RiccatiMethod m : kMethods) {
      Matrix P;
      const RiccatiSummary s = SolveRiccati(kC, A.transpose(), B.transpose(), Q, M1(1), &P, With(m));
      ExpectSolution(kC, A.transpose(), B.transpose(), Q, M1(1), P, s);
      EXPECT_LE((P - X).norm() / X.norm(), 1e-14) << ToString(m);
    }
  }
  // 2.1 (Arnold and Laub 1984): A = diag(1, -2), B = [eps; 0], R = 1, Q = ones; ill-conditioned
  // as eps -> 0. x11 = (1 + sqrt(1 + e^2)) / e^2, x12 = 1 / (2 + sqrt(1 + e^2)),
  // x22 = (1 - e^2 x12^2) / 4.
  for (double e : {1.0, 1e-3}) {
    Matrix A(2, 2), C(1, 2), Q = Matrix::Ones(2, 2), X(2, 2);
    A << 1, 0, 0, -2;
    C << e, 0;
    const double r = std::sqrt(1 + e * e);
    const double x11 = (1 + r) / (e * e), x12 = 1 / (2 + r);
    X << x11, x12, x12, (1 - e * e * x12 * x12) / 4;
    for (RiccatiMethod m : kMethods) {
      Matrix P;
      const RiccatiSummary s = SolveRiccati(kC, A, C, Q, M1(1), &P, With(m));
      ExpectSolution(kC, A, C, Q, M1(1), P, s);
      EXPECT_LE(std::abs(P(0, 0) - x11) / x11, 8 * kEps) << ToString(m) << " e = " << e;
      EXPECT_LE(std::abs(P(0, 1) - x12) / x12, 1e-12) << ToString(m) << " e = " << e;
      EXPECT_LE((P - X).norm() / X.norm(), s.forward_error_bound + 8 * kEps);
    }
  }
}

// DAREX 1.1 (van Dooren 1981, singular R = 0): X = I; DAREX 1.3: X = [1 2; 2 2 + sqrt 5]
// (SLICOT BB02AD; docs/riccati.md#references). Filter form A -> A^T, B -> C^T.
TEST(RiccatiClosedForm, DarexExamples) {
  {
    Matrix A(2, 2), B(2, 1), Q(2, 2);
    A << 2, -1, 1, 0;
    B << 1, 0;
    Q << 0, 0, 0, 1;
    for (RiccatiMethod m : {RiccatiMethod::kAuto, RiccatiMethod::kSchur, RiccatiMethod::kNewton}) {
      Matrix P;
      const RiccatiSummary s = SolveRiccati(kD, A.transpose(), B.transpose(), Q, M1(0), &P, With(m));
      ExpectSolution(kD, A.transpose(), B.transpose(), Q, M1(0), P, s);
      EXPECT_LE((P - Matrix::Identity(2, 2)).norm(), 1e-14) << ToString(m);
      if (m == RiccatiMethod::kAuto) EXPECT_EQ(s.method, RiccatiMethod::kSchur);
    }
    Matrix P;
    const RiccatiSummary s = SolveRiccati(kD, A.transpose(), B.transpose(), Q, M1(0), &P,
                                          With(RiccatiMethod::kDoubling));
    EXPECT_EQ(s.status, Status::kNotApplicable);
  }
  {
    Matrix A(2, 2), B(2, 1), Q(2, 2), X(2, 2);
    A << 0, 1, 0, 0;
    B << 0, 1;
    Q << 1, 2, 2, 4;
    X << 1, 2, 2, 2 + std::sqrt(5.0);
    for (RiccatiMethod m : kMethods) {
      Matrix P;
      const RiccatiSummary s = SolveRiccati(kD, A.transpose(), B.transpose(), Q, M1(1), &P, With(m));
      ExpectSolution(kD, A.transpose(), B.transpose(), Q, M1(1), P, s);
      EXPECT_LE((P - X).norm() / X.norm(), 8 * kEps) << ToString(m);
    }
  }
}

// ---- random problems ------------------------------------------------------------------------

struct Problem {
  Matrix A, C, Q, R;
};

// Q = B B^T (rank m), R SPD; unstable = true leaves about half of A's eigenvalues unstable.
Problem Random(EquationKind kind, Eigen::Index n, Eigen::Index p, bool unstable, unsigned seed) {
  Problem pr;
  if (kind == kC)
    pr.A = unstable ? Matrix(test::RandomNormal(n, n, seed) / std::sqrt(double(n)))
                    : test::RandomStableContinuous(n, seed);
  else
    pr.A = unstable ? Matrix(1.3 * test::RandomStableDiscrete(n, seed, 1.0))
                    : test::RandomStableDiscrete(n, seed, 0.9);
  pr.C = test::RandomNormal(p, n, seed + 1);
  pr.Q = test::RandomPsd(n, std::max<Eigen::Index>(2, n / 3), seed + 2);
  pr.R = test::RandomPsd(p, p, seed + 3) + Matrix::Identity(p, p);
  return pr;
}

TEST(RiccatiRandom, EveryMethodSolvesAndTheyAgree) {
  int case_id = 0;
  for (EquationKind kind : {kC, kD}) {
    for (bool unstable : {false, true}) {
      for (Eigen::Index n : {5, 16}) {
        const Problem pr = Random(kind, n, std::max<Eigen::Index>(1, n / 4), unstable, 100 + case_id++);
        if (unstable) {
          const Eigen::VectorXcd l = pr.A.eigenvalues();
          ASSERT_FALSE(Stable(kind, l)) << "the draw should be unstable";
        }
        Matrix reference;
        double bound = 1e-15;
        for (RiccatiMethod m : kMethods) {
          Matrix P;
          const RiccatiSummary s = SolveRiccati(kind, pr.A, pr.C, pr.Q, pr.R, &P, With(m));
          if (reference.size() == 0 && s.status == Status::kSuccess)
            bound = std::max(bound, 2 * RoundingFloor(kind, pr.A, pr.C, pr.Q, pr.R, P));
          SCOPED_TRACE(std::string(ToString(kind)) + " n " + std::to_string(n) +
                       (unstable ? " unstable " : " stable ") + ToString(m) + ", bound " +
                       std::to_string(bound));
          ExpectSolution(kind, pr.A, pr.C, pr.Q, pr.R, P, s, nullptr, nullptr, bound);
          EXPECT_GE(test::RelativeMinEigenvalue(P), -1e-13);
          EXPECT_GT(s.rcond_estimate, 0.0);
          EXPECT_LE(s.rcond_estimate, 1.0);
          if (reference.size() == 0)
            reference = P;
          else
            EXPECT_LE((P - reference).norm() / reference.norm(), 1e-12);
        }
      }
    }
  }
}

// The predicted and filtered covariances of the same filter: P = A P+ A^T + Q (S = 0).
TEST(RiccatiRandom, FilteredCovariancePredictsBack) {
  const Problem pr = Random(kD, 12, 3, true, 7);
  Matrix P;
  ASSERT_EQ(SolveRiccati(kD, pr.A, pr.C, pr.Q, pr.R, &P).status, Status::kSuccess);
  const Matrix Pf = FilteredCovariance(pr.C, pr.R, P);
  EXPECT_TRUE(Pf == Pf.transpose());
  EXPECT_LE((pr.A * Pf * pr.A.transpose() + pr.Q - P).norm() / P.norm(), 1e-14);
  EXPECT_GE(test::RelativeMinEigenvalue(Pf), -1e-13);
}

// [w; v] = [B; D] xi: Q = B B^T, S = B D^T, R = D D^T. The solution equals that of the
// transformed problem A - S R^{-1} C, Q - S R^{-1} S^T without cross term (formed here).
TEST(RiccatiCrossCovariance, MatchesTransformedProblem) {
  for (EquationKind kind : {kC, kD}) {
    const Eigen::Index n = 10, p = 3;
    const Problem base = Random(kind, n, p, true, 31);
    const Matrix B = test::RandomNormal(n, 6, 32), D = test::RandomNormal(p, 6, 33);
    const Matrix Q = B * B.transpose();
    const Matrix Qs = 0.5 * (Q + Q.transpose());
    Matrix R = D * D.transpose() + 0.5 * Matrix::Identity(p, p);
    R = 0.5 * (R + R.transpose()).eval();
    const Matrix S = B * D.transpose();
    for (RiccatiMethod m : kMethods) {
      Matrix P;
      const RiccatiSummary s = SolveRiccati(kind, base.A, base.C, Qs, R, &P, With(m), &S);
      SCOPED_TRACE(std::string(ToString(kind)) + " " + ToString(m));
      ExpectSolution(kind, base.A, base.C, Qs, R, P, s, &S);
      EXPECT_TRUE(s.cross_covariance);
      const Matrix Ri = R.inverse();
      const Matrix At = base.A - S * Ri * base.C;
      Matrix Qt = Qs - S * Ri * S.transpose();
      Qt = 0.5 * (Qt + Qt.transpose()).eval();
      Matrix Pt;
      ASSERT_EQ(SolveRiccati(kind, At, base.C, Qt, R, &Pt, With(m)).status, Status::kSuccess);
      EXPECT_LE((P - Pt).norm() / Pt.norm(), 1e-12);
    }
  }
}

// E x' = A x + w: the same P as the standard problem E^{-1} A, E^{-1} Q E^{-T}, E^{-1} S.
TEST(RiccatiDescriptor, MatchesTransformedProblem) {
  for (EquationKind kind : {kC, kD}) {
    const Eigen::Index n = 8, p = 2;
    const Problem base = Random(kind, n, p, false, 41);
    const Matrix E = Matrix::Identity(n, n) + 0.3 * test::RandomNormal(n, n, 42);
    const Matrix S = 0.1 * test::RandomNormal(n, p, 43);
    // Generalized data whose standard form is (base.A, base.Q, S_std).
    const Matrix A = E * base.A;
    Matrix Q = E * base.Q * E.transpose();
    Q = 0.5 * (Q + Q.transpose()).eval();
    const Matrix Sg = E * S;
    for (RiccatiMethod m : kMethods) {
      Matrix P;
      const RiccatiSummary s = SolveRiccati(kind, A, base.C, Q, base.R, &P, With(m), &Sg, &E);
      SCOPED_TRACE(std::string(ToString(kind)) + " " + ToString(m));
      ExpectSolution(kind, A, base.C, Q, base.R, P, s, &Sg, &E, 1e-14);
      EXPECT_TRUE(s.generalized);
      const Matrix Ei = E.inverse();
      Matrix Qstd = Ei * Q * Ei.transpose();
      Qstd = 0.5 * (Qstd + Qstd.transpose()).eval();
      const Matrix Sstd = Ei * Sg;
      Matrix Pt;
      ASSERT_EQ(SolveRiccati(kind, Matrix(Ei * A), base.C, Qstd, base.R, &Pt, With(m), &Sstd).status,
                Status::kSuccess);
      EXPECT_LE((P - Pt).norm() / Pt.norm(), 1e-11);
    }
  }
}

// Three axes of position, velocity and a first-order Gauss-Markov accelerometer bias (300 s),
// position measured with 3 m noise: widely spread time constants and noise levels.
TEST(RiccatiNavigation, PositionVelocityBiasModel) {
  const Eigen::Index n = 9;
  Matrix F = Matrix::Zero(n, n), Q = Matrix::Zero(n, n), C = Matrix::Zero(3, n);
  for (int axis = 0; axis < 3; ++axis) {
    const int i = 3 * axis;
    F(i, i + 1) = 1.0;
    F(i + 1, i + 2) = 1.0;
    F(i + 2, i + 2) = -1.0 / 300.0;
    Q(i + 1, i + 1) = 1e-6 * (axis + 1);          // velocity random walk
    Q(i + 2, i + 2) = 2.0 / 300.0 * 1e-8;         // bias driving noise (sigma 1e-4 m/s^2)
    C(axis, i) = 1.0;
  }
  const Matrix R = 9.0 * Matrix::Identity(3, 3);
  Matrix reference;
  for (EquationKind kind : {kC, kD}) {
    Matrix A = F, Qk = Q;
    if (kind == kD) {  // 1 s steps: exp(F) and a first-order Q_d (enough for a test problem)
      A = (F * 1.0).exp();
      Qk = Q * 1.0;
    }
    for (RiccatiMethod m : kMethods) {
      Matrix P;
      const RiccatiSummary s = SolveRiccati(kind, A, C, Qk, R, &P, With(m));
      SCOPED_TRACE(std::string(ToString(kind)) + " " + ToString(m));
      ExpectSolution(kind, A, C, Qk, R, P, s);
      EXPECT_GE(test::RelativeMinEigenvalue(P), -1e-12);
    }
  }
}

// ---- no stabilizing solution ---------------------------------------------------------------

TEST(RiccatiFailure, UndetectableUnstableModeIsNamed) {
  for (EquationKind kind : {kC, kD}) {
    Matrix A = Matrix::Zero(3, 3), C(1, 3);
    A.diagonal() << (kind == kC ? 0.7 : 1.7), (kind == kC ? -1.0 : 0.5), (kind == kC ? -2.0 : 0.2);
    A(1, 2) = 0.3;
    C << 0, 1, 1;  // the unstable first state is never seen
    for (RiccatiMethod m : kMethods) {
      Matrix P;
      const RiccatiSummary s = SolveRiccati(kind, A, C, Matrix::Identity(3, 3), M1(1), &P, With(m));
      SCOPED_TRACE(std::string(ToString(kind)) + " " + ToString(m));
      EXPECT_EQ(s.status, Status::kNoUniqueSolution) << s.FullReport();
      ASSERT_EQ(s.modes.size(), 1u) << s.FullReport();
      EXPECT_NEAR(s.modes[0].eigenvalue.real(), A(0, 0), 1e-12);
      EXPECT_TRUE(s.modes[0].undetectable);
      EXPECT_NE(s.message.find(kind == kC ? "0.7" : "1.7"), std::string::npos) << s.message;
      EXPECT_NE(s.message.find("not seen by the measurements"), std::string::npos) << s.message;
    }
  }
}

// A random constant (F = 0 / A = 1) that is measured but not driven: P -> 0 only like 1/t.
TEST(RiccatiFailure, UndrivenBoundaryModeIsNamed) {
  for (EquationKind kind : {kC, kD}) {
    Matrix A = Matrix::Zero(2, 2), C(1, 2), Q = Matrix::Zero(2, 2);
    A(0, 0) = kind == kC ? 0.0 : 1.0;
    A(1, 1) = kind == kC ? -1.0 : 0.5;
    C << 1, 1;
    Q(1, 1) = 1.0;
    // Rotated so that nothing is exactly zero.
    const Matrix T = Matrix::Identity(2, 2) + 0.4 * test::RandomNormal(2, 2, 5);
    const Matrix Ti = T.inverse();
    const Matrix Ar = T * A * Ti, Cr = C * Ti;
    Matrix Qr = T * Q * T.transpose();
    Qr = 0.5 * (Qr + Qr.transpose()).eval();
    for (RiccatiMethod m : kMethods) {
      Matrix P;
      const RiccatiSummary s = SolveRiccati(kind, Ar, Cr, Qr, M1(1), &P, With(m));
      SCOPED_TRACE(std::string(ToString(kind)) + " " + ToString(m));
      EXPECT_EQ(s.status, Status::kNoUniqueSolution) << s.FullReport();
      ASSERT_EQ(s.modes.size(), 1u) << s.FullReport();
      EXPECT_NEAR(s.modes[0].eigenvalue.real(), A(0, 0), 1e-6);
      EXPECT_TRUE(s.modes[0].undriven);
      EXPECT_FALSE(s.modes[0].undetectable);
      EXPECT_NE(s.message.find("not driven by the noise"), std::string::npos) << s.message;
    }
  }
}

// ---- state scaling (docs/riccati.md#scaling) ---------------------------------------------

// The problem of P' = D P D (D diagonal): A' = D A D^-1, C' = C D^-1, Q' = D Q D, S' = D S.
// With powers of 2 the data are exact, and so is the relation between the two solutions.
struct ScaledProblem {
  Matrix A, C, Q, S;
};
ScaledProblem ScaleState(const Problem& pr, const Matrix& S, const Eigen::VectorXd& d) {
  const auto D = d.asDiagonal();
  const auto Di = d.cwiseInverse().asDiagonal();
  ScaledProblem sp;
  sp.A = D * pr.A * Di;
  sp.C = pr.C * Di;
  sp.Q = D * pr.Q * D;
  sp.S = D * S;
  return sp;
}

// 1 / (||Omega^-1||_1 ||Omega||_1) of the closed-loop Lyapunov operator of A_c (continuous
// A_c X + X A_c^T, discrete A_c X A_c^T - X) from its Kronecker matrix: what rcond_estimate
// estimates (within the estimator's and the Schur basis' factors).
double ExactRcond(EquationKind kind, const Matrix& Ac) {
  const Eigen::Index n = Ac.rows();
  const Matrix I = Matrix::Identity(n, n);
  const Matrix op = kind == kC ? Matrix(Eigen::kroneckerProduct(I, Ac) + Eigen::kroneckerProduct(Ac, I))
                               : Matrix(Eigen::kroneckerProduct(Ac, Ac) - Matrix::Identity(n * n, n * n));
  auto norm1 = [](const Matrix& m) { return m.cwiseAbs().colwise().sum().maxCoeff(); };
  return 1.0 / (norm1(op) * norm1(op.inverse()));
}

// A state scaling by 2^k, per state (units of very different size) and uniform (a covariance
// of size 2^80 or 2^-80, where the state scaling acts): every method returns P' = D P D to
// rounding, P from the unscaled problem.
TEST(RiccatiScaling, ScaledStateGivesScaledSolution) {
  const Eigen::Index n = 6, p = 2;
  for (EquationKind kind : {kC, kD}) {
    Problem base = Random(kind, n, p, true, 91);
    const Matrix S = 0.3 * test::RandomNormal(n, p, 92);
    base.Q += S * base.R.inverse() * S.transpose();  // Q - S R^-1 S^T stays semidefinite
    base.Q = (0.5 * (base.Q + base.Q.transpose())).eval();
    Eigen::VectorXd per_state(n), up(n), down(n);
    for (Eigen::Index i = 0; i < n; ++i) per_state(i) = std::ldexp(1.0, static_cast<int>(7 * i) - 17);
    up.setConstant(std::ldexp(1.0, 40));
    down.setConstant(std::ldexp(1.0, -40));
    for (const Eigen::VectorXd& d : {per_state, up, down}) {
      const ScaledProblem sp = ScaleState(base, S, d);
      for (RiccatiMethod m : kMethods) {
        Matrix P, Ps;
        const RiccatiSummary s = SolveRiccati(kind, base.A, base.C, base.Q, base.R, &P, With(m), &S);
        const RiccatiSummary ss =
            SolveRiccati(kind, sp.A, sp.C, sp.Q, base.R, &Ps, With(m), &sp.S);
        SCOPED_TRACE(std::string(ToString(kind)) + " " + ToString(m) + " d(0) " +
                     std::to_string(d(0)));
        ASSERT_EQ(s.status, Status::kSuccess) << s.FullReport();
        ASSERT_EQ(ss.status, Status::kSuccess) << ss.FullReport();
        EXPECT_TRUE(Ps == Ps.transpose());
        const Matrix back = d.cwiseInverse().asDiagonal() * Ps * d.cwiseInverse().asDiagonal();
        EXPECT_LE((back - P).norm() / P.norm(), 1e-13);
        // Stabilizing: the closed loop of Ps is D times that of D^-1 Ps D^-1 in the base
        // problem times D^-1 (evaluated there, where it is well scaled).
        EXPECT_TRUE(Stable(kind, ClosedLoopEigenvalues(kind, base.A, base.C, base.R, back, &S)));
        // The summary refers to the problem as given: its residual (independently evaluated
        // on the scaled data) and the same closed loop as the unscaled problem.
        EXPECT_LE(IndependentResidual(kind, sp.A, sp.C, sp.Q, base.R, Ps, &sp.S), 1e-15);
        EXPECT_LE(ss.relative_residual, 2e-15);
        const double ref = kind == kC ? s.spectral_abscissa : s.spectral_radius;
        const double got = kind == kC ? ss.spectral_abscissa : ss.spectral_radius;
        EXPECT_NEAR(got, ref, 1e-10 * std::abs(ref));
        // rcond and the error bound are the problem's as given (its closed loop D A_c D^-1),
        // not the balanced one's: per state they differ by orders of magnitude here.
        const Matrix Kg = RiccatiGain(kind, sp.A, sp.C, base.R, Ps, &sp.S);
        const double exact = ExactRcond(kind, sp.A - Kg * sp.C);
        // (The estimate's ||Omega||_1 is taken from the Schur form, which for A_c of entries
        // spread over 2^70 is off by up to a factor of about 100 in the discrete case.)
        EXPECT_GT(ss.rcond_estimate, exact / 1e3) << "exact " << exact;
        EXPECT_LT(ss.rcond_estimate, exact * 1e3) << "exact " << exact;
        const Matrix DPD = d.asDiagonal() * P * d.asDiagonal();
        EXPECT_LE((Ps - DPD).norm() / Ps.norm(), ss.forward_error_bound + 1e-15);
        if (d(0) == d(n - 1)) {  // uniform: the scaled solve is that of the original problem
          EXPECT_NEAR(ss.rcond_estimate, s.rcond_estimate, 1e-12 * s.rcond_estimate);
          EXPECT_NEAR(ss.forward_error_bound, s.forward_error_bound,
                      1e-3 * s.forward_error_bound);
        }
      }
    }
  }
}

// A uniform scaling of 2^40 is beyond what the Schur method resolves unscaled (Z11's entries
// 2^-80 of Z21's): balance = false fails or loses most digits, the default solves it.
TEST(RiccatiScaling, BalanceRescuesTheSchurMethod) {
  const Problem base = Random(kC, 6, 2, false, 93);
  const Matrix S = Matrix::Zero(6, 2);
  Eigen::VectorXd d(6);
  d.setConstant(std::ldexp(1.0, 40));
  const ScaledProblem sp = ScaleState(base, S, d);
  Matrix P;
  ASSERT_EQ(SolveRiccati(kC, base.A, base.C, base.Q, base.R, &P, With(RiccatiMethod::kSchur)).status,
            Status::kSuccess);
  RiccatiOptions o = With(RiccatiMethod::kSchur);
  o.refinement_steps = 0;
  Matrix Pb, Pu;
  ASSERT_EQ(SolveRiccati(kC, sp.A, sp.C, sp.Q, base.R, &Pb, o).status, Status::kSuccess);
  EXPECT_LE((Pb * std::ldexp(1.0, -80) - P).norm() / P.norm(), 1e-13);
  o.balance = false;
  const RiccatiSummary su = SolveRiccati(kC, sp.A, sp.C, sp.Q, base.R, &Pu, o);
  if (su.status == Status::kSuccess)
    EXPECT_GT((Pu * std::ldexp(1.0, -80) - P).norm() / P.norm(), 1e-8) << su.FullReport();
}

// A well-scaled problem is not scaled (D = I): balance on and off give bitwise the same P and
// summary figures, for the Schur method too (whose QZ would see any scaling).
TEST(RiccatiScaling, WellScaledProblemIsUnchanged) {
  for (EquationKind kind : {kC, kD}) {
    const Problem pr = Random(kind, 8, 2, true, 94);
    for (RiccatiMethod m : kMethods) {
      RiccatiOptions on = With(m), off = With(m);
      off.balance = false;
      Matrix P1, P0;
      const RiccatiSummary s1 = SolveRiccati(kind, pr.A, pr.C, pr.Q, pr.R, &P1, on);
      const RiccatiSummary s0 = SolveRiccati(kind, pr.A, pr.C, pr.Q, pr.R, &P0, off);
      SCOPED_TRACE(std::string(ToString(kind)) + " " + ToString(m));
      ASSERT_EQ(s1.status, Status::kSuccess);
      EXPECT_TRUE(P1 == P0);
      EXPECT_EQ(s1.relative_residual, s0.relative_residual);
      EXPECT_EQ(s1.rcond_estimate, s0.rcond_estimate);
    }
  }
}

// ---- bad input -----------------------------------------------------------------------------

TEST(RiccatiInput, RNotPositiveDefiniteIsInputError) {
  Matrix P;
  Matrix R(2, 2);
  R << 1, 2, 2, 1;  // indefinite
  const Matrix A = -Matrix::Identity(2, 2), C = Matrix::Identity(2, 2), Q = Matrix::Identity(2, 2);
  EXPECT_THROW(SolveRiccati(kC, A, C, Q, R, &P), InputError);
  EXPECT_THROW(SolveRiccati(kD, 0.5 * A, C, Q, R, &P), InputError);
  EXPECT_THROW(SolveRiccati(kC, A, C, Q, Matrix::Zero(2, 2), &P), InputError);  // singular
  Matrix Rn(2, 2);
  Rn << 1, 0.5, 0, 1;  // not symmetric
  EXPECT_THROW(SolveRiccati(kC, A, C, Q, Rn, &P), InputError);
  try {
    SolveRiccati(kC, A, C, Q, R, &P);
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("R must be symmetric positive definite"), std::string::npos);
  }
}

TEST(RiccatiInput, NonFiniteAndSizeMismatch) {
  Matrix P;
  const Matrix A = -Matrix::Identity(3, 3), C = Matrix::Ones(1, 3), Q = Matrix::Identity(3, 3);
  const Matrix R = M1(1);
  Matrix bad = A;
  bad(1, 2) = std::nan("");
  EXPECT_THROW(SolveRiccati(kC, bad, C, Q, R, &P), InputError);
  Matrix badq = Q;
  badq(0, 0) = INFINITY;
  EXPECT_THROW(SolveRiccati(kD, 0.5 * A, C, badq, R, &P), InputError);
  EXPECT_THROW(SolveRiccati(kC, A, Matrix::Ones(1, 2), Q, R, &P), InputError);
  EXPECT_THROW(SolveRiccati(kC, A, C, Matrix::Identity(2, 2), R, &P), InputError);
  EXPECT_THROW(SolveRiccati(kC, A, C, Q, Matrix::Identity(2, 2), &P), InputError);
  EXPECT_THROW(SolveRiccati(kC, Matrix::Ones(3, 2), C, Q, R, &P), InputError);
  const Matrix S = Matrix::Zero(2, 1), E = Matrix::Identity(2, 2);
  EXPECT_THROW(SolveRiccati(kC, A, C, Q, R, &P, {}, &S), InputError);
  EXPECT_THROW(SolveRiccati(kC, A, C, Q, R, &P, {}, nullptr, &E), InputError);
  EXPECT_THROW(SolveRiccati(kC, A, C, Q, R, nullptr), InputError);
  Matrix Qn = Q;
  Qn(0, 1) = 0.5;  // not symmetric
  EXPECT_THROW(SolveRiccati(kC, A, C, Qn, R, &P), InputError);
  EXPECT_THROW(RiccatiGain(kC, A, C, R, Matrix::Identity(2, 2)), InputError);
  EXPECT_THROW(FilteredCovariance(C, R, Matrix::Identity(2, 2)), InputError);
}

TEST(RiccatiInput, SingularEIsAStatus) {
  Matrix P;
  const Matrix A = -Matrix::Identity(2, 2), C = Matrix::Ones(1, 2), Q = Matrix::Identity(2, 2);
  Matrix E = Matrix::Ones(2, 2);
  const RiccatiSummary s = SolveRiccati(kC, A, C, Q, M1(1), &P, {}, nullptr, &E);
  EXPECT_EQ(s.status, Status::kNumericalFailure);
  EXPECT_NE(s.message.find("E is singular"), std::string::npos);
}

TEST(RiccatiOutcomes, CancellationIsAStatus) {
  const Problem pr = Random(kC, 10, 2, true, 77);
  for (RiccatiMethod m : kMethods) {
    Matrix P;
    RequestCancellation();
    const RiccatiSummary s = SolveRiccati(kC, pr.A, pr.C, pr.Q, pr.R, &P, With(m));
    ResetCancellation();
    EXPECT_EQ(s.status, Status::kCancelled) << ToString(m);
  }
}

TEST(RiccatiOutcomes, ResultDoesNotDependOnThreads) {
  const Problem pr = Random(kD, 30, 3, true, 78);
  Matrix P1, P0;
  RiccatiOptions o;
  o.num_threads = 1;
  ASSERT_EQ(SolveRiccati(kD, pr.A, pr.C, pr.Q, pr.R, &P1, o).status, Status::kSuccess);
  o.num_threads = 0;
  ASSERT_EQ(SolveRiccati(kD, pr.A, pr.C, pr.Q, pr.R, &P0, o).status, Status::kSuccess);
  EXPECT_TRUE(P1 == P0);
}

TEST(RiccatiReports, BriefAndFull) {
  Matrix P;
  const RiccatiSummary s = SolveRiccati(kD, M1(0.5), M1(1), M1(1), M1(1), &P);
  const std::string brief = s.BriefReport();
  EXPECT_EQ(brief.find('\n'), std::string::npos);
  EXPECT_NE(brief.find("method doubling: success"), std::string::npos) << brief;
  const std::string full = s.FullReport();
  EXPECT_NE(full.find("forward error bound"), std::string::npos);
  EXPECT_NE(full.find("max |l| "), std::string::npos);
}

}  // namespace
}  // namespace covprop
