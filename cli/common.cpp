#include "common.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <new>
#include <system_error>

#include "covprop/core/atomic_file.hpp"
#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/matrix_market.hpp"

namespace covprop::cli {

void FailBadInput(const std::string& message) { throw CliError(kExitBadInput, message); }

void ThrowIfInterrupted() {
  if (CancellationRequested())
    throw CliError(kExitInterrupted, "interrupted: stopped before writing any result");
}

std::string OneLine(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    if (c == '\n' || c == '\r' || c == '\t' || c == '\v' || c == '\f') {
      if (!out.empty() && out.back() != ' ') out.push_back(' ');
    } else {
      out.push_back(c);
    }
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

void PrintError(const std::string& message) {
  std::cerr << "covprop: " << OneLine(message) << '\n' << std::flush;
}

void PrintWarning(const std::string& message) {
  std::cerr << "warning: " << OneLine(message) << '\n' << std::flush;
}

void PrintWarnings(const std::vector<std::string>& messages) {
  for (const std::string& m : messages) PrintWarning(m);
}

namespace {

// Prefixes `path` unless the message already names it (the reader's messages start with it).
std::string NameFile(const std::string& path, const std::string& message) {
  if (message.find(path) != std::string::npos) return message;
  return path + ": " + message;
}

}  // namespace

Matrix ReadMatrixChecked(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  // Checked here so the message is the same whatever the reader says about missing files.
  if (!fs::exists(path, ec)) FailBadInput(path + ": no such file");
  if (fs::is_directory(path, ec)) FailBadInput(path + ": is a directory, not a matrix file");
  Matrix m;
  try {
    m = ReadMatrixMarket(path);
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const InputError& e) {
    FailBadInput(NameFile(path, e.what()));
  } catch (const std::exception& e) {
    FailBadInput(NameFile(path, e.what()));
  }
  // The reader rejects non-finite entries too; checked again so the tool never depends on it.
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m(i, j)))
        FailBadInput(path + ": non-finite entry at (" + std::to_string(i + 1) + ", " +
                     std::to_string(j + 1) + ")");
  return m;
}

std::string NonEmptyFileName(const std::string& value) {
  return value.empty() ? std::string("empty file name") : std::string();
}

std::string SizeText(const Matrix& m) {
  return std::to_string(m.rows()) + " x " + std::to_string(m.cols());
}

void CheckOutputPath(const std::string& path, const std::string& option_name) {
  namespace fs = std::filesystem;
  if (path.empty()) FailBadInput(option_name + ": empty file name");
  std::error_code ec;
  if (fs::is_directory(path, ec))
    FailBadInput(option_name + " " + path + ": is a directory, not a file name");
  fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) return;  // current directory
  if (!fs::is_directory(parent, ec))
    FailBadInput(option_name + " " + path + ": directory " + parent.string() + " does not exist");
}

void WriteMatrixOrStdout(const std::string& path, const Matrix& m) {
  // Write failures are not bad input (the path was checked beforehand): exit status 1.
  ThrowIfInterrupted();
  if (path.empty()) {
    bool ok = true;
    try {
      WriteMatrixMarket(std::cout, m);
      std::cout.flush();
    } catch (const std::bad_alloc&) {
      throw;
    } catch (const std::exception&) {
      ok = false;
    }
    if (!ok || !std::cout)
      throw CliError(kExitFailure, "cannot write the result to standard output");
    return;
  }
  try {
    WriteMatrixMarket(path, m);
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    throw CliError(kExitFailure, NameFile(path, e.what()));
  }
}

void WriteTextFile(const std::string& path, const std::string& text) {
  // Write failures are not bad input (the path was checked beforehand): exit status 1.
  ThrowIfInterrupted();
  try {
    WriteFileAtomically(path, text);
  } catch (const InputError& e) {
    throw CliError(kExitFailure, e.what());
  }
}

double ParsePositiveSeconds(const std::string& text, const std::string& option) {
  const std::string what = option + ": '" + text + "' is not a finite number > 0 (seconds)";
  if (text.empty() || text.find_first_not_of("0123456789.eE+-") != std::string::npos)
    FailBadInput(what);
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(v) || !(v > 0)) FailBadInput(what);
  return v;
}

std::string FormatDouble17(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

std::string FormatComplex(double re, double im, int digits) {
  char buf[80];
  if (im == 0.0) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, re);
  } else {
    std::snprintf(buf, sizeof buf, "%.*g%s%.*gi", digits, re, im < 0 ? "-" : "+", digits,
                  std::fabs(im));
  }
  return buf;
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) out += (i ? ", " : "") + names[i];
  return out;
}

}  // namespace covprop::cli
