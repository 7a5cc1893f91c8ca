#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <fstream>
#include <mutex>

#include "api_test_support.hpp"
#include "rig/api/params.hpp"

namespace rig::api::test {
namespace {

json parse_line(Client& c, std::chrono::milliseconds timeout = 5s) {
  auto line = c.read_line(timeout);
  if (!line) return json{{"read_error", line.error().message()}};
  if (!*line) return json{{"read_error", "timeout"}};
  return json::parse(**line, nullptr, false);
}

int error_code(const json& answer) {
  return answer.at("error").at("code").get<int>();
}
std::string error_message(const json& answer) {
  return answer.at("error").at("message");
}

void register_basics(Server& s) {
  s.add_method(
      {.name = "status", .handler = sync([](const json&, const ClientInfo& c) -> Result<json> {
                           return json{{"ok", true}, {"client", c.id}};
                         })});
  s.add_method({.name = "capture",
                .params = {Param::number("duration_s", {.min = 0.1, .max = 3600}).required(),
                           Param::string("name")},
                .handler = sync([](const json& p, const ClientInfo&) -> Result<json> {
                  return json{{"duration_s", p["duration_s"]}};
                })});
  s.add_method(
      {.name = "fails", .handler = sync([](const json&, const ClientInfo&) -> Result<json> {
                          return Error(Errc::unsafe, "interlock open: close the door");
                        })});
  s.add_method({.name = "throws", .handler = [](const json&, const ClientInfo&, Reply) {
                  throw std::runtime_error("boom");
                }});
  s.add_method({.name = "forgets", .handler = [](const json&, const ClientInfo&, Reply) {}});
  s.add_stream("attitude");
  s.add_stream("events");
}

// --- parameter helpers ---------------------------------------------------------------------

TEST(Params, MessagesNameTheParameterAndTheProblem) {
  json p{{"duration_s", "ten"}, {"speed", -5}, {"axis", "upper"}, {"on", 1}};
  auto d = require_number(p, "duration_s");
  ASSERT_FALSE(d);
  EXPECT_EQ(rpc_code(d.error()), -32602);
  EXPECT_EQ(d.error().message(), "parameter 'duration_s' must be a number, got string \"ten\"");
  auto m = require_number(json::object(), "duration_s");
  EXPECT_EQ(m.error().message(), "parameter 'duration_s' is missing: give a number");
  auto r = require_number(p, "speed", {.min = 0});
  EXPECT_EQ(r.error().message(), "parameter 'speed' must be >= 0, got -5");
  auto a = require_choice(p, "axis", {"inner", "middle", "outer"});
  EXPECT_EQ(a.error().message(),
            "parameter 'axis' must be one of inner, middle, outer, got \"upper\"");
  EXPECT_EQ(require_bool(p, "on").error().message(),
            "parameter 'on' must be true or false, got number 1");
  auto u = reject_unknown(p, {"duration_s"}, "capture");
  ASSERT_FALSE(u);
  EXPECT_NE(u.error().message().find("unknown parameter 'axis'; capture takes: duration_s"),
            std::string::npos);
  EXPECT_TRUE(*optional_number(json::object(), "accel_dps2") == std::nullopt);
  EXPECT_EQ(**optional_number(json{{"x", 2.5}}, "x"), 2.5);
  EXPECT_EQ(*require_number(json{{"x", 7}}, "x", {.min = 0, .max = 10}), 7);
}

TEST(Rpc, RigErrorsMapToApiCodesAndBack) {
  EXPECT_EQ(to_rpc_error(Error(Errc::busy, "b")).code, 1001);
  EXPECT_EQ(to_rpc_error(Error(Errc::unsafe, "u")).code, 1002);
  EXPECT_EQ(to_rpc_error(Error(Errc::timeout, "t")).code, 1003);
  EXPECT_EQ(to_rpc_error(Error(Errc::not_found, "n")).code, 1004);
  EXPECT_EQ(to_rpc_error(Error(Errc::aborted, "a")).code, 1006);
  EXPECT_EQ(to_rpc_error(Error(Errc::invalid_argument, "i")).code, 1000);
  EXPECT_EQ(to_rpc_error(Error(Code::procedure_invalid, "p")).code, 1005);
  EXPECT_EQ(to_rpc_error(Error(Errc::not_found, "n")).data, json({{"errc", "not_found"}}));
  auto back = to_rig_error({1007, "a procedure is running", nullptr});
  EXPECT_EQ(rpc_code(back), 1007);
  EXPECT_EQ(back.message(), "a procedure is running");
}

TEST(OwnershipHelper, BusyMessageNamesTheOwner) {
  Ownership own;
  ClientInfo alice{.id = 3, .name = "rigctl", .pid = 1234, .uid = 0, .gid = 0};
  ClientInfo bob{.id = 4, .name = "", .pid = 99, .uid = 1000, .gid = 1000};
  EXPECT_TRUE(own.claim(alice));
  EXPECT_TRUE(own.claim(alice));
  auto busy = own.claim(bob);
  ASSERT_FALSE(busy);
  EXPECT_EQ(rpc_code(busy.error()), 1001);
  EXPECT_EQ(
      busy.error().message().rfind("busy, owned by client 3 (rigctl, pid 1234, uid 0) since ", 0),
      0u)
      << busy.error().message();
  EXPECT_NE(busy.error().message().find("; it must release or disconnect"), std::string::npos);
  EXPECT_FALSE(own.release(4));
  EXPECT_TRUE(own.release(3));
  EXPECT_TRUE(own.claim(bob));
  EXPECT_EQ(own.to_json()["client"], 4);
}

// --- protocol errors -------------------------------------------------------------------------

TEST(Server, ParseErrorInvalidRequestAndUnknownMethod) {
  TestServer ts({}, register_basics);
  ASSERT_TRUE(ts.started()) << ts.started().error().message();
  auto c = ts.connect();

  ASSERT_TRUE(c.send_line("this is not json"));
  auto a = parse_line(c);
  EXPECT_EQ(error_code(a), -32700);
  EXPECT_TRUE(a["id"].is_null());
  EXPECT_NE(error_message(a).find("not JSON"), std::string::npos);

  ASSERT_TRUE(c.send_line(R"({"id":1,"method":"status"})"));
  a = parse_line(c);
  EXPECT_EQ(error_code(a), -32600);
  EXPECT_EQ(a["id"], 1);
  EXPECT_NE(error_message(a).find("jsonrpc"), std::string::npos);

  ASSERT_TRUE(c.send_line("42"));
  EXPECT_EQ(error_code(parse_line(c)), -32600);
  ASSERT_TRUE(c.send_line("[]"));
  EXPECT_EQ(error_code(parse_line(c)), -32600);
  ASSERT_TRUE(c.send_line(R"({"jsonrpc":"2.0","id":{"x":1},"method":"status"})"));
  EXPECT_EQ(error_code(parse_line(c)), -32600);

  auto nf = c.call("no.such.method");
  ASSERT_FALSE(nf);
  EXPECT_EQ(rpc_code(nf.error()), -32601);
  EXPECT_NE(nf.error().message().find("no method 'no.such.method'; methods: "), std::string::npos);
  EXPECT_NE(nf.error().message().find("status"), std::string::npos);

  // Still usable after all of that.
  auto s = c.call("status");
  ASSERT_TRUE(s) << s.error().message();
  EXPECT_EQ((*s)["ok"], true);
}

TEST(Server, BadParamsNameTheParameter) {
  TestServer ts({}, register_basics);
  auto c = ts.connect();
  ASSERT_TRUE(c.send_line(R"({"jsonrpc":"2.0","id":7,"method":"capture","params":[10]})"));
  auto a = parse_line(c);
  EXPECT_EQ(error_code(a), -32602);
  EXPECT_NE(error_message(a).find("by name"), std::string::npos);

  auto missing = c.call("capture");
  ASSERT_FALSE(missing);
  EXPECT_EQ(rpc_code(missing.error()), -32602);
  EXPECT_EQ(missing.error().message(), "parameter 'duration_s' is missing: give a number");
  auto negative = c.call("capture", {{"duration_s", -1}});
  EXPECT_EQ(negative.error().message(), "parameter 'duration_s' must be >= 0.1, got -1");
  auto unknown = c.call("capture", {{"duration_s", 1}, {"lenght", 3}});
  EXPECT_NE(unknown.error().message().find("unknown parameter 'lenght'"), std::string::npos);
  auto good = c.call("capture", {{"duration_s", 2.5}});
  ASSERT_TRUE(good);
  EXPECT_EQ((*good)["duration_s"], 2.5);
}

TEST(Server, ApplicationErrorsKeepCodeMessageAndData) {
  TestServer ts({}, register_basics);
  auto c = ts.connect();
  auto r = c.call("fails");
  ASSERT_FALSE(r);
  EXPECT_EQ(rpc_code(r.error()), 1002);
  EXPECT_EQ(r.error().message(), "interlock open: close the door");
  EXPECT_EQ(c.last_error_data(), json({{"errc", "unsafe"}}));

  auto t = c.call("throws");
  ASSERT_FALSE(t);
  EXPECT_EQ(rpc_code(t.error()), -32603);
  EXPECT_NE(t.error().message().find("boom"), std::string::npos);

  auto f = c.call("forgets");
  ASSERT_FALSE(f);
  EXPECT_EQ(rpc_code(f.error()), -32603);
  EXPECT_NE(f.error().message().find("without answering"), std::string::npos);
}

TEST(Server, NotificationsAreNeverAnswered) {
  std::atomic<int> calls{0};
  TestServer ts({}, [&](Server& s) {
    register_basics(s);
    s.add_method(
        {.name = "count", .handler = sync([&](const json&, const ClientInfo&) -> Result<json> {
                            ++calls;
                            return json{{"calls", calls.load()}};
                          })});
  });
  auto c = ts.connect();
  ASSERT_TRUE(c.send_line(R"({"jsonrpc":"2.0","method":"count"})"));
  ASSERT_TRUE(c.send_line(R"({"jsonrpc":"2.0","method":"no.such"})"));
  ASSERT_TRUE(c.send_line(R"({"jsonrpc":"2.0","method":"capture","params":{}})"));
  ASSERT_TRUE(c.send_line(R"({"jsonrpc":"2.0","id":"after","method":"count"})"));
  auto a = parse_line(c);  // the first line back answers the request, not the notifications
  EXPECT_EQ(a["id"], "after");
  EXPECT_EQ(a["result"]["calls"], 2);
}

TEST(Server, BatchesGetOneArrayWithoutTheNotifications) {
  TestServer ts({}, register_basics);
  auto c = ts.connect();
  ASSERT_TRUE(c.send_line(R"([{"jsonrpc":"2.0","id":1,"method":"status"},)"
                          R"({"jsonrpc":"2.0","method":"status"},)"
                          R"({"jsonrpc":"2.0","id":2,"method":"nope"}, 5])"));
  auto a = parse_line(c);
  ASSERT_TRUE(a.is_array()) << a.dump();
  ASSERT_EQ(a.size(), 3u);
  EXPECT_EQ(a[0]["id"], 1);
  EXPECT_EQ(a[1]["error"]["code"], -32601);
  EXPECT_EQ(a[2]["error"]["code"], -32600);
}

TEST(Server, AsynchronousHandlersAnswerLaterFromAnyThread) {
  std::mutex mutex;
  std::vector<Reply> parked;
  TestServer ts({}, [&](Server& s) {
    s.add_method({.name = "slow",
                  .params = {Param::number("x")},
                  .handler = [&](const json& p, const ClientInfo&, Reply r) {
                    std::lock_guard lock(mutex);
                    r.finish(json{{"echo", p.value("x", 0)}});  // answered once...
                    parked.push_back(r);                        // ...and a second answer is ignored
                  }});
    s.add_method({.name = "later", .handler = [&](const json&, const ClientInfo&, Reply r) {
                    std::lock_guard lock(mutex);
                    parked.push_back(r);
                  }});
  });
  auto c = ts.connect();
  auto first = c.call("slow", {{"x", 5}});
  ASSERT_TRUE(first);
  EXPECT_EQ((*first)["echo"], 5);
  {
    std::lock_guard lock(mutex);
    parked.back().result(json{{"late", true}});
    EXPECT_TRUE(parked.back().done());
  }

  std::thread completer([&] {
    ASSERT_TRUE(eventually([&] {
      std::lock_guard lock(mutex);
      return parked.size() == 2;
    }));
    std::lock_guard lock(mutex);
    parked[1].result(json{{"from", "another thread"}});
  });
  auto second = c.call("later", json::object(), 5s);
  completer.join();
  ASSERT_TRUE(second) << second.error().message();
  EXPECT_EQ((*second)["from"], "another thread");
  // The ignored duplicate answer must not show up later.
  auto third = c.call("slow", {{"x", 6}});
  ASSERT_TRUE(third);
  EXPECT_EQ((*third)["echo"], 6);
  std::lock_guard lock(mutex);
  parked.clear();
}

// --- streams -------------------------------------------------------------------------------

TEST(Server, SubscribersGetPublishedNotifications) {
  TestServer ts({.max_subscriptions = 2}, register_basics);
  auto c = ts.connect();
  auto bad = c.call("subscribe", {{"streams", {"weather"}}});
  ASSERT_FALSE(bad);
  EXPECT_EQ(rpc_code(bad.error()), -32602);
  EXPECT_NE(bad.error().message().find("unknown stream 'weather'; streams: attitude, events"),
            std::string::npos);

  auto sub = c.call("subscribe", {{"streams", {"attitude"}}});
  ASSERT_TRUE(sub) << sub.error().message();
  EXPECT_EQ((*sub)["subscribed"], json({"attitude"}));

  auto n = ts.loop().on_loop([&] {
    ts.server().publish("events", {{"kind", "nobody listens"}});
    return ts.server().publish("attitude", {{"roll", 1.5}});
  });
  EXPECT_EQ(n, 1u);
  auto got = c.next_notification(5s);
  ASSERT_TRUE(got && *got);
  EXPECT_EQ((*got)->method, "attitude");
  EXPECT_EQ((*got)->params["roll"], 1.5);

  ASSERT_TRUE(c.call("unsubscribe"));
  EXPECT_EQ(ts.loop().on_loop([&] { return ts.server().publish("attitude", {{"roll", 2}}); }), 0u);
}

TEST(Server, MaxRateHzSkipsNotificationsBeyondTheRateForThatClientOnly) {
  TestServer ts({}, register_basics);
  auto slow = ts.connect();
  auto full = ts.connect();
  ASSERT_TRUE(slow.call("subscribe", {{"streams", {"attitude"}}, {"max_rate_hz", 10}}));
  ASSERT_TRUE(full.call("subscribe", {{"streams", {"attitude"}}}));
  auto zero = slow.call("subscribe", {{"streams", {"attitude"}}, {"max_rate_hz", 0}});
  ASSERT_FALSE(zero);
  EXPECT_EQ(rpc_code(zero.error()), -32602);
  // 100 samples 10 ms apart (1 s): the 10 Hz client gets about a tenth, the other all of them.
  std::size_t queued = 0;
  for (int i = 0; i < 100; ++i) {
    queued += ts.loop().on_loop([&] { return ts.server().publish_text("attitude", "{\"i\":1}"); });
    std::this_thread::sleep_for(10ms);
  }
  auto count = [](Client& c) {
    int n = 0;
    while (true) {
      auto got = c.next_notification(300ms);
      if (!got || !*got) return n;
      ++n;
    }
  };
  const int full_got = count(full), slow_got = count(slow);
  EXPECT_EQ(full_got, 100);
  EXPECT_GE(slow_got, 8);
  EXPECT_LE(slow_got, 13);
  EXPECT_EQ(queued, static_cast<std::size_t>(full_got + slow_got));
}

TEST(Server, HasSubscribersFollowsSubscribeUnsubscribeAndDisconnect) {
  TestServer ts({}, register_basics);
  auto has = [&](const char* stream) {
    return ts.loop().on_loop([&] { return ts.server().has_subscribers(stream); });
  };
  EXPECT_FALSE(has("attitude"));
  {
    auto c = ts.connect();
    ASSERT_TRUE(c.call("subscribe", {{"streams", {"attitude"}}}));
    EXPECT_TRUE(has("attitude"));
    EXPECT_FALSE(has("events"));
    ASSERT_TRUE(c.call("unsubscribe"));
    EXPECT_FALSE(has("attitude"));
    ASSERT_TRUE(c.call("subscribe", {{"streams", {"attitude"}}}));
    EXPECT_TRUE(has("attitude"));
  }
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (has("attitude") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::yield();
  EXPECT_FALSE(has("attitude")) << "a client that left no longer counts";
}

TEST(Server, WantsIsFalseWhileEveryRateLimitedSubscriberWaitsForItsInterval) {
  TestServer ts({}, register_basics);
  auto wants = [&] { return ts.loop().on_loop([&] { return ts.server().wants("attitude"); }); };
  EXPECT_FALSE(wants()) << "nobody subscribes";
  auto slow = ts.connect();
  ASSERT_TRUE(slow.call("subscribe", {{"streams", {"attitude"}}, {"max_rate_hz", 0.5}}));
  EXPECT_TRUE(wants()) << "the first notification is due at once";
  EXPECT_EQ(ts.loop().on_loop([&] { return ts.server().publish_text("attitude", "{}"); }), 1u);
  EXPECT_FALSE(wants()) << "the only subscriber takes the next one in 2 s";
  EXPECT_EQ(ts.loop().on_loop([&] { return ts.server().publish("attitude", {{"i", 1}}); }), 0u);
  EXPECT_TRUE(ts.loop().on_loop([&] { return ts.server().has_subscribers("attitude"); }));

  auto full = ts.connect();
  ASSERT_TRUE(full.call("subscribe", {{"streams", {"attitude"}}}));
  EXPECT_TRUE(wants()) << "a full-rate subscriber wants every one";
  // Back to back and apart: the line of one sample is reused for the next only once no queue
  // holds it, so every client reads what was published.
  for (int i = 0; i < 50; ++i) {
    ts.loop().on_loop(
        [&] { return ts.server().publish_text("attitude", "{\"n\":" + std::to_string(i) + "}"); });
    if (i % 10 == 0) std::this_thread::sleep_for(5ms);
  }
  for (int i = 0; i < 50; ++i) {
    auto got = full.next_notification(5s);
    ASSERT_TRUE(got && *got);
    EXPECT_EQ((*got)->params["n"], i);
  }
}

TEST(Server, SlowSubscriberDoesNotStallTheServerAndLosesOldestNotifications) {
  ServerOptions opt;
  opt.queue_messages = 64;
  opt.queue_bytes = 256 * 1024;
  TestServer ts(opt, register_basics);
  auto slow = ts.connect();
  ASSERT_TRUE(slow.call("subscribe", {{"streams", {"attitude"}}}));
  auto other = ts.connect();

  // The slow client never reads while we publish far more than the socket buffers hold.
  std::string padding(1000, 'x');
  for (int batch = 0; batch < 20; ++batch) {
    ts.loop().on_loop([&] {
      for (int i = 0; i < 1000; ++i)
        ts.server().publish("attitude", {{"seq", batch * 1000 + i}, {"pad", padding}});
    });
    auto answer = other.call("status", json::object(), 2s);  // the loop keeps answering
    ASSERT_TRUE(answer) << answer.error().message();
  }
  auto stats = ts.loop().on_loop([&] { return ts.server().clients(); });
  ASSERT_EQ(stats.size(), 2u);
  const auto& s = stats[0].streams.empty() ? stats[1] : stats[0];
  EXPECT_GT(s.dropped, 10000u);
  EXPECT_LE(s.queued_messages, 64u);
  EXPECT_LE(s.queued_bytes, 256u * 1024);

  // When it reads again it gets the newest notifications, in order, and the count of what it
  // lost: every notification is either delivered or counted.
  std::int64_t last_seq = -1;
  std::uint64_t received = 0, told = 0;
  while (last_seq != 19999 || told != s.dropped) {
    auto n = slow.next_notification(5s);
    ASSERT_TRUE(n && *n) << "stuck at seq " << last_seq << ", told " << told;
    if ((*n)->method == "dropped") {
      told = (*n)->params["dropped"].get<std::uint64_t>();
      continue;
    }
    auto seq = (*n)->params["seq"].get<std::int64_t>();
    EXPECT_GT(seq, last_seq);
    last_seq = seq;
    ++received;
  }
  EXPECT_EQ(received + told, 20000u);
}

TEST(Server, AClientThatDoesNotReadItsAnswersIsNoLongerReadButOthersAreServed) {
  ServerOptions opt;
  opt.queue_bytes = 64 * 1024;
  TestServer ts(opt, register_basics);
  int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strcpy(addr.sun_path, ts.path().c_str());
  ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  std::string request = R"({"jsonrpc":"2.0","id":1,"method":"status"})"
                        "\n";
  std::string flood;
  for (int i = 0; i < 200; ++i)
    flood += request;
  // Write until the kernel refuses more: the server has stopped reading this client.
  std::size_t written = 0;
  auto end = std::chrono::steady_clock::now() + 10s;
  bool blocked = false;
  while (std::chrono::steady_clock::now() < end && !blocked) {
    ssize_t n = ::send(fd, flood.data(), flood.size(), MSG_NOSIGNAL);
    if (n > 0) {
      written += static_cast<std::size_t>(n);
      continue;
    }
    if (errno != EAGAIN) break;
    // EAGAIN: is the server still draining our requests? Give it a moment to catch up.
    pollfd p{fd, POLLOUT, 0};
    blocked = ::poll(&p, 1, 200) == 0;
  }
  EXPECT_TRUE(blocked) << "wrote " << written << " bytes without the server pushing back";
  auto other = ts.connect();
  auto answer = other.call("status", json::object(), 2s);
  EXPECT_TRUE(answer) << answer.error().message();
  auto stats = ts.loop().on_loop([&] { return ts.server().clients(); });
  for (const auto& c : stats)
    EXPECT_LT(c.queued_bytes, opt.queue_bytes + 256 * 1024) << c.info.describe();
  ::close(fd);
}

// --- limits --------------------------------------------------------------------------------

TEST(Server, OversizedRequestGetsAnErrorAndTheConnectionCloses) {
  TestServer ts({.max_request_bytes = 1024}, register_basics);
  auto c = ts.connect();
  auto fine = c.call("capture", {{"duration_s", 1}, {"name", std::string(800, 'n')}});
  EXPECT_TRUE(fine.ok()) << fine.error().message();
  ASSERT_TRUE(c.send_line(std::string(5000, ' ') + "x"));
  auto a = parse_line(c);
  ASSERT_TRUE(a.contains("error")) << a.dump();
  EXPECT_EQ(error_code(a), -32600);
  EXPECT_NE(error_message(a).find("longer than 1024 bytes"), std::string::npos);
  auto after = c.read_line(5s);
  ASSERT_FALSE(after);
  EXPECT_TRUE(after.error() == Errc::disconnected);
}

TEST(Server, DeeplyNestedRequestIsRefusedAndTheServerLivesOn) {
  TestServer ts({}, register_basics);
  auto c = ts.connect();
  // A few tens of kilobytes, far under the line limit, nested far deeper than any request.
  const int depth = 20000;
  std::string line = R"({"jsonrpc":"2.0","id":1,"method":"status","params":{"a":)";
  line += std::string(depth, '[') + std::string(depth, ']') + "}}";
  ASSERT_TRUE(c.send_line(line));
  auto a = parse_line(c);
  ASSERT_TRUE(a.contains("error")) << a.dump();
  EXPECT_EQ(error_code(a), -32700);  // refused by the parser, before any of it is built
  EXPECT_NE(error_message(a).find("nested deeper than 64 levels"), std::string::npos);
  auto status = c.call("status");
  EXPECT_TRUE(status.ok()) << status.error().message();
}

TEST(Server, MaxClientsRefusesTheNextOneWithAReason) {
  TestServer ts({.max_clients = 2}, register_basics);
  auto a = ts.connect();
  auto b = ts.connect();
  ASSERT_TRUE(a.call("status"));
  ASSERT_TRUE(b.call("status"));
  auto c = ts.connect();
  auto refused = c.call("status");
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message().find("too many clients (2 connected, the limit is 2)"),
            std::string::npos)
      << refused.error().message();
  b.close();
  ASSERT_TRUE(eventually([&] {
    auto d = Client::connect(ts.path(), 1s);
    return d && d->call("status", json::object(), 1s).ok();
  }));
}

// --- ownership -----------------------------------------------------------------------------

TEST(Server, MotionOwnershipBusyReleaseDisconnectAndStopForAll) {
  TestServer ts({}, [](Server& s) {
    register_basics(s);
    s.add_method({.name = "table.enable",
                  .access = Access::motion,
                  .params = {Param::boolean("on").required()},
                  .handler = sync([](const json&, const ClientInfo& c) -> Result<json> {
                    return json{{"by", c.id}};
                  })});
    s.add_method({.name = "table.stop",
                  .access = Access::safety,
                  .handler = sync([](const json&, const ClientInfo&) -> Result<json> {
                    return json::object();
                  })});
  });
  auto alice = ts.connect();
  auto bob = ts.connect();
  ASSERT_TRUE(alice.call("hello", {{"name", "alice"}}));
  ASSERT_TRUE(bob.call("hello", {{"name", "bob"}}));
  ASSERT_TRUE(alice.call("table.enable", {{"on", true}}));

  auto busy = bob.call("table.enable", {{"on", true}});
  ASSERT_FALSE(busy);
  EXPECT_EQ(rpc_code(busy.error()), 1001);
  std::string owner = "busy, owned by client 1 (alice, pid " + std::to_string(::getpid()) +
                      ", uid " + std::to_string(::getuid()) + ") since ";
  EXPECT_EQ(busy.error().message().rfind(owner, 0), 0u) << busy.error().message();
  EXPECT_TRUE(bob.call("table.stop").ok());  // safety first: stop is open to everyone
  EXPECT_TRUE(bob.call("status").ok());

  ASSERT_TRUE(alice.call("release"));
  auto mine = bob.call("table.enable", {{"on", false}});
  ASSERT_TRUE(mine) << mine.error().message();
  EXPECT_EQ((*mine)["by"], 2);
  EXPECT_FALSE(alice.call("table.enable", {{"on", true}}).ok());

  auto seen = ts.loop().on_loop([&] { return ts.server().ownership().to_json(); });
  EXPECT_EQ(seen["name"], "bob");

  bob.close();  // disconnecting frees motion
  ASSERT_TRUE(eventually([&] { return alice.call("table.enable", {{"on", true}}).ok(); }));
}

// --- socket security and lifecycle ---------------------------------------------------------

TEST(Server, SocketModeIs0660ByDefault) {
  TestServer ts({}, register_basics);
  ASSERT_TRUE(ts.started());
  struct stat st {};
  ASSERT_EQ(::stat(ts.path().c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660u);
}

TEST(Server, SocketModeAndGroupAreConfigurable) {
  TestServer ts({.socket_mode = 0600, .socket_group = "root"}, register_basics);
  ASSERT_TRUE(ts.started()) << ts.started().error().message();
  struct stat st {};
  ASSERT_EQ(::stat(ts.path().c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_EQ(st.st_gid, 0u);
}

TEST(Server, UnknownGroupIsRefused) {
  std::string dir = make_temp_dir();
  Loop loop;
  Server s(loop.io().get_executor(),
           {.socket_path = dir + "/rigd.sock", .socket_group = "no-such-group-rig"});
  auto r = s.start();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message().find("socket group 'no-such-group-rig' does not exist"),
            std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Server, PeersOutsideTheAllowedListAreRefused) {
  ServerOptions opt;
  opt.allowed_uids = {::getuid() + 12345};
  TestServer ts(opt, register_basics);
  auto c = ts.connect();
  auto r = c.call("status");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message().find("uid " + std::to_string(::getuid()) + " (gid "),
            std::string::npos)
      << r.error().message();
  EXPECT_NE(r.error().message().find("may not use rigd"), std::string::npos);
}

TEST(Server, PeersInAnAllowedGroupAreAccepted) {
  ServerOptions opt;
  opt.allowed_uids = {::getuid() + 12345};
  opt.allowed_gids = {::getgid()};
  TestServer ts(opt, register_basics);
  auto c = ts.connect();
  EXPECT_TRUE(c.call("status").ok());
}

TEST(Server, StaleSocketIsRemovedButALiveServerIsNot) {
  std::string dir = make_temp_dir();
  std::string path = dir + "/rigd.sock";
  {  // a socket file nobody listens on: what a killed daemon leaves behind
    int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strcpy(addr.sun_path, path.c_str());
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    ::close(fd);
    ASSERT_TRUE(std::filesystem::exists(path));
  }
  TestServer first({.socket_path = path}, register_basics);
  ASSERT_TRUE(first.started()) << first.started().error().message();
  auto c = first.connect();
  EXPECT_TRUE(c.call("status").ok());

  Loop loop;
  Server second(loop.io().get_executor(), {.socket_path = path});
  auto refused = second.start();
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().message(),
            "another rigd is already listening on " + path + "; stop it first or pass --socket");
  EXPECT_TRUE(c.call("status").ok());  // the first one is untouched
  std::filesystem::remove_all(dir);
}

TEST(Server, RefusesAPathThatIsNotASocketAndCreatesMissingDirectories) {
  std::string dir = make_temp_dir();
  std::ofstream(dir + "/file") << "x";
  Loop loop;
  Server not_socket(loop.io().get_executor(), {.socket_path = dir + "/file"});
  auto r = not_socket.start();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message().find("exists and is not a socket"), std::string::npos);

  Server under_file(loop.io().get_executor(), {.socket_path = dir + "/file/sub/rigd.sock"});
  auto u = under_file.start();
  ASSERT_FALSE(u);
  EXPECT_NE(u.error().message().find("cannot create the socket directory " + dir + "/file/sub"),
            std::string::npos)
      << u.error().message();

  Server tcp(loop.io().get_executor(), {.socket_path = dir + "/t.sock", .tcp_listen = ":7000"});
  auto t = tcp.start();
  ASSERT_FALSE(t);
  EXPECT_NE(t.error().message().find("not yet supported"), std::string::npos);

  {
    TestServer nested({.socket_path = dir + "/a/b/rigd.sock"}, register_basics);
    ASSERT_TRUE(nested.started()) << nested.started().error().message();
    EXPECT_TRUE(std::filesystem::exists(dir + "/a/b/rigd.sock"));
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/a/b/rigd.sock"));  // removed at stop
  std::filesystem::remove_all(dir);
}

TEST(Client, ConnectErrorSaysWhy) {
  auto c = Client::connect("/nonexistent-dir-rig/rigd.sock", 1s);
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().message(),
            "cannot connect to /nonexistent-dir-rig/rigd.sock: connect: No such file or directory");
  EXPECT_TRUE(c.error() == Errc::disconnected);
}

TEST(Client, DisconnectDuringACallIsAnError) {
  std::atomic<bool> asked{false};
  std::vector<Reply> parked;
  auto ts = std::make_unique<TestServer>(ServerOptions{}, [&](Server& s) {
    s.add_method({.name = "hang", .handler = [&](const json&, const ClientInfo&, Reply r) {
                    parked.push_back(r);
                    asked = true;
                  }});
  });
  auto c = ts->connect();
  std::thread stopper([&] {
    ASSERT_TRUE(eventually([&] { return asked.load(); }));
    ts->loop().on_loop([&] {
      ts->server().stop();
      parked.clear();
    });
  });
  auto r = c.call("hang", json::object(), 10s);
  stopper.join();
  ASSERT_FALSE(r);
  EXPECT_TRUE(r.error() == Errc::disconnected) << r.error().message();
}

}  // namespace
}  // namespace rig::api::test
