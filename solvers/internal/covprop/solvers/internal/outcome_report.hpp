#pragma once
/// \file
/// The tail every solver's BriefReport() shares: the outcome (status, then the residual and
/// iterations on success or the message on failure), the time and the warning count, in one
/// wording for all solvers.

#include <sstream>
#include <string>
#include <vector>

#include "covprop/core/status.hpp"

namespace covprop::internal {

/// Appends ": STATUS, relative residual R[, K iterations]" (success) or ": STATUS (message)",
/// then ", T s" and ", W warning(s)" when there are warnings. `num` formats a number (each
/// solver's own significant digits).
template <class Format>
void AppendOutcome(std::ostringstream* s, Status status, const std::string& message,
                   double relative_residual, int iterations, double seconds,
                   const std::vector<std::string>& warnings, Format num) {
  *s << ": " << ToString(status);
  if (status == Status::kSuccess) {
    *s << ", relative residual " << num(relative_residual);
    if (iterations > 0) *s << ", " << iterations << " iterations";
  } else if (!message.empty()) {
    *s << " (" << message << ")";
  }
  *s << ", " << num(seconds) << " s";
  if (!warnings.empty()) *s << ", " << warnings.size() << " warning(s)";
}

/// The tail of a low-rank solve's FullReport() (LowRankSummary, LowRankRiccatiSummary: the
/// same field names): the shifts (at most 24), the residual history, the timings and the
/// warnings. `num` formats a double and a std::complex<double>.
template <class LowRankSolveSummary, class Format>
void AppendLowRankDetails(std::ostringstream* s, const LowRankSolveSummary& x, Format num) {
  *s << "  shifts (" << x.shifts.size() << "):";
  for (size_t k = 0; k < x.shifts.size() && k < 24; ++k) *s << " " << num(x.shifts[k]);
  if (x.shifts.size() > 24) *s << " ...";
  *s << "\n  residual history:";
  for (double r : x.residual_history) *s << " " << num(r);
  *s << "\n  seconds: shifts " << num(x.seconds_shifts) << ", iteration "
     << num(x.seconds_iteration) << " (factorizations " << num(x.seconds_factorization)
     << "), compression " << num(x.seconds_compression) << ", residual "
     << num(x.seconds_residual) << ", total " << num(x.seconds) << "\n";
  for (const std::string& w : x.warnings) *s << "  warning: " << w << "\n";
}

}  // namespace covprop::internal
