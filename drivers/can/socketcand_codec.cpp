#include "drivers/can/socketcand_codec.hpp"

#include <cctype>
#include <cstdio>
#include <vector>

namespace rig::can::socketcand {

namespace {

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n';
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

Error protocol_error(std::string what, std::string_view element) {
  std::string shown(element.substr(0, 80));
  if (element.size() > 80) shown += "...";
  for (auto& c : shown)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7E) c = '?';
  return Error(Errc::protocol, "socketcand: " + what + " in '" + shown + "'");
}

// Tokens of the element being parsed; the vector is reused so that parsing allocates nothing.
const std::vector<std::string_view>& split(std::string_view s) {
  thread_local std::vector<std::string_view> out;
  out.clear();
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && is_space(s[i]))
      ++i;
    const std::size_t start = i;
    while (i < s.size() && !is_space(s[i]))
      ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

struct IdResult {
  bool ok = false;
  std::uint32_t id = 0;
  bool extended = false;
  std::string why;
};

IdResult parse_id(std::string_view t) {
  IdResult r;
  if (t.empty() || t.size() > 8) {
    r.why = "ID '" + std::string(t) + "' has " + std::to_string(t.size()) +
            " digits; expected 3 (standard) or 8 (extended) hex digits";
    return r;
  }
  std::uint32_t v = 0;
  for (char c : t) {
    const int h = hex_value(c);
    if (h < 0) {
      r.why = "ID '" + std::string(t) + "' is not hexadecimal";
      return r;
    }
    v = v * 16 + static_cast<std::uint32_t>(h);
  }
  r.extended = t.size() > 3;
  if (!r.extended && v > 0x7FF) {
    r.why = "standard ID '" + std::string(t) + "' exceeds 0x7FF";
    return r;
  }
  if (v > 0x1FFFFFFF) {
    r.why = "extended ID '" + std::string(t) + "' exceeds 0x1FFFFFFF";
    return r;
  }
  r.ok = true;
  r.id = v;
  return r;
}

// Parses DATA tokens into frame; returns an empty string on success, else the reason.
std::string parse_data(const std::vector<std::string_view>& tokens, std::size_t first,
                       Frame& frame) {
  frame.len = 0;
  for (std::size_t k = first; k < tokens.size(); ++k) {
    const auto t = tokens[k];
    if (t.size() > 2 && t.size() % 2 != 0)
      return "data token '" + std::string(t) + "' has an odd number of hex digits";
    const std::size_t step = t.size() <= 2 ? t.size() : 2;
    for (std::size_t i = 0; i < t.size(); i += step) {
      int v = 0;
      for (std::size_t j = i; j < i + step; ++j) {
        const int h = hex_value(t[j]);
        if (h < 0) return "data token '" + std::string(t) + "' is not hexadecimal";
        v = v * 16 + h;
      }
      if (frame.len == 8) return "more than 8 data bytes";
      frame.data[frame.len++] = static_cast<std::uint8_t>(v);
    }
  }
  return {};
}

bool parse_time(std::string_view t, TimePoint& out) {
  const auto dot = t.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot > 20) return false;
  const auto secs = t.substr(0, dot), frac = t.substr(dot + 1);
  if (frac.empty() || frac.size() > 6) return false;
  std::uint64_t s = 0, us = 0;
  for (char c : secs) {
    if (c < '0' || c > '9') return false;
    if (s > (UINT64_MAX - 9) / 10) return false;
    s = s * 10 + static_cast<std::uint64_t>(c - '0');
  }
  for (char c : frac) {
    if (c < '0' || c > '9') return false;
    us = us * 10 + static_cast<std::uint64_t>(c - '0');
  }
  for (std::size_t i = frac.size(); i < 6; ++i)
    us *= 10;
  // Keep within what system_clock can represent (about 292 years from 1970 in ns).
  if (s > 9'000'000'000ULL) return false;
  out = TimePoint(std::chrono::duration_cast<TimePoint::duration>(std::chrono::seconds(s) +
                                                                  std::chrono::microseconds(us)));
  return true;
}

}  // namespace

void Framer::reset() {
  state_ = State::outside;
  current_.clear();
}

void Framer::feed(std::string_view bytes, const Sink& sink) {
  for (char c : bytes) {
    switch (state_) {
      case State::outside:
        if (c == '<') {
          current_.assign(1, c);
          state_ = State::inside;
        } else if (!is_space(c)) {
          ++garbage_bytes_;
        }
        break;
      case State::inside:
        if (c == '<') {
          sink(protocol_error("unterminated element (a new '<' before '>')", current_));
          current_.assign(1, c);
        } else if (c == '>') {
          current_.push_back(c);
          state_ = State::outside;
          sink(std::string_view(current_));
          current_.clear();
        } else if (current_.size() + 1 >= max_element_) {
          ++oversize_elements_;
          sink(protocol_error("element longer than " + std::to_string(max_element_) +
                                  " bytes, skipped up to its '>'",
                              current_));
          current_.clear();
          state_ = State::skipping;
        } else {
          current_.push_back(c);
        }
        break;
      case State::skipping:
        if (c == '>') state_ = State::outside;
        break;
    }
  }
}

Result<Message> parse(std::string_view element) {
  if (element.size() < 2 || element.front() != '<' || element.back() != '>')
    return protocol_error("element must start with '<' and end with '>'", element);
  const auto& tokens = split(element.substr(1, element.size() - 2));
  if (tokens.empty()) return protocol_error("empty element", element);
  const auto word = tokens[0];
  Message m;
  auto no_args = [&](Message::Kind kind) -> Result<Message> {
    if (tokens.size() != 1)
      return protocol_error("'" + std::string(word) + "' takes no arguments", element);
    m.kind = kind;
    return m;
  };
  if (word == "hi") return no_args(Message::Kind::hi);
  if (word == "ok") return no_args(Message::Kind::ok);
  if (word == "echo") return no_args(Message::Kind::echo);
  if (word == "rawmode") return no_args(Message::Kind::rawmode);
  if (word == "open") {
    if (tokens.size() != 2) return protocol_error("'open' takes one bus name", element);
    const auto bus = tokens[1];
    if (bus.size() > 32) return protocol_error("bus name longer than 32 characters", element);
    for (char c : bus)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-'))
        return protocol_error("bus name has a character outside [A-Za-z0-9_.-]", element);
    m.kind = Message::Kind::open;
    m.text = std::string(bus);
    return m;
  }
  if (word == "frame" || word == "error") {
    const bool is_error = word == "error";
    if (tokens.size() >= 3) {
      const auto id = parse_id(tokens[1]);
      TimePoint t{};
      const bool time_ok = parse_time(tokens[2], t);
      Frame f;
      std::string why;
      if (id.ok && time_ok) why = parse_data(tokens, 3, f);
      if (id.ok && time_ok && why.empty()) {
        f.id = id.id;
        f.extended = id.extended;
        f.error = is_error;
        m.kind = is_error ? Message::Kind::error : Message::Kind::frame;
        m.frame = f;
        m.time = t;
        if (is_error) m.text = std::string(element.substr(2, element.size() - 4));
        return m;
      }
      if (!is_error) {
        if (!id.ok) return protocol_error(id.why, element);
        if (!time_ok)
          return protocol_error("timestamp '" + std::string(tokens[2]) + "' is not SECS.USECS",
                                element);
        return protocol_error(why, element);
      }
    } else if (!is_error) {
      return protocol_error("'frame' needs ID SECS.USECS [DATA]", element);
    }
    m.kind = Message::Kind::error;
    const auto inner = element.substr(1, element.size() - 2);
    const auto at = inner.find("error");
    std::string text(inner.substr(at + 5));
    while (!text.empty() && is_space(text.front()))
      text.erase(text.begin());
    while (!text.empty() && is_space(text.back()))
      text.pop_back();
    m.text = text;
    return m;
  }
  if (word == "send") {
    if (tokens.size() < 3) return protocol_error("'send' needs ID LEN [DATA]", element);
    const auto id = parse_id(tokens[1]);
    if (!id.ok) return protocol_error(id.why, element);
    const auto len_token = tokens[2];
    const int len = len_token.size() == 1 ? hex_value(len_token[0]) : -1;
    if (len < 0 || len > 8)
      return protocol_error("LEN '" + std::string(len_token) + "' is not one of 0..8", element);
    Frame f;
    if (auto why = parse_data(tokens, 3, f); !why.empty()) return protocol_error(why, element);
    if (f.len != len)
      return protocol_error(
          "LEN " + std::to_string(len) + " but " + std::to_string(f.len) + " data bytes", element);
    f.id = id.id;
    f.extended = id.extended;
    m.kind = Message::Kind::send;
    m.frame = f;
    return m;
  }
  m.kind = Message::Kind::other;
  m.text = std::string(word);
  return m;
}

std::string format_send(const Frame& frame) {
  char buf[80];
  int n = std::snprintf(buf, sizeof buf, frame.extended ? "< send %08X %u" : "< send %03X %u",
                        static_cast<unsigned>(frame.id), static_cast<unsigned>(frame.len));
  for (int i = 0; i < frame.len && i < 8; ++i)
    n += std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), " %02X", frame.data[i]);
  std::string out(buf, static_cast<std::size_t>(n));
  out += " >";
  return out;
}

std::string format_frame(const Frame& frame, TimePoint time) {
  const auto us =
      std::chrono::duration_cast<std::chrono::microseconds>(time.time_since_epoch()).count();
  const long long secs = us / 1'000'000, frac = us % 1'000'000;
  char buf[96];
  int n = std::snprintf(
      buf, sizeof buf, frame.extended ? "< %s %08X %lld.%06lld " : "< %s %03X %lld.%06lld ",
      frame.error ? "error" : "frame", static_cast<unsigned>(frame.id), secs, frac < 0 ? 0 : frac);
  for (int i = 0; i < frame.len && i < 8; ++i)
    n += std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), "%02X", frame.data[i]);
  std::string out(buf, static_cast<std::size_t>(n));
  out += " >";
  return out;
}

std::string format_open(std::string_view bus) {
  return "< open " + std::string(bus) + " >";
}

std::string format_error(std::string_view text) {
  std::string t(text);
  for (auto& c : t)
    if (c == '<' || c == '>') c = '_';
  return "< error " + t + " >";
}

}  // namespace rig::can::socketcand
