#pragma once
/// \file
/// Text helpers shared by the models layer: numbers in messages and the reason of an IsValid().

#include <cstdio>
#include <string>

namespace covprop {

/// `v` with `digits` significant digits (printf's %g). 17, the default, round-trips every double
/// (the library's own messages); the model-file loader echoes a file's values with 10.
inline std::string FormatNumber(double v, int digits = 17) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

/// Stores `reason` in `*error` (when `error` is not null) and returns false: the tail of an
/// IsValid(std::string* error).
inline bool Invalid(std::string* error, const std::string& reason) {
  if (error) *error = reason;
  return false;
}

}  // namespace covprop
