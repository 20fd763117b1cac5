/// \file
/// LowRankRiccatiOptions::IsValid and the reports of LowRankRiccatiSummary
/// (low_rank_riccati.hpp).

#include <cmath>
#include <complex>
#include <sstream>
#include <string>

#include "covprop/solvers/internal/lr_adi_solver.hpp"  // Num
#include "covprop/solvers/low_rank_riccati.hpp"
#include "covprop/solvers/internal/outcome_report.hpp"

namespace covprop {

using internal::lr::Num;

bool LowRankRiccatiOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!(tolerance > 0.0 && tolerance < 1.0)) return fail("tolerance must be in (0, 1)");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  for (const std::complex<double>& s : shifts)
    if (!(std::isfinite(s.real()) && std::isfinite(s.imag()) && s.real() < 0.0))
      return fail("shifts: every shift must be finite with Re < 0");
  if (num_shifts < 1) return fail("num_shifts must be >= 1");
  if (arnoldi_steps_plus < 1) return fail("arnoldi_steps_plus must be >= 1");
  if (arnoldi_steps_minus < 0) return fail("arnoldi_steps_minus must be >= 0");
  if (!(compression_fraction >= 0.0 && compression_fraction <= 1.0))
    return fail("compression_fraction must be in [0, 1]");
  if (!(symmetry_tolerance >= 0.0 && symmetry_tolerance < 1.0))
    return fail("symmetry_tolerance must be in [0, 1)");
  return true;
}

std::string LowRankRiccatiSummary::BriefReport() const {
  std::ostringstream s;
  s << "radi (continuous, n " << n << "): " << ToString(status) << ", rank " << rank << ", "
    << iterations << " iterations, relative residual " << Num(relative_residual)
    << (exact_residual ? "" : " (estimate)") << ", " << Num(seconds) << " s";
  return s.str();
}

std::string LowRankRiccatiSummary::FullReport() const {
  std::ostringstream s;
  s << BriefReport() << "\n";
  if (!message.empty()) s << "  message: " << message << "\n";
  s << "  n " << n << ", m " << m << ", p " << p
    << (generalized ? ", generalized (E given)" : ", E = I")
    << (symmetric ? ", symmetric pencil" : "") << ", factorization " << factorization << "\n";
  s << "  columns before compression " << columns_before_compression << ", rank " << rank
    << ", numeric factorizations " << factorizations << "\n";
  s << "  residual: relative " << Num(relative_residual) << ", ||R||/||B'B|| "
    << Num(rhs_relative_residual) << (exact_residual ? " (exact)" : " (RADI value)") << "\n";
  internal::AppendLowRankDetails(&s, *this, [](const auto& v) { return Num(v); });
  return s.str();
}

}  // namespace covprop
