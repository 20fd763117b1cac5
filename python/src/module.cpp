// The extension module covprop._covprop (docs/python.md): shared helpers, errors, Status and
// cancellation; the solver and analysis bindings are in bind_solvers.cpp and bind_analysis.cpp.

#include <future>

#include "common.hpp"

namespace covprop::python {

namespace {
unsigned long main_thread_ident = 0;
}  // namespace

InputTrace& LastInput() {
  static InputTrace trace;
  return trace;
}

Matrix ToMatrix(const py::handle& object, const char* name) {
  py::array array;
  int copies = 1;  // the copy into the library's Matrix
  if (py::isinstance<py::array_t<double>>(object)) {
    array = py::reinterpret_borrow<py::array>(object);
  } else {
    array = py::array_t<double, py::array::forcecast>::ensure(object);
    if (!array) throw InputError(std::string(name) + " must be a numeric array");
    ++copies;
  }
  if (array.ndim() > 2)
    throw InputError(std::string(name) + " must be a matrix (it has " +
                     std::to_string(array.ndim()) + " dimensions)");
  const Eigen::Index rows = array.ndim() >= 1 ? array.shape(0) : 1;
  const Eigen::Index cols = array.ndim() == 2 ? array.shape(1) : 1;
  py::ssize_t s0 = array.ndim() >= 1 ? array.strides(0) : 8;
  py::ssize_t s1 = array.ndim() == 2 ? array.strides(1) : 8 * rows;
  if (s0 < 0 || s1 < 0 || s0 % 8 || s1 % 8) {  // reversed or unaligned views: make them plain
    array = py::array_t<double, py::array::f_style | py::array::forcecast>::ensure(array);
    ++copies;
    s0 = 8;
    s1 = 8 * rows;
  }
  LastInput() = {reinterpret_cast<std::uintptr_t>(array.data()), copies};
  using Strided = Eigen::Map<const Matrix, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>>;
  const Strided view(static_cast<const double*>(array.data()), rows, cols,
                     Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>(s1 / 8, s0 / 8));
  return Matrix(view);
}

std::optional<Matrix> ToOptionalMatrix(const py::handle& object, const char* name) {
  if (object.is_none()) return std::nullopt;
  return ToMatrix(object, name);
}

bool OnMainThread() { return PyThread_get_thread_ident() == main_thread_ident; }

void RunInterruptible(const std::function<void()>& work, const std::function<void()>& cancel) {
  if (!OnMainThread()) {  // only the main thread sees signals: just release the GIL
    py::gil_scoped_release release;
    work();
    return;
  }
  std::exception_ptr error;
  std::promise<void> done;
  std::future<void> finished = done.get_future();
  std::thread worker([&] {
    try {
      work();
    } catch (...) {
      error = std::current_exception();
    }
    done.set_value();
  });
  bool interrupted = false;
  for (;;) {
    bool ready = false;
    {
      py::gil_scoped_release release;
      ready = finished.wait_for(std::chrono::milliseconds(20)) == std::future_status::ready;
    }
    if (ready) break;
    if (PyErr_CheckSignals() != 0) {  // a Python signal handler raised (KeyboardInterrupt)
      interrupted = true;
      if (cancel) cancel();
      break;
    }
  }
  {
    py::gil_scoped_release release;
    worker.join();
  }
  if (interrupted) throw py::error_already_set();
  if (error) std::rethrow_exception(error);
}

std::string GenericBrief(const char* what, Status status, const std::string& message,
                         double seconds) {
  std::string s = std::string(what) + ": " + ToString(status);
  if (!message.empty()) s += " (" + message + ")";
  char buf[64];
  std::snprintf(buf, sizeof buf, ", %.3g s", seconds);
  return s + buf;
}

}  // namespace covprop::python

PYBIND11_MODULE(_covprop, m) {
  namespace py = pybind11;
  using namespace covprop;
  using namespace covprop::python;
  m.doc() = "covprop's C++ engine (docs/python.md); use the wrappers of the covprop package.";

  main_thread_ident = py::module_::import("threading")
                          .attr("main_thread")()
                          .attr("ident")
                          .cast<unsigned long>();

  // Bad input is a ValueError with the library's one line (InputError derives from
  // std::invalid_argument, which pybind11 maps the same way; explicit here for clarity).
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  m.def("status_names", &StatusNames, "Every status name, in the order of covprop::Status.");

  py::class_<CancellationToken>(m, "CancellationToken",
                                "A per-call cancellation request: pass it as `cancel=` to a long "
                                "call and call cancel() from another thread.")
      .def(py::init([] { return CancellationToken::Create(); }), "A token, not cancelled.")
      .def("cancel", &CancellationToken::Cancel,
           "Asks the runs holding this token to stop (status 'cancelled').")
      .def_property_readonly("cancelled", &CancellationToken::IsCancelled,
                             "True once cancel() was called.");

  m.def(
      "_last_input",
      [] { return py::make_tuple(LastInput().data, LastInput().copies); },
      "Debug hook for the copy test: (address of the NumPy buffer the last dense input was read "
      "from, copies it took to reach the library).");
  BindSolvers(m);
  BindAnalysis(m);
}
