#pragma once
/// \file
/// Exceptions for bad input. Numerical outcomes are never exceptions: solvers return a status.

#include <stdexcept>
#include <string>

namespace covprop {

/// Bad input: an unreadable or malformed file, a non-finite entry, a dimension mismatch or an
/// invalid option. `what()` is one line, "file:line: problem" where a file and line are known.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
  InputError(const std::string& file, long line, const std::string& problem)
      : std::runtime_error(Format(file, line, problem)), file_(file), line_(line) {}

  /// The file the problem is in (empty when the input did not come from a file).
  const std::string& file() const { return file_; }
  /// 1-based line of the problem, 0 when no line applies.
  long line() const { return line_; }

 private:
  static std::string Format(const std::string& file, long line, const std::string& problem) {
    // Appended piece by piece: GCC 12 warns (-Wrestrict, a false positive) on `s += ":" + ...`.
    std::string s = file;
    if (line > 0) {
      s.push_back(':');
      s.append(std::to_string(line));
    }
    if (!s.empty()) s.append(": ");
    s.append(problem);
    return s;
  }
  std::string file_;
  long line_ = 0;
};

}  // namespace covprop
