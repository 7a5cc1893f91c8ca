#include "rig/daemon/capture.hpp"

#include <fmt/format.h>

namespace rig::daemon {

std::string sample_csv_header() {
  return "time,counter,status,qw,qx,qy,qz,roll_deg,pitch_deg,heading_deg\n";
}

std::string sample_csv_line(const ins::AttitudeSample& s) {
  auto us =
      std::chrono::duration_cast<std::chrono::microseconds>(s.time.time_since_epoch()).count();
  return fmt::format("{}.{:06d},{},{},{:.12f},{:.12f},{:.12f},{:.12f},{:.6f},{:.6f},{:.6f}\n",
                     us / 1000000, static_cast<int>(us % 1000000), static_cast<int>(s.counter),
                     static_cast<int>(s.status), s.attitude.w(), s.attitude.x(), s.attitude.y(),
                     s.attitude.z(), s.roll_deg, s.pitch_deg, s.heading_deg);
}

std::optional<std::string> FrozenWatch::add(const ins::AttitudeSample& s) {
  if (after_.count() <= 0) return std::nullopt;
  if (!first_ || s.roll_deg != first_->roll_deg || s.pitch_deg != first_->pitch_deg ||
      s.heading_deg != first_->heading_deg) {
    first_ = s;
    repeats_ = 0;
    return std::nullopt;
  }
  ++repeats_;
  const procedure::Seconds held = s.time - first_->time;
  if (held < after_) return std::nullopt;
  return fmt::format(
      "attitude frozen: roll, pitch and heading unchanged over {} samples ({:.2f} s, limit "
      "{:.2f} s) while the INS kept sending; its navigation output is stuck, power-cycle the INS",
      repeats_ + 1, held.count(), after_.count());
}

std::uint64_t AlignmentCounter::add(const ins::AttitudeSample& sample) {
  const bool continues = last_ && last_->aligned() && sample.time - last_->time <= gap_ &&
                         last_->time - sample.time <= gap_;
  last_ = sample;
  if (!sample.aligned()) return 0;
  if (!continues) ++count_;
  return count_;
}

Capture::Capture(boost::asio::any_io_executor loop, ins::Ins& ins, Session* session,
                 procedure::CaptureOptions options)
    : loop_(loop),
      ins_(ins),
      session_(session),
      options_(std::move(options)),
      end_timer_(loop),
      stale_timer_(loop),
      frozen_(options_.frozen_after) {}

void Capture::start(std::function<void(Result<Outcome>)> done) {
  if (early_end_) {  // aborted or stopped before it started
    done(std::move(*early_end_));
    return;
  }
  done_ = std::move(done);
  started_once_ = true;
  counters_at_start_ = ins_.counters();
  last_sample_ = std::chrono::steady_clock::now();
  started_ = last_sample_;
  last_raw_ = last_sample_;
  outcome_.started = std::chrono::system_clock::now();
  if (session_) {
    samples_log_ = &session_->log("captures/" + options_.name + ".csv");
    samples_log_->append(sample_csv_header());
  }
  auto self = shared_from_this();
  // At a rate the window ends on the INS's own time (add_raw); the timer is its deadline then.
  end_timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      options_.duration + (options_.rotate ? procedure::Seconds(2) : procedure::Seconds(0))));
  end_timer_.async_wait([self](const boost::system::error_code& ec) {
    if (!ec) self->complete();
  });
  check_stale();
}

void Capture::check_stale() {
  auto self = shared_from_this();
  auto period =
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(options_.stale_after / 4);
  stale_timer_.expires_after(period);
  stale_timer_.async_wait([self](const boost::system::error_code& ec) {
    if (ec || !self->done_) return;
    const auto now = std::chrono::steady_clock::now();
    auto age = now - self->last_sample_;
    if (self->options_.imu && age <= self->options_.stale_after &&
        now - self->last_raw_ > self->options_.stale_after) {
      // The attitude still arrives: the INS is there, only its raw stream is not; no stop.
      self->fail(Error(Errc::timeout,
                       fmt::format("capture {}: no raw IMU sample for {:.2f} s (limit {:.2f} s); "
                                   "the INS's raw IMU stream (0x1804/5) is off or lost",
                                   self->options_.name,
                                   std::chrono::duration<double>(now - self->last_raw_).count(),
                                   self->options_.stale_after.count())),
                 false);
      return;
    }
    if (age > self->options_.stale_after) {
      self->fail(Error(Errc::timeout,
                       fmt::format("capture {}: attitude stale, no INS sample for {:.2f} s "
                                   "(limit {:.2f} s); check the CAN link",
                                   self->options_.name, std::chrono::duration<double>(age).count(),
                                   self->options_.stale_after.count())),
                 true);
      return;
    }
    self->check_stale();
  });
}

void Capture::add(const ins::AttitudeSample& sample, std::uint64_t alignment) {
  if (!done_) return;
  last_sample_ = std::chrono::steady_clock::now();
  if (samples_log_) samples_log_->append(sample_csv_line(sample));
  if (options_.require_aligned && !sample.aligned()) {
    fail(Error(Errc::device_fault,
               fmt::format("capture {}: the INS is not aligned (status 0x{:02x}); wait for "
                           "alignment before capturing",
                           options_.name, static_cast<int>(sample.status))),
         false);
    return;
  }
  if (sample.status & ins::status_bit::sensor_fault) {
    fail(Error(Errc::device_fault, "capture " + options_.name + ": the INS reports a sensor fault"),
         false);
    return;
  }
  if (auto frozen = frozen_.add(sample)) {
    fail(Error(Errc::device_fault, "capture " + options_.name + ": " + *frozen), true);
    return;
  }
  if (!sample.compensated()) outcome_.compensated = false;
  if (acc_.add(sample.attitude)) {
    if (acc_.count() == 1) {
      outcome_.first_sample = sample.time;
      outcome_.alignment = alignment;
    } else if (alignment != outcome_.alignment) {
      mixed_alignments_ = true;
    }
    outcome_.last_sample = sample.time;
  }
  if (precise_enough()) complete();
}

void Capture::add_raw(const ins::RawImuSample& sample) {
  if (!done_ || !options_.imu) return;
  last_raw_ = std::chrono::steady_clock::now();
  if (sample.status & ins::raw_status_bit::sensor_fault) {
    fail(Error(Errc::device_fault,
               "capture " + options_.name + ": the INS's raw IMU stream reports a sensor fault"),
         false);
    return;
  }
  // The first sample of the window starts a segment whatever came before it.
  raw_.add(sample.ins_time_s(), sample.angle_rad(), sample.velocity_mps(),
           raw_count_ > 0 && sample.continuous);
  raw_temperature_sum_ += sample.temperature_c;
  raw_status_and_ &= sample.status;
  ++raw_count_;
  // At a rate: whole revolutions of the INS's time, to half a sample (frames that a busy host
  // delays would cut a wall-clock window short of them).
  if (options_.rotate &&
      raw_.duration_s() >= options_.rotate->window().count() - 0.5e-3 * ins::raw_imu_period_ms)
    complete();
}

Result<procedure::ImuCaptureResult> Capture::imu_outcome() const {
  auto mean = raw_.mean();
  if (!mean || !mean->angular_rate_sigma || !mean->specific_force_sigma ||
      !mean->angular_rate_std || !mean->specific_force_std)
    return Error(Errc::timeout,
                 fmt::format("capture {}: {} raw IMU samples in {:.1f} s, too few for a mean and "
                             "its standard error (16 intervals at least); is the raw IMU stream "
                             "(0x1804/5) on?",
                             options_.name, raw_count_, options_.duration.count()));
  procedure::ImuCaptureResult r;
  r.angular_rate = mean->angular_rate;
  r.specific_force = mean->specific_force;
  r.angular_rate_std = *mean->angular_rate_std;
  r.specific_force_std = *mean->specific_force_std;
  r.angular_rate_sigma = *mean->angular_rate_sigma;
  r.specific_force_sigma = *mean->specific_force_sigma;
  r.samples = mean->intervals;
  r.duration_s = mean->duration_s;
  r.temperature_c = raw_temperature_sum_ / static_cast<double>(raw_count_);
  r.gyro_calibrated = raw_status_and_ & ins::raw_status_bit::gyro_calibration_applied;
  r.accel_calibrated = raw_status_and_ & ins::raw_status_bit::accel_calibration_applied;
  const auto now = ins_.counters();
  r.lost = (now.raw_imu_gaps - counters_at_start_.raw_imu_gaps) +
           (now.raw_imu_dropped - counters_at_start_.raw_imu_dropped);
  const double total = static_cast<double>(raw_count_ + r.lost);
  const double lost_fraction = total > 0 ? static_cast<double>(r.lost) / total : 0;
  if (lost_fraction > options_.max_lost_fraction)
    return Error(Errc::device_fault,
                 fmt::format("capture {}: {} of {} raw IMU samples lost ({:.1f} %, limit {:.1f} "
                             "%); check the CAN bus load and wiring",
                             options_.name, r.lost, static_cast<std::size_t>(total),
                             100 * lost_fraction, 100 * options_.max_lost_fraction));
  return r;
}

bool Capture::precise_enough() {
  if (!options_.until_sigma_deg) return false;
  const auto now = std::chrono::steady_clock::now();
  if (now - started_ < options_.min_duration) return false;
  // The batch-means estimate changes slowly: look ten times a second, not at every sample.
  if (now - last_precision_check_ < std::chrono::milliseconds(100)) return false;
  last_precision_check_ = now;
  auto stats = acc_.finish();
  if (!stats || !stats->mean_sigma_deg) return false;
  return stats->mean_sigma_deg->maxCoeff() <= *options_.until_sigma_deg;
}

void Capture::ins_event(const ins::InsEvent& event) {
  if (!done_) return;
  if (event.kind == ins::InsEvent::Kind::heartbeat_lost ||
      event.kind == ins::InsEvent::Kind::boot_up)
    fail(Error(Errc::disconnected, "capture " + options_.name + ": " + event.message), true);
}

void Capture::abort(const std::string& reason) {
  end_early(Error(Errc::aborted, "capture " + options_.name + " aborted: " + reason));
}

void Capture::safety_stop(const std::string& reason) {
  end_early(Error(Errc::unsafe, reason));
}

void Capture::end_early(Error error) {
  if (done_)
    fail(std::move(error), false);
  else if (!started_once_ && !early_end_)
    early_end_ = std::move(error);
}

void Capture::fail(Error error, bool trip) {
  end_timer_.cancel();
  stale_timer_.cancel();
  if (!done_) return;
  // The stop first: it goes to the supervisor's thread at once, while the logs' fsync may take
  // a while on a busy disk.
  if (trip && on_trip) on_trip(error.message());
  end(std::move(error));
}

void Capture::end(Result<Outcome> result) {
  auto done = std::move(done_);
  done_ = nullptr;
  if (!session_) {
    done(std::move(result));
    return;
  }
  auto saved = std::make_shared<Result<void>>(ok());
  auto job = [session = session_, samples = samples_log_, saved] {
    *saved = samples ? samples->sync() : ok();
    (void)session->sync_logs();  // the other logs' errors: Session::finish reports them
  };
  auto then = [name = options_.name, done = std::move(done), result = std::move(result),
               saved]() mutable {
    if (result && !*saved)
      result = Error(Errc::io, fmt::format("capture {}: its samples are not saved in the session: "
                                           "{}; check the sessions directory's disk",
                                           name, saved->error().message()));
    done(std::move(result));
  };
  if (off_loop) return off_loop(std::move(job), std::move(then));
  job();
  then();
}

void Capture::complete() {
  if (!done_) return;
  outcome_.finished = std::chrono::system_clock::now();
  auto now = ins_.counters();
  outcome_.lost = (now.counter_gaps - counters_at_start_.counter_gaps) +
                  (now.samples_dropped - counters_at_start_.samples_dropped);
  auto stats = acc_.finish();
  if (!stats) {
    fail(Error(Errc::timeout, "capture " + options_.name + ": no INS sample in " +
                                  fmt::format("{:.1f} s", options_.duration.count())),
         false);
    return;
  }
  outcome_.stats = *stats;
  if (mixed_alignments_) outcome_.alignment = 0;
  double total = static_cast<double>(stats->count + outcome_.lost);
  double lost_fraction = total > 0 ? outcome_.lost / total : 0;
  if (lost_fraction > options_.max_lost_fraction) {
    fail(Error(Errc::device_fault,
               fmt::format("capture {}: {} of {} samples lost ({:.1f} %, limit {:.1f} %); check "
                           "the CAN bus load and wiring",
                           options_.name, outcome_.lost, static_cast<std::size_t>(total),
                           100 * lost_fraction, 100 * options_.max_lost_fraction)),
         false);
    return;
  }
  if (options_.imu) {
    auto imu = imu_outcome();
    if (!imu) {
      fail(imu.error(), false);
      return;
    }
    outcome_.imu = *imu;
  }
  end_timer_.cancel();
  stale_timer_.cancel();
  end(outcome_);
}

}  // namespace rig::daemon
