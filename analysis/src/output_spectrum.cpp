/// \file
/// ModelOutputSpectrum (covprop/analysis/output_spectrum.hpp): PSD on a log grid through one
/// complex Schur form, autocorrelation from the steady state.

#include "covprop/analysis/output_spectrum.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>

#include "covprop/core/error.hpp"
#include "covprop/solvers/discretization.hpp"

namespace covprop {
namespace {

using Complex = std::complex<double>;
using CMatrix = Eigen::MatrixXcd;
using CRow = Eigen::RowVectorXcd;

constexpr double kPi = 3.14159265358979323846;

// The output row h, its white-noise intensity r and unit; the name resolved.
struct OutputRow {
  Vector h;
  double r = 0.0;
  std::string name, unit;
};

OutputRow FindOutput(const LinearModel& L, const std::string& requested, const std::string& source,
                     const std::vector<std::string>& output_units,
                     const std::vector<std::string>& state_units) {
  const Eigen::Index n = L.num_states();
  OutputRow o;
  o.h = Vector::Zero(n);
  o.name = requested;
  if (o.name.empty()) {
    if (L.num_outputs() > 0) o.name = L.output_names[0];
    else if (n > 0) o.name = L.states.name(0);
    else throw InputError((source.empty() ? std::string("the model") : source + ": the model") +
                          " has neither outputs nor states");
  }
  auto unit = [](const std::vector<std::string>& units, Eigen::Index k) {
    return static_cast<size_t>(k) < units.size() ? units[static_cast<size_t>(k)] : std::string();
  };
  const auto it = std::find(L.output_names.begin(), L.output_names.end(), o.name);
  if (it != L.output_names.end()) {
    const Eigen::Index k = it - L.output_names.begin();
    o.h = L.H.row(k).transpose();
    o.r = L.R(k, k);
    o.unit = unit(output_units, k);
  } else if (const auto i = L.states.Find(o.name)) {
    o.h(*i) = 1.0;
    o.unit = unit(state_units, *i);
  } else {
    std::string have;
    for (const std::string& name : L.output_names) have += (have.empty() ? "" : ", ") + name;
    throw InputError("OutputSpectrumOptions: output: the model has no output or state named '" +
                     o.name + "' (outputs: " + (have.empty() ? "none" : have) + ")");
  }
  return o;
}

OutputSpectrumSummary Compute(const LinearModel& L, EquationKind kind, const OutputRow& out,
                              const OutputSpectrumOptions& opt) {
  OutputSpectrumSummary s;
  s.kind = kind;
  s.output = out.name;
  s.units = out.unit;
  s.white_noise_psd = out.r;
  s.variance = std::numeric_limits<double>::quiet_NaN();
  const bool discrete = kind == EquationKind::kDiscrete;
  const Eigen::Index n = L.num_states();
  const Vector& h = out.h;
  Matrix W = L.G * L.Qc * L.G.transpose();
  W = (0.5 * (W + W.transpose())).eval();

  // Complex Schur form F = U T U^H.
  CMatrix T, U;
  Eigen::VectorXcd eig(0);
  if (n > 0) {
    Eigen::ComplexSchur<CMatrix> schur(L.F.cast<Complex>());
    if (schur.info() != Eigen::Success) {
      s.status = Status::kNumericalFailure;
      s.message = "the Schur form of F did not converge";
      return s;
    }
    T = schur.matrixT();
    U = schur.matrixU();
    eig = T.diagonal();
  }
  // Frequency grid (log spaced).
  double wmin = opt.omega_min, wmax = opt.omega_max;
  if (discrete) {
    if (wmax <= 0.0) wmax = kPi;
    if (wmin <= 0.0) wmin = wmax * 1e-3;
  } else {
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    for (Eigen::Index i = 0; i < eig.size(); ++i) {
      const double a = std::abs(eig(i));
      if (a > 0.0) {
        lo = std::min(lo, a);
        hi = std::max(hi, a);
      }
    }
    if (hi == 0.0) {
      lo = 1.0;
      hi = 1.0;
    }
    if (wmin <= 0.0) wmin = (wmax > 0.0 ? std::min(0.01 * lo, wmax * 1e-3) : 0.01 * lo);
    if (wmax <= 0.0) wmax = std::max(100.0 * hi, wmin * 1e3);
  }
  s.omega_min = wmin;
  s.omega_max = wmax;
  const int N = opt.points;
  s.omega.resize(static_cast<size_t>(N));
  s.psd.resize(static_cast<size_t>(N));
  const CRow g = n > 0 ? CRow(h.transpose().cast<Complex>() * U) : CRow(0);
  const CMatrix Wt = n > 0 ? CMatrix(U.adjoint() * W.cast<Complex>() * U) : CMatrix(0, 0);
  bool singular = false;
  for (int k = 0; k < N; ++k) {
    const double w = wmin * std::pow(wmax / wmin, static_cast<double>(k) / (N - 1));
    s.omega[static_cast<size_t>(k)] = w;
    double value = out.r;
    if (n > 0) {
      // z (s I - T) = g, s = j w (or e^{j w}): a row solve with an upper triangular matrix.
      const Complex sk = discrete ? std::polar(1.0, w) : Complex(0.0, w);
      CRow z(n);
      for (Eigen::Index j = 0; j < n; ++j) {
        Complex acc = g(j);
        for (Eigen::Index i = 0; i < j; ++i) acc += z(i) * T(i, j);
        const Complex d = sk - T(j, j);
        if (std::abs(d) == 0.0) {
          singular = true;
          acc = Complex(std::numeric_limits<double>::infinity(), 0.0);
        }
        z(j) = acc / d;
      }
      value += (z * Wt * z.adjoint())(0, 0).real();
    }
    s.psd[static_cast<size_t>(k)] = value;
  }
  if (singular) s.warnings.push_back("a frequency of the grid is an eigenvalue of F: PSD infinite");

  // Steady state and autocorrelation.
  if (n == 0) {
    s.warnings.push_back("the model has no states: the output is white noise");
    return s;
  }
  Matrix P;
  const LyapunovSummary ls = SolveLyapunov(kind, L.F, W, &P);
  s.steady_state = ls.status == Status::kSuccess && ls.stable;
  if (!s.steady_state) {
    s.warnings.push_back("the model has no steady state: no autocorrelation (the PSD is the "
                         "formal transfer-function value)");
    return s;
  }
  double decay = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < eig.size(); ++i)
    decay = std::min(decay, discrete ? -std::log(std::abs(eig(i))) : -eig(i).real());
  double tmax = opt.tau_max;
  if (tmax <= 0.0) tmax = decay > 0.0 && std::isfinite(decay) ? 5.0 / decay : 1.0;
  double dtau = tmax / (N - 1);
  if (discrete) dtau = std::max(1.0, std::round(dtau));
  Matrix step;
  if (discrete) {
    step = Matrix::Identity(n, n);
    for (int k = 0; k < static_cast<int>(dtau); ++k) step = L.F * step;
  } else {
    step = Discretize(L.F, Matrix::Zero(n, n), dtau).Phi;
  }
  Vector v = P * h;
  for (int k = 0; k < N; ++k) {
    s.tau.push_back(k * dtau);
    s.autocorrelation.push_back(h.dot(v));
    v = step * v;
  }
  s.variance = h.dot(P * h);
  return s;
}

}  // namespace

bool OutputSpectrumOptions::IsValid(std::string* error) const {
  std::string why;
  if (points < 2 || points > 1000000) why = "points must be in [2, 1000000]";
  for (const auto& [value, name] : {std::pair{omega_min, "omega_min"},
                                    std::pair{omega_max, "omega_max"},
                                    std::pair{tau_max, "tau_max"}})
    if (why.empty() && (!std::isfinite(value) || value < 0.0))
      why = std::string(name) + " must be finite and >= 0 (0: from F)";
  if (why.empty() && omega_min > 0.0 && omega_max > 0.0 && !(omega_min < omega_max))
    why = "omega_min must be smaller than omega_max";
  if (why.empty()) return true;
  if (error) *error = why;
  return false;
}

OutputSpectrumSummary ModelOutputSpectrum(const LinearModel& model, EquationKind kind,
                                          const OutputSpectrumOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("OutputSpectrumOptions: " + why);
  model.Validate();
  return Compute(model, kind, FindOutput(model, options.output, "", {}, {}), options);
}

OutputSpectrumSummary ModelOutputSpectrum(const LoadedModel& model,
                                          const OutputSpectrumOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("OutputSpectrumOptions: " + why);
  const EquationKind kind = model.discrete ? EquationKind::kDiscrete : EquationKind::kContinuous;
  return Compute(model.model, kind,
                 FindOutput(model.model, options.output, model.source, model.output_units,
                            model.state_units),
                 options);
}

}  // namespace covprop
