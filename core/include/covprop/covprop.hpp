#pragma once
/// \file
/// covprop's public API in one include: matrix types, input errors, Matrix Market files,
/// double-double residuals and the dense Lyapunov/Stein solvers.
///
///     #include <covprop/covprop.hpp>
///
///     covprop::Matrix P;  // solves F P + P F^T + Q = 0
///     covprop::LyapunovSummary s =
///         covprop::SolveLyapunov(covprop::EquationKind::kContinuous, F, Q, &P);
///
/// The internal/ headers are not part of the public API and are not included here.

#include "covprop/core/types.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/matrix_market.hpp"
#include "covprop/core/extended_precision.hpp"
#include "covprop/solvers/lyapunov.hpp"
