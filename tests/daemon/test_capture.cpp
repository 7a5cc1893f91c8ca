// Captures: the SO(3) mean of the samples, and the failures (not aligned, stale, samples lost,
// heartbeat lost) with their reasons. The INS here is a scripted one: samples are fed by the test.
// The end's fsync: this file defines fsync(2) for the whole test binary (the session's calls
// come here), to see on which thread each one runs and to make one wait or fail.
#include <gtest/gtest.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <cerrno>
#include <climits>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <thread>

#include "rig/api/job_pool.hpp"
#include "rig/daemon/capture.hpp"
#include "rig/math/attitude.hpp"
#include "scripted_ins.hpp"

namespace {

struct FsyncCall {
  std::thread::id thread;
  std::string path;
};

// What fsync saw, and what it does before the real one (nullopt: go on; an errno: fail so).
std::mutex fsync_mutex;
std::vector<FsyncCall> fsync_calls;
std::function<std::optional<int>(const std::string& path)> fsync_hook;

}  // namespace

extern "C" int fsync(int fd) {
  char link[64], target[PATH_MAX];
  std::snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
  const ssize_t n = ::readlink(link, target, sizeof target - 1);
  const std::string path(target, n > 0 ? static_cast<std::size_t>(n) : 0);
  std::function<std::optional<int>(const std::string&)> hook;
  {
    std::lock_guard lock(fsync_mutex);
    fsync_calls.push_back({std::this_thread::get_id(), path});
    hook = fsync_hook;
  }
  if (hook)
    if (auto fail = hook(path)) {
      errno = *fail;
      return -1;
    }
  return static_cast<int>(::syscall(SYS_fsync, fd));
}

namespace {

using namespace std::chrono;
using rig::Errc;
using rig::daemon::Capture;

using rig::daemon::test::ScriptedIns;  // a capture reads only its counters

class CaptureTest : public ::testing::Test {
 protected:
  rig::ins::AttitudeSample sample(double roll,
                                  std::uint8_t status = rig::ins::status_bit::aligned) {
    rig::ins::AttitudeSample s;
    s.time = system_clock::now();
    s.attitude = rig::math::quaternion_from_euler({roll, 0, 0});
    s.roll_deg = roll;
    s.status = status;
    return s;
  }
  // Feeds a sample every 10 ms (from `make`, nullopt = none) until the capture ends or 10 s.
  template <class Make>
  std::optional<rig::Result<Capture::Outcome>> run(rig::procedure::CaptureOptions o, Make make) {
    auto cap = std::make_shared<Capture>(io_.get_executor(), ins_, nullptr, o);
    cap->on_trip = [&](const std::string& why) { trips_.push_back(why); };
    std::optional<rig::Result<Capture::Outcome>> out;
    cap->start([&](rig::Result<Capture::Outcome> r) { out = std::move(r); });
    auto deadline = steady_clock::now() + seconds(10);
    int n = 0;
    while (!out && steady_clock::now() < deadline) {
      io_.run_for(milliseconds(10));
      if (raw_feed_) raw_feed_(*cap, n);
      if (auto s = make(n++)) cap->add(*s, alignments_ ? alignments_->add(*s) : 0);
    }
    return out;
  }
  boost::asio::io_context io_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> guard_ =
      boost::asio::make_work_guard(io_);
  ScriptedIns ins_;
  std::vector<std::string> trips_;
  rig::daemon::AlignmentCounter* alignments_ = nullptr;  ///< gives each sample its alignment
  /// Called every 10 ms tick before the attitude sample: feeds raw IMU samples.
  std::function<void(Capture&, int)> raw_feed_;
};

// Raw IMU samples of a sensor at a constant rate and force, 5 ms apart (two per 10 ms tick),
// totals integrated from per-sample values with white noise, as the INS streams them.
class RawStream {
 public:
  Eigen::Vector3d rate{1e-4, -2e-4, 7e-5}, force{0.01, -0.02, -9.8};
  double noise_rate = 1e-4, noise_force = 1e-3;
  std::uint8_t status = rig::ins::raw_status_bit::gyro_calibration_applied;
  void feed(Capture& cap, int samples = 2) {
    for (int i = 0; i < samples; ++i) {
      const Eigen::Vector3d r = rate + noise_rate * Eigen::Vector3d(n_(rng_), n_(rng_), n_(rng_));
      const Eigen::Vector3d f = force + noise_force * Eigen::Vector3d(n_(rng_), n_(rng_), n_(rng_));
      angle_ += r * 0.005;
      velocity_ += f * 0.005;
      rig::ins::RawImuSample s;
      s.time = system_clock::now();
      time_us_ += 5000;
      s.ins_time_us = time_us_;
      s.counter = static_cast<std::uint8_t>(time_us_ / 5000);
      s.status = status;
      s.temperature_c = 25.5;
      for (int k = 0; k < 3; ++k) {
        s.angle_counts[static_cast<std::size_t>(k)] =
            std::llround(angle_[k] / rig::ins::raw_angle_rad_per_count);
        s.velocity_counts[static_cast<std::size_t>(k)] =
            std::llround(velocity_[k] / rig::ins::raw_velocity_mps_per_count);
      }
      s.continuous = true;
      cap.add_raw(s);
    }
  }

 private:
  std::mt19937_64 rng_{5};
  std::normal_distribution<double> n_{0, 1};
  Eigen::Vector3d angle_ = Eigen::Vector3d::Zero(), velocity_ = Eigen::Vector3d::Zero();
  std::uint64_t time_us_ = 1'000'000;
};

TEST_F(CaptureTest, MeanIsOnSo3AcrossTheRoll180Wrap) {
  rig::procedure::CaptureOptions o{.name = "wrap", .duration = milliseconds(300)};
  auto r = run(o, [&](int n) { return std::optional(sample(n % 2 ? 179.99 : -179.99)); });
  ASSERT_TRUE(r && r->ok()) << (r ? r->error().message() : "no result");
  auto e = rig::math::euler_from_quaternion((*r)->stats.mean);
  // Near 180 (an Euler average would give 0); exactly 180 only for equal counts of each.
  EXPECT_NEAR(std::abs(e.roll_deg), 180, 0.002);
  EXPECT_NEAR((*r)->stats.max_deviation_deg, 0.01, 0.002);
  EXPECT_GT((*r)->stats.count, 5u);
  EXPECT_TRUE(trips_.empty());
}

TEST_F(CaptureTest, UnalignedSampleFails) {
  rig::procedure::CaptureOptions o{.name = "c", .duration = seconds(2)};
  auto r = run(o, [&](int n) { return std::optional(sample(0, n < 3 ? 1 : 2)); });
  ASSERT_TRUE(r && !r->ok());
  EXPECT_NE(r->error().message().find("not aligned"), std::string::npos) << r->error().message();
}

TEST_F(CaptureTest, StaleStreamFailsAndStopsTheTable) {
  rig::procedure::CaptureOptions o{
      .name = "c", .duration = seconds(5), .stale_after = milliseconds(200)};
  auto r = run(o, [&](int n) { return n < 5 ? std::optional(sample(0)) : std::nullopt; });
  ASSERT_TRUE(r && !r->ok());
  EXPECT_NE(r->error().message().find("attitude stale"), std::string::npos) << r->error().message();
  ASSERT_EQ(trips_.size(), 1u);
}

TEST_F(CaptureTest, LostSamplesBeyondTheLimitFail) {
  rig::procedure::CaptureOptions o{
      .name = "c", .duration = milliseconds(300), .max_lost_fraction = 0.05};
  auto r = run(o, [&](int) {
    ins_.counters_now.counter_gaps += 1;  // one lost for each one delivered: 50 %
    return std::optional(sample(0));
  });
  ASSERT_TRUE(r && !r->ok());
  EXPECT_NE(r->error().message().find("samples lost"), std::string::npos) << r->error().message();
}

TEST_F(CaptureTest, FrozenAttitudeFailsAndStopsTheTable) {
  rig::procedure::CaptureOptions o{
      .name = "c", .duration = seconds(5), .frozen_after = milliseconds(200)};
  auto r = run(o, [&](int n) {
    auto s = sample(n < 5 ? 0.001 * n : 0.004);  // alive, then the same values
    s.counter = static_cast<std::uint8_t>(n);    // while the counter goes on counting
    return std::optional(s);
  });
  ASSERT_TRUE(r && !r->ok());
  EXPECT_NE(r->error().message().find("attitude frozen"), std::string::npos)
      << r->error().message();
  ASSERT_EQ(trips_.size(), 1u);
}

// Until precise enough: white noise of 0.001 deg reaches a standard error of 0.0004 deg within
// a few samples, so the capture ends at min_duration, long before its 5 s; one asked for more
// than it can reach ends at its max with the sigma it reached (the engine fails the step).
TEST_F(CaptureTest, UntilSigmaEndsAtMinWhenPreciseAndAtMaxWhenNot) {
  std::mt19937_64 rng(13);
  std::normal_distribution<double> noise(0, 0.001);
  auto noisy = [&](int) { return std::optional(sample(noise(rng))); };
  rig::procedure::CaptureOptions o{.name = "c",
                                   .duration = seconds(5),
                                   .until_sigma_deg = 0.0004,
                                   .min_duration = milliseconds(300)};
  const auto t0 = steady_clock::now();
  auto r = run(o, noisy);
  ASSERT_TRUE(r && r->ok()) << (r ? r->error().message() : "no result");
  EXPECT_LT(steady_clock::now() - t0, seconds(2));
  ASSERT_TRUE((*r)->stats.mean_sigma_deg);
  EXPECT_LE((*r)->stats.mean_sigma_deg->maxCoeff(), 0.0004);
  EXPECT_GE((*r)->stats.count, 16u);

  o.until_sigma_deg = 1e-7;
  o.duration = seconds(1);  // at least 16 samples even on a loaded machine
  o.min_duration = milliseconds(100);
  r = run(o, noisy);
  ASSERT_TRUE(r && r->ok()) << (r ? r->error().message() : "no result");
  ASSERT_TRUE((*r)->stats.mean_sigma_deg);
  EXPECT_GT((*r)->stats.mean_sigma_deg->x(), 1e-7);
  EXPECT_GE((*r)->finished - (*r)->started, milliseconds(990));
}

// A safety stop ends the capture as the supervisor's error (the run ends "error"), an abort as
// the operator's (the run ends "aborted"); neither trips the supervisor again.
TEST_F(CaptureTest, SafetyStopIsUnsafeAndAbortIsAborted) {
  for (bool safety : {true, false}) {
    rig::procedure::CaptureOptions o{.name = "c", .duration = seconds(5)};
    auto cap = std::make_shared<Capture>(io_.get_executor(), ins_, nullptr, o);
    cap->on_trip = [&](const std::string& why) { trips_.push_back(why); };
    std::optional<rig::Result<Capture::Outcome>> out;
    cap->start([&](rig::Result<Capture::Outcome> r) { out = std::move(r); });
    cap->add(sample(0));
    if (safety)
      cap->safety_stop("interlock open: close the enclosure door");
    else
      cap->abort("procedure.abort by client 2");
    ASSERT_TRUE(out && !out->ok());
    EXPECT_EQ(out->error(), safety ? Errc::unsafe : Errc::aborted) << out->error().message();
    EXPECT_EQ(out->error().message(), safety ? "interlock open: close the enclosure door"
                                             : "capture c aborted: procedure.abort by client 2");
  }
  EXPECT_TRUE(trips_.empty());
}

// A new alignment: aligned after unaligned, after none (start, boot-up), after a gap over 1 s
// (either way on the clock); aligned samples 10 ms or 0.9 s apart stay in one.
TEST(AlignmentCounter, CountsRealignmentsBootsAndGaps) {
  rig::daemon::AlignmentCounter alignments;
  const auto aligned = rig::ins::status_bit::aligned;
  rig::ins::AttitudeSample s;
  s.time = system_clock::now();
  auto at = [&](milliseconds later, std::uint8_t status) {
    s.time += later;
    s.status = status;
    return alignments.add(s);
  };
  EXPECT_EQ(at(milliseconds(0), 0), 0u);  // aligning: no alignment yet
  EXPECT_EQ(alignments.count(), 0u);
  EXPECT_EQ(at(milliseconds(10), aligned), 1u);
  EXPECT_EQ(at(milliseconds(10), aligned), 1u);
  EXPECT_EQ(at(milliseconds(900), aligned), 1u);  // a short silence: the same alignment
  EXPECT_EQ(at(milliseconds(10), 0), 0u);         // the INS lost its alignment
  EXPECT_EQ(at(milliseconds(10), aligned), 2u);
  EXPECT_EQ(at(milliseconds(1500), aligned), 3u);  // a gap may hide a re-power
  EXPECT_EQ(at(milliseconds(10), aligned), 3u);
  EXPECT_EQ(at(milliseconds(-2000), aligned), 4u);  // the clock stepped back
  alignments.restart();                             // a boot-up
  EXPECT_EQ(at(milliseconds(10), aligned), 5u);
  EXPECT_EQ(alignments.count(), 5u);
  // The gap is configurable (the daemon uses the default, 1 s).
  rig::daemon::AlignmentCounter tight(milliseconds(100));
  s.status = aligned;
  EXPECT_EQ(tight.add(s), 1u);
  s.time += milliseconds(200);
  EXPECT_EQ(tight.add(s), 2u);
}

// A capture names the alignment all its samples belong to; samples of two alignments (a gap
// shorter than its stale limit, counted as a realignment) leave it unknown; a realignment the
// INS reports (unaligned samples meanwhile) fails the capture.
TEST_F(CaptureTest, RecordsTheAlignmentOfItsSamples) {
  rig::daemon::AlignmentCounter alignments;
  alignments_ = &alignments;
  // Constant values: the frozen check would take the 2 s jump below for a stuck output.
  rig::procedure::CaptureOptions o{
      .name = "c", .duration = milliseconds(300), .frozen_after = seconds(0)};
  auto r = run(o, [&](int) { return std::optional(sample(0)); });
  ASSERT_TRUE(r && r->ok()) << (r ? r->error().message() : "no result");
  EXPECT_EQ((*r)->alignment, 1u);
  r = run(o, [&](int) { return std::optional(sample(0)); });  // the INS stayed aligned
  ASSERT_TRUE(r && r->ok());
  EXPECT_EQ((*r)->alignment, 1u);

  o.stale_after = seconds(3);
  r = run(o, [&](int n) {
    auto s = sample(0);
    if (n >= 3) s.time += seconds(2);  // as if 2 s passed after the third sample
    return std::optional(s);
  });
  ASSERT_TRUE(r && r->ok()) << (r ? r->error().message() : "no result");
  EXPECT_EQ((*r)->alignment, 0u);
  EXPECT_EQ(alignments.count(), 2u);  // one more at the gap

  o.stale_after = milliseconds(500);
  r = run(o, [&](int n) {
    return std::optional(sample(0, n == 3 ? 0 : rig::ins::status_bit::aligned));
  });
  ASSERT_TRUE(r && !r->ok());
  EXPECT_NE(r->error().message().find("not aligned"), std::string::npos) << r->error().message();
  o.require_aligned = false;
  r = run(o, [&](int n) {
    return std::optional(sample(0, n == 3 ? 0 : rig::ins::status_bit::aligned));
  });
  ASSERT_TRUE(r && r->ok()) << (r ? r->error().message() : "no result");
  EXPECT_EQ((*r)->alignment, 0u);
  alignments_ = nullptr;
}

// The end of a capture in a session: the logs' fsync runs on the pool, never on the loop, and
// the capture is reported done only once its samples are on disk. While the disk is slow the
// loop goes on: here the fsync of events.jsonl waits until the loop has written another event
// into the same session (which, were the sync holding the session's locks, could not happen:
// the fsync would wait out its 5 s and the test fail).
class CaptureEndTest : public CaptureTest {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("rig-capture-end-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    auto s = rig::daemon::Session::create(dir_, "t", "1", system_clock::now());
    ASSERT_TRUE(s) << s.error().message();
    session_ = std::move(*s);
    std::lock_guard lock(fsync_mutex);
    fsync_calls.clear();  // Session::create's own, on this thread, before any capture
  }
  void TearDown() override {
    {
      std::lock_guard lock(fsync_mutex);
      fsync_hook = nullptr;
    }
    session_.reset();
    std::filesystem::remove_all(dir_);
  }
  // Runs a 300 ms capture into the session, its end's work on `pool_`, samples every 10 ms.
  std::optional<rig::Result<Capture::Outcome>> capture() {
    rig::procedure::CaptureOptions o{.name = "c", .duration = milliseconds(300)};
    auto cap = std::make_shared<Capture>(io_.get_executor(), ins_, session_.get(), o);
    cap->off_loop = [this](std::function<void()> job, std::function<void()> then) {
      pool_.run(std::move(job), std::move(then));
    };
    std::optional<rig::Result<Capture::Outcome>> out;
    cap->start([&](rig::Result<Capture::Outcome> r) {
      std::lock_guard lock(fsync_mutex);
      calls_when_done_ = fsync_calls;
      out = std::move(r);
    });
    int n = 0;
    for (auto deadline = steady_clock::now() + seconds(20); !out && steady_clock::now() < deadline;
         io_.run_for(milliseconds(10)))
      cap->add(sample(0.001 * (n++ % 7)));
    return out;
  }
  bool synced_before_done(const std::string& file) const {
    const auto path = std::filesystem::weakly_canonical(session_->path() / file).string();
    for (const auto& c : calls_when_done_)
      if (c.path == path) return true;
    return false;
  }
  std::filesystem::path dir_;
  std::unique_ptr<rig::daemon::Session> session_;
  rig::api::JobPool pool_{io_.get_executor(), {.threads = 1}};
  std::vector<FsyncCall> calls_when_done_;
};

TEST_F(CaptureEndTest, SyncsOffTheLoopAndReportsOnceTheSamplesAreOnDisk) {
  const auto loop = std::this_thread::get_id();
  std::mutex m;
  std::condition_variable cv;
  bool loop_went_on = false, waited_out = false;
  std::unique_lock hooked(fsync_mutex);
  fsync_hook = [&](const std::string& path) -> std::optional<int> {
    if (std::this_thread::get_id() == loop || !path.ends_with("events.jsonl")) return {};
    boost::asio::post(io_, [&] {
      session_->append_event({{"kind", "test"}, {"message", "while the disk is slow"}});
      session_->log("can.log").append("(1700000000.000100) can0 190#0102\n");
      std::lock_guard lock(m);
      loop_went_on = true;
      cv.notify_all();
    });
    std::unique_lock lock(m);
    waited_out = !cv.wait_for(lock, seconds(5), [&] { return loop_went_on; });
    return {};
  };
  hooked.unlock();
  session_->append_event({{"kind", "test"}, {"message", "before the capture"}});
  auto out = capture();
  ASSERT_TRUE(out && out->ok()) << (out ? out->error().message() : "no result");
  EXPECT_TRUE(loop_went_on);
  EXPECT_FALSE(waited_out) << "the loop could not write into the session while a log synced";
  EXPECT_TRUE(synced_before_done("captures/c.csv")) << "reported before its samples were synced";
  EXPECT_TRUE(synced_before_done("events.jsonl"));
  std::size_t on_pool = 0;
  for (const auto& c : calls_when_done_) {
    EXPECT_NE(c.thread, loop) << "fsync of " << c.path << " on the loop";
    if (c.thread != loop) ++on_pool;
  }
  EXPECT_GE(on_pool, 2u);
  std::ifstream csv(session_->path() / "captures/c.csv");
  std::string line;
  std::size_t lines = 0;
  while (std::getline(csv, line))
    ++lines;
  EXPECT_EQ(lines, 1 + (*out)->stats.count);  // the header and every sample averaged
}

// Samples the disk refused (here: the fsync of the capture's file fails) fail the capture: it
// reports no mean that its session cannot show.
TEST_F(CaptureEndTest, SamplesThatCannotBeSavedFailTheCapture) {
  {
    std::lock_guard lock(fsync_mutex);
    fsync_hook = [](const std::string& path) -> std::optional<int> {
      if (path.ends_with("captures/c.csv")) return EIO;
      return {};
    };
  }
  auto out = capture();
  ASSERT_TRUE(out && !out->ok());
  EXPECT_EQ(out->error(), Errc::io) << out->error().message();
  EXPECT_NE(out->error().message().find("capture c: its samples are not saved in the session"),
            std::string::npos)
      << out->error().message();
}

TEST(FrozenWatch, CountsOnlyExactRepeatsAndCanBeTurnedOff) {
  rig::ins::AttitudeSample s;
  s.time = system_clock::now();
  rig::daemon::FrozenWatch watch(milliseconds(100)), off(rig::procedure::Seconds(0));
  for (int n = 0; n < 20; ++n) {
    s.time += milliseconds(10);
    s.heading_deg = n % 2 ? 10.0 : 10.000001;  // one count of the INS's resolution
    EXPECT_FALSE(watch.add(s)) << n;
  }
  std::optional<std::string> why;
  for (int n = 0; n < 20 && !why; ++n) {
    s.time += milliseconds(10);
    why = watch.add(s);
    EXPECT_FALSE(off.add(s));
  }
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("unchanged over 11 samples"), std::string::npos) << *why;
}

TEST_F(CaptureTest, ImuCaptureAveragesTheRawStreamBesideTheAttitude) {
  RawStream raw;
  raw_feed_ = [&](Capture& cap, int) { raw.feed(cap); };
  rig::procedure::CaptureOptions o{.name = "imu", .duration = milliseconds(600), .imu = true};
  auto r = run(o, [&](int n) { return std::optional(sample(n % 2 ? 1e-5 : 0)); });
  ASSERT_TRUE(r && r->ok()) << (r ? r->error().message() : "no result");
  ASSERT_TRUE((*r)->imu);
  const auto& m = *(*r)->imu;
  EXPECT_GT(m.samples, 60u);
  EXPECT_NEAR(m.duration_s, 0.005 * static_cast<double>(m.samples), 1e-9);
  // Means within 5 standard errors, the standard error near noise / sqrt(n), the std near the
  // noise (quantisation adds 1 count / 5 ms: 2e-7 rad/s and 2e-5 m/s^2, far below it).
  const double n = static_cast<double>(m.samples);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(m.angular_rate[k], raw.rate[k], 5 * m.angular_rate_sigma[k]) << k;
    EXPECT_NEAR(m.specific_force[k], raw.force[k], 5 * m.specific_force_sigma[k]) << k;
    EXPECT_NEAR(m.angular_rate_std[k], raw.noise_rate, 0.25 * raw.noise_rate) << k;
    EXPECT_NEAR(m.specific_force_std[k], raw.noise_force, 0.25 * raw.noise_force) << k;
    EXPECT_NEAR(m.angular_rate_sigma[k], raw.noise_rate / std::sqrt(n),
                0.6 * raw.noise_rate / std::sqrt(n));
  }
  EXPECT_TRUE(m.gyro_calibrated);
  EXPECT_FALSE(m.accel_calibrated);
  EXPECT_DOUBLE_EQ(m.temperature_c, 25.5);
  EXPECT_EQ(m.lost, 0u);
  EXPECT_TRUE(trips_.empty());
}

TEST_F(CaptureTest, RawSamplesAreIgnoredWithoutImu) {
  RawStream raw;
  raw_feed_ = [&](Capture& cap, int) { raw.feed(cap); };
  rig::procedure::CaptureOptions o{.name = "c", .duration = milliseconds(300)};
  auto r = run(o, [&](int) { return std::optional(sample(0)); });
  ASSERT_TRUE(r && r->ok()) << (r ? r->error().message() : "no result");
  EXPECT_FALSE((*r)->imu);
}

TEST_F(CaptureTest, SilentRawStreamFailsWithoutStoppingTheTable) {
  RawStream raw;
  raw_feed_ = [&](Capture& cap, int n) {
    if (n < 5) raw.feed(cap);
  };
  rig::procedure::CaptureOptions o{
      .name = "c", .duration = seconds(5), .stale_after = milliseconds(200), .imu = true};
  auto r = run(o, [&](int) { return std::optional(sample(0)); });
  ASSERT_TRUE(r && !r->ok());
  EXPECT_NE(r->error().message().find("no raw IMU sample"), std::string::npos)
      << r->error().message();
  EXPECT_TRUE(trips_.empty());
}

TEST_F(CaptureTest, ImuCaptureWithoutRawSamplesSaysTheStreamIsOff) {
  // A capture shorter than the stale limit ends with too few samples for a mean.
  rig::procedure::CaptureOptions o{.name = "c", .duration = milliseconds(200), .imu = true};
  auto r = run(o, [&](int) { return std::optional(sample(0)); });
  ASSERT_TRUE(r && !r->ok());
  EXPECT_NE(r->error().message().find("0 raw IMU samples"), std::string::npos)
      << r->error().message();
}

TEST_F(CaptureTest, RawSensorFaultAndLostRawSamplesFail) {
  RawStream raw;
  raw.status |= rig::ins::raw_status_bit::sensor_fault;
  raw_feed_ = [&](Capture& cap, int) { raw.feed(cap); };
  rig::procedure::CaptureOptions o{.name = "c", .duration = milliseconds(300), .imu = true};
  auto r = run(o, [&](int) { return std::optional(sample(0)); });
  ASSERT_TRUE(r && !r->ok());
  EXPECT_NE(r->error().message().find("sensor fault"), std::string::npos) << r->error().message();

  RawStream lossy;
  raw_feed_ = [&](Capture& cap, int) {
    lossy.feed(cap);
    ins_.counters_now.raw_imu_gaps += 1;  // one lost for two delivered
  };
  r = run(o, [&](int) { return std::optional(sample(0)); });
  ASSERT_TRUE(r && !r->ok());
  EXPECT_NE(r->error().message().find("raw IMU samples lost"), std::string::npos)
      << r->error().message();
}

TEST_F(CaptureTest, AbortBeforeTheStartEndsItAtTheStart) {
  // The daemon switches the raw stream on before it starts the window: an abort meanwhile
  // must not be lost.
  rig::procedure::CaptureOptions o{.name = "c", .duration = seconds(5), .imu = true};
  auto cap = std::make_shared<Capture>(io_.get_executor(), ins_, nullptr, o);
  cap->abort("operator");
  std::optional<rig::Result<Capture::Outcome>> out;
  cap->start([&](rig::Result<Capture::Outcome> r) { out = std::move(r); });
  ASSERT_TRUE(out && !out->ok());
  EXPECT_EQ(out->error(), Errc::aborted) << out->error().message();
  EXPECT_TRUE(cap->finished());
}

}  // namespace
