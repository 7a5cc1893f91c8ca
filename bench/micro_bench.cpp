// rig-micro-bench: Google Benchmark microbenchmarks of the rig's hot paths.
//   CanopenSampleDecode    four stream frames -> one AttitudeSample (SampleAssembler)
//   SocketcandParseFrame   one "< frame ... >" element -> a Frame (the client's per-frame parse)
//   SocketcandFramerParse  the same through the byte-stream framer, as the bus reads it
//   CandumpWrite           one frame into the candump log writer (buffered; file /dev/null)
//   CandumpFormatLine      one frame -> its candump line (format_candump_line)
//   So3Mean10k             eigen mean + spread of 10,000 quaternions (summarize, two passes)
//   So3Accumulate10k       the streaming CaptureAccumulator over the same 10,000
//   MultiPose24            the multi-pose least-squares estimate from 24 poses
//
//   build-bench/bin/rig-micro-bench --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <chrono>
#include <random>
#include <vector>

#include "drivers/can/candump_log.hpp"
#include "drivers/can/socketcand_codec.hpp"
#include "drivers/ins/canopen_codec.hpp"
#include "drivers/ins/sample_assembler.hpp"
#include "rig/math/capture_stats.hpp"
#include "rig/math/multipose.hpp"

namespace {

namespace canopen = rig::ins::canopen;
namespace socketcand = rig::can::socketcand;
constexpr std::uint8_t node = 0x10;

Eigen::Quaterniond noisy(std::mt19937& rng, const Eigen::Quaterniond& q, double sigma_deg) {
  std::normal_distribution<double> n(0.0, sigma_deg * M_PI / 180.0);
  const Eigen::Vector3d v(n(rng), n(rng), n(rng));
  const double a = v.norm();
  return (q * Eigen::Quaterniond(
                  Eigen::AngleAxisd(a, a > 0 ? Eigen::Vector3d(v / a) : Eigen::Vector3d::UnitX())))
      .normalized();
}

void CanopenSampleDecode(benchmark::State& state) {
  rig::ins::SampleAssembler assembler(node);
  std::vector<std::array<rig::can::Frame, 4>> samples;
  for (int i = 0; i < 256; ++i)
    samples.push_back(canopen::encode_sample(
        node, canopen::make_wire_sample(canopen::quaternion_from_euler321_deg(0.1 * i, 2, 30),
                                        rig::ins::status_bit::aligned, std::uint8_t(i))));
  const auto now = std::chrono::system_clock::now();
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& frames = samples[i++ & 255];
    for (const auto& f : frames)
      benchmark::DoNotOptimize(assembler.feed(f, now));
  }
  if (assembler.counters().complete != std::uint64_t(state.iterations()))
    state.SkipWithError("assembler did not deliver every sample");
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(CanopenSampleDecode);

const char* const frame_line = "< frame 190 1700000000.000250 40E20100C0D40100 >";

void SocketcandParseFrame(benchmark::State& state) {
  for (auto _ : state) {
    auto m = socketcand::parse(frame_line);
    benchmark::DoNotOptimize(m);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(SocketcandParseFrame);

void SocketcandFramerParse(benchmark::State& state) {
  socketcand::Framer framer;
  std::string chunk;
  for (int i = 0; i < 64; ++i)
    chunk += std::string(frame_line) + " ";
  std::uint64_t parsed = 0;
  const socketcand::Framer::Sink sink = [&](rig::Result<std::string_view> element) {
    if (element && socketcand::parse(*element)) ++parsed;
  };
  for (auto _ : state)
    framer.feed(chunk, sink);
  if (parsed != std::uint64_t(state.iterations()) * 64) state.SkipWithError("parse failed");
  state.SetItemsProcessed(state.iterations() * 64);
}
BENCHMARK(SocketcandFramerParse);

void CandumpWrite(benchmark::State& state) {
  auto writer = rig::can::CandumpWriter::create("/dev/null");
  if (!writer) {
    state.SkipWithError(writer.error().message().c_str());
    return;
  }
  const auto frame =
      rig::can::Frame::standard(0x190, {0x40, 0xE2, 0x01, 0x00, 0xC0, 0xD4, 0x01, 0x00});
  auto t = std::chrono::system_clock::now();
  for (auto _ : state) {
    t += std::chrono::microseconds(10);
    benchmark::DoNotOptimize((*writer)->write(frame, t, "vcan0"));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(CandumpWrite);

void CandumpFormatLine(benchmark::State& state) {
  const auto frame =
      rig::can::Frame::standard(0x190, {0x40, 0xE2, 0x01, 0x00, 0xC0, 0xD4, 0x01, 0x00});
  auto t = std::chrono::system_clock::now();
  for (auto _ : state) {
    t += std::chrono::microseconds(10);
    auto line = rig::can::format_candump_line(frame, t, "vcan0");
    benchmark::DoNotOptimize(line);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(CandumpFormatLine);

std::vector<Eigen::Quaterniond> capture_10k() {
  std::mt19937 rng(7);
  const Eigen::Quaterniond truth = canopen::quaternion_from_euler321_deg(179.995, 1.5, 359.99);
  std::vector<Eigen::Quaterniond> q;
  for (int i = 0; i < 10000; ++i)
    q.push_back(noisy(rng, truth, 0.01));
  return q;
}

void So3Mean10k(benchmark::State& state) {
  const auto q = capture_10k();
  for (auto _ : state) {
    auto stats = rig::math::summarize(q);
    benchmark::DoNotOptimize(stats);
  }
  state.SetItemsProcessed(state.iterations() * 10000);
}
BENCHMARK(So3Mean10k)->Unit(benchmark::kMicrosecond);

void So3Accumulate10k(benchmark::State& state) {
  const auto q = capture_10k();
  for (auto _ : state) {
    rig::math::CaptureAccumulator acc;
    for (const auto& s : q)
      benchmark::DoNotOptimize(acc.add(s));
    auto stats = acc.finish();
    benchmark::DoNotOptimize(stats);
  }
  state.SetItemsProcessed(state.iterations() * 10000);
}
BENCHMARK(So3Accumulate10k)->Unit(benchmark::kMicrosecond);

// The 24 rotations of a cube (every axis permutation with signs and det +1) as table poses.
std::vector<rig::math::PoseObservation> poses_24() {
  const Eigen::Matrix3d c_b_box =
      canopen::quaternion_from_euler321_deg(0.12, -0.05, 0.2).toRotationMatrix().transpose();
  std::vector<rig::math::PoseObservation> poses;
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  std::mt19937 rng(3);
  for (const auto& p : perms)
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
      for (int r = 0; r < 3; ++r)
        c(r, p[r]) = (signs >> r) & 1 ? -1.0 : 1.0;
      if (c.determinant() < 0) continue;
      rig::math::PoseObservation obs;
      obs.c_box_n = c;
      const Eigen::Quaterniond measured(c * c_b_box);
      obs.c_b_n_measured = noisy(rng, measured, 0.001).toRotationMatrix();
      obs.heading_sigma_deg = 0.05;
      poses.push_back(obs);
    }
  return poses;
}

void MultiPose24(benchmark::State& state) {
  const auto poses = poses_24();
  if (poses.size() != 24) {
    state.SkipWithError("expected 24 poses");
    return;
  }
  for (auto _ : state) {
    auto r = rig::math::estimate_multipose(poses);
    if (!r) {
      state.SkipWithError(r.error().message().c_str());
      break;
    }
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(MultiPose24)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
