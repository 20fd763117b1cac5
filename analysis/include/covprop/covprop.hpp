#pragma once
/// \file
/// covprop's public API in one include: every public header of the four layers
/// (core <- solvers <- models <- analysis; docs/architecture.md).
///
///     #include <covprop/covprop.hpp>
///
///     covprop::Matrix P;  // solves F P + P F^T + Q = 0
///     covprop::LyapunovSummary s =
///         covprop::SolveLyapunov(covprop::EquationKind::kContinuous, F, Q, &P);
///
/// Internal headers (covprop/solvers/internal/) are not part of the API and are not installed.

// core
#include "covprop/core/atomic_file.hpp"
#include "covprop/core/block_sparse.hpp"
#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/extended_precision.hpp"
#include "covprop/core/linear_model.hpp"
#include "covprop/core/matrix_market.hpp"
#include "covprop/core/state_layout.hpp"
#include "covprop/core/types.hpp"
// solvers
#include "covprop/solvers/block_propagation.hpp"
#include "covprop/solvers/block_triangular.hpp"
#include "covprop/solvers/continuous_propagation.hpp"
#include "covprop/solvers/discretization.hpp"
#include "covprop/solvers/filter.hpp"
#include "covprop/solvers/low_rank.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "covprop/solvers/propagation.hpp"
#include "covprop/solvers/riccati.hpp"
#include "covprop/solvers/square_root.hpp"
// models
#include "covprop/models/augmentation.hpp"
#include "covprop/models/imu_error_models.hpp"
#include "covprop/models/ins_error_model.hpp"
#include "covprop/models/model_file.hpp"
#include "covprop/models/shaping_filters.hpp"
#include "covprop/models/trajectory.hpp"
#include "covprop/models/units.hpp"
// analysis
#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/analysis/error_budget.hpp"
#include "covprop/analysis/filter_steady_state.hpp"
#include "covprop/analysis/monte_carlo.hpp"
#include "covprop/analysis/output_spectrum.hpp"
#include "covprop/analysis/spectral_estimation.hpp"
#include "covprop/analysis/steady_state.hpp"
