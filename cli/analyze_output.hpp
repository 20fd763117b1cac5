#pragma once
/// \file
/// What `covprop analyze` prints and writes from a covprop::CovarianceAnalysisSummary: the
/// sigma and budget CSV files, the tables on standard output, the gnuplot script of the sigma
/// plot and the JSON summary (formats in docs/analysis.md).

#include <string>
#include <utility>
#include <vector>

#include "covprop/analysis/covariance_analysis.hpp"

namespace covprop::cli {

/// `time,<every state>`: the sigma of every state at every record; with updates
/// `time,update,<every state>`, update 0 (none at this time), 1 (predicted) or 2 (updated).
std::string SigmaCsv(const CovarianceAnalysisSummary& s);

/// `time,state,unit,sigma,source,variance,percent`: each navigation state and source at each
/// budget epoch.
std::string BudgetCsv(const CovarianceAnalysisSummary& s);

/// The navigation sigmas at five times and the three largest budget shares at the end.
void PrintAnalysisTables(const std::string& model_name, const CovarianceAnalysisSummary& s);

/// gnuplot script (data included, image on standard output) of the navigation sigmas against
/// time, one panel per three states, log scale; `png` else svg. `outages` [s] are shaded (the
/// measurements' outages when updates were applied).
std::string SigmaPlotScript(const std::string& model_name, const CovarianceAnalysisSummary& s,
                            bool png,
                            const std::vector<std::pair<double, double>>& outages = {});

/// The files a run named (empty when not asked for; plot empty when none was written).
struct AnalyzeFiles {
  std::string csv, budget, plot, trajectory;
  std::string design;  ///< the --design model file
};

/// The JSON summary of a run (`wall_seconds`: the whole command).
std::string AnalyzeJson(const LoadedModel& model, const CovarianceAnalysisSummary& s,
                        const AnalyzeFiles& files, double wall_seconds);

}  // namespace covprop::cli
