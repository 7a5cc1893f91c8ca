#pragma once
// Invariant checks for the fuzz targets. A failed check prints what was expected and aborts, so
// libFuzzer saves the input and the regression runner reports the file. Active in every build
// type (independent of NDEBUG).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#define FUZZ_CHECK(condition, ...)                                                           \
  do {                                                                                       \
    if (!(condition)) {                                                                      \
      std::fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #condition); \
      ::rig::fuzz::explain(__VA_ARGS__);                                                     \
      std::abort();                                                                          \
    }                                                                                        \
  } while (0)

namespace rig::fuzz {

inline void explain() {}
inline void explain(const std::string& what) {
  std::fprintf(stderr, "  %s\n", what.c_str());
}

/// Reads the fuzz input front to back: fixed-size values first, the rest as text.
class Input {
 public:
  Input(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  std::size_t remaining() const { return size_ - pos_; }
  bool empty() const { return pos_ >= size_; }
  /// The next byte, or 0 past the end.
  std::uint8_t byte() { return pos_ < size_ ? data_[pos_++] : 0; }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i)
      v |= std::uint32_t(byte()) << (8 * i);
    return v;
  }
  std::uint16_t u16() { return std::uint16_t(byte() | (byte() << 8)); }
  /// Up to `n` bytes as text.
  std::string_view take(std::size_t n) {
    n = n < remaining() ? n : remaining();
    std::string_view s(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return s;
  }
  std::string_view rest() { return take(remaining()); }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// Printable form of bytes for messages: "< hi >" stays, others become \xNN.
inline std::string printable(std::string_view s) {
  std::string out;
  for (unsigned char c : s) {
    if (c >= 0x20 && c < 0x7F) {
      out += char(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", c);
      out += buf;
    }
  }
  return out;
}

}  // namespace rig::fuzz
