// The inertial-sensor calibration end to end at the simulator's level (docs/methods.md §8): the
// simulated INS with a known truth on the simulated table (config/sim.yaml's table: its survey,
// axis and fixture errors are the truth), the raw IMU stream through the CAN codec, the
// assembler and the driver, the table driven through its controller (position moves, rate mode
// on the outer axis), the means of the stream, the estimators of rig/math, and the truth back
// within the predicted sigma. Real time: about 90 s (label slow).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <boost/asio/io_context.hpp>
#include <cstdlib>
#include <iostream>

#include "drivers/ins/canopen_ins.hpp"
#include "rig/math/imu_calibration.hpp"
#include "rig/math/imu_window.hpp"
#include "sim/can/virtual_bus.hpp"
#include "sim/ins/sim_ins.hpp"
#include "sim/table/sim_table.hpp"

namespace {

using namespace std::chrono_literals;
using namespace rig::math;
using Clock = std::chrono::steady_clock;

struct AlwaysOn : rig::sim::InsPowerLine {
  bool ins_powered() const override { return true; }
};

struct Stamped {
  Clock::time_point at;
  rig::ins::RawImuSample sample;
};

class ImuCalibrationSim : public ::testing::Test {
 protected:
  boost::asio::io_context io;
  rig::sim::VirtualBus hub{io.get_executor(), 1};
  std::unique_ptr<rig::can::CanBus> ins_port = hub.attach("vcan0", "ins");
  std::unique_ptr<rig::can::CanBus> rig_port = hub.attach("vcan0", "rig");
  std::unique_ptr<rig::sim::SimTable> table;
  AlwaysOn power;
  rig::sim::SimInsConfig config;
  std::unique_ptr<rig::sim::SimulatedIns> node;
  std::unique_ptr<rig::ins::CanopenIns> ins;
  std::vector<Stamped> raw;
  std::uint16_t seq = 0;
  ImuTestSpec spec;

  void SetUp() override {
    const YAML::Node sim = YAML::LoadFile(RIG_SOURCE_DIR "/config/sim.yaml");
    auto table_config = rig::sim::load_sim_table_config(sim["table"], "config/sim.yaml");
    ASSERT_TRUE(table_config) << table_config.error().message();
    table_config->watchdog_ms = 0;  // no supervisor here to feed it
    table = std::make_unique<rig::sim::SimTable>(*table_config);
    table->write_drives_enable(true);

    config.boot_delay = 50ms;
    config.raw_period_ms = 5;  // the rig switches it on to calibrate the sensors
    // The noise is seeded (RIG_TEST_SEED=N draws another realisation for a look by hand).
    if (const char* seed = std::getenv("RIG_TEST_SEED"))
      config.seed = std::strtoull(seed, nullptr, 10);
    config.align_time = 100ms;
    config.misalignment_deg = {0.12, -0.05, 0.2};
    config.accel_bias_ug = {60, -40, 25};
    config.accel_scale_factor_ppm = {150, -120, 80};
    config.accel_nonorthogonality_urad = {60, -45, 90};
    config.accel_vrw_ug_rthz = 20;
    config.gyro_bias_dph = {0.004, 0.003, -0.002};
    config.gyro_scale_factor_ppm = {50, -30, 20};
    config.gyro_scale_asymmetry_ppm = {5, 0, -4};
    config.gyro_misalignment_urad = {80, -60, 40, 100, -70, 30};
    config.gyro_arw_deg_rthr = 0.001;
    node = std::make_unique<rig::sim::SimulatedIns>(io.get_executor(), *ins_port, *table, power,
                                                    config);
    bool opened = false;
    rig_port->open([&](rig::Result<void> r) { opened = r.ok(); });
    ASSERT_TRUE(run_for_until(1s, [&] { return opened; }));
    ins = std::make_unique<rig::ins::CanopenIns>(io.get_executor(), *rig_port,
                                                 rig::ins::CanopenInsConfig{});
    ins->add_raw_imu_listener([this](const rig::ins::RawImuSample& s) {
      raw.push_back({Clock::now(), s});
    });
    ins->start();
    node->start();
    ASSERT_TRUE(run_for_until(
        2s, [&] { return ins->node_state() == rig::ins::NodeState::pre_operational; }));
    ins->nmt(rig::ins::NmtCommand::start);
    ASSERT_TRUE(run_for_until(1s, [&] { return raw.size() > 5; }));

    // What the rig's configuration says of this table and sensor (config/rig-sim.yaml's sensor
    // section), with this test's noise.
    SensorSpec s;
    s.table_pose_sigma_deg = 0.003;
    s.table_mount_sigma_deg = 0.002;
    s.accel_noise_ug_rthz = config.accel_vrw_ug_rthz;
    s.gyro_arw_deg_rthr = config.gyro_arw_deg_rthr;
    spec = imu_test_spec(s);
  }

  template <class Pred>
  bool run_for_until(std::chrono::milliseconds deadline, Pred pred) {
    const auto end = Clock::now() + deadline;
    while (!pred()) {
      if (Clock::now() > end) return false;
      if (io.stopped()) io.restart();
      io.run_one_for(2ms);
    }
    return true;
  }
  void run_for(std::chrono::milliseconds d) {
    run_for_until(d, [] { return false; });
  }

  void command(int axis, std::uint16_t mode, double target, double rate, double accel) {
    ASSERT_EQ(table->write_command(axis, {mode, target, rate, accel}, ++seq),
              rig::table::RejectCode::accepted);
  }
  // Moves the housing to `pose` (the rig's nominal kinematics) and waits until it holds there.
  void move_to(const Euler& pose) {
    auto axes = axes_for_housing_attitude(TableGeometry{}, dcm_from_euler(pose));
    ASSERT_TRUE(axes) << axes.error().message();
    command(0, 1, axes->inner_deg, 300, 200);
    command(1, 1, axes->middle_deg, 100, 100);
    command(2, 1, axes->outer_deg, 300, 200);
    ASSERT_TRUE(run_for_until(10s, [&] {
      const auto s = table->snapshot();
      return s.axes[0].state == rig::table::AxisState::in_position &&
             s.axes[1].state == rig::table::AxisState::in_position &&
             s.axes[2].state == rig::table::AxisState::in_position;
    }));
    run_for(150ms);
  }
  // The means of the raw samples [from, to].
  ImuMean mean(std::size_t from, std::size_t to) const {
    ImuWindow w;
    for (std::size_t i = from; i <= to; ++i)
      w.add(raw[i].sample.ins_time_s(), raw[i].sample.angle_rad(), raw[i].sample.velocity_mps(),
            i > from && raw[i].sample.continuous);
    auto m = w.mean();
    EXPECT_TRUE(m && m->angular_rate_sigma && m->specific_force_sigma);
    return m ? *m : ImuMean{};
  }

  StaticPosition measure(const PositionPlan& plan) {
    move_to(plan.pose);
    const std::size_t from = raw.size();
    run_for(std::chrono::milliseconds(static_cast<int>(plan.dwell_s * 1000)));
    const ImuMean m = mean(from, raw.size() - 1);
    StaticPosition p;
    p.name = plan.name;
    p.c_box_n = dcm_from_euler(plan.pose);
    p.axes = axes_for_housing_attitude(TableGeometry{}, p.c_box_n).value();  // as commanded
    p.specific_force = m.specific_force;
    p.specific_force_sigma = m.specific_force_sigma.value_or(Eigen::Vector3d::Constant(1));
    p.angular_rate = m.angular_rate;
    p.angular_rate_sigma = m.angular_rate_sigma.value_or(Eigen::Vector3d::Constant(1));
    return p;
  }

  // One run at constant rate on the outer axis: the samples of whole revolutions.
  RateRun turn(const RatePlan& plan) {
    command(2, 2, 0, plan.rate_dps, 200);
    EXPECT_TRUE(run_for_until(10s, [&] {
      const auto s = table->snapshot();
      return s.axes[2].state == rig::table::AxisState::rate && s.axes[2].rate_dps == plan.rate_dps;
    }));
    run_for(50ms);
    const std::size_t from = raw.size();
    const double seconds = plan.revolutions * 360.0 / std::abs(plan.rate_dps);
    const double start = raw[from - 1].sample.ins_time_s();
    EXPECT_TRUE(run_for_until(
        10s, [&] { return raw.back().sample.ins_time_s() >= start + seconds + 0.01; }));
    // The sample nearest to whole revolutions from the first one.
    std::size_t to = from;
    for (std::size_t i = from; i < raw.size(); ++i)
      if (std::abs(raw[i].sample.ins_time_s() - start - seconds) <
          std::abs(raw[to].sample.ins_time_s() - start - seconds))
        to = i;
    const ImuMean m = mean(from - 1, to);
    RateRun r = rate_run(plan);
    r.duration_s = m.duration_s;
    r.angular_rate = m.angular_rate;
    r.angular_rate_sigma = m.angular_rate_sigma.value_or(Eigen::Vector3d::Constant(1));
    return r;
  }
};

// |estimate - truth| within 3 of the predicted sigmas (plus `extra` for a gyro scale factor), for every parameter with a truth, and the
// reported sigma near the predicted one (batch means scatters by ~15 %; `extra` for what the
// prediction leaves out: a gyro's scale factor also takes the housing misalignment times the
// rotation axes' errors, ~0.1 ppm here, which vanishes at the prediction's zero misalignment).
void expect_truth(const ImuFit& estimate, const ImuFit& predicted,
                  const std::vector<std::pair<std::string, double>>& truth, double extra = 0) {
  for (const auto& [name, t] : truth) {
    const auto e = estimate.parameter(name);
    const auto p = predicted.parameter(name);
    ASSERT_TRUE(e && p) << name;
    std::cout << "  " << name << ": " << e->value << " (truth " << t << ", predicted sigma "
              << p->sigma << " " << p->unit << ", reported " << e->sigma << ")\n";
    const double allowed = name.rfind("gyro_sf_", 0) == 0 ? extra : 0;
    EXPECT_LE(std::abs(e->value - t), 3 * (p->sigma + allowed)) << name;
    EXPECT_GT(e->sigma, 0.5 * p->sigma) << name;
    EXPECT_LT(e->sigma, 1.5 * p->sigma + allowed) << name;
  }
}

TEST_F(ImuCalibrationSim, MultiPositionAndRateTransferGiveTheTruthBack) {
  const auto truth = node->truth();
  constexpr double ug = 9.80665e-6, dph = kPi / 180 / 3600;

  // Multi-position: the standard design at two of its headings, 1 s each.
  std::vector<PositionPlan> positions;
  for (auto p : standard_multiposition_design(1.0))
    if (p.pose.heading_deg != 240) positions.push_back(p);
  std::vector<StaticPosition> measured;
  for (const auto& p : positions)
    measured.push_back(measure(p));
  MultiPositionOptions mp;
  mp.spec = spec;
  mp.gyro_matrix_sigma = 2e-4;
  auto multi = estimate_multiposition(measured, mp);
  ASSERT_TRUE(multi) << multi.error().message();
  auto predicted_mp = predict_multiposition(positions, mp);
  ASSERT_TRUE(predicted_mp) << predicted_mp.error().message();
  std::cout << "multi-position, sigma0 " << multi->fit.sigma0 << ":\n";
  expect_truth(multi->fit, *predicted_mp,
               {{"accel_bias_x", truth.accel.bias.x() / ug},
                {"accel_bias_y", truth.accel.bias.y() / ug},
                {"accel_bias_z", truth.accel.bias.z() / ug},
                {"accel_sf_x", 150},
                {"accel_sf_y", -120},
                {"accel_sf_z", 80},
                {"accel_nonorth_yx", 60},
                {"accel_nonorth_zx", -45},
                {"accel_nonorth_zy", 90},
                {"misalignment_roll", 0.12},
                {"misalignment_pitch", -0.05},
                {"misalignment_yaw", 0.2},
                {"gyro_bias_x", truth.gyro.bias.x() / dph},
                {"gyro_bias_y", truth.gyro.bias.y() / dph},
                {"gyro_bias_z", truth.gyro.bias.z() / dph}});

  // Rate transfer on the outer axis, z, y and x down, 150 and 300 deg/s both ways, whole turns.
  const auto runs_plan = standard_rate_design({150, 300}, {1, 1});
  std::vector<RateRun> runs;
  int orientation = -1;
  for (const auto& plan : runs_plan) {
    if (plan.orientation != orientation) {
      command(2, 0, 0, 0, 200);  // stop the outer axis, then go to the next orientation
      ASSERT_TRUE(run_for_until(5s, [&] { return table->snapshot().all_stopped; }));
      move_to(plan.pose);
      orientation = plan.orientation;
    }
    runs.push_back(turn(plan));
  }
  command(2, 0, 0, 0, 200);
  RateTransferOptions rt;
  rt.spec = spec;
  auto rate = estimate_rate_transfer(runs, rt);
  ASSERT_TRUE(rate) << rate.error().message();
  const ImuCalibration calibration = combine_calibration(*multi, *rate);
  auto predicted = predict_calibration(positions, mp, runs_plan, rt);
  ASSERT_TRUE(predicted) << predicted.error().message();
  std::cout << "rate transfer, sigma0 " << rate->fit.sigma0 << "; combined:\n";
  std::vector<std::pair<std::string, double>> gyro_truth;
  const char* axes[] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    gyro_truth.push_back({std::string("gyro_sf_") + axes[i], config.gyro_scale_factor_ppm[i]});
    gyro_truth.push_back({std::string("gyro_asym_") + axes[i], config.gyro_scale_asymmetry_ppm[i]});
  }
  for (int t = 0; t < 6; ++t)
    gyro_truth.push_back({std::string("gyro_misalignment_") + misalignment_term_name(t),
                          config.gyro_misalignment_urad[std::size_t(t)]});
  expect_truth(calibration.fit, *predicted, gyro_truth, 0.2);
  // The scale factor is what the simulation gets to a small part of a ppm (noise only: the
  // sim's table turns at exactly its rate and the INS's clock is the time base).
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(calibration.errors.gyro.scale_factor(i), config.gyro_scale_factor_ppm[i] * 1e-6,
                0.5e-6);
  EXPECT_LT(rate->fit.sigma0, 3);
  EXPECT_LT(multi->fit.sigma0, 3);
  EXPECT_EQ(ins->counters().raw_imu_dropped, 0u);
}

}  // namespace
