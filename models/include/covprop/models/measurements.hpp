#pragma once
/// \file
/// Measurements of a model file (`measurements:`, `docs/model-files.md#measurements`): what each
/// one measures (sparse rows of H), its noise covariance R and when it is taken. The analysis
/// (covprop/analysis/covariance_analysis.hpp) applies them with the Joseph-form update.
///
///     z_k = H x(t_k) + v_k,   E[v_k v_kᵀ] = R,   t_k = start, start + period, ... <= stop
///
/// and/or at explicit times, with no update at a t_k inside any outage [t0, t1] (ends
/// included).

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "covprop/core/types.hpp"

namespace covprop {

/// One row h of H, sparse: z = Σ_k coefficients[k] · x[columns[k]] (+ noise). Columns are
/// increasing and distinct; every coefficient is non-zero and finite.
struct MeasurementRow {
  std::vector<Eigen::Index> columns;
  std::vector<double> coefficients;
};

/// When a measurement is taken: start, start + period, start + 2 period, ... (none when period
/// is 0) and the explicit `times`, while the time is <= stop (and within the analysis), except
/// inside an outage. An epoch that both give (the same dt step) is taken once.
struct MeasurementSchedule {
  double period = 1.0;  ///< [s], > 0; 0: no periodic epochs (explicit times only)
  double start = 1.0;   ///< [s], >= 0 (the file's default: the period; 0 without a period)
  /// Explicit epochs [s], >= 0 and increasing (the file's `times:`); may be empty.
  std::vector<double> times;
  /// [s], >= start; infinity: until the end of the analysis.
  double stop = std::numeric_limits<double>::infinity();
  /// Closed intervals [t0, t1] (t0 <= t1) without updates, in file order.
  std::vector<std::pair<double, double>> outages;

  /// True when t lies inside an outage (ends included).
  bool InOutage(double t) const {
    for (const auto& [t0, t1] : outages)
      if (t >= t0 && t <= t1) return true;
    return false;
  }
};

/// One `measurements:` entry after loading and validation.
struct MeasurementSpec {
  std::string name;  ///< unique among the model's measurements
  /// How it was given: "states" (states/add or rows), "position_fix", "velocity_fix", "zupt",
  /// "height", "heading".
  std::string kind;
  std::vector<MeasurementRow> rows;  ///< m rows of H (m >= 1)
  Matrix R;                          ///< m x m, symmetric positive definite, SI units squared
  MeasurementSchedule schedule;
  long line = 0;  ///< line of the entry in the file (1-based), for messages

  Eigen::Index size() const { return static_cast<Eigen::Index>(rows.size()); }
  /// True when R is diagonal: the update is then m sequential scalar updates.
  bool DiagonalR() const {
    for (Eigen::Index j = 0; j < R.cols(); ++j)
      for (Eigen::Index i = 0; i < R.rows(); ++i)
        if (i != j && R(i, j) != 0.0) return false;
    return true;
  }
  /// H as a dense m x n matrix.
  Matrix DenseH(Eigen::Index n) const {
    Matrix H = Matrix::Zero(size(), n);
    for (Eigen::Index i = 0; i < size(); ++i) {
      const MeasurementRow& row = rows[static_cast<size_t>(i)];
      for (size_t k = 0; k < row.columns.size(); ++k) H(i, row.columns[k]) = row.coefficients[k];
    }
    return H;
  }
};

/// The ready-made measurement kinds of a model file, sorted (for messages and documentation).
std::vector<std::string> MeasurementKinds();

}  // namespace covprop
