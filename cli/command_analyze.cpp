/// \file
/// `covprop analyze MODEL.yaml --duration T [--dt DT] [--trajectory FILE] [--csv FILE]
/// [--plot FILE.png|svg] [--budget FILE.csv] [--no-updates] [--json]`: covariance analysis of
/// a model file — the sigma of every state over time (with the file's measurements applied
/// unless --no-updates), the error budget of the navigation states, and a plot of the
/// navigation sigmas (docs/analysis.md). The analysis is one library call,
/// covprop::AnalyzeCovariance (covprop/analysis/covariance_analysis.hpp); this file checks the
/// arguments and hands the summary to analyze_output.hpp.

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "analyze_output.hpp"
#include "commands.hpp"
#include "common.hpp"
#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/models/model_file.hpp"
#include "covprop/models/trajectory.hpp"
#include "plot.hpp"

namespace covprop::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct AnalyzeArgs {
  std::string model_path;
  std::string duration_text;
  std::string dt_text;
  std::string record_text;
  std::string trajectory_path;
  std::string csv_path;
  std::string plot_path;
  std::string budget_path;
  std::string design_path;
  bool json = false;
  bool no_progress = false;
  bool no_updates = false;
  std::vector<std::string> consider;
};

// Whole number of `step`s in `span` (to 1e-9 relative), else bad input naming both options.
long long WholeSteps(double span, double step, const std::string& what) {
  const double ratio = span / step;
  const double r = std::round(ratio);
  if (!(r >= 1) || std::abs(ratio - r) > 1e-9 * std::max(1.0, r) || r > 4e12)
    FailBadInput(what);
  return static_cast<long long>(r);
}

std::string Fmt(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

class ProgressBar {
 public:
  explicit ProgressBar(bool enabled) : enabled_(enabled) {}
  void Show(double fraction) {
    if (!enabled_) return;
    const int percent = static_cast<int>(fraction * 100);
    if (percent == last_) return;
    last_ = percent;
    const int width = 40, filled = percent * width / 100;
    std::fprintf(stderr, "\r[%s%s] %3d%%", std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), percent);
    std::fflush(stderr);
  }
  void Done() {
    if (enabled_ && last_ >= 0) std::fprintf(stderr, "\r%*s\r", 48, "");
  }

 private:
  bool enabled_;
  int last_ = -1;
};

// The options from the command line and the model file's defaults, checked with messages
// that name the command-line options.
CovarianceAnalysisOptions Options(const AnalyzeArgs& args, const LoadedModel& loaded) {
  CovarianceAnalysisOptions o;
  if (!args.duration_text.empty())
    o.duration = ParsePositiveSeconds(args.duration_text, "--duration");
  else if (loaded.default_duration) o.duration = *loaded.default_duration;
  else FailBadInput("--duration is required (the model file gives no duration:)");
  if (!args.dt_text.empty()) o.dt = ParsePositiveSeconds(args.dt_text, "--dt");
  else if (loaded.default_dt) o.dt = *loaded.default_dt;
  else FailBadInput("--dt is required (the model file gives no dt:)");
  if (loaded.discrete && loaded.default_dt && std::abs(o.dt - *loaded.default_dt) > 1e-12 * o.dt)
    FailBadInput("--dt " + Fmt(o.dt) + " differs from the step of the discrete model (dt: " +
                 Fmt(*loaded.default_dt) + ")");
  WholeSteps(o.duration, o.dt, "--duration " + Fmt(o.duration) +
                                   " must be a whole number (>= 1) of --dt " + Fmt(o.dt) +
                                   " steps");
  if (!args.record_text.empty()) {
    o.record_interval = ParsePositiveSeconds(args.record_text, "--record-every");
    WholeSteps(o.record_interval, o.dt, "--record-every " + Fmt(o.record_interval) +
                                            " must be a whole number (>= 1) of --dt steps");
  }
  o.apply_updates = !args.no_updates;
  o.consider_states = args.consider;
  if (!args.design_path.empty()) {
    if (!args.trajectory_path.empty()) FailBadInput("--design: not supported with --trajectory");
    o.design = LoadModelFile(args.design_path);
  }
  if (!args.trajectory_path.empty()) {
    if (loaded.discrete) FailBadInput("--trajectory needs a continuous-time model");
    o.trajectory = ReadTrajectoryFile(args.trajectory_path);
  }
  return o;
}

// --plot: "" when written, else the note printed (no gnuplot).
std::string Plot(const AnalyzeArgs& args, const LoadedModel& loaded,
                 const CovarianceAnalysisSummary& s, bool png) {
  const std::string gnuplot = FindOnPath("gnuplot");
  if (gnuplot.empty()) {
    const std::string note =
        "gnuplot is not installed: no plot written (apt-get install gnuplot-nox)";
    std::fprintf(stderr, "covprop: note: %s\n", note.c_str());
    return note;
  }
  std::string image;
  std::vector<std::pair<double, double>> outages;
  if (!s.updates.empty())
    for (const MeasurementSpec& m : loaded.measurements)
      outages.insert(outages.end(), m.schedule.outages.begin(), m.schedule.outages.end());
  if (!RunGnuplot(gnuplot, SigmaPlotScript(loaded.name, s, png, outages), &image))
    throw CliError(kExitFailure, "gnuplot failed to write " + args.plot_path);
  WriteTextFile(args.plot_path, image);
  if (!args.json) std::printf("\nplot: %s\n", args.plot_path.c_str());
  return "";
}

int RunAnalyze(const AnalyzeArgs& args) {
  const auto wall_start = Clock::now();
  for (const auto& [path, name] : {std::pair{args.csv_path, "--csv"},
                                   std::pair{args.budget_path, "--budget"},
                                   std::pair{args.plot_path, "--plot"}})
    if (!path.empty()) CheckOutputPath(path, name);
  bool png = false;
  if (!args.plot_path.empty()) {
    const std::string ext = std::filesystem::path(args.plot_path).extension().string();
    if (ext == ".png") png = true;
    else if (ext != ".svg")
      FailBadInput("--plot: '" + args.plot_path + "' must end in .png or .svg");
  }

  const LoadedModel loaded = LoadModelFile(args.model_path);  // InputError -> exit 2
  if (loaded.num_states() == 0) FailBadInput(args.model_path + ": the model has no states");
  CovarianceAnalysisOptions options = Options(args, loaded);
  ProgressBar progress(!args.no_progress && ::isatty(STDERR_FILENO));
  options.progress = [&progress](double fraction) { progress.Show(fraction); };
  const CovarianceAnalysisSummary s =
      CallRejectingBadInput([&] { return AnalyzeCovariance(loaded, options); });
  progress.Done();
  if (s.status == Status::kCancelled) ThrowIfInterrupted();
  if (s.status != Status::kSuccess) throw CliError(kExitFailure, s.message);
  ThrowIfInterrupted();
  PrintWarnings(s.warnings);

  if (!args.csv_path.empty()) WriteTextFile(args.csv_path, SigmaCsv(s));
  if (!args.budget_path.empty() && !s.budget_records.empty())
    WriteTextFile(args.budget_path, BudgetCsv(s));
  if (!args.json) PrintAnalysisTables(loaded.name, s);
  std::string plot_note;
  if (!args.plot_path.empty()) plot_note = Plot(args, loaded, s, png);
  if (!args.json) {
    if (!args.csv_path.empty()) std::printf("sigmas: %s\n", args.csv_path.c_str());
    if (!args.budget_path.empty()) std::printf("budget: %s\n", args.budget_path.c_str());
  }
  if (args.json) {
    const AnalyzeFiles files{args.csv_path, args.budget_path,
                             plot_note.empty() ? args.plot_path : std::string(),
                             args.trajectory_path, args.design_path};
    const double wall = std::chrono::duration<double>(Clock::now() - wall_start).count();
    std::cout << AnalyzeJson(loaded, s, files, wall) << std::flush;
  }
  return kExitSolved;
}

}  // namespace

CommandAction SetupAnalyze(CLI::App* cmd) {
  auto args = std::make_shared<AnalyzeArgs>();
  cmd->add_option("MODEL.yaml", args->model_path, "the model file (docs/model-files.md)")
      ->required()
      ->check(NonEmptyFileName);
  cmd->add_option("--duration", args->duration_text,
                  "analysis horizon in seconds (default: the model's duration:)");
  cmd->add_option("--dt", args->dt_text,
                  "propagation step in seconds (default: the model's dt:); the duration must be "
                  "a whole number of steps");
  cmd->add_option("--record-every", args->record_text,
                  "record the sigmas every this many seconds (a whole number of steps; default: "
                  "about 1000 records)");
  cmd->add_option("--trajectory", args->trajectory_path,
                  "CSV trajectory (docs/analysis.md): F(t) of the ins block piecewise constant "
                  "per trajectory row")
      ->check(NonEmptyFileName);
  cmd->add_option("--csv", args->csv_path, "write time and the sigma of every state (CSV)")
      ->check(NonEmptyFileName);
  cmd->add_option("--budget", args->budget_path,
                  "write the error budget of the navigation states (CSV)")
      ->check(NonEmptyFileName);
  cmd->add_option("--plot", args->plot_path,
                  "plot the navigation sigmas (FILE.png or FILE.svg, with gnuplot)")
      ->check(NonEmptyFileName);
  cmd->add_option("--design", args->design_path,
                  "the filter's (design) model: its gains on this (truth) model; prints the "
                  "true and the filter-believed sigma of the design's states")
      ->check(NonEmptyFileName);
  cmd->add_flag("--no-updates", args->no_updates,
                "ignore the model file's measurements (the unaided analysis)");
  cmd->add_option("--consider", args->consider,
                  "consider states (Schmidt-Kalman): state or block names, comma-separated, "
                  "carried but not estimated by the updates")
      ->delimiter(',');
  cmd->add_flag("--json", args->json, "print a JSON summary on standard output");
  cmd->add_flag("--no-progress", args->no_progress, "no progress bar on a terminal");
  cmd->footer("Exit status: 0 done (warnings on stderr), 1 failure (overflow, an update "
              "that failed), 2 bad input, "
              "130 interrupted (nothing written).");
  return [args]() { return RunAnalyze(*args); };
}

}  // namespace covprop::cli
