#pragma once
/// \file
/// Numbers in the solvers' messages and reports: one formatting for every summary and error text.

#include <cstdio>
#include <string>

namespace covprop::internal {

/// printf `%.<digits>g` (3 significant digits unless told).
inline std::string Num(double v, int digits = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

}  // namespace covprop::internal
