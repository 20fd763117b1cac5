/// \file
/// `covprop simulate MODEL.yaml --runs N --duration T [--dt DT] [--seed S] [--first-run K]
/// [--record-every K] [--no-updates] [--measurement-noise-scale K] [--json] [--csv FILE]
/// [--plot FILE.png]`: a Monte Carlo
/// ensemble of the model against its propagated covariance (covprop/analysis/monte_carlo.hpp,
/// docs/reliability.md); with measurements, the Kalman filter's estimation errors against the
/// aided covariance (docs/analysis.md#monte-carlo-validation-of-the-filter). Prints a short
/// report (or JSON); the CSV has one row per recorded step and state: time, state, propagated
/// and ensemble sigma, chi-square bounds, and the exact sums of this shard (so shards can be
/// merged by adding them).

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <system_error>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "common.hpp"
#include "covprop/core/error.hpp"
#include "covprop/models/model_file.hpp"
#include "covprop/analysis/monte_carlo.hpp"
#include "plot.hpp"

namespace covprop::cli {
namespace {

struct SimulateArgs {
  std::string model_path;
  std::string runs_text, duration_text, dt_text, seed_text = "1", first_run_text = "0";
  std::string record_every_text, noise_scale_text;
  std::string csv, plot;
  bool json = false;
  bool no_updates = false;
};

long long ParseCount(const std::string& text, const std::string& option, long long min) {
  const std::string what = option + ": '" + text + "' is not a whole number >= " +
                           std::to_string(min) + " written in digits";
  if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
    FailBadInput(what);
  long long v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || v < min) FailBadInput(what);
  return v;
}

double ParsePositive(const std::string& text, const std::string& option, bool allow_zero) {
  const std::string what = option + ": '" + text + "' is not a finite number " +
                           (allow_zero ? ">= 0" : "> 0");
  if (text.empty()) FailBadInput(what);
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(v) || v < 0 || (!allow_zero && v == 0))
    FailBadInput(what);
  return v;
}

std::string CsvText(const MonteCarloSummary& r, const LoadedModel& m) {
  std::ostringstream s;
  s << "time,state,sigma_propagated,sigma_ensemble,sigma_lower,sigma_upper,mean,"
       "mean_bound,sum_x_hi,sum_x_lo,sum_xx_hi,sum_xx_lo\n";
  for (size_t k = 0; k < r.records.size(); ++k) {
    const MonteCarloRecord& rec = r.records[k];
    for (Eigen::Index i = 0; i < rec.propagated_variance.size(); ++i) {
      const ExactSum& sx = r.sums.x[k][static_cast<size_t>(i)];
      const ExactSum& sxx = r.sums.xx[k][static_cast<size_t>(i)];
      s << FormatDouble17(rec.time) << ',' << m.model.states.name(i) << ','
        << FormatDouble17(std::sqrt(rec.propagated_variance(i))) << ','
        << FormatDouble17(std::sqrt(rec.ensemble_variance(i))) << ','
        << FormatDouble17(std::sqrt(rec.variance_lower(i))) << ','
        << FormatDouble17(std::sqrt(rec.variance_upper(i))) << ','
        << FormatDouble17(rec.ensemble_mean(i)) << ',' << FormatDouble17(rec.mean_bound(i))
        << ',' << sx.hi << ',' << sx.lo << ',' << sxx.hi << ',' << sxx.lo << '\n';
    }
  }
  return s.str();
}

// Plot of ensemble sigma (points) against propagated sigma (lines) with gnuplot, when present.
void Plot(const std::string& path, const std::string& csv_text, const LoadedModel& m) {
  const std::string gnuplot = FindOnPath("gnuplot");
  if (gnuplot.empty()) {
    PrintWarning("gnuplot is not installed: no plot written");
    return;
  }
  std::string script = GnuplotDatablock("mc", csv_text) +
                       "set terminal pngcairo size 900,600 noenhanced\n"
                       "set datafile separator ','\nset xlabel 'time [s]'\n"
                       "set ylabel 'sigma'\nset key outside\nplot ";
  const Eigen::Index n = std::min<Eigen::Index>(m.num_states(), 8);
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::string name = m.model.states.name(i);
    const std::string sel = "(strcol(2) eq " + GnuplotQuote(name) + " ? $";
    if (i) script += ", ";
    script += "$mc using 1:" + sel + "3 : 1/0) with lines lc " + std::to_string(i + 1) +
              " title " + GnuplotQuote(name + " propagated") + ", $mc using 1:" + sel +
              "4 : 1/0) with points lc " + std::to_string(i + 1) + " pt 7 ps 0.5 title " +
              GnuplotQuote(name + " ensemble");
  }
  std::string image;
  if (!RunGnuplot(gnuplot, script + "\n", &image)) {
    PrintWarning("gnuplot failed: no plot written");
    return;
  }
  WriteTextFile(path, image);
}

int RunSimulate(const SimulateArgs& a) {
  MonteCarloOptions o;
  o.runs = ParseCount(a.runs_text, "--runs", 1);
  o.duration = ParsePositive(a.duration_text, "--duration", true);
  o.first_run = ParseCount(a.first_run_text, "--first-run", 0);
  {
    const long long seed = ParseCount(a.seed_text, "--seed", 0);
    o.seed = static_cast<std::uint64_t>(seed);
  }
  if (!a.noise_scale_text.empty())
    o.measurement_noise_scale =
        ParsePositive(a.noise_scale_text, "--measurement-noise-scale", false);
  if (!a.csv.empty()) CheckOutputPath(a.csv, "--csv");
  if (!a.plot.empty()) CheckOutputPath(a.plot, "--plot");
  const LoadedModel m = [&] {
    try {
      return LoadModelFile(a.model_path);
    } catch (const InputError& e) {
      FailBadInput(e.what());
    }
  }();
  if (m.discrete) FailBadInput(a.model_path + ": simulate needs a continuous-time model");
  if (!a.dt_text.empty()) {
    o.dt = ParsePositive(a.dt_text, "--dt", false);
  } else if (m.default_dt) {
    o.dt = *m.default_dt;
  } else {
    FailBadInput(a.model_path + ": the model has no 'dt': give --dt");
  }
  const long long steps = std::llround(o.duration / o.dt);
  o.record_every = a.record_every_text.empty()
                       ? std::max<long long>(1, steps / 200)
                       : ParseCount(a.record_every_text, "--record-every", 1);

  // With measurements: a Kalman filter on each truth path, its estimation error against the
  // aided covariance (docs/analysis.md#monte-carlo-validation-of-the-filter).
  const bool filter = !m.measurements.empty() && !a.no_updates;
  const MonteCarloSummary r = CallRejectingBadInput([&] {
    return filter ? SimulateFilter(m.model, m.P0, m.measurements, o) : Simulate(m.model, m.P0, o);
  });
  for (const std::string& w : r.warnings) PrintWarning(w);
  if (r.status == Status::kCancelled) ThrowIfInterrupted();
  if (r.status != Status::kSuccess) {
    PrintError("simulation failed: " + r.message);
    return kExitFailure;
  }
  const std::string csv_text = CsvText(r, m);
  ThrowIfInterrupted();
  if (!a.csv.empty()) WriteTextFile(a.csv, csv_text);
  if (!a.plot.empty()) Plot(a.plot, csv_text, m);

  const double expected = 1 - r.confidence;
  if (a.json) {
    JsonObject j;
    j.Add("command", "simulate")
        .Add("model", m.name)
        .Add("n", static_cast<int>(m.num_states()))
        .Add("runs", r.runs)
        .Add("first_run", o.first_run)
        .Add("seed", static_cast<long long>(o.seed))
        .Add("dt", o.dt)
        .Add("duration", o.duration)
        .Add("filter", filter)
        .Add("records", static_cast<long long>(r.records.size()))
        .Add("confidence", r.confidence)
        .Add("variances_checked", r.variances_checked)
        .Add("variances_outside", r.variances_outside)
        .Add("means_outside", r.means_outside)
        .Add("nees_checked", r.nees_checked)
        .Add("nees_outside", r.nees_outside)
        .Add("nees_fraction_outside", r.nees_fraction_outside)
        .Add("nees_family_outside", r.nees_family_outside)
        .Add("consistent", r.consistent)
        .Add("final_nees", r.records.back().nees)
        .Add("final_nees_lower", r.records.back().nees_lower)
        .Add("final_nees_upper", r.records.back().nees_upper)
        .Add("seconds", r.seconds)
        .Add("warnings", r.warnings);
    // Per record: the NEES and its bounds (per-record level and family-wise).
    std::string nees = "[";
    for (size_t k = 0; k < r.records.size(); ++k) {
      const MonteCarloRecord& rec = r.records[k];
      nees += std::string(k ? ", " : "") + "{\"time\": " + FormatDouble17(rec.time) +
              ", \"rank\": " + std::to_string(rec.rank) +
              ", \"nees\": " + FormatDouble17(rec.nees) +
              ", \"lower\": " + FormatDouble17(rec.nees_lower) +
              ", \"upper\": " + FormatDouble17(rec.nees_upper) +
              ", \"family_lower\": " + FormatDouble17(rec.nees_family_lower) +
              ", \"family_upper\": " + FormatDouble17(rec.nees_family_upper) + "}";
    }
    j.AddRaw("nees_records", nees + "]");
    std::cout << j.Str() << std::flush;
  } else {
    std::printf("%lld runs of %s (%lld states), %zu recorded steps, seed %llu%s\n", r.runs,
                m.name.c_str(), static_cast<long long>(m.num_states()), r.records.size(),
                static_cast<unsigned long long>(o.seed),
                filter ? "; Kalman filter estimation errors against the aided covariance" : "");
    std::printf("ensemble variances outside their %.3g%% chi-square bounds: %lld of %lld "
                "(about %.3g expected)\n",
                100 * r.confidence, r.variances_outside, r.variances_checked,
                expected * static_cast<double>(r.variances_checked));
    std::printf("ensemble NEES outside its bounds: %lld of %lld; final NEES %.4g in [%.4g, %.4g]\n",
                r.nees_outside, r.nees_checked, r.records.back().nees,
                r.records.back().nees_lower, r.records.back().nees_upper);
    std::printf("global check (every record's NEES inside its family-wise bounds, level %.3g%% "
                "over all %lld records): %s (%lld outside)\n",
                100 * r.confidence, r.nees_checked,
                r.consistent ? "consistent" : "NOT consistent", r.nees_family_outside);
  }
  return kExitSolved;
}

}  // namespace

CommandAction SetupSimulate(CLI::App* cmd) {
  auto args = std::make_shared<SimulateArgs>();
  cmd->add_option("MODEL.yaml", args->model_path, "the YAML model file")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("--runs", args->runs_text, "number of runs N in this shard (>= 1)")->required();
  cmd->add_option("--duration", args->duration_text, "simulated time T [s] (>= 0)")->required();
  cmd->add_option("--dt", args->dt_text, "sampling step [s] (default: the model's dt)");
  cmd->add_option("--seed", args->seed_text, "ensemble seed, a whole number (default 1)");
  cmd->add_option("--first-run", args->first_run_text,
                  "index of this shard's first run (default 0): shards merge exactly");
  cmd->add_option("--record-every", args->record_every_text,
                  "statistics every K-th step (default: about 200 records)");
  cmd->add_option("--csv", args->csv, "write per-step, per-state statistics and sums (CSV)")
      ->check(NonEmptyFileName);
  cmd->add_option("--plot", args->plot, "plot ensemble against propagated sigma (PNG, gnuplot)")
      ->check(NonEmptyFileName);
  cmd->add_flag("--json", args->json, "print a JSON summary on standard output");
  cmd->add_option("--measurement-noise-scale", args->noise_scale_text,
                  "simulate measurement noise of covariance K R while the filter uses R "
                  "(default 1; a mismodelled filter, to see the check fail)");
  cmd->add_flag("--no-updates", args->no_updates,
                "ignore the model's measurements (the unaided paths, without a filter)");
  cmd->footer("Exit status: 0 done, 1 failure (diverged), 2 bad input, 130 interrupted.");
  return [args]() { return RunSimulate(*args); };
}

}  // namespace covprop::cli
