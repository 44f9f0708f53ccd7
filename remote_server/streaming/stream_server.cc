#include "remote_server/streaming/stream_server.h"

#include <cstdio>
#include <future>

#include "remote_server/streaming/connection.h"
#include "remote_server/streaming/session.h"

namespace fr {
namespace asio = boost::asio;

Status StreamServerOptions::Validate() const {
  FR_RETURN_IF_ERROR(encoder.Validate());
  FR_RETURN_IF_ERROR(foveation::ParseCondition(default_condition).status());
  if (max_clients < 1) return InvalidArgumentError("max_clients must be >= 1");
  if (!(hello_timeout_s > 0) || !(write_timeout_s > 0)) {
    return InvalidArgumentError("timeouts must be > 0 s");
  }
  if (pipeline_threads < 1 || pipeline_threads > 64) {
    return InvalidArgumentError("pipeline_threads must be in 1..64, got " +
                                std::to_string(pipeline_threads));
  }
  if (max_parallel_streams < 1) return InvalidArgumentError("max_parallel_streams must be >= 1");
  return Status::Ok();
}

StreamServer::StreamServer(SceneProducer* producer, const StreamServerOptions& options)
    : producer_(producer), options_(options), acceptor_(io_) {}

StreamServer::~StreamServer() { Stop(); }

Status StreamServer::Start() {
  FR_RETURN_IF_ERROR(options_.Validate());
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(options_.bind_address, ec);
  if (ec) return InvalidArgumentError("--bind: '" + options_.bind_address + "': " + ec.message());
  const asio::ip::tcp::endpoint endpoint(address, options_.port);
  acceptor_.open(endpoint.protocol(), ec);
  if (!ec) acceptor_.set_option(asio::ip::tcp::acceptor::reuse_address(true), ec);
  if (!ec) acceptor_.bind(endpoint, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    return UnavailableError("cannot listen on " + options_.bind_address + ":" +
                            std::to_string(options_.port) + ": " + ec.message());
  }
  port_ = acceptor_.local_endpoint().port();
  Accept();
  started_ = true;
  io_thread_ = std::thread([this] { io_.run(); });
  return Status::Ok();
}

void StreamServer::Stop() {
  if (!started_) return;
  started_ = false;
  asio::post(io_, [this] {
    boost::system::error_code ec;
    acceptor_.close(ec);
    std::map<std::uint64_t, std::shared_ptr<Session>> copy;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      copy = sessions_;
    }
    for (auto& [id, s] : copy) s->Close("server shutting down");
  });
  WaitForNoSessions(1.0);
  // Let the Byes flush briefly, then stop the io thread.
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  io_.stop();
  if (io_thread_.joinable()) io_thread_.join();
  std::map<std::uint64_t, std::shared_ptr<Session>> left;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    left.swap(sessions_);
  }
  left.clear();
}

void StreamServer::Accept() {
  acceptor_.async_accept([this](boost::system::error_code ec, asio::ip::tcp::socket socket) {
    if (!acceptor_.is_open()) return;
    if (!ec) {
      auto connection = std::make_shared<Connection>(std::move(socket), options_.max_incoming_bytes,
                                                     options_.write_timeout_s);
      auto timer = std::make_shared<asio::steady_timer>(io_);
      timer->expires_after(
          std::chrono::milliseconds(static_cast<int>(options_.hello_timeout_s * 1000)));
      std::weak_ptr<Connection> weak = connection;
      timer->async_wait([weak](boost::system::error_code e) {
        auto c = weak.lock();
        if (!e && c) c->Close("no Hello or StreamJoin in time");
      });
      // The first message decides what the connection is; the session then takes it over.
      connection->Start(
          [this, weak, timer](proto::Message m) {
            timer->cancel();
            if (auto c = weak.lock()) OnFirstMessage(c, std::move(m));
          },
          [timer](const std::string&) { timer->cancel(); });
    }
    Accept();
  });
}

void StreamServer::OnFirstMessage(std::shared_ptr<Connection> connection, proto::Message message) {
  const std::string& token = options_.auth_token;
  if (auto* join = std::get_if<proto::StreamJoin>(&message)) {
    if (!token.empty() && join->auth_token != token) {
      return connection->Close("StreamJoin: authentication failed");
    }
    auto session = FindSession(join->session_id);
    if (!session) {
      return connection->Close("StreamJoin: no session " + std::to_string(join->session_id));
    }
    return session->AttachStream(join->stream_index, connection);
  }
  auto* hello = std::get_if<proto::Hello>(&message);
  if (hello == nullptr) {
    return connection->Close(std::string("expected Hello or StreamJoin, got ") +
                             proto::MessageTypeToString(proto::TypeOf(message)));
  }
  if (hello->protocol_version != proto::kProtocolVersion) {
    return connection->Close("Hello: protocol version " + std::to_string(hello->protocol_version) +
                             " is not supported (server speaks " +
                             std::to_string(proto::kProtocolVersion) + ")");
  }
  if (!token.empty() && hello->auth_token != token) {
    return connection->Close("Hello: authentication failed");
  }
  if (active_sessions() >= static_cast<std::size_t>(options_.max_clients)) {
    return connection->Close("server full (" + std::to_string(options_.max_clients) + " clients)");
  }
  auto condition = foveation::ParseCondition(hello->condition.empty() ? options_.default_condition
                                                                      : hello->condition);
  if (!condition.ok()) return connection->Close("Hello: " + condition.status().message());
  if (!hello->object_filter.empty()) {
    auto f = proto::ParseObjectFilter(hello->object_filter);
    if (!f.ok()) return connection->Close("Hello: " + f.status().message());
  }
  if (condition->objects != foveation::ObjectSelection::kNone && !producer_->has_objects()) {
    return connection->Close("Hello: condition " + condition->name +
                             " needs the server's object layer (remote_server --objects)");
  }
  std::uint8_t streams = 0;
  if (hello->stream_mode == proto::StreamMode::kParallel) {
    const int regions = condition->kind == foveation::ConditionKind::kBanded
                            ? condition->banded_region_count()
                            : (condition->kind == foveation::ConditionKind::kContinuous ? 6 : 1);
    const int wanted = hello->parallel_streams > 0 ? hello->parallel_streams : regions;
    streams = static_cast<std::uint8_t>(std::clamp<int>(wanted, 1, options_.max_parallel_streams));
  }
  const std::uint64_t id = next_session_id_++;
  auto session = std::make_shared<Session>(this, id, connection, *hello,
                                           std::move(condition).value(), streams);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    sessions_[id] = session;
    ++closed_totals_.sessions_opened;
  }
  std::fprintf(stderr, "remote_server: session %llu from %s (%s, %s, %s, %d data streams)\n",
               static_cast<unsigned long long>(id), connection->peer().c_str(),
               hello->client_name.c_str(), hello->condition.c_str(),
               proto::StreamModeToString(hello->stream_mode), streams);
  session->Start();
}

void StreamServer::OnSessionClosed(std::uint64_t id, const StreamServerStats& final_stats) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (sessions_.erase(id) == 0) return;
  ++closed_totals_.sessions_closed;
  closed_totals_.frames_sent += final_stats.frames_sent;
  closed_totals_.frames_dropped += final_stats.frames_dropped;
  closed_totals_.tx_bytes += final_stats.tx_bytes;
  closed_totals_.rx_bytes += final_stats.rx_bytes;
}

std::shared_ptr<Session> StreamServer::FindSession(std::uint64_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = sessions_.find(id);
  return it == sessions_.end() ? nullptr : it->second;
}

StreamServerStats StreamServer::stats() const {
  // Connection counters belong to the io thread: read them there when it runs.
  auto gather = [this] {
    std::lock_guard<std::mutex> lock(mutex_);
    StreamServerStats s = closed_totals_;
    for (const auto& [id, session] : sessions_) {
      const StreamServerStats live = session->stats();
      s.frames_sent += live.frames_sent;
      s.frames_dropped += live.frames_dropped;
      s.tx_bytes += live.tx_bytes;
      s.rx_bytes += live.rx_bytes;
    }
    return s;
  };
  if (!started_ || io_.stopped()) return gather();
  std::promise<StreamServerStats> result;
  asio::post(const_cast<asio::io_context&>(io_), [&] { result.set_value(gather()); });
  return result.get_future().get();
}

std::size_t StreamServer::queued_bytes() const {
  auto gather = [this] {
    std::lock_guard<std::mutex> lock(mutex_);
    std::size_t n = 0;
    for (const auto& [id, session] : sessions_) n += session->queued_bytes();
    return n;
  };
  if (!started_ || io_.stopped()) return gather();
  std::promise<std::size_t> result;
  asio::post(const_cast<asio::io_context&>(io_), [&] { result.set_value(gather()); });
  return result.get_future().get();
}

std::size_t StreamServer::active_sessions() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return sessions_.size();
}

bool StreamServer::WaitForNoSessions(double timeout_s) const {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::microseconds(static_cast<std::int64_t>(timeout_s * 1e6));
  while (std::chrono::steady_clock::now() < deadline) {
    if (active_sessions() == 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return active_sessions() == 0;
}

}  // namespace fr
