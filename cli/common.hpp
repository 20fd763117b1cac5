#pragma once
/// \file
/// Shared pieces of the `covprop` command-line tool: exit statuses, the command table entry,
/// checked matrix and text input/output, one-line error reporting, number formats; the JSON
/// writer (json.hpp) comes with it.
///
/// Each command lives in its own translation unit (command_<name>.cpp) and exposes one
/// `CommandAction Setup<Name>(CLI::App*)` function, listed in commands.hpp and main.cpp.

#include <functional>
#include <iosfwd>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "covprop/core/types.hpp"
#include "json.hpp"

namespace covprop::cli {

/// Exit statuses fixed by docs/conventions.md.
enum ExitCode : int {
  kExitSolved = 0,            ///< solved (warnings may have been printed)
  kExitFailure = 1,           ///< anything else: solver failure, internal error, out of memory
  kExitBadInput = 2,          ///< unreadable/malformed file, non-finite entry, mismatch, bad option
  kExitNoUniqueSolution = 3,  ///< l_i + l_j ~ 0 (continuous) or l_i l_j ~ 1 (discrete)
  kExitInterrupted = 130,     ///< stopped by SIGINT (128 + 2, the shell's convention); no result
};

/// Throws CliError(kExitInterrupted, ...) when SIGINT (or SIGTERM) asked the run to stop
/// (covprop::CancellationRequested()). Commands call it before writing a result, so that an
/// interrupted run never writes one; WriteMatrixOrStdout() calls it itself.
void ThrowIfInterrupted();

/// What a command runs after the command line was parsed; returns the exit status.
using CommandAction = std::function<int()>;

/// A failure the tool reports itself: one line (without the "covprop: " prefix) and its status.
/// Thrown by commands; main() prints it and exits with `code`.
class CliError : public std::runtime_error {
 public:
  CliError(int code, const std::string& message) : std::runtime_error(message), code_(code) {}
  int code() const { return code_; }

 private:
  int code_;
};

/// Shorthand for a bad-input error (exit 2).
[[noreturn]] void FailBadInput(const std::string& message);

/// Runs a library call; the std::invalid_argument with which the library rejects input (sizes,
/// non-finite entries, options) becomes exit 2 with its message. Everything else propagates.
template <typename Call>
auto CallRejectingBadInput(Call&& call) -> decltype(call()) {
  try {
    return call();
  } catch (const std::invalid_argument& e) {
    FailBadInput(e.what());
  }
}

/// Collapses a message to one line (newlines and tabs become spaces, trailing blanks dropped),
/// so every diagnostic is exactly one line on stderr.
std::string OneLine(const std::string& text);

/// Prints "covprop: <message>" as one line on stderr.
void PrintError(const std::string& message);
/// Prints "warning: <message>" as one line on stderr.
void PrintWarning(const std::string& message);
/// PrintWarning() for each, in order.
void PrintWarnings(const std::vector<std::string>& messages);

/// Reads a Matrix Market file. Unreadable or malformed files, and non-finite entries, become a
/// bad-input error naming the file (and line where the reader knows it).
Matrix ReadMatrixChecked(const std::string& path);

/// CLI11 check for file-name arguments: "" when `value` is usable, else why not (an empty name
/// would otherwise silently mean "standard output" or "no file").
std::string NonEmptyFileName(const std::string& value);

/// "r x c", for messages.
std::string SizeText(const Matrix& m);

/// "a, b, c": the accepted values of an option, for its error message.
std::string JoinNames(const std::vector<std::string>& names);

/// Fails with bad input unless the directory that `path` would be written into exists, so a long
/// solve is not wasted on an output path that cannot work. Never creates anything.
void CheckOutputPath(const std::string& path, const std::string& option_name);

/// Writes `m` as Matrix Market `array` (17 significant digits): atomically to `path`, or to
/// standard output when `path` is empty. Failures become exit status 1 with the path named.
/// After SIGINT nothing is written: exit status 130 (see ThrowIfInterrupted()).
void WriteMatrixOrStdout(const std::string& path, const Matrix& m);

/// Writes `text` to `path` whole or not at all (covprop::WriteFileAtomically). Failures become
/// exit status 1 with the path named; after SIGINT nothing is written (exit status 130).
void WriteTextFile(const std::string& path, const std::string& text);

/// A finite decimal number > 0 written in digits (the whole text), else bad input
/// "OPTION: 'TEXT' is not a finite number > 0 (seconds)".
double ParsePositiveSeconds(const std::string& text, const std::string& option);

/// Formats a double with 17 significant digits (round-trips exactly).
std::string FormatDouble17(double x);
/// Formats a complex number compactly ("-1", "0.5+2i") with `digits` significant digits.
std::string FormatComplex(double re, double im, int digits = 6);

}  // namespace covprop::cli
