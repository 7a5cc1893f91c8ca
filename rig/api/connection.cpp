#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>

#include "rig/api/server_internal.hpp"
#include "rig/base/json_input.hpp"

namespace rig::api {

namespace asio = boost::asio;

bool Connection::would_be_due(std::string_view stream,
                              std::chrono::steady_clock::time_point now) const {
  auto it = streams_.find(stream);
  if (it == streams_.end()) return false;
  const auto& sub = it->second;
  return sub.min_interval.count() <= 0 || now - sub.last_sent >= sub.min_interval;
}

bool Connection::due(std::string_view stream, std::chrono::steady_clock::time_point now) {
  auto it = streams_.find(stream);
  if (it == streams_.end()) return false;
  auto& sub = it->second;
  if (sub.min_interval.count() > 0) {
    if (now - sub.last_sent < sub.min_interval) return false;
    // Keep the cadence: the next one is due one interval after this one was due.
    sub.last_sent =
        now - sub.last_sent < 2 * sub.min_interval ? sub.last_sent + sub.min_interval : now;
  }
  return true;
}

void Connection::send(std::shared_ptr<const std::string> text, bool droppable) {
  if (!open_ || closing_) return;
  if (droppable) {
    while (!queue_.empty() && (queue_.size() >= options_.queue_messages ||
                               queued_bytes_ + text->size() > options_.queue_bytes)) {
      auto victim = std::find_if(queue_.begin() + static_cast<std::ptrdiff_t>(in_flight_),
                                 queue_.end(), [](const Outgoing& o) { return o.droppable; });
      if (victim == queue_.end()) {
        note_drop();
        return;
      }
      queued_bytes_ -= victim->text->size();
      queue_.erase(victim);
      note_drop();
    }
  }
  queued_bytes_ += text->size();
  queue_.push_back({std::move(text), droppable});
  write();
}

void Connection::send_json(const json& message, bool droppable) {
  auto text = message.dump(-1, ' ', false, json::error_handler_t::replace);
  text.push_back('\n');
  send(std::make_shared<const std::string>(std::move(text)), droppable);
}

void Connection::close_after_flush() {
  if (!open_) return;
  closing_ = true;
  if (in_flight_ == 0) shutdown();
}

void Connection::shutdown() {
  if (!open_) return;
  open_ = false;
  transport_->close();
  if (auto s = server_.lock()) s->closed(info_.id);
}

void Connection::note_drop() {
  if (dropped_ == 0 || dropped_ % 1000 == 0)
    spdlog::warn("api: {} reads too slowly; dropping notifications ({} so far)", info_.describe(),
                 dropped_ + 1);
  ++dropped_;
  drop_notice_due_ = true;
}

void Connection::read() {
  if (!open_ || closing_ || reading_) return;
  if (queued_bytes_ > options_.queue_bytes) {
    read_paused_ = true;  // the client does not read its answers: stop taking requests
    return;
  }
  reading_ = true;
  transport_->async_read(
      [self = shared_from_this()](boost::system::error_code ec, std::string_view data) {
        self->reading_ = false;
        if (!self->open_) return;
        if (ec) {
          if (ec != asio::error::operation_aborted && ec != asio::error::eof)
            spdlog::debug("api: {} read: {}", self->info_.describe(), ec.message());
          self->closing_ = true;
          if (self->in_flight_ == 0) self->shutdown();
          return;
        }
        if (self->transport_->framed()) {
          if (data.size() > self->options_.max_request_bytes) return self->too_large();
          if (data.find_first_not_of(" \t\r\n") != std::string_view::npos) self->handle_line(data);
        } else {
          self->input_.append(data);
          self->take_lines();
        }
        self->read();
      });
}

void Connection::take_lines() {
  std::size_t start = 0;
  while (open_ && !closing_) {
    auto nl = input_.find('\n', start);
    if (nl == std::string::npos) break;
    if (nl - start > options_.max_request_bytes) return too_large();
    std::string_view line(input_.data() + start, nl - start);
    start = nl + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.find_first_not_of(" \t") == std::string_view::npos) continue;
    handle_line(line);
  }
  input_.erase(0, start);
  if (input_.size() > options_.max_request_bytes) too_large();
}

void Connection::too_large() {
  input_.clear();
  send_json(error_response(nullptr, rpc(Code::invalid_request,
                                        fmt::format("request line longer than {} bytes: the "
                                                    "connection is closed; send one JSON "
                                                    "object per line, each under the limit",
                                                    options_.max_request_bytes))),
            false);
  spdlog::warn("api: {} sent a request over {} bytes; closing it", info_.describe(),
               options_.max_request_bytes);
  close_after_flush();
}

void Connection::handle_line(std::string_view line) {
  auto server = server_.lock();
  if (!server) return;
  auto parsed = json_input::parse(line, "request");
  if (!parsed) {
    // "request: not JSON at byte 84: number 1e999 is beyond the range of a double"
    send_json(
        error_response(nullptr, rpc(Code::parse_error, "parse error: " + parsed.error().message() +
                                                           "; send one JSON-RPC object per line")),
        false);
    return;
  }
  json request = std::move(*parsed);
  auto self = shared_from_this();
  if (request.is_array()) {
    if (request.empty()) {
      send_json(error_response(
                    nullptr, rpc(Code::invalid_request, "empty batch: send at least one request")),
                false);
      return;
    }
    struct Batch {
      std::vector<json> answers;
      std::size_t pending = 0;
    };
    auto batch = std::make_shared<Batch>();
    batch->pending = request.size();
    std::weak_ptr<Connection> weak = self;
    auto member_done = [batch, weak](json answer) {
      if (!answer.is_null()) batch->answers.push_back(std::move(answer));
      if (--batch->pending != 0) return;
      if (batch->answers.empty()) return;
      if (auto s = weak.lock()) s->send_json(json(std::move(batch->answers)), false);
    };
    for (const auto& member : request)
      server->dispatch(self, member, member_done);
    return;
  }
  std::weak_ptr<Connection> weak = self;
  server->dispatch(self, request, [weak](json answer) {
    if (answer.is_null()) return;
    if (auto s = weak.lock()) s->send_json(answer, false);
  });
}

void Connection::write() {
  if (in_flight_ != 0 || queue_.empty() || !open_) return;
  std::size_t bytes = 0;
  buffers_.clear();
  for (const auto& o : queue_) {
    if (in_flight_ == kWriteBatchMessages ||
        (in_flight_ > 0 && bytes + o.text->size() > kWriteBatchBytes))
      break;
    buffers_.emplace_back(o.text->data(), o.text->size());
    bytes += o.text->size();
    ++in_flight_;
  }
  // A client that keeps up takes the write at once: one system call, and no completion for
  // the loop to come back for. What the carrier does not take goes the asynchronous way.
  std::size_t taken = transport_->write_now(buffers_);
  if (taken == bytes) return written();
  std::size_t skip = 0;
  while (taken > 0 && taken >= buffers_[skip].size()) {
    taken -= buffers_[skip].size();
    queued_bytes_ -= queue_.front().text->size();
    queue_.pop_front();
    --in_flight_;
    ++skip;
  }
  buffers_.erase(buffers_.begin(), buffers_.begin() + static_cast<std::ptrdiff_t>(skip));
  buffers_.front() += taken;
  transport_->async_write(buffers_, [self = shared_from_this()](boost::system::error_code ec) {
    if (!self->open_) return;
    if (ec) {
      self->in_flight_ = 0;
      self->shutdown();
      return;
    }
    self->written();
  });
}

void Connection::written() {
  for (; in_flight_ > 0; --in_flight_) {
    queued_bytes_ -= queue_.front().text->size();
    queue_.pop_front();
  }
  if (queue_.empty() && drop_notice_due_ && !closing_) {
    drop_notice_due_ = false;
    send_json({{"jsonrpc", "2.0"}, {"method", "dropped"}, {"params", {{"dropped", dropped_}}}},
              true);
  }
  if (queue_.empty() && closing_) return shutdown();
  write();
  if (read_paused_ && queued_bytes_ <= options_.queue_bytes) {
    read_paused_ = false;
    read();
  }
}

}  // namespace rig::api
