#pragma once
/// \file
/// Reading a model file's YAML (docs/model-files.md): one-line FILE:LINE messages and the
/// MapReader, which wraps one mapping, hands out typed, validated values (unit suffixes
/// converted to SI) and remembers which keys were read, so that every key nobody asked for is
/// reported as unknown. Private to models/src (yaml-cpp stays inside the model-file loader).

#include <yaml-cpp/yaml.h>

#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/core/types.hpp"
#include "covprop/models/internal/format.hpp"

namespace covprop::model_file_internal {

/// 1-based line of a YAML position, 0 when there is none.
long LineOf(const YAML::Mark& mark);
long LineOf(const YAML::Node& node);
/// "a single value", "a list", "a mapping" or "nothing", for "expected X, got Y".
const char* KindOf(const YAML::Node& node);

/// InputError(file, line, problem) whose message stays one line whatever the file holds.
InputError OneLineInputError(const std::string& file, long line, const std::string& problem);
/// Throws "FILE:LINE: key 'KEY': PROBLEM".
[[noreturn]] void FailAt(const std::string& file, long line, const std::string& key,
                         const std::string& problem);

/// A value of the file as the loader's messages echo it (10 significant digits).
inline std::string Num(double v) { return FormatNumber(v, 10); }

/// Parses a YAML scalar as a finite double; false and the reason otherwise.
bool ParseNumber(const std::string& text, double* value, std::string* why);

/// Unit suffixes (model_file_units.cpp): a key `<base>_<suffix>` holds the value of `<base>` in
/// the unit named by the suffix. Linear units: SI value = number * factor.
const std::map<std::string, double>& LinearUnits();
/// Noise-density units of a random-walk coefficient N; the PSD is (N * factor)^2.
const std::map<std::string, double>& DensityUnits();

/// One YAML mapping of the file. `path` names it in messages ("blocks[2]", "accel.bias").
class MapReader {
 public:
  MapReader(const std::string& file, const YAML::Node& node, const std::string& path);

  const std::string& file() const { return file_; }
  long line() const { return LineOf(node_); }
  std::string Key(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }
  const std::vector<std::string>& KeyNames() const { return order_; }
  /// Renames the path of later messages (a block is named by its `name:` once known).
  void SetPath(const std::string& path) { path_ = path; }

  bool Has(const std::string& key) const { return entries_.count(key) != 0; }

  /// The value of a key (marked as read); "missing (required)" when absent.
  YAML::Node Get(const std::string& key);
  long LineOfKey(const std::string& key) const;

  [[noreturn]] void Fail(const std::string& key, const std::string& problem) const;
  /// Fail() at the line of `node` (an entry of a list), else at the key's line.
  [[noreturn]] void FailNode(const YAML::Node& node, const std::string& key,
                             const std::string& problem) const;

  double NumberOf(const YAML::Node& node, const std::string& key) const;
  double Number(const std::string& key) { return NumberOf(Get(key), key); }
  double Number(const std::string& key, double default_value) {
    return Has(key) ? Number(key) : default_value;
  }
  double Positive(const std::string& key);

  std::string String(const std::string& key);
  std::string String(const std::string& key, const std::string& default_value) {
    return Has(key) ? String(key) : default_value;
  }
  bool Bool(const std::string& key, bool default_value);
  std::vector<std::string> Strings(const std::string& key);

  Vector VectorOf(const YAML::Node& n, const std::string& key) const;
  Vector VectorValue(const std::string& key) { return VectorOf(Get(key), key); }
  /// A list of `size` numbers, or one number for all.
  Vector VectorValue(const std::string& key, Eigen::Index size);

  Matrix MatrixOf(const YAML::Node& n, const std::string& key) const;
  Matrix MatrixValue(const std::string& key) { return MatrixOf(Get(key), key); }
  Matrix MatrixValue(const std::string& key, Eigen::Index rows, Eigen::Index cols);

  /// A covariance or intensity: one variance (times I), a list of variances (diagonal) or a
  /// full symmetric matrix; the diagonal must be >= 0.
  Matrix Covariance(const std::string& key, Eigen::Index n);

  /// The key that gives quantity `base`: `base` itself (SI) or `base_<unit>`; "" when none.
  /// Two spellings of one quantity are an error. With `density`, the noise-density suffixes
  /// are accepted too (their value is a random-walk coefficient, squared into a PSD).
  std::string QuantityKey(const std::string& base, bool density) const;
  /// The SI value of quantity `base` (see QuantityKey).
  std::optional<double> Quantity(const std::string& base, bool density = false);
  /// Quantity() for a vector of `size` entries (one number is used for all).
  std::optional<Vector> VectorQuantity(const std::string& base, Eigen::Index size);
  /// Quantity() that must be >= 0 (sigmas, PSDs: "negative variance").
  std::optional<double> NonNegativeQuantity(const std::string& base, bool density = false);
  /// Quantity() that must be > 0 (correlation times, frequencies, lengths).
  std::optional<double> PositiveQuantity(const std::string& base);

  /// Reports the first key that nobody read.
  void Finish(const std::string& hint = "") const;

 private:
  std::string file_;
  YAML::Node node_;
  std::string path_;
  std::map<std::string, std::pair<YAML::Node, YAML::Node>> entries_;
  std::vector<std::string> order_;
  std::set<std::string> used_;
};

}  // namespace covprop::model_file_internal
