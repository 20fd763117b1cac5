#pragma once
/// \file
/// The tool's small JSON writer: escaped strings and one object with its keys in order (the
/// `--json` output of every command).

#include <complex>
#include <string>
#include <utility>
#include <vector>

namespace covprop::cli {

/// Escapes `text` as the contents of a JSON string (quotes not included). Invalid UTF-8 bytes
/// become U+FFFD so the output is always valid JSON.
std::string JsonEscape(const std::string& text);

/// Builds one JSON object, key order preserved. Non-finite doubles are written as null; finite
/// ones with 17 significant digits.
class JsonObject {
 public:
  JsonObject& Add(const std::string& key, double value);
  JsonObject& Add(const std::string& key, int value);
  JsonObject& Add(const std::string& key, long long value);
  JsonObject& Add(const std::string& key, bool value);
  JsonObject& Add(const std::string& key, const std::string& value);
  JsonObject& Add(const std::string& key, const char* value);
  JsonObject& Add(const std::string& key, const std::vector<std::string>& values);
  JsonObject& AddNull(const std::string& key);
  /// Adds an already formatted JSON value (array, nested object).
  JsonObject& AddRaw(const std::string& key, const std::string& json);

  /// The object, one key per line, with a trailing newline.
  std::string Str() const;

  /// A JSON number (or null when not finite), as used by Add(double).
  static std::string Number(double value);

 private:
  std::vector<std::pair<std::string, std::string>> members_;
};

/// A JSON array of numbers (null for non-finite ones).
std::string JsonNumberArray(const std::vector<double>& values);
/// A JSON array of strings.
std::string JsonStringArray(const std::vector<std::string>& values);
/// A JSON array of [re, im] pairs.
std::string JsonComplexArray(const std::vector<std::complex<double>>& values);

/// The members every low-rank solve reports (LowRankSummary of `lyap --b`,
/// LowRankRiccatiSummary of `riccati --b`: the same field names), from "status" to the
/// timings, in one order for both commands.
template <class LowRankSolveSummary>
void AddLowRankSolve(JsonObject* json, const LowRankSolveSummary& s, const char* status) {
  json->Add("status", status)
      .Add("message", s.message)
      .Add("relative_residual", s.relative_residual)
      .Add("rhs_relative_residual", s.rhs_relative_residual)
      .Add("exact_residual", s.exact_residual)
      .Add("seconds", s.seconds)
      .Add("iterations", s.iterations)
      .Add("rank", s.rank)
      .Add("columns_before_compression", s.columns_before_compression)
      .Add("factorizations", s.factorizations)
      .Add("factorization", s.factorization)
      .Add("warnings", s.warnings)
      .Add("generalized", s.generalized)
      .Add("symmetric", s.symmetric)
      .Add("factor", true)
      .AddRaw("residual_history", JsonNumberArray(s.residual_history))
      .AddRaw("shifts", JsonComplexArray(s.shifts))
      .Add("seconds_shifts", s.seconds_shifts)
      .Add("seconds_iteration", s.seconds_iteration)
      .Add("seconds_factorization", s.seconds_factorization)
      .Add("seconds_compression", s.seconds_compression)
      .Add("seconds_residual", s.seconds_residual);
}

}  // namespace covprop::cli
