#include "rig/daemon/session_taps.hpp"

#include <fmt/format.h>

#include "drivers/can/candump_log.hpp"

namespace rig::daemon {

void SessionTaps::record_into(std::shared_ptr<Session> session, std::string can_interface) {
  drain_table_log();  // what the table said until now belongs to the recording until now
  std::lock_guard lock(mutex_);
  table_log_->recording = session != nullptr;
  recording_ = std::move(session);
  can_log_ = recording_ ? &recording_->log("can.log") : nullptr;
  can_interface_ = std::move(can_interface);
}

std::shared_ptr<Session> SessionTaps::recording() const {
  std::lock_guard lock(mutex_);
  return recording_;
}

void SessionTaps::can_frame(const can::Frame& frame, can::TimePoint time) {
  std::lock_guard lock(mutex_);
  if (!can_log_) return;
  can_line_.clear();
  can::append_candump_line(can_line_, frame, time, can_interface_);
  can_line_ += '\n';
  can_log_->append(can_line_);
}

void SessionTaps::event(const nlohmann::json& e) {
  if (auto s = recording()) s->append_event(e);
}

TransactionSink SessionTaps::modbus_sink() {
  return [this](const std::string& device, const modbus::Transaction& t) {
    std::lock_guard lock(mutex_);
    if (recording_) recording_->log("modbus.log").append(modbus_log_line(device, t));
  };
}

TransactionSink SessionTaps::table_sink() {
  return [log = table_log_](const std::string& device, const modbus::Transaction& t) {
    if (!log->recording.load()) return;
    std::string line = modbus_log_line(device, t);
    std::lock_guard lock(log->mutex);
    if (log->bytes + line.size() > kMaxTableBytes) {
      ++log->dropped;
      return;
    }
    log->bytes += line.size();
    log->lines.push_back(std::move(line));
  };
}

void SessionTaps::drain_table_log() {
  std::vector<std::string> lines;
  std::uint64_t dropped = 0;
  {
    std::lock_guard lock(table_log_->mutex);
    lines.swap(table_log_->lines);
    table_log_->bytes = 0;
    dropped = std::exchange(table_log_->dropped, 0);
  }
  if (lines.empty() && dropped == 0) return;
  std::lock_guard lock(mutex_);
  if (!recording_) return;
  auto& log = recording_->log("modbus.log");
  for (const auto& line : lines)
    log.append(line);
  if (dropped > 0)
    log.append(
        fmt::format("{} table lines dropped: rigd's loop did not write them in time\n", dropped));
}

}  // namespace rig::daemon
