#include "covprop/models/ins_error_model.hpp"
#include "covprop/core/error.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace covprop {
namespace {

using units::kStandardGravity;

void RequireFinite(double v, const char* what) {
  if (!std::isfinite(v)) throw InputError(std::string(what) + " is not finite");
}

void RequireFinite(const Eigen::Vector3d& v, const char* what) {
  if (!v.allFinite()) throw InputError(std::string(what) + " has a non-finite entry");
}

/// The sensor part of one IMU, without outputs (they are consumed by the coupling).
LinearModel WithoutOutputs(LinearModel m) {
  m.H = Matrix::Zero(0, m.num_states());
  m.R = Matrix::Zero(0, 0);
  m.output_names.clear();
  return m;
}

Matrix BlockDiag(const Matrix& a, const Matrix& b) {
  Matrix out = Matrix::Zero(a.rows() + b.rows(), a.cols() + b.cols());
  out.topLeftCorner(a.rows(), a.cols()) = a;
  out.bottomRightCorner(b.rows(), b.cols()) = b;
  return out;
}

}  // namespace

std::vector<std::string> NavStateNames() {
  return {"r.N", "r.E", "r.D", "v.N", "v.E", "v.D", "psi.N", "psi.E", "psi.D"};
}

Eigen::Matrix3d BodyToNed(double roll, double pitch, double yaw) {
  RequireFinite(roll, "roll");
  RequireFinite(pitch, "pitch");
  RequireFinite(yaw, "yaw");
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Matrix3d CrossProductMatrix(const Eigen::Vector3d& a) {
  Eigen::Matrix3d m;
  m << 0.0, -a(2), a(1), a(2), 0.0, -a(0), -a(1), a(0), 0.0;
  return m;
}

bool InsModelOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!(std::isfinite(earth_radius) && earth_radius > 0.0))
    return fail("earth_radius must be finite and > 0");
  if (!std::isfinite(gravity)) return fail("gravity is not finite");
  const std::pair<const Eigen::Vector3d*, const char*> sigmas[] = {
      {&sigma0_position, "sigma0_position"},
      {&sigma0_velocity, "sigma0_velocity"},
      {&sigma0_attitude, "sigma0_attitude"}};
  for (const auto& [v, name] : sigmas) {
    if (!v->allFinite()) return fail(std::string(name) + " has a non-finite entry");
    if ((v->array() < 0.0).any()) return fail(std::string(name) + " is negative");
  }
  return true;
}

NavDynamics ComputeNavDynamics(const InsOperatingPoint& op, const InsModelOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("InsModelOptions: " + why);
  RequireFinite(op.latitude, "latitude");
  RequireFinite(op.height, "height");
  RequireFinite(op.velocity_ned, "velocity_ned");
  RequireFinite(op.attitude, "attitude");
  if (std::abs(op.latitude) >= 0.5 * M_PI - 1e-9)
    throw InputError(
        "latitude must satisfy |L| < pi/2 (the NED frame is singular at "
        "the poles)");
  NavDynamics d;
  d.radius = options.earth_radius + op.height;
  if (!(d.radius > 0.0)) throw InputError("earth_radius + height must be > 0");
  d.gravity = options.gravity > 0.0
                  ? options.gravity
                  : kStandardGravity * std::pow(options.earth_radius / d.radius, 2);
  const double L = op.latitude, R = d.radius, g = d.gravity;
  const Eigen::Vector3d& v = op.velocity_ned;
  d.C_bn = BodyToNed(op.attitude(0), op.attitude(1), op.attitude(2));
  d.earth_rate_ned = kEarthRate * Eigen::Vector3d(std::cos(L), 0.0, -std::sin(L));
  d.transport_rate_ned = options.transport_rate
                             ? Eigen::Vector3d(v(1) / R, -v(0) / R, -v(1) * std::tan(L) / R)
                             : Eigen::Vector3d::Zero();
  const Eigen::Vector3d& W = d.earth_rate_ned;
  const Eigen::Vector3d& rho = d.transport_rate_ned;
  const Eigen::Vector3d gravity_ned(0.0, 0.0, g);
  if (op.specific_force_body) {
    RequireFinite(*op.specific_force_body, "specific_force_body");
    d.specific_force_body = *op.specific_force_body;
    d.specific_force_ned = d.C_bn * d.specific_force_body;
  } else {
    // Unaccelerated flight: 0 = f + g - (2Ω + ρ) × v.
    d.specific_force_ned = -gravity_ned + (2.0 * W + rho).cross(v);
    d.specific_force_body = d.C_bn.transpose() * d.specific_force_ned;
  }
  if (op.angular_rate_body) {
    RequireFinite(*op.angular_rate_body, "angular_rate_body");
    d.angular_rate_body = *op.angular_rate_body;
  } else {
    d.angular_rate_body = d.C_bn.transpose() * (W + rho);
  }
  d.gravity_body = d.C_bn.transpose() * gravity_ned;

  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  d.F_nav = Matrix::Zero(9, 9);
  d.F_nav.block<3, 3>(0, 0) = -CrossProductMatrix(rho);
  d.F_nav.block<3, 3>(0, 3) = I;
  d.F_nav.block<3, 3>(3, 0) = (g / R) * Eigen::Vector3d(-1.0, -1.0, 2.0).asDiagonal();
  d.F_nav.block<3, 3>(3, 3) = -CrossProductMatrix(2.0 * W + rho);
  d.F_nav.block<3, 3>(3, 6) = CrossProductMatrix(d.specific_force_ned);
  d.F_nav.block<3, 3>(6, 6) = -CrossProductMatrix(W + rho);
  d.F_accel = Matrix::Zero(9, kAccelParameterCount);
  d.F_accel.middleRows(3, 3) = d.C_bn * AccelSensitivity(d.specific_force_body);
  d.F_gyro = Matrix::Zero(9, kGyroParameterCount);
  d.F_gyro.middleRows(6, 3) = -d.C_bn * GyroSensitivity(d.angular_rate_body, d.gravity_body, 0.0);
  return d;
}

ErrorModel BuildNavErrorModel(const InsOperatingPoint& op, const InsModelOptions& options) {
  const NavDynamics d = ComputeNavDynamics(op, options);
  ErrorModel out;
  out.model.states.AddBlock("nav", NavStateNames());
  out.model.F = d.F_nav;
  out.model.G = Matrix::Zero(9, 0);
  out.model.Qc = Matrix::Zero(0, 0);
  out.model.H = Matrix::Zero(0, 9);
  out.model.R = Matrix::Zero(0, 0);
  Vector sig(9);
  sig << options.sigma0_position, options.sigma0_velocity, options.sigma0_attitude;
  out.P0 = sig.array().square().matrix().asDiagonal();
  out.model.Validate();
  return out;
}

ErrorModel BuildInsErrorModel(const InsOperatingPoint& op, const std::vector<ImuErrorConfig>& imus,
                              const InsModelOptions& options) {
  if (imus.empty()) throw InputError("BuildInsErrorModel needs at least one IMU");
  const bool several = imus.size() > 1;
  for (size_t k = 0; k < imus.size(); ++k) {
    std::string why;
    if (!imus[k].IsValid(&why))
      throw InputError("IMU " + std::to_string(k + 1) + ": " + why);
  }
  const NavDynamics d = ComputeNavDynamics(op, options);
  ErrorModel nav = BuildNavErrorModel(op, options);
  LinearModel model = nav.model;
  Matrix P0 = nav.P0;
  const double w = 1.0 / static_cast<double>(imus.size());
  struct Placed {
    Eigen::Index accel_offset, gyro_offset;
    std::string accel_block, gyro_block;
  };
  std::vector<Placed> placed;
  for (size_t k = 0; k < imus.size(); ++k) {
    const std::string prefix = several ? "imu" + std::to_string(k + 1) + "." : "";
    Placed p{0, 0, prefix + "accel", prefix + "gyro"};
    ErrorModel a = BuildAccelErrorModel(imus[k].accel, d.specific_force_body, p.accel_block);
    ErrorModel gy =
        BuildGyroErrorModel(imus[k].gyro, d.angular_rate_body, d.gravity_body, p.gyro_block);
    p.accel_offset = model.num_states();
    model = Stack(model, WithoutOutputs(a.model));
    P0 = BlockDiag(P0, a.P0);
    p.gyro_offset = model.num_states();
    model = Stack(model, WithoutOutputs(gy.model));
    P0 = BlockDiag(P0, gy.P0);
    // Eq. 4.81 coupling: the nav errors see the (averaged) sensor errors.
    model.F.block(3, p.accel_offset, 3, kAccelParameterCount) += w * d.F_accel.middleRows(3, 3);
    model.F.block(6, p.gyro_offset, 3, kGyroParameterCount) += w * d.F_gyro.middleRows(6, 3);
    placed.push_back(p);
  }
  // White sensor noises: VRW drives v through C_b^n, ARW drives psi through -C_b^n.
  const Eigen::Index n = model.num_states();
  const Eigen::Index m0 = model.num_noises();
  const Eigen::Index m = m0 + 6 * static_cast<Eigen::Index>(imus.size());
  Matrix G = Matrix::Zero(n, m);
  G.leftCols(m0) = model.G;
  Matrix Qc = Matrix::Zero(m, m);
  Qc.topLeftCorner(m0, m0) = model.Qc;
  const char* const axis[3] = {"x", "y", "z"};
  Eigen::Index col = m0;
  for (size_t k = 0; k < imus.size(); ++k) {
    for (int i = 0; i < 3; ++i, ++col) {
      G.block(3, col, 3, 1) = w * d.C_bn.col(i);
      Qc(col, col) = imus[k].accel.white_noise_psd;
      model.noise_names.push_back(placed[k].accel_block + ".vrw." + axis[i]);
    }
    for (int i = 0; i < 3; ++i, ++col) {
      G.block(6, col, 3, 1) = -w * d.C_bn.col(i);
      Qc(col, col) = imus[k].gyro.white_noise_psd;
      model.noise_names.push_back(placed[k].gyro_block + ".arw." + axis[i]);
    }
  }
  model.G = std::move(G);
  model.Qc = std::move(Qc);
  model.Validate();
  return {std::move(model), std::move(P0)};
}

ErrorModel BuildInsErrorModel(const InsOperatingPoint& op, const AccelErrorConfig& accel,
                              const GyroErrorConfig& gyro, const InsModelOptions& options) {
  return BuildInsErrorModel(op, std::vector<ImuErrorConfig>{ImuErrorConfig{accel, gyro}}, options);
}

}  // namespace covprop
