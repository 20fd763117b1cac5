#pragma once
/// \file
/// The table of `covprop` commands. Each command is one translation unit (command_<name>.cpp)
/// that registers its arguments on the subcommand it is given and returns the action main()
/// runs once the whole command line has parsed; the computation is a library call and the
/// command only parses and prints (larger commands keep their printing in <name>_output.cpp or
/// <name>_*.cpp beside them). Adding a command: write command_<name>.cpp, declare its Setup
/// function here and add one row to kCommands in main.cpp (cli/CMakeLists.txt globs cli/*.cpp).

#include "common.hpp"

namespace CLI {
class App;
}

namespace covprop::cli {

/// `covprop lyap continuous|discrete A.mtx Q.mtx ...`: dense Lyapunov/Stein equations.
CommandAction SetupLyap(CLI::App* command);
/// `covprop show P.mtx`: readable print of a matrix, with sigmas and correlations.
CommandAction SetupShow(CLI::App* command);
/// `covprop discretize F.mtx Qc.mtx --dt DT --phi PHI.mtx --qd QD.mtx`: Van Loan Phi and Q_d.
CommandAction SetupDiscretize(CLI::App* command);
/// `covprop propagate PHI.mtx QD.mtx P0.mtx --steps N`: P <- Phi P Phi' + Q_d, N times.
CommandAction SetupPropagate(CLI::App* command);
/// `covprop model export|show MODEL.yaml`: a YAML model's matrices, states and sparsity.
CommandAction SetupModel(CLI::App* command);
/// `covprop steady MODEL.yaml`: steady-state covariance of a model (or of its stable part).
CommandAction SetupSteady(CLI::App* command);
/// `covprop psd MODEL.yaml [--output NAME]`: PSD and autocorrelation of a model output.
CommandAction SetupPsd(CLI::App* command);
/// `covprop analyze MODEL.yaml --duration T`: sigma growth over time and the error budget.
CommandAction SetupAnalyze(CLI::App* command);
/// `covprop simulate MODEL.yaml --runs N --duration T`: Monte Carlo check of the covariance.
CommandAction SetupSimulate(CLI::App* command);
/// `covprop riccati continuous|discrete A.mtx C.mtx Q.mtx R.mtx`: steady-state filter covariance.
CommandAction SetupRiccati(CLI::App* command);
/// `covprop allan MODEL.yaml | DATA --rate HZ`: theoretical or empirical Allan variance, fit.
CommandAction SetupAllan(CLI::App* command);

}  // namespace covprop::cli
