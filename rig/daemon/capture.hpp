#pragma once
// A capture: the INS's attitude samples over a time window, averaged on SO(3) with
// rig::math's CaptureAccumulator, each sample written to the session.
//
// It lasts options.duration; with options.until_sigma_deg it ends earlier, once past
// min_duration and the standard error of the mean (CaptureStats::mean_sigma_deg, batch means) is
// at most until_sigma_deg on every axis; at `duration` it ends with the sigma it reached (the
// engine judges it).
//
// It fails (and says why) when a sample is not aligned (if required), when no sample arrived
// for `stale_after`, when the INS's heartbeat is lost, or when more than `max_lost_fraction` of
// the samples were lost (the INS's counter gaps plus dropped incomplete samples, from the
// driver's counters), or when the attitude is frozen (FrozenWatch). A stale or frozen stream or
// a lost heartbeat also asks the supervisor to stop the table (the `on_trip` callback).
//
// With options.imu it also averages the raw IMU stream over the same window (math::ImuWindow:
// constant work per sample, the means from the running totals); it fails when the raw stream is
// silent for `stale_after` (without stopping the table: the attitude still says the INS is
// there), reports a sensor fault, or loses more than `max_lost_fraction` of its samples. The raw
// frames themselves are in the session's can.log. A capture at a rate (options.rotate) ends on
// the INS's time instead: at the first raw sample whose increments cover the whole revolutions
// (procedure::CaptureRotation::window) to half a sample, at the latest 2 s after the window.
//
// Each sample comes with the alignment it belongs to (AlignmentCounter, below); the outcome
// names the one all its samples share. A realignment inside a capture cannot go unseen: the INS
// reports unaligned samples meanwhile, and a capture that requires alignment (the default)
// fails on the first one.
//
// Its end (done, failed or aborted) makes the session's raw logs durable before `done` runs:
// the fsync goes to `off_loop` (the daemon's heavy pool), so that a slow disk never holds the
// loop, and `done` follows on the loop once the capture's samples are on disk. A capture whose
// samples could not be written fails (Errc::io) rather than report data it cannot show.
//
// Threading: lives on the daemon's loop, like the Ins it reads; only the end's fsync runs
// elsewhere (the session then must outlive `done`, which the daemon's callback ensures).
//
// Worked example (on the loop):
//
//   auto cap = std::make_shared<Capture>(io.get_executor(), ins, session, options);
//   cap->on_trip = [&](const std::string& why) { supervisor.trip(why); };
//   cap->off_loop = [&](auto job, auto then) { pool.run(std::move(job), std::move(then)); };
//   cap->start([](rig::Result<Capture::Outcome> r) { ... r->stats.mean ... });
//   // the daemon forwards samples and INS events: cap->add(sample, alignments.add(sample));
//   // cap->ins_event(event); and with options.imu the raw samples: cap->add_raw(raw);
#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "drivers/ins/ins.hpp"
#include "rig/base/result.hpp"
#include "rig/math/capture_stats.hpp"
#include "rig/math/imu_window.hpp"
#include "rig/procedure/rig_ops.hpp"
#include "rig/session/session.hpp"

namespace rig::daemon {

/// One CSV line of a capture file: "time,counter,status,qw,qx,qy,qz,roll,pitch,heading".
///   sample_csv_header() == "time,counter,status,qw,qx,qy,qz,roll_deg,pitch_deg,heading_deg\n"
std::string sample_csv_header();
std::string sample_csv_line(const ins::AttitudeSample& sample);

/// Sees a frozen attitude: samples keep arriving (the INS's counter counts) but roll, pitch and
/// heading repeat exactly. At the INS's 1e-6 deg resolution a live INS's noise changes them on
/// every sample, so identical values for `after` mean its navigation output is stuck. An `after`
/// of zero turns the check off (for an INS whose output is quantised coarsely).
///
///   FrozenWatch watch(std::chrono::milliseconds(500));
///   if (auto why = watch.add(sample)) fail(*why);
///   // "attitude frozen: roll, pitch and heading unchanged over 51 samples (0.50 s) while ..."
class FrozenWatch {
 public:
  explicit FrozenWatch(procedure::Seconds after) : after_(after) {}
  /// The reason once the values have not changed for `after`; nullopt while they do.
  std::optional<std::string> add(const ins::AttitudeSample& sample);

 private:
  procedure::Seconds after_;
  std::optional<ins::AttitudeSample> first_;  ///< first sample of the current run of equal values
  std::size_t repeats_ = 0;
};

/// Counts the INS's alignments from its samples, so that a capture can say which alignment it
/// belongs to (procedure::CaptureResult::alignment; method 4 needs to know whether its two
/// readings share one). A new alignment begins with an aligned sample when the previous sample
/// was not aligned, when there was none (rigd started, or the INS booted: `restart`), or when
/// the previous one is more than `gap` older (either way: a clock step back counts too). A
/// power cycle or a silence can hide a realignment, so it is counted as one (conservative:
/// method 4 then takes the model of two alignments). A re-power shows as the INS's boot-up and
/// its unaligned samples while it aligns again; the gap is the backstop for what the rig did
/// not see (a lost boot-up, an INS that reports aligned from its first sample). It is 1 s:
/// twice a capture's default stale limit (so a capture fails as stale before a gap inside it
/// counts), 100 samples at 100 Hz, far more than the losses a capture accepts.
///
///   AlignmentCounter alignments;
///   alignments.add(aligned_sample_at_0s);    // 1
///   alignments.add(aligned_sample_at_0_01s); // 1
///   alignments.add(unaligned_sample);        // 0 (none)
///   alignments.add(aligned_sample);          // 2
///   alignments.add(aligned_sample_2s_later); // 3 (a gap)
class AlignmentCounter {
 public:
  static constexpr procedure::Seconds kGap{1.0};
  explicit AlignmentCounter(procedure::Seconds gap = kGap) : gap_(gap) {}
  /// The alignment `sample` belongs to (1, 2, ...); 0 for a sample that is not aligned.
  std::uint64_t add(const ins::AttitudeSample& sample);
  /// The INS booted: its next aligned sample begins a new alignment.
  void restart() { last_.reset(); }
  /// Alignments seen so far.
  std::uint64_t count() const { return count_; }

 private:
  procedure::Seconds gap_;
  std::optional<ins::AttitudeSample> last_;
  std::uint64_t count_ = 0;
};

class Capture : public std::enable_shared_from_this<Capture> {
 public:
  struct Outcome {
    math::CaptureStats stats;
    std::size_t lost = 0;
    bool compensated = true;
    std::chrono::system_clock::time_point started, finished;
    /// Times of the first and last sample averaged (what `rigctl replay` selects from can.log).
    std::chrono::system_clock::time_point first_sample, last_sample;
    /// The alignment of every sample averaged (AlignmentCounter); 0 when not known or when
    /// they came from more than one (a gap shorter than the stale limit can count as a new one).
    std::uint64_t alignment = 0;
    /// With options.imu: the raw IMU means over the window.
    std::optional<procedure::ImuCaptureResult> imu;
  };

  Capture(boost::asio::any_io_executor loop, ins::Ins& ins, Session* session,
          procedure::CaptureOptions options);

  /// Starts the window now; `done` runs once, on the loop.
  void start(std::function<void(Result<Outcome>)> done);
  /// `alignment`: the sample's, from the daemon's AlignmentCounter (0 = not known).
  void add(const ins::AttitudeSample& sample, std::uint64_t alignment = 0);
  /// A raw IMU sample; ignored unless options.imu.
  void add_raw(const ins::RawImuSample& sample);
  void ins_event(const ins::InsEvent& event);
  /// Ends the capture early with `Errc::aborted` + reason (the operator's abort, SIGTERM); before
  /// start() (the daemon waits for the raw stream to be switched on), start() ends it so.
  void abort(const std::string& reason);
  /// Ends the capture early with `Errc::unsafe` and the supervisor's reason (as its refusals
  /// read): the supervisor stopped the table.
  void safety_stop(const std::string& reason);
  bool finished() const { return !done_; }

  std::function<void(const std::string&)> on_trip;
  /// Runs `job` off the loop, then `then` on the loop (the end's fsync of the session's logs).
  /// Unset, both run at once on the caller's thread (a capture without a daemon, in tests).
  std::function<void(std::function<void()> job, std::function<void()> then)> off_loop;

 private:
  void fail(Error error, bool trip);
  /// abort/safety_stop: ends a running capture, or one not started yet when it starts.
  void end_early(Error error);
  void complete();
  /// Syncs the session's logs off the loop, then gives `result` to `done` on the loop.
  void end(Result<Outcome> result);
  void check_stale();
  /// With until_sigma_deg: past min_duration and the mean's standard error is small enough.
  bool precise_enough();
  /// The raw means at the end, or why there are none (options.imu only).
  Result<procedure::ImuCaptureResult> imu_outcome() const;

  boost::asio::any_io_executor loop_;
  ins::Ins& ins_;
  Session* session_;
  procedure::CaptureOptions options_;
  boost::asio::steady_timer end_timer_, stale_timer_;
  std::function<void(Result<Outcome>)> done_;
  math::CaptureAccumulator acc_;
  FrozenWatch frozen_;
  ins::InsCounters counters_at_start_;
  std::chrono::steady_clock::time_point last_sample_, started_, last_precision_check_{};
  Outcome outcome_;
  bool mixed_alignments_ = false;
  AppendLog* samples_log_ = nullptr;
  math::ImuWindow raw_;
  std::chrono::steady_clock::time_point last_raw_;
  double raw_temperature_sum_ = 0;
  std::size_t raw_count_ = 0;
  std::uint8_t raw_status_and_ = 0xFF;  ///< status bits every raw sample had
  bool started_once_ = false;
  std::optional<Error> early_end_;
};

}  // namespace rig::daemon
