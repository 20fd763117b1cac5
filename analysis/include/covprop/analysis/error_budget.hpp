#pragma once
/// \file
/// Error budget: how much of each state's variance comes from each noise source and from each
/// block of the initial uncertainty.
///
/// The covariance recursion \f$P_{k+1} = \Phi_k P_k \Phi_k^T + Q_{d,k}\f$ is linear in
/// \f$(P_0, W)\f$ with \f$W = G Q_c G^T\f$. Split \f$P_0 = \sum_b P_0^{(b)}\f$ (the diagonal
/// blocks of P0, one per state block, plus the off-block correlations as one more part when
/// present) and \f$W = \sum_g W^{(g)}\f$ (\f$W^{(g)} = G_g Q_{c,gg} G_g^T\f$ per noise group, plus
/// the cross-group correlations as one more part when present). Each part evolves by the same
/// \f$\Phi_k\f$: \f$P^{(b)}_{k+1} = \Phi_k P^{(b)}_k\Phi_k^T\f$,
/// \f$P^{(g)}_{k+1} = \Phi_k P^{(g)}_k\Phi_k^T + Q_{d,k}(W^{(g)})\f$, and the parts sum to the
/// total P exactly (up to rounding) at every step. The variance of state i splits as
/// \f$P_{ii} = \sum_s P^{(s)}_{ii}\f$ (each part is PSD except the correlation parts).

#include <string>
#include <vector>

#include "covprop/core/types.hpp"
#include "covprop/core/linear_model.hpp"
#include "covprop/solvers/discretization.hpp"

namespace covprop {

/// One contribution of the budget.
struct BudgetSource {
  enum class Kind {
    kInitial,             ///< a block of P0 (states = the block's states)
    kNoise,               ///< a group of noises (noises = columns of G)
    kInitialCorrelation,  ///< P0 minus its diagonal blocks (only when non-zero)
    kNoiseCorrelation,    ///< W minus the per-group parts (only when non-zero)
    /// the noise of one measurement (indices = {its index}): starts at zero; the caller adds
    /// K R K^T at its updates through mutable_parts() (AnalyzeCovariance)
    kMeasurement,
  };
  Kind kind = Kind::kNoise;
  std::string name;                   ///< e.g. "P0:gyro", "noise:gyro.arw"
  std::vector<Eigen::Index> indices;  ///< states (kInitial) or noises (kNoise)
};

/// The default sources of a model: one per state block with a non-zero P0 block, one per noise
/// group (noise names with the last `.component` removed: `gyro.arw.x`, `.y`, `.z` form
/// `gyro.arw`; an unnamed noise k is `noise<k>`), groups with zero intensity left out.
std::vector<BudgetSource> DefaultBudgetSources(const LinearModel& model, const Matrix& P0);

/// Propagates the budget parts. Typical use:
///
///     ErrorBudget budget(model, P0);              // default sources
///     for (...) budget.Advance(model.F, dt);      // or the F of the current operating point
///     Matrix table = budget.Variances();          // n x parts
class ErrorBudget {
 public:
  /// Throws covprop::InputError when P0 or a source does not fit the model or two sources
  /// overlap (a state in two kInitial sources, a noise in two kNoise sources). The budget keeps
  /// a pointer to `model`, which must outlive it.
  ErrorBudget(const LinearModel& model, const Matrix& P0, std::vector<BudgetSource> sources);
  ErrorBudget(const LinearModel& model, const Matrix& P0)
      : ErrorBudget(model, P0, DefaultBudgetSources(model, P0)) {}

  /// Advances every part over dt with dynamics F (n x n; the model's current G and Qc — G may
  /// have changed since the last call, e.g. a new attitude along a trajectory): Van Loan per
  /// noise part (structure-aware, sharing the model's Phi). The discretization is cached, so
  /// repeated steps with the same F and dt cost only the products. Throws on bad F or dt;
  /// returns false (parts unchanged) when the discretization overflows.
  bool Advance(const Matrix& F, double dt);
  /// Advances with a given Phi and per-part Qd (parts() order; zero matrices for initial parts).
  void Advance(const Matrix& Phi, const std::vector<Matrix>& qd_parts);

  double time() const { return time_; }
  const std::vector<BudgetSource>& sources() const { return sources_; }
  /// The n x n covariance of each part, in sources() order.
  const std::vector<Matrix>& parts() const { return parts_; }
  /// The parts for a caller that applies a fixed-gain update to each of them (the Joseph form
  /// (I - K H) P (I - K H)^T is linear in P; `docs/analysis.md#error-budget-with-updates`).
  std::vector<Matrix>& mutable_parts() { return parts_; }
  /// Sum of the parts: the total covariance.
  Matrix Total() const;
  /// n x sources(): column s is the diagonal of part s (variance contributions).
  Matrix Variances() const;

 private:
  void ComputeNoiseParts(const Matrix& G);

  const LinearModel* model_;
  std::vector<BudgetSource> sources_;
  std::vector<Matrix> parts_;
  std::vector<Matrix> w_parts_;  // W of each noise part (empty matrix for initial parts)
  DiscretizationOptions options_;
  // Cache of the last discretization.
  Matrix cached_F_;
  Matrix cached_G_;
  double cached_dt_ = 0.0;
  Matrix phi_;
  std::vector<Matrix> qd_;
  Matrix tmp_;
  double time_ = 0.0;
};

}  // namespace covprop
