// Shaping-filter library against the seed chapter (Tables 4.1, 4.2, 4.5; Examples 4.1-4.4,
// 4.10, 4.12, 4.13; eq. 4.75; Problem 4.4) with the corrections of docs/references.md#corrections,
// and against independent computations: numerical Fourier integrals, covprop's Lyapunov
// solver, Van Loan discretization, the state-space transfer function, Yule–Walker.

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <variant>

#include "covprop/core/error.hpp"
#include "covprop/models/shaping_filters.hpp"
#include "covprop/solvers/discretization.hpp"
#include "covprop/solvers/lyapunov.hpp"

namespace covprop {
namespace {

constexpr double kPi = 3.141592653589793238462643383279502884;

/// Composite 5-point Gauss–Legendre on [a, b].
double Integrate(const std::function<double(double)>& f, double a, double b, int pieces) {
  const double x[5] = {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831,
                       0.9061798459386640};
  const double w[5] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889,
                       0.4786286704993665, 0.2369268850561891};
  const double h = (b - a) / pieces;
  double sum = 0;
  for (int p = 0; p < pieces; ++p)
    for (int i = 0; i < 5; ++i) sum += 0.5 * h * w[i] * f(a + (p + 0.5) * h + 0.5 * h * x[i]);
  return sum;
}

/// int_{-inf}^{inf} f over omega for an even f, mapped to theta in (0, pi/2) by
/// omega = s tan(theta) (the PSDs decay like 1/omega^2 at least).
double IntegrateEvenOverReals(const std::function<double(double)>& f, double s) {
  return 2.0 * Integrate(
                   [&](double th) {
                     const double c = std::cos(th);
                     return f(s * std::tan(th)) * s / (c * c);
                   },
                   0.0, kPi / 2, 4000);
}

/// Psi(omega) = 2 int_0^inf psi(tau) cos(omega tau) d tau, truncated at t_max (psi decays
/// exponentially).
double FourierOfEven(const std::function<double(double)>& psi, double omega, double t_max) {
  return 2.0 * Integrate([&](double t) { return psi(t) * std::cos(omega * t); }, 0.0, t_max, 8000);
}

double RelDiff(const Matrix& A, const Matrix& B) {
  const double scale = std::max(A.norm(), B.norm());
  return scale > 0 ? (A - B).norm() / scale : 0.0;
}

Matrix Noise(const LinearModel& m) {
  const Matrix W = m.G * m.Qc * m.G.transpose();
  return 0.5 * (W + W.transpose());
}

/// |H (j w I - F)^{-1} G|^2 Qc from the state-space model (seed eq. 4.61).
double TransferPsd(const LinearModel& m, double omega) {
  const Eigen::Index n = m.num_states();
  Eigen::MatrixXcd A = std::complex<double>(0, omega) * Eigen::MatrixXcd::Identity(n, n) -
                       m.F.cast<std::complex<double>>();
  const Eigen::MatrixXcd T =
      m.H.cast<std::complex<double>>() * A.partialPivLu().solve(m.G.cast<std::complex<double>>());
  return (T * m.Qc.cast<std::complex<double>>() * T.adjoint())(0, 0).real();
}

/// Van Loan on the model's own matrices.
DiscretizationSummary VanLoan(const LinearModel& m, double dt) {
  return Discretize(m.F, m.G, m.Qc, dt);
}

SecondOrderGaussMarkov SecondOrder(double omega_n, double zeta, double q, double a, double b) {
  SecondOrderGaussMarkov f;
  f.omega_n = omega_n;
  f.zeta = zeta;
  f.q = q;
  f.a = a;
  f.b = b;
  return f;
}

// --- Model structure -------------------------------------------------------------------------

TEST(ShapingFilterModelTest, NamesAndShapes) {
  const LinearModel m = FirstOrderGaussMarkov{2.0, 5.0}.Model("gyro.b_g.x");
  EXPECT_EQ(m.states.size(), 1);
  EXPECT_EQ(m.states.name(0), "gyro.b_g.x.x");
  ASSERT_EQ(m.noise_names.size(), 1u);
  EXPECT_EQ(m.noise_names[0], "gyro.b_g.x.w");
  ASSERT_EQ(m.output_names.size(), 1u);
  EXPECT_EQ(m.output_names[0], "gyro.b_g.x.y");
  EXPECT_DOUBLE_EQ(m.F(0, 0), -0.2);
  EXPECT_DOUBLE_EQ(m.H(0, 0), 1.0);
  EXPECT_DOUBLE_EQ(m.R(0, 0), 0.0);

  const LinearModel ramp = RandomRamp{0.1, 0.0, 0.0}.Model("r");
  EXPECT_EQ(ramp.states.name(1), "r.rate");
  const LinearModel tri = TripleIntegrator{0.1}.Model("t");
  EXPECT_EQ(tri.states.name(2), "t.accel");

  // Noise-free filters have no noise input.
  const LinearModel c = RandomConstant{1.5}.Model("c");
  EXPECT_EQ(c.num_noises(), 0);
  EXPECT_EQ((Sinusoid{1.0, 2.0}.Model("s").num_noises()), 0);

  // White noise: no state, the output is the noise itself (R = q).
  const LinearModel w = WhiteNoise{0.3}.Model("v");
  EXPECT_EQ(w.num_states(), 0);
  ASSERT_EQ(w.num_outputs(), 1);
  EXPECT_DOUBLE_EQ(w.R(0, 0), 0.3);
  EXPECT_NO_THROW(w.Validate());

  // Stack() composes two filters into one model.
  const LinearModel both = Stack(m, ramp, "env");
  EXPECT_EQ(both.num_states(), 3);
}

// --- Tables 4.1/4.2: Fourier pairs, variance = Lyapunov solution ------------------------------

struct StationaryCase {
  std::string label;
  ShapingFilter filter;
  double decay_time;  // for the truncation of the Fourier integral
  double scale;       // frequency scale of the PSD
};

std::vector<StationaryCase> StationaryCases() {
  return {
      {"gauss_markov", FirstOrderGaussMarkov{1.3, 4.0}, 4.0, 0.25},
      {"second_order_underdamped", SecondOrder(2.0, 0.2, 0.7, 0.0, 1.0), 2.5, 2.0},
      {"second_order_with_zero", SecondOrder(1.5, 0.45, 0.3, 0.8, 1.1), 1.5, 1.5},
      {"second_order_critical", SecondOrder(0.8, 1.0, 1.0, 0.0, 2.0), 1.25, 0.8},
      {"second_order_overdamped", SecondOrder(1.0, 2.5, 1.0, 0.4, 1.0), 5.0, 1.0},
      {"second_order_from_sigma", SecondOrderGaussMarkov::FromSigma(0.6, 3.0, std::sqrt(0.5)), 0.5,
       3.0},
      {"damped_oscillator", SecondOrderGaussMarkov::FromResonator(2.0, 5.0, 0.3), 5.0, 2.0},
      {"dryden_first_order", DrydenFirstOrder{1.5, 533.4, 100.0}, 5.334, 0.19},
      {"dryden_second_order", DrydenSecondOrder{1.2, 533.4, 100.0}, 5.334, 0.19},
  };
}

TEST(ShapingFilterSpectrumTest, PsdIsTheFourierTransformOfTheAutocorrelation) {
  for (const auto& c : StationaryCases()) {
    auto psi = [&](double t) { return Autocorrelation(c.filter, t); };
    for (double w_rel : {0.0, 0.3, 1.0, 2.7}) {
      const double w = w_rel * c.scale;
      const double numeric = FourierOfEven(psi, w, 60.0 * c.decay_time);
      const double closed = PowerSpectralDensity(c.filter, w);
      EXPECT_NEAR(closed, numeric, 1e-9 * std::abs(closed) + 1e-13) << c.label << " w = " << w;
    }
  }
}

TEST(ShapingFilterSpectrumTest, VarianceIsTheIntegralOfThePsd) {
  for (const auto& c : StationaryCases()) {
    const double var = *SteadyVariance(c.filter);
    const double integral =
        IntegrateEvenOverReals([&](double w) { return PowerSpectralDensity(c.filter, w); },
                               c.scale) /
        (2.0 * kPi);
    EXPECT_NEAR(integral, var, 1e-10 * var) << c.label;
    EXPECT_NEAR(Autocorrelation(c.filter, 0.0), var, 1e-14 * var) << c.label;
  }
}

TEST(ShapingFilterSpectrumTest, SteadyCovarianceIsTheLyapunovSolution) {
  for (const auto& c : StationaryCases()) {
    const LinearModel m = ToLinearModel(c.filter, "f");
    Matrix P;
    const LyapunovSummary s = SolveLyapunov(EquationKind::kContinuous, m.F, Noise(m), &P);
    ASSERT_EQ(s.status, Status::kSuccess) << c.label << ": " << s.message;
    const Matrix Pc = *StationaryCovariance(c.filter);
    EXPECT_LT(RelDiff(Pc, P), 1e-13) << c.label;
    EXPECT_NEAR((m.H * P * m.H.transpose())(0, 0), *SteadyVariance(c.filter),
                1e-13 * *SteadyVariance(c.filter))
        << c.label;
    // psi(tau) = H e^{F tau} P H' (the Lyapunov P propagated by Van Loan's Phi).
    const double tau = 0.7 * c.decay_time;
    const Matrix Phi = VanLoan(m, tau).Phi;
    EXPECT_NEAR(Autocorrelation(c.filter, tau), (m.H * Phi * P * m.H.transpose())(0, 0),
                1e-12 * *SteadyVariance(c.filter))
        << c.label;
  }
}

TEST(ShapingFilterSpectrumTest, PsdEqualsTransferFunctionOfTheModel) {
  // Example 4.2 (corrected PSD, docs/references.md#corrections) and every other stationary filter:
  // the closed-form
  // PSD equals |H (jwI - F)^{-1} G|^2 Qc of its own state-space model.
  for (const auto& c : StationaryCases()) {
    const LinearModel m = ToLinearModel(c.filter, "f");
    for (double w_rel : {0.0, 0.5, 1.0, 1.7, 10.0}) {
      const double w = w_rel * c.scale;
      const double closed = PowerSpectralDensity(c.filter, w);
      EXPECT_NEAR(closed, TransferPsd(m, w), 1e-13 * closed) << c.label << " w = " << w;
    }
  }
  // The corrected formula (docs/references.md#corrections) written out: (a^2 w^2 + b^2)/(w^4 + 2
  // w_n^2 (2 zeta^2 - 1) w^2 + w_n^4).
  const double wn = 1.5, z = 0.3, a = 0.8, b = 1.1;
  const SecondOrderGaussMarkov f = SecondOrder(wn, z, 1.0, a, b);
  for (double w : {0.1, 1.4, 4.0}) {
    const double printed =
        (a * a * w * w + b * b) /
        (std::pow(w, 4) + 2 * wn * wn * (2 * z * z - 1) * w * w + std::pow(wn, 4));
    EXPECT_NEAR(f.Psd(w), printed, 1e-14 * printed);
  }
}

TEST(ShapingFilterSpectrumTest, Example42AutocorrelationForm) {
  // psi = sigma^2 / cos(theta) e^{-zeta w_n |t|} cos(sqrt(1 - zeta^2) w_n |t| - theta); for
  // a = 0: tan(theta) = zeta / sqrt(1 - zeta^2).
  const double wn = 2.0, z = 0.2;
  const SecondOrderGaussMarkov f = SecondOrder(wn, z, 0.7, 0.0, 1.0);
  const double var = *f.SteadyVariance();
  EXPECT_NEAR(var, 0.7 / (4 * z * wn * wn * wn), 1e-15);
  const double theta = std::atan(z / std::sqrt(1 - z * z));
  for (double t : {-1.3, 0.0, 0.4, 2.0, 7.5}) {
    const double ref = var / std::cos(theta) * std::exp(-z * wn * std::abs(t)) *
                       std::cos(std::sqrt(1 - z * z) * wn * std::abs(t) - theta);
    EXPECT_NEAR(f.Autocorrelation(t), ref, 1e-14 * var) << t;
  }
}

TEST(ShapingFilterSpectrumTest, Examples41And43ExponentiallyCorrelated) {
  const double sigma = 1.3, alpha = 0.25;
  const FirstOrderGaussMarkov f{sigma, 1.0 / alpha};
  for (double w : {0.0, 0.1, 1.0, 30.0}) {
    const double ref = 2 * sigma * sigma * alpha / (w * w + alpha * alpha);  // eq. 4.66
    EXPECT_NEAR(f.Psd(w), ref, 1e-14 * ref);
  }
  for (double t : {-3.0, 0.0, 2.0})
    EXPECT_DOUBLE_EQ(f.Autocorrelation(t), sigma * sigma * std::exp(-alpha * std::abs(t)));
  // Example 4.3: x' = -alpha x + sqrt(2 alpha) sigma w with unit white w.
  const LinearModel m = f.Model("gm");
  EXPECT_DOUBLE_EQ(m.F(0, 0), -alpha);
  EXPECT_NEAR(Noise(m)(0, 0), 2 * alpha * sigma * sigma, 1e-15);
}

TEST(ShapingFilterSpectrumTest, Table41NoiseFreeAndWhite) {
  // Random constant: psi = sigma^2; the ensemble covariance is invariant (F P + P F' = 0).
  const RandomConstant c{1.5};
  EXPECT_DOUBLE_EQ(c.Autocorrelation(17.0), 2.25);
  EXPECT_EQ(c.Psd(0.0), std::numeric_limits<double>::infinity());
  EXPECT_EQ(c.Psd(1.0), 0.0);
  // Sinusoid: psi = sigma^2 cos(w0 tau) = H e^{F tau} P H' with the stationary P.
  const Sinusoid s{0.8, 3.0};
  const LinearModel ms = s.Model("s");
  const Matrix P = *s.StationaryCovariance();
  EXPECT_LT((ms.F * P + P * ms.F.transpose()).norm(), 1e-15 * ms.F.norm() * P.norm());
  for (double t : {0.3, 1.1, -2.0}) {
    const Matrix Phi = VanLoan(ms, std::abs(t)).Phi;
    EXPECT_NEAR(s.Autocorrelation(t), (ms.H * Phi * P * ms.H.transpose())(0, 0), 1e-13);
    EXPECT_NEAR(s.Autocorrelation(t), 0.64 * std::cos(3.0 * t), 1e-15);
  }
  EXPECT_DOUBLE_EQ(s.Autocorrelation(0.0), 0.64);
  EXPECT_EQ(s.Psd(3.0), std::numeric_limits<double>::infinity());
  EXPECT_EQ(s.Psd(-3.0), std::numeric_limits<double>::infinity());
  EXPECT_EQ(s.Psd(2.0), 0.0);
  // White noise: psi = q delta, Psi = q, no finite variance.
  const WhiteNoise w{0.4};
  EXPECT_DOUBLE_EQ(w.Psd(12.0), 0.4);
  EXPECT_EQ(w.Autocorrelation(0.5), 0.0);
  EXPECT_FALSE(w.SteadyVariance().has_value());
}

TEST(ShapingFilterSpectrumTest, NonstationaryFiltersHaveNoSpectrum) {
  for (const ShapingFilter& f :
       {ShapingFilter{RandomWalk{1.0}}, ShapingFilter{RandomRamp{1.0}},
        ShapingFilter{TripleIntegrator{1.0}}, ShapingFilter{SecondOrder(1.0, 0.0, 1.0, 0, 1)}}) {
    EXPECT_FALSE(IsStationary(f)) << TypeName(f);
    EXPECT_FALSE(SteadyVariance(f).has_value()) << TypeName(f);
    EXPECT_FALSE(StationaryCovariance(f).has_value()) << TypeName(f);
    EXPECT_THROW(Autocorrelation(f, 1.0), InputError) << TypeName(f);
  }
  EXPECT_THROW(PowerSpectralDensity(RandomWalk{1.0}, 1.0), InputError);
  EXPECT_TRUE(IsStationary(FirstOrderGaussMarkov{1, 1}));
  EXPECT_TRUE(IsStationary(RandomConstant{1}));
  // Random walk: E[x(t1) x(t2)] = sigma0^2 + q min(t1, t2): variance after t is q t.
  const RandomWalk rw{0.3, 0.5};
  EXPECT_DOUBLE_EQ(rw.InitialCovariance()(0, 0), 0.25);
}

// --- Exact discretization against Van Loan ---------------------------------------------------

TEST(ShapingFilterDiscreteTest, ClosedFormsMatchVanLoan) {
  std::vector<std::pair<std::string, ShapingFilter>> cases = {
      {"random_constant", RandomConstant{1.5}},
      {"random_walk", RandomWalk{0.3}},
      {"random_ramp", RandomRamp{0.7}},
      {"triple_integrator", TripleIntegrator{0.2}},
      {"gauss_markov", FirstOrderGaussMarkov{1.3, 4.0}},
      {"sinusoid", Sinusoid{0.8, 3.0}},
      {"dryden_first_order", DrydenFirstOrder{1.5, 533.4, 100.0}},
      {"dryden_second_order", DrydenSecondOrder{1.2, 533.4, 100.0}},
      {"second_order_undamped", SecondOrder(2.0, 0.0, 0.5, 0.0, 1.0)},
      {"second_order_light", SecondOrder(2.0, 0.02, 0.5, 0.3, 1.0)},
      {"second_order_under", SecondOrder(1.5, 0.45, 0.3, 0.8, 1.1)},
      {"second_order_near_critical", SecondOrder(0.8, 1.0 - 1e-9, 1.0, 0.0, 2.0)},
      {"second_order_critical", SecondOrder(0.8, 1.0, 1.0, 0.5, 2.0)},
      {"second_order_over", SecondOrder(1.0, 2.5, 1.0, 0.4, 1.0)},
      {"second_order_stiff", SecondOrder(30.0, 0.7, 2.0, 0.0, 1.0)},
  };
  for (const auto& [label, f] : cases) {
    const LinearModel m = ToLinearModel(f, "f");
    for (double dt : {1e-3, 0.01, 0.37, 1.0, 5.0}) {
      const DiscreteModel d = *ExactDiscretization(f, dt);
      const DiscretizationSummary v = VanLoan(m, dt);
      ASSERT_EQ(v.status, Status::kSuccess);
      // The exponential's relative condition grows like ||F dt|| (stiff case: up to 4500),
      // so the tolerance on Phi does too; Qd is better conditioned.
      const double cond = std::max(1.0, m.F.cwiseAbs().colwise().sum().maxCoeff() * dt);
      EXPECT_LT(RelDiff(d.Phi, v.Phi), 2e-14 * cond) << label << " dt = " << dt;
      EXPECT_LT(RelDiff(d.Qd, v.Qd), 5e-14) << label << " dt = " << dt;
      EXPECT_TRUE(d.Qd.isApprox(d.Qd.transpose(), 0.0) || (d.Qd - d.Qd.transpose()).norm() == 0)
          << label;
    }
  }
}

TEST(ShapingFilterDiscreteTest, SecondOrderSemigroupProperty) {
  // Phi(t1 + t2) = Phi(t1) Phi(t2) and Qd(t1 + t2) = Qd(t1) + Phi(t1) Qd(t2) Phi(t1)'
  // (splits that are not powers of two, so the internal doubling is checked too).
  for (const SecondOrderGaussMarkov& f :
       {SecondOrder(2.0, 0.0, 0.5, 0.0, 1.0), SecondOrder(1.5, 0.45, 0.3, 0.8, 1.1),
        SecondOrder(0.8, 1.0, 1.0, 0.5, 2.0), SecondOrder(1.0, 2.5, 1.0, 0.4, 1.0),
        SecondOrder(30.0, 0.7, 2.0, 0.0, 1.0)}) {
    const double t1 = 0.137, t2 = 0.911;
    const DiscreteModel a = f.Discrete(t1), b = f.Discrete(t2), ab = f.Discrete(t1 + t2);
    EXPECT_LT(RelDiff(ab.Phi, a.Phi * b.Phi), 1e-13) << f.omega_n << " " << f.zeta;
    const Matrix Q = a.Qd + a.Phi * b.Qd * a.Phi.transpose();
    EXPECT_LT(RelDiff(ab.Qd, Q), 1e-13) << f.omega_n << " " << f.zeta;
  }
}

TEST(ShapingFilterDiscreteTest, Table45Rows) {
  const double dt = 0.37, q = 0.3, tau = 5.0;
  // Row 1: random walk.
  const DiscreteModel rw = RandomWalk{q}.Discrete(dt);
  EXPECT_DOUBLE_EQ(rw.Phi(0, 0), 1.0);
  EXPECT_DOUBLE_EQ(rw.Qd(0, 0), q * dt);
  // Row 2: F = -1/tau, Q_t = q: Q_k = q tau (1 - e^{-2 dt/tau}) / 2 (also Example 4.12).
  const double sigma = std::sqrt(q * tau / 2.0);
  const DiscreteModel gm = FirstOrderGaussMarkov{sigma, tau}.Discrete(dt);
  EXPECT_NEAR(gm.Phi(0, 0), std::exp(-dt / tau), 1e-16);
  EXPECT_NEAR(gm.Qd(0, 0), q * tau * (1 - std::exp(-2 * dt / tau)) / 2, 1e-15);
  // Row 3 with the correction of docs/references.md#corrections: q [[dt^3/3, dt^2/2], [dt^2/2,
  // dt]].
  const DiscreteModel r = RandomRamp{q}.Discrete(dt);
  EXPECT_NEAR(r.Qd(0, 0), q * dt * dt * dt / 3, 1e-17);
  EXPECT_NEAR(r.Qd(0, 1), q * dt * dt / 2, 1e-17);
  EXPECT_NEAR(r.Qd(1, 0), q * dt * dt / 2, 1e-17);
  EXPECT_NEAR(r.Qd(1, 1), q * dt, 1e-17);
  EXPECT_DOUBLE_EQ(r.Phi(0, 1), dt);
  // Row 4: triple integrator.
  const DiscreteModel t = TripleIntegrator{q}.Discrete(dt);
  Matrix Qref(3, 3);
  Qref << std::pow(dt, 5) / 20, std::pow(dt, 4) / 8, std::pow(dt, 3) / 6,  //
      std::pow(dt, 4) / 8, std::pow(dt, 3) / 3, dt * dt / 2,               //
      std::pow(dt, 3) / 6, dt * dt / 2, dt;
  EXPECT_LT(RelDiff(t.Qd, q * Qref), 1e-15);
  EXPECT_DOUBLE_EQ(t.Phi(0, 2), dt * dt / 2);
}

TEST(ShapingFilterDiscreteTest, Example44ExponentiallyCorrelatedSequence) {
  // x_k = e^{-alpha} x_{k-1} + sigma sqrt(1 - e^{-2 alpha}) w_{k-1}, alpha = dt / tau.
  const double sigma = 2.0, tau = 3.0, dt = 0.6, alpha = dt / tau;
  const DiscreteModel d = FirstOrderGaussMarkov{sigma, tau}.Discrete(dt);
  EXPECT_NEAR(d.Phi(0, 0), std::exp(-alpha), 1e-16);
  const double g = sigma * std::sqrt(1 - std::exp(-2 * alpha));
  EXPECT_NEAR(d.Qd(0, 0), g * g, 1e-15);
  // The sequence keeps variance sigma^2 (eq. 4.73) and has psi(k) = sigma^2 e^{-alpha k}.
  EXPECT_NEAR(d.Phi(0, 0) * d.Phi(0, 0) * sigma * sigma + d.Qd(0, 0), sigma * sigma, 1e-15);
  double psi = sigma * sigma;
  for (int k = 1; k <= 5; ++k) {
    psi *= d.Phi(0, 0);
    EXPECT_NEAR(psi, sigma * sigma * std::exp(-alpha * k), 1e-14);
  }
}

TEST(ShapingFilterDiscreteTest, Example410HarmonicResonator) {
  // The printed closed form (correct as printed, docs/references.md#correct-as-printed-checked),
  // omega = 2, tau = 5, q = 0.3, dt = 0.37.
  const double w = 2.0, tau = 5.0, q = 0.3, dt = 0.37;
  const double S = std::sin(w * dt), C = std::cos(w * dt), e2 = std::exp(-2 * dt / tau);
  Matrix Phi(2, 2);
  Phi << (S + C * w * tau) / (w * tau), S / w, -S * (1 + w * w * tau * tau) / (w * tau * tau),
      (-S + C * w * tau) / (w * tau);
  Phi *= std::exp(-dt / tau);
  const double q11 = q * tau * (w * w * tau * tau * (1 - e2) - 2 * S * e2 * (S + w * tau * C)) /
                     (4 * w * w * (1 + w * w * tau * tau));
  const double q12 = q * e2 * S * S / (2 * w * w);
  const double q22 =
      q * (w * w * tau * tau * (1 - e2) - 2 * S * e2 * (S - w * tau * C)) / (4 * w * w * tau);
  Matrix Qk(2, 2);
  Qk << q11, q12, q12, q22;

  const SecondOrderGaussMarkov f = SecondOrderGaussMarkov::FromResonator(w, tau, q);
  const DiscreteModel d = f.Discrete(dt);
  EXPECT_LT(RelDiff(d.Phi, Phi), 1e-15);
  EXPECT_LT(RelDiff(d.Qd, Qk), 1e-14);
  // Same model as Examples 4.9/4.10: F = [[0, 1], [-(w^2 + 1/tau^2), -2/tau]], Q = diag(0, q).
  const LinearModel m = f.Model("res");
  EXPECT_NEAR(m.F(1, 0), -(w * w + 1 / (tau * tau)), 1e-15);
  EXPECT_NEAR(m.F(1, 1), -2 / tau, 1e-16);
  Matrix W(2, 2);
  W << 0, 0, 0, q;
  EXPECT_LT((Noise(m) - W).norm(), 1e-16);
  // Example 4.9 steady state: q tau / (4 (w^2 + 1/tau^2)) diag(1, w^2 + 1/tau^2).
  const double w2 = w * w + 1 / (tau * tau);
  const Matrix P = *f.StationaryCovariance();
  EXPECT_NEAR(P(0, 0), q * tau / (4 * w2), 1e-15);
  EXPECT_NEAR(P(1, 1), q * tau / 4, 1e-15);
  EXPECT_NEAR(P(0, 1), 0.0, 1e-16);
}

TEST(ShapingFilterDiscreteTest, Example412And413) {
  // Example 4.12: Q_k = (tau/2)(1 - e^{-2 dt/tau}) Q_t for x' = -x/tau + w, w ~ N(0, Q_t).
  const double tau = 2.5, Qt = 0.8, dt = 0.1;
  const FirstOrderGaussMarkov f{std::sqrt(Qt * tau / 2), tau};
  EXPECT_NEAR(f.Qc(), Qt, 1e-15);
  EXPECT_NEAR(f.Discrete(dt).Qd(0, 0), tau / 2 * (1 - std::exp(-2 * dt / tau)) * Qt, 1e-16);
  // Example 4.13: F = [[0, 1], [0, 0]], G Q G' = diag(0, 1), dt = 1.
  const DiscreteModel d = RandomRamp{1.0}.Discrete(1.0);
  Matrix Phi(2, 2), Qk(2, 2);
  Phi << 1, 1, 0, 1;
  Qk << 1.0 / 3, 0.5, 0.5, 1;
  EXPECT_LT((d.Phi - Phi).norm(), 1e-16);
  EXPECT_LT((d.Qd - Qk).norm(), 1e-16);
}

// --- AR(n), eq. 4.75 -------------------------------------------------------------------------

TEST(AutoRegressiveTest, CompanionFormAndYuleWalker) {
  const double p1 = 0.75, p2 = -0.5, sw = 0.9;
  const AutoRegressive ar{{p1, p2}, sw};
  ASSERT_TRUE(ar.IsStationary());
  const DiscreteModel d = ar.Discrete();
  Matrix Phi(2, 2);
  Phi << p1, p2, 1, 0;
  EXPECT_EQ(d.Phi, Phi);
  EXPECT_DOUBLE_EQ(d.Qd(0, 0), sw * sw);
  EXPECT_EQ(d.Qd(1, 1), 0.0);
  // Closed-form AR(2) variance: sw^2 (1 - p2) / ((1 + p2)((1 - p2)^2 - p1^2)).
  const double var = sw * sw * (1 - p2) / ((1 + p2) * ((1 - p2) * (1 - p2) - p1 * p1));
  EXPECT_NEAR(*ar.SteadyVariance(), var, 1e-14 * var);
  // Stein equation residual.
  const Matrix P = *ar.StationaryCovariance();
  EXPECT_LT((d.Phi * P * d.Phi.transpose() + d.Qd - P).norm(), 1e-14 * P.norm());
  // Yule–Walker: psi(1) = p1 psi(0) / (1 - p2), psi(k) = p1 psi(k-1) + p2 psi(k-2).
  std::vector<double> psi = {var, p1 * var / (1 - p2)};
  for (int k = 2; k <= 12; ++k) psi.push_back(p1 * psi[k - 1] + p2 * psi[k - 2]);
  for (int k = 0; k <= 12; ++k) {
    EXPECT_NEAR(ar.Autocorrelation(k), psi[k], 1e-13 * var) << k;
    EXPECT_NEAR(ar.Autocorrelation(-k), psi[k], 1e-13 * var) << k;
    EXPECT_NEAR(Autocorrelation(ShapingFilter{ar}, double(k)), psi[k], 1e-13 * var);
  }
  // The discrete PSD: psi(k) = (1/2pi) int_{-pi}^{pi} Psi(w) e^{jwk} dw.
  for (int k = 0; k <= 4; ++k) {
    const double integral =
        Integrate([&](double w) { return ar.Psd(w) * std::cos(w * k); }, -kPi, kPi, 400) /
        (2 * kPi);
    EXPECT_NEAR(integral, psi[k], 1e-12 * var) << k;
  }
}

TEST(AutoRegressiveTest, HigherOrderAndNonstationary) {
  const AutoRegressive ar3{{0.5, 0.2, -0.3}, 1.0};
  ASSERT_TRUE(ar3.IsStationary());
  const Matrix P = *ar3.StationaryCovariance();
  // The companion state is [y_k, y_{k-1}, y_{k-2}]: P is Toeplitz in psi.
  EXPECT_NEAR(P(0, 1), ar3.Autocorrelation(1), 1e-14);
  EXPECT_NEAR(P(0, 2), ar3.Autocorrelation(2), 1e-14);
  EXPECT_NEAR(P(1, 1), P(0, 0), 1e-14);
  // psi(k) = sum_i phi_i psi(k - i) for k >= 1.
  for (int k = 3; k < 8; ++k)
    EXPECT_NEAR(ar3.Autocorrelation(k),
                0.5 * ar3.Autocorrelation(k - 1) + 0.2 * ar3.Autocorrelation(k - 2) -
                    0.3 * ar3.Autocorrelation(k - 3),
                1e-14);
  const AutoRegressive unit_root{{1.0}, 1.0};
  EXPECT_FALSE(unit_root.IsStationary());
  EXPECT_FALSE(unit_root.StationaryCovariance().has_value());
  EXPECT_THROW(unit_root.Autocorrelation(1), InputError);
  EXPECT_THROW(unit_root.Psd(0.1), InputError);
  // Roots 1 and -0.5 (computed within rounding of 1): not stationary either.
  const AutoRegressive near_unit{{0.5, 0.5}, 1.0};
  EXPECT_FALSE(near_unit.IsStationary());
  EXPECT_FALSE(near_unit.StationaryCovariance().has_value());
  EXPECT_FALSE(IsStationary(ShapingFilter{near_unit}));
  EXPECT_THROW(Autocorrelation(ShapingFilter{ar3}, 0.5), std::invalid_argument);
  EXPECT_THROW(ToLinearModel(ShapingFilter{ar3}, "ar"), std::invalid_argument);
  EXPECT_TRUE(IsDiscreteTime(ShapingFilter{ar3}));
  EXPECT_FALSE(IsDiscreteTime(ShapingFilter{RandomWalk{1.0}}));
}

// --- Dryden, Problem 4.4 ---------------------------------------------------------------------

TEST(DrydenTest, Normalizations) {
  const double sigma = 1.5, L = 533.4, V = 100.0, s = V / L;
  const DrydenFirstOrder d1{sigma, L, V};
  const DrydenSecondOrder d2{sigma, L, V};
  // Seed convention: (1/2pi) int Psi = sigma^2; one-sided MIL form: int_0^inf = sigma^2.
  for (auto psd : {std::function<double(double)>([&](double w) { return d1.Psd(w); }),
                   std::function<double(double)>([&](double w) { return d2.Psd(w); })})
    EXPECT_NEAR(IntegrateEvenOverReals(psd, s) / (2 * kPi), sigma * sigma, 1e-11);
  for (auto psd : {std::function<double(double)>([&](double w) { return d1.OneSidedPsd(w); }),
                   std::function<double(double)>([&](double w) { return d2.OneSidedPsd(w); })})
    EXPECT_NEAR(0.5 * IntegrateEvenOverReals(psd, s), sigma * sigma, 1e-11);
  // Problem 4.4 as printed is the one-sided form.
  for (double w : {0.0, 0.05, 1.0}) {
    const double printed = sigma * sigma * (2 * L / (kPi * V)) / (1 + std::pow(L * w / V, 2));
    EXPECT_NEAR(d1.OneSidedPsd(w), printed, 1e-15 * printed);
    // corrected second-order form (docs/references.md#corrections).
    const double x = L * w / V;
    const double printed2 =
        sigma * sigma * (L / (kPi * V)) * (1 + 3 * x * x) / std::pow(1 + x * x, 2);
    EXPECT_NEAR(d2.OneSidedPsd(w), printed2, 1e-15 * printed2);
  }
  // First-order Dryden = Gauss–Markov with tau = L/V.
  EXPECT_DOUBLE_EQ(d1.AsGaussMarkov().tau, L / V);
  EXPECT_DOUBLE_EQ(*d2.SteadyVariance(), sigma * sigma);
  // Second order: the closed-form psi against the state-space path of its realization.
  const SecondOrderGaussMarkov so = d2.AsSecondOrder();
  EXPECT_NEAR(*so.SteadyVariance(), sigma * sigma, 1e-14);
  for (double t : {0.0, 1.0, 5.0, 12.0, 40.0})
    EXPECT_NEAR(d2.Autocorrelation(t), so.Autocorrelation(t), 1e-14) << t;
}

// --- Validation and the generic factory ------------------------------------------------------

TEST(ShapingFilterValidationTest, EveryInvalidParameterIsNamed) {
  struct Bad {
    ShapingFilter filter;
    std::string key;
  };
  const double nan = std::nan("");
  const std::vector<Bad> bad = {
      {WhiteNoise{-1.0}, "q"},
      {RandomConstant{0.0}, "sigma"},
      {RandomWalk{0.0}, "q"},
      {RandomWalk{1.0, -1.0}, "sigma0"},
      {RandomRamp{-1.0}, "q"},
      {RandomRamp{0.0, 0.0, 0.0}, "all 0"},
      {RandomRamp{1.0, 0.0, nan}, "sigma_rate0"},
      {TripleIntegrator{0.0}, "q"},
      {TripleIntegrator{1.0, 0.0, 0.0, -2.0}, "sigma_accel0"},
      {FirstOrderGaussMarkov{-1.0, 1.0}, "sigma"},
      {FirstOrderGaussMarkov{1.0, 0.0}, "tau"},
      {FirstOrderGaussMarkov{1.0, std::numeric_limits<double>::infinity()}, "tau"},
      {SecondOrder(0.0, 0.5, 1.0, 0, 1), "omega_n"},
      {SecondOrder(1.0, -0.1, 1.0, 0, 1), "zeta"},
      {SecondOrder(1.0, 0.5, 0.0, 0, 1), "q"},
      {SecondOrder(1.0, 0.5, 1.0, 0, 0), "a and b"},
      {SecondOrder(1.0, 0.5, 1.0, nan, 1), "a and b"},
      {Sinusoid{1.0, 0.0}, "omega0"},
      {Sinusoid{0.0, 1.0}, "sigma"},
      {AutoRegressive{{}, 1.0}, "coefficients"},
      {AutoRegressive{{0.5, nan}, 1.0}, "coefficient 2"},
      {AutoRegressive{{0.5}, 0.0}, "sigma_w"},
      {DrydenFirstOrder{1.0, 0.0, 100.0}, "length_scale"},
      {DrydenFirstOrder{1.0, 10.0, -1.0}, "airspeed"},
      {DrydenSecondOrder{0.0, 10.0, 100.0}, "sigma"},
  };
  for (const auto& b : bad) {
    std::string error;
    EXPECT_FALSE(IsValid(b.filter, &error)) << TypeName(b.filter);
    EXPECT_NE(error.find(b.key), std::string::npos) << error;
    if (!IsDiscreteTime(b.filter)) {
      try {
        ToLinearModel(b.filter, "x");
        ADD_FAILURE() << "no throw for " << error;
      } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find(b.key), std::string::npos) << e.what();
      }
    }
    EXPECT_THROW(InitialCovariance(b.filter), std::invalid_argument) << error;
  }
  EXPECT_THROW(FirstOrderGaussMarkov({1.0, 1.0}).Discrete(0.0), std::invalid_argument);
  EXPECT_THROW(RandomWalk({1.0}).Discrete(-1.0), std::invalid_argument);
  EXPECT_THROW(ExactDiscretization(RandomWalk{1.0}, std::nan("")), std::invalid_argument);
  EXPECT_THROW(SecondOrderGaussMarkov::FromSigma(1.0, 1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(SecondOrderGaussMarkov::FromResonator(1.0, 0.0, 1.0), std::invalid_argument);
  EXPECT_FALSE(ExactDiscretization(WhiteNoise{1.0}, 0.1).has_value());
}

TEST(ShapingFilterFactoryTest, BuildsEveryType) {
  const ShapingParameters dryden = {{"sigma", 1.0}, {"length_scale", 500.0}, {"airspeed", 80.0}};
  const std::map<std::string, ShapingParameters> params = {
      {"white_noise", {{"q", 0.1}}},
      {"random_constant", {{"sigma", 2.0}}},
      {"random_walk", {{"q", 0.1}, {"sigma0", 1.0}}},
      {"random_ramp", {{"sigma_rate0", 0.1}}},
      {"triple_integrator", {{"q", 0.1}}},
      {"gauss_markov", {{"sigma", 1.0}, {"tau", 100.0}}},
      {"first_order_gauss_markov", {{"sigma", 1.0}, {"tau", 100.0}}},
      {"second_order_gauss_markov", {{"omega_n", 1.0}, {"zeta", 0.3}, {"sigma", 0.5}}},
      {"damped_oscillator", {{"omega_r", 2.0}, {"tau_d", 5.0}, {"q", 0.3}}},
      {"sinusoid", {{"sigma", 1.0}, {"omega0", 2.0}}},
      {"ar", {{"sigma_w", 1.0}}},
      {"dryden_longitudinal", dryden},
      {"dryden_vertical_first_order", dryden},
      {"dryden_lateral_first_order", dryden},
      {"dryden_vertical", dryden},
      {"dryden_lateral", dryden},
      {"dryden_first_order", dryden},
      {"dryden_second_order", dryden},
  };
  const std::vector<std::string> names = ShapingFilterTypeNames();
  EXPECT_EQ(names.size(), params.size());
  for (const auto& name : names) {
    ASSERT_TRUE(params.count(name)) << name;
    ShapingListParameters lists;
    if (name == "ar") lists["coefficients"] = {0.5, -0.2};
    const ShapingFilter f = MakeShapingFilter(name, params.at(name), lists);
    EXPECT_TRUE(IsValid(f, nullptr)) << name;
    for (const auto& key : ShapingFilterRequiredKeys(name)) {
      // Dropping any required key is an error naming it.
      ShapingParameters p = params.at(name);
      ShapingListParameters l = lists;
      if (!p.erase(key) && !l.erase(key)) continue;  // optional alternatives (q/sigma)
      try {
        MakeShapingFilter(name, p, l);
        ADD_FAILURE() << name << " without " << key;
      } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("'" + key + "'"), std::string::npos) << e.what();
      }
    }
  }
  // What the parameters mean.
  const auto gm =
      std::get<FirstOrderGaussMarkov>(MakeShapingFilter("gauss_markov", params.at("gauss_markov")));
  EXPECT_EQ(gm.tau, 100.0);
  const auto so = std::get<SecondOrderGaussMarkov>(
      MakeShapingFilter("second_order_gauss_markov", params.at("second_order_gauss_markov")));
  EXPECT_NEAR(*so.SteadyVariance(), 0.25, 1e-15);
  EXPECT_TRUE(
      std::holds_alternative<DrydenSecondOrder>(MakeShapingFilter("dryden_vertical", dryden)));
  EXPECT_TRUE(
      std::holds_alternative<DrydenFirstOrder>(MakeShapingFilter("dryden_longitudinal", dryden)));
  const auto rw = std::get<RandomWalk>(MakeShapingFilter("random_walk", params.at("random_walk")));
  EXPECT_EQ(rw.sigma0, 1.0);
  EXPECT_EQ(rw.q, 0.1);
}

TEST(ShapingFilterFactoryTest, RejectsBadInputNamingTheKey) {
  auto message = [](const std::string& type, const ShapingParameters& p,
                    const ShapingListParameters& l = {}) -> std::string {
    try {
      MakeShapingFilter(type, p, l);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message("gauss_marcov", {}).find("'gauss_marcov'"), std::string::npos);
  EXPECT_NE(message("gauss_markov", {{"sigma", 1}, {"tau", 1}, {"beta", 1}}).find("'beta'"),
            std::string::npos);
  EXPECT_NE(message("gauss_markov", {{"sigma", 1}}).find("'tau'"), std::string::npos);
  EXPECT_NE(message("gauss_markov", {{"sigma", 1}, {"tau", -1}}).find("tau"), std::string::npos);
  EXPECT_NE(message("gauss_markov", {{"sigma", std::nan("")}, {"tau", 1}}).find("'sigma'"),
            std::string::npos);
  EXPECT_NE(message("ar", {{"sigma_w", 1}}).find("'coefficients'"), std::string::npos);
  EXPECT_NE(message("ar", {{"sigma_w", 1}, {"coefficients", 1}}).find("'coefficients'"),
            std::string::npos);
  EXPECT_NE(message("random_walk", {}, {{"q", {1.0}}}).find("'q'"), std::string::npos);
  EXPECT_NE(
      message("second_order_gauss_markov", {{"omega_n", 1}, {"zeta", 0.5}, {"q", 1}, {"sigma", 1}})
          .find("'q'"),
      std::string::npos);
  EXPECT_NE(message("second_order_gauss_markov", {{"omega_n", 1}, {"zeta", 0.5}}).find("'sigma'"),
            std::string::npos);
  EXPECT_NE(message("random_ramp", {}).find("all 0"), std::string::npos);
  EXPECT_THROW(ShapingFilterRequiredKeys("nope"), std::invalid_argument);
  EXPECT_EQ(ShapingFilterOptionalKeys("random_walk"), (std::vector<std::string>{"sigma0"}));
}


// --- The registry: type names, keys and factories ---------------------------------------------

/// Valid parameters of every registered type, written out here (not taken from the registry).
struct NamedParameters {
  ShapingParameters scalars;
  ShapingListParameters lists;
};
std::map<std::string, NamedParameters> RegistryCases() {
  const ShapingParameters dryden = {{"sigma", 1.2}, {"length_scale", 300.0}, {"airspeed", 60.0}};
  return {
      {"white_noise", {{{"q", 0.2}}, {}}},
      {"random_constant", {{{"sigma", 3.0}}, {}}},
      {"random_walk", {{{"q", 0.4}, {"sigma0", 0.5}}, {}}},
      {"random_ramp", {{{"q", 0.1}, {"sigma0", 0.2}, {"sigma_rate0", 0.3}}, {}}},
      {"triple_integrator",
       {{{"q", 0.1}, {"sigma0", 0.2}, {"sigma_rate0", 0.3}, {"sigma_accel0", 0.4}}, {}}},
      {"gauss_markov", {{{"sigma", 2.0}, {"tau", 50.0}}, {}}},
      {"first_order_gauss_markov", {{{"sigma", 2.0}, {"tau", 50.0}}, {}}},
      {"second_order_gauss_markov",
       {{{"omega_n", 1.5}, {"zeta", 0.2}, {"q", 0.7}, {"a", 0.3}, {"b", 2.0}}, {}}},
      {"damped_oscillator", {{{"omega_r", 2.0}, {"tau_d", 5.0}, {"q", 0.3}}, {}}},
      {"sinusoid", {{{"sigma", 1.0}, {"omega0", 2.0}}, {}}},
      {"ar", {{{"sigma_w", 0.8}}, {{"coefficients", {0.5, -0.2, 0.1}}}}},
      {"dryden_longitudinal", {dryden, {}}},
      {"dryden_vertical_first_order", {dryden, {}}},
      {"dryden_lateral_first_order", {dryden, {}}},
      {"dryden_vertical", {dryden, {}}},
      {"dryden_lateral", {dryden, {}}},
      {"dryden_first_order", {dryden, {}}},
      {"dryden_second_order", {dryden, {}}},
  };
}

/// Every parameter a filter holds, under the registry's key names.
NamedParameters ParametersOf(const ShapingFilter& filter) {
  NamedParameters p;
  std::visit(
      [&p](const auto& f) {
        using T = std::decay_t<decltype(f)>;
        ShapingParameters& s = p.scalars;
        if constexpr (std::is_same_v<T, WhiteNoise>) {
          s = {{"q", f.q}};
        } else if constexpr (std::is_same_v<T, RandomConstant>) {
          s = {{"sigma", f.sigma}};
        } else if constexpr (std::is_same_v<T, RandomWalk>) {
          s = {{"q", f.q}, {"sigma0", f.sigma0}};
        } else if constexpr (std::is_same_v<T, RandomRamp>) {
          s = {{"q", f.q}, {"sigma0", f.sigma0}, {"sigma_rate0", f.sigma_rate0}};
        } else if constexpr (std::is_same_v<T, TripleIntegrator>) {
          s = {{"q", f.q}, {"sigma0", f.sigma0}, {"sigma_rate0", f.sigma_rate0},
               {"sigma_accel0", f.sigma_accel0}};
        } else if constexpr (std::is_same_v<T, FirstOrderGaussMarkov>) {
          s = {{"sigma", f.sigma}, {"tau", f.tau}};
        } else if constexpr (std::is_same_v<T, SecondOrderGaussMarkov>) {
          s = {{"omega_n", f.omega_n}, {"zeta", f.zeta}, {"q", f.q}, {"a", f.a}, {"b", f.b}};
        } else if constexpr (std::is_same_v<T, Sinusoid>) {
          s = {{"sigma", f.sigma}, {"omega0", f.omega0}};
        } else if constexpr (std::is_same_v<T, AutoRegressive>) {
          s = {{"sigma_w", f.sigma_w}};
          p.lists = {{"coefficients", f.coefficients}};
        } else {  // both Dryden forms
          s = {{"sigma", f.sigma}, {"length_scale", f.length_scale}, {"airspeed", f.airspeed}};
        }
      },
      filter);
  return p;
}

TEST(ShapingFilterRegistryTest, EveryTypeNameRoundTripsThroughTypeName) {
  // The canonical name TypeName() reports for an alias (the structs do not record which name
  // built them; a Dryden struct does not record its axis).
  const std::map<std::string, std::string> canonical = {
      {"first_order_gauss_markov", "gauss_markov"},
      {"damped_oscillator", "second_order_gauss_markov"},
      {"dryden_longitudinal", "dryden_first_order"},
      {"dryden_vertical_first_order", "dryden_first_order"},
      {"dryden_lateral_first_order", "dryden_first_order"},
      {"dryden_vertical", "dryden_second_order"},
      {"dryden_lateral", "dryden_second_order"},
  };
  const std::map<std::string, NamedParameters> cases = RegistryCases();
  const std::vector<std::string> names = ShapingFilterTypeNames();
  EXPECT_EQ(names.size(), cases.size());
  auto registered = [&names](const std::string& name) {
    return std::find(names.begin(), names.end(), name) != names.end();
  };
  for (const std::string& name : names) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(cases.count(name));
    const NamedParameters& given = cases.at(name);
    const ShapingFilter f = MakeShapingFilter(name, given.scalars, given.lists);
    const std::string type = TypeName(f);
    EXPECT_EQ(type, canonical.count(name) ? canonical.at(name) : name);
    // Built again from the name TypeName() gives and the parameters the filter holds: the same
    // filter.
    ASSERT_TRUE(registered(type)) << type << " is not accepted by MakeShapingFilter";
    const std::string& back = type;
    const NamedParameters held = ParametersOf(f);
    const ShapingFilter g = MakeShapingFilter(back, held.scalars, held.lists);
    EXPECT_EQ(g.index(), f.index());
    EXPECT_EQ(TypeName(g), type);
    EXPECT_EQ(ParametersOf(g).scalars, held.scalars);
    EXPECT_EQ(ParametersOf(g).lists, held.lists);
  }
  // What a pure name builds holds the parameters as given.
  for (const std::string name : {"random_walk", "second_order_gauss_markov", "ar"}) {
    const NamedParameters& given = cases.at(name);
    const NamedParameters held = ParametersOf(MakeShapingFilter(name, given.scalars, given.lists));
    EXPECT_EQ(held.scalars, given.scalars) << name;
    EXPECT_EQ(held.lists, given.lists) << name;
  }
}

TEST(ShapingFilterRegistryTest, UnknownTypeIsAnInputErrorNamingIt) {
  for (const auto& call : std::vector<std::function<void()>>{
           [] { MakeShapingFilter("pink_noise", {{"q", 1.0}}); },
           [] { ShapingFilterRequiredKeys("pink_noise"); },
           [] { ShapingFilterOptionalKeys("pink_noise"); }}) {
    try {
      call();
      ADD_FAILURE() << "no error for an unknown type";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("'pink_noise'"), std::string::npos) << what;
      EXPECT_NE(what.find("gauss_markov"), std::string::npos) << what;  // lists the valid ones
    }
  }
}

TEST(ShapingFilterRegistryTest, UnknownParameterIsAnInputErrorNamingIt) {
  for (const auto& [name, given] : RegistryCases()) {
    SCOPED_TRACE(name);
    ShapingParameters scalars = given.scalars;
    scalars["bogus_key"] = 1.0;
    try {
      MakeShapingFilter(name, scalars, given.lists);
      ADD_FAILURE() << "no error for an unknown key";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("unknown key 'bogus_key'"), std::string::npos) << what;
      EXPECT_EQ(what.rfind(name + ":", 0), 0u) << what;
    }
    ShapingListParameters lists = given.lists;
    lists["bogus_list"] = {1.0, 2.0};
    try {
      MakeShapingFilter(name, given.scalars, lists);
      ADD_FAILURE() << "no error for an unknown list key";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("unknown key 'bogus_list'"), std::string::npos)
          << e.what();
    }
  }
}

}  // namespace
}  // namespace covprop
