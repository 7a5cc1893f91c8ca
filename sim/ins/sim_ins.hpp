#pragma once
// The simulated INS: a CANopen node that speaks docs/icd.md §B on any `can::CanBus` (in rig-sim a
// port of the virtual bus; where the kernel has CAN it could be a SocketCanBus), on an Asio
// executor. It reads the true housing attitude and motion (`HousingMotion`) and its power line
// (`InsPowerLine`), and reports the attitude an INS with the configured sensor errors would
// (error_model.hpp, docs/methods.md §6).
//
// Life of the node:
//   power off    -> silent; pending sets and active sets gone (RAM), stored sets kept (file).
//   power on     -> power-on count + 1, turn-on biases drawn (mt19937_64(seed + count)); after
//                   `boot_delay`: every stored parameter block (misalignment, gyro calibration,
//                   accelerometer calibration; drivers/ins/ins_types.hpp) is read from
//                   non-volatile memory and checked against its CRC. Good: it becomes that
//                   block's active set and pending set. Bad: the block's defaults (zero,
//                   disabled) are active, its EMCY (0x5530, 0x5531, 0x5532) is sent after the
//                   boot-up and status bit 5 (and the raw IMU set's error bit of a sensor block)
//                   stays set until a boot with good blocks. The boot-up message (0x700+N [00])
//                   is sent; the node is pre-operational (heartbeat 0x7F every 0x1017 ms, SDO
//                   served, no stream), and starts aligning.
//   NMT start    -> operational: the four attitude frames every 0x1800/5 ms with a sample counter,
//                   and the four raw IMU frames every 0x1804/5 ms (0: none).
//   NMT stop     -> stopped: heartbeat 0x04 only (no stream, SDO not served, as CiA 301).
//   NMT pre-op   -> pre-operational.
//   NMT reset node (or fault `reboot()`) -> silent for `boot_delay`, then boots again (stored sets
//                   applied, alignment restarts, the raw IMU totals and time start from 0);
//                   turn-on biases are kept (no power cycle).
//   NMT reset communication -> 0x1017, 0x1800/5 and 0x1804/5 back to their defaults, boot-up
//                   again, pre-operational; parameters and alignment untouched.
//   Alignment: while `housing_moving()` the alignment restarts (status bits aligning + motion);
//   after `align_time` stationary the node is aligned (bit 0): the heading error is fixed by
//   gyrocompassing in the pose of that moment, then drifts at `heading_drift_dph`. Before that,
//   samples are sent with bit 1 (aligning) and bit 0 clear.
//
// The sensors (docs/methods.md §8): a gyro triad and an accelerometer triad in the sensor axes b
// with the error model of rig/math/imu_model.hpp: the turn-on biases, and from the configuration
// the scale factors (gyros: and their asymmetry), the misalignment terms (accelerometers: their
// three non-orthogonalities), the gyros' g-sensitivity, white noise (ARW, VRW). Their input is the
// truth: C_b^N = C_box^N_true (C_box^b)^T from the table's true kinematics (survey, axis and
// fixture errors included), the angle turned between two raw samples (the rotation between the
// two attitudes, or the mean rate times the interval for a turn above 1 rad), plus the Earth
// rate earth_rate_ned(latitude_deg) resolved in b, and the specific force C_N^b (0, 0, -g) with
// g = normal_gravity(latitude_deg) (WGS-84), plus the centripetal and tangential acceleration of
// `lever_arm_m` (default 0: the IMU at the axes' intersection). The raw IMU set samples on a grid
// of whole periods since the boot (the truth of the table's last integration step taken back to
// the grid instant along the housing's rate) and carries the running totals of the outputs,
// quantised to the wire's counts with the remainder carried (so nothing is lost to rounding),
// after the INS applied its active gyro and accelerometer calibration (when enabled, raw status
// bits 0 and 1).
//
// Attitude: C_b^N = C_box^N_true * (C_box^b)^T with C_box^b from the true misalignment; reported
// C_b^N_est = Exp(phi + noise) * C_b^N (error_model.hpp), where phi comes from what is left of
// the sensors' errors after the active calibration, in the pose of the moment: the accelerometer
// residual df = comp(f_measured) - f on gravity (bias, scale factor and non-orthogonality) for
// the level, the gyro residual on the Earth rate (bias, scale factor, misalignment,
// g-sensitivity) for the gyrocompass. Without a stored calibration and without scale-factor and
// misalignment truth, df and dw are the biases: the model as before. When the active
// misalignment set is enabled: out = C_b^N_est * C_box^b(active set), status bit 2.
//
// Object dictionary: exactly the entries of docs/icd.md §B, access rights as listed. Aborts:
// 0x05040001 bad command specifier, 0x06010002 write to a read-only entry, 0x06020000 no such
// object, 0x06090011 no such sub-index, 0x06070010 a download whose size is not the entry's type
// size, 0x06090030 value out of range (a parameter block value outside its declared range,
// enable not 0/1, latitude beyond +-90e6, sample period 0 or > 1000, raw period > 1000),
// 0x08000020 store/restore with the wrong signature, or a store that failed (fault, or the state
// file could not be written).
//
// Non-volatile memory: every block's stored set and its CRC as written, and the stored latitude.
// With `state_file` set it lives in that file (written to a temporary file, then renamed over
// it), so it survives a restart of rig-sim; otherwise in this object only. A file written before
// the sensor blocks existed reads as those blocks never stored (defaults, valid).
//
// Threading: the node lives on its executor; construct, `start()` and `stop()` there. `truth()`,
// `faults()` and the fault setters may be called from any thread (mutex / atomics; actions that
// touch the node are dispatched onto its executor).
//
// Worked example:
//
//   rig::sim::VirtualBus hub(io.get_executor());
//   auto port = hub.attach("vcan0", "ins");
//   rig::sim::SimulatedIns ins(io.get_executor(), *port, table, relay, config);
//   ins.start();                       // opens the port, watches the relay
//   ...                                // relay on -> boot-up after 0.5 s -> rig sends NMT start
//   ins.fail_next_store();             // the rig's next 0x1010 write gets abort 0x08000020
//   ins.reboot_at_next_upload();       // ... or: its next block write reboots the node instead
//   auto t = ins.truth();              // t.misalignment_deg, t.accel_bias_ug, t.power_on_count
#include <array>
#include <atomic>
#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <variant>

#include "drivers/can/can_bus.hpp"
#include "drivers/ins/canopen_codec.hpp"
#include "rig/math/imu_model.hpp"
#include "sim/ins/sim_ins_config.hpp"
#include "sim/world/rig_world.hpp"

namespace rig::sim {

/// What the simulation knows and the INS does not say: for rig-sim's control interface and tests.
struct SimInsTruth {
  Eigen::Vector3d misalignment_deg;  ///< true canonical misalignment, Euler321(C_box^b)
  Eigen::Vector3d accel_bias_ug;     ///< accelerometer bias, body axes, this power-on
  Eigen::Vector3d gyro_bias_dph;     ///< gyro bias, body axes, this power-on
  std::uint64_t power_on_count = 0;  ///< power-ons since construction (1 = the first)
  bool powered = false;
  bool booted = false;  ///< boot-up sent since the last power-on / reset
  bool aligned = false;
  std::uint8_t nmt_state = 0;  ///< heartbeat byte (0 while off or booting)
  /// Attitude error phi (N, E, D), deg, of the last sample sent, noise excluded (error_model.hpp).
  Eigen::Vector3d attitude_error_deg = Eigen::Vector3d::Zero();
  double heading_error_at_alignment_deg = 0;  ///< phi_D fixed by the gyrocompass
  bool stored_set_valid = true;  ///< every stored block passed its CRC at the last boot
  /// Per block (misalignment, gyro, accel): passed its CRC at the last boot.
  std::array<bool, 3> stored_block_valid{true, true, true};
  /// The sensors' true errors this power-on (SI, sensor axes; imu_model.hpp).
  rig::math::TriadErrors gyro, accel;
  Eigen::Matrix3d gyro_g_sensitivity = Eigen::Matrix3d::Zero();  ///< rad/s per m/s^2
  double gyro_arw_deg_rthr = 0, accel_vrw_ug_rthz = 0;
  /// The calibration the INS applies since its last boot (zero when none or disabled).
  rig::math::TriadErrors gyro_applied, accel_applied;
  bool gyro_calibration_applied = false, accel_calibration_applied = false;
  /// What the attitude errors come from, in the pose of the last attitude sample: the sensors'
  /// errors left after the applied calibration on gravity (micro-g) and on the Earth rate (deg/h).
  Eigen::Vector3d accel_residual_ug = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_residual_dph = Eigen::Vector3d::Zero();
  double gravity_mps2 = 0;  ///< the g the sensors see (WGS-84 normal gravity at the latitude)
  double latitude_deg = 0;  ///< where the INS is
  std::uint16_t raw_period_ms = 0;
  std::uint64_t raw_samples = 0;  ///< raw IMU samples sent since construction
};

/// The injectable faults, as they stand.
struct SimInsFaults {
  bool stream_stopped = false;
  bool fail_next_store = false;
  bool reboot_at_next_upload = false;
  bool frozen = false;
  bool wrong_sdo_index = false;
  bool sensor_fault = false;
};

class SimulatedIns {
 public:
  /// `bus`, `motion` and `power` must outlive the node.
  SimulatedIns(boost::asio::any_io_executor executor, can::CanBus& bus, const HousingMotion& motion,
               const InsPowerLine& power, SimInsConfig config);
  ~SimulatedIns();
  SimulatedIns(const SimulatedIns&) = delete;
  SimulatedIns& operator=(const SimulatedIns&) = delete;

  /// Opens the bus if needed, starts listening and watching the power line. The first tick sees
  /// the power line: a node whose line is already on boots as after a power-on.
  void start();
  /// Stops all timers and listening (the node goes quiet, as if unplugged). Idempotent.
  void stop();

  SimInsTruth truth() const;
  const SimInsConfig& config() const { return config_; }

  // ---- faults (each clearable; callable from any thread) ----
  /// Stop / resume the attitude stream (heartbeat and SDO go on).
  void stop_stream(bool on = true) { stream_stopped_ = on; }
  /// Reboot now, as NMT reset node would.
  void reboot();
  /// The next store (0x1010) gets abort 0x08000020 and stores nothing.
  void fail_next_store(bool on = true) { fail_next_store_ = on; }
  /// Reboot, without answering, at the rig's next write to a parameter block (0x2100, 0x2110,
  /// 0x2120): an INS that crashes as it is uploaded. The set written so far is lost with the
  /// reboot.
  void reboot_at_next_upload(bool on = true) { reboot_at_next_upload_ = on; }
  /// Keep sending the last sample's attitude and status (the counter still counts).
  void freeze(bool on = true) { frozen_ = on; }
  /// Answer every SDO request for index + 1 instead of its own (a hostile or broken peer).
  void answer_wrong_index(bool on = true) { wrong_index_ = on; }
  /// Sensor fault: EMCY 0x5000 and status bit 4 while on; clearing sends EMCY 0x0000.
  void sensor_fault(bool on = true) { sensor_fault_ = on; }
  /// Damage a stored block (one bit of its first value) without fixing its CRC: the next boot
  /// finds it bad (its EMCY, status bit 5, that block not applied). `block`: "misalignment"
  /// (default), "gyro" or "accel"; false for another key.
  bool corrupt_stored_set(const std::string& block = "misalignment");
  /// Clears every fault above (the stored set stays as it is).
  void clear_faults();
  SimInsFaults faults() const;

 private:
  static constexpr std::size_t kBlocks = 3;  // misalignment, gyro, accel (ins_types.hpp order)
  using BlockSets = std::array<rig::ins::BlockValues, kBlocks>;
  struct NvMemory {
    BlockSets sets;
    std::array<std::uint32_t, kBlocks> crcs{};             // as written at store time
    std::array<bool, kBlocks> readable{true, true, true};  // false: its lines could not be read
    std::int32_t latitude = 0;
  };
  enum class Phase { off, booting, running };
  // The raw IMU stream's integrator: the previous truth and the totals with their remainders.
  struct RawState {
    bool have_previous = false;
    std::chrono::steady_clock::time_point previous_time{};
    Eigen::Matrix3d previous_c_b_n = Eigen::Matrix3d::Identity();
    Eigen::Vector3d previous_rate_b = Eigen::Vector3d::Zero();      // housing rate, b axes
    Eigen::Vector3d previous_rate_box = Eigen::Vector3d::Zero();    // housing rate, box axes
    Eigen::Vector3d previous_force = Eigen::Vector3d::Zero();       // true specific force, b
    std::array<std::int64_t, 3> angle{}, velocity{};                // counts
    std::array<double, 3> angle_remainder{}, velocity_remainder{};  // fractions of a count
    std::uint8_t counter = 0;
    std::chrono::steady_clock::time_point boot{};
  };

  void tick();
  void schedule_tick();
  void power_on();
  void set_sensor_truth();  // from the configuration and this power-on's biases
  void power_off();
  /// Ends the heartbeat, attitude and raw loops (a later start_* begins them again).
  void stop_streams();
  void begin_reboot();
  void boot();
  void reset_communication();
  void start_heartbeat();
  void start_stream();
  void start_raw_stream();
  void send_sample();
  void send_raw_sample(std::chrono::steady_clock::time_point at);
  void on_frame(const can::Frame& frame);
  void on_nmt(const can::Frame& frame);
  void on_sdo(const can::Frame& frame);
  void send(const can::Frame& frame);
  void send_emcy(std::uint16_t code);
  std::uint8_t status_bits(bool moving) const;
  std::uint8_t raw_status_bits() const;
  std::uint8_t error_register() const;
  bool block_applied(std::size_t block) const;
  rig::math::TriadErrors applied(std::size_t block) const;
  // The sensors' errors left after the applied calibration, static in attitude c_b_n.
  Eigen::Vector3d accel_residual(const Eigen::Matrix3d& c_b_n) const;
  Eigen::Vector3d gyro_residual(const Eigen::Matrix3d& c_b_n) const;
  Eigen::Matrix3d true_c_box_b() const;

  // object dictionary: an abort code or the value
  struct OdValue {
    std::uint32_t value = 0;
    std::uint8_t size = 0;
  };
  std::variant<OdValue, std::uint32_t> od_read(std::uint16_t index, std::uint8_t sub) const;
  std::uint32_t od_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                         std::uint8_t size);  // 0 = done, else the abort code
  std::uint32_t store();
  std::uint32_t restore_defaults();

  NvMemory fresh_nv() const;
  NvMemory load_nv() const;
  bool save_nv(const NvMemory& nv);
  void update_truth();

  boost::asio::any_io_executor executor_;
  can::CanBus& bus_;
  const HousingMotion& motion_;
  const InsPowerLine& power_;
  SimInsConfig config_;
  std::shared_ptr<int> alive_ = std::make_shared<int>(0);
  boost::asio::steady_timer tick_timer_;
  boost::asio::steady_timer heartbeat_timer_;
  boost::asio::steady_timer stream_timer_;
  boost::asio::steady_timer raw_timer_;
  std::optional<can::ListenerId> listener_;
  bool started_ = false;

  // node state (executor only)
  Phase phase_ = Phase::off;
  bool powered_ = false;
  std::chrono::steady_clock::time_point boot_at_{};
  rig::ins::canopen::NmtState nmt_ = rig::ins::canopen::NmtState::pre_operational;
  std::uint16_t heartbeat_ms_ = 100;
  std::uint16_t period_ms_ = 10;
  std::uint16_t raw_period_ms_ = 5;
  std::uint64_t heartbeat_generation_ = 0;
  std::uint64_t stream_generation_ = 0;
  std::uint64_t raw_generation_ = 0;
  std::uint8_t counter_ = 0;
  bool aligned_ = false;
  std::chrono::steady_clock::time_point align_start_{}, aligned_at_{};
  double heading_error_rad_ = 0;  // phi_D at alignment
  BlockSets pending_, active_;
  std::array<bool, kBlocks> block_error_{};  // the stored block failed at the last boot
  std::int32_t latitude_ = 0;                // 0x2200/1, micro-deg
  std::optional<NvMemory> nv_in_memory_;
  std::uint64_t power_on_count_ = 0;
  Eigen::Vector3d accel_bias_ = Eigen::Vector3d::Zero();     // m/s^2
  Eigen::Vector3d gyro_bias_ = Eigen::Vector3d::Zero();      // rad/s
  rig::math::TriadErrors gyro_truth_, accel_truth_;          // this power-on
  Eigen::Matrix3d g_sensitivity_ = Eigen::Matrix3d::Zero();  // rad/s per m/s^2
  std::mt19937_64 rng_;
  std::mt19937_64 raw_rng_;  // the raw stream's noise: the attitude's sequence stays as it was
  RawState raw_;
  std::uint64_t raw_samples_ = 0;
  std::optional<rig::ins::canopen::WireSample> last_sample_;
  bool sensor_fault_seen_ = false;
  Eigen::Vector3d last_phi_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_accel_residual_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_gyro_residual_ = Eigen::Vector3d::Zero();

  // faults (any thread)
  std::atomic<bool> stream_stopped_{false}, fail_next_store_{false}, reboot_at_next_upload_{false},
      frozen_{false}, wrong_index_{false}, sensor_fault_{false};

  mutable std::mutex truth_mutex_;
  SimInsTruth truth_;
};

}  // namespace rig::sim
