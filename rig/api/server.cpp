#include "rig/api/server.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <boost/asio/dispatch.hpp>

#include "rig/api/server_internal.hpp"
#include "rig/base/json_input.hpp"

namespace rig::api {

namespace asio = boost::asio;

namespace {

/// True when `name` needs no escaping in a JSON string.
bool plain(std::string_view name) {
  return std::none_of(name.begin(), name.end(), [](char c) {
    return static_cast<unsigned char>(c) < 0x20 || c == '"' || c == '\\';
  });
}

}  // namespace

// ---------------------------------------------------------------------------------------------

struct Reply::State {
  asio::any_io_executor executor;
  std::weak_ptr<Server::Impl> server;  // answers only while the server runs
  json id;
  bool notification = false;
  std::string method;
  std::function<void(json)> deliver;
  std::atomic<bool> done{false};

  bool live() const;

  void complete(json answer) {
    if (done.exchange(true)) {
      spdlog::warn("api: '{}' was answered twice; the second answer is ignored", method);
      return;
    }
    if (!live()) return;
    auto deliver_fn = std::move(deliver);
    asio::dispatch(executor, [deliver_fn = std::move(deliver_fn), answer = std::move(answer),
                              notification = notification]() mutable {
      deliver_fn(notification ? json(nullptr) : std::move(answer));
    });
  }

  ~State() {
    if (done.load() || !deliver || !live()) return;
    done = true;
    json answer =
        notification
            ? json(nullptr)
            : error_response(id, rpc(Code::internal_error, "the daemon dropped '" + method +
                                                               "' without answering (a bug: please "
                                                               "report it with the daemon log)"));
    asio::dispatch(executor, [deliver_fn = std::move(deliver), answer = std::move(answer)]() {
      deliver_fn(answer);
    });
  }
};

bool Reply::State::live() const {
  auto s = server.lock();
  return s && s->running;
}

void Reply::result(json value) {
  if (!state_) return;
  state_->complete(json{{"jsonrpc", "2.0"}, {"id", state_->id}, {"result", std::move(value)}});
}

void Reply::fail(RpcError error) {
  if (!state_) return;
  state_->complete(error_response(state_->id, error));
}

void Reply::fail(const rig::Error& error) {
  fail(to_rpc_error(error));
}

void Reply::finish(Result<json> r) {
  if (r)
    result(std::move(*r));
  else
    fail(r.error());
}

bool Reply::done() const {
  return !state_ || state_->done.load();
}
bool Reply::is_notification() const {
  return !state_ || state_->notification;
}

// ---------------------------------------------------------------------------------------------

void Server::Impl::admit(std::unique_ptr<Transport> transport, ClientInfo info,
                         ConnectionPolicy policy, std::string refusal) {
  const auto& opt = server->options_;
  if (refusal.empty() && connections.size() >= opt.max_clients)
    refusal = fmt::format(
        "too many clients ({} connected, the limit is {}); close another "
        "rigctl/watch/dashboard or raise the daemon's api.max_clients",
        connections.size(), opt.max_clients);

  auto connection = std::make_shared<Connection>(weak_from_this(), std::move(transport), info,
                                                 std::move(policy), opt);
  if (!refusal.empty()) {
    spdlog::warn("api: refused {}: {}", info.describe(), refusal);
    connection->send_json(
        error_response(nullptr, rpc(Code::rig_error, refusal, {{"errc", "rejected"}})), false);
    connection->close_after_flush();
    // Not registered: the connection keeps itself alive through its pending write.
    return;
  }
  spdlog::info("api: {} connected", info.describe());
  connections[info.id] = connection;
  connection->start();
}

void Server::Impl::closed(std::uint64_t id) {
  auto it = connections.find(id);
  if (it == connections.end()) return;
  auto connection = it->second;
  connections.erase(it);
  ClientInfo info = connection->info();
  if (server->ownership_.release(id))
    spdlog::info("api: {} disconnected; motion is free again", info.describe());
  else
    spdlog::info("api: {} disconnected", info.describe());
  for (auto& cb : disconnect_callbacks)
    cb(info);
}

void Server::Impl::dispatch(const std::shared_ptr<Connection>& connection, const json& request,
                            std::function<void(json)> deliver) {
  auto invalid = [&](const json& id, std::string message) {
    deliver(error_response(id, rpc(Code::invalid_request, std::move(message))));
  };
  if (!request.is_object())
    return invalid(nullptr,
                   "a request must be a JSON object like {\"jsonrpc\":\"2.0\",\"id\":1,"
                   "\"method\":\"status\"}, got " +
                       describe(request));
  json id = nullptr;
  bool notification = true;
  if (auto it = request.find("id"); it != request.end()) {
    if (!it->is_string() && !it->is_number() && !it->is_null())
      return invalid(nullptr, "\"id\" must be a number or a string, got " + describe(*it));
    id = *it;
    notification = false;
  }
  auto version = request.find("jsonrpc");
  if (version == request.end() || *version != "2.0")
    return invalid(id, "missing \"jsonrpc\": \"2.0\" (this is a JSON-RPC 2.0 server)");
  auto method_it = request.find("method");
  if (method_it == request.end() || !method_it->is_string())
    return invalid(id, "missing \"method\" (a string such as \"status\")");
  std::string method = method_it->get<std::string>();

  json params = json::object();
  if (auto p = request.find("params"); p != request.end() && !p->is_null()) {
    if (!p->is_object()) {
      if (notification) return deliver(nullptr);
      return deliver(error_response(id, rpc(Code::invalid_params,
                                            "parameters are by name: send \"params\" as an object "
                                            "(got " +
                                                describe(*p) + ")")));
    }
    params = *p;
  }

  auto found = methods.find(method);
  if (found == methods.end()) {
    if (notification) return deliver(nullptr);
    std::vector<std::string> names;
    for (const auto& [name, m] : methods)
      names.push_back(name);
    return deliver(error_response(
        id, rpc(Code::method_not_found,
                fmt::format("no method '{}'; methods: {}", method, fmt::join(names, ", ")))));
  }

  const MethodSpec& spec = found->second;
  auto state = std::make_shared<Reply::State>();
  state->executor = executor;
  state->server = weak_from_this();
  state->id = id;
  state->notification = notification;
  state->method = method;
  state->deliver = std::move(deliver);
  Reply reply(state);
  if (auto checked = check_params(spec, params); !checked) return reply.fail(checked.error());
  if (spec.access == Access::motion && connection->policy().read_only)
    return reply.fail(
        rpc(Code::rig_error,
            fmt::format("'{}' moves the rig, and {} is read-only ({}): command the "
                        "rig with rigctl on the rig's computer",
                        method, connection->info().describe(), connection->policy().why_read_only),
            {{"errc", "rejected"}}));
  if (spec.access == Access::answer && connection->policy().read_only &&
      !connection->policy().may_answer)
    return reply.fail(
        rpc(Code::rig_error,
            fmt::format("'{}' answers the procedure's prompt, and {} may not ({}): answer with "
                        "rigctl confirm on the rig's computer",
                        method, connection->info().describe(),
                        connection->policy().why_no_answer.empty()
                            ? connection->policy().why_read_only
                            : connection->policy().why_no_answer),
            {{"errc", "rejected"}}));
  if (spec.gate)
    if (auto open = spec.gate(); !open) return reply.fail(open.error());
  if (spec.access == Access::motion)
    if (auto claimed = server->ownership().claim(connection->info()); !claimed)
      return reply.fail(claimed.error());
  Handler handler = spec.handler;  // a copy: the handler may re-register methods
  try {
    handler(params, connection->info(), reply);
  } catch (const std::exception& e) {
    spdlog::error("api: '{}' threw: {}", method, e.what());
    reply.fail(rpc(Code::internal_error,
                   fmt::format("'{}' failed inside the daemon: {} (a bug: please report it)",
                               method, e.what())));
  }
}

// ---------------------------------------------------------------------------------------------

Server::Server(asio::any_io_executor executor, ServerOptions options)
    : options_(std::move(options)), impl_(std::make_shared<Impl>(executor, *this)) {
  add_method({.name = "hello",
              .summary = "names this connection (shown in status and ownership messages)",
              .params = {Param::string("name", 64).required().doc("e.g. rigctl, a script's name")},
              .handler = sync([this](const json& p, const ClientInfo& c) -> Result<json> {
                const std::string name = p["name"].get<std::string>();
                auto it = impl_->connections.find(c.id);
                if (it != impl_->connections.end()) it->second->info().name = name;
                ownership_.rename(c.id, name);
                return json{{"client", c.id}};
              })});
  add_method({.name = "release",
              .summary = "gives motion ownership up",
              .handler = sync([this](const json&, const ClientInfo& c) -> Result<json> {
                if (ownership_.release(c.id)) spdlog::info("api: {} released motion", c.describe());
                return json::object();
              })});
  add_method(
      {.name = "subscribe",
       .summary = "starts notifications of the named streams on this connection, at most "
                  "max_rate_hz each when given",
       .params = {Param::strings("streams", {}, 16)
                      .required()
                      .doc("stream names: see the streams of docs/api.md"),
                  Param::number("max_rate_hz", {.min = 0.01, .max = 10000})
                      .doc("at most this many notifications a second of each of these streams "
                           "(the rest are skipped, not queued)")},
       .handler = sync([this](const json& p, const ClientInfo& c) -> Result<json> {
         std::vector<std::string> known(impl_->streams.begin(), impl_->streams.end());
         const json& streams = p["streams"];
         if (streams.empty())
           return bad_params(
               fmt::format("parameter 'streams' must name at least one "
                           "stream; streams: {}",
                           fmt::join(known, ", ")));
         std::vector<std::string> wanted;
         for (const auto& s : streams) {
           const auto& name = s.get_ref<const json::string_t&>();
           if (!impl_->streams.contains(name))
             return bad_params(fmt::format("unknown stream {}; streams: {}",
                                           json_input::quoted(name), fmt::join(known, ", ")));
           wanted.push_back(name);
         }
         auto connection = impl_->connections.find(c.id);
         if (connection == impl_->connections.end())
           return Error(Errc::disconnected, "client is gone");
         Subscription sub;
         if (auto rate = p.find("max_rate_hz"); rate != p.end())
           sub.min_interval = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
               std::chrono::duration<double>(1.0 / rate->get<double>()));
         auto& mine = connection->second->streams();
         std::size_t after = mine.size();
         for (const auto& name : wanted)
           if (!mine.contains(name)) ++after;
         if (after > options_.max_subscriptions)
           return bad_params(
               fmt::format("too many subscriptions ({} asked, the limit is {} "
                           "per client)",
                           after, options_.max_subscriptions));
         for (const auto& name : wanted)
           mine[name] = sub;
         json list = json::array();
         for (const auto& [name, s] : mine)
           list.push_back(name);
         return json{{"subscribed", list}};
       })});
  add_method({.name = "unsubscribe",
              .summary = "stops notifications of the named streams (all without streams)",
              .params = {Param::strings("streams", {}, 16)},
              .handler = sync([this](const json& p, const ClientInfo& c) -> Result<json> {
                auto connection = impl_->connections.find(c.id);
                if (connection == impl_->connections.end())
                  return Error(Errc::disconnected, "client is gone");
                auto& mine = connection->second->streams();
                if (!p.contains("streams") || p["streams"].is_null()) {
                  mine.clear();
                } else {
                  for (const auto& s : p["streams"])
                    if (auto it = mine.find(s.get_ref<const json::string_t&>()); it != mine.end())
                      mine.erase(it);
                }
                return json::object();
              })});
  add_method({.name = "api.methods",
              .summary = "every method with its access rule and the schema of its params",
              .handler = sync([this](const json&, const ClientInfo&) -> Result<json> {
                json list = json::array();
                for (const auto& m : methods())
                  list.push_back(to_json(m));
                return json{{"methods", list}};
              })});
}

Server::~Server() {
  stop();
  impl_->server = nullptr;
}

Handler sync(SyncHandler handler) {
  return [handler = std::move(handler)](const json& p, const ClientInfo& c, Reply r) {
    r.finish(handler(p, c));
  };
}

void Server::add_method(MethodSpec spec) {
  std::string name = spec.name;
  impl_->methods[std::move(name)] = std::move(spec);
}

std::vector<MethodSpec> Server::methods() const {
  std::vector<MethodSpec> out;
  for (const auto& [name, spec] : impl_->methods)
    out.push_back(spec);
  return out;
}

void Server::add_stream(std::string name) {
  impl_->streams.insert(std::move(name));
}

std::size_t Server::publish(std::string_view stream_name, const json& params) {
  if (!wants(stream_name)) return 0;
  return publish_text(stream_name, params.dump(-1, ' ', false, json::error_handler_t::replace));
}

std::size_t Server::publish_text(std::string_view stream_name, std::string_view params_text) {
  std::shared_ptr<std::string> text;
  std::size_t count = 0;
  const auto now = std::chrono::steady_clock::now();
  for (auto& [id, c] : impl_->connections) {
    if (!c->due(stream_name, now)) continue;
    // Built once for every subscriber, shared by their queues, in the last line's buffer when
    // no queue holds that any more (no allocation per sample). The stream's name is one of
    // ours (add_stream), mostly plain characters, written as they are.
    if (!text) {
      auto& spare = impl_->spare_line;
      if (spare && spare.use_count() == 1)
        spare->clear();
      else
        spare = std::make_shared<std::string>();
      std::string& line = *spare;
      line.reserve(params_text.size() + stream_name.size() + 48);
      line += R"({"jsonrpc":"2.0","method":)";
      if (plain(stream_name)) {
        line += '"';
        line += stream_name;
        line += '"';
      } else {
        line += json(stream_name).dump(-1, ' ', false, json::error_handler_t::replace);
      }
      line += R"(,"params":)";
      line += params_text;
      line += "}\n";
      text = spare;
    }
    c->send(text, true);
    ++count;
  }
  return count;
}

bool Server::has_subscribers(std::string_view stream_name) const {
  for (const auto& [id, c] : impl_->connections)
    if (c->streams().contains(stream_name)) return true;
  return false;
}

bool Server::wants(std::string_view stream_name) const {
  const auto now = std::chrono::steady_clock::now();
  for (const auto& [id, c] : impl_->connections)
    if (c->would_be_due(stream_name, now)) return true;
  return false;
}

void Server::adopt(std::unique_ptr<Transport> transport, ClientInfo info, ConnectionPolicy policy) {
  if (!impl_->running) {
    transport->close();
    return;
  }
  info.id = impl_->next_id++;
  info.connected = std::chrono::system_clock::now();
  impl_->admit(std::move(transport), std::move(info), std::move(policy), {});
}

void Server::on_disconnect(std::function<void(const ClientInfo&)> callback) {
  impl_->disconnect_callbacks.push_back(std::move(callback));
}

std::vector<ClientStats> Server::clients() const {
  std::vector<ClientStats> out;
  for (const auto& [id, c] : impl_->connections) {
    ClientStats stats{c->info(), c->queued_messages(), c->queued_bytes(), c->dropped(), {}};
    for (const auto& [name, sub] : c->streams())
      stats.streams.push_back(name);
    out.push_back(std::move(stats));
  }
  return out;
}

}  // namespace rig::api
