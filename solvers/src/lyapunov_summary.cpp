// LyapunovSummary's reports, and the number formatting of every Lyapunov message.
#include "covprop/solvers/lyapunov.hpp"

#include <cmath>
#include <complex>
#include <cstdio>
#include <sstream>
#include <string>

#include "covprop/solvers/internal/lyapunov_impl.hpp"
#include "covprop/solvers/internal/outcome_report.hpp"

namespace covprop {

namespace internal::lyapunov {

std::string ComplexString(std::complex<double> z) {
  if (z.imag() == 0.0) return Num(z.real(), 6);
  return Num(z.real(), 6) + (z.imag() < 0 ? "-" : "+") + Num(std::abs(z.imag()), 6) + "i";
}

}  // namespace internal::lyapunov

using internal::lyapunov::ComplexString;
using internal::lyapunov::Num;

std::string LyapunovSummary::BriefReport() const {
  std::ostringstream s;
  s << "covprop lyap " << ToString(kind) << (generalized ? " (generalized)" : "") << ", n = " << n
    << ", method " << ToString(method);
  internal::AppendOutcome(&s, status, message, relative_residual, iterations, seconds, warnings,
                          [](double v) { return Num(v); });
  return s.str();
}

std::string LyapunovSummary::FullReport() const {
  std::ostringstream s;
  s << "Lyapunov solve summary\n";
  s << "  equation           " << ToString(kind)
    << (kind == EquationKind::kContinuous ? (generalized ? ": A P E' + E P A' + Q = 0"
                                                         : ": F P + P F' + Q = 0")
                                          : (generalized ? ": A P A' - E P E' + Q = 0"
                                                         : ": P = A P A' + Q"))
    << "\n";
  s << "  n                  " << n << "\n";
  s << "  method             " << ToString(method) << "\n";
  s << "  status             " << ToString(status) << (message.empty() ? "" : ": " + message)
    << "\n";
  s << "  relative residual  " << Num(relative_residual) << "\n";
  s << "  iterations         " << iterations << "\n";
  s << "  refinement steps   " << refinement_steps << "\n";
  s << "  sep estimate       " << (std::isnan(sep_estimate) ? "not estimated" : Num(sep_estimate))
    << "\n";
  s << "  rcond estimate     "
    << (std::isnan(rcond_estimate) ? "not estimated" : Num(rcond_estimate)) << "\n";
  s << "  stable             " << (stable ? "yes" : "no") << "\n";
  s << "  covariance         " << (is_covariance ? "yes (stable, Q symmetric PSD)" : "no") << "\n";
  s << "  time               " << Num(seconds) << " s\n";
  for (const auto& [a, b] : offending_eigenvalues)
    s << "  offending pair     " << ComplexString(a) << ", " << ComplexString(b) << "\n";
  for (const auto& w : warnings) s << "  warning            " << w << "\n";
  return s.str();
}

}  // namespace covprop
