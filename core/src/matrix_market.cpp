/// \file
/// Matrix Market reader and writer. The whole input is read into memory once and parsed
/// in place with std::from_chars (no iostream per number), which keeps a 20 MB file well
/// under a second.

#include "covprop/core/matrix_market.hpp"
#include "covprop/core/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <istream>
#include <limits>
#include <memory>
#include <ostream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace covprop {
namespace {

enum class Format { kCoordinate, kArray };
enum class Field { kReal, kInteger };
// Hermitian real data is symmetric; skew-symmetric files store the strictly lower triangle
// (the diagonal is zero) and mirror it with the opposite sign.
enum class Symmetry { kGeneral, kSymmetric, kSkewSymmetric };
/// What the caller builds; decides which size limits apply at the size line.
enum class Target { kDense, kSparse };

struct Header {
  Format format = Format::kCoordinate;
  Field field = Field::kReal;
  Symmetry symmetry = Symmetry::kGeneral;
  long long rows = 0;
  long long cols = 0;
  long long entries = 0;  ///< Data entries the size line announces (nnz, or array values).
};

/// One coordinate entry, 0-based. The accessors let Eigen's setFromTriplets read it directly.
struct Entry {
  long long r;
  long long c;
  double v;
  long long row() const { return r; }
  long long col() const { return c; }
  double value() const { return v; }
};

struct Parsed {
  Header header;
  std::vector<Entry> entries;  ///< coordinate data
  std::vector<double> values;  ///< array data, in file order
};

std::string ErrnoText(int err) { return std::generic_category().message(err); }

/// a*b for non-negative operands, saturating at LLONG_MAX instead of overflowing.
long long SaturatingMul(long long a, long long b) {
  long long p = 0;
  if (__builtin_mul_overflow(a, b, &p)) return std::numeric_limits<long long>::max();
  return p;
}

bool IsSpace(char ch) { return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\f' || ch == '\v'; }

/// A token quoted for an error message: at most 40 characters, control bytes replaced, so the
/// message stays one readable line whatever the file holds.
std::string Quote(std::string_view token) {
  std::string s = "'";
  const std::size_t n = std::min<std::size_t>(token.size(), 40);
  for (std::size_t k = 0; k < n; ++k) {
    const unsigned char ch = static_cast<unsigned char>(token[k]);
    s += (ch < 0x20 || ch == 0x7f) ? '?' : static_cast<char>(ch);
  }
  if (token.size() > n) s += "...";
  return s + "'";
}

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& ch : out) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return out;
}

/// Splits `line` at whitespace into at most `max_tokens` tokens and returns how many tokens
/// the line has, capped at max_tokens + 1 (so "too many" is detectable without allocating).
int Split(std::string_view line, std::string_view* tokens, int max_tokens) {
  int count = 0;
  std::size_t k = 0;
  const std::size_t n = line.size();
  while (true) {
    while (k < n && IsSpace(line[k])) ++k;
    if (k >= n) return count;
    const std::size_t start = k;
    while (k < n && !IsSpace(line[k])) ++k;
    if (count == max_tokens) return count + 1;
    tokens[count++] = line.substr(start, k - start);
  }
}

/// True for lines that carry no data: blank (spaces, tabs, a lone CR) or `%` comments.
bool IsSkippable(std::string_view line) {
  for (char ch : line) {
    if (IsSpace(ch)) continue;
    return ch == '%';
  }
  return true;
}

/// Walks the text line by line, counting 1-based line numbers. LF ends a line; a CR before it
/// is whitespace to every consumer.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}

  bool Next(std::string_view* line) {
    if (pos_ >= text_.size()) return false;
    const void* hit = std::memchr(text_.data() + pos_, '\n', text_.size() - pos_);
    const std::size_t end =
        hit ? static_cast<std::size_t>(static_cast<const char*>(hit) - text_.data()) : text_.size();
    *line = text_.substr(pos_, end - pos_);
    pos_ = hit ? end + 1 : end;
    ++line_;
    return true;
  }
  /// Next line that carries data (skips blank and comment lines).
  bool NextData(std::string_view* line) {
    while (Next(line)) {
      if (!IsSkippable(*line)) return true;
    }
    return false;
  }
  long line() const { return line_; }
  std::size_t remaining() const { return text_.size() - pos_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  long line_ = 0;
};

class Parser {
 public:
  Parser(std::string_view text, const std::string& name, const MatrixMarketLimits& limits,
         Target target)
      : reader_(text), name_(name), limits_(limits), target_(target) {}

  Parsed Run() {
    Parsed p;
    ParseBanner(&p.header);
    ParseSize(&p.header);
    if (p.header.format == Format::kCoordinate) {
      ParseCoordinate(p.header, &p.entries);
    } else {
      ParseArray(p.header, &p.values);
    }
    return p;
  }

 private:
  [[noreturn]] void Fail(const std::string& problem) const {
    throw InputError(name_, reader_.line(), problem);
  }

  void ParseBanner(Header* h) {
    std::string_view line;
    if (!reader_.Next(&line)) Fail("empty file (no Matrix Market banner)");
    std::string_view tok[5];
    const int n = Split(line, tok, 5);
    if (n == 0 || Lower(tok[0]) != "%%matrixmarket") {
      Fail(
          "missing Matrix Market banner: the first line must be '%%MatrixMarket matrix "
          "coordinate|array real|integer general|symmetric'");
    }
    if (n != 5) {
      Fail(
          "malformed Matrix Market banner: expected '%%MatrixMarket matrix "
          "coordinate|array real|integer general|symmetric'");
    }
    const std::string object = Lower(tok[1]);
    const std::string format = Lower(tok[2]);
    const std::string field = Lower(tok[3]);
    const std::string symmetry = Lower(tok[4]);
    if (object != "matrix")
      Fail("unknown object " + Quote(tok[1]) + " in banner (expected 'matrix')");

    if (format == "coordinate") {
      h->format = Format::kCoordinate;
    } else if (format == "array") {
      h->format = Format::kArray;
    } else {
      Fail("unknown format " + Quote(tok[2]) + " in banner (expected coordinate or array)");
    }

    if (field == "real" || field == "double") {
      h->field = Field::kReal;
    } else if (field == "integer") {
      h->field = Field::kInteger;
    } else if (field == "complex" || field == "pattern") {
      Fail("field " + Quote(tok[3]) + " is not supported (only real and integer matrices are read)");
    } else {
      Fail("unknown field " + Quote(tok[3]) + " in banner (expected real or integer)");
    }

    if (symmetry == "general") {
      h->symmetry = Symmetry::kGeneral;
    } else if (symmetry == "symmetric" || symmetry == "hermitian") {
      h->symmetry = Symmetry::kSymmetric;  // hermitian real data is symmetric
    } else if (symmetry == "skew-symmetric") {
      h->symmetry = Symmetry::kSkewSymmetric;
    } else {
      Fail("unknown symmetry " + Quote(tok[4]) +
           " in banner (expected general, symmetric, skew-symmetric or hermitian)");
    }
  }

  /// A non-negative whole number of the size line.
  long long ParseCount(std::string_view token, const char* what) const {
    long long value = 0;
    const char* first = token.data();
    const char* last = first + token.size();
    const auto [ptr, ec] = std::from_chars(first, last, value);
    if (ec == std::errc::result_out_of_range) {
      Fail("size line: " + std::string(what) + " " + Quote(token) + " is too large");
    }
    if (ec != std::errc() || ptr != last) {
      Fail("size line: " + std::string(what) + " " + Quote(token) + " is not a whole number");
    }
    if (value < 0) Fail("size line: " + std::string(what) + " " + Quote(token) + " is negative");
    return value;
  }

  void ParseSize(Header* h) {
    const bool coord = h->format == Format::kCoordinate;
    const int want = coord ? 3 : 2;
    const char* usage = coord ? "rows columns entries" : "rows columns";
    std::string_view line;
    if (!reader_.NextData(&line)) {
      Fail(std::string("missing size line (expected '") + usage + "')");
    }
    std::string_view tok[3];
    const int n = Split(line, tok, want);
    if (n != want) {
      Fail("size line: expected " + std::to_string(want) + " whole numbers (" + usage +
           "), found " + (n > want ? "more than " + std::to_string(want) : std::to_string(n)));
    }
    h->rows = ParseCount(tok[0], "rows");
    h->cols = ParseCount(tok[1], "columns");
    for (long long d : {h->rows, h->cols}) {
      if (d > limits_.max_dimension) {
        Fail("size line: dimension " + std::to_string(d) + " exceeds the limit of " +
             std::to_string(limits_.max_dimension) + " (MatrixMarketLimits::max_dimension)");
      }
    }
    if (h->symmetry != Symmetry::kGeneral && h->rows != h->cols) {
      Fail(std::string(h->symmetry == Symmetry::kSymmetric ? "symmetric" : "skew-symmetric") +
           " matrix must be square, the size line says " + std::to_string(h->rows) + " x " +
           std::to_string(h->cols));
    }
    if (coord) {
      h->entries = ParseCount(tok[2], "entries");
    } else if (h->symmetry == Symmetry::kSymmetric) {
      // Lower triangle with diagonal: n(n+1)/2, computed without overflow.
      const long long n2 = h->rows;
      h->entries = (n2 % 2 == 0) ? SaturatingMul(n2 / 2, n2 + 1) : SaturatingMul(n2, (n2 + 1) / 2);
    } else if (h->symmetry == Symmetry::kSkewSymmetric) {
      // Strictly lower triangle: n(n-1)/2.
      const long long n2 = h->rows;
      h->entries = n2 == 0 ? 0
                   : (n2 % 2 == 0) ? SaturatingMul(n2 / 2, n2 - 1)
                                   : SaturatingMul(n2, (n2 - 1) / 2);
    } else {
      h->entries = SaturatingMul(h->rows, h->cols);
    }

    // Fail fast on what the result would cost, before reading any data.
    const std::string dims = std::to_string(h->rows) + " x " + std::to_string(h->cols);
    if (target_ == Target::kDense) {
      if (SaturatingMul(h->rows, h->cols) > limits_.max_dense_entries) {
        Fail("size line: a dense " + dims + " matrix exceeds the limit of " +
             std::to_string(limits_.max_dense_entries) +
             " entries (MatrixMarketLimits::max_dense_entries; read it as sparse instead)");
      }
    } else {
      const long long cap =
          std::min<long long>(limits_.max_sparse_dimension, std::numeric_limits<int>::max() - 1);
      if (h->rows > cap || h->cols > cap) {
        Fail("size line: a sparse " + dims + " matrix exceeds the dimension limit of " +
             std::to_string(cap) + " (MatrixMarketLimits::max_sparse_dimension)");
      }
      if (coord && h->entries > std::numeric_limits<int>::max()) {
        Fail("size line: " + std::to_string(h->entries) + " entries exceed the sparse index range");
      }
    }
  }

  /// Room to reserve for `declared` entries: never more than the remaining text could hold
  /// (each entry needs at least `min_bytes` bytes), so a lying header costs nothing.
  std::size_t ReserveFor(long long declared, std::size_t min_bytes) const {
    const std::size_t possible = reader_.remaining() / min_bytes + 1;
    return static_cast<std::size_t>(
        std::min<unsigned long long>(static_cast<unsigned long long>(declared), possible));
  }

  /// A 1-based index in 1..limit, returned 0-based.
  long long ParseIndex(std::string_view token, long long limit, const char* what) const {
    long long value = 0;
    const char* first = token.data();
    const char* last = first + token.size();
    const auto [ptr, ec] = std::from_chars(first, last, value);
    if (ec == std::errc() && ptr == last && value >= 1 && value <= limit) return value - 1;
    const std::string range = " out of range 1.." + std::to_string(limit);
    if (ec == std::errc::result_out_of_range)
      Fail(std::string(what) + " index " + Quote(token) + range);
    if (ec != std::errc() || ptr != last) {
      Fail(std::string(what) + " index " + Quote(token) + " is not a whole number");
    }
    Fail(std::string(what) + " index " + std::to_string(value) + range);
  }

  /// When from_chars reports out-of-range, tells overflow (|x| > DBL_MAX) from underflow
  /// (|x| below the smallest subnormal) from the decimal exponent of the leading digit.
  static bool Overflows(std::string_view t) {
    std::size_t k = 0;
    if (k < t.size() && (t[k] == '-' || t[k] == '+')) ++k;
    long long int_digits = 0;  // significant digits before the point
    long long lead_zeros = 0;  // zeros after the point before the first nonzero digit
    bool seen_nonzero = false;
    for (; k < t.size() && std::isdigit(static_cast<unsigned char>(t[k])); ++k) {
      if (t[k] != '0') seen_nonzero = true;
      if (seen_nonzero) ++int_digits;
    }
    if (k < t.size() && t[k] == '.') {
      for (++k; k < t.size() && std::isdigit(static_cast<unsigned char>(t[k])); ++k) {
        if (t[k] != '0') seen_nonzero = true;
        if (!seen_nonzero) ++lead_zeros;
      }
    }
    long long exponent = 0;
    if (k < t.size() && (t[k] == 'e' || t[k] == 'E')) {
      ++k;
      bool negative = false;
      if (k < t.size() && (t[k] == '-' || t[k] == '+')) negative = t[k++] == '-';
      for (; k < t.size() && std::isdigit(static_cast<unsigned char>(t[k])); ++k) {
        exponent = std::min<long long>(exponent * 10 + (t[k] - '0'), 1LL << 40);
      }
      if (negative) exponent = -exponent;
    }
    const long long magnitude = int_digits > 0 ? int_digits + exponent : exponent - lead_zeros;
    return magnitude > 0;
  }

  double ParseValue(std::string_view token, Field field) const {
    std::string_view t = token;
    if (field == Field::kInteger) {
      std::size_t k = (!t.empty() && (t[0] == '-' || t[0] == '+')) ? 1 : 0;
      bool ok = k < t.size();
      for (; k < t.size(); ++k) ok = ok && std::isdigit(static_cast<unsigned char>(t[k]));
      if (!ok) Fail(Quote(token) + " is not an integer (the banner declares an integer field)");
    }
    // from_chars refuses a leading '+', which C's strtod and many writers allow.
    if (t.size() > 1 && t[0] == '+' && t[1] != '-' && t[1] != '+') t.remove_prefix(1);
    double value = 0.0;
    const char* first = t.data();
    const char* last = first + t.size();
    const auto [ptr, ec] = std::from_chars(first, last, value, std::chars_format::general);
    if (ec == std::errc::result_out_of_range && ptr == last) {
      if (Overflows(t)) Fail("non-finite entry " + Quote(token) + " (overflows a double)");
      value = (t[0] == '-') ? -0.0 : 0.0;  // underflow: the nearest double is zero
    } else if (ec != std::errc() || ptr != last) {
      Fail(Quote(token) + " is not a number");
    }
    if (!std::isfinite(value)) Fail("non-finite entry " + Quote(token));
    return value;
  }

  void ParseCoordinate(const Header& h, std::vector<Entry>* out) {
    out->reserve(ReserveFor(h.entries, 6));  // shortest entry line: "1 1 0\n"
    std::string_view line;
    std::string_view tok[3];
    long long found = 0;
    while (reader_.NextData(&line)) {
      if (found == h.entries) {
        Fail("too many entries: the size line declares " + std::to_string(h.entries));
      }
      const int n = Split(line, tok, 3);
      if (n != 3) {
        Fail("expected 3 fields (row column value), found " +
             (n > 3 ? std::string("more than 3") : std::to_string(n)));
      }
      const long long r = ParseIndex(tok[0], h.rows, "row");
      const long long c = ParseIndex(tok[1], h.cols, "column");
      const double v = ParseValue(tok[2], h.field);
      if (h.symmetry == Symmetry::kSymmetric && c > r) {
        Fail("entry (" + std::to_string(r + 1) + "," + std::to_string(c + 1) +
             ") above the diagonal in a symmetric matrix (only the lower triangle may be stored)");
      }
      if (h.symmetry == Symmetry::kSkewSymmetric && c >= r) {
        Fail("entry (" + std::to_string(r + 1) + "," + std::to_string(c + 1) +
             ") on or above the diagonal in a skew-symmetric matrix (only the strictly lower "
             "triangle may be stored)");
      }
      out->push_back({r, c, v});
      ++found;
    }
    if (found < h.entries) {
      Fail("truncated: expected " + std::to_string(h.entries) + " entries, found " +
           std::to_string(found));
    }
  }

  void ParseArray(const Header& h, std::vector<double>* out) {
    out->reserve(ReserveFor(h.entries, 2));  // shortest value line: "0\n"
    std::string_view line;
    std::string_view tok[1];
    long long found = 0;
    while (reader_.NextData(&line)) {
      if (found == h.entries) {
        Fail("too many entries: the size line declares " + std::to_string(h.entries) + " values");
      }
      const int n = Split(line, tok, 1);
      if (n != 1) Fail("expected 1 value per line in array format, found more than 1");
      out->push_back(ParseValue(tok[0], h.field));
      ++found;
    }
    if (found < h.entries) {
      Fail("truncated: expected " + std::to_string(h.entries) + " entries, found " +
           std::to_string(found));
    }
  }

  LineReader reader_;
  const std::string& name_;
  const MatrixMarketLimits& limits_;
  Target target_;
};

/// Bytes of a whole input, in an uninitialized growable buffer (std::string would zero it first,
/// which costs as much as the read on large files).
class Text {
 public:
  std::string_view view() const { return {data_.get(), size_}; }
  /// Room for at least `n` more bytes; returns where they go.
  char* Grow(std::size_t n) {
    if (capacity_ - size_ < n) {
      const std::size_t cap = std::max(size_ + n, 2 * capacity_);
      std::unique_ptr<char[]> bigger(new char[cap]);
      if (size_ > 0) std::memcpy(bigger.get(), data_.get(), size_);
      data_ = std::move(bigger);
      capacity_ = cap;
    }
    return data_.get() + size_;
  }
  std::size_t room() const { return capacity_ - size_; }
  void Commit(std::size_t n) { size_ += n; }

 private:
  std::unique_ptr<char[]> data_;
  std::size_t size_ = 0;
  std::size_t capacity_ = 0;
};

/// Whole file into memory; directories, unopenable and unreadable files are InputErrors.
Text ReadFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw InputError(path, 0, "is a directory, not a Matrix Market file");
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw InputError(path, 0, "cannot open: " + ErrnoText(errno));
  // Size the buffer from the file, but read to the end whatever it holds (it may have grown,
  // or be a pipe without a meaningful size).
  Text text;
  std::error_code size_ec;
  const auto size = std::filesystem::file_size(path, size_ec);
  text.Grow(size_ec ? std::size_t{1} << 16 : static_cast<std::size_t>(size) + 1);
  while (true) {
    if (text.room() == 0) text.Grow(std::size_t{1} << 16);
    const std::size_t want = text.room();
    const std::size_t got = std::fread(text.Grow(want), 1, want, f);
    text.Commit(got);
    if (got == 0) break;
  }
  const bool failed = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (failed) throw InputError(path, 0, "cannot read: " + ErrnoText(err));
  return text;
}

Text ReadStream(std::istream& in, const std::string& name) {
  if (in.fail()) throw InputError(name, 0, "cannot read the input stream");
  Text text;
  constexpr std::size_t kChunk = std::size_t{1} << 16;
  while (in) {
    in.read(text.Grow(kChunk), static_cast<std::streamsize>(kChunk));
    text.Commit(static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) throw InputError(name, 0, "cannot read the input stream");
  return text;
}

Parsed Parse(std::string_view text, const std::string& name, const MatrixMarketLimits& limits,
             Target target) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // UTF-8 byte-order mark
  if (text.empty()) throw InputError(name, 0, "empty file (no Matrix Market banner)");
  return Parser(text, name, limits, target).Run();
}

Matrix BuildDense(const Parsed& p, const std::string& name) {
  const Header& h = p.header;
  const bool mirrored = h.symmetry != Symmetry::kGeneral;
  const double sign = h.symmetry == Symmetry::kSkewSymmetric ? -1.0 : 1.0;
  Matrix M = Matrix::Zero(h.rows, h.cols);
  if (h.format == Format::kArray) {
    if (!mirrored) {
      std::copy(p.values.begin(), p.values.end(), M.data());
    } else {
      const Eigen::Index first = h.symmetry == Symmetry::kSkewSymmetric ? 1 : 0;
      std::size_t k = 0;
      for (Eigen::Index j = 0; j < h.cols; ++j) {
        for (Eigen::Index i = j + first; i < h.rows; ++i) {
          M(i, j) = p.values[k++];
          if (i != j) M(j, i) = sign * M(i, j);
        }
      }
    }
    return M;
  }
  for (const Entry& e : p.entries) {
    M(e.r, e.c) += e.v;
    if (mirrored && e.r != e.c) M(e.c, e.r) += sign * e.v;
  }
  // Only sums of duplicates can leave the finite range; every single value was checked.
  if (!M.allFinite()) {
    throw InputError(name, 0, "non-finite entry: duplicate entries sum beyond the double range");
  }
  return M;
}

/// Assembles the CSC matrix directly (counting sort by column), so the only arrays besides the
/// entries are the column pointers: no transposed copy, nothing sized by the row count.
Eigen::SparseMatrix<double> BuildSparse(Parsed&& p, const std::string& name) {
  using SparseMatrix = Eigen::SparseMatrix<double>;
  using StorageIndex = SparseMatrix::StorageIndex;
  const Header& h = p.header;
  const bool sym = h.symmetry != Symmetry::kGeneral;  // mirrored storage
  const double sign = h.symmetry == Symmetry::kSkewSymmetric ? -1.0 : 1.0;
  std::vector<Entry>& entries = p.entries;
  if (h.format == Format::kArray) {
    entries.clear();
    std::size_t k = 0;
    const long long first = h.symmetry == Symmetry::kSkewSymmetric ? 1 : 0;
    for (long long j = 0; j < h.cols; ++j) {
      for (long long i = sym ? j + first : 0; i < h.rows; ++i) {
        const double v = p.values[k++];
        if (v != 0.0) entries.push_back({i, j, v});
      }
    }
    std::vector<double>().swap(p.values);
  }
  long long total = static_cast<long long>(entries.size());
  if (sym) {
    for (const Entry& e : entries) total += (e.r != e.c);
  }
  if (total > std::numeric_limits<StorageIndex>::max()) {
    throw InputError(name, 0,
                     "too many entries for a sparse matrix (" + std::to_string(total) +
                         " exceed the int index range)");
  }

  SparseMatrix S(h.rows, h.cols);  // compressed, column pointers zeroed
  StorageIndex* outer = S.outerIndexPtr();
  for (const Entry& e : entries) {
    ++outer[e.c + 1];
    if (sym && e.r != e.c) ++outer[e.r + 1];
  }
  for (long long c = 0; c < h.cols; ++c) outer[c + 1] += outer[c];  // outer[c]: start of c
  S.resizeNonZeros(total);
  StorageIndex* inner = S.innerIndexPtr();
  double* val = S.valuePtr();
  // Scatter in file order; outer[c] advances to the end of column c.
  const auto place = [&](long long r, long long c, double v) {
    const StorageIndex k = outer[c]++;
    inner[k] = static_cast<StorageIndex>(r);
    val[k] = v;
  };
  for (const Entry& e : entries) {
    place(e.r, e.c, e.v);
    if (sym && e.r != e.c) place(e.c, e.r, sign * e.v);
  }
  std::vector<Entry>().swap(entries);
  for (long long c = h.cols; c > 0; --c) outer[c] = outer[c - 1];
  outer[0] = 0;

  // Order each column by row and sum duplicates, compacting in place. The sort is stable, so
  // duplicates are summed in file order, exactly as the dense reader does.
  std::vector<std::pair<StorageIndex, double>> column;
  StorageIndex out = 0;
  for (long long c = 0; c < h.cols; ++c) {
    const StorageIndex begin = outer[c];
    const StorageIndex end = outer[c + 1];
    outer[c] = out;
    bool ordered = true;
    for (StorageIndex k = begin + 1; k < end && ordered; ++k) ordered = inner[k - 1] < inner[k];
    if (ordered) {  // the common case: files are usually written column by column
      if (out != begin) {
        std::copy(inner + begin, inner + end, inner + out);
        std::copy(val + begin, val + end, val + out);
      }
      out += end - begin;
      continue;
    }
    column.clear();
    for (StorageIndex k = begin; k < end; ++k) column.emplace_back(inner[k], val[k]);
    std::stable_sort(column.begin(), column.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    const StorageIndex first = out;
    for (const auto& [r, v] : column) {
      if (out > first && inner[out - 1] == r) {
        val[out - 1] += v;
      } else {
        inner[out] = r;
        val[out] = v;
        ++out;
      }
    }
  }
  outer[h.cols] = out;
  // Only sums of duplicates can leave the finite range; every single value was checked.
  for (StorageIndex k = 0; k < out; ++k) {
    if (!std::isfinite(val[k])) {
      throw InputError(name, 0, "non-finite entry: duplicate entries sum beyond the double range");
    }
  }
  S.resizeNonZeros(out);
  if (out < total) S.data().squeeze();  // give back the room merged duplicates took
  return S;
}

/// Formats M as `array real general` into chunks handed to `sink(const std::string&)`.
template <class Sink>
void FormatArray(const Matrix& M, Sink&& sink) {
  constexpr std::size_t kChunk = 1 << 16;
  std::string buf;
  buf.reserve(kChunk + 64);
  buf += "%%MatrixMarket matrix array real general\n";
  buf += std::to_string(M.rows()) + " " + std::to_string(M.cols()) + "\n";
  char num[64];
  for (Eigen::Index j = 0; j < M.cols(); ++j) {
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      // 17 significant digits identify every double uniquely.
      const auto res =
          std::to_chars(num, num + sizeof num, M(i, j), std::chars_format::general, 17);
      buf.append(num, res.ptr);
      buf += '\n';
      if (buf.size() >= kChunk) {
        sink(buf);
        buf.clear();
      }
    }
  }
  if (!buf.empty()) sink(buf);
}

}  // namespace

Matrix ReadMatrixMarket(const std::string& path, const MatrixMarketLimits& limits) {
  const Text text = ReadFile(path);
  return BuildDense(Parse(text.view(), path, limits, Target::kDense), path);
}

Matrix ReadMatrixMarket(std::istream& in, const std::string& name,
                        const MatrixMarketLimits& limits) {
  const Text text = ReadStream(in, name);
  return BuildDense(Parse(text.view(), name, limits, Target::kDense), name);
}

Eigen::SparseMatrix<double> ReadMatrixMarketSparse(const std::string& path,
                                                   const MatrixMarketLimits& limits) {
  Parsed p;
  {
    const Text text = ReadFile(path);  // freed before the matrix is assembled
    p = Parse(text.view(), path, limits, Target::kSparse);
  }
  return BuildSparse(std::move(p), path);
}

Eigen::SparseMatrix<double> ReadMatrixMarketSparse(std::istream& in, const std::string& name,
                                                   const MatrixMarketLimits& limits) {
  Parsed p;
  {
    const Text text = ReadStream(in, name);
    p = Parse(text.view(), name, limits, Target::kSparse);
  }
  return BuildSparse(std::move(p), name);
}

void WriteMatrixMarket(std::ostream& out, const Matrix& M) {
  FormatArray(M, [&out](const std::string& chunk) {
    out.write(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    if (!out) throw InputError("", 0, "cannot write Matrix Market output: stream error");
  });
  out.flush();
  if (!out) throw InputError("", 0, "cannot write Matrix Market output: stream error");
}

void WriteMatrixMarket(const std::string& path, const Matrix& M) {
  WriteFileAtomically(path, [&M](const FileChunkWriter& write) {
    FormatArray(M, [&write](const std::string& chunk) { write(chunk); });
  });
}

}  // namespace covprop
