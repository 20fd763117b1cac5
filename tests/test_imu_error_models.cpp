// Tests of the accelerometer (12-state) and gyroscope (48-state) error models: sensitivities
// against central differences of the error formulas written out here independently, the
// parameter-process structure against hand-built entries, the trend-as-ramp equivalence, unit
// conversions against hand-computed values, and every validation path.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <stdexcept>
#include <string>

#include "covprop/models/imu_error_models.hpp"
#include "covprop/solvers/discretization.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using test::RandomNormal;

constexpr double kPi = 3.14159265358979323846;

// Accelerometer error of Example 4.5 (notes' SI form), from the parameter vector in the
// documented order b_A(3), S1, d12, S2, d13, d23, S3, k_A(3).
Eigen::Vector3d AccelErrorFormula(const Vector& x, const Eigen::Vector3d& beta) {
  Eigen::Matrix3d h;
  h << x(3), x(4), x(6), 0.0, x(5), x(7), 0.0, 0.0, x(8);
  const Eigen::Vector3d b = x.segment<3>(0), k = x.segment<3>(9);
  return b + h * beta + beta.array().square().matrix().cwiseProduct(k);
}

// Gyro drift of Example 4.6 (48 states, corrected layout, docs/references.md#corrections),
// explicit trend terms at time t.
Eigen::Vector3d GyroDriftFormula(const Vector& x, const Eigen::Vector3d& omega,
                                 const Eigen::Vector3d& gravity, double t) {
  const Eigen::Vector3d bh = gravity.normalized();
  Eigen::Matrix3d hg, ug;
  Eigen::Matrix<double, 3, 6> kg;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      hg(i, j) = x(3 + 3 * i + j);
      ug(i, j) = x(12 + 3 * i + j);
    }
  for (int i = 0; i < 3; ++i)
    for (int c = 0; c < 6; ++c) kg(i, c) = x(21 + 6 * i + c);
  Eigen::Matrix<double, 6, 1> b2;
  b2 << bh(0) * bh(0), bh(1) * bh(1), bh(2) * bh(2), bh(0) * bh(1), bh(0) * bh(2), bh(1) * bh(2);
  const Eigen::Vector3d tg = x.segment<3>(39), bgt = x.segment<3>(42), ugt = x.segment<3>(45);
  return x.segment<3>(0) + hg * omega + ug * bh + kg * b2 + omega.cwiseAbs().cwiseProduct(tg) +
         t * bgt + t * ugt.cwiseProduct(bh);
}

template <class Fn>
Matrix CentralDifferences(Fn fn, const Vector& x0, double h) {
  Matrix J(3, x0.size());
  for (Eigen::Index j = 0; j < x0.size(); ++j) {
    Vector xp = x0, xm = x0;
    xp(j) += h;
    xm(j) -= h;
    J.col(j) = (fn(xp) - fn(xm)) / (2.0 * h);
  }
  return J;
}

TEST(ImuErrorModels, AccelSensitivityMatchesFiniteDifferences) {
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const Eigen::Vector3d beta = 9.8 * RandomNormal(3, 1, seed).col(0);
    const Vector x0 = 1e-3 * RandomNormal(12, 1, seed + 10).col(0);
    const Matrix J = CentralDifferences(
        [&](const Vector& x) { return Vector(AccelErrorFormula(x, beta)); }, x0, 1e-3);
    const Matrix S = AccelSensitivity(beta);
    ASSERT_EQ(S.rows(), 3);
    ASSERT_EQ(S.cols(), 12);
    EXPECT_LE((S - J).cwiseAbs().maxCoeff(), 1e-10 * (1.0 + J.cwiseAbs().maxCoeff()));
    // Linear in the parameters: S x reproduces the formula itself.
    EXPECT_LE((S * x0 - AccelErrorFormula(x0, beta)).norm(), 1e-15 * 100.0);
  }
}

TEST(ImuErrorModels, GyroSensitivityMatchesFiniteDifferences) {
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const Eigen::Vector3d omega = 0.3 * RandomNormal(3, 1, seed).col(0);
    const Eigen::Vector3d gravity = 9.8 * RandomNormal(3, 1, seed + 20).col(0);  // not unit
    const double t = 17.0 * seed;
    const Vector x0 = 1e-4 * RandomNormal(48, 1, seed + 30).col(0);
    const Matrix J = CentralDifferences(
        [&](const Vector& x) { return Vector(GyroDriftFormula(x, omega, gravity, t)); }, x0, 1e-3);
    const Matrix S = GyroSensitivity(omega, gravity, t);
    ASSERT_EQ(S.rows(), 3);
    ASSERT_EQ(S.cols(), 48);
    EXPECT_LE((S - J).cwiseAbs().maxCoeff(), 1e-10 * (1.0 + J.cwiseAbs().maxCoeff()));
  }
}

TEST(ImuErrorModels, ParameterNamesFollowTheDocumentedLayout) {
  const auto a = AccelParameterNames();
  const auto g = GyroParameterNames();
  ASSERT_EQ(a.size(), 12u);
  ASSERT_EQ(g.size(), 48u);
  EXPECT_EQ(std::set<std::string>(g.begin(), g.end()).size(), 48u);
  EXPECT_EQ(a[0], "b_A.x");
  EXPECT_EQ(a[3], "h_A.S1");
  EXPECT_EQ(a[4], "h_A.d12");
  EXPECT_EQ(a[7], "h_A.d23");
  EXPECT_EQ(a[11], "k_A.z");
  EXPECT_EQ(g[0], "b_g.x");
  EXPECT_EQ(g[4], "h_g.xy");
  EXPECT_EQ(g[14], "U_g.xz");
  EXPECT_EQ(g[21], "K_g.x.xx");
  EXPECT_EQ(g[26], "K_g.x.yz");
  EXPECT_EQ(g[38], "K_g.z.yz");
  EXPECT_EQ(g[39], "T_g.x");
  EXPECT_EQ(g[42], "b_gt.x");
  EXPECT_EQ(g[47], "U_gt.z");
}

TEST(ImuErrorModels, AccelModelStructureByHand) {
  AccelErrorConfig c;
  c.bias = ParameterProcess::GaussMarkov(2e-3, 100.0);
  c.scale_factor = ParameterProcess::RandomWalk(1e-4, 4e-12);
  c.misalignment = ParameterProcess::Constant(5e-5);
  c.nonlinearity = ParameterProcess::Ramp(1e-6, 1e-9, 1e-20);
  c.white_noise_psd = 2.5e-7;
  const Eigen::Vector3d beta(0.5, -0.2, -9.8);
  const ErrorModel m = BuildAccelErrorModel(c, beta);
  const LinearModel& L = m.model;
  ASSERT_EQ(L.num_states(), 15);  // 12 + 3 ramp rates
  EXPECT_EQ(L.states.name(0), "accel.b_A.x");
  EXPECT_EQ(L.states.name(12), "accel.k_A.x.rate");
  EXPECT_EQ(L.states.name(14), "accel.k_A.z.rate");
  Matrix F = Matrix::Zero(15, 15);
  for (int i = 0; i < 3; ++i) {
    F(i, i) = -1.0 / 100.0;
    F(9 + i, 12 + i) = 1.0;
  }
  EXPECT_EQ((L.F - F).cwiseAbs().maxCoeff(), 0.0);
  // Noises: 3 GM biases, 3 scale-factor walks (states 3, 5, 8), 3 ramp rates, in state order.
  ASSERT_EQ(L.num_noises(), 9);
  const int driven[9] = {0, 1, 2, 3, 5, 8, 12, 13, 14};
  const double q[9] = {8e-8, 8e-8, 8e-8, 4e-12, 4e-12, 4e-12, 1e-20, 1e-20, 1e-20};
  for (int k = 0; k < 9; ++k) {
    Vector e = Vector::Zero(15);
    e(driven[k]) = 1.0;
    EXPECT_EQ(L.G.col(k), e) << k;
    EXPECT_NEAR(L.Qc(k, k), q[k], 1e-15 * q[k]);
    EXPECT_EQ(L.noise_names[static_cast<size_t>(k)], L.states.name(driven[k]));
  }
  Vector p0(15);
  p0 << 4e-6, 4e-6, 4e-6, 1e-8, 2.5e-9, 1e-8, 2.5e-9, 2.5e-9, 1e-8, 1e-12, 1e-12, 1e-12, 1e-18,
      1e-18, 1e-18;
  EXPECT_LE((m.P0 - Matrix(p0.asDiagonal())).cwiseAbs().maxCoeff(), 1e-24);
  ASSERT_EQ(L.num_outputs(), 3);
  EXPECT_EQ(L.output_names[2], "accel.Delta.z");
  EXPECT_EQ(L.H.leftCols(12), AccelSensitivity(beta));
  EXPECT_TRUE(L.H.rightCols(3).isZero(0.0));
  EXPECT_EQ(L.R, 2.5e-7 * Matrix::Identity(3, 3));
}

TEST(ImuErrorModels, GaussMarkovGroupHasItsSteadyVariance) {
  AccelErrorConfig c;
  c.bias = ParameterProcess::GaussMarkov(3e-3, 50.0);
  const ErrorModel m = BuildAccelErrorModel(c, Eigen::Vector3d(0, 0, -9.8));
  // Only the GM part is stable; solve on its 3 states.
  const Matrix F = m.model.F.topLeftCorner(3, 3);
  const Matrix W = (m.model.G * m.model.Qc * m.model.G.transpose()).topLeftCorner(3, 3);
  Matrix P;
  const LyapunovSummary s = SolveLyapunov(EquationKind::kContinuous, F, W, &P);
  ASSERT_EQ(s.status, Status::kSuccess);
  EXPECT_LE((P - 9e-6 * Matrix::Identity(3, 3)).cwiseAbs().maxCoeff(), 1e-18);
}

TEST(ImuErrorModels, GyroTrendsAsRampsEqualTheExplicitTimeForm) {
  // Random-constant parameters: x(t) = e^{F t} x0 must give H x(t) = S(t) x0.
  GyroErrorConfig c;
  const ErrorModel m =
      BuildGyroErrorModel(c, Eigen::Vector3d(0.1, -0.2, 0.05), Eigen::Vector3d(0.3, 0.1, 9.7));
  ASSERT_EQ(m.model.num_states(), 48);
  EXPECT_EQ(m.model.F(m.model.states.IndexOf("gyro.b_g.y"), m.model.states.IndexOf("gyro.b_gt.y")),
            1.0);
  EXPECT_EQ(m.model.F(m.model.states.IndexOf("gyro.U_g.zz"), m.model.states.IndexOf("gyro.U_gt.z")),
            1.0);
  EXPECT_EQ(m.model.F.cwiseAbs().sum(), 6.0);
  const Vector x0 = 1e-5 * RandomNormal(48, 1, 7).col(0);
  for (double t : {1.0, 60.0, 3600.0}) {
    const DiscretizationSummary d =
        Discretize(m.model.F, Matrix::Zero(48, 1), Matrix::Zero(1, 1), t);
    const Vector lhs = m.model.H * (d.Phi * x0);
    const Vector rhs =
        GyroSensitivity(Eigen::Vector3d(0.1, -0.2, 0.05), Eigen::Vector3d(0.3, 0.1, 9.7), t) * x0;
    EXPECT_LE((lhs - rhs).norm(), 1e-13 * rhs.norm()) << t;
  }
}

TEST(ImuErrorModels, GyroModelOutputsAndWhiteNoise) {
  GyroErrorConfig c = TacticalGradeGyroConfig();
  c.drift = ParameterProcess::RandomWalk(1e-6, units::RandomWalkQc(units::RateRandomWalkToSI(0.01)));
  const ErrorModel m =
      BuildGyroErrorModel(c, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1), "imu2.gyro");
  EXPECT_EQ(m.model.states.name(21), "imu2.gyro.K_g.x.xx");
  ASSERT_EQ(m.model.num_noises(), 3);
  EXPECT_EQ(m.model.noise_names[0], "imu2.gyro.b_g.x");
  EXPECT_EQ(m.model.output_names[0], "imu2.gyro.eps.x");
  EXPECT_DOUBLE_EQ(m.model.R(1, 1), std::pow(0.1 * kPi / 180.0 / 60.0, 2));
  EXPECT_DOUBLE_EQ(m.P0(0, 0), 1e-12);
  EXPECT_DOUBLE_EQ(m.P0(3, 3), 1e-8);  // 100 ppm scale factor
}

TEST(ImuErrorModels, ProcessKindNames) {
  for (ParameterProcessKind k :
       {ParameterProcessKind::kRandomConstant, ParameterProcessKind::kRandomWalk,
        ParameterProcessKind::kGaussMarkov, ParameterProcessKind::kRandomRamp}) {
    ParameterProcessKind back = ParameterProcessKind::kRandomConstant;
    ASSERT_TRUE(FromString(ToString(k), &back));
    EXPECT_EQ(back, k);
  }
  ParameterProcessKind k;
  EXPECT_FALSE(FromString("random-walk", &k));
  EXPECT_FALSE(FromString("", &k));
}

TEST(ImuErrorModels, ValidationErrorsAreClear) {
  std::string why;
  EXPECT_TRUE(ParameterProcess().IsValid(&why));
  EXPECT_FALSE(ParameterProcess::Constant(-1.0).IsValid(&why));
  EXPECT_NE(why.find("sigma0"), std::string::npos);
  EXPECT_FALSE(ParameterProcess::GaussMarkov(1.0, 0.0).IsValid(&why));
  EXPECT_NE(why.find("tau"), std::string::npos);
  EXPECT_FALSE(ParameterProcess::GaussMarkov(0.0, 1.0).IsValid(&why));
  EXPECT_NE(why.find("sigma"), std::string::npos);
  EXPECT_FALSE(ParameterProcess::RandomWalk(0.0, -1.0).IsValid(&why));
  EXPECT_NE(why.find("q"), std::string::npos);
  EXPECT_FALSE(ParameterProcess::Ramp(0.0, NAN, 0.0).IsValid(&why));
  EXPECT_NE(why.find("sigma0_rate"), std::string::npos);
  EXPECT_FALSE(ParameterProcess::RandomWalk(0.0, INFINITY).IsValid(nullptr));

  AccelErrorConfig a;
  a.misalignment = ParameterProcess::GaussMarkov(1e-4, -3.0);
  EXPECT_FALSE(a.IsValid(&why));
  EXPECT_NE(why.find("misalignment"), std::string::npos);
  try {
    BuildAccelErrorModel(a, Eigen::Vector3d(0, 0, -9.8));
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("misalignment: tau"), std::string::npos) << e.what();
  }
  GyroErrorConfig g;
  g.white_noise_psd = -1.0;
  EXPECT_THROW(BuildGyroErrorModel(g, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1)),
               std::invalid_argument);
  g = GyroErrorConfig();
  g.compliance = ParameterProcess::Constant(NAN);
  EXPECT_FALSE(g.IsValid(&why));
  EXPECT_NE(why.find("compliance"), std::string::npos);
  ImuErrorConfig imu;
  imu.gyro = g;
  EXPECT_FALSE(imu.IsValid(&why));
  EXPECT_EQ(why.rfind("gyro compliance", 0), 0u) << why;

  EXPECT_THROW(GyroSensitivity(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()),
               std::invalid_argument);
  EXPECT_THROW(GyroSensitivity(Eigen::Vector3d(NAN, 0, 0), Eigen::Vector3d(0, 0, 1)),
               std::invalid_argument);
  EXPECT_THROW(GyroSensitivity(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1), INFINITY),
               std::invalid_argument);
  EXPECT_THROW(AccelSensitivity(Eigen::Vector3d(0, INFINITY, 0)), std::invalid_argument);
  // A duplicate-free layout still rejects an ill-formed block name (StateLayout's rule).
  EXPECT_THROW(BuildAccelErrorModel(AccelErrorConfig(), Eigen::Vector3d::Zero(), "bad name"),
               std::invalid_argument);
}

}  // namespace
}  // namespace covprop
