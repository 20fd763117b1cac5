/// \file
/// LowRankSummary's reports, and the number formatting of every low-rank ADI message.

#include "covprop/solvers/low_rank.hpp"

#include <sstream>
#include <string>

#include "covprop/solvers/internal/lr_adi_solver.hpp"
#include "covprop/solvers/internal/outcome_report.hpp"

namespace covprop {

namespace internal::lr {

std::string Num(Complex z) {
  std::ostringstream s;
  s.precision(4);
  s << z.real();
  if (z.imag() != 0.0) s << (z.imag() > 0 ? "+" : "") << z.imag() << "i";
  return s.str();
}

}  // namespace internal::lr

using internal::lr::Num;

std::string LowRankSummary::BriefReport() const {
  std::ostringstream s;
  s << "lr-adi (" << (kind == EquationKind::kContinuous ? "continuous" : "discrete") << ", n "
    << n << "): " << ToString(status) << ", rank " << rank << ", " << iterations
    << " iterations, relative residual " << Num(relative_residual)
    << (exact_residual ? "" : " (estimate)") << ", " << Num(seconds) << " s";
  return s.str();
}

std::string LowRankSummary::FullReport() const {
  std::ostringstream s;
  s << BriefReport() << "\n";
  if (!message.empty()) s << "  message: " << message << "\n";
  s << "  n " << n << ", m " << m << (generalized ? ", generalized (E given)" : ", E = I")
    << (symmetric ? ", symmetric pencil" : "") << ", factorization " << factorization << "\n";
  s << "  columns before compression " << columns_before_compression << ", rank " << rank
    << ", numeric factorizations " << factorizations << "\n";
  s << "  residual: contract " << Num(relative_residual) << ", ||R||/||B'B|| "
    << Num(rhs_relative_residual)
    << (!exact_residual ? " (ADI estimate)"
                        : residual_by_identity ? " (exact, by the ADI identity)" : " (exact)")
    << "\n";
  internal::AppendLowRankDetails(&s, *this, [](const auto& v) { return Num(v); });
  return s.str();
}

}  // namespace covprop
