// The daemon's measurements on the loop: a settle (the attitude's spread over a window) and a
// capture, where the table stands or while an axis turns at a rate (through the supervisor).
// Daemon's methods (daemon.hpp); the capture's own work is Capture's (capture.hpp).
#include <fmt/format.h>

#include <boost/asio/steady_timer.hpp>
#include <cmath>
#include <deque>

#include "drivers/table/axes.hpp"
#include "rig/daemon/daemon.hpp"
#include "rig/math/attitude.hpp"
#include "rig/math/capture_stats.hpp"

namespace rig::daemon {

using json = nlohmann::json;
using procedure::Seconds;

void Daemon::settle(const procedure::SettleOptions& options, Done<procedure::SettleResult> done) {
  struct Settle {
    std::deque<std::pair<std::chrono::steady_clock::time_point, Eigen::Quaterniond>> window;
    std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();
    std::chrono::steady_clock::time_point last_sample = started;
    double last_spread = 0;
    FrozenWatch frozen;
    boost::asio::steady_timer timer;
    Done<procedure::SettleResult> done;
    Settle(boost::asio::io_context& io, procedure::Seconds frozen_after)
        : frozen(frozen_after), timer(io) {}
  };
  if (settle_listener_) {
    done(Error(Errc::busy, "another settle is in progress"));
    return;
  }
  auto st = std::make_shared<Settle>(io_, options.frozen_after);
  st->done = std::move(done);
  auto window = std::chrono::duration_cast<std::chrono::steady_clock::duration>(options.window);
  double spread = options.spread_deg;
  auto finish = [this, st](Result<procedure::SettleResult> r) {
    settle_listener_ = nullptr;
    st->timer.cancel();
    auto d = std::move(st->done);
    if (d) d(std::move(r));
  };
  settle_listener_ = [this, st, window, spread, finish](const ins::AttitudeSample& s) {
    auto now = std::chrono::steady_clock::now();
    st->last_sample = now;
    if (auto frozen = st->frozen.add(s)) {
      std::string why = "settle: " + *frozen;
      supervisor_->trip(why);
      finish(Error(Errc::device_fault, why));
      return;
    }
    st->window.emplace_back(now, s.attitude);
    while (!st->window.empty() && now - st->window.front().first > window)
      st->window.pop_front();
    if (now - st->started < window || st->window.size() < 2) return;
    std::vector<Eigen::Quaterniond> qs;
    for (auto& [t, q] : st->window)
      qs.push_back(q);
    auto stats = math::summarize(qs);
    if (!stats) return;
    st->last_spread = stats->max_deviation_deg;
    if (stats->max_deviation_deg <= spread && s.aligned())
      finish(procedure::SettleResult{Seconds(now - st->started), stats->max_deviation_deg,
                                     stats->mean});
  };
  auto deadline = std::chrono::steady_clock::now() + to_ms(options.timeout);
  auto tick = std::make_shared<std::function<void()>>();
  *tick = [this, st, deadline, spread, finish, weak = std::weak_ptr(tick), options]() {
    if (!st->done) {
      return;
    }
    if (runs_->abort_requested()) {
      finish(Error(Errc::aborted, runs_->abort_reason()));
      return;
    }
    if (runs_->safety_stopped()) {
      finish(Error(Errc::unsafe, runs_->safety_stop_reason()));
      return;
    }
    // Like a capture: stale data or a lost INS ends the settle at once and stops the table,
    // rather than waiting out the timeout with a reason that hides the cause.
    const auto age = std::chrono::steady_clock::now() - st->last_sample;
    const bool lost = ins_->node_state() == ins::NodeState::lost;
    if (lost || age > options.stale_after) {
      std::string why =
          lost ? "settle: the INS was lost (no heartbeat); check its power and the CAN link"
               : fmt::format(
                     "settle: attitude stale, no INS sample for {:.2f} s (limit {:.2f} s); "
                     "check the CAN link",
                     std::chrono::duration<double>(age).count(), options.stale_after.count());
      supervisor_->trip(why);
      finish(Error(lost ? Errc::disconnected : Errc::timeout, why));
      return;
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      finish(Error(
          Errc::timeout,
          fmt::format("the INS did not settle within {:.0f} s: spread {:.4f} deg over "
                      "the last {:.1f} s, limit {:.4f} deg",
                      options.timeout.count(), st->last_spread, options.window.count(), spread)));
      return;
    }
    st->timer.expires_after(std::chrono::milliseconds(20));  // stale data is caught within 20 ms
    st->timer.async_wait([self = weak.lock()](const boost::system::error_code& ec) {
      if (!ec && self) (*self)();
    });
  };
  (*tick)();
}

void Daemon::capture(const procedure::CaptureOptions& options,
                     Done<procedure::CaptureResult> done) {
  if (options.rotate) return capture_at_rate(options, std::move(done));
  capture_here(options, std::move(done));
}

void Daemon::capture_at_rate(const procedure::CaptureOptions& options,
                             Done<procedure::CaptureResult> done) {
  if (auto named = procedure::check_capture_name(options.name); !named) return done(named.error());
  if (capture_) return done(Error(Errc::busy, "a capture is already running"));
  if (!supervisor_->connected())
    return done(
        Error(Errc::unsafe, "the table is not connected: " + supervisor_->last_stop_reason()));
  if (runs_->abort_requested()) return done(Error(Errc::aborted, runs_->abort_reason()));
  const procedure::CaptureRotation r = *options.rotate;
  const double accel = r.accel_dps2.value_or(config_.table.accel_dps2);
  const auto ramp = to_ms(Seconds(std::abs(r.rate_dps) / accel + 10));
  const std::string axis(table::to_string(r.axis));
  const std::string what =
      fmt::format("capture {}: the {} axis at {:.3f} deg/s", options.name, axis, r.rate_dps);
  event("capture", what + ": spinning up");
  // After the window (or a failure): brake and hold, and wait until the axis stands.
  auto stand = [this, r, ramp, what, done](Result<procedure::CaptureResult> c) mutable {
    supervisor_->hold(
        r.axis,
        [this, what, c = std::move(c), done = std::move(done)](Result<void> held) mutable {
          if (c && !held) return done(held.error().context(what + ": stopping the axis"));
          if (c) event("capture", what + ": the axis stands again");
          done(std::move(c));
        },
        ramp);
  };
  supervisor_->set_rate(
      r.axis, r.rate_dps, accel,
      [this, options, r, what, stand](Result<void> at) mutable {
        // The supervisor stopped the table itself when the rate did not come (or a fault).
        if (!at) return stand(at.error().context(what + ": spinning up"));
        auto timer = std::make_shared<boost::asio::steady_timer>(io_, to_ms(r.settle));
        timer->async_wait([this, timer, options, r, what,
                           stand](const boost::system::error_code&) mutable {
          if (runs_->abort_requested()) return stand(Error(Errc::aborted, runs_->abort_reason()));
          if (runs_->safety_stopped())
            return stand(Error(Errc::unsafe, runs_->safety_stop_reason()));
          const auto status = supervisor_->status();
          const auto* a = status ? status->find(r.axis) : nullptr;
          if (!a || !at_rate(*a, r.rate_dps))
            return stand(Error(
                Errc::device_fault,
                what + ": the table no longer turns at the rate after the settle (" +
                    (a ? fmt::format("{:.3f} deg/s, {}", a->rate_dps, table::describe(a->state))
                       : std::string("no status")) +
                    ")"));
          event("capture", what + fmt::format(": at the rate, averaging {} revolutions ({:.2f} s)",
                                              r.revolutions, r.window().count()));
          capture_here(options, std::move(stand));
        });
      },
      ramp);
}

void Daemon::capture_here(const procedure::CaptureOptions& options,
                          Done<procedure::CaptureResult> done) {
  if (auto named = procedure::check_capture_name(options.name); !named) {
    done(named.error());
    return;
  }
  if (capture_) {
    done(Error(Errc::busy, "a capture is already running"));
    return;
  }
  // On a rig with a table its status is part of the capture (the axes, that it did not move);
  // a rig without one (table: none) captures on manual fixtures only.
  const auto status_at_start = supervisor_->status();
  if (supervisor_->has_table() && !status_at_start) {
    done(Error(Errc::unsafe, "no table status: the table is not connected"));
    return;
  }
  const std::shared_ptr<Session> session = taps_.recording();
  auto cap = std::make_shared<Capture>(io_.get_executor(), *ins_, session.get(), options);
  cap->on_trip = [this](const std::string& why) { supervisor_->trip(why); };
  cap->off_loop = [this](std::function<void()> job, std::function<void()> then) {
    jobs_->run(std::move(job), std::move(then));
  };
  capture_ = cap;
  if (options.imu) {
    // The raw stream is off after every boot (docs/icd.md §B): switch it on, then start the
    // window; capture_ is set meanwhile, so a second capture is refused.
    ins_->sdo_download(
        ins::raw_imu_period_index, ins::raw_imu_period_sub, ins::raw_imu_period_ms, 2,
        [this, cap, options, session, status_at_start,
         done = std::move(done)](Result<void> on) mutable {
          if (!on) {
            capture_.reset();
            auto e = on.error().context("capture " + options.name +
                                        ": switching the raw IMU stream on (0x1804/5)");
            event("capture", e.message());
            done(std::move(e));
            return;
          }
          start_capture(cap, options, session, status_at_start, std::move(done));
        });
    return;
  }
  start_capture(cap, options, session, status_at_start, std::move(done));
}

void Daemon::start_capture(const std::shared_ptr<Capture>& cap,
                           const procedure::CaptureOptions& options,
                           const std::shared_ptr<Session>& session,
                           const std::optional<table::TableStatus>& status_at_start,
                           Done<procedure::CaptureResult> done) {
  event("capture", "capture " + options.name + " started");
  auto axes_of = [](const table::TableStatus& s) { return s.positions(); };
  // The capture counts as running until its files are on disk: its end is three hops (the
  // logs' fsync, then here, then its summary's file).
  auto ended = [this] {
    capture_.reset();
    auto waiting = std::move(after_capture_);
    after_capture_.clear();
    for (auto& then : waiting)
      then();
  };
  cap->start([this, options, session, status_at_start, axes_of, ended,
              done = std::move(done)](Result<Capture::Outcome> r) {
    if (!r) {
      ended();
      event("capture", r.error().message());
      done(r.error());
      return;
    }
    procedure::CaptureResult c;
    c.name = options.name;
    c.mean = r->stats.mean;
    c.spread_deg = r->stats.max_deviation_deg;
    c.std_deg = r->stats.std_deg;
    c.mean_sigma_deg = r->stats.mean_sigma_deg;
    c.samples = r->stats.count;
    c.lost = r->lost;
    c.compensated = r->compensated;
    c.pose = Eigen::Matrix3d::Identity();
    if (status_at_start) {
      c.axes = axes_of(*status_at_start);
      c.pose = math::housing_attitude(geometry_, *c.axes);
    }
    c.started = r->started;
    c.finished = r->finished;
    c.first_sample = r->first_sample;
    c.last_sample = r->last_sample;
    c.alignment = r->alignment;
    c.imu = r->imu;
    c.rotation = options.rotate;
    const auto status_end = supervisor_->status();
    if (const auto* a =
            status_end && options.rotate ? status_end->find(options.rotate->axis) : nullptr;
        options.rotate && (!a || !at_rate(*a, options.rotate->rate_dps))) {
      ended();
      done(Error(
          Errc::device_fault,
          fmt::format("capture {}: the table did not hold {:.3f} deg/s to the window's end "
                      "({}): repeat the capture",
                      options.name, options.rotate->rate_dps,
                      a ? fmt::format("{:.3f} deg/s, {}", a->rate_dps, table::describe(a->state))
                        : std::string("no status"))));
      return;
    }
    if (status_end && !options.rotate && c.axes) {
      auto end = axes_of(*status_end);
      const auto& start = *c.axes;
      double moved = std::max({std::abs(math::angle_difference(end.inner_deg, start.inner_deg)),
                               std::abs(math::angle_difference(end.middle_deg, start.middle_deg)),
                               std::abs(math::angle_difference(end.outer_deg, start.outer_deg))});
      if (moved > 0.01) {
        ended();
        done(Error(Errc::device_fault,
                   fmt::format("capture {}: the table moved {:.3f} deg during the capture",
                               options.name, moved)));
        return;
      }
    }
    // One summary, procedure::to_json, for the session file, result.json, the API's answer and
    // the captures stream: the same fields everywhere.
    const json summary = procedure::to_json(c);
    auto report = [this, c, summary, done, ended]() {
      ended();
      event("capture",
            fmt::format(
                "capture {} done: {} samples in {:.1f} s, spread {:.4f} deg{}", c.name, c.samples,
                std::chrono::duration<double>(c.finished - c.started).count(), c.spread_deg,
                c.mean_sigma_deg ? fmt::format(", sigma of the mean {:.5f} / {:.5f} / {:.5f} deg",
                                               c.mean_sigma_deg->x(), c.mean_sigma_deg->y(),
                                               c.mean_sigma_deg->z())
                                 : std::string()));
      publisher_->capture(summary);
      done(c);
    };
    if (!session) return report();
    // Its file is written (and fsynced) off the loop; the run hears of the capture once it is
    // on disk.
    auto written = std::make_shared<Result<void>>(ok());
    jobs_->run([session, name = options.name, summary,
                written] { *written = session->write_json("captures/" + name + ".json", summary); },
               [written, report, done, ended] {
                 if (!*written) {
                   ended();
                   return done(written->error().context("writing the capture to the session"));
                 }
                 report();
               });
  });
}

}  // namespace rig::daemon
