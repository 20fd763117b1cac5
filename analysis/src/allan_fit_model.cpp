// The fitted Allan terms as a linear model and as a model file.
#include <cmath>
#include <cstdio>
#include <sstream>

#include "covprop/analysis/allan_fit.hpp"
#include "covprop/core/error.hpp"
#include "covprop/models/shaping_filters.hpp"
#include "covprop/models/units.hpp"

namespace covprop {
namespace {

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// Block-diagonal P0 extended by `Pi`.
Matrix Extend(const Matrix& P, const Matrix& Pi) {
  Matrix out = Matrix::Zero(P.rows() + Pi.rows(), P.rows() + Pi.rows());
  out.topLeftCorner(P.rows(), P.rows()) = P;
  out.bottomRightCorner(Pi.rows(), Pi.rows()) = Pi;
  return out;
}

}  // namespace

LinearModel FittedAllanModel(const std::vector<AllanTerm>& terms, const std::string& output,
                             Matrix* P0, std::vector<std::string>* warnings) {
  LinearModel m;
  m.H = Matrix::Zero(0, 0);
  m.R = Matrix::Zero(0, 0);
  Matrix P = Matrix::Zero(0, 0);
  Vector h = Vector::Zero(0);
  double r = 0.0;
  int gm = 0;
  for (const AllanTerm& t : terms) {
    std::optional<ShapingFilter> f;
    std::string name;
    switch (t.kind) {
      case AllanTerm::Kind::kWhite: r += t.value.at(0); continue;
      case AllanTerm::Kind::kQuantization:
        if (warnings) warnings->push_back("quantization noise has no linear model: left out");
        continue;
      case AllanTerm::Kind::kGaussMarkov:
        if (t.value.at(0) <= 0.0) continue;
        f = FirstOrderGaussMarkov{t.value.at(0), t.value.at(1)};
        name = ++gm == 1 ? "gm" : "gm" + std::to_string(gm);
        break;
      case AllanTerm::Kind::kRateRandomWalk:
        if (t.value.at(0) <= 0.0) continue;
        f = RandomWalk{t.value.at(0), 0.0};
        name = "rrw";
        break;
      case AllanTerm::Kind::kRamp:
        if (t.value.at(0) <= 0.0) continue;
        f = RandomRamp{0.0, 0.0, t.value.at(0)};
        name = "ramp";
        break;
    }
    LinearModel b = ToLinearModel(*f, output + "." + name);
    const Vector hb = b.H.row(0).transpose();
    b.H = Matrix::Zero(0, b.num_states());
    b.R = Matrix::Zero(0, 0);
    b.output_names.clear();
    m = m.num_states() == 0 && m.num_noises() == 0 ? b : Stack(m, b);
    P = Extend(P, InitialCovariance(*f));
    Vector hn(h.size() + hb.size());
    hn << h, hb;
    h = hn;
  }
  m.H = h.transpose();
  m.R = Matrix::Constant(1, 1, r);
  m.output_names = {output};
  if (m.G.rows() != m.num_states()) m.G = Matrix::Zero(m.num_states(), 0);
  if (m.Qc.rows() != m.num_noises()) m.Qc = Matrix::Zero(m.num_noises(), m.num_noises());
  if (P0) *P0 = P;
  return m;
}

namespace {

// " [lower, upper]" of parameter k where the fit computed it.
std::string Range(const AllanTerm& t, size_t k) {
  if (k >= t.lower.size() || k >= t.upper.size() || std::isnan(t.lower[k])) return "";
  return " [" + Num(t.lower[k]) + ", " + Num(t.upper[k]) + "]";
}

}  // namespace

std::string FittedAllanModelYaml(const AllanFitSummary& fit, const std::string& name,
                                 const std::string& unit) {
  const bool gyro = unit == "rad/s";
  std::ostringstream y;
  y << "# Fitted by covprop allan (" << fit.method << "), reduced chi^2 " << Num(fit.reduced_chi2)
    << ", " << Num(100.0 * fit.inside_fraction) << " % of the points inside their band.\n"
    << "# Values SI (output unit " << unit << "); +- standard uncertainties in the comments, and\n"
    << "# profile-likelihood intervals [lower, upper] where chi^2 rises by " << Num(fit.interval_z)
    << "^2.\n"
    << "name: " << name << "\nblocks:\n";
  std::string adds;
  int gm = 0;
  for (const AllanTerm& t : fit.terms) {
    const double v = t.value.at(0), dv = t.uncertainty.empty() ? NAN : t.uncertainty[0];
    std::string block;
    if (!(v > 0.0) && t.kind != AllanTerm::Kind::kQuantization) {
      y << "  # term " << ToString(t.kind) << " fitted 0: left out" << Range(t, 0) << "\n";
      continue;
    }
    switch (t.kind) {
      case AllanTerm::Kind::kWhite:
        block = "white";
        y << "  - name: white\n    type: white_noise\n    q: " << Num(v) << "    # (" << unit
          << ")^2 s +- " << Num(dv) << Range(t, 0) << "; "
          << (gyro ? "ARW " + Num(std::sqrt(v) * 180.0 / units::kPi * 60.0) + " deg/sqrt(h)"
                   : "VRW " + Num(std::sqrt(v) * 60.0) + " (m/s)/sqrt(h)")
          << "\n";
        break;
      case AllanTerm::Kind::kGaussMarkov:
        block = ++gm == 1 ? "gm" : "gm" + std::to_string(gm);
        y << "  - name: " << block << "\n    type: gauss_markov\n    sigma: " << Num(v) << "    # "
          << unit << " +- " << Num(dv) << Range(t, 0)
          << (gyro ? "; " + Num(v * 180.0 / units::kPi * 3600.0) + " deg/h" : "") << "\n    tau: "
          << Num(t.value.at(1)) << "    # s +- " << Num(t.uncertainty.size() > 1 ? t.uncertainty[1] : NAN) << Range(t, 1)
          << "\n";
        break;
      case AllanTerm::Kind::kRateRandomWalk:
        block = "rrw";
        y << "  - name: rrw\n    type: random_walk\n    q: " << Num(v) << "    # (" << unit
          << ")^2 / s +- " << Num(dv) << Range(t, 0) << "\n";
        break;
      case AllanTerm::Kind::kRamp:
        block = "ramp";
        y << "  - name: ramp\n    type: random_ramp\n    sigma_rate0: " << Num(v) << "    # "
          << unit << "/s +- " << Num(dv) << Range(t, 0) << "\n";
        break;
      case AllanTerm::Kind::kQuantization:
        y << "  # quantization Q = " << Num(v) << " +- " << Num(dv) << Range(t, 0) << " (" << unit
          << ") s: no linear model, not in the blocks\n";
        continue;
    }
    adds += (adds.empty() ? "" : ", ") + block + ".y";
  }
  y << "outputs:\n  - name: " << name << "\n    add: [" << adds << "]\n    units: " << unit << "\n";
  return y.str();
}

}  // namespace covprop
