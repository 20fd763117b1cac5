#pragma once
// Allan data sources over a NumPy buffer (docs/python.md#allan-variance), included by
// bind_analysis.cpp only (no translation unit of its own). float32 is read in place through
// AllanDataSource::Mapped() (the library's parallel and streaming engines); float64 is read
// block by block from the buffer (the library keeps the phase, 8 (N + 1) bytes per axis, as
// for any stream); any other dtype or a layout with negative or unaligned strides is
// converted once to a C-ordered float64 array first.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common.hpp"
#include "covprop/analysis/allan_data.hpp"

namespace covprop::python {

/// A (rows x axes) view of a NumPy buffer of T with element strides; keeps the array alive.
/// Create and destroy it with the GIL held; read it without.
template <class T>
class NumpyAllanSource : public AllanDataSource {
 public:
  NumpyAllanSource(py::array array, size_t rows, size_t row_stride, std::vector<size_t> offset,
                   std::vector<std::string> names)
      : keep_(std::move(array)),
        data_(static_cast<const T*>(keep_.data())),
        rows_(rows),
        row_stride_(row_stride),
        offset_(std::move(offset)),
        axes_(static_cast<int>(offset_.size())),
        names_(std::move(names)) {}

  bool Mapped(AllanMappedSamples* view) const override {
    if constexpr (std::is_same_v<T, float>) {
      view->data = data_;
      view->rows = rows_;
      view->stride = row_stride_;
      view->offset = offset_;
      return true;
    } else {
      (void)view;
      return false;
    }
  }
  int num_axes() const override { return axes_; }
  std::vector<std::string> axis_names() const override { return names_; }
  long long size_hint() const override { return static_cast<long long>(rows_); }
  size_t Read(double* out, size_t max_rows) override {
    const size_t rows = std::min(max_rows, rows_ - next_);
    for (size_t r = 0; r < rows; ++r)
      for (int a = 0; a < axes_; ++a)
        out[r * static_cast<size_t>(axes_) + static_cast<size_t>(a)] = static_cast<double>(
            data_[(next_ + r) * row_stride_ + offset_[static_cast<size_t>(a)]]);
    next_ += rows;
    return rows;
  }

 private:
  py::array keep_;
  const T* data_;
  size_t rows_, row_stride_;
  std::vector<size_t> offset_;  // of each axis in a row, elements
  int axes_;
  std::vector<std::string> names_;
  size_t next_ = 0;
};

/// The source of a NumPy array (N,) or (N, axes): in place for float32 / float64 with
/// non-negative strides that are multiples of the item size, else one conversion to C-ordered
/// float64. Records the buffer and the number of whole-array copies (0 or 1) in the input
/// trace under "data". `columns`: the array's columns that are the axes (empty: all). Empty
/// `names`: "y" for (N,), "col<c>" for column c of (N, K).
inline std::unique_ptr<AllanDataSource> NumpyAllanData(const py::handle& object,
                                                       std::vector<int> columns,
                                                       std::vector<std::string> names) {
  py::array a = py::array::ensure(object);
  if (!a) throw InputError("allan_deviation: data must be a NumPy array (N,) or (N, axes)");
  if (a.ndim() != 1 && a.ndim() != 2)
    throw InputError("allan_deviation: data must be (N,) or (N, axes), got a " +
                     std::to_string(a.ndim()) + "-D array");
  const bool f32 = a.dtype().is(py::dtype::of<float>());
  const bool f64 = a.dtype().is(py::dtype::of<double>());
  const py::ssize_t item = f32 ? 4 : 8;
  auto plain = [&](int k) { return a.strides(k) >= 0 && a.strides(k) % item == 0; };
  const bool aligned = reinterpret_cast<std::uintptr_t>(a.data()) % static_cast<std::uintptr_t>(item) == 0;
  int copies = 0;
  if (!(f32 || f64) || !aligned || !plain(0) || (a.ndim() == 2 && !plain(1))) {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
    if (!a) throw InputError("allan_deviation: data must be numeric");
    copies = 1;
  }
  const bool single = a.dtype().is(py::dtype::of<float>());
  const size_t rows = static_cast<size_t>(a.shape(0));
  const int width = a.ndim() == 1 ? 1 : static_cast<int>(a.shape(1));
  if (columns.empty())
    for (int c = 0; c < width; ++c) columns.push_back(c);
  const int axes = static_cast<int>(columns.size());
  if (axes < 1 || axes > 6)
    throw InputError("allan_deviation: data must have 1 to 6 axes (columns), got " +
                     std::to_string(axes));
  const size_t is = single ? 4 : 8;
  const size_t row_stride = static_cast<size_t>(a.strides(0)) / is;
  const size_t axis_stride = a.ndim() == 2 ? static_cast<size_t>(a.strides(1)) / is : 0;
  std::vector<size_t> offset;
  for (int c : columns) {
    if (c < 0 || c >= width)
      throw InputError("allan_deviation: column " + std::to_string(c) + " is out of range (" +
                       std::to_string(width) + " columns)");
    offset.push_back(static_cast<size_t>(c) * axis_stride);
    if (names.size() < offset.size() && a.ndim() == 1) names.push_back("y");
  }
  if (names.empty())
    for (int c : columns) names.push_back("col" + std::to_string(c));
  if (static_cast<int>(names.size()) != axes)
    throw InputError("allan_deviation: " + std::to_string(names.size()) + " names for " +
                     std::to_string(axes) + " axes");
  RecordInput("data", a.data(), copies);
  if (single)
    return std::make_unique<NumpyAllanSource<float>>(a, rows, row_stride, std::move(offset),
                                                     std::move(names));
  return std::make_unique<NumpyAllanSource<double>>(a, rows, row_stride, std::move(offset),
                                                    std::move(names));
}

}  // namespace covprop::python
