// The regression runner: replays every file of the directories given on the command line
// through a fuzz target's LLVMFuzzerTestOneInput, so inputs that once crashed stay fixed in the
// ordinary build (gcc too, without libFuzzer). A failed invariant aborts, naming the file first.
//
//   fuzz_replay_socketcand tests/fuzz/corpus/socketcand tests/fuzz/regressions/socketcand
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  for (int i = 1; i < argc; ++i) {
    const fs::path dir(argv[i]);
    std::error_code ec;
    if (!fs::exists(dir, ec)) continue;  // a target may have no regressions yet
    if (fs::is_regular_file(dir, ec)) {
      files.push_back(dir);
      continue;
    }
    for (const auto& entry : fs::directory_iterator(dir, ec))
      if (entry.is_regular_file() && entry.path().filename().string().front() != '.')
        files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    std::fprintf(stderr, "no inputs found in the given directories\n");
    return 1;
  }
  for (const auto& file : files) {
    std::ifstream in(file, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::fprintf(stderr, "replaying %s (%zu bytes)\n", file.c_str(), bytes.size());
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  }
  std::printf("%zu inputs replayed, no invariant failed\n", files.size());
  return 0;
}
