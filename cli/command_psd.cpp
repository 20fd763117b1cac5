/// \file
/// `covprop psd MODEL.yaml [--output NAME] [--omega-min W] [--omega-max W] [--points N]
/// [--tau-max T] [--csv FILE] [--plot FILE.png|svg] [--json]`: the power spectral density of a
/// model output (seed eq. 4.61, two-sided, the convention of shaping_filters.hpp)
/// \f[ \Psi(\omega) = h (j\omega I - F)^{-1} G Q_c G^T (j\omega I - F)^{-H} h^T + r \f]
/// and its autocorrelation from the steady state, \f$\psi(\tau) = h e^{F\tau} P_{ss} h^T\f$
/// (tau >= 0; the delta r\,delta(tau) of the output's white noise is not in the column).
/// Discrete models: \f$\Psi(\omega) = h (e^{j\omega} I - \Phi)^{-1} G Q_d G^T (\cdot)^H h^T
/// + r\f$ with omega in rad/sample and \f$\psi(k) = h\Phi^k P_{ss} h^T\f$ at integer lags.
///
/// The computation is one library call, covprop::ModelOutputSpectrum
/// (covprop/analysis/output_spectrum.hpp); this file checks the arguments and prints it.
///
/// CSV columns (header line `omega,psd,tau,autocorrelation`): omega in rad/s (rad/sample for
/// discrete models), the PSD in (output unit)^2 s, the lag tau in s (samples) and psi(tau) in
/// (output unit)^2; the autocorrelation columns are empty when the model has no steady state.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "common.hpp"
#include "covprop/analysis/output_spectrum.hpp"
#include "covprop/models/model_file.hpp"
#include "plot.hpp"

namespace covprop::cli {
namespace {

struct PsdArgs {
  std::string path;
  std::string output;
  double omega_min = 0.0;
  double omega_max = 0.0;
  double tau_max = 0.0;
  int points = 200;
  std::string csv;
  std::string plot;
  bool json = false;
};

// --output names neither an output nor a state: bad input listing the outputs.
void CheckOutputName(const LinearModel& L, const std::string& output) {
  if (output.empty() ||
      std::find(L.output_names.begin(), L.output_names.end(), output) != L.output_names.end() ||
      L.states.Find(output))
    return;
  std::string have;
  for (const std::string& o : L.output_names) have += (have.empty() ? "" : ", ") + o;
  FailBadInput("--output: the model has no output or state named '" + output +
               "' (outputs: " + (have.empty() ? "none" : have) + ")");
}

std::string CsvText(const OutputSpectrumSummary& s) {
  std::ostringstream csv;
  csv.precision(12);
  csv << "omega,psd,tau,autocorrelation\n";
  for (size_t k = 0; k < s.omega.size(); ++k) {
    csv << s.omega[k] << ',' << s.psd[k] << ',';
    if (s.steady_state) csv << s.tau[k] << ',' << s.autocorrelation[k];
    else csv << ',';
    csv << '\n';
  }
  return csv.str();
}

std::string PlotScript(const std::string& terminal, const std::string& title,
                       const OutputSpectrumSummary& s, const std::string& csv) {
  const bool discrete = s.kind == EquationKind::kDiscrete;
  const std::string u =
      s.units.empty() ? "" : " [(" + s.units + ")^2" + (discrete ? "" : " s") + "]";
  std::ostringstream gp;
  gp << GnuplotDatablock("psd", csv) << "set terminal " << terminal
     << "\nset datafile separator ','\nset key off\nset grid\n"
     << "set multiplot layout " << (s.steady_state ? 2 : 1) << ",1 title "
     << GnuplotQuote(title) << "\n"
     << "set logscale xy\nset xlabel "
     << GnuplotQuote(discrete ? "omega [rad/sample]" : "omega [rad/s]") << "\nset ylabel "
     << GnuplotQuote("PSD" + u) << "\n"
     << "plot $psd every ::1 using 1:2 with lines lw 2\n";
  if (s.steady_state)
    gp << "unset logscale\nset xlabel " << GnuplotQuote(discrete ? "lag [samples]" : "tau [s]")
       << "\nset ylabel 'autocorrelation'\nplot $psd every ::1 using 3:4 with lines lw 2\n";
  gp << "unset multiplot\n";
  return gp.str();
}

int RunPsd(const PsdArgs& args) {
  if (args.points < 2 || args.points > 1000000) FailBadInput("--points: must be in [2, 1000000]");
  for (const auto& [value, name] : {std::pair{args.omega_min, "--omega-min"},
                                    {args.omega_max, "--omega-max"}, {args.tau_max, "--tau-max"}})
    if (!std::isfinite(value) || value < 0.0)
      FailBadInput(std::string(name) + ": must be a finite number > 0");
  if (args.omega_min > 0.0 && args.omega_max > 0.0 && !(args.omega_min < args.omega_max))
    FailBadInput("--omega-min must be smaller than --omega-max");
  std::string plot_terminal;
  if (!args.plot.empty()) {
    const std::string ext = std::filesystem::path(args.plot).extension().string();
    if (ext == ".png") plot_terminal = "pngcairo size 900,700";
    else if (ext == ".svg") plot_terminal = "svg size 900,700";
    else FailBadInput("--plot " + args.plot + ": the file name must end in .png or .svg");
    CheckOutputPath(args.plot, "--plot");
  }
  if (!args.csv.empty()) CheckOutputPath(args.csv, "--csv");

  const LoadedModel m = LoadModelFile(args.path);
  CheckOutputName(m.model, args.output);
  OutputSpectrumOptions options;
  options.output = args.output;
  options.omega_min = args.omega_min;
  options.omega_max = args.omega_max;
  options.points = args.points;
  options.tau_max = args.tau_max;
  const OutputSpectrumSummary s =
      CallRejectingBadInput([&] { return ModelOutputSpectrum(m, options); });
  if (s.status != Status::kSuccess) {
    PrintError(s.message);
    return kExitFailure;
  }
  std::vector<std::string> warnings = s.warnings;
  const std::string csv = CsvText(s);
  if (!args.csv.empty()) WriteTextFile(args.csv, csv);
  bool plotted = false;
  if (!args.plot.empty()) {
    const std::string gnuplot = FindOnPath("gnuplot");
    std::string image;
    if (gnuplot.empty()) {
      warnings.push_back("gnuplot is not installed: no plot written (" + args.plot + ")");
    } else if (RunGnuplot(gnuplot, PlotScript(plot_terminal, m.name + ": " + s.output, s, csv),
                          &image)) {
      WriteTextFile(args.plot, image);
      plotted = true;
    } else {
      PrintError("gnuplot failed to write " + args.plot);
      return kExitFailure;
    }
  }
  PrintWarnings(warnings);
  if (args.json) {
    JsonObject json;
    json.Add("command", "psd")
        .Add("model", m.name)
        .Add("kind", s.kind == EquationKind::kDiscrete ? "discrete" : "continuous")
        .Add("n", static_cast<long long>(m.num_states()))
        .Add("output", s.output)
        .Add("units", s.units)
        .Add("points", args.points)
        .Add("omega_min", s.omega_min)
        .Add("omega_max", s.omega_max)
        .Add("white_noise_psd", s.white_noise_psd)
        .Add("steady_state", s.steady_state)
        .Add("variance", s.variance)
        .Add("csv", args.csv)
        .Add("plot", plotted ? args.plot : std::string())
        .Add("warnings", warnings);
    std::cout << json.Str();
  } else if (args.csv.empty()) {
    std::cout << csv;
  }
  return kExitSolved;
}

}  // namespace

CommandAction SetupPsd(CLI::App* command) {
  auto args = std::make_shared<PsdArgs>();
  command->add_option("MODEL.yaml", args->path, "the YAML model file")
      ->required()
      ->check(NonEmptyFileName);
  command->add_option("--output", args->output,
                      "the output (or state) to analyse [the first output, else the first state]");
  command->add_option("--omega-min", args->omega_min, "lowest frequency, rad/s [from F]");
  command->add_option("--omega-max", args->omega_max, "highest frequency, rad/s [from F]");
  command->add_option("--points", args->points, "number of frequencies and lags [200]");
  command->add_option("--tau-max", args->tau_max, "largest autocorrelation lag, s [5 / decay]");
  command->add_option("--csv", args->csv,
                      "write the CSV here (columns omega,psd,tau,autocorrelation) instead of "
                      "standard output")
      ->check(NonEmptyFileName);
  command->add_option("--plot", args->plot, "draw PSD and autocorrelation with gnuplot (.png/.svg)")
      ->check(NonEmptyFileName);
  command->add_flag("--json", args->json, "print a JSON summary instead of the CSV");
  command->footer("Exit status: 0 done (no gnuplot: a warning and no plot), 2 bad input, "
                  "1 failure.");
  return [args]() { return RunPsd(*args); };
}

}  // namespace covprop::cli
