/// \file
/// The model file's YAML reading: diagnostics, numbers and the MapReader
/// (model_file_reader.hpp).

#include "model_file_reader.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>

namespace covprop::model_file_internal {

long LineOf(const YAML::Mark& mark) {
  return mark.is_null() ? 0 : static_cast<long>(mark.line) + 1;
}

long LineOf(const YAML::Node& node) { return node.IsDefined() ? LineOf(node.Mark()) : 0; }

const char* KindOf(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null: return "nothing";
    case YAML::NodeType::Scalar: return "a single value";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Map: return "a mapping";
    default: return "nothing";
  }
}

// Every message is one line whatever the file holds: control characters that a key, a name or
// a YAML error message may carry (newlines, NUL, ...) are written as \xHH (found by the fuzzer).
InputError OneLineInputError(const std::string& file, long line, const std::string& problem) {
  std::string text;
  text.reserve(problem.size());
  for (const char c : problem) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) {
      static const char kHex[] = "0123456789abcdef";
      text += "\\x";
      text += kHex[u >> 4];
      text += kHex[u & 15];
    } else {
      text += c;
    }
  }
  return InputError(file, line, text);
}

void FailAt(const std::string& file, long line, const std::string& key,
            const std::string& problem) {
  throw OneLineInputError(file, line, "key '" + key + "': " + problem);
}

/// What strtod accepts in full, except that YAML's .inf/.nan spellings and strtod's
/// inf/nan/overflow are reported as non-finite.
bool ParseNumber(const std::string& text, double* value, std::string* why) {
  std::string lower;
  for (char c : text) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  while (!lower.empty() && (lower[0] == '+' || lower[0] == '-')) lower.erase(0, 1);
  if (lower == ".inf" || lower == "inf" || lower == "infinity" || lower == ".nan" ||
      lower == "nan") {
    *why = "non-finite number '" + text + "'";
    return false;
  }
  if (text.empty()) {
    *why = "expected a number, got an empty value";
    return false;
  }
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || std::isnan(v)) {
    *why = "expected a number, got '" + text + "'";
    return false;
  }
  if (!std::isfinite(v)) {
    *why = "non-finite number '" + text + "' (out of range)";
    return false;
  }
  *value = v;
  return true;
}

// --- MapReader: keys ---------------------------------------------------------------------------

MapReader::MapReader(const std::string& file, const YAML::Node& node, const std::string& path)
    : file_(file), node_(node), path_(path) {
  if (!node.IsMap())
    FailAt(file_, LineOf(node), path_.empty() ? "(top level)" : path_,
           std::string("expected a mapping of keys, got ") + KindOf(node));
  for (auto it = node.begin(); it != node.end(); ++it) {
    if (!it->first.IsScalar())
      FailAt(file_, LineOf(it->first), path_, "a key must be a plain word");
    const std::string key = it->first.Scalar();
    if (entries_.count(key)) FailAt(file_, LineOf(it->first), Key(key), "given twice");
    entries_[key] = {it->first, it->second};
    order_.push_back(key);
  }
}

YAML::Node MapReader::Get(const std::string& key) {
  const auto it = entries_.find(key);
  if (it == entries_.end()) FailAt(file_, line(), Key(key), "missing (required)");
  used_.insert(key);
  return it->second.second;
}

long MapReader::LineOfKey(const std::string& key) const {
  const auto it = entries_.find(key);
  return it == entries_.end() ? line() : LineOf(it->second.first);
}

void MapReader::Fail(const std::string& key, const std::string& problem) const {
  FailAt(file_, LineOfKey(key), Key(key), problem);
}

void MapReader::FailNode(const YAML::Node& node, const std::string& key,
                         const std::string& problem) const {
  const long l = LineOf(node);
  FailAt(file_, l > 0 ? l : LineOfKey(key), Key(key), problem);
}

void MapReader::Finish(const std::string& hint) const {
  for (const std::string& key : order_)
    if (!used_.count(key))
      FailAt(file_, LineOf(entries_.at(key).first), Key(key),
             "unknown key" + (hint.empty() ? std::string() : " (" + hint + ")"));
}

// --- MapReader: scalars and lists --------------------------------------------------------------

double MapReader::NumberOf(const YAML::Node& node, const std::string& key) const {
  if (!node.IsScalar())
    FailNode(node, key, std::string("expected a number, got ") + KindOf(node));
  double v = 0.0;
  std::string why;
  if (!ParseNumber(node.Scalar(), &v, &why)) FailNode(node, key, why);
  return v;
}

double MapReader::Positive(const std::string& key) {
  const double v = Number(key);
  if (!(v > 0.0)) Fail(key, "must be > 0, got " + Num(v));
  return v;
}

std::string MapReader::String(const std::string& key) {
  const YAML::Node n = Get(key);
  if (!n.IsScalar()) FailNode(n, key, std::string("expected a word, got ") + KindOf(n));
  return n.Scalar();
}

bool MapReader::Bool(const std::string& key, bool default_value) {
  if (!Has(key)) return default_value;
  const YAML::Node n = Get(key);
  if (n.IsScalar()) {
    const std::string s = n.Scalar();
    if (s == "true" || s == "yes" || s == "on") return true;
    if (s == "false" || s == "no" || s == "off") return false;
  }
  FailNode(n, key, "expected true or false");
}

std::vector<std::string> MapReader::Strings(const std::string& key) {
  const YAML::Node n = Get(key);
  if (!n.IsSequence()) FailNode(n, key, std::string("expected a list, got ") + KindOf(n));
  std::vector<std::string> out;
  for (size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsScalar())
      FailNode(n[i], key, "entry " + std::to_string(i + 1) + ": expected a word, got " +
                              KindOf(n[i]));
    out.push_back(n[i].Scalar());
  }
  return out;
}

// --- MapReader: vectors and matrices -----------------------------------------------------------

Vector MapReader::VectorOf(const YAML::Node& n, const std::string& key) const {
  if (!n.IsSequence()) FailNode(n, key, std::string("expected a list, got ") + KindOf(n));
  Vector v(static_cast<Eigen::Index>(n.size()));
  for (size_t i = 0; i < n.size(); ++i) v(static_cast<Eigen::Index>(i)) = NumberOf(n[i], key);
  return v;
}

Vector MapReader::VectorValue(const std::string& key, Eigen::Index size) {
  const YAML::Node n = Get(key);
  if (n.IsScalar()) return Vector::Constant(size, NumberOf(n, key));
  const Vector v = VectorOf(n, key);
  if (v.size() != size)
    FailNode(n, key, "has " + std::to_string(v.size()) + " entries, needs " +
                         std::to_string(size));
  return v;
}

Matrix MapReader::MatrixOf(const YAML::Node& n, const std::string& key) const {
  if (!n.IsSequence())
    FailNode(n, key, std::string("expected a list of rows, got ") + KindOf(n));
  const Eigen::Index rows = static_cast<Eigen::Index>(n.size());
  Matrix m(0, 0);
  Eigen::Index cols = -1;
  for (size_t i = 0; i < n.size(); ++i) {
    const YAML::Node row = n[i];
    if (!row.IsSequence())
      FailNode(row, key, "row " + std::to_string(i + 1) +
                             ": expected a list of numbers, got " + KindOf(row));
    const Eigen::Index c = static_cast<Eigen::Index>(row.size());
    if (cols < 0) {
      cols = c;
      m.resize(rows, cols);
    } else if (c != cols) {
      FailNode(row, key, "row " + std::to_string(i + 1) + " has " + std::to_string(c) +
                             " entries, row 1 has " + std::to_string(cols));
    }
    for (size_t j = 0; j < row.size(); ++j)
      m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = NumberOf(row[j], key);
  }
  return m;
}

Matrix MapReader::MatrixValue(const std::string& key, Eigen::Index rows,
                              Eigen::Index cols) {
  const Matrix m = MatrixValue(key);
  if (m.rows() != rows || m.cols() != cols)
    Fail(key, "is " + std::to_string(m.rows()) + " x " + std::to_string(m.cols()) +
                  ", needs " + std::to_string(rows) + " x " + std::to_string(cols));
  return m;
}

// --- MapReader: covariances and quantities with units -------------------------------------------

Matrix MapReader::Covariance(const std::string& key, Eigen::Index n) {
  const YAML::Node node = Get(key);
  Matrix m;
  if (node.IsScalar()) {
    m = Matrix::Identity(n, n) * NumberOf(node, key);
  } else if (node.IsSequence() && node.size() > 0 && node[0].IsScalar()) {
    const Vector d = VectorOf(node, key);
    if (d.size() != n)
      FailNode(node, key, "has " + std::to_string(d.size()) + " entries, needs " +
                              std::to_string(n));
    m = d.asDiagonal();
  } else {
    m = MatrixOf(node, key);
    if (m.rows() != n || m.cols() != n)
      Fail(key, "is " + std::to_string(m.rows()) + " x " + std::to_string(m.cols()) +
                    ", needs " + std::to_string(n) + " x " + std::to_string(n));
  }
  for (Eigen::Index i = 0; i < n; ++i)
    if (m(i, i) < 0.0)
      Fail(key, "negative variance " + Num(m(i, i)) + " (diagonal entry " +
                    std::to_string(i + 1) + ")");
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j)
      if (m(i, j) != m(j, i))
        Fail(key, "not symmetric: entries (" + std::to_string(i + 1) + ", " +
                      std::to_string(j + 1) + ") and (" + std::to_string(j + 1) + ", " +
                      std::to_string(i + 1) + ") differ");
  return m;
}

std::string MapReader::QuantityKey(const std::string& base, bool density) const {
  std::string found;
  for (const std::string& key : order_) {
    bool match = key == base;
    if (!match && key.size() > base.size() + 1 && key.compare(0, base.size(), base) == 0 &&
        key[base.size()] == '_') {
      const std::string suffix = key.substr(base.size() + 1);
      match = LinearUnits().count(suffix) || (density && DensityUnits().count(suffix));
    }
    if (!match) continue;
    if (!found.empty())
      Fail(key, "gives '" + base + "' a second time (also as '" + found + "')");
    found = key;
  }
  return found;
}

std::optional<double> MapReader::Quantity(const std::string& base, bool density) {
  const std::string key = QuantityKey(base, density);
  if (key.empty()) return std::nullopt;
  const double v = Number(key);
  if (key == base) return v;
  const std::string suffix = key.substr(base.size() + 1);
  if (density && DensityUnits().count(suffix)) {
    if (v < 0.0) Fail(key, "a noise coefficient must be >= 0, got " + Num(v));
    const double n = v * DensityUnits().at(suffix);
    return n * n;
  }
  return v * LinearUnits().at(suffix);
}

std::optional<Vector> MapReader::VectorQuantity(const std::string& base,
                                                Eigen::Index size) {
  const std::string key = QuantityKey(base, false);
  if (key.empty()) return std::nullopt;
  Vector v = VectorValue(key, size);
  if (key != base) v *= LinearUnits().at(key.substr(base.size() + 1));
  return v;
}

std::optional<double> MapReader::NonNegativeQuantity(const std::string& base, bool density) {
  const std::optional<double> v = Quantity(base, density);
  if (v && *v < 0.0)
    Fail(QuantityKey(base, density), "must be >= 0 (a standard deviation or intensity), got " +
                                         Num(*v));
  return v;
}

std::optional<double> MapReader::PositiveQuantity(const std::string& base) {
  const std::optional<double> v = Quantity(base, false);
  if (v && !(*v > 0.0)) Fail(QuantityKey(base, false), "must be > 0, got " + Num(*v));
  return v;
}

}  // namespace covprop::model_file_internal
