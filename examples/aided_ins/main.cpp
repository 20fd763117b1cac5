// The 69-state INS of examples/models/ins69_gnss.yaml (tactical-grade IMU, 1 Hz GNSS position
// fixes, sigma 3 m horizontal / 5 m vertical, no fix from 1800 s to 1859 s), loaded from its
// model file and analysed with covprop::AnalyzeCovariance (docs/analysis.md):
//   1. the horizontal position sigma before, inside and after the outage (the sawtooth's
//      predicted and updated values at the fixes around it);
//   2. the three largest error-budget sources of the north position at the end of the outage;
//   3. design versus truth: a filter that models only the accelerometer bias and the gyro drift
//      (its other sensor errors perfectly known, zero P0: 15 of its 69 states uncertain) and
//      takes the gyro's angle random walk from an optimistic datasheet (0.05 instead of
//      0.1 deg/sqrt(h)), running on the 69-state truth: the true sigma against the one the
//      filter believes, and against the full filter's.
// Prints "aided_ins: OK" when the figures behave as they must (exit 1 otherwise).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>
#include <utility>
#include <vector>

#include "covprop/analysis/covariance_analysis.hpp"
#include "covprop/models/model_file.hpp"

namespace {

// The design filter: the truth's blocks (same block and state names, so the states match the
// truth's by name) with only the accelerometer bias and the gyro drift uncertain, half the
// truth's angle random walk, the same fixes.
const char* kDesign = R"(name: ins15_gnss_design
dt: 1.0
blocks:
  - name: nav
    type: ins
    latitude_deg: 45.0
    initial_sigma_position: [1.0, 1.0, 2.0]
    initial_sigma_velocity: [0.01, 0.01, 0.02]
    initial_sigma_attitude_deg: [0.01, 0.01, 0.1]
    accelerometer: accel
    gyroscope: gyro
  - name: accel
    type: accelerometer
    bias: {process: random_constant, sigma0_mg: 1.0}
    white_noise_m_per_s_per_sqrt_h: 0.05
  - name: gyro
    type: gyroscope
    drift: {process: random_constant, sigma0_deg_per_h: 1.0}
    white_noise_deg_per_sqrt_h: 0.05
measurements:
  - name: gnss
    kind: position_fix
    sigma_horizontal: 3.0
    sigma_vertical: 5.0
    period: 1.0
    outages: [[1799.5, 1859.5]]
)";

// The record at time t of the given kind (updated: the a-posteriori one), or null.
const covprop::CovarianceRecord* At(const covprop::CovarianceAnalysisSummary& s, double t,
                                    covprop::CovarianceRecordKind kind) {
  for (const covprop::CovarianceRecord& r : s.records)
    if (r.time == t && r.kind == kind) return &r;
  return nullptr;
}

double Horizontal(const covprop::CovarianceRecord& r, Eigen::Index north) {
  return std::hypot(r.sigma(north), r.sigma(north + 1));  // root of the N and E variances
}

}  // namespace

int main(int argc, char** argv) {
  using covprop::CovarianceRecordKind;
  const std::string path =
      argc > 1 ? argv[1] : std::string(AIDED_INS_MODELS_DIR) + "/ins69_gnss.yaml";
  try {
    const covprop::LoadedModel truth = covprop::LoadModelFile(path);
    covprop::CovarianceAnalysisOptions o;
    o.duration = 2400;       // s: the outage and ten minutes after it
    o.dt = 1.0;              // s: the file's step; the fixes are every step
    o.record_interval = 1;   // a record at every fix: every tooth of the sawtooth
    o.budget_every_records = 13;  // a budget epoch every 13 s: one at 1859 s, inside the outage
    o.num_threads = 1;            // 69 states: one thread is fastest
    const covprop::CovarianceAnalysisSummary s = covprop::AnalyzeCovariance(truth, o);
    if (s.status != covprop::Status::kSuccess) {
      std::fprintf(stderr, "aided_ins: analysis failed: %s\n", s.message.c_str());
      return 1;
    }
    const auto north = *truth.model.states.Find("nav.r.N");
    for (const covprop::MeasurementUpdateCount& u : s.updates)
      std::printf("aided_ins: measurement %s: %lld updates, %lld skipped in the outage\n",
                  u.name.c_str(), u.updates, u.skipped);

    // 1. Before (the last fix, 1799 s), inside (1859 s: no fix since 1799 s) and after
    //    (the first fix back, 1860 s, predicted then updated; and 10 minutes later).
    const auto* before = At(s, 1799, CovarianceRecordKind::kUpdated);
    const auto* inside = At(s, 1859, CovarianceRecordKind::kPropagated);
    const auto* back_predicted = At(s, 1860, CovarianceRecordKind::kPredicted);
    const auto* back_updated = At(s, 1860, CovarianceRecordKind::kUpdated);
    const auto* later = At(s, 2400, CovarianceRecordKind::kUpdated);
    if (!before || !inside || !back_predicted || !back_updated || !later) {
      std::fprintf(stderr, "aided_ins: a record around the outage is missing\n");
      return 1;
    }
    std::printf("aided_ins: horizontal position sigma [m]: before the outage (t = 1799 s) "
                "%.3f, inside (t = 1859 s) %.3f, first fix after it (t = 1860 s) %.3f -> "
                "%.3f, t = 2400 s %.3f\n",
                Horizontal(*before, north), Horizontal(*inside, north),
                Horizontal(*back_predicted, north), Horizontal(*back_updated, north),
                Horizontal(*later, north));

    // 2. The largest budget shares of nav.r.N at the last budget epoch in the outage.
    const covprop::ErrorBudgetRecord* epoch = nullptr;
    for (const covprop::ErrorBudgetRecord& b : s.budget_records)
      if (b.time <= 1859) epoch = &b;
    if (!epoch) {
      std::fprintf(stderr, "aided_ins: no budget epoch\n");
      return 1;
    }
    const double total = epoch->variances.row(north).sum();
    std::vector<std::pair<double, std::string>> parts;
    for (Eigen::Index k = 0; k < epoch->variances.cols(); ++k)
      parts.push_back({epoch->variances(north, k), s.budget_sources[static_cast<size_t>(k)].name});
    std::sort(parts.begin(), parts.end(), [](auto& a, auto& b) { return a.first > b.first; });
    std::printf("aided_ins: nav.r.N budget at t = %g s (sigma %.3f m):", epoch->time,
                std::sqrt(total));
    for (size_t k = 0; k < std::min<size_t>(3, parts.size()); ++k)
      std::printf(" %s %.1f%%", parts[k].second.c_str(), 100 * parts[k].first / total);
    std::printf("\n");

    // 3. Design versus truth: the 15-state filter's gains on the 69-state truth.
    covprop::CovarianceAnalysisOptions d = o;
    d.duration = 1860;  // to the end of the outage: the dense [x; e] recursion is the cost here
    d.error_budget = false;
    d.design = covprop::LoadModelString(kDesign, "ins15_gnss_design.yaml");
    const covprop::CovarianceAnalysisSummary dv = covprop::AnalyzeCovariance(truth, d);
    if (dv.status != covprop::Status::kSuccess) {
      std::fprintf(stderr, "aided_ins: design analysis failed: %s\n", dv.message.c_str());
      return 1;
    }
    // The design's own state index of nav.r.N (its states are the truth's, fewer).
    Eigen::Index dn = -1;
    for (size_t i = 0; i < dv.state_names.size(); ++i)
      if (dv.state_names[i] == "nav.r.N") dn = static_cast<Eigen::Index>(i);
    size_t in = 0;
    for (size_t k = 0; k < dv.records.size(); ++k)
      if (dv.records[k].time == 1859) in = k;
    const double true_sigma = dv.records[in].sigma(dn);
    const double believed = dv.believed_records[in].sigma(dn);
    std::printf("aided_ins: design filter (bias and drift only, half the ARW) on the truth, "
                "nav.r.N at t = 1859 s: true sigma %.3f m, believed by the filter %.3f m, the "
                "full filter's %.3f m\n",
                true_sigma, believed, inside->sigma(north));

    const bool ok = Horizontal(*inside, north) > Horizontal(*before, north) &&
                    Horizontal(*back_updated, north) < Horizontal(*back_predicted, north) &&
                    true_sigma >= inside->sigma(north) * (1 - 1e-9) && believed < true_sigma;
    if (!ok) {
      std::fprintf(stderr, "aided_ins: the figures are not as expected\n");
      return 1;
    }
    std::printf("aided_ins: OK\n");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "aided_ins: %s\n", e.what());
    return 1;
  }
}
