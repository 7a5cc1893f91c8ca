#pragma once
// What the tests of a session's files share (tests/session, tests/records): result.json's parts
// as rigd writes them.
#include <nlohmann/json.hpp>

namespace rig::test {

using nlohmann::json;

// result.json's imu_estimates as rigd writes them (rig/procedure/record.cpp): the calibration's
// estimate (judged against tolerances, one parameter not judged) and a rate-transfer estimate
// with a kind the multi-position one does not have.
inline json imu_estimates(double accel_bias_x_ug) {
  auto parameter = [](double value, double sigma, const char* unit, json tolerance, bool pass) {
    return json{{"value", value},         {"sigma", sigma}, {"expanded", 2 * sigma}, {"unit", unit},
                {"tolerance", tolerance}, {"pass", pass},   {"near_limit", false}};
  };
  json multi = {{"name", "imu"},
                {"model", "imu-multiposition"},
                {"captures", {"p00", "p01", "p02"}},
                {"k", 2},
                {"parameters",
                 {{"accel_bias_x", parameter(accel_bias_x_ug, 4.5, "ug", 300.0, true)},
                  {"accel_sf_y", parameter(-120.25, 6.0, "ppm", 100.0, false)},
                  {"accel_nonorth_zx", parameter(15.5, 2.0, "urad", 500.0, true)},
                  {"misalignment_roll", parameter(0.25, 0.001, "deg", nullptr, true)},
                  {"gyro_bias_z", parameter(0.004, 0.0005, "deg/h", 0.03, true)}}},
                {"residuals", json::array()},
                {"chi2", 41.5},
                {"dof", 39},
                {"sigma0", 1.03},
                {"iterations", 3},
                {"worst_residual_sigma", 2.4},
                {"worst_residual", "p01 specific_force z"},
                {"max_residual_sigma", 5.0},
                {"pass", false}};
  json rate = {{"name", "rate"},
               {"model", "gyro-rate-transfer"},
               {"captures", {"r0"}},
               {"parameters", {{"gyro_asym_y", parameter(3.5, 0.75, "ppm", nullptr, true)}}},
               {"pass", true}};
  return json::array({multi, rate});
}

}  // namespace rig::test
