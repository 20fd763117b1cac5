/// \file
/// The `ins` block: the 9-state navigation error model at an operating point, driven by sensor
/// blocks once every block exists (docs/model-files.md, "ins").

#include <cmath>
#include <stdexcept>

#include "covprop/models/units.hpp"
#include "model_file_blocks.hpp"

namespace covprop::model_file_internal {

BlockPart BuildIns(MapReader& r, const BlockContext& ctx) {
  InsOperatingPoint op;
  InsModelOptions opt;
  const auto lat = r.Quantity("latitude");
  if (!lat) r.Fail("latitude", "missing (required; e.g. latitude_deg: 45)");
  op.latitude = *lat;
  if (std::abs(op.latitude) >= units::kPi / 2)
    r.Fail(r.QuantityKey("latitude", false), "must lie strictly between -90 and 90 deg");
  op.height = r.Quantity("height").value_or(0.0);
  if (auto v = r.VectorQuantity("velocity_ned", 3)) op.velocity_ned = Vec3(*v);
  if (auto v = r.VectorQuantity("attitude", 3)) op.attitude = Vec3(*v);
  if (auto v = r.VectorQuantity("specific_force_body", 3)) op.specific_force_body = Vec3(*v);
  if (auto v = r.VectorQuantity("angular_rate_body", 3)) op.angular_rate_body = Vec3(*v);
  if (auto v = r.PositiveQuantity("earth_radius")) opt.earth_radius = *v;
  if (auto v = r.PositiveQuantity("gravity")) opt.gravity = *v;
  opt.transport_rate = r.Bool("transport_rate", true);
  auto sigmas = [&r](const std::string& base, Eigen::Vector3d* out) {
    if (auto v = r.VectorQuantity(base, 3)) {
      if (v->minCoeff() < 0.0) r.Fail(r.QuantityKey(base, false), "a sigma must be >= 0");
      *out = Vec3(*v);
    }
  };
  sigmas("initial_sigma_position", &opt.sigma0_position);
  sigmas("initial_sigma_velocity", &opt.sigma0_velocity);
  sigmas("initial_sigma_attitude", &opt.sigma0_attitude);
  InsLink link;
  auto add_imu = [&link](MapReader& m, const std::string& key_prefix) {
    InsLink::Imu imu;
    imu.accel = m.String("accelerometer");
    imu.gyro = m.String("gyroscope");
    imu.line = m.LineOfKey("accelerometer");
    imu.key = m.Key(key_prefix.empty() ? "accelerometer" : key_prefix);
    link.imus.push_back(imu);
  };
  if (r.Has("imus")) {
    if (r.Has("accelerometer") || r.Has("gyroscope"))
      r.Fail("imus", "give either imus or accelerometer/gyroscope");
    const YAML::Node list = r.Get("imus");
    if (!list.IsSequence() || list.size() == 0)
      r.FailNode(list, "imus", "expected a non-empty list of {accelerometer, gyroscope}");
    for (size_t k = 0; k < list.size(); ++k) {
      MapReader m(r.file(), list[k], r.Key("imus[" + std::to_string(k + 1) + "]"));
      add_imu(m, "");
      m.Finish();
    }
  } else if (r.Has("accelerometer") || r.Has("gyroscope")) {
    add_imu(r, "");
  }
  ErrorModel nav;
  try {
    link.dynamics = ComputeNavDynamics(op, opt);
    nav = BuildNavErrorModel(op, opt);
  } catch (const std::invalid_argument& e) {
    r.Fail("type", e.what());
  }
  BlockPart part = PartFromModel(nav.model, nav.P0, ctx.name);
  for (size_t i = 0; i < part.local_names.size(); ++i)
    part.units[i] = i < 3 ? "m" : i < 6 ? "m/s" : "rad";
  part.ins = link;
  return part;
}

}  // namespace covprop::model_file_internal
