// Fuzz target: the socketcand framer and parser (drivers/can/socketcand_codec.hpp).
//
// Input: byte 0 picks the chunk size the stream is fed in, byte 1 the framer's element limit;
// the rest is the TCP byte stream. Invariants:
//   - the framer never holds more than max_element bytes, every element it emits is '<'...'>'
//     and at most max_element long, and chunking does not change what it emits;
//   - parse() returns a value or an Errc::protocol error with a message, never crashes;
//   - round trips: a parsed frame/send/open formats to text that parses to the same message.
#include <string>
#include <vector>

#include "drivers/can/socketcand_codec.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace sc = rig::can::socketcand;
using rig::fuzz::printable;

namespace {

struct Emitted {
  bool ok;
  std::string text;  // the element, or the error message
  bool operator==(const Emitted&) const = default;
};

std::vector<Emitted> frame_stream(std::string_view stream, std::size_t chunk, std::size_t max,
                                  sc::Framer& framer) {
  std::vector<Emitted> out;
  auto sink = [&](rig::Result<std::string_view> r) {
    if (r) {
      const auto e = *r;
      FUZZ_CHECK(e.size() >= 2 && e.front() == '<' && e.back() == '>', printable(e));
      FUZZ_CHECK(e.size() <= max, "element of " + std::to_string(e.size()) + " bytes");
      out.push_back({true, std::string(e)});
    } else {
      FUZZ_CHECK(r.error() == rig::Errc::protocol && !r.error().message().empty());
      out.push_back({false, r.error().message()});
    }
  };
  for (std::size_t at = 0; at < stream.size(); at += chunk) {
    framer.feed(stream.substr(at, chunk), sink);
    FUZZ_CHECK(framer.pending() <= max, "pending " + std::to_string(framer.pending()));
  }
  return out;
}

void check_round_trip(const sc::Message& m, const std::string& element) {
  std::string again;
  switch (m.kind) {
    case sc::Message::Kind::frame:
      again = sc::format_frame(m.frame, m.time);
      break;
    case sc::Message::Kind::send:
      again = sc::format_send(m.frame);
      break;
    case sc::Message::Kind::open:
      again = sc::format_open(m.text);
      break;
    default:
      return;
  }
  auto back = sc::parse(again);
  FUZZ_CHECK(back.ok(), printable(element) + " -> " + again + " -> " +
                            (back ? std::string() : back.error().message()));
  FUZZ_CHECK(back->kind == m.kind, printable(element) + " -> " + again);
  FUZZ_CHECK(back->frame == m.frame, printable(element) + " -> " + again);
  if (m.kind == sc::Message::Kind::frame)
    FUZZ_CHECK(back->time == m.time, printable(element) + " -> " + again);
  if (m.kind == sc::Message::Kind::open)
    FUZZ_CHECK(back->text == m.text, printable(element) + " -> " + again);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  rig::fuzz::Input in(data, size);
  const std::size_t chunk = 1 + in.byte() % 17;
  const std::size_t max = (in.byte() & 1) ? 256 : 8 + in.byte() % 64;
  const std::string_view stream = in.rest();

  sc::Framer whole_framer(max), chunked_framer(max);
  const auto whole = frame_stream(stream, stream.size() + 1, max, whole_framer);
  const auto chunked = frame_stream(stream, chunk, max, chunked_framer);
  FUZZ_CHECK(whole == chunked, "chunk size " + std::to_string(chunk) + " changed the elements");
  FUZZ_CHECK(whole_framer.garbage_bytes() == chunked_framer.garbage_bytes());
  FUZZ_CHECK(whole_framer.garbage_bytes() <= stream.size());

  for (const auto& e : whole) {
    if (!e.ok) continue;
    auto m = sc::parse(e.text);
    if (!m) {
      FUZZ_CHECK(m.error() == rig::Errc::protocol && !m.error().message().empty());
      continue;
    }
    FUZZ_CHECK(m->frame.len <= 8);
    FUZZ_CHECK(m->frame.id <= (m->frame.extended ? 0x1FFFFFFFu : 0x7FFu));
    check_round_trip(*m, e.text);
  }

  // The whole stream as one element too (parse must cope with any bytes, not only the framer's).
  auto direct = sc::parse(stream);
  if (!direct) FUZZ_CHECK(direct.error() == rig::Errc::protocol);

  // An error text of any bytes formats to an element the parser accepts as an error.
  const std::string error_element = sc::format_error(stream.substr(0, 64));
  auto error_back = sc::parse(error_element);
  FUZZ_CHECK(
      error_back.ok() && error_back->kind == sc::Message::Kind::error,
      printable(error_element) + ": " + (error_back ? "wrong kind" : error_back.error().message()));
  return 0;
}
