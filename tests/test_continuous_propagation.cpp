// Tests of continuous propagation: exact Van Loan steps against closed forms (random walk
// P = P0 + q t, first-order Gauss-Markov, seed Example 4.13), the mean (eqs. 4.97, 4.103), the
// adaptive Dormand-Prince integrator against the same closed forms, against the exact
// piecewise-constant solution (with breakpoints) and against a fine fixed-step classical RK4
// reference for a smoothly time-varying F(t).

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>
#include <unsupported/Eigen/MatrixFunctions>

#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/solvers/continuous_propagation.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

Matrix Scalar(double x) { return Matrix::Constant(1, 1, x); }
double RelErr(const Matrix& x, const Matrix& ref) { return (x - ref).norm() / ref.norm(); }

TimeVaryingModel Constant(const Matrix& F, const Matrix& W) {
  return [F, W](double, Matrix* f, Matrix* w) {
    *f = F;
    *w = W;
  };
}

TEST(ContinuousPropagation, RandomWalkGrowsLinearly) {
  const double q = 0.3, p0 = 2.0, T = 7.5;
  const Vector mean0 = Vector::Constant(1, 1.25);
  const auto exact = PropagateTimeInvariant(Scalar(0), Scalar(1), Scalar(q), Scalar(p0), mean0,
                                            T, 10);
  ASSERT_EQ(exact.status, Status::kSuccess);
  EXPECT_NEAR(exact.P(0, 0), p0 + q * T, 1e-14);
  EXPECT_EQ(exact.mean(0), 1.25);
  const auto adaptive = PropagateAdaptive(Constant(Scalar(0), Scalar(q)), 0, T, Scalar(p0),
                                          mean0);
  ASSERT_EQ(adaptive.status, Status::kSuccess);
  EXPECT_NEAR(adaptive.P(0, 0), p0 + q * T, 1e-13);
  EXPECT_EQ(adaptive.t, T);
}

TEST(ContinuousPropagation, GaussMarkovClosedFormAndMean) {
  // dx = -x/tau + w: P(t) = e^{-2t/tau} P0 + (q tau / 2)(1 - e^{-2t/tau}), mu = e^{-t/tau} mu0.
  const double tau = 3.0, q = 0.8, p0 = 0.1, mu0 = -2.0;
  for (double T : {0.5, 4.0, 30.0}) {
    const double e = std::exp(-T / tau), e2 = e * e;
    const double p = e2 * p0 + q * tau / 2 * (1 - e2);
    const Vector m0 = Vector::Constant(1, mu0);
    const auto exact = PropagateTimeInvariant(Scalar(-1 / tau), Scalar(1), Scalar(q), Scalar(p0),
                                              m0, T, 7);
    EXPECT_NEAR(exact.P(0, 0) / p, 1.0, 1e-14) << T;
    EXPECT_NEAR(exact.mean(0) / (mu0 * e), 1.0, 1e-14) << T;
    AdaptiveOptions tight;
    tight.rel_tol = 1e-12;
    tight.abs_tol = 1e-15;
    const auto ad = PropagateAdaptive(Constant(Scalar(-1 / tau), Scalar(q)), 0, T, Scalar(p0),
                                      m0, tight);
    ASSERT_EQ(ad.status, Status::kSuccess);
    EXPECT_NEAR(ad.P(0, 0) / p, 1.0, 1e-10) << T;
    EXPECT_NEAR(ad.mean(0) / (mu0 * e), 1.0, 1e-10) << T;
  }
}

TEST(ContinuousPropagation, Example413DoubleIntegrator) {
  // F = [[0,1],[0,0]], W = diag(0,1), P0 = 0, t = 1: P = [[1/3,1/2],[1/2,1]] (Example 4.13);
  // mean [m1 + m2 t, m2] (eq. 4.97 with Phi = [[1,t],[0,1]]).
  Matrix F = Matrix::Zero(2, 2);
  F(0, 1) = 1;
  Matrix W = Matrix::Zero(2, 2);
  W(1, 1) = 1;
  Matrix expect(2, 2);
  expect << 1.0 / 3, 0.5, 0.5, 1.0;
  Vector m0(2);
  m0 << 1.0, 2.0;
  const auto exact = PropagateTimeInvariant(F, Matrix::Identity(2, 2), W, Matrix::Zero(2, 2), m0,
                                            1.0, 4);
  EXPECT_LT(RelErr(exact.P, expect), 1e-15);
  EXPECT_NEAR(exact.mean(0), 3.0, 1e-15);
  EXPECT_NEAR(exact.mean(1), 2.0, 1e-15);
  // The solution is a polynomial of degree 3: RK5 is exact for it whatever the step.
  const auto ad = PropagateAdaptive(Constant(F, W), 0, 1, Matrix::Zero(2, 2), m0);
  EXPECT_LT(RelErr(ad.P, expect), 1e-14);
  EXPECT_NEAR(ad.mean(0), 3.0, 1e-14);
  Vector m = m0;
  Matrix phi(2, 2);
  phi << 1, 0.25, 0, 1;
  PropagateMean(phi, &m, 4);  // eq. 4.103
  EXPECT_NEAR(m(0), 3.0, 1e-15);
}

TEST(ContinuousPropagation, PiecewiseConstantAdaptiveMatchesExactWithBreakpoints) {
  const int n = 4;
  const Matrix F0 = test::RandomStableContinuous(n, 5), F1 = test::RandomNormal(n, n, 6);
  const Matrix W = test::RandomPsd(n, n, 7);
  std::vector<double> times;
  for (int k = 0; k <= 20; ++k) times.push_back(0.1 * k + 0.01 * (k % 3));
  auto model = [&](double t, Matrix* f, Matrix* w) {
    // Zero-order hold: the segment that contains t.
    size_t k = 0;
    while (k + 1 < times.size() && times[k + 1] <= t) ++k;
    *f = F0 + 0.5 * std::cos(static_cast<double>(k)) * F1;
    *w = W * (1.0 + 0.1 * static_cast<double>(k % 4));
  };
  const Matrix P0 = test::RandomPsd(n, n, 8);
  const Vector m0 = Vector::LinSpaced(n, 1, 2);
  const auto exact = PropagatePiecewiseConstant(model, times, P0, m0);
  ASSERT_EQ(exact.status, Status::kSuccess);
  EXPECT_EQ(exact.steps, 20);
  AdaptiveOptions opt;
  opt.rel_tol = 1e-11;
  opt.abs_tol = 1e-14;
  opt.breakpoints.assign(times.begin() + 1, times.end() - 1);
  const auto ad = PropagateAdaptive(model, times.front(), times.back(), P0, m0, opt);
  ASSERT_EQ(ad.status, Status::kSuccess) << ad.message;
  EXPECT_LT(RelErr(ad.P, exact.P), 1e-9);
  EXPECT_LT(RelErr(ad.mean, exact.mean), 1e-9);
  EXPECT_EQ(ad.P, ad.P.transpose());
}

TEST(ContinuousPropagation, TimeVaryingAgainstFineStepReference) {
  // F(t) = F0 + sin(3t) F1: no closed form. Reference: classical RK4 with a fixed step 2e-4
  // (global error ~ h^4 ||.|| ~ 1e-15 here), a different scheme from the adaptive DP5(4).
  const int n = 3;
  const Matrix F0 = test::RandomStableContinuous(n, 11), F1 = test::RandomNormal(n, n, 12);
  const Matrix W = test::RandomPsd(n, n, 13);
  auto model = [&](double t, Matrix* f, Matrix* w) {
    *f = F0 + std::sin(3 * t) * F1;
    *w = W * (1 + 0.5 * std::cos(t));
  };
  const Matrix P0 = test::RandomPsd(n, n, 14);
  const Vector m0 = Vector::LinSpaced(n, -1, 1);
  const double T = 2.0, h = 2e-4;
  Matrix P = P0;
  Vector m = m0;
  Matrix f(n, n), w(n, n);
  auto rhs = [&](double t, const Matrix& p, const Vector& mu, Matrix* dp, Vector* dmu) {
    model(t, &f, &w);
    *dp = f * p + p * f.transpose() + w;
    *dmu = f * mu;
  };
  Matrix k1, k2, k3, k4;
  Vector l1, l2, l3, l4;
  const int steps = static_cast<int>(std::lround(T / h));
  for (int k = 0; k < steps; ++k) {
    const double t = k * h;
    rhs(t, P, m, &k1, &l1);
    rhs(t + h / 2, P + h / 2 * k1, m + h / 2 * l1, &k2, &l2);
    rhs(t + h / 2, P + h / 2 * k2, m + h / 2 * l2, &k3, &l3);
    rhs(t + h, P + h * k3, m + h * l3, &k4, &l4);
    P += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    m += h / 6 * (l1 + 2 * l2 + 2 * l3 + l4);
  }
  for (double tol : {1e-6, 1e-10}) {
    AdaptiveOptions opt;
    opt.rel_tol = tol;
    opt.abs_tol = tol * 1e-3;
    const auto ad = PropagateAdaptive(model, 0, T, P0, m0, opt);
    ASSERT_EQ(ad.status, Status::kSuccess);
    // The error control holds the global error near the tolerance (a factor for accumulation).
    EXPECT_LT(RelErr(ad.P, P), 50 * tol) << tol;
    EXPECT_LT(RelErr(ad.mean, m), 50 * tol) << tol;
    EXPECT_GT(ad.steps, 5);
  }
}

TEST(ContinuousPropagation, FailuresAreStatusesAndBadInputThrows) {
  AdaptiveOptions few;
  few.max_steps = 3;
  few.initial_step = 1e-3;
  few.max_step = 1e-3;
  const auto r = PropagateAdaptive(Constant(Scalar(-1), Scalar(1)), 0, 10, Scalar(1), Vector(),
                                   few);
  EXPECT_EQ(r.status, Status::kNotConverged);
  EXPECT_FALSE(r.message.empty());
  const auto blow = PropagateAdaptive(Constant(Scalar(800), Scalar(1)), 0, 10, Scalar(1),
                                      Vector());
  EXPECT_NE(blow.status, Status::kSuccess);
  const auto ov = PropagateTimeInvariant(Scalar(1000), Scalar(1), Scalar(1), Scalar(1), Vector(),
                                         10.0);
  EXPECT_EQ(ov.status, Status::kOverflow);
  RequestCancellation();
  const auto c = PropagateTimeInvariant(Scalar(-1), Scalar(1), Scalar(1), Scalar(1), Vector(),
                                        1.0, 5000);
  ResetCancellation();
  EXPECT_EQ(c.status, Status::kCancelled);

  EXPECT_THROW(PropagateTimeInvariant(Scalar(0), Scalar(1), Scalar(1), Matrix::Zero(2, 2),
                                      Vector(), 1.0),
               std::invalid_argument);
  EXPECT_THROW(PropagateTimeInvariant(Scalar(0), Scalar(1), Scalar(1), Scalar(1), Vector(), 0.0),
               std::invalid_argument);
  EXPECT_THROW(PropagateTimeInvariant(Scalar(0), Scalar(1), Scalar(1), Scalar(1),
                                      Vector::Zero(2), 1.0),
               std::invalid_argument);
  EXPECT_THROW(PropagateAdaptive(Constant(Scalar(0), Scalar(1)), 1, 1, Scalar(1), Vector()),
               std::invalid_argument);
  AdaptiveOptions bad;
  bad.rel_tol = 0;
  EXPECT_THROW(PropagateAdaptive(Constant(Scalar(0), Scalar(1)), 0, 1, Scalar(1), Vector(), bad),
               std::invalid_argument);
  EXPECT_THROW(PropagatePiecewiseConstant(Constant(Scalar(0), Scalar(1)), {0.0, 0.0}, Scalar(1),
                                          Vector()),
               std::invalid_argument);
  Matrix nan = Scalar(std::nan(""));
  EXPECT_THROW(PropagateTimeInvariant(Scalar(0), Scalar(1), Scalar(1), nan, Vector(), 1.0),
               std::invalid_argument);
}

// The Van Loan paths pass the discretization's warnings on, each distinct text once: a Qc
// that is not symmetric warns on every segment of a trajectory.
TEST(ContinuousPropagation, DiscretizationWarningsAreReportedOnce) {
  Matrix F = Matrix::Zero(2, 2);
  F(0, 1) = 1.0;
  Matrix W(2, 2);
  W << 1.0, 0.5, 0.0, 1.0;  // not symmetric
  const Matrix I = Matrix::Identity(2, 2);
  const auto ti = PropagateTimeInvariant(F, I, W, I, Vector(), 1.0, 4);
  ASSERT_EQ(ti.status, Status::kSuccess);
  ASSERT_EQ(ti.warnings.size(), 1u);
  EXPECT_NE(ti.warnings[0].find("not symmetric"), std::string::npos) << ti.warnings[0];
  const auto pc = PropagatePiecewiseConstant(Constant(F, W), {0.0, 0.5, 1.0, 1.5}, I, Vector());
  ASSERT_EQ(pc.status, Status::kSuccess);
  EXPECT_EQ(pc.steps, 3);
  EXPECT_EQ(pc.warnings, ti.warnings);
  const Matrix Ws = 0.5 * (W + W.transpose());
  EXPECT_TRUE(PropagateTimeInvariant(F, I, Ws, I, Vector(), 1.0, 4).warnings.empty());
  EXPECT_TRUE(
      PropagatePiecewiseConstant(Constant(F, Ws), {0.0, 0.5, 1.0}, I, Vector()).warnings.empty());
}

// Each invalid field: IsValid false with a reason naming it, PropagateAdaptive() throws
// InputError "AdaptiveOptions: <reason>".
TEST(ContinuousPropagation, AdaptiveOptionsIsValid) {
  std::string why = "unchanged";
  EXPECT_TRUE(AdaptiveOptions{}.IsValid(&why));
  EXPECT_EQ(why, "unchanged");
  const auto expect_invalid = [](auto change, const std::string& field) {
    AdaptiveOptions o;
    change(o);
    std::string reason;
    EXPECT_FALSE(o.IsValid(&reason)) << field;
    EXPECT_FALSE(o.IsValid(nullptr)) << field;
    EXPECT_EQ(reason.rfind(field, 0), 0u) << reason;
    try {
      (void)PropagateAdaptive(Constant(Scalar(-1), Scalar(1)), 0, 1, Scalar(1), Vector(), o);
      ADD_FAILURE() << "no exception for " << field;
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), "AdaptiveOptions: " + reason);
    }
  };
  expect_invalid([](AdaptiveOptions& o) { o.rel_tol = 0; }, "rel_tol");
  expect_invalid([](AdaptiveOptions& o) { o.abs_tol = -1; }, "abs_tol");
  expect_invalid([](AdaptiveOptions& o) { o.initial_step = NAN; }, "initial_step");
  expect_invalid([](AdaptiveOptions& o) { o.min_step = -1; }, "min_step");
  expect_invalid([](AdaptiveOptions& o) { o.max_step = 0; }, "max_step");
  expect_invalid([](AdaptiveOptions& o) { o.max_steps = 0; }, "max_steps");
  expect_invalid([](AdaptiveOptions& o) { o.breakpoints = {0.5, INFINITY}; }, "breakpoints");
}

}  // namespace
}  // namespace covprop
