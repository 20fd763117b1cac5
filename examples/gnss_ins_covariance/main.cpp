// The 69-state INS error model (9 navigation + 12 accelerometer + 48 gyroscope error states,
// a tactical-grade IMU at 45 deg latitude) propagated for 30 minutes at 100 Hz:
//   unaided  - P <- Phi P Phi' + Qd only: the errors grow without bound (Schuler-bounded
//              horizontal position grows with the gyro drift and random walks);
//   aided    - plus a GNSS position fix (sigma 2 m horizontal, 4 m vertical) every second,
//              Joseph-form update: the navigation errors stay bounded.
// Prints the position, velocity and attitude sigmas of both at a few times.

#include <cmath>
#include <cstdio>
#include <vector>

#include "covprop/models/ins_error_model.hpp"
#include "covprop/solvers/discretization.hpp"
#include "covprop/solvers/filter.hpp"

namespace {

// Datasheet figures to SI (local, so this file depends only on the model API).
constexpr double kDeg = 3.14159265358979323846 / 180.0;
double VrwToPsd(double m_per_s_per_sqrt_h) { return std::pow(m_per_s_per_sqrt_h / 60.0, 2); }
double ArwToPsd(double deg_per_sqrt_h) { return std::pow(deg_per_sqrt_h * kDeg / 60.0, 2); }
double DegPerHour(double x) { return x * kDeg / 3600.0; }

covprop::ErrorModel Ins69() {
  using namespace covprop;
  AccelErrorConfig accel;
  accel.bias = ParameterProcess::Constant(9.80665e-3);
  accel.scale_factor = ParameterProcess::Constant(300e-6);
  accel.misalignment = ParameterProcess::Constant(1e-4);
  accel.white_noise_psd = VrwToPsd(0.05);
  GyroErrorConfig gyro;
  gyro.drift = ParameterProcess::GaussMarkov(DegPerHour(1.0), 3600);
  gyro.scale_factor = ParameterProcess::Constant(100e-6);
  gyro.misalignment = ParameterProcess::Constant(1e-4);
  gyro.white_noise_psd = ArwToPsd(0.1);
  InsOperatingPoint op;
  op.latitude = 45.0 * M_PI / 180.0;
  InsModelOptions options;
  options.sigma0_position = Eigen::Vector3d(1, 1, 2);
  options.sigma0_velocity = Eigen::Vector3d(0.01, 0.01, 0.02);
  options.sigma0_attitude = Eigen::Vector3d(1e-4, 1e-4, 1e-3);
  return BuildInsErrorModel(op, accel, gyro, options);
}

double Rss(const covprop::Matrix& P, int first) {  // root of the sum of three variances
  return std::sqrt(P(first, first) + P(first + 1, first + 1) + P(first + 2, first + 2));
}

}  // namespace

int main() {
  const covprop::ErrorModel ins = Ins69();
  const covprop::LinearModel& m = ins.model;
  const double dt = 0.01;
  const int steps_per_fix = 100, minutes = 30;
  covprop::DiscretizationOptions dopt;
  dopt.method = covprop::DiscretizationOptions::Method::kAuto;
  const covprop::DiscretizationSummary d = covprop::Discretize(m, dt, dopt);
  if (d.status != covprop::Status::kSuccess) {
    std::fprintf(stderr, "discretization failed: %s\n", d.message.c_str());
    return 1;
  }
  covprop::Predictor predictor;
  predictor.Prepare(d.Phi, d.Qd);
  const Eigen::Index n = m.num_states();
  covprop::Matrix H = covprop::Matrix::Zero(3, n);  // position fix: r.N, r.E, r.D
  H.leftCols(3).setIdentity();
  covprop::Matrix R = covprop::Matrix::Zero(3, 3);
  R.diagonal() << 4.0, 4.0, 16.0;
  covprop::JosephUpdater updater;

  covprop::Matrix aided = ins.P0, unaided = ins.P0;
  std::printf("69-state INS, %s, dt = %g s, position fix every %g s\n",
              d.MethodName().c_str(), dt, dt * steps_per_fix);
  std::printf("%8s | %12s %12s %12s | %12s %12s %12s\n", "t [min]", "unaided r[m]", "v[m/s]",
              "psi[mrad]", "aided r[m]", "v[m/s]", "psi[mrad]");
  const long long steps = static_cast<long long>(minutes * 60 / dt);
  for (long long k = 1; k <= steps; ++k) {
    if (predictor.Predict(&unaided) != covprop::Status::kSuccess ||
        predictor.Predict(&aided) != covprop::Status::kSuccess) {
      std::fprintf(stderr, "the covariance overflowed at step %lld\n", k);
      return 1;
    }
    if (k % steps_per_fix == 0) {
      const covprop::UpdateSummary u = updater.Update(&aided, H, R);
      if (u.status != covprop::Status::kSuccess) {
        std::fprintf(stderr, "update failed: %s\n", u.message.c_str());
        return 1;
      }
    }
    if (k % static_cast<long long>(300 / dt) == 0 || k == 1)
      std::printf("%8.1f | %12.4g %12.4g %12.4g | %12.4g %12.4g %12.4g\n", k * dt / 60,
                  Rss(unaided, 0), Rss(unaided, 3), 1e3 * Rss(unaided, 6), Rss(aided, 0),
                  Rss(aided, 3), 1e3 * Rss(aided, 6));
  }
  return 0;
}
