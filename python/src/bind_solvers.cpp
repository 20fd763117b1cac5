// Bindings of the solvers layer (docs/python.md): dense and low-rank Lyapunov/Stein, dense and
// low-rank Riccati, discretization, propagation, Predictor and JosephUpdater. The Pythonic
// wrappers (keyword options, CovpropError) are in python/covprop/_solvers.py.

#include "common.hpp"
#include "covprop/solvers/discretization.hpp"
#include "covprop/solvers/filter.hpp"
#include "covprop/solvers/low_rank.hpp"
#include "covprop/solvers/low_rank_riccati.hpp"
#include "covprop/solvers/lyapunov.hpp"
#include "covprop/solvers/propagation.hpp"
#include "covprop/solvers/riccati.hpp"

namespace covprop::python {
namespace {

#define COVPROP_RO(cls, T, field, doc) cls.def_readonly(#field, &T::field, doc)
#define COVPROP_RW(cls, T, field, doc) cls.def_readwrite(#field, &T::field, doc)

std::string Join(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

EquationKind Kind(const std::string& text) {
  return ParseName<EquationKind>(text, "kind", "continuous, discrete");
}

/// A scipy.sparse matrix (any format: converted to CSC by the caster) or a dense array.
SparseMatrix ToSparse(const py::handle& object, const char* name) {
  try {
    return py::cast<SparseMatrix>(object);
  } catch (const py::cast_error&) {
    throw InputError(std::string(name) + " must be a scipy.sparse matrix or a 2-D numeric array");
  }
}

std::optional<SparseMatrix> ToOptionalSparse(const py::handle& object, const char* name) {
  if (object.is_none()) return std::nullopt;
  return ToSparse(object, name);
}

/// Method names as properties of the options classes (strings, as on the command line).
template <class Options, class E>
void DefMethod(py::class_<Options>& cls, const char* name, E Options::*member,
               std::vector<std::string> (*names)(), const char* doc) {
  cls.def_property(
      name, [member](const Options& o) { return std::string(ToString(o.*member)); },
      [member, names, name](Options& o, const std::string& text) {
        o.*member = ParseName<E>(text, name, Join(names()));
      },
      doc);
}

std::vector<std::string> ShiftStrategyNames() { return {"penzl", "projection"}; }

void BindLyapunov(py::module_& m) {
  py::class_<LyapunovOptions> opt(m, "LyapunovOptions",
                                  "covprop::LyapunovOptions (solvers/lyapunov.hpp); defaults are "
                                  "the command-line tool's.");
  opt.def(py::init<>());
  DefMethod(opt, "method", &LyapunovOptions::method, &LyapunovMethodNames,
            "auto, bartels-stewart, hammarling, smith, doubling, sign, block-triangular");
  COVPROP_RW(opt, LyapunovOptions, tolerance, "stopping tolerance of the iterative methods");
  COVPROP_RW(opt, LyapunovOptions, max_iterations, "iteration cap of any iterative method");
  COVPROP_RW(opt, LyapunovOptions, max_smith_iterations, "iteration cap of Smith");
  COVPROP_RW(opt, LyapunovOptions, cayley_shift, "Cayley shift (0: automatic)");
  COVPROP_RW(opt, LyapunovOptions, refinement_steps, "-1 automatic, 0 off, k at most k");
  COVPROP_RW(opt, LyapunovOptions, refinement_auto_limit, "largest n of automatic refinement");
  COVPROP_RW(opt, LyapunovOptions, compute_residual, "compute relative_residual");
  COVPROP_RW(opt, LyapunovOptions, estimate_condition, "-1 automatic, 0 off, 1 on");
  COVPROP_RW(opt, LyapunovOptions, condition_auto_limit, "largest n of automatic estimate");
  COVPROP_RW(opt, LyapunovOptions, singularity_tolerance, "uniqueness test (0: 64 n eps)");
  COVPROP_RW(opt, LyapunovOptions, num_threads, "0 all cores, 1 serial, k at most k");

  py::class_<LyapunovSummary> s(m, "LyapunovSummary",
                                "What a dense Lyapunov/Stein solve did (the fields of "
                                "`covprop lyap --json`).");
  DefEnumName(s, "kind", &LyapunovSummary::kind, "continuous or discrete");
  DefEnumName(s, "method", &LyapunovSummary::method, "the method that ran (never auto)");
  DefEnumName(s, "status", &LyapunovSummary::status, "success, no-unique-solution, ...");
  COVPROP_RO(s, LyapunovSummary, message, "one line: why the solve failed (empty on success)");
  COVPROP_RO(s, LyapunovSummary, n, "order of the problem");
  COVPROP_RO(s, LyapunovSummary, generalized, "an E matrix was given");
  COVPROP_RO(s, LyapunovSummary, symmetric_q, "Q was symmetric");
  COVPROP_RO(s, LyapunovSummary, stable, "the model is stable");
  COVPROP_RO(s, LyapunovSummary, is_covariance, "P is a steady-state covariance");
  COVPROP_RO(s, LyapunovSummary, relative_residual, "docs/conventions.md#relative-residuals");
  COVPROP_RO(s, LyapunovSummary, iterations, "iterations (0 for direct methods)");
  COVPROP_RO(s, LyapunovSummary, refinement_steps, "refinement corrections applied");
  COVPROP_RO(s, LyapunovSummary, seconds, "solve time");
  COVPROP_RO(s, LyapunovSummary, sep_estimate, "estimate of sep (NaN when not estimated)");
  COVPROP_RO(s, LyapunovSummary, rcond_estimate, "reciprocal condition estimate (or NaN)");
  COVPROP_RO(s, LyapunovSummary, warnings, "one line each");
  COVPROP_RO(s, LyapunovSummary, offending_eigenvalues, "pairs (l_i, l_j) without uniqueness");
  COVPROP_RO(s, LyapunovSummary, eigenvalues, "eigenvalues of A (or of the pencil (A, E))");
  DefReports<LyapunovSummary>(s, "LyapunovSummary");

  m.def(
      "_lyapunov",
      [](const std::string& kind, py::handle A, py::handle Q, py::handle E,
         const LyapunovOptions& options) {
        const EquationKind k = Kind(kind);
        // Maps of the NumPy buffers where the layout allows (docs/python.md#copies); the
        // trace of the copy test is that of Q, the last one converted.
        const std::optional<DenseView> e = ToOptionalView(E, "E");
        const DenseView a = ToView(A, "A"), q = ToView(Q, "Q");
        Matrix P;
        LyapunovSummary summary;
        {
          py::gil_scoped_release release;
          LyapunovSolver solver(k, options);  // SolveLyapunov, with E as a view too
          if (e) solver.compute(a.ref(), e->ref());
          else solver.compute(a.ref());
          solver.solve(q.ref(), &P);
          summary = solver.summary();
        }
        return py::make_tuple(ToNumpy(std::move(P)), std::move(summary));
      },
      py::arg("kind"), py::arg("A"), py::arg("Q"), py::arg("E"), py::arg("options"));
  m.def(
      "_lyapunov_factor",
      [](const std::string& kind, py::handle A, py::handle B, py::handle E,
         const LyapunovOptions& options) {
        const EquationKind k = Kind(kind);
        const Matrix a = ToMatrix(A, "A"), b = ToMatrix(B, "B");
        const std::optional<Matrix> e = ToOptionalMatrix(E, "E");
        Matrix L;
        LyapunovSummary summary;
        {
          py::gil_scoped_release release;
          LyapunovSolver solver(k, options);
          if (e) solver.compute(a, *e);
          else solver.compute(a);
          if (solver.info() == Status::kSuccess) solver.solveFactor(b, &L);
          summary = solver.summary();
        }
        return py::make_tuple(ToNumpy(std::move(L)), std::move(summary));
      },
      py::arg("kind"), py::arg("A"), py::arg("B"), py::arg("E"), py::arg("options"));
  m.def(
      "_time_lyapunov",
      [](const std::string& kind, py::handle A, py::handle Q, const LyapunovOptions& options,
         int repeats) {
        // The C++ side of benchmarks/python_overhead.py: the same one-shot call, timed here.
        const EquationKind k = Kind(kind);
        const Matrix a = ToMatrix(A, "A"), q = ToMatrix(Q, "Q");
        std::vector<double> seconds(static_cast<size_t>(std::max(repeats, 0)));
        py::gil_scoped_release release;
        for (double& t : seconds) {
          const auto start = std::chrono::steady_clock::now();
          Matrix P;
          const LyapunovSummary s = SolveLyapunov(k, a, q, &P, options);
          t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          if (s.status != Status::kSuccess) t = -1.0;
        }
        return seconds;
      },
      py::arg("kind"), py::arg("A"), py::arg("Q"), py::arg("options"), py::arg("repeats"),
      "Benchmark hook: wall seconds of `repeats` SolveLyapunov calls made from C++.");
  m.def(
      "relative_residual",
      [](const std::string& kind, py::handle A, py::handle Q, py::handle P, py::handle E) {
        const Matrix a = ToMatrix(A, "A"), q = ToMatrix(Q, "Q"), p = ToMatrix(P, "P");
        const std::optional<Matrix> e = ToOptionalMatrix(E, "E");
        const EquationKind k = Kind(kind);
        py::gil_scoped_release release;
        return RelativeResidual(k, a, q, p, e ? &*e : nullptr);
      },
      py::arg("kind"), py::arg("A"), py::arg("Q"), py::arg("P"), py::arg("E") = py::none(),
      "The relative residual of docs/conventions.md for a candidate P.");
}

void BindLowRank(py::module_& m) {
  py::class_<LowRankOptions> opt(m, "LowRankOptions", "covprop::LowRankOptions (low_rank.hpp).");
  opt.def(py::init<>());
  COVPROP_RW(opt, LowRankOptions, tolerance, "stopping tolerance");
  COVPROP_RW(opt, LowRankOptions, contract_residual, "stop on the docs/conventions.md residual");
  COVPROP_RW(opt, LowRankOptions, max_iterations, "iteration cap");
  DefMethod(opt, "shift_strategy", &LowRankOptions::shift_strategy, &ShiftStrategyNames,
            "penzl or projection");
  COVPROP_RW(opt, LowRankOptions, shifts, "explicit shifts (empty: from the strategy)");
  COVPROP_RW(opt, LowRankOptions, num_shifts, "Penzl shifts");
  COVPROP_RW(opt, LowRankOptions, arnoldi_steps_plus, "Arnoldi steps with E^-1 A");
  COVPROP_RW(opt, LowRankOptions, arnoldi_steps_minus, "Arnoldi steps with A^-1 E");
  COVPROP_RW(opt, LowRankOptions, projection_columns, "0: 2 m");
  COVPROP_RW(opt, LowRankOptions, cache_factorizations, "keep the factorizations per shift");
  COVPROP_RW(opt, LowRankOptions, compress, "column compression of Z");
  COVPROP_RW(opt, LowRankOptions, compression_fraction, "compression trigger");
  COVPROP_RW(opt, LowRankOptions, exact_residual, "compute the final residuals exactly");
  COVPROP_RW(opt, LowRankOptions, residual_identity,
             "exact residual by the ADI identity where cheaper (probe-checked)");
  COVPROP_RW(opt, LowRankOptions, allow_cholesky, "CHOLMOD for symmetric shifted systems");
  COVPROP_RW(opt, LowRankOptions, symmetry_tolerance, "symmetry test of A and E");
  COVPROP_RW(opt, LowRankOptions, cancel, "CancellationToken polled before each ADI step");

  py::class_<LowRankSummary> s(m, "LowRankSummary",
                               "What a low-rank ADI solve did (`covprop lyap --b --json`).");
  DefEnumName(s, "kind", &LowRankSummary::kind, "continuous or discrete");
  DefEnumName(s, "status", &LowRankSummary::status, "success, not-converged, ...");
  s.def_property_readonly("method", [](const LowRankSummary&) { return std::string("lr-adi"); },
                          "lr-adi");
  COVPROP_RO(s, LowRankSummary, message, "one line: why it failed");
  COVPROP_RO(s, LowRankSummary, n, "order");
  COVPROP_RO(s, LowRankSummary, m, "columns of B");
  COVPROP_RO(s, LowRankSummary, generalized, "an E matrix was given");
  COVPROP_RO(s, LowRankSummary, symmetric, "A and E symmetric");
  COVPROP_RO(s, LowRankSummary, factorization, "cholmod, umfpack or cholmod+umfpack");
  COVPROP_RO(s, LowRankSummary, iterations, "ADI steps");
  COVPROP_RO(s, LowRankSummary, rank, "columns of Z");
  COVPROP_RO(s, LowRankSummary, columns_before_compression, "columns before compression");
  COVPROP_RO(s, LowRankSummary, factorizations, "numeric factorizations");
  COVPROP_RO(s, LowRankSummary, residual_history, "residual per step");
  COVPROP_RO(s, LowRankSummary, shifts, "the shifts used");
  COVPROP_RO(s, LowRankSummary, relative_residual, "docs/conventions.md residual of Z Z^T");
  COVPROP_RO(s, LowRankSummary, rhs_relative_residual, "residual relative to ||B B^T||");
  COVPROP_RO(s, LowRankSummary, exact_residual, "the residuals were computed exactly");
  COVPROP_RO(s, LowRankSummary, residual_by_identity, "... by the ADI identity, not the QR");
  COVPROP_RO(s, LowRankSummary, ritz_values, "Ritz values of the shift computation");
  COVPROP_RO(s, LowRankSummary, seconds_shifts, "time of the shifts");
  COVPROP_RO(s, LowRankSummary, seconds_iteration, "time of the iteration");
  COVPROP_RO(s, LowRankSummary, seconds_factorization, "time of the factorizations");
  COVPROP_RO(s, LowRankSummary, seconds_compression, "time of the compression");
  COVPROP_RO(s, LowRankSummary, seconds_residual, "time of the final residual");
  COVPROP_RO(s, LowRankSummary, seconds, "total time");
  COVPROP_RO(s, LowRankSummary, warnings, "one line each");
  DefReports<LowRankSummary>(s, "LowRankSummary");

  m.def(
      "_lyapunov_low_rank",
      [](const std::string& kind, py::handle A, py::handle B, py::handle E,
         const LowRankOptions& options) {
        const EquationKind k = Kind(kind);
        const SparseMatrix a = ToSparse(A, "A");
        const Matrix b = ToMatrix(B, "B");
        const std::optional<SparseMatrix> e = ToOptionalSparse(E, "E");
        Matrix Z;
        // The ADI loop polls options.cancel once per step: Ctrl-C cancels it (a token of the
        // call's own unless the caller gave one) and the loop stops at the next step.
        LowRankOptions o = options;
        if (!o.cancel.cancellable()) o.cancel = CancellationToken::Create();
        const CancellationToken token = o.cancel;
        LowRankSummary summary = CallInterruptible<LowRankSummary>(
            [&] { return SolveLowRankLyapunov(k, a, b, &Z, o, e ? &*e : nullptr); },
            [&] { token.Cancel(); });
        return py::make_tuple(ToNumpy(std::move(Z)), std::move(summary));
      },
      py::arg("kind"), py::arg("A"), py::arg("B"), py::arg("E"), py::arg("options"));
}

void BindRiccati(py::module_& m) {
  py::class_<RiccatiOptions> opt(m, "RiccatiOptions", "covprop::RiccatiOptions (riccati.hpp).");
  opt.def(py::init<>());
  DefMethod(opt, "method", &RiccatiOptions::method, &RiccatiMethodNames,
            "auto, doubling, newton, schur");
  COVPROP_RW(opt, RiccatiOptions, tolerance, "stopping tolerance");
  COVPROP_RW(opt, RiccatiOptions, max_iterations, "iteration cap");
  COVPROP_RW(opt, RiccatiOptions, line_search, "Newton line search");
  COVPROP_RW(opt, RiccatiOptions, refinement_steps, "-1 automatic, 0 off, k at most k");
  COVPROP_RW(opt, RiccatiOptions, extended_residual_limit, "largest n of double-double residual");
  COVPROP_RW(opt, RiccatiOptions, estimate_condition, "-1 automatic, 0 off, 1 on");
  COVPROP_RW(opt, RiccatiOptions, condition_auto_limit, "largest n of automatic estimate");
  COVPROP_RW(opt, RiccatiOptions, balance, "power-of-2 state scaling of badly scaled problems");
  COVPROP_RW(opt, RiccatiOptions, num_threads, "0 all cores, 1 serial, k at most k");

  py::class_<RiccatiSummary> s(m, "RiccatiSummary",
                               "What a Riccati solve did (`covprop riccati --json`); `gain` and "
                               "`posterior` are set by covprop.solve_riccati.",
                               py::dynamic_attr());
  DefEnumName(s, "kind", &RiccatiSummary::kind, "continuous or discrete");
  DefEnumName(s, "method", &RiccatiSummary::method, "the method that produced P");
  DefEnumName(s, "status", &RiccatiSummary::status, "success, no-unique-solution, ...");
  COVPROP_RO(s, RiccatiSummary, message, "one line: why it failed");
  COVPROP_RO(s, RiccatiSummary, n, "states");
  COVPROP_RO(s, RiccatiSummary, p, "measurements");
  COVPROP_RO(s, RiccatiSummary, generalized, "an E matrix was given");
  COVPROP_RO(s, RiccatiSummary, cross_covariance, "an S matrix was given");
  COVPROP_RO(s, RiccatiSummary, relative_residual, "docs/conventions.md#riccati-equations");
  COVPROP_RO(s, RiccatiSummary, iterations, "doubling or Newton iterations");
  COVPROP_RO(s, RiccatiSummary, refinement_steps, "Newton corrections after the method");
  COVPROP_RO(s, RiccatiSummary, extended_residual, "the residual used double-double");
  COVPROP_RO(s, RiccatiSummary, seconds, "solve time");
  COVPROP_RO(s, RiccatiSummary, rcond_estimate, "reciprocal condition estimate");
  COVPROP_RO(s, RiccatiSummary, forward_error_bound, "relative forward error bound");
  COVPROP_RO(s, RiccatiSummary, closed_loop_eigenvalues, "eigenvalues of A - K C");
  COVPROP_RO(s, RiccatiSummary, spectral_abscissa, "max Re of those");
  COVPROP_RO(s, RiccatiSummary, spectral_radius, "max |.| of those");
  s.def_property_readonly(
      "modes",
      [](const RiccatiSummary& x) {
        py::list out;
        for (const RiccatiMode& mode : x.modes)
          out.append(py::dict(py::arg("eigenvalue") = mode.eigenvalue,
                              py::arg("undetectable") = mode.undetectable,
                              py::arg("undriven") = mode.undriven));
        return out;
      },
      "modes without a stabilizing solution: dicts eigenvalue, undetectable, undriven");
  COVPROP_RO(s, RiccatiSummary, warnings, "one line each");
  DefReports<RiccatiSummary>(s, "RiccatiSummary");

  m.def(
      "_riccati",
      [](const std::string& kind, py::handle A, py::handle C, py::handle Q, py::handle R,
         py::handle S, py::handle E, const RiccatiOptions& options) {
        const EquationKind k = Kind(kind);
        const Matrix a = ToMatrix(A, "A"), c = ToMatrix(C, "C"), q = ToMatrix(Q, "Q"),
                     r = ToMatrix(R, "R");
        const std::optional<Matrix> s = ToOptionalMatrix(S, "S"), e = ToOptionalMatrix(E, "E");
        Matrix P, K, Ppost;
        RiccatiSummary summary;
        {
          py::gil_scoped_release release;
          summary = SolveRiccati(k, a, c, q, r, &P, options, s ? &*s : nullptr, e ? &*e : nullptr);
          if (summary.status == Status::kSuccess) {
            K = RiccatiGain(k, a, c, r, P, s ? &*s : nullptr, e ? &*e : nullptr);
            if (k == EquationKind::kDiscrete && !s && !e) Ppost = FilteredCovariance(c, r, P);
          }
        }
        py::object gain = summary.status == Status::kSuccess ? ToNumpy(std::move(K)) : py::none();
        py::object post = Ppost.size() ? ToNumpy(std::move(Ppost)) : py::none();
        return py::make_tuple(ToNumpy(std::move(P)), std::move(summary), gain, post);
      },
      py::arg("kind"), py::arg("A"), py::arg("C"), py::arg("Q"), py::arg("R"), py::arg("S"),
      py::arg("E"), py::arg("options"));

  py::class_<LowRankRiccatiOptions> lopt(m, "LowRankRiccatiOptions",
                                         "covprop::LowRankRiccatiOptions (low_rank_riccati.hpp).");
  lopt.def(py::init<>());
  COVPROP_RW(lopt, LowRankRiccatiOptions, tolerance, "stopping tolerance");
  COVPROP_RW(lopt, LowRankRiccatiOptions, max_iterations, "iteration cap");
  COVPROP_RW(lopt, LowRankRiccatiOptions, shifts, "explicit shifts (empty: automatic)");
  COVPROP_RW(lopt, LowRankRiccatiOptions, num_shifts, "Penzl shifts");
  COVPROP_RW(lopt, LowRankRiccatiOptions, arnoldi_steps_plus, "Arnoldi steps with E^-1 A");
  COVPROP_RW(lopt, LowRankRiccatiOptions, arnoldi_steps_minus, "Arnoldi steps with A^-1 E");
  COVPROP_RW(lopt, LowRankRiccatiOptions, compress, "column compression of Z");
  COVPROP_RW(lopt, LowRankRiccatiOptions, compression_fraction, "compression trigger");
  COVPROP_RW(lopt, LowRankRiccatiOptions, exact_residual, "final residuals from Z");
  COVPROP_RW(lopt, LowRankRiccatiOptions, allow_cholesky, "CHOLMOD for symmetric systems");
  COVPROP_RW(lopt, LowRankRiccatiOptions, symmetry_tolerance, "symmetry test of A and E");

  py::class_<LowRankRiccatiSummary> ls(m, "LowRankRiccatiSummary",
                                       "What a low-rank Riccati solve did "
                                       "(`covprop riccati --b --json`).");
  DefEnumName(ls, "status", &LowRankRiccatiSummary::status, "success, not-converged, ...");
  COVPROP_RO(ls, LowRankRiccatiSummary, message, "one line: why it failed");
  COVPROP_RO(ls, LowRankRiccatiSummary, n, "states");
  COVPROP_RO(ls, LowRankRiccatiSummary, m, "columns of B");
  COVPROP_RO(ls, LowRankRiccatiSummary, p, "measurements");
  COVPROP_RO(ls, LowRankRiccatiSummary, generalized, "an E matrix was given");
  COVPROP_RO(ls, LowRankRiccatiSummary, symmetric, "A and E symmetric");
  COVPROP_RO(ls, LowRankRiccatiSummary, factorization, "cholmod, umfpack or cholmod+umfpack");
  COVPROP_RO(ls, LowRankRiccatiSummary, iterations, "steps");
  COVPROP_RO(ls, LowRankRiccatiSummary, rank, "columns of Z");
  COVPROP_RO(ls, LowRankRiccatiSummary, columns_before_compression, "before compression");
  COVPROP_RO(ls, LowRankRiccatiSummary, factorizations, "numeric factorizations");
  COVPROP_RO(ls, LowRankRiccatiSummary, residual_history, "residual per step");
  COVPROP_RO(ls, LowRankRiccatiSummary, shifts, "the shifts used");
  COVPROP_RO(ls, LowRankRiccatiSummary, ritz_values, "Ritz values");
  COVPROP_RO(ls, LowRankRiccatiSummary, relative_residual, "relative residual of Z Z^T");
  COVPROP_RO(ls, LowRankRiccatiSummary, rhs_relative_residual, "residual relative to ||B B^T||");
  COVPROP_RO(ls, LowRankRiccatiSummary, exact_residual, "residuals from Z");
  COVPROP_RO(ls, LowRankRiccatiSummary, seconds, "total time");
  COVPROP_RO(ls, LowRankRiccatiSummary, warnings, "one line each");
  DefReports<LowRankRiccatiSummary>(ls, "LowRankRiccatiSummary");

  m.def(
      "_riccati_low_rank",
      [](const std::string& kind, py::handle A, py::handle B, py::handle C, py::handle R,
         py::handle E, const LowRankRiccatiOptions& options) {
        const EquationKind k = Kind(kind);
        const SparseMatrix a = ToSparse(A, "A");
        const Matrix b = ToMatrix(B, "B"), c = ToMatrix(C, "C"), r = ToMatrix(R, "R");
        const std::optional<SparseMatrix> e = ToOptionalSparse(E, "E");
        Matrix Z;
        // The loop polls only the process-wide flag: set it on Ctrl-C, clear it afterwards.
        bool requested = false;
        LowRankRiccatiSummary summary;
        try {
          summary = CallInterruptible<LowRankRiccatiSummary>(
              [&] { return SolveLowRankRiccati(k, a, b, c, r, &Z, options, e ? &*e : nullptr); },
              [&] {
                requested = true;
                RequestCancellation();
              });
        } catch (...) {
          if (requested) ResetCancellation();
          throw;
        }
        return py::make_tuple(ToNumpy(std::move(Z)), std::move(summary));
      },
      py::arg("kind"), py::arg("A"), py::arg("B"), py::arg("C"), py::arg("R"), py::arg("E"),
      py::arg("options"));
  m.def(
      "riccati_relative_residual",
      [](const std::string& kind, py::handle A, py::handle C, py::handle Q, py::handle R,
         py::handle P, py::handle S, py::handle E) {
        const Matrix a = ToMatrix(A, "A"), c = ToMatrix(C, "C"), q = ToMatrix(Q, "Q"),
                     r = ToMatrix(R, "R"), p = ToMatrix(P, "P");
        const std::optional<Matrix> s = ToOptionalMatrix(S, "S"), e = ToOptionalMatrix(E, "E");
        const EquationKind k = Kind(kind);
        py::gil_scoped_release release;
        return RiccatiRelativeResidual(k, a, c, q, r, p, s ? &*s : nullptr, e ? &*e : nullptr);
      },
      py::arg("kind"), py::arg("A"), py::arg("C"), py::arg("Q"), py::arg("R"), py::arg("P"),
      py::arg("S") = py::none(), py::arg("E") = py::none(),
      "The Riccati relative residual of docs/conventions.md for a candidate P.");
}

void BindDiscretization(py::module_& m) {
  using DO = DiscretizationOptions;
  py::class_<DO> opt(m, "DiscretizationOptions", "covprop::DiscretizationOptions.");
  opt.def(py::init<>());
  DefMethod(opt, "method", &DO::method, &DiscretizationMethodNames,
            "van-loan, taylor1, taylor, structured, auto");
  COVPROP_RW(opt, DO, taylor_order, "order of the Taylor method");
  COVPROP_RW(opt, DO, estimate_error, "estimate phi_error / qd_error");
  COVPROP_RW(opt, DO, taylor_error_tolerance, "Taylor error tolerance");
  COVPROP_RW(opt, DO, max_scaled_norm, "Van Loan scaling threshold");
  COVPROP_RW(opt, DO, taylor_warning_threshold, "Taylor warning threshold");

  py::class_<DiscretizationSummary> s(m, "DiscretizationSummary",
                                      "What a discretization did (`covprop discretize --json`).");
  s.def_property_readonly("method", &DiscretizationSummary::MethodName, "van-loan, taylor4, ...");
  DefEnumName(s, "status", &DiscretizationSummary::status, "success, overflow, ...");
  COVPROP_RO(s, DiscretizationSummary, message, "one line: why it failed");
  COVPROP_RO(s, DiscretizationSummary, taylor_order, "Taylor order (0 otherwise)");
  COVPROP_RO(s, DiscretizationSummary, seconds, "computation time");
  COVPROP_RO(s, DiscretizationSummary, squarings, "Van Loan doublings");
  COVPROP_RO(s, DiscretizationSummary, symmetry_defect, "asymmetry of Qd before symmetrizing");
  COVPROP_RO(s, DiscretizationSummary, phi_error, "error estimate of Phi");
  COVPROP_RO(s, DiscretizationSummary, qd_error, "error estimate of Qd");
  COVPROP_RO(s, DiscretizationSummary, blocks, "independent blocks (structured)");
  COVPROP_RO(s, DiscretizationSummary, exponentials, "matrix exponentials computed");
  COVPROP_RO(s, DiscretizationSummary, warnings, "one line each");
  DefBrief<DiscretizationSummary>(s, "DiscretizationSummary", [](const DiscretizationSummary& x) {
    return GenericBrief(("discretize " + x.MethodName()).c_str(), x.status, x.message, x.seconds);
  });

  m.def(
      "_discretize",
      [](py::handle F, py::handle G, py::handle Qc, double dt, const DO& options) {
        const Matrix f = ToMatrix(F, "F"), qc = ToMatrix(Qc, "Qc");
        const std::optional<Matrix> g = ToOptionalMatrix(G, "G");
        DiscretizationSummary s;
        {
          py::gil_scoped_release release;
          s = g ? Discretize(f, *g, qc, dt, options) : Discretize(f, qc, dt, options);
        }
        py::object phi = ToNumpy(std::move(s.Phi)), qd = ToNumpy(std::move(s.Qd));
        return py::make_tuple(phi, qd, std::move(s));
      },
      py::arg("F"), py::arg("G"), py::arg("Qc"), py::arg("dt"), py::arg("options"));
}

void BindPropagation(py::module_& m) {
  py::class_<PropagationSummary> s(m, "PropagationSummary",
                                   "What a propagation did (`covprop propagate --json`).");
  DefEnumName(s, "status", &PropagationSummary::status, "success, cancelled, overflow, ...");
  DefEnumName(s, "method", &PropagationSummary::method, "dense, block-sparse, ...");
  COVPROP_RO(s, PropagationSummary, message, "one line: why it stopped early");
  COVPROP_RO(s, PropagationSummary, steps, "steps completed");
  COVPROP_RO(s, PropagationSummary, seconds, "time of the loop");
  COVPROP_RO(s, PropagationSummary, seconds_per_step, "seconds / steps");
  COVPROP_RO(s, PropagationSummary, symmetric, "the result is exactly symmetric");
  COVPROP_RO(s, PropagationSummary, relative_asymmetry, "relative asymmetry of the result");
  COVPROP_RO(s, PropagationSummary, warnings, "one line each");
  COVPROP_RO(s, PropagationSummary, block_sizes, "blocks of the block-sparse kernel");
  DefBrief<PropagationSummary>(s, "PropagationSummary", [](const PropagationSummary& x) {
    return GenericBrief("propagate", x.status, x.message, x.seconds);
  });

  m.def(
      "_propagate",
      [](py::handle Phi, py::handle Qd, py::handle P0, long long steps, const std::string& method,
         std::vector<Eigen::Index> block_sizes, int num_threads,
         std::optional<CancellationToken> cancel) {
        const Matrix phi = ToMatrix(Phi, "Phi"), qd = ToMatrix(Qd, "Qd");
        Matrix P = ToMatrix(P0, "P0");
        PropagationOptions options;
        options.method = ParseName<PropagationMethod>(method, "method",
                                                      Join(PropagationMethodNames()));
        options.block_sizes = std::move(block_sizes);
        options.num_threads = num_threads;
        options.cancel = cancel ? *cancel : CancellationToken::Create();
        const CancellationToken token = options.cancel;
        PropagationSummary s = CallInterruptible<PropagationSummary>(
            [&] { return Propagate(phi, qd, &P, steps, options); }, [&] { token.Cancel(); });
        return py::make_tuple(ToNumpy(std::move(P)), std::move(s));
      },
      py::arg("Phi"), py::arg("Qd"), py::arg("P0"), py::arg("steps"), py::arg("method"),
      py::arg("block_sizes"), py::arg("num_threads"), py::arg("cancel"));

  py::class_<Predictor>(m, "Predictor",
                        "P <- Phi P Phi^T + Qd with the block-sparse kernel (filter.hpp): "
                        "prepare once, predict many times.")
      .def(py::init<>())
      .def(
          "prepare",
          [](Predictor& p, py::handle Phi, py::handle Qd, std::vector<Eigen::Index> block_sizes,
             int num_threads) {
            PredictorOptions o;
            o.block_sizes = std::move(block_sizes);
            o.kernel.num_threads = num_threads;
            const Matrix phi = ToMatrix(Phi, "Phi"), qd = ToMatrix(Qd, "Qd");
            py::gil_scoped_release release;
            p.Prepare(phi, qd, o);
          },
          py::arg("Phi"), py::arg("Qd"), py::arg("block_sizes") = std::vector<Eigen::Index>{},
          py::arg("num_threads") = 0,
          "Detects the structure of Phi and Qd (block_sizes: the state blocks, empty: "
          "detected).")
      .def(
          "predict",
          [](Predictor& p, py::handle P, long long steps) {
            Matrix x = ToMatrix(P, "P");
            Status st = Status::kSuccess;
            {
              py::gil_scoped_release release;
              for (long long k = 0; k < steps && st == Status::kSuccess; ++k) st = p.Predict(&x);
            }
            return py::make_tuple(ToNumpy(std::move(x)), StatusName(st));
          },
          py::arg("P"), py::arg("steps") = 1,
          "Returns (P after `steps` predictions, status name); the input is not modified.")
      .def_property_readonly("dim", &Predictor::dim, "the state dimension");

  py::class_<UpdateSummary> us(m, "UpdateSummary", "What a Joseph update did.");
  DefEnumName(us, "status", &UpdateSummary::status, "success, not-positive-definite, ...");
  COVPROP_RO(us, UpdateSummary, message, "one line: why it failed");
  COVPROP_RO(us, UpdateSummary, seconds, "time of the update");
  COVPROP_RO(us, UpdateSummary, warnings, "one line each");
  DefBrief<UpdateSummary>(us, "UpdateSummary", [](const UpdateSummary& x) {
    return GenericBrief("update", x.status, x.message, x.seconds);
  });

  py::class_<JosephUpdater>(m, "JosephUpdater",
                            "Measurement update in Joseph form, P+ = (I - K H) P (I - K H)^T + "
                            "K R K^T (filter.hpp); keeps its workspace between updates.")
      .def(py::init<>())
      .def(
          "_update",
          [](JosephUpdater& u, py::handle P, py::handle H, py::handle R) {
            Matrix x = ToMatrix(P, "P");
            const Matrix h = ToMatrix(H, "H"), r = ToMatrix(R, "R");
            UpdateSummary s;
            {
              py::gil_scoped_release release;
              s = u.Update(&x, h, r);
            }
            return py::make_tuple(ToNumpy(std::move(x)), std::move(s));
          },
          py::arg("P"), py::arg("H"), py::arg("R"))
      .def_property_readonly(
          "gain", [](const JosephUpdater& u) { return Matrix(u.gain()); },
          "K of the last update")
      .def_property_readonly(
          "innovation_covariance",
          [](const JosephUpdater& u) { return Matrix(u.innovation_covariance()); },
          "S = H P H^T + R of the last update");
}

}  // namespace

void BindSolvers(py::module_& m) {
  BindLyapunov(m);
  BindLowRank(m);
  BindRiccati(m);
  BindDiscretization(m);
  BindPropagation(m);
}

}  // namespace covprop::python
