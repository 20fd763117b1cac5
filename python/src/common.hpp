#pragma once
// Shared by the three binding translation units (docs/python.md): input conversion, the
// interruptible-call helper and the summary helpers.

#include <pybind11/complex.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <exception>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"

namespace covprop::python {

namespace py = pybind11;

/// Records, for the copy test (`covprop._covprop._last_input()`), the NumPy buffer the last
/// dense input was read from and how many copies it took to reach the library. ToMatrix: 1
/// for float64 in any memory order (the copy into a `const Matrix&` argument, read straight
/// from the caller's buffer), 2 when the dtype had to be converted first. ToView: 0 for
/// column-major float64 (Fortran order, or a column-major slice) and for an exactly symmetric
/// C-ordered float64 square (its transpose is itself), else 1 (the conversion or the copy).
/// Conversions run under the GIL, so the trace needs no lock.
struct InputTrace {
  std::string name;
  std::uintptr_t data = 0;
  int copies = 0;
};
/// The last few conversions, oldest first (`_last_inputs()`); the last is `_last_input()`.
const std::vector<InputTrace>& InputHistory();
void RecordInput(const char* name, const void* data, int copies);

/// A dense input as a Matrix, for library calls that take `const Matrix&`: one copy.
Matrix ToMatrix(const py::handle& object, const char* name);
/// None -> std::nullopt, else ToMatrix.
std::optional<Matrix> ToOptionalMatrix(const py::handle& object, const char* name);

/// A dense input for library calls that take `const Eigen::Ref<const Matrix>&`: a map of the
/// NumPy buffer itself where its layout allows (see InputTrace), else a converted or copied
/// column-major buffer that this object owns. Keeps the array alive; destroy it with the GIL.
class DenseView {
 public:
  using Map = Eigen::Map<const Matrix, 0, Eigen::OuterStride<>>;
  Eigen::Ref<const Matrix> ref() const {
    if (copy_) return Eigen::Ref<const Matrix>(*copy_);
    return Eigen::Ref<const Matrix>(*map_);
  }

 private:
  friend DenseView ToView(const py::handle& object, const char* name);
  friend Matrix ToMatrix(const py::handle& object, const char* name);
  py::object keep_;             // the array the map reads
  std::optional<Map> map_;
  std::optional<Matrix> copy_;  // a float64 array in a layout that cannot be mapped
};
DenseView ToView(const py::handle& object, const char* name);
/// None -> std::nullopt, else ToView.
std::optional<DenseView> ToOptionalView(const py::handle& object, const char* name);

/// A result matrix handed to NumPy without a copy (the array owns the moved Matrix).
inline py::object ToNumpy(Matrix&& m) { return py::cast(std::move(m)); }

/// True when called on the interpreter's main thread (where Python handles signals).
bool OnMainThread();

/// Runs `work` (which must not touch Python objects) with the GIL released. On the main thread
/// it runs on a helper thread while this one wakes every 20 ms, takes the GIL and calls
/// PyErr_CheckSignals: on Ctrl-C it calls `cancel` (which stops the library's loop through its
/// cancellation token), waits for the work to stop and raises KeyboardInterrupt.
void RunInterruptible(const std::function<void()>& work, const std::function<void()>& cancel);

/// RunInterruptible returning the work's value.
template <class R>
R CallInterruptible(const std::function<R()>& work, const std::function<void()>& cancel) {
  std::optional<R> result;
  RunInterruptible([&] { result.emplace(work()); }, cancel);
  return std::move(*result);
}

/// Status <-> the names of the JSON output ("success", "no-unique-solution", ...).
inline std::string StatusName(Status s) { return ToString(s); }

/// Parses an enum name with the library's FromString; unknown names are an InputError naming
/// the argument and the accepted values.
template <class E>
E ParseName(const std::string& text, const char* what, const std::string& accepted) {
  E value{};
  if (!FromString(text, &value))
    throw InputError(std::string(what) + ": unknown name '" + text + "' (one of " + accepted + ")");
  return value;
}

/// Defines `status` and `method`-style read-only string properties from an enum member.
template <class Class, class T, class E>
void DefEnumName(Class& cls, const char* name, E T::*member, const char* doc) {
  cls.def_property_readonly(
      name, [member](const T& s) { return std::string(ToString(s.*member)); }, doc);
}

/// A generic one-line report for summaries without BriefReport():
/// "<what>: <status>[ (<message>)], <seconds> s".
std::string GenericBrief(const char* what, Status status, const std::string& message,
                         double seconds);

/// The report tail of a summary class: `brief_report()` (the one line `brief(x)`) and a
/// `__repr__` "<type_name brief>".
template <class S, class Class, class Brief>
void DefBrief(Class& cls, const char* type_name, Brief brief) {
  cls.def("brief_report", [brief](const S& x) { return std::string(brief(x)); }, "One line.");
  cls.def("__repr__", [brief, type_name](const S& x) {
    return "<" + std::string(type_name) + " " + std::string(brief(x)) + ">";
  });
}

/// DefBrief with the library's BriefReport(), and `full_report()` from FullReport().
template <class S, class Class>
void DefReports(Class& cls, const char* type_name) {
  DefBrief<S>(cls, type_name, [](const S& x) { return x.BriefReport(); });
  cls.def("full_report", &S::FullReport, "Several lines, warnings included.");
}

void BindSolvers(py::module_& m);
void BindAnalysis(py::module_& m);

}  // namespace covprop::python
