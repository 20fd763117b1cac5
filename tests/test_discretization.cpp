// Tests of Discretize(): Van Loan against the closed forms of the seed chapter (Table 4.5,
// Examples 4.10, 4.12, 4.13; ERRATA.md for the garbled double-integrator row), against an
// independent composite-Simpson quadrature of the defining integral, against the identity
// Qd = Pc - Phi Pc Phi' with the continuous Lyapunov solution Pc, and Taylor1's first order.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>

#include "covprop/solvers/discretization.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using Method = DiscretizationOptions::Method;

Matrix Scalar(double x) { return Matrix::Constant(1, 1, x); }

double RelErr(const Matrix& x, const Matrix& ref) { return (x - ref).norm() / ref.norm(); }

// Q_d = int_0^dt exp(F s) W exp(F' s) ds by composite Simpson with `intervals` (even) panels;
// each exp(F s) from Eigen's n x n exponential (not the 2n x 2n Van Loan matrix).
Matrix SimpsonQd(const Matrix& F, const Matrix& W, double dt, int intervals) {
  const double h = dt / intervals;
  const Matrix step = (F * h).exp();  // exp(F s_k) = step^k, accurate for these small k h
  Matrix E = Matrix::Identity(F.rows(), F.cols());
  Matrix sum = Matrix::Zero(F.rows(), F.cols());
  for (int k = 0; k <= intervals; ++k) {
    if (k % 64 == 0) E = (F * (k * h)).exp();  // resynchronize: no drift of the power
    const double w = (k == 0 || k == intervals) ? 1.0 : (k % 2 ? 4.0 : 2.0);
    sum += w * (E * W * E.transpose());
    E = E * step;
  }
  return sum * (h / 3.0);
}

bool IsSymmetric(const Matrix& m) { return m == m.transpose(); }

TEST(Discretization, RandomWalk) {
  // Table 4.5 row 1: F = 0, Q_t = q -> Phi = 1, Q_d = q dt.
  const double q = 0.7, dt = 0.25;
  const auto r = Discretize(Scalar(0.0), Scalar(q), dt);
  ASSERT_EQ(r.status, DiscretizationStatus::kSuccess);
  EXPECT_EQ(r.method, "van-loan");
  EXPECT_NEAR(r.Phi(0, 0), 1.0, 1e-15);
  EXPECT_NEAR(r.Qd(0, 0), q * dt, 1e-16);
  EXPECT_TRUE(r.warnings.empty());
}

TEST(Discretization, FirstOrderGaussMarkovExample412) {
  // Table 4.5 row 2 / Example 4.12: F = -1/tau: Phi = exp(-dt/tau),
  // Q_d = (tau q / 2)(1 - exp(-2 dt / tau)).
  const double tau = 3.0, q = 2.5;
  for (double dt : {1e-3, 0.1, 1.0, 7.0}) {
    const auto r = Discretize(Scalar(-1.0 / tau), Scalar(q), dt);
    ASSERT_EQ(r.status, DiscretizationStatus::kSuccess);
    EXPECT_NEAR(r.Phi(0, 0), std::exp(-dt / tau), 2e-16 * 4) << dt;
    const double qd = 0.5 * tau * q * -std::expm1(-2.0 * dt / tau);
    EXPECT_NEAR(r.Qd(0, 0), qd, 4e-15 * qd) << dt;
  }
}

TEST(Discretization, LongStepOfStronglyDampedModelDoesNotOverflow) {
  // dt/tau = 1000: exp(+F dt) in block (1,1) of an unscaled Van Loan matrix would be e^1000.
  // The scaled step with doubling gives Phi = e^-1000 (underflows to 0) and Q_d = tau q / 2.
  const double tau = 1.0, q = 2.0, dt = 1000.0;
  const auto r = Discretize(Scalar(-1.0 / tau), Scalar(q), dt);
  ASSERT_EQ(r.status, DiscretizationStatus::kSuccess) << r.message;
  EXPECT_GT(r.squarings, 0);
  EXPECT_NEAR(r.Phi(0, 0), 0.0, 1e-300);
  EXPECT_NEAR(r.Qd(0, 0), tau * q / 2, 1e-13);
}

TEST(Discretization, DoubleIntegratorTable45ErrataAndExample413) {
  // Table 4.5 row 3 as corrected in ERRATA.md: Q_t = diag(0, q):
  // Phi = [[1, dt], [0, 1]], Q_d = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]. dt = q = 1 is Example 4.13.
  Matrix F(2, 2);
  F << 0, 1, 0, 0;
  for (double dt : {1.0, 0.1, 4.0}) {
    for (double q : {1.0, 0.3}) {
      Matrix Qc = Matrix::Zero(2, 2);
      Qc(1, 1) = q;
      const auto r = Discretize(F, Qc, dt);
      ASSERT_EQ(r.status, DiscretizationStatus::kSuccess);
      Matrix phi(2, 2), qd(2, 2);
      phi << 1, dt, 0, 1;
      qd << dt * dt * dt / 3, dt * dt / 2, dt * dt / 2, dt;
      qd *= q;
      EXPECT_LT(RelErr(r.Phi, phi), 1e-15) << dt;
      EXPECT_LT(RelErr(r.Qd, qd), 1e-14) << dt << " " << q;
      EXPECT_TRUE(IsSymmetric(r.Qd));
    }
  }
}

TEST(Discretization, TripleIntegratorTable45Row4) {
  Matrix F = Matrix::Zero(3, 3);
  F(0, 1) = 1;
  F(1, 2) = 1;
  const double q = 0.8, dt = 0.6;
  Matrix Qc = Matrix::Zero(3, 3);
  Qc(2, 2) = q;
  const auto r = Discretize(F, Qc, dt);
  Matrix phi(3, 3), qd(3, 3);
  phi << 1, dt, dt * dt / 2, 0, 1, dt, 0, 0, 1;
  const double d2 = dt * dt, d3 = d2 * dt, d4 = d3 * dt, d5 = d4 * dt;
  qd << d5 / 20, d4 / 8, d3 / 6, d4 / 8, d3 / 3, d2 / 2, d3 / 6, d2 / 2, dt;
  qd *= q;
  EXPECT_LT(RelErr(r.Phi, phi), 1e-15);
  EXPECT_LT(RelErr(r.Qd, qd), 1e-14);
}

TEST(Discretization, HarmonicResonatorExample410) {
  // Seed Example 4.10 (ERRATA: correct as printed), checked at omega = 2, tau = 5, q = 0.3,
  // dt = 0.37 against the printed Phi and q11, q12, q22, and against Simpson quadrature.
  const double w = 2.0, tau = 5.0, q = 0.3, dt = 0.37;
  Matrix F(2, 2);
  F << 0, 1, -(w * w + 1 / (tau * tau)), -2 / tau;
  Matrix Qc = Matrix::Zero(2, 2);
  Qc(1, 1) = q;
  const auto r = Discretize(F, Qc, dt);
  ASSERT_EQ(r.status, DiscretizationStatus::kSuccess);

  const double S = std::sin(w * dt), C = std::cos(w * dt), e = std::exp(-dt / tau);
  const double wt = w * tau, e2 = std::exp(-2 * dt / tau);
  Matrix phi(2, 2);
  phi << (S + C * wt) / wt, S / w, -S * (1 + wt * wt) / (w * tau * tau), (-S + C * wt) / wt;
  phi *= e;
  const double q11 = q * tau * (wt * wt * (1 - e2) - 2 * S * e2 * (S + wt * C)) /
                     (4 * w * w * (1 + wt * wt));
  const double q12 = q * e2 * S * S / (2 * w * w);
  const double q22 = q * (wt * wt * (1 - e2) - 2 * S * e2 * (S - wt * C)) / (4 * w * w * tau);
  Matrix qd(2, 2);
  qd << q11, q12, q12, q22;
  EXPECT_LT(RelErr(r.Phi, phi), 1e-14);
  EXPECT_LT(RelErr(r.Qd, qd), 1e-13);
  EXPECT_LT(RelErr(r.Qd, SimpsonQd(F, Qc, dt, 1000)), 1e-12);
}

TEST(Discretization, RandomModelWithGAgainstQuadratureAndExp) {
  const Matrix F = test::RandomNormal(5, 5, 3);  // not stable: any F works
  const Matrix G = test::RandomNormal(5, 3, 4);
  const Matrix Qc = test::RandomPsd(3, 3, 5);
  const double dt = 0.3;
  const auto r = Discretize(F, G, Qc, dt);
  ASSERT_EQ(r.status, DiscretizationStatus::kSuccess);
  const Matrix W = G * Qc * G.transpose();
  EXPECT_LT(RelErr(r.Phi, Matrix((F * dt).exp())), 1e-14);
  EXPECT_LT(RelErr(r.Qd, SimpsonQd(F, W, dt, 2000)), 1e-12);
  EXPECT_TRUE(IsSymmetric(r.Qd));
  EXPECT_GT(test::RelativeMinEigenvalue(r.Qd), -1e-14);  // PSD up to rounding
  EXPECT_LT(r.symmetry_defect, 1e-13);
}

TEST(Discretization, ScaledStepsAgreeWithLyapunovIdentity) {
  // For a stable F with F Pc + Pc F' + W = 0: Q_d = Pc - Phi Pc Phi' (differentiate
  // exp(F s) Pc exp(F' s) and integrate over [0, dt]). ||F|| dt ~ 30 forces doubling.
  const Matrix F = test::RandomStableContinuous(6, 21) * 3.0;
  const Matrix W = test::RandomPsd(6, 2, 22);
  const double dt = 4.0;
  const auto r = Discretize(F, W, dt);
  ASSERT_EQ(r.status, DiscretizationStatus::kSuccess);
  EXPECT_GT(r.squarings, 2);
  Matrix Pc;
  ASSERT_EQ(SolveLyapunov(EquationKind::kContinuous, F, W, &Pc).status, SolveStatus::kSuccess);
  const Matrix ref = Pc - r.Phi * Pc * r.Phi.transpose();
  EXPECT_LT(RelErr(r.Qd, ref), 1e-12);
  EXPECT_LT(RelErr(r.Phi, Matrix((F * dt).exp())), 1e-12);
  EXPECT_GT(test::RelativeMinEigenvalue(r.Qd), -1e-14);
}

TEST(Discretization, AutoAndNamesRoundTrip) {
  Method m = Method::kTaylor1;
  ASSERT_TRUE(FromString("auto", &m));
  EXPECT_EQ(m, Method::kVanLoan);
  ASSERT_TRUE(FromString("taylor1", &m));
  EXPECT_EQ(m, Method::kTaylor1);
  ASSERT_TRUE(FromString("van-loan", &m));
  EXPECT_EQ(m, Method::kVanLoan);
  EXPECT_FALSE(FromString("vanloan", &m));
  EXPECT_FALSE(FromString("", &m));
  for (const std::string& name : DiscretizationMethodNames()) EXPECT_TRUE(FromString(name, &m));
}

TEST(Discretization, Taylor1IsFirstOrder) {
  // Phi = I + F dt misses F^2 dt^2 / 2: halving dt divides the error by ~4.
  const Matrix F = test::RandomNormal(4, 4, 7);
  const Matrix Qc = test::RandomPsd(4, 4, 8);
  DiscretizationOptions taylor;
  taylor.method = Method::kTaylor1;
  double prev_phi = 0, prev_qd = 0;
  for (int k = 0; k < 4; ++k) {
    const double dt = 0.01 / (1 << k);
    const auto t = Discretize(F, Qc, dt, taylor);
    const auto v = Discretize(F, Qc, dt);
    EXPECT_EQ(t.method, "taylor1");
    EXPECT_EQ(t.Phi, Matrix(Matrix::Identity(4, 4) + dt * F));
    EXPECT_EQ(t.Qd, Matrix(dt * Qc));
    const double e_phi = (t.Phi - v.Phi).norm(), e_qd = (t.Qd - v.Qd).norm();
    EXPECT_GT(e_phi, 0);
    if (k > 0) {
      EXPECT_NEAR(prev_phi / e_phi, 4.0, 0.3) << dt;
      EXPECT_NEAR(prev_qd / e_qd, 4.0, 0.3) << dt;
    }
    prev_phi = e_phi;
    prev_qd = e_qd;
  }
}

TEST(Discretization, Taylor1WarnsForLargeStep) {
  DiscretizationOptions taylor;
  taylor.method = Method::kTaylor1;
  EXPECT_TRUE(Discretize(Scalar(-1.0), Scalar(1.0), 0.05, taylor).warnings.empty());
  const auto r = Discretize(Scalar(-1.0), Scalar(1.0), 0.5, taylor);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("first order"), std::string::npos);
  EXPECT_TRUE(Discretize(Scalar(-1.0), Scalar(1.0), 0.5).warnings.empty());  // van-loan: none
}

TEST(Discretization, NonSymmetricQcWarnsAndIsUsedAsGiven) {
  Matrix Qc(2, 2);
  Qc << 1, 0.5, 0, 1;
  const auto r = Discretize(Matrix::Zero(2, 2), Qc, 2.0);  // F = 0: Q_d = Qc dt exactly
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_LT(RelErr(r.Qd, 2.0 * Qc), 1e-15);
}

TEST(Discretization, OverflowIsReportedNotThrown) {
  const auto r = Discretize(Scalar(1000.0), Scalar(1.0), 10.0);  // e^10000
  EXPECT_EQ(r.status, DiscretizationStatus::kOverflow);
  EXPECT_FALSE(r.message.empty());
}

TEST(Discretization, BadInputThrows) {
  const Matrix F = Matrix::Identity(2, 2) * -1.0, Q = Matrix::Identity(2, 2);
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Discretize(Matrix::Zero(2, 3), Q, 1.0), std::invalid_argument);
  EXPECT_THROW(Discretize(Matrix(0, 0), Matrix(0, 0), 1.0), std::invalid_argument);
  EXPECT_THROW(Discretize(F, Matrix::Identity(3, 3), 1.0), std::invalid_argument);
  EXPECT_THROW(Discretize(F, Matrix::Identity(3, 1), Scalar(1), 1.0), std::invalid_argument);
  EXPECT_THROW(Discretize(F, Matrix::Identity(2, 1), Q, 1.0), std::invalid_argument);
  for (double dt : {0.0, -1.0, inf, -inf, nan})
    EXPECT_THROW(Discretize(F, Q, dt), std::invalid_argument) << dt;
  Matrix bad = F;
  bad(1, 0) = nan;
  EXPECT_THROW(Discretize(bad, Q, 1.0), std::invalid_argument);
  EXPECT_THROW(Discretize(F, bad, 1.0), std::invalid_argument);
  EXPECT_THROW(Discretize(F, bad, Q, 1.0), std::invalid_argument);
  EXPECT_THROW(Discretize(Matrix::Constant(2, 2, 1e300), Q, 1e300), std::invalid_argument);
  DiscretizationOptions opts;
  opts.max_scaled_norm = 0;
  EXPECT_THROW(Discretize(F, Q, 1.0, opts), std::invalid_argument);
  std::string why;
  EXPECT_FALSE(opts.IsValid(&why));
  EXPECT_FALSE(why.empty());
  EXPECT_TRUE(DiscretizationOptions{}.IsValid(&why));
}

}  // namespace
}  // namespace covprop
