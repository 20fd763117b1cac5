#include "covprop/solvers/discretization.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <Eigen/Core>
#include <unsupported/Eigen/MatrixFunctions>

#include "covprop/core/validation.hpp"

namespace covprop {
namespace {

using Clock = std::chrono::steady_clock;

// In-place average with the transpose (no temporary, no aliasing issue).
void Symmetrize(Matrix* m) {
  Matrix& a = *m;
  for (Eigen::Index j = 0; j < a.cols(); ++j)
    for (Eigen::Index i = j + 1; i < a.rows(); ++i) {
      const double v = 0.5 * (a(i, j) + a(j, i));
      a(i, j) = v;
      a(j, i) = v;
    }
}

double RelativeAsymmetry(const Matrix& m) {
  const double nrm = m.norm();
  if (!(nrm > 0)) return 0.0;
  return (m - m.transpose()).norm() / nrm;
}

std::string Number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", x);
  return buf;
}

}  // namespace

bool DiscretizationOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (method != Method::kVanLoan && method != Method::kTaylor1)
    return fail("unknown discretization method");
  if (!std::isfinite(max_scaled_norm) || !(max_scaled_norm > 0))
    return fail("max_scaled_norm must be finite and > 0");
  if (!(taylor_warning_threshold >= 0))
    return fail("taylor_warning_threshold must be >= 0");
  return true;
}

const char* ToString(DiscretizationOptions::Method method) {
  switch (method) {
    case DiscretizationOptions::Method::kVanLoan:
      return "van-loan";
    case DiscretizationOptions::Method::kTaylor1:
      return "taylor1";
  }
  return "unknown";
}

bool FromString(const std::string& text, DiscretizationOptions::Method* method) {
  if (text == "van-loan" || text == "auto") {
    *method = DiscretizationOptions::Method::kVanLoan;
  } else if (text == "taylor1") {
    *method = DiscretizationOptions::Method::kTaylor1;
  } else {
    return false;
  }
  return true;
}

std::vector<std::string> DiscretizationMethodNames() { return {"auto", "van-loan", "taylor1"}; }

const char* ToString(DiscretizationStatus status) {
  switch (status) {
    case DiscretizationStatus::kSuccess:
      return "success";
    case DiscretizationStatus::kOverflow:
      return "overflow";
  }
  return "unknown";
}

DiscretizationResult Discretize(const Matrix& F, const Matrix& G, const Matrix& Qc, double dt,
                                const DiscretizationOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("discretization options: " + why);
  if (F.rows() != F.cols()) throw std::invalid_argument("F must be square, but it is " + SizeText(F));
  if (F.rows() == 0) throw std::invalid_argument("F is empty (0 x 0)");
  const Eigen::Index n = F.rows();
  if (G.rows() != n)
    throw std::invalid_argument("G is " + SizeText(G) + " but F is " + SizeText(F) + "; G needs " +
                                std::to_string(n) + " rows");
  if (Qc.rows() != G.cols() || Qc.cols() != G.cols())
    throw std::invalid_argument("Qc is " + SizeText(Qc) + " but G is " + SizeText(G) + "; Qc must be " +
                                std::to_string(G.cols()) + " x " + std::to_string(G.cols()));
  if (!std::isfinite(dt) || !(dt > 0))
    throw std::invalid_argument("dt must be a finite number > 0, got " + Number(dt));
  RequireFinite(F, "F");
  RequireFinite(G, "G");
  RequireFinite(Qc, "Qc");
  const double f_norm_dt = F.cwiseAbs().colwise().sum().maxCoeff() * dt;  // ||F||_1 dt
  if (!std::isfinite(f_norm_dt))
    throw std::invalid_argument("||F|| dt overflows (" + Number(dt) + " s step)");

  const auto start = Clock::now();
  DiscretizationResult result;
  result.method = ToString(options.method);

  // W = G Qc G^T; a symmetric Qc gives an exactly symmetric W (a BLAS product need not be).
  const bool symmetric = IsExactlySymmetric(Qc);
  Matrix W = G * Qc * G.transpose();
  if (symmetric) {
    Symmetrize(&W);
  } else {
    result.warnings.push_back("Qc is not symmetric: Qd is computed from G Qc G' as given and is "
                              "not symmetric");
  }

  if (options.method == DiscretizationOptions::Method::kTaylor1) {
    result.Phi = Matrix::Identity(n, n) + dt * F;
    result.Qd = dt * W;
    if (f_norm_dt > options.taylor_warning_threshold)
      result.warnings.push_back("taylor1 is first order: ||F||_1 dt = " + Number(f_norm_dt) +
                                " > " + Number(options.taylor_warning_threshold) +
                                ", so Phi and Qd may be poor (use van-loan)");
  } else {
    // Scaled step h = dt / 2^s with ||F||_1 h <= max_scaled_norm keeps exp(-F h) bounded.
    int s = 0;
    if (f_norm_dt > options.max_scaled_norm)
      s = static_cast<int>(std::ceil(std::log2(f_norm_dt / options.max_scaled_norm)));
    const double h = std::ldexp(dt, -s);
    Matrix M = Matrix::Zero(2 * n, 2 * n);
    M.topLeftCorner(n, n) = -h * F;
    M.topRightCorner(n, n) = h * W;
    M.bottomRightCorner(n, n) = h * F.transpose();
    const Matrix E = M.exp();
    // E = [[exp(-F h), exp(-F h) Qd(h)], [0, exp(F' h)]] (docs/discretization.md).
    Matrix phi = E.bottomRightCorner(n, n).transpose();
    Matrix qd = phi * E.topRightCorner(n, n);
    // Doubling: Phi(2h) = Phi(h)^2, Qd(2h) = Phi(h) Qd(h) Phi(h)' + Qd(h).
    Matrix tmp(n, n), phi2(n, n);
    for (int k = 0; k < s; ++k) {
      tmp.noalias() = phi * qd;
      qd.noalias() += tmp * phi.transpose();
      phi2.noalias() = phi * phi;
      phi.swap(phi2);
    }
    result.squarings = s;
    result.Phi = std::move(phi);
    result.Qd = std::move(qd);
  }

  if (!result.Phi.allFinite() || !result.Qd.allFinite()) {
    result.status = DiscretizationStatus::kOverflow;
    result.message = "Phi or Qd has non-finite entries (||F||_1 dt = " + Number(f_norm_dt) +
                     "; an unstable F over a long step overflows)";
  } else {
    result.symmetry_defect = RelativeAsymmetry(result.Qd);
    if (symmetric) Symmetrize(&result.Qd);
  }
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return result;
}

DiscretizationResult Discretize(const Matrix& F, const Matrix& Qc, double dt,
                                const DiscretizationOptions& options) {
  if (F.rows() != F.cols()) throw std::invalid_argument("F must be square, but it is " + SizeText(F));
  if (Qc.rows() != F.rows() || Qc.cols() != F.cols())
    throw std::invalid_argument("Qc is " + SizeText(Qc) + " but F is " + SizeText(F) +
                                " (without G, Qc must be n x n)");
  return Discretize(F, Matrix::Identity(F.rows(), F.rows()), Qc, dt, options);
}

}  // namespace covprop
