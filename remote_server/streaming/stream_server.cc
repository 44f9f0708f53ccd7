#include "remote_server/streaming/stream_server.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <future>

#include "core/clock.h"
#include "core/log.h"
#include "net/address.h"
#include "net/secrets.h"
#include "remote_server/streaming/admission.h"
#include "remote_server/streaming/connection.h"
#include "remote_server/streaming/session.h"

namespace fr {
namespace asio = boost::asio;

namespace {

constexpr std::size_t kMaxClosedSamples = 1'000'000;

}  // namespace

Status StreamServerOptions::Validate() const {
  FR_RETURN_IF_ERROR(encoder.Validate());
  FR_RETURN_IF_ERROR(rate_control.Validate());
  FR_RETURN_IF_ERROR(delta_map.Validate());
  FR_RETURN_IF_ERROR(foveation::ParseCondition(default_condition).status());
  if (max_clients < 1) return InvalidArgumentError("max_clients must be >= 1");
  if (!(hello_timeout_s > 0) || !(write_timeout_s > 0) || !(idle_timeout_s > 0)) {
    return InvalidArgumentError("timeouts must be > 0 s");
  }
  if (pipeline_threads < 1 || pipeline_threads > 64) {
    return InvalidArgumentError("pipeline_threads must be in 1..64, got " +
                                std::to_string(pipeline_threads));
  }
  if (max_parallel_streams < 1) return InvalidArgumentError("max_parallel_streams must be >= 1");
  if (max_pending_handshakes < 1 || max_pending_per_prefix < 1 || max_connections_per_host < 1 ||
      max_sessions_per_host < 1 || max_sessions_per_token < 1 || max_accepts_per_prefix_per_s < 1 ||
      max_auth_failures_per_prefix < 1) {
    return InvalidArgumentError("connection limits must be >= 1");
  }
  if (!(auth_failure_window_s > 0) || !(max_session_s >= 0) || !(min_read_bytes_per_s >= 0) ||
      !(read_rate_window_s > 0)) {
    return InvalidArgumentError(
        "auth_failure_window_s and read_rate_window_s must be > 0, max_session_s and "
        "min_read_bytes_per_s >= 0");
  }
  if (auto checked = net::AuthTokenTable::FromEntries(auth_tokens.entries()); !checked.ok()) {
    return checked.status();
  }
  if (max_pending_bytes < 1024 || max_incoming_bytes < max_pending_bytes) {
    return InvalidArgumentError("max_pending_bytes must be >= 1024 and at most max_incoming_bytes");
  }
  if (!(default_target_latency_ms >= 10.0 && default_target_latency_ms <= 10000.0)) {
    return InvalidArgumentError("default_target_latency_ms must be in [10, 10000]");
  }
  if (!net::IsLoopbackAddress(bind_address) && !insecure && (!tls || auth_tokens.empty())) {
    return InvalidArgumentError(
        "refusing to serve " + bind_address +
        " without TLS (--tls-cert, --tls-key) and an auth "
        "token (--auth-token-file or $" +
        std::string(net::kAuthTokenEnv) +
        "): anyone on that network could watch the stream and end sessions; pass --insecure "
        "to do it anyway");
  }
  return Status::Ok();
}

StreamServer::StreamServer(SceneProducer* producer, const StreamServerOptions& options)
    : producer_(producer),
      block_cache_(std::make_shared<BlockEncodeCache>(options.delta_map.cache_bytes)),
      options_(options),
      acceptor_(io_),
      accept_backoff_timer_(io_),
      ledger_([&options] {
        LedgerLimits l;
        l.max_pending = options.max_pending_handshakes;
        l.max_pending_per_prefix = options.max_pending_per_prefix;
        l.max_accepts_per_prefix_per_s = options.max_accepts_per_prefix_per_s;
        l.max_connections_per_host = options.max_connections_per_host;
        l.max_sessions_per_host = options.max_sessions_per_host;
        l.max_sessions_per_identity = options.max_sessions_per_token;
        l.max_auth_failures_per_prefix = options.max_auth_failures_per_prefix;
        l.auth_failure_window_s = options.auth_failure_window_s;
        return l;
      }()) {}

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
  reaper_ = std::thread([this] { ReaperLoop(); });
  io_thread_ = std::thread([this] { io_.run(); });
  return Status::Ok();
}

void StreamServer::Stop() {
  if (!started_) return;
  started_ = false;
  asio::post(io_, [this] {
    boost::system::error_code ec;
    acceptor_.close(ec);
    accept_backoff_timer_.cancel();
    std::map<std::uint64_t, std::shared_ptr<Session>> copy;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      copy = sessions_;
    }
    for (auto& [id, s] : copy) s->Close(proto::ByeCode::kServerShutdown, "server shutting down");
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
  left.clear();  // their pipeline threads go to the reaper
  {
    std::lock_guard<std::mutex> lock(reaper_mutex_);
    reaper_stop_ = true;
  }
  reaper_cv_.notify_all();
  if (reaper_.joinable()) reaper_.join();
}

void StreamServer::Reap(std::thread thread) {
  {
    std::lock_guard<std::mutex> lock(reaper_mutex_);
    to_reap_.push_back(std::move(thread));
  }
  reaper_cv_.notify_all();
}

void StreamServer::ReaperLoop() {
  std::unique_lock<std::mutex> lock(reaper_mutex_);
  while (true) {
    reaper_cv_.wait(lock, [this] { return reaper_stop_ || !to_reap_.empty(); });
    std::vector<std::thread> batch;
    batch.swap(to_reap_);
    const bool stop = reaper_stop_;
    lock.unlock();
    for (auto& t : batch) {
      if (t.joinable()) t.join();
    }
    lock.lock();
    if (stop && to_reap_.empty()) return;
  }
}

ConnectionLimits StreamServer::PendingLimits(bool under_pressure) const {
  ConnectionLimits l;
  l.max_incoming_bytes = options_.max_pending_bytes;
  // Under pressure a handshake has a quarter of the time (at least half a second: a TLS
  // handshake over a long path takes a few round trips).
  l.first_message_timeout_s = under_pressure ? std::min(options_.hello_timeout_s,
                                                        std::max(0.5, options_.hello_timeout_s / 4))
                                             : options_.hello_timeout_s;
  l.idle_timeout_s = options_.idle_timeout_s;
  l.write_stall_timeout_s = options_.write_timeout_s;
  l.min_read_bytes_per_s = options_.min_read_bytes_per_s;
  l.read_rate_window_s = options_.read_rate_window_s;
  l.close_linger_s = std::min(1.0, options_.write_timeout_s);
  return l;
}

void StreamServer::Accept() {
  acceptor_.async_accept([this](boost::system::error_code ec, asio::ip::tcp::socket socket) {
    if (!acceptor_.is_open()) return;
    if (ec) {
      // Out of descriptors or memory: accepting again at once would spin on the same error.
      const bool exhausted = ec == asio::error::no_descriptors || ec.value() == ENFILE ||
                             ec == asio::error::no_buffer_space || ec == asio::error::no_memory;
      if (exhausted) {
        ++backoffs_;
        accept_backoff_s_ = std::clamp(accept_backoff_s_ * 2.0, 0.05, 1.0);
        log::Warn("remote_server: accept: {}; pausing {:.0f} ms", ec.message(),
                  accept_backoff_s_ * 1000);
        accept_backoff_timer_.expires_after(
            std::chrono::microseconds(static_cast<std::int64_t>(accept_backoff_s_ * 1e6)));
        accept_backoff_timer_.async_wait([this](boost::system::error_code e) {
          if (!e) Accept();
        });
        return;
      }
    } else {
      accept_backoff_s_ = 0.0;
      OnAccepted(std::move(socket));
    }
    Accept();
  });
}

void StreamServer::OnAccepted(asio::ip::tcp::socket socket) {
  boost::system::error_code ec;
  const auto remote = socket.remote_endpoint(ec);
  if (ec) return;  // already gone
  const std::string address = remote.address().to_string();
  const ConnectionLedger::AcceptDecision decision = ledger_.OnAccept(address, SteadyNowMicros());
  if (!decision.accept) {
    // Closed at once, before anything is read or allocated for it.
    ++refused_;
    security_log_.Warn("remote_server: refused a connection from {}: {}", address, decision.reason);
    socket.close(ec);
    return;
  }
  if (decision.evict) {
    auto it = pending_connections_.find(*decision.evict);
    if (it != pending_connections_.end()) {
      ++evicted_;
      if (auto oldest = it->second.lock()) {
        oldest->Close(proto::ByeCode::kTimeout,
                      "evicted: the server's pending handshakes are full");
      }
    }
  }
  net::ByteStream stream = options_.tls ? net::ByteStream(std::move(socket), options_.tls)
                                        : net::ByteStream(std::move(socket));
  auto connection =
      std::make_shared<Connection>(std::move(stream), PendingLimits(decision.under_pressure));
  if (options_.notsent_lowat_bytes > 0)
    (void)connection->SetNotSentLowat(options_.notsent_lowat_bytes);
  if (!options_.tcp_congestion.empty()) {
    if (const Status s = connection->SetCongestionControl(options_.tcp_congestion); !s.ok()) {
      log::Warn("remote_server: {}", s.message());
    }
  }
  const std::uint64_t ticket = decision.ticket;
  pending_connections_[ticket] = connection;
  auto done_pending = [this, ticket] {
    if (pending_connections_.erase(ticket) > 0) ledger_.PendingDone(ticket);
  };
  connection->AddCloseObserver([this, address, done_pending] {
    done_pending();
    ledger_.ConnectionClosed(address);
  });
  std::weak_ptr<Connection> weak = connection;
  // The first message decides what the connection is; a session then takes it over.
  connection->Start(
      [this, weak, done_pending](proto::Message m) {
        done_pending();
        if (auto c = weak.lock()) OnFirstMessage(c, std::move(m));
      },
      [](const std::string&) {});
}

void StreamServer::OnFirstMessage(std::shared_ptr<Connection> connection, proto::Message message) {
  const std::string& address = connection->peer_address();
  const std::int64_t now = SteadyNowMicros();
  if (std::holds_alternative<proto::Hello>(message) && !options_.auth_tokens.empty()) {
    if (const std::optional<double> wait = ledger_.AuthThrottled(address, now)) {
      ++sessions_refused_;
      char text[160];
      std::snprintf(text, sizeof(text),
                    "too many failed authentications from this network: try again in %.0f s",
                    std::ceil(*wait));
      return connection->Close(proto::ByeCode::kRefused, text);
    }
  }
  AdmissionContext context;
  context.options = &options_;
  context.active_sessions = active_sessions();
  context.has_objects = producer_->has_objects();
  Admission admission = Admit(context, message);
  if (auto* refusal = std::get_if<Refusal>(&admission)) {
    if (refusal->authentication_failed) {
      ++auth_failures_;
      ledger_.AuthFailed(address, now);
      security_log_.Warn("remote_server: failed authentication from {}", connection->peer());
    }
    return connection->Close(refusal->code, refusal->reason);
  }
  if (auto* plan = std::get_if<NewSession>(&admission)) {
    if (const std::optional<std::string> why = ledger_.RefuseSession(address, plan->identity)) {
      ++sessions_refused_;
      security_log_.Warn("remote_server: refused a session from {}: {}", connection->peer(), *why);
      return connection->Close(proto::ByeCode::kRefused, "refused: " + *why);
    }
  }
  if (auto* join = std::get_if<JoinRequest>(&admission)) {
    auto session = FindSession(join->join.session_id);
    if (!session) {
      ++joins_refused_;
      security_log_.Warn("remote_server: refused a join from {}: no session {}", connection->peer(),
                         join->join.session_id);
      return connection->Close(proto::ByeCode::kRefused, kJoinRefusedReason);
    }
    return session->AttachStream(join->join, connection);
  }
  NewSession plan = std::move(std::get<NewSession>(admission));
  auto secret = net::RandomBytes(proto::kJoinSecretBytes);
  if (!secret.ok())
    return connection->Close(proto::ByeCode::kInternalError, secret.status().message());
  proto::JoinSecret join_secret;
  std::copy(secret->begin(), secret->end(), join_secret.begin());
  const auto& hello = std::get<proto::Hello>(message);
  const std::uint64_t id = NewSessionId();
  if (id == 0) return connection->Close(proto::ByeCode::kInternalError, "no random session id");
  const std::uint8_t streams = plan.data_streams;
  const std::string condition = plan.condition.name;
  const std::string identity = plan.identity;
  auto session =
      std::make_shared<Session>(this, id, connection, hello, std::move(plan), join_secret);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    sessions_[id] = session;
    ++closed_totals_.sessions_opened;
  }
  ledger_.SessionOpened(address, identity);
  session_peers_[id] = SessionPeer{address, identity};
  log::Info("remote_server: session {} from {}{}{} ({}, {}, {}{}, {} data streams)", id,
            connection->peer(), identity.empty() ? "" : " as ", identity,
            net::SanitizeForLog(hello.client_name), condition,
            proto::StreamModeToString(hello.stream_mode), connection->is_tls() ? ", TLS" : "",
            streams);
  session->Start();
}

void StreamServer::OnSessionClosed(std::uint64_t id, const StreamServerStats& final_stats,
                                   std::vector<double> send_queue_ms) {
  if (auto it = session_peers_.find(id); it != session_peers_.end()) {
    ledger_.SessionClosed(it->second.address, it->second.identity);
    session_peers_.erase(it);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (sessions_.erase(id) == 0) return;
  ++closed_totals_.sessions_closed;
  closed_totals_.frames_sent += final_stats.frames_sent;
  closed_totals_.frames_dropped += final_stats.frames_dropped;
  closed_totals_.gaze_received += final_stats.gaze_received;
  closed_totals_.gaze_dropped += final_stats.gaze_dropped;
  closed_totals_.tx_bytes += final_stats.tx_bytes;
  closed_totals_.rx_bytes += final_stats.rx_bytes;
  const std::size_t room = kMaxClosedSamples - std::min(kMaxClosedSamples, send_queue_ms_.size());
  send_queue_ms_.insert(send_queue_ms_.end(), send_queue_ms.begin(),
                        send_queue_ms.begin() + std::min(room, send_queue_ms.size()));
}

std::uint64_t StreamServer::NewSessionId() {
  // Random, not sequential: an id says nothing about other sessions (their number, their age).
  for (int attempt = 0; attempt < 8; ++attempt) {
    auto bytes = net::RandomBytes(sizeof(std::uint64_t));
    if (!bytes.ok()) return 0;
    std::uint64_t id = 0;
    std::memcpy(&id, bytes->data(), sizeof(id));
    if (id != 0 && !FindSession(id)) return id;
  }
  return 0;
}

std::shared_ptr<Session> StreamServer::FindSession(std::uint64_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = sessions_.find(id);
  return it == sessions_.end() ? nullptr : it->second;
}

void StreamServer::NoteFramesHeld(std::size_t frames) {
  std::size_t seen = max_frames_held_.load();
  while (frames > seen && !max_frames_held_.compare_exchange_weak(seen, frames)) {
  }
}

StreamServerStats StreamServer::stats() const {
  // Connection counters belong to the io thread: read them there when it runs.
  auto gather = [this] {
    std::lock_guard<std::mutex> lock(mutex_);
    StreamServerStats s = closed_totals_;
    std::vector<double> samples = send_queue_ms_;
    for (const auto& [id, session] : sessions_) {
      const StreamServerStats live = session->stats();
      s.frames_sent += live.frames_sent;
      s.frames_dropped += live.frames_dropped;
      s.gaze_received += live.gaze_received;
      s.gaze_dropped += live.gaze_dropped;
      s.tx_bytes += live.tx_bytes;
      s.rx_bytes += live.rx_bytes;
      const auto& more = session->send_queue_samples_ms();
      samples.insert(samples.end(), more.begin(), more.end());
    }
    s.send_queue_ms = Summarise(std::move(samples));
    s.connections_refused = refused_;
    s.accept_backoffs = backoffs_;
    s.joins_refused = joins_refused_;
    s.pending_handshakes = ledger_.pending();
    s.pending_evicted = evicted_;
    s.auth_failures = auth_failures_;
    s.sessions_refused = sessions_refused_;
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
