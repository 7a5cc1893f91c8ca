#pragma once
// An INS whose state the test sets: its node state, latest sample and counters, and the NMT
// commands it was sent. The rest of the driver interface does nothing (its handlers are never
// called): the daemon's parts under test read the INS, they do not talk CANopen to it.
#include <optional>
#include <vector>

#include "drivers/ins/ins.hpp"

namespace rig::daemon::test {

class ScriptedIns final : public rig::ins::Ins {
 public:
  rig::ins::InsCounters counters_now;
  rig::ins::NodeState node = rig::ins::NodeState::operational;
  std::optional<rig::ins::AttitudeSample> sample;
  std::vector<rig::ins::NmtCommand> nmt_sent;

  void start() override {}
  void stop() override {}
  rig::ins::NodeState node_state() const override { return node; }
  std::optional<rig::ins::AttitudeSample> latest_sample() const override { return sample; }
  rig::ins::InsCounters counters() const override { return counters_now; }
  void add_sample_listener(std::function<void(const rig::ins::AttitudeSample&)>) override {}
  void add_event_listener(std::function<void(const rig::ins::InsEvent&)>) override {}
  void nmt(rig::ins::NmtCommand command) override { nmt_sent.push_back(command); }
  void read_identity(rig::ins::Handler<rig::ins::Identity>) override {}
  void read_pending(rig::ins::Handler<rig::ins::ParameterSet>) override {}
  void read_active(rig::ins::Handler<rig::ins::ParameterSet>) override {}
  void read_stored_crc(rig::ins::Handler<std::uint32_t>) override {}
  void write_misalignment(const rig::ins::ParameterSet&, rig::ins::Handler<void>) override {}
  void store(rig::ins::Handler<void>) override {}
  void restore_defaults(rig::ins::Handler<void>) override {}
  void write_latitude(double, rig::ins::Handler<void>) override {}
  void add_raw_imu_listener(std::function<void(const rig::ins::RawImuSample&)>) override {}
  void read_block(const rig::ins::ParameterBlock&, rig::ins::BlockSet,
                  rig::ins::Handler<rig::ins::BlockValues>) override {}
  void write_block(const rig::ins::ParameterBlock&, const rig::ins::BlockValues&,
                   rig::ins::Handler<void>) override {}
  void read_block_crc(const rig::ins::ParameterBlock&, rig::ins::Handler<std::uint32_t>) override {}
  void sdo_upload(std::uint16_t, std::uint8_t, rig::ins::Handler<std::uint32_t>) override {}
  void sdo_download(std::uint16_t, std::uint8_t, std::uint32_t, std::uint8_t,
                    rig::ins::Handler<void>) override {}
};

}  // namespace rig::daemon::test
