#include "drivers/ins/sample_assembler.hpp"

#include <fmt/format.h>

namespace rig::ins {

void SampleAssembler::reset() {
  phase_ = Phase::idle;
  next_ = 0;
  previous_counter_.reset();
}

void SampleAssembler::drop(std::string reason) {
  ++counters_.dropped;
  last_drop_reason_ = std::move(reason);
}

std::optional<AttitudeSample> SampleAssembler::feed(const can::Frame& frame, TimePoint time) {
  const auto position = canopen::pdo_index(node_, frame);
  if (!position) return std::nullopt;
  const int k = *position;

  if (phase_ == Phase::discarding) {
    if (k != 0) return std::nullopt;
    phase_ = Phase::idle;
  }
  if (phase_ == Phase::idle && k != 0) {
    drop(fmt::format("attitude frame 0x{:03X} arrived without frame 0x{:03X} of its sample",
                     frame.id, canopen::pdo_base[0] + node_));
    phase_ = Phase::discarding;
    return std::nullopt;
  }
  if (phase_ == Phase::collecting && k != next_) {
    if (k == 0) {
      drop(fmt::format("sample incomplete: frame 0x{:03X} missing before the next sample began",
                       canopen::pdo_base[next_] + node_));
    } else {
      drop(fmt::format("sample out of order: frame 0x{:03X} arrived where 0x{:03X} was expected",
                       frame.id, canopen::pdo_base[next_] + node_));
      phase_ = Phase::discarding;
      return std::nullopt;
    }
  }

  // k is the expected position (0 when starting a sample).
  bool decoded = true;
  std::string error;
  switch (k) {
    case 0:
      if (auto r = canopen::decode_roll_pitch(node_, frame)) {
        wire_ = {};
        wire_.roll = r->roll;
        wire_.pitch = r->pitch;
      } else {
        decoded = false;
        error = r.error().message();
      }
      break;
    case 1:
      if (auto r = canopen::decode_heading_status(node_, frame)) {
        wire_.heading = r->heading;
        wire_.status = r->status;
        wire_.counter = r->counter;
      } else {
        decoded = false;
        error = r.error().message();
      }
      break;
    case 2:
      if (auto r = canopen::decode_quaternion_wx(node_, frame)) {
        wire_.qw = r->qw;
        wire_.qx = r->qx;
      } else {
        decoded = false;
        error = r.error().message();
      }
      break;
    case 3:
      if (auto r = canopen::decode_quaternion_yz(node_, frame)) {
        wire_.qy = r->qy;
        wire_.qz = r->qz;
      } else {
        decoded = false;
        error = r.error().message();
      }
      break;
  }
  if (!decoded) {
    ++counters_.malformed_frames;
    drop("sample dropped: " + error);
    phase_ = Phase::discarding;
    return std::nullopt;
  }
  if (k < 3) {
    phase_ = Phase::collecting;
    next_ = k + 1;
    return std::nullopt;
  }

  phase_ = Phase::idle;
  next_ = 0;
  auto sample = canopen::to_attitude_sample(wire_, time);
  if (!sample) {
    drop("sample dropped: " + sample.error().message());
    return std::nullopt;
  }
  if (previous_counter_) {
    const std::uint8_t diff = static_cast<std::uint8_t>(wire_.counter - *previous_counter_);
    if (diff == 0)
      ++counters_.counter_repeats;
    else
      counters_.counter_gaps += diff - 1u;
  }
  previous_counter_ = wire_.counter;
  ++counters_.complete;
  return std::move(*sample);
}

}  // namespace rig::ins
