#include <fmt/format.h>

#include <atomic>
#include <boost/asio/post.hpp>
#include <cmath>
#include <mutex>
#include <optional>

#include "rig/daemon/daemon.hpp"
#include "rig/math/attitude.hpp"

namespace rig::daemon {

using procedure::Seconds;

template <class T>
Result<T> DaemonRigOps::call(std::function<void(Done<T>)> start, Seconds deadline, bool abortable,
                             bool safety_gated) {
  // The answer is handed over under the daemon's runs' wait mutex, which an abort or a safety
  // stop also takes before waking this thread: it sleeps until one of them, never polls.
  auto answer = std::make_shared<std::optional<Result<T>>>();
  auto wait = daemon_.runs().wait();
  boost::asio::post(daemon_.io(), [start = std::move(start), answer, wait] {
    start([answer, wait](Result<T> r) {
      {
        const std::lock_guard lock(wait->mutex);
        if (*answer) return;  // answered once already
        answer->emplace(std::move(r));
      }
      wait->woken.notify_all();
    });
  });
  using clock = std::chrono::steady_clock;
  auto limit = clock::now() + std::chrono::duration_cast<clock::duration>(deadline) +
               std::chrono::seconds(5);
  std::optional<clock::time_point> aborted_at;
  std::unique_lock lock(wait->mutex);
  for (;;) {
    if (*answer) return std::move(**answer);
    auto now = clock::now();
    if (safety_gated && daemon_.runs().safety_stopped())
      return Error(Errc::unsafe, daemon_.runs().safety_stop_reason());
    auto wake_at = limit;
    if (abortable && interruptible() && daemon_.runs().abort_requested()) {
      // Give the loop a moment to end the operation with its own reason (the supervisor's).
      if (!aborted_at) aborted_at = now;
      if (now - *aborted_at > std::chrono::seconds(2))
        return Error(Errc::aborted, daemon_.runs().abort_reason());
      wake_at =
          std::min(wake_at, *aborted_at + std::chrono::seconds(2) + std::chrono::milliseconds(1));
    }
    if (now > limit)
      return Error(Errc::timeout, fmt::format("the daemon did not answer within {:.0f} s",
                                              std::chrono::duration<double>(deadline).count() + 5));
    wait->woken.wait_until(lock, wake_at);
  }
}

template <class T>
Result<T> DaemonRigOps::safety_gated_call(std::function<void(Done<T>)> start, Seconds deadline) {
  if (daemon_.runs().safety_stopped())
    return Error(Errc::unsafe, daemon_.runs().safety_stop_reason());
  // A step waiting (settle, capture) when the supervisor stops the table ends at once with the
  // supervisor's reason, not later with a pass on data taken from a table that is not safe.
  auto result = call<T>(std::move(start), deadline, true, true);
  if (result.ok() && daemon_.runs().safety_stopped())
    return Error(Errc::unsafe, daemon_.runs().safety_stop_reason());
  return result;
}

Result<void> DaemonRigOps::set_ins_power(bool on) {
  return call<void>([this, on](Done<void> d) { daemon_.set_ins_power(on, std::move(d)); },
                    Seconds(10), false);
}

Result<void> DaemonRigOps::set_drives(bool on) {
  auto start = [this, on](Done<void> d) { daemon_.set_drives(on, std::move(d)); };
  // Switching the drives off is always safe (teardown, after a safety stop or an abort).
  if (!on) return call<void>(start, Seconds(10), false);
  return safety_gated_call<void>(start, Seconds(10));
}

Result<void> DaemonRigOps::wait_ins(procedure::InsCondition condition, Seconds timeout) {
  return safety_gated_call<void>(
      [this, condition, timeout](Done<void> d) {
        daemon_.ins_machine().wait(condition, timeout, d);
      },
      timeout);
}

Result<void> DaemonRigOps::move_pose(const math::Euler& pose,
                                     const procedure::MoveOptions& options) {
  auto axes = math::axes_for_housing_attitude(daemon_.geometry(), math::dcm_from_euler(pose));
  if (!axes) return Error(Errc::unsafe, axes.error().message());
  return move_axes(*axes, options);
}

Result<void> DaemonRigOps::move_axes(const math::AxisAngles& axes,
                                     const procedure::MoveOptions& options) {
  if (daemon_.runs().abort_requested()) return Error(Errc::aborted, daemon_.runs().abort_reason());
  return safety_gated_call<void>(
      [this, axes, options](Done<void> d) { daemon_.move_axes(axes, options, d); },
      options.timeout);
}

Result<procedure::SettleResult> DaemonRigOps::settle(const procedure::SettleOptions& options) {
  return safety_gated_call<procedure::SettleResult>(
      [this, options](Done<procedure::SettleResult> d) { daemon_.settle(options, d); },
      options.timeout);
}

Result<procedure::CaptureResult> DaemonRigOps::capture(const procedure::CaptureOptions& options) {
  if (daemon_.runs().abort_requested()) return Error(Errc::aborted, daemon_.runs().abort_reason());
  // At a rate: the spin-up, the settle and the stop too (the daemon's own waits bound them).
  Seconds deadline = options.duration + options.stale_after;
  if (const auto& r = options.rotate)
    deadline +=
        r->settle + Seconds(2 * (std::abs(r->rate_dps) /
                                     r->accel_dps2.value_or(daemon_.config().table.accel_dps2) +
                                 10));
  return safety_gated_call<procedure::CaptureResult>(
      [this, options](Done<procedure::CaptureResult> d) { daemon_.capture(options, d); }, deadline);
}

Result<void> DaemonRigOps::stop_table() {
  std::string reason =
      daemon_.runs().abort_requested() ? daemon_.runs().abort_reason() : "end of procedure";
  return call<void>([this, reason](Done<void> d) { daemon_.stop_table(reason, d); }, Seconds(10),
                    false);
}

Result<ins::Identity> DaemonRigOps::ins_identity() {
  return call<ins::Identity>([this](Done<ins::Identity> d) { daemon_.read_identity(d); },
                             Seconds(5));
}

Result<ins::ParameterSet> DaemonRigOps::read_pending() {
  return call<ins::ParameterSet>(
      [this](Done<ins::ParameterSet> d) { daemon_.ins().read_pending(d); }, Seconds(5));
}

Result<ins::ParameterSet> DaemonRigOps::read_active() {
  return call<ins::ParameterSet>(
      [this](Done<ins::ParameterSet> d) { daemon_.ins().read_active(d); }, Seconds(5));
}

Result<std::uint32_t> DaemonRigOps::read_stored_crc() {
  return call<std::uint32_t>([this](Done<std::uint32_t> d) { daemon_.ins().read_stored_crc(d); },
                             Seconds(5));
}

Result<void> DaemonRigOps::write_misalignment(const ins::ParameterSet& set) {
  return call<void>([this, set](Done<void> d) { daemon_.ins().write_misalignment(set, d); },
                    Seconds(10));
}

Result<ins::BlockValues> DaemonRigOps::read_block(const ins::ParameterBlock& block, bool active) {
  return call<ins::BlockValues>(
      [this, &block, active](Done<ins::BlockValues> d) {
        daemon_.ins().read_block(block, active ? ins::BlockSet::active : ins::BlockSet::pending, d);
      },
      Seconds(10));
}

Result<void> DaemonRigOps::write_block(const ins::ParameterBlock& block,
                                       const ins::BlockValues& values) {
  return call<void>(
      [this, &block, values](Done<void> d) { daemon_.ins().write_block(block, values, d); },
      Seconds(15));
}

Result<std::uint32_t> DaemonRigOps::read_block_crc(const ins::ParameterBlock& block) {
  return call<std::uint32_t>(
      [this, &block](Done<std::uint32_t> d) { daemon_.ins().read_block_crc(block, d); },
      Seconds(5));
}

Result<void> DaemonRigOps::store_parameters() {
  return call<void>([this](Done<void> d) { daemon_.ins().store(d); }, Seconds(10));
}

Result<void> DaemonRigOps::power_cycle(Seconds off_time, Seconds boot_timeout) {
  return call<void>([this, off_time, boot_timeout](
                        Done<void> d) { daemon_.power_cycle(off_time, boot_timeout, d); },
                    off_time + boot_timeout + Seconds(10));
}

Result<procedure::PromptAnswer> DaemonRigOps::prompt(const procedure::PromptRequest& request) {
  if (daemon_.runs().abort_requested()) return Error(Errc::aborted, daemon_.runs().abort_reason());
  // Unique over the daemon's restarts too (the seconds it started at), so an answer meant for
  // an earlier prompt never confirms this one.
  static std::atomic<std::uint64_t> counter{0};
  static const auto epoch = std::chrono::duration_cast<std::chrono::seconds>(
                                std::chrono::system_clock::now().time_since_epoch())
                                .count();
  const std::string id = fmt::format("p{:x}-{}", epoch, ++counter);
  auto answer = safety_gated_call<procedure::PromptAnswer>(
      [this, request, id](Done<procedure::PromptAnswer> d) {
        daemon_.prompts().open(request, id, std::move(d));
      },
      request.timeout);
  if (!answer) {
    // Whatever ended the wait (an abort, a safety stop, the daemon's deadline): the prompt is
    // not left open for an answer that would go nowhere.
    boost::asio::post(daemon_.io(), [this, id, why = answer.error().message()] {
      daemon_.prompts().close(id, why);
    });
  }
  return answer;
}

void DaemonRigOps::report_progress(const procedure::Progress& progress) {
  boost::asio::post(daemon_.io(), [this, progress] { daemon_.runs().progress(progress); });
}

}  // namespace rig::daemon
