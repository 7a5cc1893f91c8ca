// The simulated INS's non-volatile memory (docs/icd.md §B, 0x1010 store and 0x1011 restore): the
// stored parameter sets with their CRCs and the latitude, in the state file or in memory.
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "drivers/ins/calibration_blocks.hpp"
#include "rig/base/text_file.hpp"
#include "sim/ins/sim_ins.hpp"

namespace rig::sim {

using namespace rig::ins::canopen;

namespace {

const std::vector<rig::ins::ParameterBlock>& blocks() {
  return rig::ins::parameter_blocks();
}

}  // namespace

std::uint32_t SimulatedIns::store() {
  if (fail_next_store_.exchange(false)) return abort_code::cannot_store;
  NvMemory nv;
  nv.sets = pending_;
  for (std::size_t b = 0; b < kBlocks; ++b)
    nv.crcs[b] = rig::ins::block_crc(pending_[b]);
  nv.latitude = latitude_;
  return save_nv(nv) ? 0 : abort_code::cannot_store;
}

std::uint32_t SimulatedIns::restore_defaults() {
  return save_nv(fresh_nv()) ? 0 : abort_code::cannot_store;
}

SimulatedIns::NvMemory SimulatedIns::fresh_nv() const {
  NvMemory fresh;
  for (std::size_t b = 0; b < kBlocks; ++b) {
    fresh.sets[b] = rig::ins::default_values(blocks()[b]);
    fresh.crcs[b] = rig::ins::block_crc(fresh.sets[b]);
  }
  fresh.latitude = to_micro_deg(config_.latitude_deg);
  return fresh;
}

// The file: the misalignment block and the latitude as key-value lines (the format before the
// sensor blocks), then one line per sensor block: "<key> <values...> <enable> <crc hex>".
SimulatedIns::NvMemory SimulatedIns::load_nv() const {
  const NvMemory fresh = fresh_nv();
  if (config_.state_file.empty()) return nv_in_memory_.value_or(fresh);
  auto unreadable = [&] {
    NvMemory bad = fresh;
    bad.readable = {false, false, false};
    return bad;
  };
  auto text = read_text_file(config_.state_file, file_kind::ins_state);
  if (!text && text.error() == Errc::not_found) return fresh;  // never stored: factory defaults
  if (!text) return unreadable();  // a directory, a device, too big: the memory reads as damaged
  std::istringstream in(*text);
  NvMemory nv = fresh;
  std::string line;
  int seen = 0;
  auto& m = nv.sets[0].values;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string key;
    fields >> key;
    if (const auto* block = rig::ins::parameter_block(key); block && key != "misalignment") {
      const std::size_t b = static_cast<std::size_t>(block - blocks().data());
      rig::ins::BlockValues v = rig::ins::default_values(*block);
      long long x = 0;
      bool good = true;
      for (auto& value : v.values) {
        good = good && static_cast<bool>(fields >> x) && x >= INT32_MIN && x <= INT32_MAX;
        value = static_cast<std::int32_t>(x);
      }
      long long enable = 0;
      unsigned long long crc = 0;
      good = good && static_cast<bool>(fields >> enable >> std::hex >> crc) &&
             (enable == 0 || enable == 1);
      nv.sets[b] = v;
      nv.sets[b].enabled = enable == 1;
      nv.crcs[b] = static_cast<std::uint32_t>(crc);
      nv.readable[b] = good;
      continue;
    }
    long long v = 0;
    if (key == "crc")
      fields >> std::hex >> v;
    else
      fields >> v;
    if (!fields) return unreadable();
    if (key == "roll_udeg")
      m[0] = static_cast<std::int32_t>(v), seen |= 1;
    else if (key == "pitch_udeg")
      m[1] = static_cast<std::int32_t>(v), seen |= 2;
    else if (key == "yaw_udeg")
      m[2] = static_cast<std::int32_t>(v), seen |= 4;
    else if (key == "enable")
      nv.sets[0].enabled = v == 1, seen |= v == 0 || v == 1 ? 8 : 0;
    else if (key == "latitude_udeg")
      nv.latitude = static_cast<std::int32_t>(v), seen |= 16;
    else if (key == "crc")
      nv.crcs[0] = static_cast<std::uint32_t>(v), seen |= 32;
    else
      return unreadable();
  }
  nv.readable[0] = seen == 63;
  if (!nv.readable[0]) nv.latitude = fresh.latitude;
  return nv;
}

bool SimulatedIns::save_nv(const NvMemory& nv) {
  if (config_.state_file.empty()) {
    nv_in_memory_ = nv;
    return true;
  }
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path path(config_.state_file);
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return false;
    const auto& m = nv.sets[0];
    out << "# rig-sim INS non-volatile memory (ICD B 0x1010 store). Written by rig-sim.\n"
        << "roll_udeg " << m.values[0] << "\n"
        << "pitch_udeg " << m.values[1] << "\n"
        << "yaw_udeg " << m.values[2] << "\n"
        << "enable " << (m.enabled ? 1 : 0) << "\n"
        << "latitude_udeg " << nv.latitude << "\n"
        << fmt::format("crc {:08x}\n", nv.crcs[0]);
    for (std::size_t b = 1; b < kBlocks; ++b) {
      out << blocks()[b].key;
      for (std::int32_t v : nv.sets[b].values)
        out << ' ' << v;
      out << ' ' << (nv.sets[b].enabled ? 1 : 0) << fmt::format(" {:08x}\n", nv.crcs[b]);
    }
    out.flush();
    if (!out) return false;
  }
  fs::rename(tmp, path, ec);
  return !ec;
}

}  // namespace rig::sim
