// Bindings of the models and analysis layers (docs/python.md): model files, the covariance
// analysis, steady states, output spectra, Monte Carlo and the Allan variance. The Pythonic
// wrappers are in python/covprop/_analysis.py and _allan.py.

#include <cmath>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>

#include "allan_source.hpp"
#include "common.hpp"
#include "covprop/analysis/allan_data.hpp"
#include "covprop/analysis/allan_fit.hpp"
#include "covprop/analysis/allan_theory.hpp"
#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/analysis/filter_steady_state.hpp"
#include "covprop/analysis/monte_carlo.hpp"
#include "covprop/analysis/output_spectrum.hpp"
#include "covprop/analysis/steady_state.hpp"
#include "covprop/models/model_file.hpp"

namespace covprop::python {
namespace {

#define COVPROP_RO(cls, T, field, doc) cls.def_readonly(#field, &T::field, doc)

/// A loaded model file together with its text, so that it pickles (Dask sends models to its
/// workers): unpickling loads the same text again under the same source name.
struct Model {
  LoadedModel loaded;
  std::string text;
};

std::shared_ptr<Model> LoadFile(const std::string& path) {
  auto m = std::make_shared<Model>();
  m->loaded = LoadModelFile(path);  // InputError on a missing or malformed file
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  m->text = text.str();
  return m;
}

std::shared_ptr<Model> LoadString(const std::string& text, const std::string& source) {
  auto m = std::make_shared<Model>();
  m->loaded = LoadModelString(text, source);
  m->text = text;
  return m;
}

/// Rows of record vectors as one C-ordered (records x n) array.
template <class Records, class Get>
py::array_t<double> Stack(const Records& records, Eigen::Index n, Get get) {
  py::array_t<double> out({static_cast<py::ssize_t>(records.size()), static_cast<py::ssize_t>(n)});
  auto view = out.template mutable_unchecked<2>();
  for (size_t k = 0; k < records.size(); ++k) {
    const Vector& v = get(records[k]);
    for (Eigen::Index i = 0; i < n; ++i) view(static_cast<py::ssize_t>(k), i) = v(i);
  }
  return out;
}

MeasurementSet FileMeasurements(const LoadedModel& m) {
  MeasurementSet set;
  Eigen::Index p = 0;
  for (const MeasurementSpec& spec : m.measurements) p += spec.size();
  const Eigen::Index n = m.num_states();
  set.H = Matrix::Zero(p, n);
  set.R = Matrix::Zero(p, p);
  Eigen::Index row = 0;
  for (const MeasurementSpec& spec : m.measurements) {
    set.H.middleRows(row, spec.size()) = spec.DenseH(n);
    set.R.block(row, row, spec.size(), spec.size()) = spec.R;
    for (Eigen::Index i = 0; i < spec.size(); ++i)
      set.names.push_back(spec.size() == 1 ? spec.name
                                           : spec.name + "[" + std::to_string(i) + "]");
    row += spec.size();
  }
  return set;
}

void BindModel(py::module_& m) {
  py::class_<Model, std::shared_ptr<Model>> cls(
      m, "Model",
      "A loaded model file (covprop::LoadedModel): F, G, Qc, H, R and P0 as NumPy arrays "
      "(copies), the state, noise and output names, the measurements.");
  cls.def_property_readonly("name", [](const Model& x) { return x.loaded.name; }, "`name:`")
      .def_property_readonly("description", [](const Model& x) { return x.loaded.description; },
                             "`description:`")
      .def_property_readonly("source", [](const Model& x) { return x.loaded.source; },
                             "the file path (or the source name of load_model_string)")
      .def_property_readonly("text", [](const Model& x) { return x.text; }, "the YAML text")
      .def_property_readonly("discrete", [](const Model& x) { return x.loaded.discrete; },
                             "`time: discrete`")
      .def_property_readonly("default_dt", [](const Model& x) { return x.loaded.default_dt; },
                             "`dt:` or None")
      .def_property_readonly("default_duration",
                             [](const Model& x) { return x.loaded.default_duration; },
                             "`duration:` or None")
      .def_property_readonly("num_states", [](const Model& x) { return x.loaded.num_states(); },
                             "n")
      .def_property_readonly("F", [](const Model& x) { return x.loaded.model.F; }, "n x n")
      .def_property_readonly("G", [](const Model& x) { return x.loaded.model.G; }, "n x m")
      .def_property_readonly("Qc", [](const Model& x) { return x.loaded.model.Qc; }, "m x m")
      .def_property_readonly("H", [](const Model& x) { return x.loaded.model.H; },
                             "p x n outputs")
      .def_property_readonly("R", [](const Model& x) { return x.loaded.model.R; },
                             "p x p output noise")
      .def_property_readonly("P0", [](const Model& x) { return x.loaded.P0; }, "n x n")
      .def_property_readonly("state_names",
                             [](const Model& x) { return x.loaded.model.states.names(); },
                             "n full state names")
      .def_property_readonly("state_units", [](const Model& x) { return x.loaded.state_units; },
                             "n units")
      .def_property_readonly("noise_names",
                             [](const Model& x) { return x.loaded.model.noise_names; },
                             "m noise names")
      .def_property_readonly("output_names",
                             [](const Model& x) { return x.loaded.model.output_names; },
                             "p output names")
      .def_property_readonly("output_units", [](const Model& x) { return x.loaded.output_units; },
                             "p units")
      .def_property_readonly(
          "blocks",
          [](const Model& x) {
            py::list out;
            for (const ModelFileBlock& b : x.loaded.blocks)
              out.append(py::dict(py::arg("name") = b.name, py::arg("type") = b.type,
                                  py::arg("offset") = b.offset, py::arg("size") = b.size));
            return out;
          },
          "the file's blocks: dicts name, type, offset, size")
      .def_property_readonly(
          "measurements",
          [](const Model& x) {
            py::list out;
            const Eigen::Index n = x.loaded.num_states();
            for (const MeasurementSpec& s : x.loaded.measurements)
              out.append(py::dict(py::arg("name") = s.name, py::arg("kind") = s.kind,
                                  py::arg("H") = s.DenseH(n), py::arg("R") = s.R,
                                  py::arg("period") = s.schedule.period,
                                  py::arg("start") = s.schedule.start,
                                  py::arg("outages") = s.schedule.outages));
            return out;
          },
          "the measurements: dicts name, kind, H (rows x n), R, period, start, outages")
      .def("__repr__",
           [](const Model& x) {
             return "<covprop.Model '" + x.loaded.name + "', " +
                    std::to_string(x.loaded.num_states()) + " states, " +
                    (x.loaded.discrete ? "discrete" : "continuous") + ">";
           })
      .def(py::pickle(
          [](const Model& x) { return py::make_tuple(x.text, x.loaded.source); },
          [](const py::tuple& t) {
            return LoadString(t[0].cast<std::string>(), t[1].cast<std::string>());
          }));

  m.def("_load_model", &LoadFile, py::arg("path"), py::call_guard<py::gil_scoped_release>());
  m.def("_load_model_string", &LoadString, py::arg("text"), py::arg("source"),
        py::call_guard<py::gil_scoped_release>());
}

void BindAnalyze(py::module_& m) {
  using S = CovarianceAnalysisSummary;
  py::class_<S> s(m, "AnalysisSummary",
                  "What a covariance analysis did (`covprop analyze --json`); the records are in "
                  "the AnalysisResult's arrays.");
  DefEnumName(s, "status", &S::status, "success, cancelled, overflow, ...");
  DefEnumName(s, "method", &S::method, "van-loan-block-predict or discrete-model");
  COVPROP_RO(s, S, message, "one line: why the run did not succeed");
  COVPROP_RO(s, S, duration, "s, as resolved");
  COVPROP_RO(s, S, dt, "s, as resolved");
  COVPROP_RO(s, S, steps, "duration / dt");
  COVPROP_RO(s, S, steps_done, "steps completed");
  COVPROP_RO(s, S, record_stride, "steps between records");
  COVPROP_RO(s, S, budget_stride, "steps between budget epochs");
  COVPROP_RO(s, S, state_names, "n names");
  COVPROP_RO(s, S, state_units, "n units");
  COVPROP_RO(s, S, navigation_states, "indices of the navigation states");
  COVPROP_RO(s, S, consider_states, "indices of the consider states");
  COVPROP_RO(s, S, budget_check, "relative error of the budget's sum (the JSON's relative_residual)");
  s.def_property_readonly("relative_residual", [](const S& x) { return x.budget_check; },
                          "budget_check, as in the JSON");
  COVPROP_RO(s, S, discretizations, "discretizations of (Phi, Qd)");
  COVPROP_RO(s, S, discretize_seconds, "time of the discretizations");
  COVPROP_RO(s, S, seconds, "the propagation loop");
  s.def_property_readonly(
      "seconds_per_step",
      [](const S& x) { return x.steps ? x.seconds / static_cast<double>(x.steps) : 0.0; },
      "seconds / steps");
  COVPROP_RO(s, S, warnings, "one line each");
  s.def_property_readonly(
      "updates",
      [](const S& x) {
        py::dict out;
        for (const MeasurementUpdateCount& u : x.updates)
          out[py::str(u.name)] = py::dict(py::arg("updates") = u.updates,
                                          py::arg("skipped") = u.skipped);
        return out;
      },
      "per measurement: {name: {updates, skipped}}");
  s.def_property_readonly("apply_updates", [](const S& x) { return !x.updates.empty(); },
                          "measurements were applied");
  DefBrief<S>(s, "AnalysisSummary", [](const S& x) {
    return GenericBrief(("analyze, " + std::to_string(x.steps_done) + " steps").c_str(), x.status,
                        x.message, x.seconds);
  });

  m.def(
      "_analyze",
      [](const Model& model, double duration, double dt, double record_interval,
         bool error_budget, long long budget_every_records, bool apply_updates,
         std::vector<std::string> consider_states, int num_threads,
         std::optional<CancellationToken> cancel) {
        CovarianceAnalysisOptions o;
        o.duration = duration;
        o.dt = dt;
        o.record_interval = record_interval;
        o.error_budget = error_budget;
        o.budget_every_records = budget_every_records;
        o.apply_updates = apply_updates;
        o.consider_states = std::move(consider_states);
        o.num_threads = num_threads;
        const CancellationToken token = cancel ? *cancel : CancellationToken::Create();
        o.cancel_requested = [token] { return token.IsCancelled(); };
        S s = CallInterruptible<S>([&] { return AnalyzeCovariance(model.loaded, o); },
                                   [&] { token.Cancel(); });
        const Eigen::Index n = static_cast<Eigen::Index>(s.state_names.size());
        py::array_t<double> times(static_cast<py::ssize_t>(s.records.size()));
        py::list kinds;
        for (size_t k = 0; k < s.records.size(); ++k) {
          times.mutable_at(k) = s.records[k].time;
          const CovarianceRecordKind kind = s.records[k].kind;
          kinds.append(kind == CovarianceRecordKind::kPredicted ? "predicted"
                       : kind == CovarianceRecordKind::kUpdated ? "updated"
                                                                : "propagated");
        }
        py::array_t<double> sigma =
            Stack(s.records, n, [](const CovarianceRecord& r) -> const Vector& { return r.sigma; });
        const py::ssize_t nb = static_cast<py::ssize_t>(s.budget_records.size());
        const py::ssize_t ns = static_cast<py::ssize_t>(s.budget_sources.size());
        py::array_t<double> budget_times(nb);
        py::array_t<double> budget({nb, static_cast<py::ssize_t>(n), ns});
        auto bv = budget.mutable_unchecked<3>();
        for (py::ssize_t k = 0; k < nb; ++k) {
          const ErrorBudgetRecord& r = s.budget_records[static_cast<size_t>(k)];
          budget_times.mutable_at(k) = r.time;
          for (Eigen::Index i = 0; i < n; ++i)
            for (py::ssize_t c = 0; c < ns; ++c) bv(k, i, c) = r.variances(i, c);
        }
        py::list sources;
        for (const BudgetSource& b : s.budget_sources) sources.append(b.name);
        py::object P = ToNumpy(std::move(s.P));
        s.records.clear();
        s.budget_records.clear();
        return py::dict(py::arg("times") = times, py::arg("sigma") = sigma,
                        py::arg("record_kinds") = kinds, py::arg("budget_times") = budget_times,
                        py::arg("budget") = budget, py::arg("budget_sources") = sources,
                        py::arg("P") = P, py::arg("summary") = std::move(s));
      },
      py::arg("model"), py::arg("duration"), py::arg("dt"), py::arg("record_interval"),
      py::arg("error_budget"), py::arg("budget_every_records"), py::arg("apply_updates"),
      py::arg("consider_states"), py::arg("num_threads"), py::arg("cancel"));
}

void BindSteadyStates(py::module_& m) {
  using S = ModelSteadyStateSummary;
  py::class_<S> s(m, "ModelSteadyStateSummary",
                  "The steady state of a model (`covprop steady --json`).");
  DefEnumName(s, "status", &S::status, "success, ...");
  DefEnumName(s, "kind", &S::kind, "continuous or discrete");
  s.def_property_readonly(
      "method",
      [](const S& x) {
        return x.method == ModelSteadyStateMethod::kDense ? std::string(ToString(x.dense_method))
                                                          : std::string(ToString(x.method));
      },
      "the dense method that ran, or partial / none");
  COVPROP_RO(s, S, message, "one line");
  COVPROP_RO(s, S, steady_states, "indices of the states with a steady state");
  COVPROP_RO(s, S, unsteady_states, "the others");
  COVPROP_RO(s, S, P, "covariance over steady_states");
  COVPROP_RO(s, S, sigma, "sigma per steady state");
  s.def_property_readonly(
      "correlations",
      [](const S& x) {
        py::list out;
        for (const StateCorrelation& c : x.correlations)
          out.append(py::make_tuple(c.a, c.b, c.rho));
        return out;
      },
      "strongest correlations: (a, b, rho), positions in steady_states");
  COVPROP_RO(s, S, relative_residual, "of the solver that gave P");
  COVPROP_RO(s, S, seconds, "the dense solve");
  COVPROP_RO(s, S, warnings, "one line each");
  s.def_property_readonly("complete", &S::complete, "every state has a steady state");
  DefBrief<S>(s, "ModelSteadyStateSummary", [](const S& x) {
    return GenericBrief("model steady state", x.status, x.message, x.seconds);
  });
  m.def(
      "_model_steady_state",
      [](const Model& model, int top_correlations, int num_threads) {
        ModelSteadyStateOptions o;
        o.top_correlations = top_correlations;
        o.num_threads = num_threads;
        py::gil_scoped_release release;
        return ModelSteadyState(model.loaded, o);
      },
      py::arg("model"), py::arg("top_correlations"), py::arg("num_threads"));

  py::class_<FilterSteadyStateResult> r(m, "FilterSteadyStateResult",
                                        "One filter (continuous or discrete) of "
                                        "FilterSteadyStateSummary.");
  COVPROP_RO(r, FilterSteadyStateResult, solved, "the equation was asked for and set up");
  DefEnumName(r, "status", &FilterSteadyStateResult::status, "success, ...");
  COVPROP_RO(r, FilterSteadyStateResult, message, "one line");
  COVPROP_RO(r, FilterSteadyStateResult, steady_states, "states P covers");
  COVPROP_RO(r, FilterSteadyStateResult, unsteady_states, "states without a steady state");
  COVPROP_RO(r, FilterSteadyStateResult, P_prior, "a priori covariance");
  COVPROP_RO(r, FilterSteadyStateResult, P_posterior, "a posteriori covariance");
  COVPROP_RO(r, FilterSteadyStateResult, sigma_prior, "a priori sigma");
  COVPROP_RO(r, FilterSteadyStateResult, sigma_posterior, "a posteriori sigma");
  COVPROP_RO(r, FilterSteadyStateResult, K, "steady-state gain");
  COVPROP_RO(r, FilterSteadyStateResult, riccati, "the Riccati solve");

  using FS = FilterSteadyStateSummary;
  py::class_<FS> fs(m, "FilterSteadyStateSummary", "The steady-state Kalman filter of a model.");
  DefEnumName(fs, "status", &FS::status, "success, ...");
  COVPROP_RO(fs, FS, message, "one line");
  COVPROP_RO(fs, FS, dt, "sample interval used");
  COVPROP_RO(fs, FS, state_names, "n");
  COVPROP_RO(fs, FS, measurement_names, "p");
  COVPROP_RO(fs, FS, continuous, "the continuous filter");
  COVPROP_RO(fs, FS, discrete, "the discrete filter");
  COVPROP_RO(fs, FS, seconds, "wall time");
  COVPROP_RO(fs, FS, warnings, "one line each");
  fs.def_property_readonly("complete", &FS::complete, "status is success");
  DefBrief<FS>(fs, "FilterSteadyStateSummary", [](const FS& x) { return x.BriefReport(); });
  m.def(
      "_filter_steady_state",
      [](const Model& model, py::object measurements, double dt, bool continuous, bool discrete,
         const RiccatiOptions& riccati, int num_threads) {
        MeasurementSet set;
        if (measurements.is_none()) {
          set = FileMeasurements(model.loaded);
        } else {
          std::vector<FilterMeasurement> list;
          for (py::handle item : measurements) {
            FilterMeasurement z;
            z.name = item["name"].cast<std::string>();
            for (auto kv : item["states"].cast<py::dict>())
              z.states.emplace_back(kv.first.cast<std::string>(), kv.second.cast<double>());
            z.sigma = item["sigma"].cast<double>();
            list.push_back(std::move(z));
          }
          set = MakeMeasurementSet(model.loaded.model, list);
        }
        FilterSteadyStateOptions o;
        o.dt = dt;
        o.continuous = continuous;
        o.discrete = discrete;
        o.riccati = riccati;
        o.num_threads = num_threads;
        py::gil_scoped_release release;
        return FilterSteadyState(model.loaded, set, o);
      },
      py::arg("model"), py::arg("measurements"), py::arg("dt"), py::arg("continuous"),
      py::arg("discrete"), py::arg("riccati"), py::arg("num_threads"));
}

void BindSpectrum(py::module_& m) {
  using S = OutputSpectrumSummary;
  py::class_<S> s(m, "OutputSpectrumSummary",
                  "PSD and autocorrelation of one output (`covprop psd`).");
  DefEnumName(s, "status", &S::status, "success, ...");
  DefEnumName(s, "kind", &S::kind, "continuous or discrete");
  COVPROP_RO(s, S, message, "one line");
  COVPROP_RO(s, S, output, "the output or state analysed");
  COVPROP_RO(s, S, units, "its unit");
  COVPROP_RO(s, S, white_noise_psd, "white-noise intensity of the output");
  COVPROP_RO(s, S, omega_min, "grid start");
  COVPROP_RO(s, S, omega_max, "grid end");
  s.def_property_readonly("omega", [](const S& x) { return py::array(py::cast(x.omega)); },
                          "frequencies (rad/s; rad/sample if discrete)");
  s.def_property_readonly("psd", [](const S& x) { return py::array(py::cast(x.psd)); },
                          "Psi(omega)");
  COVPROP_RO(s, S, steady_state, "the output has a steady state");
  s.def_property_readonly("tau", [](const S& x) { return py::array(py::cast(x.tau)); }, "lags");
  s.def_property_readonly("autocorrelation",
                          [](const S& x) { return py::array(py::cast(x.autocorrelation)); },
                          "psi(tau)");
  COVPROP_RO(s, S, variance, "steady-state variance");
  COVPROP_RO(s, S, warnings, "one line each");
  DefBrief<S>(s, "OutputSpectrumSummary", [](const S& x) {
    return GenericBrief(("psd of " + x.output).c_str(), x.status, x.message, 0.0);
  });
  m.def(
      "_output_spectrum",
      [](const Model& model, const std::string& output, double omega_min, double omega_max,
         int points, double tau_max) {
        OutputSpectrumOptions o;
        o.output = output;
        o.omega_min = omega_min;
        o.omega_max = omega_max;
        o.points = points;
        o.tau_max = tau_max;
        py::gil_scoped_release release;
        return ModelOutputSpectrum(model.loaded, o);
      },
      py::arg("model"), py::arg("output"), py::arg("omega_min"), py::arg("omega_max"),
      py::arg("points"), py::arg("tau_max"));
}

/// ExactSum arrays for pickling: (hi, lo) as int64 / uint64 arrays of the same shape.
py::tuple PackSums(const std::vector<std::vector<ExactSum>>& v, size_t n) {
  py::array_t<std::int64_t> hi({v.size(), n});
  py::array_t<std::uint64_t> lo({v.size(), n});
  auto h = hi.mutable_unchecked<2>();
  auto l = lo.mutable_unchecked<2>();
  for (size_t k = 0; k < v.size(); ++k)
    for (size_t i = 0; i < n; ++i) {
      h(k, i) = v[k][i].hi;
      l(k, i) = v[k][i].lo;
    }
  return py::make_tuple(hi, lo);
}

std::vector<std::vector<ExactSum>> UnpackSums(const py::tuple& t) {
  const auto hi = t[0].cast<py::array_t<std::int64_t>>();
  const auto lo = t[1].cast<py::array_t<std::uint64_t>>();
  auto h = hi.unchecked<2>();
  auto l = lo.unchecked<2>();
  std::vector<std::vector<ExactSum>> v(static_cast<size_t>(h.shape(0)),
                                       std::vector<ExactSum>(static_cast<size_t>(h.shape(1))));
  for (py::ssize_t k = 0; k < h.shape(0); ++k)
    for (py::ssize_t i = 0; i < h.shape(1); ++i) {
      v[k][i].hi = h(k, i);
      v[k][i].lo = l(k, i);
    }
  return v;
}

void BindMonteCarlo(py::module_& m) {
  py::class_<MonteCarloSums> sums(m, "MonteCarloSums",
                                  "The exact, mergeable sums of a Monte Carlo shard: merge the "
                                  "shards' sums (any order, bitwise the same) and summarize.");
  sums.def_readonly("runs", &MonteCarloSums::runs, "runs summed")
      .def_readonly("steps", &MonteCarloSums::steps, "recorded step indices")
      .def("merge", &MonteCarloSums::Merge, py::arg("other"), "Adds another shard's sums.")
      .def(py::pickle(
          [](const MonteCarloSums& s) {
            const size_t n = s.x.empty() ? 0 : s.x[0].size();
            std::vector<std::vector<ExactSum>> nees(s.nees.size(), std::vector<ExactSum>(1));
            for (size_t k = 0; k < s.nees.size(); ++k) nees[k][0] = s.nees[k];
            return py::make_tuple(s.runs, s.steps, PackSums(s.x, n), PackSums(s.xx, n),
                                  PackSums(nees, 1));
          },
          [](const py::tuple& t) {
            MonteCarloSums s;
            s.runs = t[0].cast<long long>();
            s.steps = t[1].cast<std::vector<long long>>();
            s.x = UnpackSums(t[2].cast<py::tuple>());
            s.xx = UnpackSums(t[3].cast<py::tuple>());
            for (const auto& row : UnpackSums(t[4].cast<py::tuple>())) s.nees.push_back(row[0]);
            return s;
          }));

  using S = MonteCarloSummary;
  py::class_<S> s(m, "MonteCarloSummary",
                  "What a Monte Carlo run did (`covprop simulate`); the records are in the "
                  "MonteCarloResult's arrays.");
  DefEnumName(s, "status", &S::status, "success, cancelled, ...");
  COVPROP_RO(s, S, message, "one line");
  COVPROP_RO(s, S, runs, "N");
  COVPROP_RO(s, S, confidence, "level of the bands");
  COVPROP_RO(s, S, variances_checked, "variances compared with their bands");
  COVPROP_RO(s, S, variances_outside, "of those, outside");
  COVPROP_RO(s, S, means_outside, "means outside their bound");
  COVPROP_RO(s, S, nees_checked, "NEES values compared");
  COVPROP_RO(s, S, nees_outside, "of those, outside");
  COVPROP_RO(s, S, seconds, "simulation time");
  COVPROP_RO(s, S, warnings, "one line each");
  COVPROP_RO(s, S, sums, "the mergeable sums");
  DefBrief<S>(s, "MonteCarloSummary", [](const S& x) {
    return GenericBrief(("monte carlo, " + std::to_string(x.runs) + " runs").c_str(), x.status,
                        x.message, x.seconds);
  });

  auto options = [](double dt, double duration, long long runs, long long first_run,
                    std::uint64_t seed, long long record_every, double confidence,
                    double rank_tolerance, int num_threads) {
    MonteCarloOptions o;
    o.dt = dt;
    o.duration = duration;
    o.runs = runs;
    o.first_run = first_run;
    o.seed = seed;
    o.record_every = record_every;
    o.confidence = confidence;
    o.rank_tolerance = rank_tolerance;
    o.num_threads = num_threads;
    return o;
  };
  auto result = [](S&& s) {
    const Eigen::Index n = s.records.empty() ? 0 : s.records[0].propagated_variance.size();
    py::dict d;
    py::array_t<double> times(static_cast<py::ssize_t>(s.records.size()));
    py::list steps, rank;
    py::array_t<double> nees(times.size()), lower(times.size()), upper(times.size());
    for (size_t k = 0; k < s.records.size(); ++k) {
      const MonteCarloRecord& r = s.records[k];
      times.mutable_at(k) = r.time;
      steps.append(r.step);
      rank.append(r.rank);
      nees.mutable_at(k) = r.nees;
      lower.mutable_at(k) = r.nees_lower;
      upper.mutable_at(k) = r.nees_upper;
    }
    d["times"] = times;
    d["steps"] = steps;
    d["rank"] = rank;
    d["nees"] = nees;
    d["nees_lower"] = lower;
    d["nees_upper"] = upper;
#define COVPROP_STACK(field) \
  d[#field] = Stack(s.records, n, [](const MonteCarloRecord& r) -> const Vector& { return r.field; })
    COVPROP_STACK(propagated_variance);
    COVPROP_STACK(ensemble_variance);
    COVPROP_STACK(variance_lower);
    COVPROP_STACK(variance_upper);
    COVPROP_STACK(ensemble_mean);
    COVPROP_STACK(mean_bound);
#undef COVPROP_STACK
    s.records.clear();
    d["summary"] = std::move(s);
    return d;
  };
  m.def(
      "_simulate",
      [options, result](const Model& model, double dt, double duration, long long runs,
                        long long first_run, std::uint64_t seed, long long record_every,
                        double confidence, double rank_tolerance, int num_threads,
                        std::optional<CancellationToken> cancel) {
        MonteCarloOptions o = options(dt, duration, runs, first_run, seed, record_every,
                                      confidence, rank_tolerance, num_threads);
        o.cancel = cancel ? *cancel : CancellationToken::Create();
        const CancellationToken token = o.cancel;
        S s = CallInterruptible<S>([&] { return Simulate(model.loaded.model, model.loaded.P0, o); },
                                   [&] { token.Cancel(); });
        return result(std::move(s));
      },
      py::arg("model"), py::arg("dt"), py::arg("duration"), py::arg("runs"),
      py::arg("first_run"), py::arg("seed"), py::arg("record_every"), py::arg("confidence"),
      py::arg("rank_tolerance"), py::arg("num_threads"), py::arg("cancel"));
  m.def(
      "_summarize",
      [options, result](const Model& model, const MonteCarloSums& sums, double dt,
                        double duration, long long runs, std::uint64_t seed,
                        long long record_every, double confidence, double rank_tolerance) {
        const MonteCarloOptions o =
            options(dt, duration, runs, 0, seed, record_every, confidence, rank_tolerance, 1);
        S s;
        {
          py::gil_scoped_release release;
          s = Summarize(model.loaded.model, model.loaded.P0, o, sums);
        }
        return result(std::move(s));
      },
      py::arg("model"), py::arg("sums"), py::arg("dt"), py::arg("duration"), py::arg("runs"),
      py::arg("seed"), py::arg("record_every"), py::arg("confidence"),
      py::arg("rank_tolerance"));
}


/// Runs `work` interruptibly; the Allan loops poll only the process-wide flag, so Ctrl-C sets
/// it and it is cleared again afterwards.
template <class R>
R CallAllan(const std::function<R()>& work) {
  bool requested = false;
  try {
    R r = CallInterruptible<R>(work, [&] {
      requested = true;
      RequestCancellation();
    });
    if (requested) ResetCancellation();
    return r;
  } catch (...) {
    if (requested) ResetCancellation();
    throw;
  }
}

py::array_t<double> Array(const std::vector<double>& v) { return py::array_t<double>(v.size(), v.data()); }

template <class T>
py::array Rows(const std::vector<std::vector<T>>& v) {
  const size_t n = v.empty() ? 0 : v[0].size();
  py::array_t<T> out({v.size(), n});
  auto w = out.template mutable_unchecked<2>();
  for (size_t a = 0; a < v.size(); ++a)
    for (size_t i = 0; i < n; ++i) w(static_cast<py::ssize_t>(a), static_cast<py::ssize_t>(i)) = v[a][i];
  return out;
}

AllanTerm::Kind TermKind(const std::string& name) {
  const auto kinds = ParseAllanModelKind(name);
  if (kinds.size() != 1) throw InputError("allan term: one term name, got '" + name + "'");
  return kinds[0];
}

void BindAllan(py::module_& m) {
  py::class_<AllanTerm> term(m, "AllanTerm",
                             "One term of an Allan model (covprop::AllanTerm), SI values.");
  term.def(py::init([](const std::string& kind, std::vector<double> value) {
             AllanTerm t{TermKind(kind), std::move(value), {}, {}, {}};
             return t;
           }),
           py::arg("kind"), py::arg("value"))
      .def_property_readonly("kind", [](const AllanTerm& t) { return std::string(ToString(t.kind)); },
                             "white, gm, rrw, quant or ramp")
      .def_readonly("value", &AllanTerm::value, "white/rrw [q]; gm [sigma, tau_c]; quant [Q]; ramp [R]")
      .def_readonly("uncertainty", &AllanTerm::uncertainty, "standard uncertainties (linearized)")
      .def_readonly("lower", &AllanTerm::lower, "profile-likelihood lower bounds")
      .def_readonly("upper", &AllanTerm::upper, "profile-likelihood upper bounds (inf: none)")
      .def("__repr__", [](const AllanTerm& t) {
        std::ostringstream o;
        o.precision(6);
        o << "<AllanTerm " << ToString(t.kind);
        for (size_t k = 0; k < t.value.size(); ++k) {
          o << ' ' << t.value[k];
          if (k < t.uncertainty.size()) o << " +- " << t.uncertainty[k];
        }
        o << '>';
        return o.str();
      });
  m.def("allan_model_variance", &AllanModelVariance, py::arg("terms"), py::arg("tau"),
        "The Allan variance of a sum of independent terms at tau (closed forms).");

  using T = AllanTheorySummary;
  py::class_<T> t(m, "AllanTheorySummary",
                  "The theoretical Allan variance of a model output (`covprop allan MODEL`).");
  DefEnumName(t, "status", &T::status, "success, not-applicable, cancelled");
  COVPROP_RO(t, T, message, "one line: why not success");
  COVPROP_RO(t, T, method, "van-loan");
  COVPROP_RO(t, T, seconds, "computation time");
  COVPROP_RO(t, T, warnings, "one line each");
  t.def_property_readonly("tau", [](const T& x) { return Array(x.tau); }, "s");
  t.def_property_readonly("avar", [](const T& x) { return Array(x.avar); },
                          "unit^2 (NaN where not stationary)");
  t.def_property_readonly("adev", [](const T& x) { return Array(x.adev()); }, "sqrt(avar)");
  t.def_property_readonly(
      "stationary",
      [](const T& x) {
        py::array_t<bool> out(static_cast<py::ssize_t>(x.avar.size()));
        for (size_t i = 0; i < x.avar.size(); ++i) out.mutable_at(i) = !std::isnan(x.avar[i]);
        return out;
      },
      "per tau: the Allan variance is stationary there (else avar is NaN)");
  t.def_property_readonly("points", [](const T& x) { return x.tau.size(); }, "len(tau)");
  DefBrief<T>(t, "AllanTheorySummary", [](const T& x) {
    return GenericBrief(("allan theory, " + std::to_string(x.tau.size()) + " tau").c_str(),
                        x.status, x.message, x.seconds);
  });
  m.def("log_tau_grid", &LogTauGrid, py::arg("tau_min"), py::arg("tau_max"), py::arg("points"),
        "`points` log-spaced averaging times from tau_min to tau_max (both included).");
  m.def(
      "_allan_theory",
      [](const Model& model, const std::string& output, const std::vector<double>& tau,
         double tolerance, int num_threads) {
        AllanTheoryOptions o;
        o.tolerance = tolerance;
        o.num_threads = num_threads;
        return CallAllan<T>(
            [&] { return TheoreticalAllanVariance(model.loaded.model, model.loaded.P0, output, tau, o); });
      },
      py::arg("model"), py::arg("output"), py::arg("tau"), py::arg("tolerance"),
      py::arg("num_threads"));

  using D = AllanDataSummary;
  py::class_<D> d(m, "AllanDataSummary",
                  "The overlapping Allan variance of recorded data (`covprop allan DATA`); "
                  "arrays (axes x points).");
  DefEnumName(d, "status", &D::status, "success or cancelled");
  COVPROP_RO(d, D, message, "one line");
  COVPROP_RO(d, D, method, "overlapping");
  COVPROP_RO(d, D, seconds, "computation time");
  COVPROP_RO(d, D, warnings, "one line each");
  COVPROP_RO(d, D, samples, "N per axis");
  COVPROP_RO(d, D, sample_period, "tau0 = 1 / rate, s");
  COVPROP_RO(d, D, axis_names, "the axes' names");
  d.def_property_readonly("axes", [](const D& x) { return x.axis_names; }, "axis_names, as in the JSON");
  d.def_property_readonly("points", [](const D& x) { return x.tau.size(); }, "len(tau)");
  d.def_property_readonly("m", [](const D& x) { return py::array(py::cast(x.m)); }, "averaging factors");
  d.def_property_readonly("tau", [](const D& x) { return Array(x.tau); }, "m tau0, s");
  d.def_property_readonly("avar", [](const D& x) { return Rows(x.avar); }, "unit^2");
  d.def_property_readonly("lower", [](const D& x) { return Rows(x.lower); }, "chi-square lower bound of avar");
  d.def_property_readonly("upper", [](const D& x) { return Rows(x.upper); }, "chi-square upper bound of avar");
  d.def_property_readonly("edf", [](const D& x) { return Rows(x.edf); }, "equivalent degrees of freedom");
  d.def_property_readonly("alpha", [](const D& x) { return Rows(x.alpha); }, "noise exponent used");
  DefBrief<D>(d, "AllanDataSummary", [](const D& x) {
    return GenericBrief(("allan data, " + std::to_string(x.samples) + " samples x " +
                         std::to_string(x.axis_names.size()) + " axes, " +
                         std::to_string(x.tau.size()) + " tau").c_str(),
                        x.status, x.message, x.seconds);
  });
  auto data_options = [](double rate, const std::string& kind, const std::vector<double>& tau,
                         int points_per_octave, double max_fraction, double confidence,
                         int num_threads, const std::string& engine) {
    AllanDataOptions o;
    o.rate = rate;
    o.kind = ParseName<AllanSampleKind>(kind, "kind", "rate, increment");
    o.tau = tau;
    o.points_per_octave = points_per_octave;
    o.max_fraction = max_fraction;
    o.confidence = confidence;
    o.num_threads = num_threads;
    o.engine = ParseName<AllanEngine>(engine, "engine", "streaming, phase-array");
    return o;
  };
  m.def(
      "_allan_data",
      [data_options](py::handle data, const std::string& path, int raw_columns,
                     std::vector<std::string> columns, std::vector<std::string> names, double rate, const std::string& kind,
                     const std::vector<double>& tau, int points_per_octave, double max_fraction,
                     double confidence, int num_threads, const std::string& engine) {
        const AllanDataOptions o = data_options(rate, kind, tau, points_per_octave, max_fraction,
                                                confidence, num_threads, engine);
        std::unique_ptr<AllanDataSource> src;
        if (!data.is_none()) {
          std::vector<int> select;
          for (const std::string& c : columns) select.push_back(std::stoi(c));
          src = NumpyAllanData(data, std::move(select), std::move(names));
        } else {
          py::gil_scoped_release release;
          src = raw_columns > 0 ? OpenAllanRawFloat32(path, raw_columns, columns)
                                : OpenAllanCsv(path, columns);
        }
        D s = CallAllan<D>([&] { return OverlappingAllanVariance(*src, o); });
        return s;
      },
      py::arg("data"), py::arg("path"), py::arg("raw_columns"), py::arg("columns"),
      py::arg("names"), py::arg("rate"), py::arg("kind"), py::arg("tau"), py::arg("points_per_octave"),
      py::arg("max_fraction"), py::arg("confidence"), py::arg("num_threads"), py::arg("engine"));

  using F = AllanFitSummary;
  py::class_<F> f(m, "AllanFitSummary", "A noise model fitted to an Allan curve (`--fit`).");
  DefEnumName(f, "status", &F::status, "success, not-converged, numerical-failure");
  COVPROP_RO(f, F, message, "one line");
  COVPROP_RO(f, F, method, "weighted-log-least-squares");
  COVPROP_RO(f, F, seconds, "computation time");
  COVPROP_RO(f, F, warnings, "one line each");
  COVPROP_RO(f, F, terms, "the fitted AllanTerm list");
  COVPROP_RO(f, F, interval_z, "z of the terms' profile intervals");
  COVPROP_RO(f, F, chi2, "sum of squared weighted residuals");
  COVPROP_RO(f, F, dof, "points - parameters");
  COVPROP_RO(f, F, reduced_chi2, "chi2 / dof");
  COVPROP_RO(f, F, inside_fraction, "fraction of points whose band holds the model");
  COVPROP_RO(f, F, iterations, "Levenberg-Marquardt iterations");
  f.def_property_readonly("avar", [](const F& x) { return Array(x.avar); },
                          "the fitted model at the data's tau");
  DefBrief<F>(f, "AllanFitSummary", [](const F& x) {
    std::ostringstream o;
    o.precision(4);
    o << "allan fit, " << x.terms.size() << " terms, reduced chi2 " << x.reduced_chi2;
    return GenericBrief(o.str().c_str(), x.status, x.message, x.seconds);
  });
  m.def(
      "_allan_fit",
      [](const D& data, int axis, const std::string& kind, int max_iterations, bool scale_by_chi2,
         bool correlated, double interval_z) {
        AllanFitOptions o;
        o.max_iterations = max_iterations;
        o.scale_by_chi2 = scale_by_chi2;
        o.correlated = correlated;
        o.interval_z = interval_z;
        py::gil_scoped_release release;
        return FitAllanModel(data, axis, ParseAllanModelKind(kind), o);
      },
      py::arg("data"), py::arg("axis"), py::arg("kind"), py::arg("max_iterations"),
      py::arg("scale_by_chi2"), py::arg("correlated"), py::arg("interval_z"));
  m.def("_allan_fit_yaml", &FittedAllanModelYaml, py::arg("fit"), py::arg("name"),
        py::arg("unit"));
}

}  // namespace

void BindAnalysis(py::module_& m) {
  BindModel(m);
  BindAnalyze(m);
  BindSteadyStates(m);
  BindSpectrum(m);
  BindMonteCarlo(m);
  BindAllan(m);
}

}  // namespace covprop::python
