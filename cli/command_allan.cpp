/// \file
/// `covprop allan MODEL.yaml --output NAME` (theoretical Allan variance of a model output) and
/// `covprop allan DATA --rate HZ [--fit KIND] [--model-out block.yaml]` (overlapping Allan
/// variance of recorded data, optionally fitted). CSV `tau,avar,adev` (s, unit^2, unit); the
/// data form adds `avar_lower,avar_upper` and, fitting, `fit_avar,fit_adev`
/// (docs/conventions.md#allan-variance, docs/allan.md). The math lives in the library.

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "common.hpp"
#include "covprop/analysis/allan_data.hpp"
#include "covprop/analysis/allan_fit.hpp"
#include "covprop/analysis/allan_theory.hpp"
#include "covprop/models/model_file.hpp"

namespace covprop::cli {
namespace {

struct AllanArgs {
  std::string input, output, csv, plot, fit, model_out, kind = "rate", unit = "rad/s";
  std::vector<std::string> columns;
  double rate = 0.0, tau_min = 0.0, tau_max = 0.0, confidence = 0.683;
  int points = 0, raw_columns = 0;
  bool json = false;
};

bool EndsWith(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

void WriteAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    if (!f.flush()) throw CliError(kExitFailure, path + ": cannot write");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw CliError(kExitFailure, path + ": cannot write (" + ec.message() + ")");
}

// gnuplot log-log plot of `data` (CSV text): columns 1:3 the curve, 4:5 the band (avar) when
// `band`, 7 the fit when `fit`. Returns "" or a warning.
std::string Plot(const std::string& file, const std::string& csv, const std::string& title,
                 bool band, bool fit) {
  namespace fs = std::filesystem;
  const std::string ext = fs::path(file).extension().string();
  if (ext != ".png" && ext != ".svg") FailBadInput("--plot " + file + ": must end in .png or .svg");
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0)
    return "gnuplot is not installed: no plot written (" + file + ")";
  const std::string base = (fs::temp_directory_path() / ("covprop_allan_" + std::to_string(::getpid()))).string();
  std::ofstream(base + ".csv") << csv;
  std::ofstream gp(base + ".gp");
  gp << "set terminal " << (ext == ".png" ? "pngcairo" : "svg") << " size 900,650\nset output '"
     << file << "'\nset datafile separator ','\nset logscale xy\nset grid\nset key bottom left\n"
     << "set title '" << title << "'\nset xlabel 'tau [s]'\nset ylabel 'Allan deviation'\nplot ";
  const std::string d = "'" + base + ".csv' every ::1 using 1:";
  if (band) gp << d << "(sqrt($4)):(sqrt($5)) with filledcurves fs transparent solid 0.3 title 'band', ";
  gp << d << "3 with " << (band ? "points pt 7 title 'data'" : "lines lw 2 title 'theory'");
  if (fit) gp << ", " << d << "7 with lines lw 2 title 'fit'";
  gp << "\n";
  gp.close();
  const int rc = std::system(("gnuplot '" + base + ".gp' 2>/dev/null").c_str());
  std::error_code ec;
  fs::remove(base + ".csv", ec);
  fs::remove(base + ".gp", ec);
  if (rc != 0) throw CliError(kExitFailure, "gnuplot failed to write " + file);
  return "";
}

int RunTheory(const AllanArgs& a) {
  const LoadedModel m = LoadModelFile(a.input);
  std::string output = a.output;
  if (output.empty()) {
    if (m.model.num_outputs() == 0) FailBadInput(a.input + ": the model has no outputs: give --output");
    output = m.model.output_names[0];
  }
  const std::vector<double> tau = CallRejectingBadInput([&] {
    return LogTauGrid(a.tau_min > 0 ? a.tau_min : 0.01, a.tau_max > 0 ? a.tau_max : 1e4,
                      a.points > 0 ? a.points : 50);
  });
  const AllanTheorySummary s =
      CallRejectingBadInput([&] { return TheoreticalAllanVariance(m.model, m.P0, output, tau); });
  ThrowIfInterrupted();
  std::ostringstream csv;
  csv.precision(12);
  csv << "tau,avar,adev\n";
  for (size_t i = 0; i < tau.size(); ++i)
    csv << tau[i] << ',' << s.avar[i] << ',' << std::sqrt(s.avar[i]) << '\n';
  if (!a.csv.empty()) WriteAtomically(a.csv, csv.str());
  std::vector<std::string> warnings = s.warnings;
  if (s.status != Status::kSuccess) warnings.push_back(s.message);
  if (!a.plot.empty()) {
    const std::string w = Plot(a.plot, csv.str(), m.name + ": " + output, false, false);
    if (!w.empty()) warnings.push_back(w);
  }
  for (const std::string& w : warnings) PrintWarning(w);
  if (a.json) {
    JsonObject j;
    j.Add("command", "allan").Add("mode", "theory").Add("model", m.name).Add("output", output)
        .Add("status", ToString(s.status)).Add("message", s.message).Add("method", s.method)
        .Add("points", static_cast<int>(tau.size())).Add("seconds", s.seconds)
        .Add("csv", a.csv).Add("warnings", warnings);
    std::cout << j.Str();
  } else if (a.csv.empty()) {
    std::cout << csv.str();
  }
  return s.status == Status::kSuccess ? kExitSolved : kExitFailure;
}

int RunData(const AllanArgs& a) {
  if (!(a.rate > 0.0 && std::isfinite(a.rate))) FailBadInput("--rate: the sample rate (Hz) is required for data, finite > 0");
  AllanDataOptions o;
  o.rate = a.rate;
  o.confidence = a.confidence;
  if (!FromString(a.kind, &o.kind)) FailBadInput("--kind: 'rate' or 'increment'");
  if (a.points > 0 || a.tau_min > 0 || a.tau_max > 0)
    o.tau = CallRejectingBadInput([&] {
      return LogTauGrid(a.tau_min > 0 ? a.tau_min : 1.0 / a.rate, a.tau_max > 0 ? a.tau_max : 1e6,
                        a.points > 0 ? a.points : 50);
    });
  const bool tty = ::isatty(2);
  o.progress = [tty](double f) {
    static int last = -1;
    const int pct = static_cast<int>(100 * f);
    if (tty && pct != last) std::fprintf(stderr, "\rallan: %3d%%%s", pct, pct == 100 ? "\n" : "");
    last = pct;
  };
  std::unique_ptr<AllanDataSource> src = CallRejectingBadInput([&] {
    return a.raw_columns > 0 ? OpenAllanRawFloat32(a.input, a.raw_columns, a.columns)
                             : OpenAllanCsv(a.input, a.columns);
  });
  const AllanDataSummary d = CallRejectingBadInput([&] { return OverlappingAllanVariance(*src, o); });
  ThrowIfInterrupted();
  const size_t na = d.avar.size();
  std::vector<AllanFitSummary> fits;
  if (!a.fit.empty()) {
    const auto kinds = CallRejectingBadInput([&] { return ParseAllanModelKind(a.fit); });
    for (size_t ax = 0; ax < na; ++ax)
      fits.push_back(CallRejectingBadInput([&] { return FitAllanModel(d, static_cast<int>(ax), kinds); }));
    if (!a.model_out.empty()) {
      if (na != 1) FailBadInput("--model-out: select one axis with --columns");
      WriteAtomically(a.model_out, FittedAllanModelYaml(fits[0], "fitted_" + d.axis_names[0], a.unit));
    }
  } else if (!a.model_out.empty()) {
    FailBadInput("--model-out needs --fit");
  }
  std::ostringstream csv;
  csv.precision(12);
  csv << "tau";
  for (size_t ax = 0; ax < na; ++ax) {
    const std::string s = na == 1 ? "" : "_" + d.axis_names[ax];
    csv << ",avar" << s << ",adev" << s << ",avar_lower" << s << ",avar_upper" << s << ",edf" << s;
    if (!fits.empty()) csv << ",fit_avar" << s << ",fit_adev" << s;
  }
  csv << '\n';
  for (size_t i = 0; i < d.tau.size(); ++i) {
    csv << d.tau[i];
    for (size_t ax = 0; ax < na; ++ax) {
      csv << ',' << d.avar[ax][i] << ',' << std::sqrt(d.avar[ax][i]) << ',' << d.lower[ax][i] << ','
          << d.upper[ax][i] << ',' << d.edf[ax][i];
      if (!fits.empty()) csv << ',' << fits[ax].avar[i] << ',' << std::sqrt(fits[ax].avar[i]);
    }
    csv << '\n';
  }
  if (!a.csv.empty()) WriteAtomically(a.csv, csv.str());
  std::vector<std::string> warnings = d.warnings;
  for (const AllanFitSummary& f : fits) {
    warnings.insert(warnings.end(), f.warnings.begin(), f.warnings.end());
    if (f.status != Status::kSuccess) warnings.push_back("fit: " + f.message);
  }
  if (!a.plot.empty()) {
    const std::string w = Plot(a.plot, csv.str(), a.input + ": " + d.axis_names[0], true, !fits.empty());
    if (!w.empty()) warnings.push_back(w);
  }
  for (const std::string& w : warnings) PrintWarning(w);
  if (a.json) {
    JsonObject j;
    j.Add("command", "allan").Add("mode", "data").Add("samples", d.samples)
        .Add("axes", d.axis_names).Add("points", static_cast<int>(d.tau.size()))
        .Add("seconds", d.seconds).Add("csv", a.csv);
    if (!fits.empty()) j.Add("reduced_chi2", fits[0].reduced_chi2).Add("inside_fraction", fits[0].inside_fraction);
    j.Add("warnings", warnings);
    std::cout << j.Str();
  } else if (a.csv.empty()) {
    std::cout << csv.str();
  }
  return kExitSolved;
}

}  // namespace

CommandAction SetupAllan(CLI::App* command) {
  auto a = std::make_shared<AllanArgs>();
  command->add_option("INPUT", a->input, "MODEL.yaml (theory) or a data file (CSV, or raw float32 with --raw-columns)")
      ->required()->check(NonEmptyFileName);
  command->add_option("--output", a->output, "model output (or state) [the first output]");
  command->add_option("--rate", a->rate, "data: sample rate, Hz (required for data)");
  command->add_option("--columns", a->columns, "data: axis columns (0-based indices or header names) [all but the first]")->delimiter(',');
  command->add_option("--raw-columns", a->raw_columns, "data: raw little-endian float32 file with this many columns per row");
  command->add_option("--kind", a->kind, "data: 'rate' samples or 'increment' samples [rate]");
  command->add_option("--fit", a->fit, "data: fit a model: gyro, accel, gyro+quant or terms white,gm,gm2,rrw,quant,ramp");
  command->add_option("--model-out", a->model_out, "data: write the fitted model (model-file format)")->check(NonEmptyFileName);
  command->add_option("--unit", a->unit, "data: unit of the samples' rate, for --model-out [rad/s]");
  command->add_option("--tau-min", a->tau_min, "smallest tau, s [theory 0.01; data 1/rate]");
  command->add_option("--tau-max", a->tau_max, "largest tau, s [theory 1e4; data N/4 samples]");
  command->add_option("--points", a->points, "log-spaced taus [theory 50; data: octaves]");
  command->add_option("--confidence", a->confidence, "data: level of the bounds [0.683]");
  command->add_option("--csv", a->csv, "write the CSV here instead of standard output")->check(NonEmptyFileName);
  command->add_option("--plot", a->plot, "draw the Allan deviation with gnuplot (.png/.svg)")->check(NonEmptyFileName);
  command->add_flag("--json", a->json, "print a JSON summary instead of the CSV");
  command->footer("Exit status: 0 done, 2 bad input, 1 failure (theory: an Allan variance that grows with time).");
  return [a]() {
    if (!a->csv.empty()) CheckOutputPath(a->csv, "--csv");
    if (!a->plot.empty()) CheckOutputPath(a->plot, "--plot");
    const bool model = EndsWith(a->input, ".yaml") || EndsWith(a->input, ".yml");
    return model ? RunTheory(*a) : RunData(*a);
  };
}

}  // namespace covprop::cli
