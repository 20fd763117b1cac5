/// \file
/// `covprop show P.mtx`: a readable print of a matrix. For a square symmetric matrix (a
/// covariance) it adds the standard deviations σ_i = sqrt(P_ii), the strongest correlations
/// ρ_ij = P_ij / (σ_i σ_j) and the smallest eigenvalue (is P positive semidefinite?).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Eigenvalues>

#include "commands.hpp"
#include "common.hpp"

namespace covprop::cli {
namespace {

struct ShowArgs {
  std::string path;
  int precision = 6;
  int top = 5;
  int max_size = 30;
  bool all = false;
};

constexpr int kLineWidth = 100;
// Largest n for which the eigenvalue check runs (O(n^3)).
constexpr Eigen::Index kEigenLimit = 2000;

std::string Format(double x, int precision) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", precision, x);
  return buf;
}

std::string PadLeft(const std::string& s, size_t width) {
  return s.size() >= width ? s : std::string(width - s.size(), ' ') + s;
}

// Prints rows x cols of m (the leading block) with right-aligned columns, in column blocks that
// fit kLineWidth; indices are 1-based like Matrix Market.
void PrintMatrix(const Matrix& m, Eigen::Index rows, Eigen::Index cols, int precision) {
  std::vector<std::string> cells(static_cast<size_t>(rows * cols));
  size_t width = std::to_string(cols).size();
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) {
      std::string& c = cells[static_cast<size_t>(i + j * rows)];
      c = Format(m(i, j), precision);
      width = std::max(width, c.size());
    }
  const size_t label = std::to_string(rows).size() + 2;
  const size_t col_width = width + 2;
  const Eigen::Index per_block = std::max<Eigen::Index>(
      1, static_cast<Eigen::Index>((kLineWidth - static_cast<int>(label)) /
                                   static_cast<int>(col_width)));
  for (Eigen::Index j0 = 0; j0 < cols; j0 += per_block) {
    const Eigen::Index j1 = std::min(cols, j0 + per_block);
    if (cols > per_block)
      std::cout << "columns " << j0 + 1 << " to " << j1 << ":\n";
    std::cout << std::string(label, ' ');
    for (Eigen::Index j = j0; j < j1; ++j) std::cout << PadLeft(std::to_string(j + 1), col_width);
    std::cout << '\n';
    for (Eigen::Index i = 0; i < rows; ++i) {
      std::cout << PadLeft(std::to_string(i + 1), label - 2) << "  ";
      for (Eigen::Index j = j0; j < j1; ++j)
        std::cout << PadLeft(cells[static_cast<size_t>(i + j * rows)], col_width);
      std::cout << '\n';
    }
  }
}

struct Correlation {
  Eigen::Index i, j;
  double rho;
};

void PrintCovarianceFacts(const Matrix& P, const ShowArgs& args) {
  const Eigen::Index n = P.rows();
  Vector sigma(n);
  std::cout << "\nstandard deviations sigma_i = sqrt(P_ii):\n";
  const size_t label = std::to_string(n).size();
  bool negative_variance = false;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double v = P(i, i);
    sigma(i) = v >= 0 ? std::sqrt(v) : std::nan("");
    std::cout << "  " << PadLeft(std::to_string(i + 1), label) << "  ";
    if (v >= 0) {
      std::cout << Format(sigma(i), args.precision) << '\n';
    } else {
      negative_variance = true;
      std::cout << "none: P_ii = " << Format(v, args.precision) << " < 0\n";
    }
  }

  std::vector<Correlation> correlations;
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < j; ++i)
      if (sigma(i) > 0 && sigma(j) > 0)
        correlations.push_back({i, j, P(i, j) / (sigma(i) * sigma(j))});
  const size_t top = std::min(correlations.size(), static_cast<size_t>(args.top));
  std::partial_sort(correlations.begin(), correlations.begin() + static_cast<long>(top),
                    correlations.end(), [](const Correlation& a, const Correlation& b) {
                      if (std::fabs(a.rho) != std::fabs(b.rho))
                        return std::fabs(a.rho) > std::fabs(b.rho);
                      return a.j != b.j ? a.j < b.j : a.i < b.i;  // deterministic order
                    });
  if (top > 0) {
    std::cout << "\nstrongest correlations rho_ij = P_ij / (sigma_i sigma_j):\n";
    bool beyond_one = false;
    for (size_t k = 0; k < top; ++k) {
      const Correlation& c = correlations[k];
      std::cout << "  " << PadLeft(std::to_string(c.i + 1), label) << "  "
                << PadLeft(std::to_string(c.j + 1), label) << "  "
                << PadLeft(Format(c.rho, args.precision), static_cast<size_t>(args.precision) + 7);
      if (std::fabs(c.rho) > 1 + 1e-12) {
        std::cout << "  (|rho| > 1)";
        beyond_one = true;
      }
      std::cout << '\n';
    }
    if (beyond_one) std::cout << "  |rho| > 1: this matrix is not a covariance\n";
  }

  if (n <= kEigenLimit) {
    Eigen::SelfAdjointEigenSolver<Matrix> eig(0.5 * (P + P.transpose()), Eigen::EigenvaluesOnly);
    if (eig.info() == Eigen::Success) {
      const double lmin = eig.eigenvalues().minCoeff();
      const double lmax = eig.eigenvalues().cwiseAbs().maxCoeff();
      // Eigenvalues are accurate to about n eps |lmax|: smaller negatives count as zero.
      const double noise = 16.0 * static_cast<double>(n) * 2.2e-16 * lmax;
      const char* verdict = lmin > noise      ? "positive definite"
                            : lmin >= -noise ? "positive semidefinite"
                                              : "indefinite: not a covariance";
      std::cout << "\nsmallest eigenvalue " << Format(lmin, args.precision) << " ("
                << verdict << ")\n";
    }
  } else if (negative_variance) {
    std::cout << "\nnegative variances: not a covariance\n";
  }
}

int RunShow(const ShowArgs& args) {
  if (args.precision < 1 || args.precision > 17)
    FailBadInput("--precision: must be between 1 and 17, got " + std::to_string(args.precision));
  if (args.top < 0) FailBadInput("--top: must be >= 0, got " + std::to_string(args.top));
  if (args.max_size < 1)
    FailBadInput("--max-size: must be >= 1, got " + std::to_string(args.max_size));
  const Matrix P = ReadMatrixChecked(args.path);

  const bool square = P.rows() == P.cols();
  bool symmetric = false;
  if (square && P.size() > 0) {
    const double scale = P.cwiseAbs().maxCoeff();
    symmetric = (P - P.transpose()).cwiseAbs().maxCoeff() <= 1e-12 * scale;
  }
  std::cout << args.path << ": " << SizeText(P)
            << (square && P.size() > 0 ? (symmetric ? ", symmetric" : ", not symmetric") : "")
            << '\n';
  if (P.size() == 0) {
    std::cout << "(empty)\n";
    return kExitSolved;
  }
  const Eigen::Index limit = args.all ? std::max(P.rows(), P.cols()) : args.max_size;
  const Eigen::Index rows = std::min<Eigen::Index>(P.rows(), limit);
  const Eigen::Index cols = std::min<Eigen::Index>(P.cols(), limit);
  if (rows < P.rows() || cols < P.cols())
    std::cout << "(leading " << rows << " x " << cols << " block; use --all for everything)\n";
  PrintMatrix(P, rows, cols, args.precision);
  if (symmetric) PrintCovarianceFacts(P, args);
  std::cout.flush();
  if (!std::cout) throw CliError(kExitFailure, "cannot write to standard output");
  return kExitSolved;
}

}  // namespace

CommandAction SetupShow(CLI::App* cmd) {
  auto args = std::make_shared<ShowArgs>();
  cmd->add_option("P.mtx", args->path, "the Matrix Market file to print")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("--precision", args->precision, "significant digits, 1 to 17 (default 6)");
  cmd->add_option("--top", args->top, "how many correlations to list (default 5)");
  cmd->add_option("--max-size", args->max_size,
                  "print at most this many rows and columns (default 30)");
  cmd->add_flag("--all", args->all, "print the whole matrix however large");
  cmd->footer("Exit status: 0 printed, 2 bad input (unreadable or malformed file, bad option).");
  return [args]() { return RunShow(*args); };
}

}  // namespace covprop::cli
