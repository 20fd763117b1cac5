// Tests of the 9-state NED psi-angle INS error model and the augmented INS model: the
// self-checks of docs/references.md#ins-error-model-formulation (Schuler, Foucault, vertical
// channel, bias and
// drift responses, the one-hour position sigmas), a stationary-alignment invariant, hand-built
// entries, the 69-state composition and the validation errors.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/models/augmentation.hpp"
#include "covprop/models/ins_error_model.hpp"
#include "covprop/solvers/discretization.hpp"
#include "test_support.hpp"

namespace covprop {
namespace {

using test::RandomNormal;

constexpr double kPi = 3.14159265358979323846;
constexpr double kG = 9.80665;
constexpr double kR = 6.371e6;

InsOperatingPoint AtRest(double latitude_deg, double yaw = 0.0) {
  InsOperatingPoint op;
  op.latitude = latitude_deg * kPi / 180.0;
  op.attitude = Eigen::Vector3d(0.0, 0.0, yaw);
  return op;
}

std::vector<std::complex<double>> Eigenvalues(const Matrix& F) {
  Eigen::EigenSolver<Matrix> es(F);
  std::vector<std::complex<double>> v(es.eigenvalues().data(),
                                      es.eigenvalues().data() + es.eigenvalues().size());
  return v;
}

double ClosestDistance(const std::vector<std::complex<double>>& v, std::complex<double> z) {
  double best = INFINITY;
  for (const auto& e : v) best = std::min(best, std::abs(e - z));
  return best;
}

TEST(InsErrorModel, RestEigenvaluesSchulerFoucaultVertical) {
  const double L = 45.0 * kPi / 180.0;
  const NavDynamics d = ComputeNavDynamics(AtRest(45.0));
  const auto ev = Eigenvalues(d.F_nav);
  const double ws = std::sqrt(kG / kR), wv = std::sqrt(2.0 * kG / kR);
  EXPECT_NEAR(ws, 1.241e-3, 1e-6);
  EXPECT_NEAR(2.0 * kPi / ws / 60.0, 84.4, 0.05);  // Schuler period in minutes
  // Vertical channel: one unstable real eigenvalue +sqrt(2g/R), one stable; the Coriolis term
  // 2 w_ie cos L couples it to the east channel and moves it by ~0.1 % (so 0.5 % here).
  EXPECT_LE(ClosestDistance(ev, {wv, 0.0}), 5e-3 * wv);
  EXPECT_LE(ClosestDistance(ev, {-wv, 0.0}), 5e-3 * wv);
  double max_real = -INFINITY;
  for (const auto& e : ev) max_real = std::max(max_real, e.real());
  EXPECT_NEAR(max_real, wv, 5e-3 * wv);
  // Schuler pairs split by the Foucault frequency w_ie sin L (to within a few percent).
  const double wf = kEarthRate * std::sin(L);
  for (double w : {ws + wf, ws - wf}) {
    EXPECT_LE(ClosestDistance(ev, {0.0, w}), 0.02 * ws) << w;
    EXPECT_LE(ClosestDistance(ev, {0.0, -w}), 0.02 * ws) << w;
  }
  // Attitude modes 0 and +-j w_ie.
  EXPECT_LE(ClosestDistance(ev, {0.0, 0.0}), 1e-9);
  EXPECT_LE(ClosestDistance(ev, {0.0, kEarthRate}), 1e-3 * kEarthRate);
  EXPECT_LE(ClosestDistance(ev, {0.0, -kEarthRate}), 1e-3 * kEarthRate);
}

TEST(InsErrorModel, RestMatrixByHand) {
  const double L = 30.0 * kPi / 180.0;
  const NavDynamics d = ComputeNavDynamics(AtRest(30.0));
  const double wn = kEarthRate * std::cos(L), wd = -kEarthRate * std::sin(L);
  Matrix F = Matrix::Zero(9, 9);
  F(0, 3) = F(1, 4) = F(2, 5) = 1.0;
  F(3, 0) = F(4, 1) = -kG / kR;
  F(5, 2) = 2.0 * kG / kR;
  // -2 [W x] with W = (wn, 0, wd).
  F(3, 4) = 2.0 * wd;
  F(4, 3) = -2.0 * wd;
  F(4, 5) = 2.0 * wn;
  F(5, 4) = -2.0 * wn;
  // [f x] with f = (0, 0, -g).
  F(3, 7) = kG;
  F(4, 6) = -kG;
  // -[W x].
  F(6, 7) = wd;
  F(7, 6) = -wd;
  F(7, 8) = wn;
  F(8, 7) = -wn;
  EXPECT_LE((d.F_nav - F).cwiseAbs().maxCoeff(), 1e-15 * kG);
  // Level, yaw 0: body = NED, f_b = (0,0,-g), w_b = W, gravity direction down.
  EXPECT_LE((d.specific_force_body - Eigen::Vector3d(0, 0, -kG)).norm(), 1e-12);
  EXPECT_LE((d.angular_rate_body - Eigen::Vector3d(wn, 0, wd)).norm(), 1e-18);
  EXPECT_LE((d.gravity_body - Eigen::Vector3d(0, 0, kG)).norm(), 1e-12);
  // Coupling entries: dv_D/dS3 = beta_3 = -g, dv_D/dk_A.z = g^2, dpsi_N/dh_g.xx = -w_N.
  EXPECT_NEAR(d.F_accel(5, 8), -kG, 1e-12);
  EXPECT_NEAR(d.F_accel(5, 11), kG * kG, 1e-10);
  EXPECT_NEAR(d.F_accel(3, 0), 1.0, 1e-15);
  EXPECT_NEAR(d.F_gyro(6, 3), -wn, 1e-18);
  EXPECT_NEAR(d.F_gyro(8, 14 + 6), -1.0, 1e-15);  // U_g.zz times beta_hat_3 = 1, through -C
  EXPECT_TRUE(d.F_accel.topRows(3).isZero(0.0));
  EXPECT_TRUE(d.F_accel.bottomRows(3).isZero(0.0));
  EXPECT_TRUE(d.F_gyro.topRows(6).isZero(0.0));
}

TEST(InsErrorModel, HorizontalAccelBiasGivesSchulerOscillation) {
  // At the equator the north channel decouples exactly: r_N'' = -(g/R) r_N + b_N.
  AccelErrorConfig a;
  GyroErrorConfig g;
  const ErrorModel m = BuildInsErrorModel(AtRest(0.0), a, g);
  const Eigen::Index iN = m.model.states.IndexOf("nav.r.N");
  const Eigen::Index ib = m.model.states.IndexOf("accel.b_A.x");
  const double b = 1e-3 * kG;  // 1 mg
  const double ws2 = kG / kR;
  Vector x0 = Vector::Zero(m.model.num_states());
  x0(ib) = b;
  for (double t : {600.0, 2531.0, 5063.0}) {
    const DiscretizationSummary d = Discretize(m.model.F, m.model.G, m.model.Qc, t);
    const double expected = b / ws2 * (1.0 - std::cos(std::sqrt(ws2) * t));
    EXPECT_NEAR((d.Phi * x0)(iN), expected, 1e-9 * b / ws2) << t;
  }
  EXPECT_NEAR(b / ws2, 6.4e3 * 1.0, 0.05e3);  // notes: ~6.4 km per mg
}

TEST(InsErrorModel, HorizontalGyroDriftGrowsLikeREpsilonT) {
  // East drift: r_N'' + ws^2 r_N = g psi_E, psi_E' = -eps (+ Earth-rate terms, small over 1 h):
  // r_N = -R eps (t - sin(ws t)/ws).
  AccelErrorConfig a;
  GyroErrorConfig g;
  const ErrorModel m = BuildInsErrorModel(AtRest(0.0), a, g);
  const double eps = units::DegPerHourToRadPerSecond(0.01);
  Vector x0 = Vector::Zero(m.model.num_states());
  x0(m.model.states.IndexOf("gyro.b_g.y")) = eps;
  const double t = 3600.0, ws = std::sqrt(kG / kR);
  const DiscretizationSummary d = Discretize(m.model.F, m.model.G, m.model.Qc, t);
  const double expected = -kR * eps * (t - std::sin(ws * t) / ws);
  EXPECT_NEAR((d.Phi * x0)(m.model.states.IndexOf("nav.r.N")), expected, 0.05 * std::abs(expected));
}

TEST(InsErrorModel, OneHourPositionSigmaFromGyroBiases) {
  // Notes: L = 45 deg, random-constant gyro biases only; 1 deg/h -> ~135 km N, ~131 km E;
  // 0.01 deg/h -> ~1.35 km, ~1.31 km after one hour unaided.
  for (double deg_h : {1.0, 0.01}) {
    GyroErrorConfig g;
    g.drift = ParameterProcess::Constant(units::DegPerHourToRadPerSecond(deg_h));
    const ErrorModel m = BuildInsErrorModel(AtRest(45.0), AccelErrorConfig(), g);
    const DiscretizationSummary d = Discretize(m.model.F, m.model.G, m.model.Qc, 3600.0);
    const Matrix P = d.Phi * m.P0 * d.Phi.transpose() + d.Qd;
    const double sn = std::sqrt(P(0, 0)), se = std::sqrt(P(1, 1));
    EXPECT_NEAR(sn, 135e3 * deg_h, 0.02 * 135e3 * deg_h);
    EXPECT_NEAR(se, 131e3 * deg_h, 0.02 * 131e3 * deg_h);
  }
}

TEST(InsErrorModel, StationaryAlignmentInvariant) {
  // At rest any tilt psi_N, psi_E is balanced by a horizontal accelerometer bias
  // (C Delta = -[f x] psi) and any attitude error by the gyro drift C eps = -W x psi: such a
  // state leaves every navigation derivative zero (why alignment cannot separate them).
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const double yaw = 0.7 * seed;
    const ErrorModel m =
        BuildInsErrorModel(AtRest(52.0, yaw), AccelErrorConfig(), GyroErrorConfig());
    const NavDynamics d = ComputeNavDynamics(AtRest(52.0, yaw));
    const Eigen::Vector3d psi = 1e-3 * RandomNormal(3, 1, seed).col(0);
    const Eigen::Vector3d f(0.0, 0.0, -d.gravity);
    const Eigen::Vector3d delta_n = -f.cross(psi);
    const Eigen::Vector3d eps_n = -d.earth_rate_ned.cross(psi);
    Vector x = Vector::Zero(m.model.num_states());
    x.segment<3>(6) = psi;
    x.segment<3>(m.model.states.IndexOf("accel.b_A.x")) = d.C_bn.transpose() * delta_n;
    x.segment<3>(m.model.states.IndexOf("gyro.b_g.x")) = d.C_bn.transpose() * eps_n;
    const Vector xdot = m.model.F * x;
    EXPECT_LE(xdot.head(9).cwiseAbs().maxCoeff(), 1e-16) << xdot.head(9).transpose();
  }
}

TEST(InsErrorModel, MovingVehicleTransportRateAndSpecificForce) {
  InsOperatingPoint op;
  op.latitude = 40.0 * kPi / 180.0;
  op.height = 1000.0;
  op.velocity_ned = Eigen::Vector3d(100.0, 50.0, -2.0);
  const NavDynamics d = ComputeNavDynamics(op);
  const double R = kR + 1000.0;
  EXPECT_DOUBLE_EQ(d.radius, R);
  EXPECT_NEAR(d.gravity, kG * std::pow(kR / R, 2), 1e-15);
  const Eigen::Vector3d rho(50.0 / R, -100.0 / R, -50.0 * std::tan(op.latitude) / R);
  EXPECT_LE((d.transport_rate_ned - rho).norm(), 1e-20);
  const Eigen::Vector3d W(kEarthRate * std::cos(op.latitude), 0.0,
                          -kEarthRate * std::sin(op.latitude));
  // Unaccelerated: f = -g + (2W + rho) x v.
  const Eigen::Vector3d f =
      Eigen::Vector3d(0, 0, -d.gravity) + (2.0 * W + rho).cross(op.velocity_ned);
  EXPECT_LE((d.specific_force_ned - f).norm(), 1e-14);
  // r' = -rho x r + v.
  const Eigen::Vector3d r(1.0, 2.0, 3.0);
  Vector x = Vector::Zero(9);
  x.head(3) = r;
  EXPECT_LE(((d.F_nav * x).head(3) + rho.cross(r)).norm(), 1e-20);
  // psi' = -(W + rho) x psi.
  x.setZero();
  x.tail(3) = r;
  EXPECT_LE(((d.F_nav * x).tail(3) + (W + rho).cross(r)).norm(), 1e-18);
  // Without the transport rate the rho terms vanish.
  InsModelOptions no_rho;
  no_rho.transport_rate = false;
  EXPECT_TRUE(ComputeNavDynamics(op, no_rho).transport_rate_ned.isZero(0.0));
  // Explicit specific force and rate are used as given.
  op.specific_force_body = Eigen::Vector3d(1.0, 0.0, -9.0);
  op.angular_rate_body = Eigen::Vector3d(0.0, 0.1, 0.0);
  const NavDynamics e = ComputeNavDynamics(op);
  EXPECT_EQ(e.specific_force_body, *op.specific_force_body);
  EXPECT_EQ(e.angular_rate_body, *op.angular_rate_body);
  EXPECT_NEAR(e.F_gyro(6, 3 + 1), -0.1, 1e-15);  // h_g.xy * omega_y, through -C = -I
}

TEST(InsErrorModel, RotationAndCrossProductHelpers) {
  const Eigen::Matrix3d C = BodyToNed(0.0, 0.0, kPi / 2.0);
  EXPECT_LE((C * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
  const Eigen::Matrix3d P = BodyToNed(0.0, kPi / 2.0, 0.0);  // nose up: body x points up (-D)
  EXPECT_LE((P * Eigen::Vector3d::UnitX() + Eigen::Vector3d::UnitZ()).norm(), 1e-15);
  const Eigen::Matrix3d Rl = BodyToNed(kPi / 2.0, 0.0, 0.0);  // right wing down: body y -> D
  EXPECT_LE((Rl * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-15);
  const Eigen::Matrix3d A = BodyToNed(0.3, -0.2, 2.0);
  EXPECT_LE((A.transpose() * A - Eigen::Matrix3d::Identity()).norm(), 8e-15);
  EXPECT_NEAR(A.determinant(), 1.0, 8e-15);
  const Eigen::Vector3d a(1.0, -2.0, 0.5), b(0.3, 4.0, -1.0);
  EXPECT_LE((CrossProductMatrix(a) * b - a.cross(b)).norm(), 1e-15);
}

TEST(InsErrorModel, SixtyNineStateComposition) {
  InsOperatingPoint op = AtRest(45.0, 0.4);
  op.attitude(0) = 0.05;
  InsModelOptions opt;
  opt.sigma0_position = Eigen::Vector3d(3.0, 3.0, 5.0);
  opt.sigma0_attitude = Eigen::Vector3d(1e-4, 1e-4, 1e-3);
  const AccelErrorConfig ac = TacticalGradeAccelConfig();
  const GyroErrorConfig gc = TacticalGradeGyroConfig();
  const ErrorModel m = BuildInsErrorModel(op, ac, gc, opt);
  const LinearModel& L = m.model;
  ASSERT_EQ(L.num_states(), 69);
  ASSERT_EQ(L.states.num_blocks(), 3);
  EXPECT_EQ(L.states.block(0).name, "nav");
  EXPECT_EQ(L.states.block(1).name, "accel");
  EXPECT_EQ(L.states.block(2).name, "gyro");
  EXPECT_EQ(L.states.name(6), "nav.psi.N");
  EXPECT_EQ(L.states.name(9), "accel.b_A.x");
  EXPECT_EQ(L.states.name(21), "gyro.b_g.x");
  const NavDynamics d = ComputeNavDynamics(op, opt);
  EXPECT_EQ(L.F.topLeftCorner(9, 9), d.F_nav);
  EXPECT_LE((L.F.block(0, 9, 9, 12) - d.F_accel).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LE((L.F.block(0, 21, 9, 48) - d.F_gyro).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_TRUE(L.F.bottomLeftCorner(60, 9).isZero(0.0));
  // Sensor blocks: the sensor models' own F.
  const ErrorModel gm = BuildGyroErrorModel(gc, d.angular_rate_body, d.gravity_body);
  EXPECT_EQ(L.F.bottomRightCorner(48, 48), gm.model.F);
  // White noises: the tactical config has only constants, so 6 columns: vrw then arw.
  ASSERT_EQ(L.num_noises(), 6);
  EXPECT_EQ(L.noise_names[0], "accel.vrw.x");
  EXPECT_EQ(L.noise_names[5], "gyro.arw.z");
  Matrix G = Matrix::Zero(69, 6);
  G.block(3, 0, 3, 3) = d.C_bn;
  G.block(6, 3, 3, 3) = -d.C_bn;
  EXPECT_LE((L.G - G).cwiseAbs().maxCoeff(), 1e-16);
  EXPECT_DOUBLE_EQ(L.Qc(0, 0), std::pow(0.05 / 60.0, 2));
  EXPECT_DOUBLE_EQ(L.Qc(4, 4), std::pow(0.1 * kPi / 180.0 / 60.0, 2));
  EXPECT_DOUBLE_EQ(m.P0(2, 2), 25.0);
  EXPECT_DOUBLE_EQ(m.P0(8, 8), 1e-6);
  EXPECT_DOUBLE_EQ(m.P0(9, 9), std::pow(9.80665e-3, 2));
  EXPECT_EQ(L.num_outputs(), 0);
}

TEST(InsErrorModel, SameAsProcessNoiseAugmentationOfTheNavModel) {
  // Eq. 4.81 route: the nav model driven by the accelerometer model's output through C_b^n
  // (with its VRW as the white part) is the nav + accel part of the INS model.
  const InsOperatingPoint op = AtRest(30.0, 1.0);
  const NavDynamics d = ComputeNavDynamics(op);
  AccelErrorConfig ac = TacticalGradeAccelConfig();
  ac.bias = ParameterProcess::GaussMarkov(1e-3, 300.0);
  const ErrorModel accel = BuildAccelErrorModel(ac, d.specific_force_body);
  Matrix G1 = Matrix::Zero(9, 3);
  G1.middleRows(3, 3) = d.C_bn;
  const ErrorModel aug = AugmentProcessNoise(BuildNavErrorModel(op), G1, accel);
  const ErrorModel ins = BuildInsErrorModel(op, ac, GyroErrorConfig());
  ASSERT_EQ(aug.model.num_states(), 21);
  EXPECT_LE((aug.model.F - ins.model.F.topLeftCorner(21, 21)).cwiseAbs().maxCoeff(), 1e-15);
  const Matrix Wa = aug.model.G * aug.model.Qc * aug.model.G.transpose();
  const Matrix Wi = (ins.model.G * ins.model.Qc * ins.model.G.transpose()).topLeftCorner(21, 21);
  EXPECT_LE((Wa - Wi).cwiseAbs().maxCoeff(), 1e-12 * Wi.cwiseAbs().maxCoeff());
}

TEST(InsErrorModel, AveragedImuArrayHalvesTheWhiteNoise) {
  // Two identical IMUs averaged: the nav white-noise input equals one IMU with half the PSD.
  const InsOperatingPoint op = AtRest(45.0, 0.3);
  ImuErrorConfig imu{TacticalGradeAccelConfig(), TacticalGradeGyroConfig()};
  const ErrorModel two = BuildInsErrorModel(op, std::vector<ImuErrorConfig>{imu, imu});
  ASSERT_EQ(two.model.num_states(), 9 + 2 * 60);
  EXPECT_EQ(two.model.states.block(1).name, "imu1.accel");
  EXPECT_EQ(two.model.states.block(4).name, "imu2.gyro");
  EXPECT_EQ(two.model.noise_names[6], "imu2.accel.vrw.x");
  ImuErrorConfig half = imu;
  half.accel.white_noise_psd /= 2.0;
  half.gyro.white_noise_psd /= 2.0;
  const ErrorModel one = BuildInsErrorModel(op, half.accel, half.gyro);
  const Matrix W2 = (two.model.G * two.model.Qc * two.model.G.transpose()).topLeftCorner(9, 9);
  const Matrix W1 = (one.model.G * one.model.Qc * one.model.G.transpose()).topLeftCorner(9, 9);
  EXPECT_LE((W2 - W1).cwiseAbs().maxCoeff(), 1e-14 * W1.cwiseAbs().maxCoeff());
  // Coupling weight 1/2 for each IMU.
  EXPECT_LE(
      (two.model.F.block(0, 9, 9, 12) - 0.5 * one.model.F.block(0, 9, 9, 12)).cwiseAbs().maxCoeff(),
      1e-15);
}

TEST(InsErrorModel, RampGroupsAddRateStatesAfterTheParameters) {
  AccelErrorConfig ac;
  ac.bias = ParameterProcess::Ramp(1e-3, 1e-6, 1e-14);
  GyroErrorConfig gc;
  gc.drift_trend = ParameterProcess::RandomWalk(1e-9, 1e-20);
  const ErrorModel m = BuildInsErrorModel(AtRest(45.0), ac, gc);
  const LinearModel& L = m.model;
  ASSERT_EQ(L.num_states(), 72);
  EXPECT_EQ(L.states.block(1).size(), 15);
  EXPECT_EQ(L.states.name(21), "accel.b_A.x.rate");
  EXPECT_EQ(L.states.name(24), "gyro.b_g.x");
  const Eigen::Index rate = L.states.IndexOf("accel.b_A.y.rate");
  EXPECT_EQ(L.F(L.states.IndexOf("accel.b_A.y"), rate), 1.0);
  EXPECT_TRUE(L.F.col(rate).head(9).isZero(0.0));  // nav sees the value, not the rate
  EXPECT_DOUBLE_EQ(m.P0(rate, rate), 1e-12);
  // Noises: 3 ramp rates, 3 drift-trend walks, then 6 white noises.
  ASSERT_EQ(L.num_noises(), 12);
  EXPECT_EQ(L.noise_names[0], "accel.b_A.x.rate");
  EXPECT_EQ(L.noise_names[3], "gyro.b_gt.x");
  EXPECT_EQ(L.noise_names[6], "accel.vrw.x");
  EXPECT_DOUBLE_EQ(L.Qc(3, 3), 1e-20);
}

TEST(InsErrorModel, ValidationErrors) {
  EXPECT_THROW(ComputeNavDynamics(AtRest(90.0)), std::invalid_argument);
  EXPECT_THROW(ComputeNavDynamics(AtRest(-90.0)), std::invalid_argument);
  InsOperatingPoint op = AtRest(10.0);
  op.velocity_ned(1) = NAN;
  EXPECT_THROW(ComputeNavDynamics(op), std::invalid_argument);
  op = AtRest(10.0);
  op.height = -7e6;
  EXPECT_THROW(ComputeNavDynamics(op), std::invalid_argument);
  op = AtRest(10.0);
  op.specific_force_body = Eigen::Vector3d(0, INFINITY, 0);
  EXPECT_THROW(ComputeNavDynamics(op), std::invalid_argument);
  InsModelOptions bad;
  bad.earth_radius = 0.0;
  EXPECT_THROW(ComputeNavDynamics(AtRest(10.0), bad), std::invalid_argument);
  bad = InsModelOptions();
  bad.sigma0_velocity(2) = -1.0;
  EXPECT_THROW(BuildNavErrorModel(AtRest(10.0), bad), std::invalid_argument);
  EXPECT_THROW(BuildInsErrorModel(AtRest(10.0), std::vector<ImuErrorConfig>{}),
               std::invalid_argument);
  ImuErrorConfig imu;
  ImuErrorConfig broken;
  broken.gyro.drift = ParameterProcess::GaussMarkov(1e-5, 0.0);
  try {
    BuildInsErrorModel(AtRest(10.0), std::vector<ImuErrorConfig>{imu, broken});
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("IMU 2: gyro drift: tau"), std::string::npos) << e.what();
  }
}

// Each invalid field: IsValid false with a reason naming it, and every entry point throws
// InputError "InsModelOptions: <reason>".
TEST(InsErrorModel, OptionsIsValid) {
  std::string why = "unchanged";
  EXPECT_TRUE(InsModelOptions{}.IsValid(&why));
  EXPECT_EQ(why, "unchanged");
  const auto expect_invalid = [](const InsModelOptions& o, const std::string& field) {
    std::string reason;
    EXPECT_FALSE(o.IsValid(&reason)) << field;
    EXPECT_FALSE(o.IsValid(nullptr)) << field;
    EXPECT_EQ(reason.rfind(field, 0), 0u) << reason;
    const std::string expected = "InsModelOptions: " + reason;
    const auto expect_throw = [&](const auto& call) {
      try {
        call();
        ADD_FAILURE() << "no exception for " << field;
      } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), expected);
      }
    };
    expect_throw([&] { (void)ComputeNavDynamics(AtRest(10.0), o); });
    expect_throw([&] { (void)BuildNavErrorModel(AtRest(10.0), o); });
    expect_throw([&] {
      (void)BuildInsErrorModel(AtRest(10.0), TacticalGradeAccelConfig(),
                               TacticalGradeGyroConfig(), o);
    });
  };
  InsModelOptions o;
  o.earth_radius = -1.0;
  expect_invalid(o, "earth_radius");
  o.earth_radius = INFINITY;
  expect_invalid(o, "earth_radius");
  o = {};
  o.gravity = NAN;
  expect_invalid(o, "gravity");
  o = {};
  o.sigma0_position(0) = -1.0;
  expect_invalid(o, "sigma0_position");
  o = {};
  o.sigma0_velocity(1) = NAN;
  expect_invalid(o, "sigma0_velocity");
  o = {};
  o.sigma0_attitude(2) = -1e-9;
  expect_invalid(o, "sigma0_attitude");
  o = {};
  o.gravity = -5.0;  // <= 0: the default gravity model, valid
  EXPECT_TRUE(o.IsValid(nullptr));
}

}  // namespace
}  // namespace covprop
