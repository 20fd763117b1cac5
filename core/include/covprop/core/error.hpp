#pragma once
/// \file
/// The one exception type for bad input (`docs/architecture.md#api-vocabulary`). Numerical
/// outcomes are never exceptions: every solver, propagator and analysis returns a
/// covprop::Status (status.hpp).

#include <stdexcept>
#include <string>

namespace covprop {

/// Bad input: an unreadable or malformed file, a non-finite entry, a dimension mismatch, an
/// impossible size or an invalid option. `what()` is one line, "file:line: problem" where a file
/// and line are known. Derives from std::invalid_argument, so code that catches that (or
/// std::logic_error, or std::exception) catches covprop's input errors too; the command-line
/// tool maps it to exit status 2.
class InputError : public std::invalid_argument {
 public:
  explicit InputError(const std::string& message) : std::invalid_argument(message) {}
  InputError(const std::string& file, long line, const std::string& problem)
      : std::invalid_argument(Format(file, line, problem)), file_(file), line_(line) {}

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
