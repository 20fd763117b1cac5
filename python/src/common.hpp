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

#include "covprop/core/cancel.hpp"
#include "covprop/core/error.hpp"
#include "covprop/core/status.hpp"
#include "covprop/core/types.hpp"

namespace covprop::python {

namespace py = pybind11;

/// Records, for the copy test (`covprop._covprop._last_input()`), the NumPy buffer the last
/// dense input was read from and how many copies it took to reach the library: 1 for float64 in
/// any memory order (the copy into the library's `const Matrix&` argument, read straight from
/// the caller's buffer), 2 when the dtype had to be converted first.
struct InputTrace {
  std::uintptr_t data = 0;
  int copies = 0;
};
InputTrace& LastInput();

/// A dense input as the library's Matrix (the C++ API takes `const Matrix&`): one copy.
Matrix ToMatrix(const py::handle& object, const char* name);
/// None -> std::nullopt, else ToMatrix.
std::optional<Matrix> ToOptionalMatrix(const py::handle& object, const char* name);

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

void BindSolvers(py::module_& m);
void BindAnalysis(py::module_& m);

}  // namespace covprop::python
