#include "analyze_output.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "common.hpp"
#include "plot.hpp"

namespace covprop::cli {
namespace {

using Index = Eigen::Index;

std::string Fmt(double x, const char* format = "%.6g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, x);
  return buf;
}

}  // namespace

std::string SigmaCsv(const CovarianceAnalysisSummary& s) {
  // With updates, column `update`: 0 no update at this time, 1 predicted, 2 updated.
  const bool aided = !s.updates.empty();
  std::ostringstream out;
  out << (aided ? "time,update" : "time");
  // With a design: the true sigmas, then the filter-believed ones as believed:<name>.
  const bool design = !s.believed_records.empty();
  for (const std::string& name : s.state_names) out << "," << name;
  if (design)
    for (const std::string& name : s.state_names) out << ",believed:" << name;
  out << "\n";
  for (size_t k = 0; k < s.records.size(); ++k) {
    const CovarianceRecord& r = s.records[k];
    out << FormatDouble17(r.time);
    if (aided)
      out << (r.kind == CovarianceRecordKind::kPredicted ? ",1"
              : r.kind == CovarianceRecordKind::kUpdated ? ",2"
                                                         : ",0");
    for (Index i = 0; i < r.sigma.size(); ++i) out << "," << Fmt(r.sigma(i), "%.10g");
    if (design)
      for (Index i = 0; i < r.sigma.size(); ++i)
        out << "," << Fmt(s.believed_records[k].sigma(i), "%.10g");
    out << "\n";
  }
  return out.str();
}

std::string BudgetCsv(const CovarianceAnalysisSummary& s) {
  std::ostringstream out;
  out << "time,state,unit,sigma,source,variance,percent\n";
  for (const ErrorBudgetRecord& br : s.budget_records) {
    for (Index i : s.navigation_states) {
      const size_t k = static_cast<size_t>(i);
      const double total = br.variances.row(i).sum();
      for (size_t src = 0; src < s.budget_sources.size(); ++src) {
        const double v = br.variances(i, static_cast<Index>(src));
        out << FormatDouble17(br.time) << "," << s.state_names[k] << "," << s.state_units[k]
            << "," << Fmt(std::sqrt(std::max(total, 0.0)), "%.10g") << ","
            << s.budget_sources[src].name << "," << Fmt(v, "%.10g") << ","
            << Fmt(total > 0 ? 100 * v / total : 0.0, "%.4f") << "\n";
      }
    }
  }
  return out.str();
}

void PrintAnalysisTables(const std::string& model_name, const CovarianceAnalysisSummary& s) {
  const auto& records = s.records;
  std::vector<size_t> rows;
  for (int q = 0; q <= 4; ++q)
    rows.push_back(static_cast<size_t>(std::llround((records.size() - 1) * q / 4.0)));
  std::printf("%s: %lld steps of %g s (%g s), %zu states\n", model_name.c_str(), s.steps, s.dt,
              s.duration, s.state_names.size());
  for (const MeasurementUpdateCount& u : s.updates)
    std::printf("measurement %s: %lld updates, %lld skipped in outages\n", u.name.c_str(),
                u.updates, u.skipped);
  std::printf("%-24s %-6s", "sigma", "unit");
  for (size_t r : rows) std::printf(" %12s", ("t=" + Fmt(records[r].time)).c_str());
  std::printf("\n");
  for (Index i : s.navigation_states) {
    const size_t k = static_cast<size_t>(i);
    std::printf("%-24s %-6s", s.state_names[k].c_str(), s.state_units[k].c_str());
    for (size_t r : rows) std::printf(" %12.5g", records[r].sigma(i));
    std::printf("\n");
  }
  if (!s.believed_records.empty()) {
    std::printf("%-24s %-6s", "believed by the design", "unit");
    for (size_t r : rows) std::printf(" %12s", ("t=" + Fmt(records[r].time)).c_str());
    std::printf("\n");
    for (Index i : s.navigation_states) {
      const size_t k = static_cast<size_t>(i);
      std::printf("%-24s %-6s", s.state_names[k].c_str(), s.state_units[k].c_str());
      for (size_t r : rows) std::printf(" %12.5g", s.believed_records[r].sigma(i));
      std::printf("\n");
    }
  }
  if (s.budget_records.empty()) return;
  const ErrorBudgetRecord& last = s.budget_records.back();
  std::printf("\nerror budget at t = %g s (share of variance)\n", last.time);
  for (Index i : s.navigation_states) {
    const double total = last.variances.row(i).sum();
    std::vector<std::pair<double, size_t>> parts;
    for (Index src = 0; src < last.variances.cols(); ++src)
      parts.push_back({last.variances(i, src), static_cast<size_t>(src)});
    std::sort(parts.begin(), parts.end(), [](auto& a, auto& b) { return a.first > b.first; });
    std::printf("%-24s", s.state_names[static_cast<size_t>(i)].c_str());
    for (size_t p = 0; p < std::min<size_t>(3, parts.size()); ++p)
      if (total > 0)
        std::printf("  %s %.1f%%", s.budget_sources[parts[p].second].name.c_str(),
                    100 * parts[p].first / total);
    std::printf("\n");
  }
}

std::string SigmaPlotScript(const std::string& model_name, const CovarianceAnalysisSummary& s,
                            bool png, const std::vector<std::pair<double, double>>& outages) {
  const std::vector<Index>& nav = s.navigation_states;
  std::string data;
  for (const CovarianceRecord& r : s.records) {
    data += Fmt(r.time / 60.0, "%.10g");
    for (Index i : nav) {
      data += ' ';
      data += Fmt(std::max(r.sigma(i), 1e-300), "%.8g");
    }
    data += "\n";
  }
  const size_t panels = (nav.size() + 2) / 3;
  std::ostringstream gp;
  gp << GnuplotDatablock("sigma", data)
     << "set terminal " << (png ? "pngcairo size 1000," : "svg size 1000,") << 300 * panels
     << "\n"
     << "set multiplot layout " << panels << ",1 title "
     << GnuplotQuote(model_name + ": navigation error sigma") << "\n"
     << "set logscale y\nset grid\nset key left top\nset xlabel 'time [min]'\n";
  for (const auto& [t0, t1] : outages)  // grey bands behind the curves
    if (t1 >= 0 && t0 <= s.duration)
      gp << "set object rect from first " << Fmt(std::max(t0, 0.0) / 60.0, "%.10g")
         << ", graph 0 to first " << Fmt(std::min(t1, s.duration) / 60.0, "%.10g")
         << ", graph 1 behind fillcolor rgb '#e0e0e0' fillstyle solid noborder\n";
  for (size_t p = 0; p < panels; ++p) {
    const size_t first = static_cast<size_t>(nav[3 * p]);
    gp << "set ylabel " << GnuplotQuote("sigma [" + s.state_units[first] + "]") << "\nplot ";
    for (size_t c = 3 * p; c < std::min(nav.size(), 3 * p + 3); ++c)
      gp << (c > 3 * p ? ", " : "") << "$sigma using 1:" << c + 2 << " with lines lw 2 title "
         << GnuplotQuote(s.state_names[static_cast<size_t>(nav[c])]);
    gp << "\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}

std::string AnalyzeJson(const LoadedModel& model, const CovarianceAnalysisSummary& s,
                        const AnalyzeFiles& files, double wall_seconds) {
  JsonObject json;
  json.Add("command", "analyze")
      .Add("n", static_cast<int>(s.state_names.size()))
      .Add("kind", "analyze")
      .Add("method", ToString(s.method))
      .Add("model", model.name)
      .Add("duration", s.duration)
      .Add("dt", s.dt)
      .Add("steps", s.steps)
      .Add("records", static_cast<long long>(s.records.size()))
      .Add("discretizations", s.discretizations)
      .Add("relative_residual", s.budget_check)
      .Add("budget_check", s.budget_check)
      .Add("seconds", s.seconds)
      .Add("seconds_per_step", s.seconds / static_cast<double>(s.steps))
      .Add("discretize_seconds", s.discretize_seconds)
      .Add("wall_seconds", wall_seconds)
      .Add("iterations", 0)
      .Add("warnings", s.warnings)
      .Add("csv", files.csv)
      .Add("budget", files.budget)
      .Add("plot", files.plot)
      .Add("trajectory", files.trajectory)
      .Add("design", files.design);
  std::string final_sigma = "{";
  for (size_t k = 0; k < s.navigation_states.size(); ++k) {
    const Index i = s.navigation_states[k];
    final_sigma += (k ? ", \"" : "\"") + JsonEscape(s.state_names[static_cast<size_t>(i)]) +
                   "\": " + FormatDouble17(s.records.back().sigma(i));
  }
  json.AddRaw("final_sigma", final_sigma + "}");
  if (!s.believed_records.empty()) {  // design versus truth: the filter's own sigma
    std::string believed = "{";
    for (size_t k = 0; k < s.navigation_states.size(); ++k) {
      const Index i = s.navigation_states[k];
      believed += (k ? ", \"" : "\"") + JsonEscape(s.state_names[static_cast<size_t>(i)]) +
                  "\": " + FormatDouble17(s.believed_records.back().sigma(i));
    }
    json.AddRaw("final_believed_sigma", believed + "}");
  }
  std::string updates = "{";
  for (size_t k = 0; k < s.updates.size(); ++k)
    updates += (k ? ", \"" : "\"") + JsonEscape(s.updates[k].name) + "\": {\"updates\": " +
               std::to_string(s.updates[k].updates) +
               ", \"skipped\": " + std::to_string(s.updates[k].skipped) + "}";
  json.Add("apply_updates", !s.updates.empty()).AddRaw("updates", updates + "}");
  std::vector<std::string> consider;
  for (const Index i : s.consider_states) consider.push_back(s.state_names[static_cast<size_t>(i)]);
  json.Add("consider_states", consider);
  std::vector<std::string> sources;  // the budget's, meas:<name> for each measurement's noise
  for (const BudgetSource& b : s.budget_sources) sources.push_back(b.name);
  json.Add("budget_sources", sources);
  return json.Str();
}

}  // namespace covprop::cli
