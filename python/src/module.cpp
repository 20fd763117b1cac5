// The extension module covprop._covprop (docs/python.md): shared helpers, errors, Status and
// cancellation; the solver and analysis bindings are in bind_solvers.cpp and bind_analysis.cpp.

#include <algorithm>
#include <bit>
#include <cstdint>
#include <future>

#include "common.hpp"

namespace covprop::python {

namespace {
unsigned long main_thread_ident = 0;
}  // namespace

namespace {
std::vector<InputTrace>& MutableInputHistory() {
  static std::vector<InputTrace> history;
  return history;
}
}  // namespace

const std::vector<InputTrace>& InputHistory() { return MutableInputHistory(); }

void RecordInput(const char* name, const void* data, int copies) {
  constexpr std::size_t kKept = 8;
  std::vector<InputTrace>& h = MutableInputHistory();
  if (h.size() == kKept) h.erase(h.begin());
  h.push_back({name, reinterpret_cast<std::uintptr_t>(data), copies});
}

std::optional<Matrix> ToOptionalMatrix(const py::handle& object, const char* name) {
  if (object.is_none()) return std::nullopt;
  return ToMatrix(object, name);
}

namespace {

// Exactly symmetric, bit for bit (so that the transposed reading is the same matrix, signed
// zeros included), for a row-major square buffer with row stride `ld` (in doubles). In 64 x 64
// tiles, so that the mirrored (strided) reads stay in cache; stops at the first difference: a
// nonsymmetric matrix costs a few reads.
bool BitwiseSymmetricRowMajor(const double* a, Eigen::Index n, Eigen::Index ld) {
  constexpr Eigen::Index kTile = 64;
  for (Eigen::Index ib = 0; ib < n; ib += kTile)
    for (Eigen::Index jb = ib; jb < n; jb += kTile)
      for (Eigen::Index i = ib; i < std::min(n, ib + kTile); ++i)
        for (Eigen::Index j = std::max(jb, i + 1); j < std::min(n, jb + kTile); ++j)
          if (std::bit_cast<std::uint64_t>(a[i * ld + j]) !=
              std::bit_cast<std::uint64_t>(a[j * ld + i]))
            return false;
  return true;
}

}  // namespace

DenseView ToView(const py::handle& object, const char* name) {
  DenseView view;
  py::array array;
  int copies = 0;
  if (py::isinstance<py::array_t<double>>(object)) {
    array = py::reinterpret_borrow<py::array>(object);
  } else {  // another dtype (or a list): converted once, straight into Fortran order
    array = py::array_t<double, py::array::f_style | py::array::forcecast>::ensure(object);
    if (!array) throw InputError(std::string(name) + " must be a numeric array");
    copies = 1;
  }
  if (array.ndim() > 2)
    throw InputError(std::string(name) + " must be a matrix (it has " +
                     std::to_string(array.ndim()) + " dimensions)");
  const Eigen::Index rows = array.ndim() >= 1 ? array.shape(0) : 1;
  const Eigen::Index cols = array.ndim() == 2 ? array.shape(1) : 1;
  // Strides in doubles; a single row or column has no meaningful stride across it.
  py::ssize_t s0 = array.ndim() >= 1 ? array.strides(0) : 8;
  py::ssize_t s1 = array.ndim() == 2 ? array.strides(1) : 8 * rows;
  if (rows <= 1) s0 = 8;
  if (cols <= 1) s1 = 8 * std::max<Eigen::Index>(rows, 1);
  const bool whole = s0 % 8 == 0 && s1 % 8 == 0 && s0 > 0 && s1 > 0;
  const double* data = static_cast<const double*>(array.data());
  if (rows * cols == 0) {
    view.copy_.emplace(rows, cols);
  } else if (whole && s0 == 8 && s1 >= 8 * rows) {  // column-major (Fortran order, a slice)
    view.map_.emplace(data, rows, cols, Eigen::OuterStride<>(s1 / 8));
  } else if (whole && s1 == 8 && s0 >= 8 * cols && rows == cols &&
             BitwiseSymmetricRowMajor(data, rows, s0 / 8)) {  // C order, symmetric: Q^T = Q
    view.map_.emplace(data, rows, cols, Eigen::OuterStride<>(s0 / 8));
  } else if (whole) {  // another float64 layout: one copy into column-major storage
    using Strided = Eigen::Map<const Matrix, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>>;
    view.copy_.emplace(Strided(data, rows, cols,
                               Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>(s1 / 8, s0 / 8)));
    copies = 1;
  } else {  // reversed or unaligned views: made plain (Fortran order) first
    array = py::array_t<double, py::array::f_style | py::array::forcecast>::ensure(array);
    view.map_.emplace(static_cast<const double*>(array.data()), rows, cols,
                      Eigen::OuterStride<>(std::max<Eigen::Index>(rows, 1)));
    copies = 1;
  }
  view.keep_ = std::move(array);
  // The address the library reads (Ref would copy silently if it could not bind the map).
  RecordInput(name, view.ref().data(), copies);
  return view;
}

Matrix ToMatrix(const py::handle& object, const char* name) {
  DenseView view = ToView(object, name);
  if (view.copy_) return std::move(*view.copy_);  // the view's own copy becomes the Matrix
  ++MutableInputHistory().back().copies;          // the copy into the library's Matrix
  return Matrix(view.ref());
}

std::optional<DenseView> ToOptionalView(const py::handle& object, const char* name) {
  if (object.is_none()) return std::nullopt;
  return ToView(object, name);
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
      [] {
        const std::vector<InputTrace>& h = InputHistory();
        if (h.empty()) return py::make_tuple(std::uintptr_t{0}, 0);
        return py::make_tuple(h.back().data, h.back().copies);
      },
      "Debug hook for the copy test: (address of the NumPy buffer the last dense input was read "
      "from, copies it took to reach the library: 0 = the library reads that buffer).");
  m.def(
      "_last_inputs",
      [] {
        py::list out;
        for (const InputTrace& t : InputHistory()) out.append(py::make_tuple(t.name, t.data, t.copies));
        return out;
      },
      "Debug hook: (name, address, copies) of the last few dense inputs, oldest first.");
  BindSolvers(m);
  BindAnalysis(m);
}
