#include <gtest/gtest.h>

#include <random>

#include "drivers/can/socketcand_codec.hpp"

using namespace rig::can;
using namespace rig::can::socketcand;

namespace {

struct Collect {
  std::vector<std::string> elements;
  std::vector<std::string> errors;
  Framer::Sink sink() {
    return [this](rig::Result<std::string_view> r) {
      if (r)
        elements.emplace_back(*r);
      else
        errors.push_back(r.error().message());
    };
  }
};

Message must_parse(std::string_view s) {
  auto r = parse(s);
  EXPECT_TRUE(r.ok()) << s << ": " << (r ? "" : r.error().message());
  return r ? *r : Message{};
}

std::string must_fail(std::string_view s) {
  auto r = parse(s);
  EXPECT_FALSE(r.ok()) << s;
  if (r) return {};
  EXPECT_EQ(r.error(), rig::Errc::protocol);
  return r.error().message();
}

}  // namespace

TEST(SocketcandFramer, SplitsElementsAcrossChunksWithoutNewlines) {
  Collect c;
  Framer f;
  f.feed("< hi >< o", c.sink());
  EXPECT_EQ(c.elements, (std::vector<std::string>{"< hi >"}));
  EXPECT_EQ(f.pending(), 3u);
  f.feed("k >\n< frame 123 1.000000 11 >  ", c.sink());
  EXPECT_EQ(c.elements,
            (std::vector<std::string>{"< hi >", "< ok >", "< frame 123 1.000000 11 >"}));
  EXPECT_EQ(f.garbage_bytes(), 0u);
  EXPECT_TRUE(c.errors.empty());
}

TEST(SocketcandFramer, SkipsAndCountsGarbage) {
  Collect c;
  Framer f;
  f.feed("junk< ok >@@\x01\xff< echo >", c.sink());
  EXPECT_EQ(c.elements, (std::vector<std::string>{"< ok >", "< echo >"}));
  EXPECT_EQ(f.garbage_bytes(), 8u);
}

TEST(SocketcandFramer, HalfElementThenNewElementResyncs) {
  Collect c;
  Framer f;
  f.feed("< frame 123 <hi >", c.sink());
  ASSERT_EQ(c.errors.size(), 1u);
  EXPECT_NE(c.errors[0].find("unterminated"), std::string::npos);
  EXPECT_EQ(c.elements, (std::vector<std::string>{"<hi >"}));
}

TEST(SocketcandFramer, HugeElementIsBoundedAndResyncs) {
  Collect c;
  Framer f(256);
  f.feed("< frame ", c.sink());
  for (int i = 0; i < 10000; ++i) {
    f.feed(std::string(100, 'A'), c.sink());
    ASSERT_LE(f.pending(), 256u);
  }
  f.feed(" >< ok >", c.sink());
  ASSERT_EQ(c.errors.size(), 1u);
  EXPECT_NE(c.errors[0].find("longer than 256"), std::string::npos);
  EXPECT_EQ(c.elements, (std::vector<std::string>{"< ok >"}));
  EXPECT_EQ(f.oversize_elements(), 1u);
}

TEST(SocketcandFramer, RandomBytesNeverCrashOrGrow) {
  std::mt19937 rng(3);
  Framer f(64);
  std::uint64_t n = 0;
  auto sink = [&](rig::Result<std::string_view> r) {
    ++n;
    if (r) (void)parse(*r);
  };
  const std::string alphabet = "<> frameokhisendr0123456789ABCDEF.\n\x00\xff";
  for (int i = 0; i < 2000; ++i) {
    std::string chunk;
    for (int j = 0; j < 50; ++j)
      chunk.push_back(alphabet[rng() % alphabet.size()]);
    f.feed(chunk, sink);
    ASSERT_LE(f.pending(), 64u);
  }
  EXPECT_GT(n, 0u);
}

// The framer's contract, one byte at a time: the model the chunked framer must agree with.
struct ReferenceFramer {
  explicit ReferenceFramer(std::size_t limit) : max(limit) {}
  std::size_t max;
  enum class State { outside, inside, skipping } state = State::outside;
  std::string current;
  std::uint64_t garbage = 0, oversize = 0;
  // The element as an error message shows it: 80 bytes, control bytes as '?'.
  std::string shown() const {
    std::string s = current.substr(0, 80);
    for (auto& c : s)
      if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7E) c = '?';
    return s;
  }
  void feed(std::string_view bytes, std::vector<std::string>& out) {
    for (char c : bytes) {
      const bool space = c == ' ' || c == '\t' || c == '\r' || c == '\n';
      if (state == State::outside) {
        if (c == '<') {
          current = "<";
          state = State::inside;
        } else if (!space) {
          ++garbage;
        }
      } else if (state == State::inside) {
        if (c == '<') {
          out.push_back("error: unterminated " + shown());
          current = "<";
        } else if (c == '>') {
          out.push_back(current + ">");
          current.clear();
          state = State::outside;
        } else if (current.size() + 1 >= max) {
          ++oversize;
          out.push_back("error: longer than " + std::to_string(max) + " " + shown());
          current.clear();
          state = State::skipping;
        } else {
          current.push_back(c);
        }
      } else if (c == '>') {
        state = State::outside;
      }
    }
  }
};

// What Framer emits, in the reference's notation (an error as its kind and the element's start).
struct Normalize {
  std::vector<std::string>& out;
  void operator()(rig::Result<std::string_view> r) const {
    if (r) {
      out.emplace_back(*r);
      return;
    }
    const auto& m = r.error().message();
    const auto quote = m.find(" in '");
    std::string shown = m.substr(quote + 5, m.size() - quote - 6);
    if (shown.size() > 80) shown.resize(80);  // drop the "..." marker
    if (m.find("unterminated") != std::string::npos)
      out.push_back("error: unterminated " + shown);
    else
      out.push_back(m.substr(m.find("longer than"), m.find(" bytes") - m.find("longer than")) +
                    " " + shown);
    out.back().insert(0, out.back().rfind("error: ", 0) == 0 ? "" : "error: ");
  }
};

TEST(SocketcandFramer, AgreesWithTheBytewiseModelUnderAnyChunking) {
  std::mt19937 rng(11);
  const std::string alphabet = "<<>> frame 123 1.5 AB\n\txyz";
  for (int round = 0; round < 3000; ++round) {
    const std::size_t max = std::vector<std::size_t>{1, 2, 3, 8, 16, 40, 256}[rng() % 7];
    std::string stream;
    const int length = static_cast<int>(rng() % 400);
    for (int j = 0; j < length; ++j)
      stream.push_back(alphabet[rng() % alphabet.size()]);
    ReferenceFramer model{max};
    std::vector<std::string> expected, got;
    Framer f(max);
    const Normalize sink{got};
    std::size_t at = 0;
    while (at < stream.size()) {
      const std::size_t n = std::min<std::size_t>(stream.size() - at, rng() % 60);
      model.feed(std::string_view(stream).substr(at, n), expected);
      f.feed(std::string_view(stream).substr(at, n), sink);
      ASSERT_EQ(f.pending(), model.current.size()) << stream;
      at += n;
    }
    ASSERT_EQ(got, expected) << "max " << max << " stream '" << stream << "'";
    ASSERT_EQ(f.garbage_bytes(), model.garbage);
    ASSERT_EQ(f.oversize_elements(), model.oversize);
  }
}

TEST(SocketcandFramer, AnElementSplitAtEveryPositionIsTheSame) {
  const std::string stream = "x < hi >\n< frame 123 1700000000.000250 40E20100 >< frame 1 <ok>";
  Collect whole;
  Framer one;
  one.feed(stream, whole.sink());
  ASSERT_EQ(whole.elements.size(), 3u);
  ASSERT_EQ(whole.errors.size(), 1u);
  for (std::size_t cut = 0; cut <= stream.size(); ++cut) {
    Collect c;
    Framer f;
    f.feed(std::string_view(stream).substr(0, cut), c.sink());
    f.feed(std::string_view(stream).substr(cut), c.sink());
    EXPECT_EQ(c.elements, whole.elements) << "cut at " << cut;
    EXPECT_EQ(c.errors, whole.errors) << "cut at " << cut;
    EXPECT_EQ(f.garbage_bytes(), 1u);
    EXPECT_EQ(f.pending(), 0u);
  }
}

TEST(SocketcandFramer, ElementOfExactlyMaxBytesPassesOneMoreIsSkipped) {
  for (std::size_t cut = 0; cut <= 17; ++cut) {
    const std::string fits = "< " + std::string(13, 'A') + " >";  // 17 bytes
    ASSERT_EQ(fits.size(), 17u);
    Collect c;
    Framer f(17);
    f.feed(std::string_view(fits).substr(0, cut), c.sink());
    EXPECT_LE(f.pending(), 16u);
    f.feed(std::string_view(fits).substr(cut), c.sink());
    EXPECT_EQ(c.elements, (std::vector<std::string>{fits})) << "cut at " << cut;
    EXPECT_TRUE(c.errors.empty());

    const std::string too_long = "< " + std::string(14, 'A') + " >< ok >";  // 18 bytes, then ok
    Collect d;
    Framer g(17);
    g.feed(std::string_view(too_long).substr(0, cut), d.sink());
    EXPECT_LE(g.pending(), 16u);
    g.feed(std::string_view(too_long).substr(cut), d.sink());
    EXPECT_EQ(d.elements, (std::vector<std::string>{"< ok >"})) << "cut at " << cut;
    ASSERT_EQ(d.errors.size(), 1u);
    EXPECT_NE(d.errors[0].find("longer than 17 bytes"), std::string::npos);
    EXPECT_NE(d.errors[0].find("'< AAAAAAAAAAAAAA'"), std::string::npos) << d.errors[0];
    EXPECT_EQ(g.oversize_elements(), 1u);
  }
}

TEST(SocketcandFramer, CompleteElementIsAViewIntoTheChunkPartialOneIsCopied) {
  const std::string chunk = "< hi >< fr";
  Framer f;
  std::vector<const char*> at;
  f.feed(chunk, [&](rig::Result<std::string_view> r) {
    ASSERT_TRUE(r.ok());
    at.push_back(r->data());
  });
  ASSERT_EQ(at.size(), 1u);
  EXPECT_EQ(at[0], chunk.data());
  EXPECT_EQ(f.pending(), 4u);
  std::string rest = "ame 123 1.5 11 >";
  std::string element;
  f.feed(rest, [&](rig::Result<std::string_view> r) { element = std::string(*r); });
  rest.assign(rest.size(), '#');  // the framer holds its own copy of the partial element
  EXPECT_EQ(element, "< frame 123 1.5 11 >");
  EXPECT_EQ(f.pending(), 0u);
}

TEST(SocketcandFramer, ResetForgetsThePartialElement) {
  Collect c;
  Framer f;
  f.feed("< fra", c.sink());
  EXPECT_EQ(f.pending(), 5u);
  f.reset();
  EXPECT_EQ(f.pending(), 0u);
  f.feed("me 1 >< ok >", c.sink());
  EXPECT_EQ(c.elements, (std::vector<std::string>{"< ok >"}));
  EXPECT_EQ(f.garbage_bytes(), 4u);  // 'm', 'e', '1' and '>' outside any element
}

TEST(SocketcandParse, Handshake) {
  EXPECT_EQ(must_parse("< hi >").kind, Message::Kind::hi);
  EXPECT_EQ(must_parse("< ok >").kind, Message::Kind::ok);
  EXPECT_EQ(must_parse("< echo >").kind, Message::Kind::echo);
  EXPECT_EQ(must_parse("<rawmode>").kind, Message::Kind::rawmode);
  auto open = must_parse("< open vcan0 >");
  EXPECT_EQ(open.kind, Message::Kind::open);
  EXPECT_EQ(open.text, "vcan0");
  auto other = must_parse("< bcmmode >");
  EXPECT_EQ(other.kind, Message::Kind::other);
  EXPECT_EQ(other.text, "bcmmode");
  for (const char* text :
       {"< hi there >", "< open >", "< open a b >", "< open v<an0 >", "< >", "hi", "<"})
    must_fail(text);
}

TEST(SocketcandParse, FrameStandardSpaced) {
  auto m = must_parse("< frame 123 1700000000.000250 11 22 33 >");
  EXPECT_EQ(m.kind, Message::Kind::frame);
  EXPECT_EQ(m.frame, Frame::standard(0x123, {0x11, 0x22, 0x33}));
  EXPECT_EQ(
      std::chrono::duration_cast<std::chrono::microseconds>(m.time.time_since_epoch()).count(),
      1700000000000250LL);
}

TEST(SocketcandParse, FrameExtendedContiguousAndEmpty) {
  auto m = must_parse("< frame 1FFFFFFF 23.424242 DEADBEEF >");
  EXPECT_TRUE(m.frame.extended);
  EXPECT_EQ(m.frame.id, 0x1FFFFFFFu);
  EXPECT_EQ(m.frame.len, 4);
  EXPECT_EQ(m.frame.data[0], 0xDE);
  EXPECT_EQ(m.frame.data[3], 0xEF);
  auto e = must_parse("< frame 000 23.424242  >");
  EXPECT_EQ(e.frame.len, 0);
  EXPECT_FALSE(e.frame.extended);
  auto mixed = must_parse("< frame 00000010 1.5 0102 3 >");
  EXPECT_TRUE(mixed.frame.extended);
  EXPECT_EQ(mixed.frame.len, 3);
  EXPECT_EQ(mixed.frame.data[2], 3);
  EXPECT_EQ(
      std::chrono::duration_cast<std::chrono::microseconds>(mixed.time.time_since_epoch()).count(),
      1500000);
}

TEST(SocketcandParse, MalformedFrames) {
  EXPECT_NE(must_fail("< frame 12345678901 1.0 >").find("11 digits"), std::string::npos);
  EXPECT_NE(must_fail("< frame 800 1.0 >").find("exceeds 0x7FF"), std::string::npos);
  EXPECT_NE(must_fail("< frame 3FFFFFFF 1.0 >").find("0x1FFFFFFF"), std::string::npos);
  must_fail("< frame 12G 1.0 >");
  EXPECT_NE(must_fail("< frame 123 1 >").find("timestamp"), std::string::npos);
  for (const char* text :
       {"< frame 123 .5 >", "< frame 123 1.1234567 >", "< frame 123 99999999999999999999999.0 >"})
    must_fail(text);
  EXPECT_NE(must_fail("< frame 123 1.0 112 >").find("odd"), std::string::npos);
  EXPECT_NE(must_fail("< frame 123 1.0 112233445566778899 >").find("more than 8"),
            std::string::npos);
  for (const char* text : {"< frame 123 1.0 1 2 3 4 5 6 7 8 9 >", "< frame 123 1.0 zz >",
                           "< frame 123 >", "< frame >"})
    must_fail(text);
}

TEST(SocketcandParse, Send) {
  auto m = must_parse("< send 10 2 a 5 >");
  EXPECT_EQ(m.kind, Message::Kind::send);
  EXPECT_EQ(m.frame, Frame::standard(0x010, {0x0A, 0x05}));
  auto x = must_parse("< send 12345678 8 0102030405060708 >");
  EXPECT_TRUE(x.frame.extended);
  EXPECT_EQ(x.frame.len, 8);
  EXPECT_EQ(must_parse("< send 123 0 >").frame.len, 0);
  EXPECT_NE(must_fail("< send 123 3 11 22 >").find("LEN 3 but 2"), std::string::npos);
  for (const char* text : {"< send 123 9 1 2 3 4 5 6 7 8 9 >", "< send 123 >", "< send 123 x >"})
    must_fail(text);
}

TEST(SocketcandParse, Error) {
  auto t = must_parse("< error could not open bus >");
  EXPECT_EQ(t.kind, Message::Kind::error);
  EXPECT_EQ(t.text, "could not open bus");
  EXPECT_FALSE(t.frame.error);
  auto f = must_parse("< error 004 12.000001 0004000000000000 >");
  EXPECT_EQ(f.kind, Message::Kind::error);
  EXPECT_TRUE(f.frame.error);
  EXPECT_EQ(f.frame.id, 0x004u);
  EXPECT_EQ(f.frame.len, 8);
  EXPECT_EQ(must_parse("< error >").text, "");
}

TEST(SocketcandFormat, RoundTrips) {
  EXPECT_EQ(format_send(Frame::standard(0x610, {0x40, 0x00, 0x10, 0x00})),
            "< send 610 4 40 00 10 00 >");
  EXPECT_EQ(format_open("vcan0"), "< open vcan0 >");
  EXPECT_EQ(format_rawmode(), "< rawmode >");
  EXPECT_EQ(format_echo(), "< echo >");
  EXPECT_EQ(format_error("a <b> c"), "< error a _b_ c >");
  const TimePoint t{std::chrono::microseconds(1700000000000250LL)};
  EXPECT_EQ(format_frame(Frame::standard(0x190, {1, 2}), t),
            "< frame 190 1700000000.000250 0102 >");
  EXPECT_EQ(format_frame(Frame::standard(0x190, {}), t), "< frame 190 1700000000.000250  >");
  Frame x = Frame::standard(0x1ABCDEF, {0xFF});
  x.extended = true;
  EXPECT_EQ(format_send(x), "< send 01ABCDEF 1 FF >");
  auto back = must_parse(format_frame(x, t));
  EXPECT_EQ(back.frame, x);
  EXPECT_EQ(back.time, t);
  EXPECT_EQ(must_parse(format_send(x)).frame, x);
  EXPECT_EQ(must_parse(format_send(Frame::standard(0x7FF, {}))).frame, Frame::standard(0x7FF, {}));
}
