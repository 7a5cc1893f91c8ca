#pragma once
// The session taps: what writes the devices' raw traffic into the running session's logs. While
// a session records (record_into), every CAN frame goes to its can.log in candump format, the
// relay's Modbus transactions to its modbus.log, and the table's too; with no session recording
// they go nowhere. The daemon wires the devices to the taps; the taps know nothing of the
// devices.
//
// Threads: can_frame and the events run on the loop; the relay's sink runs on its worker thread
// (it writes under the taps' lock, a memory append); the table's sink runs on the supervisor's
// safety thread, which must not wait for a session's file, so each line is queued (the lock is
// held for a move of the line only) and written on the loop by drain_table_log (at each table
// status and whenever the recording changes). The queue is bounded: beyond kMaxTableBytes
// lines are counted, not kept (a loop stalled for minutes), and the count is written instead.
//
// Worked example:
//
//   rig::daemon::SessionTaps taps;
//   auto table = make_table(cfg.table, taps.table_sink());   // safety thread: queued
//   auto relay = make_relay(cfg.relay, taps.modbus_sink());  // worker thread: written
//   bus.add_listener([&](const rig::can::Frame& f, rig::can::TimePoint t, rig::can::Direction) {
//     taps.can_frame(f, t);
//   });
//   taps.record_into(session, "can0");   // a run began: its can.log, modbus.log
//   taps.drain_table_log();              // on the loop: the table's lines into modbus.log
//   taps.record_into(nullptr, "");       // the run ended: nothing is recorded
#include <atomic>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "drivers/can/can_bus.hpp"
#include "rig/daemon/devices.hpp"
#include "rig/session/session.hpp"

namespace rig::daemon {

class SessionTaps {
 public:
  static constexpr std::size_t kMaxTableBytes = 4 << 20;

  SessionTaps() = default;
  SessionTaps(const SessionTaps&) = delete;
  SessionTaps& operator=(const SessionTaps&) = delete;

  /// Records into `session` from now on (null: into nothing); `can_interface` is the bus's
  /// name as can.log lines carry it. The table's queued lines go to the session before.
  void record_into(std::shared_ptr<Session> session, std::string can_interface);
  /// The session recording now, or null (any thread).
  std::shared_ptr<Session> recording() const;

  /// One CAN frame (rx or tx) into can.log.
  void can_frame(const can::Frame& frame, can::TimePoint time);
  /// An event into events.jsonl (`e` has "time"); nothing without a recording.
  void event(const nlohmann::json& e);
  /// The sink of a device whose transactions may be written at once (the relay's worker).
  TransactionSink modbus_sink();
  /// The sink of the table on the safety thread: lines are only queued (see above).
  TransactionSink table_sink();
  /// The queued table lines into the recording's modbus.log (on the loop).
  void drain_table_log();

 private:
  struct TableLog {
    std::mutex mutex;
    std::vector<std::string> lines;
    std::size_t bytes = 0;
    std::uint64_t dropped = 0;
    std::atomic<bool> recording{false};
  };
  std::shared_ptr<TableLog> table_log_ = std::make_shared<TableLog>();
  mutable std::mutex mutex_;  ///< guards what follows (the relay's sink runs on its worker)
  std::shared_ptr<Session> recording_;
  AppendLog* can_log_ = nullptr;  ///< recording_'s can.log
  std::string can_interface_;
  std::string can_line_;  ///< reused for each can.log line
};

}  // namespace rig::daemon
