#include "covprop/models/augmentation.hpp"
#include "covprop/core/error.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "covprop/core/internal/symmetric.hpp"
#include "covprop/core/internal/validation.hpp"

namespace covprop {
namespace {

std::string Size(const Matrix& m) {
  return std::to_string(m.rows()) + "x" + std::to_string(m.cols());
}

Matrix BlockDiag(const Matrix& a, const Matrix& b) {
  Matrix out = Matrix::Zero(a.rows() + b.rows(), a.cols() + b.cols());
  out.topLeftCorner(a.rows(), a.cols()) = a;
  out.bottomRightCorner(b.rows(), b.cols()) = b;
  return out;
}

void RequireFiniteMatrix(const Matrix& m, const char* what) {
  if (!m.allFinite()) throw InputError(std::string(what) + " has a non-finite entry");
}

/// The filter without its outputs (they become the coloured noise).
LinearModel StatesOnly(const LinearModel& m) {
  LinearModel out = m;
  out.H = Matrix::Zero(0, m.num_states());
  out.R = Matrix::Zero(0, 0);
  out.output_names.clear();
  return out;
}

std::string Prefixed(const std::string& prefix, const std::string& name) {
  return prefix.empty() ? name : prefix + "." + name;
}

Eigen::Index NoiseIndex(const LinearModel& m, const std::string& name) {
  for (size_t k = 0; k < m.noise_names.size(); ++k)
    if (m.noise_names[k] == name) return static_cast<Eigen::Index>(k);
  throw InputError("the system has no noise named '" + name + "'");
}

Eigen::Index OutputIndex(const LinearModel& m, const std::string& name) {
  for (size_t k = 0; k < m.output_names.size(); ++k)
    if (m.output_names[k] == name) return static_cast<Eigen::Index>(k);
  throw InputError("the system has no output named '" + name + "'");
}

void RequireP0(const ErrorModel& m, const char* what) {
  const Eigen::Index n = m.model.num_states();
  if (m.P0.rows() != n || m.P0.cols() != n)
    throw InputError(std::string(what) + " P0 is " + Size(m.P0) + ", the model has " +
                                std::to_string(n) + " states");
}

ErrorModel WithP0(LinearModel model, const ErrorModel& a, const ErrorModel& b) {
  RequireP0(a, "system");
  RequireP0(b, "filter");
  return {std::move(model), BlockDiag(a.P0, b.P0)};
}

}  // namespace

LinearModel AugmentProcessNoise(const LinearModel& system, const Matrix& input,
                                const LinearModel& filter, const std::string& prefix) {
  system.Validate();
  filter.Validate();
  const Eigen::Index n = system.num_states(), p = filter.num_outputs();
  if (p == 0) throw InputError("the shaping filter has no outputs (H_s is empty)");
  if (input.rows() != n || input.cols() != p)
    throw InputError("the noise input matrix is " + Size(input) + ", needs " +
                                std::to_string(n) + "x" + std::to_string(p) +
                                " (system states x filter outputs)");
  RequireFiniteMatrix(input, "the noise input matrix");
  // Stack() names, prefixes and checks clashes; then the coupling block and the white part.
  LinearModel out = Stack(system, StatesOnly(filter), prefix);
  const Eigen::Index ns = filter.num_states();
  out.F.block(0, n, n, ns) = input * filter.H;
  if (!filter.R.isZero(0.0)) {
    // The white part v_s of the coloured noise enters like w1 itself, through G_1.
    const Eigen::Index m = out.num_noises();
    Matrix G = Matrix::Zero(n + ns, m + p);
    G.leftCols(m) = out.G;
    G.block(0, m, n, p) = input;
    Matrix Qc = BlockDiag(out.Qc, filter.R);
    // Keep the order w, v_s, w_s of the header: move the v_s columns before the filter's.
    const Eigen::Index mw = system.num_noises(), mf = filter.num_noises();
    Eigen::PermutationMatrix<Eigen::Dynamic> perm(m + p);
    for (Eigen::Index k = 0; k < mw; ++k) perm.indices()(k) = static_cast<int>(k);
    for (Eigen::Index k = 0; k < mf; ++k) perm.indices()(mw + k) = static_cast<int>(mw + p + k);
    for (Eigen::Index k = 0; k < p; ++k) perm.indices()(m + k) = static_cast<int>(mw + k);
    out.G = G * perm.transpose();
    out.Qc = perm * Qc * perm.transpose();
    std::vector<std::string> names(out.noise_names.begin(), out.noise_names.begin() + mw);
    for (const std::string& o : filter.output_names) names.push_back(Prefixed(prefix, o));
    names.insert(names.end(), out.noise_names.begin() + mw, out.noise_names.end());
    out.noise_names = std::move(names);
  }
  out.Validate();
  return out;
}

LinearModel AugmentColouredProcessNoise(const LinearModel& system,
                                        const std::vector<std::string>& coloured_noises,
                                        const LinearModel& filter, const std::string& prefix) {
  system.Validate();
  filter.Validate();
  const Eigen::Index p = filter.num_outputs();
  if (static_cast<Eigen::Index>(coloured_noises.size()) != p)
    throw InputError(std::to_string(coloured_noises.size()) +
                                " coloured noises named, the filter has " + std::to_string(p) +
                                " outputs");
  std::vector<Eigen::Index> cols;
  std::vector<bool> coloured(static_cast<size_t>(system.num_noises()), false);
  for (const std::string& name : coloured_noises) {
    const Eigen::Index c = NoiseIndex(system, name);
    if (coloured[static_cast<size_t>(c)])
      throw InputError("noise '" + name + "' is named twice");
    coloured[static_cast<size_t>(c)] = true;
    cols.push_back(c);
  }
  std::vector<Eigen::Index> keep;
  for (Eigen::Index k = 0; k < system.num_noises(); ++k)
    if (!coloured[static_cast<size_t>(k)]) keep.push_back(k);
  for (Eigen::Index c : cols)
    for (Eigen::Index k : keep)
      if (system.Qc(c, k) != 0.0)
        throw InputError("coloured noise '" +
                                    system.noise_names[static_cast<size_t>(c)] +
                                    "' is correlated in Qc with the white noise '" +
                                    system.noise_names[static_cast<size_t>(k)] + "'");
  const Eigen::Index n = system.num_states();
  Matrix G1(n, p);
  for (Eigen::Index j = 0; j < p; ++j) G1.col(j) = system.G.col(cols[static_cast<size_t>(j)]);
  LinearModel reduced = system;
  const Eigen::Index mk = static_cast<Eigen::Index>(keep.size());
  reduced.G = Matrix(n, mk);
  reduced.Qc = Matrix(mk, mk);
  reduced.noise_names.clear();
  for (Eigen::Index a = 0; a < mk; ++a) {
    reduced.G.col(a) = system.G.col(keep[static_cast<size_t>(a)]);
    for (Eigen::Index b = 0; b < mk; ++b)
      reduced.Qc(a, b) = system.Qc(keep[static_cast<size_t>(a)], keep[static_cast<size_t>(b)]);
    reduced.noise_names.push_back(
        system.noise_names[static_cast<size_t>(keep[static_cast<size_t>(a)])]);
  }
  return AugmentProcessNoise(reduced, G1, filter, prefix);
}

LinearModel AugmentMeasurementNoise(const LinearModel& system, const Matrix& output_map,
                                    const LinearModel& filter, const std::string& prefix) {
  system.Validate();
  filter.Validate();
  const Eigen::Index p = system.num_outputs(), ps = filter.num_outputs();
  if (p == 0) throw InputError("the system has no outputs (H is empty)");
  if (ps == 0) throw InputError("the shaping filter has no outputs (H_s is empty)");
  if (output_map.rows() != p || output_map.cols() != ps)
    throw InputError("the output map is " + Size(output_map) + ", needs " +
                                std::to_string(p) + "x" + std::to_string(ps) +
                                " (system outputs x filter outputs)");
  RequireFiniteMatrix(output_map, "the output map");
  const Eigen::Index n = system.num_states();
  LinearModel out = Stack(system, StatesOnly(filter), prefix);
  out.H = Matrix::Zero(p, n + filter.num_states());
  out.H.leftCols(n) = system.H;
  out.H.rightCols(filter.num_states()) = output_map * filter.H;
  out.R = system.R + output_map * filter.R * output_map.transpose();
  Symmetrize(&out.R);  // exact symmetry for Validate()
  out.output_names = system.output_names;
  out.Validate();
  return out;
}

LinearModel AugmentMeasurementNoise(const LinearModel& system,
                                    const std::vector<std::string>& outputs,
                                    const LinearModel& filter, const std::string& prefix) {
  system.Validate();
  filter.Validate();
  const Eigen::Index ps = filter.num_outputs();
  if (static_cast<Eigen::Index>(outputs.size()) != ps)
    throw InputError(std::to_string(outputs.size()) + " system outputs named, the " +
                                "filter has " + std::to_string(ps) + " outputs");
  Matrix E = Matrix::Zero(system.num_outputs(), ps);
  for (Eigen::Index j = 0; j < ps; ++j)
    E(OutputIndex(system, outputs[static_cast<size_t>(j)]), j) = 1.0;
  return AugmentMeasurementNoise(system, E, filter, prefix);
}

ErrorModel AugmentProcessNoise(const ErrorModel& system, const Matrix& input,
                               const ErrorModel& filter, const std::string& prefix) {
  return WithP0(AugmentProcessNoise(system.model, input, filter.model, prefix), system, filter);
}

ErrorModel AugmentColouredProcessNoise(const ErrorModel& system,
                                       const std::vector<std::string>& coloured_noises,
                                       const ErrorModel& filter, const std::string& prefix) {
  return WithP0(AugmentColouredProcessNoise(system.model, coloured_noises, filter.model, prefix),
                system, filter);
}

ErrorModel AugmentMeasurementNoise(const ErrorModel& system, const Matrix& output_map,
                                   const ErrorModel& filter, const std::string& prefix) {
  return WithP0(AugmentMeasurementNoise(system.model, output_map, filter.model, prefix), system,
                filter);
}

ErrorModel AugmentMeasurementNoise(const ErrorModel& system,
                                   const std::vector<std::string>& outputs,
                                   const ErrorModel& filter, const std::string& prefix) {
  return WithP0(AugmentMeasurementNoise(system.model, outputs, filter.model, prefix), system,
                filter);
}

ErrorModel Stack(const ErrorModel& a, const ErrorModel& b, const std::string& prefix) {
  return WithP0(Stack(a.model, b.model, prefix), a, b);
}

void AddCoupling(LinearModel* model, const std::string& to_state, const std::string& from_state,
                 double value) {
  if (model == nullptr) throw InputError("AddCoupling: model is null");
  if (!std::isfinite(value))
    throw InputError("coupling " + from_state + " -> " + to_state + " is not finite");
  const Eigen::Index i = model->states.IndexOf(to_state);
  const Eigen::Index j = model->states.IndexOf(from_state);
  model->F(i, j) += value;
}

void AddBlockCoupling(LinearModel* model, const std::string& to_block,
                      const std::string& from_block, const Matrix& block) {
  if (model == nullptr) throw InputError("AddBlockCoupling: model is null");
  const StateBlock& to = model->states.block(model->states.BlockIndexOf(to_block));
  const StateBlock& from = model->states.block(model->states.BlockIndexOf(from_block));
  if (block.rows() != to.size() || block.cols() != from.size())
    throw InputError("coupling block " + from_block + " -> " + to_block + " is " +
                                Size(block) + ", needs " + std::to_string(to.size()) + "x" +
                                std::to_string(from.size()));
  RequireFiniteMatrix(block, "the coupling block");
  model->F.block(to.offset, from.offset, to.size(), from.size()) += block;
}

bool GnssClockConfig::IsValid(std::string* error) const {
  const auto bad = [error](const char* field) {
    if (error != nullptr) *error = std::string(field) + " must be finite and >= 0";
    return false;
  };
  const auto ok = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!ok(q_bias)) return bad("q_bias");
  if (!ok(q_drift)) return bad("q_drift");
  if (!ok(sigma0_bias)) return bad("sigma0_bias");
  if (!ok(sigma0_drift)) return bad("sigma0_drift");
  return true;
}

GnssClockConfig GnssClockConfig::FromAllan(double h0, double h_minus2, double sigma0_bias,
                                           double sigma0_drift, double scale) {
  if (!(std::isfinite(h0) && h0 >= 0.0)) throw InputError("h0 must be finite and >= 0");
  if (!(std::isfinite(h_minus2) && h_minus2 >= 0.0))
    throw InputError("h_-2 must be finite and >= 0");
  if (!(std::isfinite(scale) && scale > 0.0))
    throw InputError("scale must be finite and > 0");
  constexpr double kPi = 3.14159265358979323846;
  GnssClockConfig c;
  c.q_bias = scale * scale * h0 / 2.0;
  c.q_drift = scale * scale * 2.0 * kPi * kPi * h_minus2;
  c.sigma0_bias = sigma0_bias;
  c.sigma0_drift = sigma0_drift;
  return c;
}

ErrorModel BuildGnssClockModel(const GnssClockConfig& config, const std::string& block_name) {
  std::string why;
  if (!config.IsValid(&why)) throw InputError("GNSS clock config: " + why);
  ErrorModel out;
  LinearModel& m = out.model;
  m.states.AddBlock(block_name, {"b", "d"});
  m.F = Matrix::Zero(2, 2);
  m.F(0, 1) = 1.0;
  m.G = Matrix::Identity(2, 2);
  m.Qc = Matrix::Zero(2, 2);
  m.Qc(0, 0) = config.q_bias;
  m.Qc(1, 1) = config.q_drift;
  m.noise_names = {block_name + ".w_b", block_name + ".w_d"};
  m.H = Matrix::Zero(1, 2);
  m.H(0, 0) = 1.0;
  m.R = Matrix::Zero(1, 1);
  m.output_names = {block_name + ".bias"};
  out.P0 = Matrix::Zero(2, 2);
  out.P0(0, 0) = config.sigma0_bias * config.sigma0_bias;
  out.P0(1, 1) = config.sigma0_drift * config.sigma0_drift;
  m.Validate();
  return out;
}

}  // namespace covprop
