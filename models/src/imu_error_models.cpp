#include "covprop/models/imu_error_models.hpp"
#include "covprop/core/error.hpp"
#include "covprop/models/internal/format.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace covprop {
namespace {

const char* const kAxis[3] = {"x", "y", "z"};

bool NonNegativeFinite(double v) { return std::isfinite(v) && v >= 0.0; }

void RequireFiniteVector(const Eigen::Vector3d& v, const char* what) {
  if (!v.allFinite()) throw InputError(std::string(what) + " has a non-finite entry");
}

/// One group: its process and the parameter indices (within the 12 or 48) it covers.
struct Group {
  const char* name;
  const ParameterProcess* process;
  std::vector<int> indices;
};

/// Builds the parameter-process part of a sensor model: parameters first (in parameter order),
/// then one rate state per ramp parameter, in parameter order. F, G, Qc and P0 as documented in
/// the header; the caller adds outputs and extra couplings.
ErrorModel BuildParameterModel(const std::vector<std::string>& parameter_names,
                               const std::vector<Group>& groups, const std::string& block_name,
                               std::vector<int>* rate_state_of_parameter) {
  const int np = static_cast<int>(parameter_names.size());
  std::vector<const ParameterProcess*> process_of(static_cast<size_t>(np), nullptr);
  for (const Group& g : groups)
    for (int i : g.indices) process_of[static_cast<size_t>(i)] = g.process;
  std::vector<std::string> names = parameter_names;
  rate_state_of_parameter->assign(static_cast<size_t>(np), -1);
  for (int i = 0; i < np; ++i) {
    if (process_of[static_cast<size_t>(i)]->kind == ParameterProcessKind::kRandomRamp) {
      (*rate_state_of_parameter)[static_cast<size_t>(i)] = static_cast<int>(names.size());
      names.push_back(parameter_names[static_cast<size_t>(i)] + ".rate");
    }
  }
  const Eigen::Index n = static_cast<Eigen::Index>(names.size());
  ErrorModel out;
  out.model.states.AddBlock(block_name, names);
  out.model.F = Matrix::Zero(n, n);
  out.P0 = Matrix::Zero(n, n);
  // Noise columns: one per driven state, in state order.
  std::vector<std::pair<Eigen::Index, double>> driven;  // (state, Qc)
  for (int i = 0; i < np; ++i) {
    const ParameterProcess& p = *process_of[static_cast<size_t>(i)];
    out.P0(i, i) = p.sigma0 * p.sigma0;
    switch (p.kind) {
      case ParameterProcessKind::kRandomConstant:
        break;
      case ParameterProcessKind::kRandomWalk:
        driven.emplace_back(i, p.q);
        break;
      case ParameterProcessKind::kGaussMarkov:
        out.model.F(i, i) = -1.0 / p.tau;
        driven.emplace_back(i, 2.0 * p.sigma * p.sigma / p.tau);
        break;
      case ParameterProcessKind::kRandomRamp: {
        const int r = (*rate_state_of_parameter)[static_cast<size_t>(i)];
        out.model.F(i, r) = 1.0;
        out.P0(r, r) = p.sigma0_rate * p.sigma0_rate;
        break;
      }
    }
  }
  for (int i = 0; i < np; ++i) {
    const int r = (*rate_state_of_parameter)[static_cast<size_t>(i)];
    if (r >= 0) driven.emplace_back(r, process_of[static_cast<size_t>(i)]->q);
  }
  std::sort(driven.begin(), driven.end());
  const Eigen::Index m = static_cast<Eigen::Index>(driven.size());
  out.model.G = Matrix::Zero(n, m);
  out.model.Qc = Matrix::Zero(m, m);
  for (Eigen::Index k = 0; k < m; ++k) {
    out.model.G(driven[static_cast<size_t>(k)].first, k) = 1.0;
    out.model.Qc(k, k) = driven[static_cast<size_t>(k)].second;
    out.model.noise_names.push_back(
        block_name + "." + names[static_cast<size_t>(driven[static_cast<size_t>(k)].first)]);
  }
  return out;
}

/// Adds the three outputs `<block>.<prefix>.{x,y,z}` = S x (S padded with zeros for the rate
/// states) with R = psd I.
void AddSensorOutputs(ErrorModel* m, const Matrix& S, double psd, const std::string& block_name,
                      const std::string& prefix) {
  const Eigen::Index n = m->model.num_states();
  m->model.H = Matrix::Zero(3, n);
  m->model.H.leftCols(S.cols()) = S;
  m->model.R = psd * Matrix::Identity(3, 3);
  m->model.output_names.clear();
  for (const char* a : kAxis) m->model.output_names.push_back(block_name + "." + prefix + "." + a);
}

void RequireValid(bool ok, const std::string& why, const std::string& what) {
  if (!ok) throw InputError(what + ": " + why);
}

}  // namespace

const char* ToString(ParameterProcessKind kind) {
  switch (kind) {
    case ParameterProcessKind::kRandomConstant:
      return "random_constant";
    case ParameterProcessKind::kRandomWalk:
      return "random_walk";
    case ParameterProcessKind::kGaussMarkov:
      return "gauss_markov";
    case ParameterProcessKind::kRandomRamp:
      return "random_ramp";
  }
  return "unknown";
}

bool FromString(const std::string& text, ParameterProcessKind* kind) {
  for (ParameterProcessKind k :
       {ParameterProcessKind::kRandomConstant, ParameterProcessKind::kRandomWalk,
        ParameterProcessKind::kGaussMarkov, ParameterProcessKind::kRandomRamp}) {
    if (text == ToString(k)) {
      if (kind != nullptr) *kind = k;
      return true;
    }
  }
  return false;
}

bool ParameterProcess::IsValid(std::string* error) const {
  if (!NonNegativeFinite(sigma0)) return Invalid(error, "sigma0 must be finite and >= 0");
  switch (kind) {
    case ParameterProcessKind::kRandomConstant:
      return true;
    case ParameterProcessKind::kRandomWalk:
      if (!NonNegativeFinite(q)) return Invalid(error, "q must be finite and >= 0");
      return true;
    case ParameterProcessKind::kGaussMarkov:
      if (!(std::isfinite(sigma) && sigma > 0.0))
        return Invalid(error, "sigma must be finite and > 0");
      if (!(std::isfinite(tau) && tau > 0.0)) return Invalid(error, "tau must be finite and > 0");
      return true;
    case ParameterProcessKind::kRandomRamp:
      if (!NonNegativeFinite(q)) return Invalid(error, "q must be finite and >= 0");
      if (!NonNegativeFinite(sigma0_rate))
        return Invalid(error, "sigma0_rate must be finite and >= 0");
      return true;
  }
  return Invalid(error, "unknown process kind");
}

ParameterProcess ParameterProcess::Constant(double sigma0) {
  ParameterProcess p;
  p.kind = ParameterProcessKind::kRandomConstant;
  p.sigma0 = sigma0;
  return p;
}

ParameterProcess ParameterProcess::RandomWalk(double sigma0, double q) {
  ParameterProcess p;
  p.kind = ParameterProcessKind::kRandomWalk;
  p.sigma0 = sigma0;
  p.q = q;
  return p;
}

ParameterProcess ParameterProcess::GaussMarkov(double sigma, double tau) {
  ParameterProcess p;
  p.kind = ParameterProcessKind::kGaussMarkov;
  p.sigma0 = sigma;
  p.sigma = sigma;
  p.tau = tau;
  return p;
}

ParameterProcess ParameterProcess::Ramp(double sigma0, double sigma0_rate, double q) {
  ParameterProcess p;
  p.kind = ParameterProcessKind::kRandomRamp;
  p.sigma0 = sigma0;
  p.sigma0_rate = sigma0_rate;
  p.q = q;
  return p;
}

namespace {
bool CheckGroup(const ParameterProcess& p, const char* name, std::string* error) {
  std::string reason;
  if (!p.IsValid(&reason)) return Invalid(error, std::string(name) + ": " + reason);
  return true;
}
}  // namespace

bool AccelErrorConfig::IsValid(std::string* error) const {
  if (!CheckGroup(bias, "bias", error) || !CheckGroup(scale_factor, "scale_factor", error) ||
      !CheckGroup(misalignment, "misalignment", error) ||
      !CheckGroup(nonlinearity, "nonlinearity", error))
    return false;
  if (!NonNegativeFinite(white_noise_psd))
    return Invalid(error, "white_noise_psd must be finite and >= 0");
  return true;
}

bool GyroErrorConfig::IsValid(std::string* error) const {
  if (!CheckGroup(drift, "drift", error) || !CheckGroup(scale_factor, "scale_factor", error) ||
      !CheckGroup(misalignment, "misalignment", error) ||
      !CheckGroup(mass_unbalance, "mass_unbalance", error) ||
      !CheckGroup(compliance, "compliance", error) ||
      !CheckGroup(torquer_nonlinearity, "torquer_nonlinearity", error) ||
      !CheckGroup(drift_trend, "drift_trend", error) ||
      !CheckGroup(unbalance_trend, "unbalance_trend", error))
    return false;
  if (!NonNegativeFinite(white_noise_psd))
    return Invalid(error, "white_noise_psd must be finite and >= 0");
  return true;
}

bool ImuErrorConfig::IsValid(std::string* error) const {
  std::string reason;
  if (!accel.IsValid(&reason)) return Invalid(error, "accel " + reason);
  if (!gyro.IsValid(&reason)) return Invalid(error, "gyro " + reason);
  return true;
}


std::vector<std::string> AccelParameterNames() {
  return {"b_A.x",   "b_A.y",   "b_A.z",  "h_A.S1", "h_A.d12", "h_A.S2",
          "h_A.d13", "h_A.d23", "h_A.S3", "k_A.x",  "k_A.y",   "k_A.z"};
}

std::vector<std::string> GyroParameterNames() {
  std::vector<std::string> names;
  for (const char* a : kAxis) names.push_back(std::string("b_g.") + a);
  for (const char* r : kAxis)
    for (const char* c : kAxis) names.push_back(std::string("h_g.") + r + c);
  for (const char* r : kAxis)
    for (const char* c : kAxis) names.push_back(std::string("U_g.") + r + c);
  const char* const k_cols[6] = {"xx", "yy", "zz", "xy", "xz", "yz"};
  for (const char* r : kAxis)
    for (const char* c : k_cols) names.push_back(std::string("K_g.") + r + "." + c);
  for (const char* a : kAxis) names.push_back(std::string("T_g.") + a);
  for (const char* a : kAxis) names.push_back(std::string("b_gt.") + a);
  for (const char* a : kAxis) names.push_back(std::string("U_gt.") + a);
  return names;
}

Matrix AccelSensitivity(const Eigen::Vector3d& beta) {
  RequireFiniteVector(beta, "specific force");
  Matrix S = Matrix::Zero(3, kAccelParameterCount);
  S.leftCols(3).setIdentity();                                  // b_A
  S(0, 3) = beta(0);                                            // S1
  S(0, 4) = beta(1);                                            // d12
  S(1, 5) = beta(1);                                            // S2
  S(0, 6) = beta(2);                                            // d13
  S(1, 7) = beta(2);                                            // d23
  S(2, 8) = beta(2);                                            // S3
  for (int i = 0; i < 3; ++i) S(i, 9 + i) = beta(i) * beta(i);  // k_A
  return S;
}

Matrix GyroSensitivity(const Eigen::Vector3d& omega, const Eigen::Vector3d& gravity, double t) {
  RequireFiniteVector(omega, "angular rate");
  RequireFiniteVector(gravity, "gravity");
  if (!std::isfinite(t)) throw InputError("time t is not finite");
  const double norm = gravity.norm();
  if (!(norm > 0.0)) throw InputError("gravity vector is zero (no direction)");
  const Eigen::Vector3d b = gravity / norm;
  const double b2[6] = {b(0) * b(0), b(1) * b(1), b(2) * b(2),
                        b(0) * b(1), b(0) * b(2), b(1) * b(2)};
  Matrix S = Matrix::Zero(3, kGyroParameterCount);
  for (int i = 0; i < 3; ++i) {
    S(i, i) = 1.0;                                               // b_g
    for (int j = 0; j < 3; ++j) S(i, 3 + 3 * i + j) = omega(j);  // h_g row-major
    for (int j = 0; j < 3; ++j) S(i, 12 + 3 * i + j) = b(j);     // U_g row-major
    for (int c = 0; c < 6; ++c) S(i, 21 + 6 * i + c) = b2[c];    // K_g row i
    S(i, 39 + i) = std::abs(omega(i));                           // T_g
    S(i, 42 + i) = t;                                            // b_gt
    S(i, 45 + i) = t * b(i);                                     // U_gt
  }
  return S;
}

ErrorModel BuildAccelErrorModel(const AccelErrorConfig& config,
                                const Eigen::Vector3d& specific_force,
                                const std::string& block_name) {
  std::string why;
  RequireValid(config.IsValid(&why), why, "accelerometer config");
  const Matrix S = AccelSensitivity(specific_force);
  const std::vector<Group> groups = {{"bias", &config.bias, {0, 1, 2}},
                                     {"scale_factor", &config.scale_factor, {3, 5, 8}},
                                     {"misalignment", &config.misalignment, {4, 6, 7}},
                                     {"nonlinearity", &config.nonlinearity, {9, 10, 11}}};
  std::vector<int> rates;
  ErrorModel m = BuildParameterModel(AccelParameterNames(), groups, block_name, &rates);
  AddSensorOutputs(&m, S, config.white_noise_psd, block_name, "Delta");
  m.model.Validate();
  return m;
}

ErrorModel BuildGyroErrorModel(const GyroErrorConfig& config, const Eigen::Vector3d& angular_rate,
                               const Eigen::Vector3d& gravity, const std::string& block_name) {
  std::string why;
  RequireValid(config.IsValid(&why), why, "gyroscope config");
  const Matrix S = GyroSensitivity(angular_rate, gravity, 0.0);
  std::vector<int> all(18);
  for (int k = 0; k < 18; ++k) all[static_cast<size_t>(k)] = 21 + k;
  std::vector<int> unbalance(9);
  for (int k = 0; k < 9; ++k) unbalance[static_cast<size_t>(k)] = 12 + k;
  const std::vector<Group> groups = {
      {"drift", &config.drift, {0, 1, 2}},
      {"scale_factor", &config.scale_factor, {3, 7, 11}},
      {"misalignment", &config.misalignment, {4, 5, 6, 8, 9, 10}},
      {"mass_unbalance", &config.mass_unbalance, unbalance},
      {"compliance", &config.compliance, all},
      {"torquer_nonlinearity", &config.torquer_nonlinearity, {39, 40, 41}},
      {"drift_trend", &config.drift_trend, {42, 43, 44}},
      {"unbalance_trend", &config.unbalance_trend, {45, 46, 47}}};
  std::vector<int> rates;
  ErrorModel m = BuildParameterModel(GyroParameterNames(), groups, block_name, &rates);
  // Trends as ramps: b_g.i grows at b_gt.i, U_g.ii at U_gt.i.
  for (int i = 0; i < 3; ++i) {
    m.model.F(i, 42 + i) += 1.0;
    m.model.F(12 + 4 * i, 45 + i) += 1.0;
  }
  AddSensorOutputs(&m, S, config.white_noise_psd, block_name, "eps");
  m.model.Validate();
  return m;
}

AccelErrorConfig TacticalGradeAccelConfig() {
  using namespace units;
  AccelErrorConfig c;
  c.bias = ParameterProcess::Constant(MilliGToMetersPerSecondSquared(1.0));
  c.scale_factor = ParameterProcess::Constant(PpmToUnitless(300.0));
  c.misalignment = ParameterProcess::Constant(100e-6);
  // 10 µg/g²: Delta = k beta² with beta in m/s², so k = 10e-6 g / g² = 10e-6 / g (s²/m).
  c.nonlinearity = ParameterProcess::Constant(10e-6 / kStandardGravity);
  c.white_noise_psd = RandomWalkQc(VelocityRandomWalkToSI(0.05));
  return c;
}

GyroErrorConfig TacticalGradeGyroConfig() {
  using namespace units;
  GyroErrorConfig c;
  c.drift = ParameterProcess::Constant(DegPerHourToRadPerSecond(1.0));
  c.scale_factor = ParameterProcess::Constant(PpmToUnitless(100.0));
  c.misalignment = ParameterProcess::Constant(100e-6);
  c.mass_unbalance = ParameterProcess::Constant(DegPerHourToRadPerSecond(1.0));
  c.compliance = ParameterProcess::Constant(DegPerHourToRadPerSecond(0.1));
  c.torquer_nonlinearity = ParameterProcess::Constant(PpmToUnitless(10.0));
  c.drift_trend = ParameterProcess::Constant(DegPerHourToRadPerSecond(0.1) / 3600.0);
  c.unbalance_trend = ParameterProcess::Constant(DegPerHourToRadPerSecond(0.01) / 3600.0);
  c.white_noise_psd = AngleRandomWalkQc(0.1);
  return c;
}

}  // namespace covprop
