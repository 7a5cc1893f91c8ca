#include "sim/ins/sim_ins_config.hpp"

#include <fmt/format.h>

#include <cmath>
#include <set>

namespace rig::sim {
namespace {

std::string where(const YAML::Node& n, const std::string& key) {
  const auto mark = n.Mark();
  if (mark.line < 0) return "ins." + key;
  return fmt::format("ins.{} (line {})", key, mark.line + 1);
}

Error bad(const YAML::Node& n, const std::string& key, const std::string& why) {
  return Error(Errc::invalid_argument, where(n, key) + ": " + why);
}

// A mapping's key as text; a mapping or list used as a key (a stray ':') is an error.
Result<std::string> key_text(const YAML::Node& key, const std::string& section) {
  if (!key.IsScalar())
    return bad(key, section, "a key must be a plain name (a stray ':' after a {...} or [...]?)");
  return key.Scalar();
}

Result<double> number(const YAML::Node& n, const std::string& key, double lo, double hi) {
  double v = 0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    return bad(
        n, key,
        "'" + (n.IsScalar() ? n.Scalar() : std::string("(not a scalar)")) + "' is not a number");
  }
  if (!std::isfinite(v) || v < lo || v > hi)
    return bad(n, key, fmt::format("{} is outside [{}, {}]", v, lo, hi));
  return v;
}

Result<std::uint64_t> integer(const YAML::Node& n, const std::string& key, std::uint64_t lo,
                              std::uint64_t hi) {
  std::uint64_t v = 0;
  try {
    v = n.as<std::uint64_t>();
  } catch (const YAML::Exception&) {
    return bad(n, key,
               "'" + (n.IsScalar() ? n.Scalar() : std::string("(not a scalar)")) +
                   "' is not a non-negative integer");
  }
  if (v < lo || v > hi) return bad(n, key, fmt::format("{} is outside [{}, {}]", v, lo, hi));
  return v;
}

Result<Eigen::Vector3d> vector3(const YAML::Node& n, const std::string& key, double limit) {
  if (!n.IsSequence() || n.size() != 3) return bad(n, key, "give three numbers, [x, y, z]");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    auto x = number(n[i], fmt::format("{}[{}]", key, i), -limit, limit);
    if (!x) return x.error();
    v[i] = *x;
  }
  return v;
}

}  // namespace

Result<SimInsConfig> load_sim_ins_config(const YAML::Node& section) {
  SimInsConfig c;
  if (!section.IsDefined() || section.IsNull()) return c;
  if (!section.IsMap()) return bad(section, "", "the ins section must be a map of keys");

  static const std::set<std::string> known = {"node_id",
                                              "boot_delay_s",
                                              "align_time_s",
                                              "period_ms",
                                              "heartbeat_ms",
                                              "tick_ms",
                                              "identity",
                                              "misalignment_deg",
                                              "accel_bias_ug",
                                              "accel_bias_repeatability_ug",
                                              "gyro_bias_dph",
                                              "gyro_bias_repeatability_dph",
                                              "noise",
                                              "heading_drift_dph",
                                              "heading_accel_term",
                                              "latitude_deg",
                                              "seed",
                                              "state_file"};
  for (const auto& kv : section) {
    auto text = key_text(kv.first, "");
    if (!text) return text.error();
    const std::string& key = *text;
    if (!known.count(key))
      return bad(kv.first, key,
                 "unknown key (known: node_id, boot_delay_s, align_time_s, "
                 "period_ms, heartbeat_ms, tick_ms, identity, misalignment_deg, "
                 "accel_bias_ug, accel_bias_repeatability_ug, gyro_bias_dph, "
                 "gyro_bias_repeatability_dph, noise, heading_drift_dph, "
                 "heading_accel_term, latitude_deg, seed, state_file)");
  }

#define RIG_TRY(var, expr) \
  auto var = (expr);       \
  if (!var) return var.error();

  if (auto n = section["node_id"]) {
    RIG_TRY(v, integer(n, "node_id", 1, 127));
    c.node_id = static_cast<std::uint8_t>(*v);
  }
  auto seconds = [](double s) {
    return std::chrono::milliseconds(static_cast<std::int64_t>(std::llround(s * 1000.0)));
  };
  if (auto n = section["boot_delay_s"]) {
    RIG_TRY(v, number(n, "boot_delay_s", 0, 600));
    c.boot_delay = seconds(*v);
  }
  if (auto n = section["align_time_s"]) {
    RIG_TRY(v, number(n, "align_time_s", 0, 3600));
    c.align_time = seconds(*v);
  }
  if (auto n = section["period_ms"]) {
    RIG_TRY(v, integer(n, "period_ms", 1, 1000));
    c.period_ms = static_cast<std::uint16_t>(*v);
  }
  if (auto n = section["heartbeat_ms"]) {
    RIG_TRY(v, integer(n, "heartbeat_ms", 0, 65535));
    c.heartbeat_ms = static_cast<std::uint16_t>(*v);
  }
  if (auto n = section["tick_ms"]) {
    RIG_TRY(v, integer(n, "tick_ms", 1, 100));
    c.tick = std::chrono::milliseconds(*v);
  }
  if (auto n = section["identity"]) {
    if (!n.IsMap())
      return bad(n, "identity", "give a map {vendor_id, product_code, revision, serial}");
    for (const auto& kv : n) {
      auto text = key_text(kv.first, "identity");
      if (!text) return text.error();
      const std::string& key = *text;
      std::uint32_t* field = key == "vendor_id"      ? &c.identity.vendor_id
                             : key == "product_code" ? &c.identity.product_code
                             : key == "revision"     ? &c.identity.revision
                             : key == "serial"       ? &c.identity.serial
                                                     : nullptr;
      if (!field)
        return bad(kv.first, "identity." + key,
                   "unknown key (known: vendor_id, product_code, revision, serial)");
      RIG_TRY(v, integer(kv.second, "identity." + key, 0, 0xFFFFFFFFu));
      *field = static_cast<std::uint32_t>(*v);
    }
  }
  if (auto n = section["misalignment_deg"]) {
    RIG_TRY(v, vector3(n, "misalignment_deg", 5.0));
    c.misalignment_deg = *v;
  }
  if (auto n = section["accel_bias_ug"]) {
    RIG_TRY(v, vector3(n, "accel_bias_ug", 1e5));
    c.accel_bias_ug = *v;
  }
  if (auto n = section["accel_bias_repeatability_ug"]) {
    RIG_TRY(v, number(n, "accel_bias_repeatability_ug", 0, 1e5));
    c.accel_bias_repeatability_ug = *v;
  }
  if (auto n = section["gyro_bias_dph"]) {
    RIG_TRY(v, vector3(n, "gyro_bias_dph", 1000));
    c.gyro_bias_dph = *v;
  }
  if (auto n = section["gyro_bias_repeatability_dph"]) {
    RIG_TRY(v, number(n, "gyro_bias_repeatability_dph", 0, 1000));
    c.gyro_bias_repeatability_dph = *v;
  }
  if (auto n = section["noise"]) {
    if (!n.IsMap()) return bad(n, "noise", "give a map {level_deg, heading_deg}");
    for (const auto& kv : n) {
      auto text = key_text(kv.first, "noise");
      if (!text) return text.error();
      const std::string& key = *text;
      double* field = key == "level_deg"     ? &c.level_noise_deg
                      : key == "heading_deg" ? &c.heading_noise_deg
                                             : nullptr;
      if (!field)
        return bad(kv.first, "noise." + key, "unknown key (known: level_deg, heading_deg)");
      RIG_TRY(v, number(kv.second, "noise." + key, 0, 10));
      *field = *v;
    }
  }
  if (auto n = section["heading_drift_dph"]) {
    RIG_TRY(v, number(n, "heading_drift_dph", -1000, 1000));
    c.heading_drift_dph = *v;
  }
  if (auto n = section["heading_accel_term"]) {
    try {
      c.heading_accel_term = n.as<bool>();
    } catch (const YAML::Exception&) {
      return bad(n, "heading_accel_term", "give true or false");
    }
  }
  if (auto n = section["latitude_deg"]) {
    RIG_TRY(v, number(n, "latitude_deg", -90, 90));
    c.latitude_deg = *v;
  }
  if (auto n = section["seed"]) {
    RIG_TRY(v, integer(n, "seed", 0, UINT64_MAX));
    c.seed = *v;
  }
  if (auto n = section["state_file"]) {
    if (!n.IsScalar()) return bad(n, "state_file", "give a path");
    c.state_file = n.Scalar();
  }
#undef RIG_TRY
  return c;
}

}  // namespace rig::sim
