// Data sources of the empirical Allan variance: CSV (streamed), raw float32 (memory mapped),
// matrix (tests).
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "covprop/analysis/allan_data.hpp"
#include "covprop/core/error.hpp"

namespace covprop {
namespace {

bool ParseNumber(const std::string& s, double* v) {
  const char* b = s.data();
  const char* e = b + s.size();
  while (b < e && (*b == ' ' || *b == '\t' || *b == '"')) ++b;
  while (e > b && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r' || e[-1] == '"')) --e;
  if (b < e && *b == '+') ++b;
  if (b == e) return false;
  const auto r = std::from_chars(b, e, *v);
  return r.ec == std::errc() && r.ptr == e;
}

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> f;
  std::string cur;
  bool any = false;
  const bool blank_separated = line.find_first_of(",;\t") == std::string::npos;
  for (char c : line) {
    const bool sep = c == ',' || c == ';' || c == '\t' || (blank_separated && c == ' ');
    if (sep) {
      if (!(blank_separated && cur.empty())) f.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
      any = true;
    }
  }
  if (!cur.empty() || (any && !blank_separated)) f.push_back(cur);
  return f;
}

// Resolves column specs (indices, or names of `header`) against `count` columns.
std::vector<int> ResolveColumns(const std::vector<std::string>& spec,
                                const std::vector<std::string>& header, int count,
                                const std::string& where) {
  std::vector<int> cols;
  if (spec.empty()) {
    if (count == 1) cols.push_back(0);
    for (int c = 1; c < count && cols.size() < 6; ++c) cols.push_back(c);
    return cols;
  }
  if (spec.size() > 6) throw InputError(where + ": at most 6 columns");
  for (const std::string& s : spec) {
    int c = -1;
    const auto it = std::find(header.begin(), header.end(), s);
    if (it != header.end()) {
      c = static_cast<int>(it - header.begin());
    } else {
      const auto r = std::from_chars(s.data(), s.data() + s.size(), c);
      if (r.ec != std::errc() || r.ptr != s.data() + s.size())
        throw InputError(where + ": no column named '" + s + "'");
    }
    if (c < 0 || c >= count)
      throw InputError(where + ": column " + s + " is out of range (" + std::to_string(count) +
                       " columns)");
    cols.push_back(c);
  }
  return cols;
}

class CsvSource : public AllanDataSource {
 public:
  CsvSource(const std::string& path, const std::vector<std::string>& spec)
      : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw InputError(path + ": cannot open");
    buffer_.resize(1 << 20);
    in_.rdbuf()->pubsetbuf(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
    std::string line;
    std::vector<std::string> header;
    while (std::getline(in_, line)) {
      ++line_no_;
      if (line.empty() || line[0] == '#' || line.find_first_not_of(" \t\r") == std::string::npos)
        continue;
      const std::vector<std::string> f = Split(line);
      double v;
      bool numeric = true;
      for (const std::string& s : f) numeric = numeric && ParseNumber(s, &v);
      if (!numeric && header.empty() && pending_.empty()) {
        for (std::string s : f) {
          s.erase(0, s.find_first_not_of(" \t\""));
          s.erase(s.find_last_not_of(" \t\"\r") + 1);
          header.push_back(s);
        }
        count_ = static_cast<int>(f.size());
        continue;
      }
      if (count_ == 0) count_ = static_cast<int>(f.size());
      pending_ = line;
      pending_line_ = line_no_;
      break;
    }
    if (count_ == 0) throw InputError(path + ": no data");
    cols_ = ResolveColumns(spec, header, count_, path);
    for (int c : cols_)
      names_.push_back(c < static_cast<int>(header.size()) ? header[c] : "col" + std::to_string(c));
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0 && !pending_.empty())
      hint_ = static_cast<long long>(st.st_size / static_cast<double>(pending_.size() + 1));
  }
  int num_axes() const override { return static_cast<int>(cols_.size()); }
  std::vector<std::string> axis_names() const override { return names_; }
  long long size_hint() const override { return hint_; }
  size_t Read(double* out, size_t max_rows) override {
    size_t rows = 0;
    std::string line;
    while (rows < max_rows) {
      long line_no;
      if (!pending_.empty()) {
        line.swap(pending_);
        pending_.clear();
        line_no = pending_line_;
      } else {
        if (!std::getline(in_, line)) break;
        line_no = ++line_no_;
      }
      if (line.empty() || line[0] == '#' || line.find_first_not_of(" \t\r") == std::string::npos)
        continue;
      const std::vector<std::string> f = Split(line);
      if (static_cast<int>(f.size()) != count_)
        throw InputError(path_, line_no, std::to_string(f.size()) + " columns, expected " +
                                             std::to_string(count_));
      for (size_t a = 0; a < cols_.size(); ++a)
        if (!ParseNumber(f[cols_[a]], &out[rows * cols_.size() + a]))
          throw InputError(path_, line_no, "column " + std::to_string(cols_[a]) +
                                               " is not a number: '" + f[cols_[a]] + "'");
      ++rows;
    }
    return rows;
  }

 private:
  std::string path_;
  std::vector<char> buffer_;
  std::ifstream in_;
  std::string pending_;
  long pending_line_ = 0, line_no_ = 0;
  int count_ = 0;
  std::vector<int> cols_;
  std::vector<std::string> names_;
  long long hint_ = -1;
};

class RawSource : public AllanDataSource {
 public:
  RawSource(const std::string& path, int columns, const std::vector<std::string>& spec)
      : count_(columns) {
    if (columns < 1 || columns > 64) throw InputError(path + ": raw columns must be in [1, 64]");
    fd_ = ::open(path.c_str(), O_RDONLY);
    if (fd_ < 0) throw InputError(path + ": cannot open");
    struct stat st {};
    if (::fstat(fd_, &st) != 0) {
      ::close(fd_);
      throw InputError(path + ": cannot read its size");
    }
    bytes_ = static_cast<size_t>(st.st_size);
    const size_t row = 4 * static_cast<size_t>(columns);
    if (bytes_ % row != 0) {
      ::close(fd_);
      throw InputError(path + ": size " + std::to_string(bytes_) + " is not a multiple of " +
                       std::to_string(row) + " bytes (" + std::to_string(columns) +
                       " float32 columns)");
    }
    rows_ = bytes_ / row;
    if (bytes_ > 0) {
      void* p = ::mmap(nullptr, bytes_, PROT_READ, MAP_PRIVATE, fd_, 0);
      if (p == MAP_FAILED) {
        ::close(fd_);
        throw InputError(path + ": cannot map");
      }
      ::madvise(p, bytes_, MADV_SEQUENTIAL);
      data_ = static_cast<const unsigned char*>(p);
    }
    cols_ = ResolveColumns(spec, {}, columns, path);
    for (int c : cols_) names_.push_back("col" + std::to_string(c));
  }
  ~RawSource() override {
    if (data_) ::munmap(const_cast<unsigned char*>(data_), bytes_);
    if (fd_ >= 0) ::close(fd_);
  }
  int num_axes() const override { return static_cast<int>(cols_.size()); }
  std::vector<std::string> axis_names() const override { return names_; }
  long long size_hint() const override { return static_cast<long long>(rows_); }
  // In place only where the file's byte order is the host's (float32 is 4-byte aligned in a
  // page-aligned mapping); elsewhere Read() assembles the bytes.
  bool Mapped(AllanMappedSamples* view) const override {
    if constexpr (std::endian::native != std::endian::little) {
      (void)view;
      return false;
    } else {
      if (!data_) return false;
      view->data = reinterpret_cast<const float*>(data_);
      view->rows = rows_;
      view->stride = static_cast<size_t>(count_);
      view->offset.assign(cols_.begin(), cols_.end());
      return true;
    }
  }
  size_t Read(double* out, size_t max_rows) override {
    const size_t rows = std::min(max_rows, rows_ - next_);
    for (size_t r = 0; r < rows; ++r) {
      const unsigned char* row = data_ + (next_ + r) * 4 * count_;
      for (size_t a = 0; a < cols_.size(); ++a) {
        const unsigned char* b = row + 4 * cols_[a];
        // Little-endian on every host.
        const std::uint32_t u = static_cast<std::uint32_t>(b[0]) |
                                (static_cast<std::uint32_t>(b[1]) << 8) |
                                (static_cast<std::uint32_t>(b[2]) << 16) |
                                (static_cast<std::uint32_t>(b[3]) << 24);
        float f;
        std::memcpy(&f, &u, 4);
        out[r * cols_.size() + a] = f;
      }
    }
    next_ += rows;
    return rows;
  }

 private:
  int count_;
  int fd_ = -1;
  size_t bytes_ = 0, rows_ = 0, next_ = 0;
  const unsigned char* data_ = nullptr;
  std::vector<int> cols_;
  std::vector<std::string> names_;
};

class MatrixSource : public AllanDataSource {
 public:
  MatrixSource(const Matrix& m, std::vector<std::string> names) : m_(m), names_(std::move(names)) {
    if (m_.cols() < 1 || m_.cols() > 6) throw InputError("Allan data: 1 to 6 columns");
    if (names_.empty())
      for (Eigen::Index c = 0; c < m_.cols(); ++c) names_.push_back("col" + std::to_string(c));
    if (static_cast<Eigen::Index>(names_.size()) != m_.cols())
      throw InputError("Allan data: one name per column");
  }
  int num_axes() const override { return static_cast<int>(m_.cols()); }
  std::vector<std::string> axis_names() const override { return names_; }
  long long size_hint() const override { return m_.rows(); }
  size_t Read(double* out, size_t max_rows) override {
    const size_t rows = std::min(max_rows, static_cast<size_t>(m_.rows()) - next_);
    for (size_t r = 0; r < rows; ++r)
      for (Eigen::Index a = 0; a < m_.cols(); ++a)
        out[r * m_.cols() + a] = m_(static_cast<Eigen::Index>(next_ + r), a);
    next_ += rows;
    return rows;
  }

 private:
  Matrix m_;
  std::vector<std::string> names_;
  size_t next_ = 0;
};

}  // namespace

std::unique_ptr<AllanDataSource> OpenAllanCsv(const std::string& path,
                                              const std::vector<std::string>& columns) {
  return std::make_unique<CsvSource>(path, columns);
}

std::unique_ptr<AllanDataSource> OpenAllanRawFloat32(const std::string& path, int num_columns,
                                                     const std::vector<std::string>& columns) {
  return std::make_unique<RawSource>(path, num_columns, columns);
}

std::unique_ptr<AllanDataSource> AllanMatrixSource(const Matrix& samples,
                                                   std::vector<std::string> names) {
  return std::make_unique<MatrixSource>(samples, std::move(names));
}

}  // namespace covprop
