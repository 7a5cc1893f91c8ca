#pragma once
// The socketcand protocol (linux-can/socketcand, doc/protocol.md; docs/icd.md §C) as pure code:
// an incremental framer that cuts `< ... >` elements out of a TCP byte stream, a parser for the
// elements both sides send, and formatters. No I/O here; the client (`SocketcandBus`) and the
// simulator's server (`sim/can/socketcand_server.hpp`) use it. Every input, however malformed,
// yields a value or an `Error` (Errc::protocol), never a crash or unbounded memory.
//
// Grammar (whitespace = one or more of space, tab, CR, LF; HEX = [0-9A-Fa-f]):
//
//   stream   := { whitespace | garbage | element }
//   element  := '<' whitespace word { whitespace arg } whitespace '>'
//   garbage  := any byte outside an element that is not whitespace (skipped and counted)
//
//   server -> client                      client -> server
//   < hi >                                < open BUS >          BUS: [A-Za-z0-9_.-]{1,32}
//   < ok >                                < rawmode >
//   < echo >                              < echo >
//   < frame ID SECS.USECS DATA >          < send ID LEN DATA >  LEN: one hex digit 0..8
//   < error TEXT... >
//
//   ID    := 1-3 HEX digits: standard (11-bit, <= 0x7FF); 8 HEX digits: extended (29-bit);
//            4-7 HEX digits: extended (only stock clients that do not pad send these)
//   SECS  := 1-20 decimal digits      USECS := 1-6 decimal digits (a fraction: ".5" = 500000 us)
//   DATA  := { BYTE } | CONTIG        BYTE := 1-2 HEX digits   CONTIG := an even number (>2) of
//            HEX digits, two per byte; tokens of both kinds may be mixed; at most 8 bytes total
//   `< error ... >` from socketcand carries free text or an error frame `ID SECS.USECS DATA`;
//   when the arguments parse as a frame, `Message::frame` holds it with `Frame::error` set.
//
// Worked examples (parse):
//   "< hi >"                               -> {kind = hi}
//   "< frame 123 1700000000.000250 11 22 33 >"
//                                          -> {kind = frame, frame = {id 0x123, std, len 3,
//                                              11 22 33}, time = 1700000000 s + 250 us}
//   "< frame 1FFFFFFF 23.424242 DEADBEEF >" -> {kind = frame, extended id 0x1FFFFFFF, len 4}
//   "< frame 123 23.424242  >"             -> {kind = frame, len 0}
//   "< send 10 2 a 5 >"                    -> {kind = send, frame = {id 0x010, len 2, 0A 05}}
//   "< open vcan0 >"                       -> {kind = open, text = "vcan0"}
//   "< error could not open bus >"         -> {kind = error, text = "could not open bus"}
//   "< frame 12345678901 1.0 >"            -> Error: "ID '12345678901' has 11 digits; ..."
//   "< send 123 3 11 22 >"                 -> Error: "LEN 3 but 2 data bytes"
//   "< bcmmode >"                          -> {kind = other, text = "bcmmode"}
//
// Worked examples (format; note: no newline, exactly one space inside each bracket):
//   format_send(Frame::standard(0x610, {0x40, 0x00, 0x10, 0x00}))
//                                          -> "< send 610 4 40 00 10 00 >"
//   format_frame(f, t)                     -> "< frame 190 1700000000.000250 0102 >"
//                                             (data contiguous, as socketcand sends it)
//   format_open("vcan0") -> "< open vcan0 >"   format_rawmode() -> "< rawmode >"
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include "drivers/can/can_bus.hpp"
#include "rig/base/result.hpp"

namespace rig::can::socketcand {

/// One parsed element.
struct Message {
  enum class Kind { hi, ok, echo, frame, error, send, open, rawmode, other };
  Kind kind = Kind::other;
  Frame frame{};       ///< kind frame / send (and error, when it carries an error frame)
  TimePoint time{};    ///< kind frame: the server's timestamp
  std::string text{};  ///< open: the bus name; error: the text; other: the command word
};

/// Cuts elements out of a byte stream, a chunk at a time. Memory is bounded by the element size
/// limit: an element longer than `max_element` bytes is reported as an error and skipped up to
/// its closing '>' (resync); a '<' inside an element ends the broken element with an error and
/// starts a new one. Non-whitespace bytes between elements are skipped and counted.
///
///   Framer framer;
///   framer.feed("xx< hi >< fr", emit);   // emit("< hi >"); 2 garbage bytes counted
///   framer.feed("ame 123 1.5 11 >", emit);  // emit("< frame 123 1.5 11 >")
class Framer {
 public:
  /// Called for each complete element (its text from '<' to '>' inclusive) or error. The view
  /// is valid only during the call: an element that begins and ends inside one chunk is a view
  /// into that chunk (no copy); only a partial element at a chunk's end is copied and held.
  using Sink = std::function<void(Result<std::string_view>)>;

  explicit Framer(std::size_t max_element = 256) : max_element_(max_element) {}

  void feed(std::string_view bytes, const Sink& sink);
  /// Forgets a partial element (after a reconnect).
  void reset();

  std::uint64_t garbage_bytes() const { return garbage_bytes_; }
  std::uint64_t oversize_elements() const { return oversize_elements_; }
  /// Bytes of a partial element held now (never more than max_element).
  std::size_t pending() const { return current_.size(); }

 private:
  enum class State { outside, inside, skipping };
  State state_ = State::outside;
  std::string current_;
  std::size_t max_element_;
  std::uint64_t garbage_bytes_ = 0;
  std::uint64_t oversize_elements_ = 0;
};

/// Parses one element ("< ... >", as the framer emits it). See the grammar above.
Result<Message> parse(std::string_view element);

std::string format_send(const Frame& frame);
std::string format_frame(const Frame& frame, TimePoint time);
std::string format_open(std::string_view bus);
inline std::string format_rawmode() {
  return "< rawmode >";
}
inline std::string format_echo() {
  return "< echo >";
}
inline std::string format_hi() {
  return "< hi >";
}
inline std::string format_ok() {
  return "< ok >";
}
/// "< error TEXT >"; characters '<' and '>' in `text` are replaced by '_'.
std::string format_error(std::string_view text);

}  // namespace rig::can::socketcand
