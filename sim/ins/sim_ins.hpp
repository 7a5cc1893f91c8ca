#pragma once
// The simulated INS: a CANopen node that speaks docs/icd.md §B on any `can::CanBus` (in rig-sim a
// port of the virtual bus; where the kernel has CAN it could be a SocketCanBus), on an Asio
// executor. It reads the true housing attitude and motion (`HousingMotion`) and its power line
// (`InsPowerLine`), and reports the attitude an INS with the configured sensor errors would
// (error_model.hpp, docs/methods.md §6).
//
// Life of the node:
//   power off    -> silent; pending set and active set gone (RAM), stored set kept (file).
//   power on     -> power-on count + 1, turn-on biases drawn (mt19937_64(seed + count)); after
//                   `boot_delay`: the stored set is read from non-volatile memory and checked
//                   against its CRC. Good: it becomes the active set and the pending set. Bad:
//                   defaults (zero, disabled) are active, EMCY 0x5530 is sent after the boot-up
//                   and status bit 5 stays set until a boot with a good set. The boot-up message
//                   (0x700+N [00]) is sent; the node is pre-operational (heartbeat 0x7F every
//                   0x1017 ms, SDO served, no stream), and starts aligning.
//   NMT start    -> operational: the four attitude frames every 0x1800/5 ms with a sample counter.
//   NMT stop     -> stopped: heartbeat 0x04 only (no stream, SDO not served, as CiA 301).
//   NMT pre-op   -> pre-operational.
//   NMT reset node (or fault `reboot()`) -> silent for `boot_delay`, then boots again (stored set
//                   applied, alignment restarts); turn-on biases are kept (no power cycle).
//   NMT reset communication -> 0x1017 and 0x1800/5 back to their defaults, boot-up again,
//                   pre-operational; parameters and alignment untouched.
//   Alignment: while `housing_moving()` the alignment restarts (status bits aligning + motion);
//   after `align_time` stationary the node is aligned (bit 0): the heading error is fixed by
//   gyrocompassing in the pose of that moment, then drifts at `heading_drift_dph`. Before that,
//   samples are sent with bit 1 (aligning) and bit 0 clear.
//   Attitude: C_b^N = C_box^N_true * (C_box^b)^T with C_box^b from the true misalignment;
//   reported C_b^N_est = Exp(phi + noise) * C_b^N (error_model.hpp). When the active set is
//   enabled: out = C_b^N_est * C_box^b(active set), status bit 2.
//
// Object dictionary: exactly the entries of docs/icd.md §B, access rights as listed. Aborts:
// 0x05040001 bad command specifier, 0x06010002 write to a read-only entry, 0x06020000 no such
// object, 0x06090011 no such sub-index, 0x06070010 a download whose size is not the entry's type
// size, 0x06090030 value out of range (angles beyond +-5e6, enable not 0/1, latitude beyond +-90e6,
// sample period 0 or > 1000), 0x08000020 store/restore with the wrong signature, or a store that
// failed (fault, or the state file could not be written).
//
// Non-volatile memory: the stored set (roll, pitch, yaw, enable), its CRC as written, and the
// stored latitude. With `state_file` set it lives in that file (written to a temporary file,
// then renamed over it), so it survives a restart of rig-sim; otherwise in this object only.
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
//   ins.reboot_at_next_upload();       // ... or: its next 0x2100 write reboots the node instead
//   auto t = ins.truth();              // t.misalignment_deg, t.accel_bias_ug, t.power_on_count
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
  bool stored_set_valid = true;               ///< the stored set passed its CRC at the last boot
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
  void stop_stream(bool on = true);
  /// Reboot now, as NMT reset node would.
  void reboot();
  /// The next store (0x1010) gets abort 0x08000020 and stores nothing.
  void fail_next_store(bool on = true);
  /// Reboot, without answering, at the rig's next write to the misalignment set (0x2100): an INS
  /// that crashes as it is uploaded. The set written so far is lost with the reboot.
  void reboot_at_next_upload(bool on = true);
  /// Keep sending the last sample's attitude and status (the counter still counts).
  void freeze(bool on = true);
  /// Answer every SDO request for index + 1 instead of its own (a hostile or broken peer).
  void answer_wrong_index(bool on = true);
  /// Sensor fault: EMCY 0x5000 and status bit 4 while on; clearing sends EMCY 0x0000.
  void sensor_fault(bool on = true);
  /// Damage the stored set (one bit of the stored roll) without fixing its CRC: the next boot
  /// finds it bad (EMCY 0x5530, status bit 5, compensation not applied).
  void corrupt_stored_set();
  /// Clears every fault above (the stored set stays as it is).
  void clear_faults();
  SimInsFaults faults() const;

 private:
  struct WireSet {
    std::int32_t roll = 0, pitch = 0, yaw = 0;
    std::uint8_t enable = 0;
    bool operator==(const WireSet&) const = default;
  };
  struct NvMemory {
    WireSet set;
    std::int32_t latitude = 0;
    std::uint32_t crc = 0;  // as written at store time
    bool readable = true;   // false: the file could not be parsed
  };
  enum class Phase { off, booting, running };

  void tick();
  void schedule_tick();
  void power_on();
  void power_off();
  void begin_reboot();
  void boot();
  void reset_communication();
  void start_heartbeat();
  void start_stream();
  void send_sample();
  void on_frame(const can::Frame& frame);
  void on_nmt(const can::Frame& frame);
  void on_sdo(const can::Frame& frame);
  void send(const can::Frame& frame);
  void send_emcy(std::uint16_t code);
  std::uint8_t status_bits(bool moving) const;
  std::uint8_t error_register() const;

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
  std::optional<can::ListenerId> listener_;
  bool started_ = false;

  // node state (executor only)
  Phase phase_ = Phase::off;
  bool powered_ = false;
  std::chrono::steady_clock::time_point boot_at_{};
  rig::ins::canopen::NmtState nmt_ = rig::ins::canopen::NmtState::pre_operational;
  std::uint16_t heartbeat_ms_ = 100;
  std::uint16_t period_ms_ = 10;
  std::uint64_t heartbeat_generation_ = 0;
  std::uint64_t stream_generation_ = 0;
  std::uint8_t counter_ = 0;
  bool aligned_ = false;
  std::chrono::steady_clock::time_point align_start_{}, aligned_at_{};
  double heading_error_rad_ = 0;  // phi_D at alignment
  WireSet pending_, active_;
  bool stored_set_error_ = false;
  std::int32_t latitude_ = 0;  // 0x2200/1, micro-deg
  std::optional<NvMemory> nv_in_memory_;
  std::uint64_t power_on_count_ = 0;
  Eigen::Vector3d accel_bias_ = Eigen::Vector3d::Zero();  // m/s^2
  Eigen::Vector3d gyro_bias_ = Eigen::Vector3d::Zero();   // rad/s
  std::mt19937_64 rng_;
  std::optional<rig::ins::canopen::WireSample> last_sample_;
  bool sensor_fault_seen_ = false;
  Eigen::Vector3d last_phi_ = Eigen::Vector3d::Zero();

  // faults (any thread)
  std::atomic<bool> stream_stopped_{false}, fail_next_store_{false}, reboot_at_next_upload_{false},
      frozen_{false}, wrong_index_{false}, sensor_fault_{false};

  mutable std::mutex truth_mutex_;
  SimInsTruth truth_;
};

}  // namespace rig::sim
