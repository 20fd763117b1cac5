// The `measurements:` section of model files (docs/model-files.md#measurements): linear
// combinations with `add:` outputs, rows and a full R, the INS kinds, unit suffixes, the
// schedule, and every validation error naming file, line and key.

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "covprop/core/error.hpp"
#include "covprop/models/measurements.hpp"
#include "covprop/models/model_file.hpp"

namespace covprop {
namespace {

// Two custom states (x, y) with an output `c.o` = 2 y + white noise of variance 0.5.
const std::string kBase = R"(name: meas
dt: 0.5
blocks:
  - name: c
    type: custom
    states: [x, y]
    F: [[0.0, 0.0], [0.0, -1.0]]
    H: [[0.0, 2.0]]
    R: [[0.5]]
    output_names: [o]
    initial_sigma: [1.0, 1.0]
)";

LoadedModel Load(const std::string& measurements) {
  return LoadModelString(kBase + "measurements:\n" + measurements, "m.yaml");
}

TEST(ModelFileMeasurements, StatesAndAddGiveASparseRowAndR) {
  const LoadedModel m = Load(R"(  - name: z
    states: {c.x: 1.5}
    add: [c.o]
    sigma_m: 0.3
    period: 2.0
)");
  ASSERT_EQ(m.measurements.size(), 1u);
  const MeasurementSpec& z = m.measurements[0];
  EXPECT_EQ(z.name, "z");
  EXPECT_EQ(z.kind, "states");
  EXPECT_EQ(z.line, 13);
  ASSERT_EQ(z.size(), 1);
  EXPECT_EQ(z.rows[0].columns, (std::vector<Eigen::Index>{0, 1}));
  EXPECT_EQ(z.rows[0].coefficients, (std::vector<double>{1.5, 2.0}));
  // 0.3 m squared plus the added output's white noise.
  EXPECT_NEAR(z.R(0, 0), 0.09 + 0.5, 1e-15);
  EXPECT_TRUE(z.DiagonalR());
  EXPECT_EQ(z.schedule.period, 2.0);
  EXPECT_EQ(z.schedule.start, 2.0);  // default: the period
  EXPECT_TRUE(std::isinf(z.schedule.stop));
  EXPECT_TRUE(z.schedule.outages.empty());
  const Matrix H = z.DenseH(2);
  EXPECT_EQ(H(0, 0), 1.5);
  EXPECT_EQ(H(0, 1), 2.0);
}

TEST(ModelFileMeasurements, RowsWithAFullR) {
  const LoadedModel m = Load(R"(  - name: z
    rows:
      - states: {c.x: 1.0}
      - states: {c.y: 1.0, c.x: -1.0}
    R: [[4.0, 1.0], [1.0, 2.0]]
    period_ms: 500
    start_min: 1
    stop: 100
    outages: [[10, 20], [30.5, 30.5]]
)");
  const MeasurementSpec& z = m.measurements.at(0);
  ASSERT_EQ(z.size(), 2);
  EXPECT_EQ(z.rows[1].columns, (std::vector<Eigen::Index>{0, 1}));
  EXPECT_EQ(z.rows[1].coefficients, (std::vector<double>{-1.0, 1.0}));
  EXPECT_FALSE(z.DiagonalR());
  EXPECT_EQ(z.R(0, 1), 1.0);
  EXPECT_EQ(z.R(1, 1), 2.0);
  EXPECT_DOUBLE_EQ(z.schedule.period, 0.5);
  EXPECT_DOUBLE_EQ(z.schedule.start, 60.0);
  EXPECT_EQ(z.schedule.stop, 100.0);
  ASSERT_EQ(z.schedule.outages.size(), 2u);
  EXPECT_TRUE(z.schedule.InOutage(10.0));
  EXPECT_TRUE(z.schedule.InOutage(20.0));
  EXPECT_TRUE(z.schedule.InOutage(30.5));
  EXPECT_FALSE(z.schedule.InOutage(20.000001));
  EXPECT_FALSE(z.schedule.InOutage(9.999999));
}

TEST(ModelFileMeasurements, SigmaPerRowAndOneForAll) {
  const LoadedModel m = Load(R"(  - name: a
    rows: [{states: {c.x: 1}}, {states: {c.y: 1}}]
    sigma: [1.0, 2.0]
    period: 1
  - name: b
    rows: [{states: {c.x: 1}}, {states: {c.y: 1}}]
    sigma_km: 0.003
    period: 1
    start: 0
)");
  EXPECT_EQ(m.measurements[0].R(0, 0), 1.0);
  EXPECT_EQ(m.measurements[0].R(1, 1), 4.0);
  EXPECT_EQ(m.measurements[0].R(0, 1), 0.0);
  EXPECT_NEAR(m.measurements[1].R(0, 0), 9.0, 1e-12);
  EXPECT_NEAR(m.measurements[1].R(1, 1), 9.0, 1e-12);
  EXPECT_EQ(m.measurements[1].schedule.start, 0.0);
}

const std::string kIns = R"(name: insm
blocks:
  - name: nav
    type: ins
    latitude_deg: 45.0
    initial_sigma_position: 1.0
    initial_sigma_velocity: 0.1
    initial_sigma_attitude_deg: 0.1
measurements:
)";

TEST(ModelFileMeasurements, InsKinds) {
  const LoadedModel m = LoadModelString(kIns + R"(  - name: gnss
    kind: position_fix
    sigma_horizontal: 3
    sigma_vertical_m: 5
    period: 1
  - name: vel
    kind: velocity_fix
    block: nav
    sigma_horizontal: 0.1
    sigma_vertical: 0.2
    period: 1
  - name: still
    kind: zupt
    sigma: 0.01
    period: 1
  - name: baro
    kind: height
    sigma: 2
    period: 1
)", "i.yaml");
  ASSERT_EQ(m.measurements.size(), 4u);
  const auto& names = m.model.states.names();
  auto column = [&](const MeasurementSpec& s, size_t row) {
    EXPECT_EQ(s.rows[row].columns.size(), 1u);
    return names[static_cast<size_t>(s.rows[row].columns[0])];
  };
  const MeasurementSpec& gnss = m.measurements[0];
  EXPECT_EQ(gnss.kind, "position_fix");
  ASSERT_EQ(gnss.size(), 3);
  EXPECT_EQ(column(gnss, 0), "nav.r.N");
  EXPECT_EQ(column(gnss, 1), "nav.r.E");
  EXPECT_EQ(column(gnss, 2), "nav.r.D");
  EXPECT_EQ(gnss.rows[0].coefficients[0], 1.0);
  EXPECT_EQ(gnss.R(0, 0), 9.0);
  EXPECT_EQ(gnss.R(1, 1), 9.0);
  EXPECT_EQ(gnss.R(2, 2), 25.0);
  EXPECT_TRUE(gnss.DiagonalR());
  const MeasurementSpec& vel = m.measurements[1];
  EXPECT_EQ(column(vel, 0), "nav.v.N");
  EXPECT_EQ(column(vel, 2), "nav.v.D");
  EXPECT_NEAR(vel.R(2, 2), 0.04, 1e-17);
  const MeasurementSpec& zupt = m.measurements[2];
  EXPECT_EQ(column(zupt, 1), "nav.v.E");
  EXPECT_NEAR(zupt.R(1, 1), 1e-4, 1e-19);
  const MeasurementSpec& baro = m.measurements[3];
  ASSERT_EQ(baro.size(), 1);
  EXPECT_EQ(column(baro, 0), "nav.r.D");
  EXPECT_EQ(baro.rows[0].coefficients[0], -1.0);  // height is up, r.D down
  EXPECT_EQ(baro.R(0, 0), 4.0);
  const std::vector<std::string> kinds = MeasurementKinds();
  EXPECT_EQ(kinds, (std::vector<std::string>{"heading", "height", "position_fix", "states",
                                             "velocity_fix", "zupt"}));
}

// heading: the yaw error of the psi-angle form, -psi.D (psi is true minus computed).
TEST(ModelFileMeasurements, HeadingKindMeasuresTheDownAttitudeError) {
  const LoadedModel m = LoadModelString(kIns + R"(  - name: compass
    kind: heading
    sigma_deg: 0.5
    period: 1
)", "i.yaml");
  ASSERT_EQ(m.measurements.size(), 1u);
  const MeasurementSpec& h = m.measurements[0];
  EXPECT_EQ(h.kind, "heading");
  ASSERT_EQ(h.size(), 1);
  ASSERT_EQ(h.rows[0].columns.size(), 1u);
  EXPECT_EQ(m.model.states.name(h.rows[0].columns[0]), "nav.psi.D");
  EXPECT_EQ(h.rows[0].coefficients[0], -1.0);
  const double sigma = 0.5 * 3.14159265358979323846 / 180.0;
  EXPECT_NEAR(h.R(0, 0), sigma * sigma, 1e-18);
}

TEST(ModelFileMeasurements, ExplicitTimesWithOrWithoutAPeriod) {
  const LoadedModel m = Load(R"(  - name: a
    states: {c.x: 1}
    sigma: 1
    times: [0, 1.5, 4]
  - name: b
    states: {c.x: 1}
    sigma: 1
    period: 2
    times: [3]
)");
  const MeasurementSchedule& a = m.measurements[0].schedule;
  EXPECT_EQ(a.period, 0.0);  // explicit times only
  EXPECT_EQ(a.start, 0.0);
  EXPECT_EQ(a.times, (std::vector<double>{0.0, 1.5, 4.0}));
  const MeasurementSchedule& b = m.measurements[1].schedule;
  EXPECT_EQ(b.period, 2.0);
  EXPECT_EQ(b.start, 2.0);
  EXPECT_EQ(b.times, (std::vector<double>{3.0}));
}

TEST(ModelFileMeasurements, ModelWithoutMeasurementsHasNone) {
  EXPECT_TRUE(LoadModelString(kBase, "m.yaml").measurements.empty());
  EXPECT_TRUE(LoadModelString(kBase + "measurements: []\n", "m.yaml").measurements.empty());
}

struct BadCase {
  std::string text;  // the measurements: entries
  long line;         // of the file (kBase has 11 lines, kIns 9: entries start on 13, 10)
  std::string key, problem;
  const std::string* base = &kBase;
};

TEST(ModelFileMeasurements, EveryErrorNamesFileLineAndKey) {
  const std::vector<BadCase> cases = {
      {"  - name: z\n    states: {c.q: 1}\n    sigma: 1\n    period: 1\n", 14,
       "measurements[1].states.c.q", "no state named 'c.q'"},
      {"  - {name: z, states: {c.x: 1}, sigma: 1, period: 1}\n"
       "  - {name: z, states: {c.y: 1}, sigma: 1, period: 1}\n",
       14, "measurements[2].name", "named twice"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 0\n    period: 1\n", 15,
       "measurements[1].sigma", "must be > 0"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma_m: -2\n    period: 1\n", 15,
       "measurements[1].sigma_m", "must be > 0"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: .nan\n    period: 1\n", 15,
       "measurements[1].sigma", "non-finite"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    period: 0\n", 16,
       "measurements[1].period", "must be > 0"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n", 13, "measurements[1].period",
       "missing"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    period: 1\n"
       "    outages: [[5, 6], [20, 10]]\n",
       17, "measurements[1].outages", "outage 2: t1 = 10 is before t0 = 20"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    period: 1\n    outages: [[5]]\n",
       17, "measurements[1].outages", "expected [t0, t1]"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    period: 1\n    sigmaa: 2\n", 17,
       "measurements[1].sigmaa", "unknown key"},
      {"  - name: z\n    states: {c.x: 1}\n    period: 1\n", 13, "measurements[1].sigma",
       "missing"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    R: 1\n    period: 1\n", 16,
       "measurements[1].R", "either R or sigma"},
      {"  - name: z\n    rows: [{states: {c.x: 1}}, {states: {c.y: 1}}]\n"
       "    R: [[1, 2], [2, 1]]\n    period: 1\n",
       15, "measurements[1].R", "positive definite"},
      {"  - name: z\n    states: {c.x: 0}\n    sigma: 1\n    period: 1\n", 14,
       "measurements[1].states", "measures nothing"},
      {"  - name: z\n    add: [c.nope]\n    sigma: 1\n    period: 1\n", 14,
       "measurements[1].add", "no output named 'c.nope'"},
      {"  - name: z\n    sigma: 1\n    period: 1\n", 13, "measurements[1].states", "missing"},
      {"  - name: z\n    kind: gps\n    sigma: 1\n    period: 1\n", 14, "measurements[1].kind",
       "unknown measurement kind 'gps'"},
      {"  - name: z\n    kind: position_fix\n    sigma: 1\n    period: 1\n", 14,
       "measurements[1].kind", "needs an ins block"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    period: 1\n    start: -1\n", 17,
       "measurements[1].start", "must be >= 0"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    period: 1\n    start: 5\n"
       "    stop: 4\n",
       18, "measurements[1].stop", "must be >= start"},
      {"  - name: z\n    rows: [{states: {c.x: 1}, gain: 2}]\n    sigma: 1\n    period: 1\n",
       14, "measurements[1].rows[1].gain", "unknown key"},
      {"  - name: z\n    rows: [{states: {c.x: 1}}, {states: {c.y: 1}}]\n    sigma: [1, 2, 3]\n"
       "    period: 1\n",
       15, "measurements[1].sigma", "has 3 entries, needs 2"},
      {"  - name: 'a b'\n    states: {c.x: 1}\n    sigma: 1\n    period: 1\n", 13,
       "measurements[1].name", "not a valid name"},
      {"  - name: z\n    kind: position_fix\n    sigma_horizontal: 3\n    period: 1\n", 10,
       "measurements[1].sigma_vertical", "missing", &kIns},
      {"  - name: z\n    kind: position_fix\n    block: nope\n    sigma: 3\n    period: 1\n", 12,
       "measurements[1].block", "no block named 'nope'", &kIns},
      {"  - name: z\n    kind: zupt\n    sigma: 1\n    sigma_horizontal: 3\n    period: 1\n", 13,
       "measurements[1].sigma_horizontal", "unknown key", &kIns},
      {"  - name: z\n    kind: heading\n    sigma: 1\n    period: 1\n", 14,
       "measurements[1].kind", "needs an ins block"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    times: [1, 3, 2]\n", 16,
       "measurements[1].times", "time 3 = 2 does not increase (previous 3)"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    times: [-1]\n", 16,
       "measurements[1].times", "time 1 must be finite and >= 0, got -1"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    times: []\n", 16,
       "measurements[1].times", "non-empty list"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    times: 3\n", 16,
       "measurements[1].times", "non-empty list"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    times: [1, x]\n", 16,
       "measurements[1].times", "number"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n    times: [1]\n    start: 2\n", 17,
       "measurements[1].start", "start belongs to period"},
      {"  - name: z\n    states: {c.x: 1}\n    sigma: 1\n", 13, "measurements[1].period",
       "period or times"},
  };
  for (const BadCase& c : cases) {
    const std::string yaml = *c.base + (c.base == &kBase ? "measurements:\n" : "") + c.text;
    try {
      LoadModelString(yaml, "bad.yaml");
      ADD_FAILURE() << "no error for:\n" << c.text;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
      EXPECT_EQ(msg.rfind("bad.yaml:" + std::to_string(c.line) + ": ", 0), 0u) << msg;
      EXPECT_EQ(e.line(), c.line) << msg;
      EXPECT_NE(msg.find("key '" + c.key + "'"), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.problem), std::string::npos) << msg;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not an InputError: " << e.what();
    }
  }
}

}  // namespace
}  // namespace covprop
