#include "common.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <new>
#include <system_error>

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

std::string JsonEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size() + 8);
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const size_t n = text.size();
  size_t i = 0;
  while (i < n) {
    const unsigned char c = s[i];
    if (c < 0x80) {
      switch (c) {
        case '"': out += "\\\""; break;
        case '\\': out += "\\\\"; break;
        case '\b': out += "\\b"; break;
        case '\f': out += "\\f"; break;
        case '\n': out += "\\n"; break;
        case '\r': out += "\\r"; break;
        case '\t': out += "\\t"; break;
        default:
          if (c < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            out += buf;
          } else {
            out.push_back(static_cast<char>(c));
          }
      }
      ++i;
      continue;
    }
    // Multi-byte UTF-8: copy a well-formed sequence, replace anything else by U+FFFD.
    size_t len = 0;
    unsigned int cp = 0;
    if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
      cp = c & 0x1F;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      cp = c & 0x0F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      cp = c & 0x07;
    }
    bool ok = len > 0 && i + len <= n;
    for (size_t k = 1; ok && k < len; ++k) {
      if ((s[i + k] & 0xC0) != 0x80) ok = false;
      cp = (cp << 6) | (s[i + k] & 0x3F);
    }
    // Reject overlong forms, surrogates and code points above U+10FFFF.
    if (ok && ((len == 3 && cp < 0x800) || (len == 4 && (cp < 0x10000 || cp > 0x10FFFF)) ||
               (cp >= 0xD800 && cp <= 0xDFFF)))
      ok = false;
    if (ok) {
      out.append(text, i, len);
      i += len;
    } else {
      out += "\xEF\xBF\xBD";
      ++i;
    }
  }
  return out;
}

std::string JsonObject::Number(double value) {
  return std::isfinite(value) ? FormatDouble17(value) : std::string("null");
}

JsonObject& JsonObject::Add(const std::string& key, double value) {
  return AddRaw(key, Number(value));
}

JsonObject& JsonObject::Add(const std::string& key, int value) {
  return AddRaw(key, std::to_string(value));
}

JsonObject& JsonObject::Add(const std::string& key, long long value) {
  return AddRaw(key, std::to_string(value));
}

JsonObject& JsonObject::Add(const std::string& key, bool value) {
  return AddRaw(key, value ? "true" : "false");
}

namespace {

// Built by appending: GCC 12 warns falsely (-Wrestrict) on "literal" + std::string&&.
std::string Quoted(const std::string& text) {
  std::string out(1, '"');
  out.append(JsonEscape(text));
  out.push_back('"');
  return out;
}

}  // namespace

JsonObject& JsonObject::Add(const std::string& key, const std::string& value) {
  return AddRaw(key, Quoted(value));
}

JsonObject& JsonObject::Add(const std::string& key, const char* value) {
  return Add(key, std::string(value ? value : ""));
}

JsonObject& JsonObject::Add(const std::string& key, const std::vector<std::string>& values) {
  std::string json = "[";
  for (size_t i = 0; i < values.size(); ++i) {
    if (i) json += ", ";
    json += Quoted(values[i]);
  }
  json += "]";
  return AddRaw(key, json);
}

JsonObject& JsonObject::AddNull(const std::string& key) { return AddRaw(key, "null"); }

JsonObject& JsonObject::AddRaw(const std::string& key, const std::string& json) {
  members_.emplace_back(key, json);
  return *this;
}

std::string JsonObject::Str() const {
  std::string out = "{";
  for (size_t i = 0; i < members_.size(); ++i) {
    out += i ? ",\n  " : "\n  ";
    out += Quoted(members_[i].first);
    out += ": ";
    out += members_[i].second;
  }
  out += members_.empty() ? "}\n" : "\n}\n";
  return out;
}

}  // namespace covprop::cli
