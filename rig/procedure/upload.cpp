#include "rig/procedure/upload.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "rig/base/crc_text.hpp"
#include "rig/math/methods.hpp"

namespace rig::procedure {

namespace {

/// One run of the upload sequence (upload.hpp), step by step. Each step returns the outcome
/// when the sequence ends there, nothing when it goes on.
class ParameterUpload {
 public:
  using Ended = std::optional<UploadOutcome>;

  ParameterUpload(RigOps& ops, const UploadPlan& plan, std::vector<Measurement>& measurements)
      : ops_(ops), plan_(plan), measurements_(measurements), up_(out_.record) {
    up_.from = plan.from;
    up_.written = plan.set.on_wire();
    up_.expected_crc = ins::expected_crc(up_.written);
    up_.misalignment = plan.write_misalignment;
  }

  UploadOutcome finish(StepOutcome outcome, std::string message) {
    out_.outcome = outcome;
    up_.pass = outcome == StepOutcome::pass;
    up_.message = message;
    out_.message = std::move(message);
    return out_;
  }

  // The declared blocks of the plan, each with its record; nothing to write is an error.
  Ended declare_blocks() {
    for (const auto& b : plan_.blocks) {
      const auto* block = ins::parameter_block(b.key);
      if (!block || block->key == "misalignment")
        return finish(StepOutcome::error, "nothing written: '" + b.key +
                                              "' is not a sensor parameter block (gyro, accel)");
      blocks_.push_back(block);
      BlockUploadRecord r;
      r.key = b.key;
      r.written = b.values;
      r.expected_crc = ins::block_crc(b.values);
      up_.blocks.push_back(std::move(r));
    }
    if (!plan_.write_misalignment && blocks_.empty())
      return finish(StepOutcome::error, "nothing written: the upload names nothing to write");
    return std::nullopt;
  }

  // 1. Range check: nothing is written when a value is beyond its limit.
  Ended check_ranges() {
    if (plan_.write_misalignment) {
      const double limit = std::min(plan_.limit_deg, kInsMisalignmentRangeDeg);
      for (const auto& [name, value] : {std::pair{"roll_deg", up_.written.roll_deg},
                                        std::pair{"pitch_deg", up_.written.pitch_deg},
                                        std::pair{"yaw_deg", up_.written.yaw_deg}})
        measurements_.push_back(Measurement::within(name, value, -limit, limit, "deg"));
      if (auto range = math::check_misalignment_limit(
              {up_.written.roll_deg, up_.written.pitch_deg, up_.written.yaw_deg}, limit);
          !range)
        return finish(StepOutcome::fail, "nothing written: " + range.error().message());
    }
    for (std::size_t i = 0; i < blocks_.size(); ++i) {
      const auto problem = ins::range_problem(*blocks_[i], up_.blocks[i].written);
      measurements_.push_back(
          Measurement::equals(blocks_[i]->key + "_in_range", !problem.has_value(), true));
      if (problem) return finish(StepOutcome::fail, "nothing written: " + *problem);
    }
    return std::nullopt;
  }

  // 2. Keep the previous pending and active sets (as-found) of everything written.
  Ended keep_previous() {
    if (plan_.write_misalignment) {
      if (auto e =
              keep(ops_.read_pending(), up_.previous_pending, "reading the previous pending set"))
        return e;
      if (auto e = keep(ops_.read_active(), up_.previous_active, "reading the previous active set"))
        return e;
    }
    for (std::size_t i = 0; i < blocks_.size(); ++i) {
      const auto& block = *blocks_[i];
      if (auto e = keep(ops_.read_block(block, false), up_.blocks[i].previous_pending,
                        "reading the previous pending " + block.name))
        return e;
      if (auto e = keep(ops_.read_block(block, true), up_.blocks[i].previous_active,
                        "reading the previous active " + block.name))
        return e;
    }
    return std::nullopt;
  }

  // 3. Write each set and read it back: a difference stores nothing.
  Ended write_and_read_back() {
    if (plan_.write_misalignment) {
      if (auto w = ops_.write_misalignment(up_.written); !w)
        return call_failed(w.error(), "writing " + up_.written.text());
      auto back = ops_.read_pending();
      if (!back) return call_failed(back.error(), "reading the written set back");
      up_.read_back = *back;
      const bool back_ok = *back == up_.written;
      measurements_.push_back(Measurement::equals("read_back_equal", back_ok, true));
      if (!back_ok)
        return finish(StepOutcome::fail, "read back " + back->text() + " differs from written " +
                                             up_.written.text() + "; nothing was stored");
    }
    for (std::size_t i = 0; i < blocks_.size(); ++i) {
      auto& b = up_.blocks[i];
      const auto& block = *blocks_[i];
      if (auto w = ops_.write_block(block, b.written); !w)
        return call_failed(w.error(),
                           "writing the " + block.name + " " + ins::block_text(block, b.written));
      auto back = ops_.read_block(block, false);
      if (!back) return call_failed(back.error(), "reading the written " + block.name + " back");
      b.read_back = *back;
      const bool back_ok = *back == b.written;
      measurements_.push_back(Measurement::equals(block.key + "_read_back_equal", back_ok, true));
      if (!back_ok)
        return finish(StepOutcome::fail,
                      "the " + block.name + " read back " + ins::block_text(block, *back) +
                          " differs from the written " + ins::block_text(block, b.written) +
                          "; nothing was stored");
    }
    return std::nullopt;
  }

  // 4. Store once for all and re-power the INS.
  Ended store_and_repower() {
    if (auto st = ops_.store_parameters(); !st)
      return call_failed(st.error(), "storing the parameters");
    up_.stored = true;
    if (auto pc = ops_.power_cycle(plan_.off, plan_.boot_timeout); !pc)
      return call_failed(pc.error(), "re-powering the INS after the store");
    return std::nullopt;
  }

  // 5. Read each active set and its stored CRC (as-left); the first difference fails the
  // upload, after every set was read.
  UploadOutcome read_active_and_crc() {
    std::string problem;
    if (plan_.write_misalignment) {
      if (auto e =
              keep(ops_.read_active(), up_.active, "reading the active set after the re-power"))
        return *e;
      if (auto e = keep(ops_.read_stored_crc(), up_.stored_crc,
                        "reading the stored CRC after the re-power"))
        return *e;
      const auto& after = *up_.active;
      const auto crc = *up_.stored_crc;
      const bool active_ok = after == up_.written;
      measurements_.push_back(Measurement::equals("active_equal", active_ok, true));
      measurements_.push_back(
          Measurement::equals("stored_crc", format_crc(crc), format_crc(up_.expected_crc)));
      if (!active_ok)
        problem = "after the re-power the active set " + after.text() +
                  " differs from the written " + up_.written.text();
      else if (crc != up_.expected_crc)
        problem = "after the re-power the stored CRC " + format_crc(crc) +
                  " differs from the expected " + format_crc(up_.expected_crc) + " of " +
                  up_.written.text();
    }
    for (std::size_t i = 0; i < blocks_.size(); ++i) {
      auto& b = up_.blocks[i];
      const auto& block = *blocks_[i];
      if (auto e = keep(ops_.read_block(block, true), b.active,
                        "reading the active " + block.name + " after the re-power"))
        return *e;
      if (auto e = keep(ops_.read_block_crc(block), b.stored_crc,
                        "reading the stored " + block.name + " CRC after the re-power"))
        return *e;
      const auto& after = *b.active;
      const auto crc = *b.stored_crc;
      const bool active_ok = after == b.written;
      measurements_.push_back(Measurement::equals(block.key + "_active_equal", active_ok, true));
      measurements_.push_back(Measurement::equals(block.key + "_stored_crc", format_crc(crc),
                                                  format_crc(b.expected_crc)));
      if (!problem.empty()) continue;
      if (!active_ok)
        problem = "after the re-power the active " + block.name + " " +
                  ins::block_text(block, after) + " differs from the written " +
                  ins::block_text(block, b.written);
      else if (crc != b.expected_crc)
        problem = "after the re-power the stored " + block.name + " CRC " + format_crc(crc) +
                  " differs from the expected " + format_crc(b.expected_crc);
    }
    if (!problem.empty()) return finish(StepOutcome::fail, problem);
    return finish(StepOutcome::pass, "");
  }

 private:
  // Keeps what a read gave in `into`; a failed read ends the upload, saying what it was doing.
  template <class T, class Into>
  Ended keep(Result<T> read, Into& into, const std::string& doing) {
    if (!read) return call_failed(read.error(), doing);
    into = *read;
    return std::nullopt;
  }

  UploadOutcome call_failed(const Error& e, const std::string& doing) {
    return finish(e == Errc::aborted ? StepOutcome::aborted : StepOutcome::fail,
                  doing + ": " + e.message());
  }

  RigOps& ops_;
  const UploadPlan& plan_;
  std::vector<Measurement>& measurements_;
  UploadOutcome out_;
  UploadRecord& up_;
  std::vector<const ins::ParameterBlock*> blocks_;
};

}  // namespace

UploadOutcome upload_parameter_set(RigOps& ops, const UploadPlan& plan,
                                   std::vector<Measurement>& measurements) {
  ParameterUpload upload(ops, plan, measurements);
  if (auto ended = upload.declare_blocks()) return *ended;
  if (auto ended = upload.check_ranges()) return *ended;
  if (auto ended = upload.keep_previous()) return *ended;
  // From the first write on, the sequence runs to its end: the record must say what the INS
  // holds, not where an abort happened to fall.
  RigOps::Uninterruptible whole(ops);
  if (auto ended = upload.write_and_read_back()) return *ended;
  if (auto ended = upload.store_and_repower()) return *ended;
  return upload.read_active_and_crc();
}

}  // namespace rig::procedure
