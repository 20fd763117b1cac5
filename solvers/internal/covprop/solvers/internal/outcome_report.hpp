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

}  // namespace covprop::internal
