// Tests of Discretize(): Van Loan against the closed forms of the seed chapter (Table 4.5,
// Examples 4.10, 4.12, 4.13; docs/references.md#corrections for the garbled double-integrator
// row), against an
// independent composite-Simpson quadrature of the defining integral, against the identity
// Qd = Pc - Phi Pc Phi' with the continuous Lyapunov solution Pc, and Taylor1's first order.
// Also: the n-th order Taylor series (eq. 4.132) and its error estimate, Example 4.11 (first
// order at twice the resonance), the structure-aware Van Loan against dense Van Loan, and the
// measurement noise R_k of integrate-and-hold sensors (eqs. 4.136-4.138).

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>

#include "covprop/core/error.hpp"
#include "covprop/solvers/discretization.hpp"
#include "covprop/core/linear_model.hpp"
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
  ASSERT_EQ(r.status, Status::kSuccess);
  EXPECT_EQ(r.method, Method::kVanLoan);
  EXPECT_EQ(r.taylor_order, 0);
  EXPECT_EQ(r.MethodName(), "van-loan");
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
    ASSERT_EQ(r.status, Status::kSuccess);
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
  ASSERT_EQ(r.status, Status::kSuccess) << r.message;
  EXPECT_GT(r.squarings, 0);
  EXPECT_NEAR(r.Phi(0, 0), 0.0, 1e-300);
  EXPECT_NEAR(r.Qd(0, 0), tau * q / 2, 1e-13);
}

TEST(Discretization, DoubleIntegratorTable45ErrataAndExample413) {
  // Table 4.5 row 3 as corrected in docs/references.md#corrections: Q_t = diag(0, q):
  // Phi = [[1, dt], [0, 1]], Q_d = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]. dt = q = 1 is Example 4.13.
  Matrix F(2, 2);
  F << 0, 1, 0, 0;
  for (double dt : {1.0, 0.1, 4.0}) {
    for (double q : {1.0, 0.3}) {
      Matrix Qc = Matrix::Zero(2, 2);
      Qc(1, 1) = q;
      const auto r = Discretize(F, Qc, dt);
      ASSERT_EQ(r.status, Status::kSuccess);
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
  // Seed Example 4.10 (checked as printed, docs/references.md#correct-as-printed-checked), checked
  // at omega = 2, tau = 5, q = 0.3,
  // dt = 0.37 against the printed Phi and q11, q12, q22, and against Simpson quadrature.
  const double w = 2.0, tau = 5.0, q = 0.3, dt = 0.37;
  Matrix F(2, 2);
  F << 0, 1, -(w * w + 1 / (tau * tau)), -2 / tau;
  Matrix Qc = Matrix::Zero(2, 2);
  Qc(1, 1) = q;
  const auto r = Discretize(F, Qc, dt);
  ASSERT_EQ(r.status, Status::kSuccess);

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
  ASSERT_EQ(r.status, Status::kSuccess);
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
  ASSERT_EQ(r.status, Status::kSuccess);
  EXPECT_GT(r.squarings, 2);
  Matrix Pc;
  ASSERT_EQ(SolveLyapunov(EquationKind::kContinuous, F, W, &Pc).status, Status::kSuccess);
  const Matrix ref = Pc - r.Phi * Pc * r.Phi.transpose();
  EXPECT_LT(RelErr(r.Qd, ref), 1e-12);
  EXPECT_LT(RelErr(r.Phi, Matrix((F * dt).exp())), 1e-12);
  EXPECT_GT(test::RelativeMinEigenvalue(r.Qd), -1e-14);
}

TEST(Discretization, AutoAndNamesRoundTrip) {
  Method m = Method::kTaylor1;
  ASSERT_TRUE(FromString("auto", &m));
  EXPECT_EQ(m, Method::kAuto);
  ASSERT_TRUE(FromString("structured", &m));
  EXPECT_EQ(m, Method::kStructured);
  ASSERT_TRUE(FromString("taylor", &m));
  EXPECT_EQ(m, Method::kTaylor);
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
    EXPECT_EQ(t.method, Method::kTaylor1);
    EXPECT_EQ(t.taylor_order, 1);
    EXPECT_EQ(t.MethodName(), "taylor1");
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
  // At ||F|| dt = 0.005 first order is within the 1e-2 tolerance (Qd's relative error is about
  // ||F|| dt / 2: Qd is O(dt) itself, so first order loses one power of dt relative to Phi).
  EXPECT_TRUE(Discretize(Scalar(-1.0), Scalar(1.0), 0.005, taylor).warnings.empty());
  EXPECT_FALSE(Discretize(Scalar(-1.0), Scalar(1.0), 0.05, taylor).warnings.empty());
  const auto r = Discretize(Scalar(-1.0), Scalar(1.0), 0.5, taylor);
  ASSERT_EQ(r.warnings.size(), 2u);  // ||F|| dt, and the error estimate against van-loan
  EXPECT_NE(r.warnings[0].find("first order"), std::string::npos);
  EXPECT_NE(r.warnings[1].find("against van-loan"), std::string::npos);
  // Phi = 0.5 against exp(-0.5): the estimate is the true relative error.
  EXPECT_NEAR(r.phi_error, std::abs(0.5 - std::exp(-0.5)) / std::exp(-0.5), 1e-15);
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
  EXPECT_EQ(r.status, Status::kOverflow);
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
  EXPECT_EQ(why.rfind("max_scaled_norm", 0), 0u) << why;
  EXPECT_FALSE(opts.IsValid(nullptr));
  try {
    (void)Discretize(F, Q, 1.0, opts);
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "DiscretizationOptions: " + why);
  }
  EXPECT_TRUE(DiscretizationOptions{}.IsValid(&why));
}

// ---------------------------------------------------------------------------------------------
// Taylor series of order N (eq. 4.132).

TEST(Discretization, TaylorSeriesOrderNConvergesAtOrderNPlusOne) {
  const Matrix F = test::RandomNormal(5, 5, 21);
  const Matrix Qc = test::RandomPsd(5, 5, 22);
  for (int order : {2, 3, 4}) {
    DiscretizationOptions opt;
    opt.method = Method::kTaylor;
    opt.taylor_order = order;
    double prev_phi = 0, prev_qd = 0;
    for (int k = 0; k < 3; ++k) {
      const double dt = 0.05 / (1 << k);
      const auto t = Discretize(F, Qc, dt, opt);
      EXPECT_EQ(t.method, Method::kTaylor);
      EXPECT_EQ(t.taylor_order, order);
      EXPECT_EQ(t.MethodName(), "taylor" + std::to_string(order));
      const Matrix phi_ref = (F * dt).exp();
      const double e_phi = (t.Phi - phi_ref).norm();
      const double e_qd = (t.Qd - SimpsonQd(F, Qc, dt, 200)).norm();
      // The error estimate is the distance to van-loan, which equals exp(F dt) to rounding.
      EXPECT_NEAR(t.phi_error, e_phi / phi_ref.norm(), 1e-14 + 1e-6 * t.phi_error);
      if (k > 0) {
        const double expect = std::pow(2.0, order + 1);  // local error O(dt^(N+1))
        EXPECT_NEAR(prev_phi / e_phi / expect, 1.0, 0.15) << order << " " << dt;
        // Qd's series starts at dt^1, so its truncation is O(dt^(N+1)) as well.
        EXPECT_NEAR(prev_qd / e_qd / expect, 1.0, 0.15) << order << " " << dt;
      }
      prev_phi = e_phi;
      prev_qd = e_qd;
    }
  }
}

TEST(Discretization, TaylorSeriesIsExactForTripleIntegratorAtOrderFive) {
  // F nilpotent (F^3 = 0): Q^(i) = 0 for i > 5 and (F dt)^i = 0 for i > 2, so order 5 gives the
  // closed form of Table 4.5 row 4 (up to rounding), and order 4 misses only the dt^5/20 term.
  const double q = 0.7, dt = 1.3;
  Matrix F = Matrix::Zero(3, 3);
  F(0, 1) = F(1, 2) = 1;
  Matrix Qc = Matrix::Zero(3, 3);
  Qc(2, 2) = q;
  Matrix qd(3, 3);
  qd << std::pow(dt, 5) / 20, std::pow(dt, 4) / 8, std::pow(dt, 3) / 6,  //
      std::pow(dt, 4) / 8, std::pow(dt, 3) / 3, dt * dt / 2,            //
      std::pow(dt, 3) / 6, dt * dt / 2, dt;
  qd *= q;
  DiscretizationOptions opt;
  opt.method = Method::kTaylor;
  opt.taylor_order = 5;
  const auto r = Discretize(F, Qc, dt, opt);
  EXPECT_LT(RelErr(r.Qd, qd), 1e-15);
  EXPECT_LT(r.qd_error, 1e-14);
  EXPECT_TRUE(r.warnings.empty());
  opt.taylor_order = 4;
  const auto r4 = Discretize(F, Qc, dt, opt);
  EXPECT_NEAR(qd(0, 0) - r4.Qd(0, 0), q * std::pow(dt, 5) / 20, 1e-14);
  EXPECT_NEAR(r4.Qd(0, 1), qd(0, 1), 1e-15);
}

TEST(Discretization, TaylorHighOrderMatchesVanLoanForSmallSteps) {
  const Matrix F = test::RandomNormal(6, 6, 31);
  const Matrix G = test::RandomNormal(6, 2, 32);
  const Matrix Qc = test::RandomPsd(2, 2, 33);
  DiscretizationOptions opt;
  opt.method = Method::kTaylor;
  opt.taylor_order = 14;
  const double dt = 0.2 / F.cwiseAbs().colwise().sum().maxCoeff();
  const auto t = Discretize(F, G, Qc, dt, opt);
  const auto v = Discretize(F, G, Qc, dt);
  EXPECT_LT(RelErr(t.Phi, v.Phi), 1e-15);
  EXPECT_LT(RelErr(t.Qd, v.Qd), 1e-14);
  EXPECT_LT(t.qd_error, 1e-14);
  EXPECT_EQ(t.MethodName(), "taylor14");
  // Order 1 asked through kTaylor is the first-order method and reported as such.
  DiscretizationOptions one = opt;
  one.taylor_order = 1;
  const auto t1 = Discretize(F, G, Qc, dt, one);
  EXPECT_EQ(t1.method, Method::kTaylor1);
  EXPECT_EQ(t1.taylor_order, 1);
  EXPECT_EQ(t1.MethodName(), "taylor1");
  DiscretizationOptions bad = opt;
  bad.taylor_order = 0;
  EXPECT_THROW(Discretize(F, G, Qc, dt, bad), std::invalid_argument);
  bad.taylor_order = 31;
  EXPECT_THROW(Discretize(F, G, Qc, dt, bad), std::invalid_argument);
  opt.estimate_error = false;
  EXPECT_TRUE(std::isnan(Discretize(F, G, Qc, dt, opt).qd_error));
}

TEST(Discretization, Example411FirstOrderAtTwiceTheResonanceIsAbsurd) {
  // Seed Example 4.11: the harmonic resonator (Example 4.10's F) sampled at twice its resonance
  // frequency, theta = omega dt = pi. With the exact Phi = -exp(-dt/tau) I and Q_k = Q dt the
  // steady state P = Phi P Phi' + Q dt has P11 = 0: "no displacement", which is absurd. With
  // Van Loan's Q_k the discrete steady state is the continuous one (Example 4.9,
  // docs/references.md#correct-as-printed-checked:
  // correct), P = q tau / (4 (w^2 + tau^-2)) diag(1, w^2 + tau^-2).
  const double w = 2.0, tau = 5.0, q = 0.3, dt = M_PI / w;
  Matrix F(2, 2);
  F << 0, 1, -(w * w + 1 / (tau * tau)), -2 / tau;
  Matrix Qc = Matrix::Zero(2, 2);
  Qc(1, 1) = q;
  DiscretizationOptions first;
  first.method = Method::kTaylor1;
  const auto t1 = Discretize(F, Qc, dt, first);
  const auto vl = Discretize(F, Qc, dt);
  EXPECT_LT(RelErr(vl.Phi, -std::exp(-dt / tau) * Matrix(Matrix::Identity(2, 2))), 1e-14);
  // The estimate flags first order as poor, far beyond the tolerance.
  EXPECT_GT(t1.qd_error, 0.5);
  bool warned = false;
  for (const auto& msg : t1.warnings) warned |= msg.find("poor") != std::string::npos;
  EXPECT_TRUE(warned);

  auto steady = [&](const Matrix& qd) {  // P = Phi P Phi' + Qd by fixed-point iteration
    Matrix P = Matrix::Zero(2, 2);
    for (int k = 0; k < 400; ++k) P = vl.Phi * P * vl.Phi.transpose() + qd;
    return P;
  };
  const Matrix p_first = steady(t1.Qd);
  EXPECT_EQ(t1.Qd, Matrix(Qc * dt));
  EXPECT_LT(std::abs(p_first(0, 0)), 1e-15 * p_first(1, 1));  // the absurd zero
  const double a = w * w + 1 / (tau * tau);
  Matrix p_cont = Matrix::Zero(2, 2);
  p_cont(0, 0) = q * tau / (4 * a);
  p_cont(1, 1) = q * tau / 4;
  EXPECT_LT(RelErr(steady(vl.Qd), p_cont), 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Structure-aware Van Loan.

// A navigation-like model: a 9-state hub driven by source groups (sensor errors: Gauss-Markov,
// random constants, a coupled pair), noise correlated between the hub and one source group, and
// an independent 3-state component.
struct SyntheticModel {
  Matrix F, G, Qc;
};
SyntheticModel NavigationLike(unsigned seed, const std::vector<int>& group_sizes) {
  const int na = 9;
  int n = na + 3;
  for (int g : group_sizes) n += g;
  SyntheticModel m;
  m.F = Matrix::Zero(n, n);
  m.F.topLeftCorner(na, na) = 0.3 * test::RandomNormal(na, na, seed);
  const Matrix coupling = test::RandomNormal(na, n, seed + 1);
  const Matrix local = test::RandomNormal(n, n, seed + 2);
  int off = na;
  for (size_t k = 0; k < group_sizes.size(); ++k) {
    const int g = group_sizes[k];
    if (k % 3 == 0) {  // random constants: F block zero
    } else if (k % 3 == 1) {  // Gauss-Markov
      for (int i = 0; i < g; ++i) m.F(off + i, off + i) = -1.0 / (10.0 + i);
    } else {  // a coupled group
      m.F.block(off, off, g, g) = 0.2 * local.block(off, off, g, g);
    }
    for (int i = 0; i < g; ++i)  // each source state drives two hub states
      for (int r : {static_cast<int>((off + i) % na), static_cast<int>((off + 3 * i + 1) % na)})
        m.F(r, off + i) = coupling(r, off + i);
    off += g;
  }
  m.F.block(off, off, 3, 3) = -Matrix::Identity(3, 3) + 0.1 * local.block(0, 0, 3, 3);
  // Noises: 3 on the hub, one per source state, one shared by hub state 0 and the first
  // state of group 1, 3 on the independent component.
  const int m_noises = 3 + (n - na - 3) + 1 + 3;
  m.G = Matrix::Zero(n, m_noises);
  m.G.block(3, 0, 3, 3) = Matrix::Identity(3, 3);
  for (int i = na; i < n - 3; ++i) m.G(i, 3 + i - na) = 1.0;
  const int shared = 3 + (n - na - 3);
  m.G(0, shared) = 0.5;
  m.G(na + group_sizes[0], shared) = 1.0;
  m.G.block(n - 3, shared + 1, 3, 3) = Matrix::Identity(3, 3);
  m.Qc = test::RandomPsd(m_noises, m_noises, seed + 3);
  // Diagonal Qc except the hub's three noises (correlated): keeps the source groups apart.
  Matrix qc = Matrix(m.Qc.diagonal().asDiagonal());
  qc.topLeftCorner(3, 3) = m.Qc.topLeftCorner(3, 3);
  m.Qc = qc;
  return m;
}

TEST(Discretization, StructuredAgreesWithDenseVanLoan) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const auto m = NavigationLike(40 + 10 * seed, {3, 3, 2, 1, 1, 3, 4, 6, 1, 2, 3, 1});
    for (double dt : {0.01, 0.5, 5.0, 20.0}) {
      // At dt = 20 both sides take 6 doublings; their rounding grows with it.
      const double tol = dt > 10 ? 1e-12 : 1e-13;
      DiscretizationOptions s;
      s.method = Method::kStructured;
      const auto a = Discretize(m.F, m.G, m.Qc, dt, s);
      const auto b = Discretize(m.F, m.G, m.Qc, dt);
      ASSERT_EQ(a.status, Status::kSuccess);
      EXPECT_EQ(a.method, Method::kStructured);
      EXPECT_EQ(a.blocks, 2);           // the navigation-like component and the extra one
      EXPECT_GT(a.exponentials, 4);     // hub + several bins + the extra component
      EXPECT_LT(RelErr(a.Phi, b.Phi), tol) << seed << " " << dt;
      EXPECT_LT(RelErr(a.Qd, b.Qd), tol) << seed << " " << dt;
      EXPECT_TRUE(IsSymmetric(a.Qd));
      // Zero where the blocks are independent (exactly, not to rounding).
      const Eigen::Index n = m.F.rows();
      EXPECT_EQ(a.Phi.bottomLeftCorner(3, n - 3).cwiseAbs().maxCoeff(), 0.0);
      EXPECT_EQ(a.Qd.bottomLeftCorner(3, n - 3).cwiseAbs().maxCoeff(), 0.0);
    }
  }
}

TEST(Discretization, StructuredDecouplesBlockDiagonalAndAutoChooses) {
  // Five independent random blocks, permuted so they interleave in the state order.
  const int nb = 5, bs = 4, n = nb * bs;
  Matrix F0 = Matrix::Zero(n, n), W0 = Matrix::Zero(n, n);
  for (int b = 0; b < nb; ++b) {
    F0.block(b * bs, b * bs, bs, bs) = test::RandomStableContinuous(bs, 60 + b);
    W0.block(b * bs, b * bs, bs, bs) = test::RandomPsd(bs, bs, 70 + b);
  }
  Eigen::PermutationMatrix<Eigen::Dynamic> perm(n);
  for (int i = 0; i < n; ++i) perm.indices()[i] = (i * 7) % n;  // 7 coprime with 20
  const Matrix F = perm * F0 * perm.transpose(), W = perm * W0 * perm.transpose();
  const auto groups = IndependentStateGroups(F, W);
  ASSERT_EQ(groups.size(), static_cast<size_t>(nb));
  for (const auto& g : groups) EXPECT_EQ(g.size(), static_cast<size_t>(bs));
  DiscretizationOptions opt;
  opt.method = Method::kAuto;
  const auto a = Discretize(F, W, 0.3, opt);
  const auto b = Discretize(F, W, 0.3);
  EXPECT_EQ(a.method, Method::kStructured);  // what auto chose, never kAuto
  EXPECT_EQ(a.MethodName(), "structured");
  EXPECT_EQ(a.blocks, nb);
  EXPECT_LT(RelErr(a.Phi, b.Phi), 1e-14);
  EXPECT_LT(RelErr(a.Qd, b.Qd), 1e-14);
  // Small models: auto is plain Van Loan.
  EXPECT_EQ(Discretize(Scalar(-1), Scalar(1), 0.1, opt).method, Method::kVanLoan);
}

TEST(Discretization, StructuredUsesClosedFormsForShapingFilterBlocks) {
  // Independent shaping-filter blocks: random constant, random walk, Gauss-Markov (slow, fast
  // and nearly constant, where expm1 matters), a random ramp and a triple-integrator-like
  // nilpotent 3 x 3 chain. The structured method takes their closed forms (Table 4.5); each
  // block is compared with the table's formula written out here and the whole with Van Loan.
  const double dt = 0.7, q = 2.5, beta1 = 0.3, beta2 = 40.0, beta3 = 1e-13;
  const int n = 2 + 3 + 2 + 3;
  Matrix F = Matrix::Zero(n, n), W = Matrix::Zero(n, n);
  // 0: random constant (F = W = 0), 1: random walk (W = q)
  W(1, 1) = q;
  // 2..4: Gauss-Markov, W = 2 sigma^2 beta with sigma^2 = 1.7
  const double s2 = 1.7;
  const double betas[3] = {beta1, beta2, beta3};
  for (int k = 0; k < 3; ++k) {
    F(2 + k, 2 + k) = -betas[k];
    W(2 + k, 2 + k) = 2.0 * s2 * betas[k];
  }
  // 5, 6: random ramp x' = y, y' = w
  F(5, 6) = 1.0;
  W(6, 6) = q;
  // 7..9: triple integrator chain, noise on the last state
  F(7, 8) = 1.0;
  F(8, 9) = 1.0;
  W(9, 9) = q;
  DiscretizationOptions structured;
  structured.method = Method::kStructured;
  const auto r = Discretize(F, W, dt, structured);
  ASSERT_EQ(r.status, Status::kSuccess);
  const auto vl = Discretize(F, W, dt);
  EXPECT_LT(RelErr(r.Phi, vl.Phi), 1e-14);
  EXPECT_LT(RelErr(r.Qd, vl.Qd), 1e-14);
  // Table 4.5, written out.
  EXPECT_EQ(r.Phi(0, 0), 1.0);
  EXPECT_EQ(r.Qd(0, 0), 0.0);
  EXPECT_EQ(r.Phi(1, 1), 1.0);
  EXPECT_NEAR(r.Qd(1, 1), q * dt, 1e-15 * q * dt);
  for (int k = 0; k < 3; ++k) {
    const double e = std::exp(-betas[k] * dt);
    EXPECT_NEAR(r.Phi(2 + k, 2 + k), e, 1e-16);
    // s2 (1 - e^{-2 beta dt}); for beta3 the printed form loses digits, -expm1 does not.
    const double qd = -s2 * std::expm1(-2.0 * betas[k] * dt);
    EXPECT_NEAR(r.Qd(2 + k, 2 + k), qd, 4e-16 * qd) << k;
  }
  EXPECT_EQ(r.Phi(5, 6), dt);
  EXPECT_NEAR(r.Qd(5, 5), q * dt * dt * dt / 3.0, 1e-15);
  EXPECT_NEAR(r.Qd(5, 6), q * dt * dt / 2.0, 1e-15);
  EXPECT_NEAR(r.Qd(6, 6), q * dt, 1e-15);
  EXPECT_NEAR(r.Phi(7, 9), dt * dt / 2.0, 1e-16);  // F^2 != 0: this one is not closed-form
  EXPECT_NEAR(r.Qd(7, 7), q * std::pow(dt, 5) / 20.0, 1e-14);
  EXPECT_EQ(r.Qd(0, 5), 0.0);  // independent blocks stay uncoupled
}

TEST(Discretization, StructuredHandlesLongStepsAndOneFullComponent) {
  // A dense random component has no triangular split: dense Van Loan inside, same result.
  const Matrix F = test::RandomStableContinuous(12, 81);
  const Matrix W = test::RandomPsd(12, 12, 82);
  DiscretizationOptions s;
  s.method = Method::kStructured;
  const auto a = Discretize(F, W, 50.0, s);
  const auto b = Discretize(F, W, 50.0);
  EXPECT_EQ(a.exponentials, 1);
  EXPECT_GT(a.squarings, 0);
  EXPECT_LT(RelErr(a.Phi, b.Phi), 1e-13);
  EXPECT_LT(RelErr(a.Qd, b.Qd), 1e-13);
}

// ---------------------------------------------------------------------------------------------
// Measurement noise (eqs. 4.136-4.138).

TEST(Discretization, MeasurementNoiseOfIntegrateAndHoldSensor) {
  // Independent check through Van Loan: the integral u = int_0^dt v dt of white noise with
  // spectral density R is the state of du/dt = v (F = 0, G = I, Qc = R), whose Qd is the
  // covariance of u: R dt. The average u / dt then has covariance R / dt.
  Matrix R(2, 2);
  R << 0.04, 0.01, 0.01, 0.09;
  const double dt = 0.25;
  const auto integrator = Discretize(Matrix::Zero(2, 2), R, dt);
  EXPECT_LT(RelErr(DiscretizeMeasurementNoise(R, dt, MeasurementSampling::kIntegrate),
                   integrator.Qd), 1e-15);
  EXPECT_LT(RelErr(DiscretizeMeasurementNoise(R, dt), integrator.Qd / (dt * dt)), 1e-15);
  // Time-varying R(t) = R0 + R1 t^2: R-bar = R0 + R1 (t1^3 - t0^3) / (3 dt) (eq. 4.138).
  const Matrix R1 = 0.5 * R;
  const double t0 = 2.0, t1 = 2.0 + dt;
  const Matrix rk = DiscretizeMeasurementNoise(
      [&](double t) { return Matrix(R + R1 * t * t); }, t0, t1);
  const Matrix rbar = R + R1 * (std::pow(t1, 3) - std::pow(t0, 3)) / (3 * dt);
  EXPECT_LT(RelErr(rk, rbar / dt), 1e-15);
  EXPECT_THROW(DiscretizeMeasurementNoise(R, 0.0), std::invalid_argument);
  EXPECT_THROW(DiscretizeMeasurementNoise(Matrix::Zero(2, 3), 1.0), std::invalid_argument);
  EXPECT_THROW(DiscretizeMeasurementNoise([](double) { return Matrix(2, 3); }, 0, 1),
               std::invalid_argument);
  EXPECT_THROW(DiscretizeMeasurementNoise([](double) { return Matrix(2, 2); }, 1, 0),
               std::invalid_argument);

  LinearModel model;
  model.F = Matrix::Zero(2, 2);
  model.H = Matrix::Identity(2, 2);
  model.R = R;
  const auto dm = DiscretizeMeasurement(model, dt);
  EXPECT_EQ(dm.H, model.H);
  EXPECT_LT(RelErr(dm.R, R / dt), 1e-15);
}

}  // namespace
}  // namespace covprop
