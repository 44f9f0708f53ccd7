// StreamServer: the Asio TCP (or TLS) server that streams foveated frames to every client.
//
// Per client (a Session): its own gaze and condition, a pipeline thread that foveates and
// encodes each new scene for that client, and one or more connections (single mode: all region
// chunks on the control connection; parallel mode: chunk r on data stream 1 + r % N, each
// joined with the session's secret from the Welcome). At most one frame is being written and
// one waits per client: a newer frame replaces the waiting one and the replaced frame counts as
// dropped. With TCP_NOTSENT_LOWAT the kernel holds only a few kilobytes beyond what is in
// flight, so frames wait where they can still be replaced (docs/streaming.md).
//
// Before a connection is authenticated it is bounded: `max_pending_handshakes` at once (and
// `max_pending_per_prefix` from one /24 or /64, the oldest evicted at the cap), a connection
// rate per prefix, `max_pending_bytes` per message, and its first message within
// `hello_timeout_s` of connecting (less under pressure); failed authentications are throttled per
// prefix; sessions are capped per host and in lifetime; every connection is closed after
// `idle_timeout_s` without a message (control connections), `write_timeout_s` without write
// progress or a read rate under `min_read_bytes_per_s`. A client that
// misbehaves is sent a Bye with a code and the reason and dropped; the server and the other
// clients go on. Binding a non-loopback address needs TLS and a token, or `insecure`.
//
// Threads: one io thread runs every socket; each session adds a pipeline thread, joined off the
// io thread when the session ends. Public methods are thread-safe.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio.hpp>
#include <boost/asio/ssl/context.hpp>

#include "core/log.h"
#include "core/statistics.h"
#include "net/auth_tokens.h"
#include "remote_server/streaming/connection.h"
#include "remote_server/streaming/connection_ledger.h"
#include "remote_server/streaming/delta_map.h"
#include "remote_server/streaming/frame_encoder.h"
#include "remote_server/streaming/rate_controller.h"
#include "remote_server/streaming/scene_producer.h"

namespace fr {

struct StreamServerOptions {
  std::string bind_address = "127.0.0.1";
  std::uint16_t port = 0;  // 0 = any free port (see StreamServer::port())
  FrameEncoderOptions encoder;
  std::string default_condition = "F2";  // when Hello names none
  // Tokens a Hello must carry one of, when not empty (net/auth_tokens.h: shared or per user).
  net::AuthTokenTable auth_tokens;
  // TLS for every connection when set (net/tls.h MakeServerTlsContext).
  std::shared_ptr<boost::asio::ssl::context> tls;
  // Allows a non-loopback bind without TLS and a token.
  bool insecure = false;
  int max_clients = 16;
  double hello_timeout_s = 5.0;   // first message (TLS handshake included) and parallel joins
  double idle_timeout_s = 30.0;   // no message from a client for this long closes it
  double write_timeout_s = 10.0;  // a write that makes no progress this long drops the client
  std::uint32_t max_incoming_bytes = 1u << 16;  // per message of an authenticated client
  std::uint32_t max_pending_bytes = 20u << 10;  // per message before authentication
  // Pre-authentication and per-peer limits (connection_ledger.h has the policy): a prefix is an
  // IPv4 /24 or IPv6 /64, a host an IPv4 address or IPv6 /64.
  int max_pending_handshakes = 128;
  int max_pending_per_prefix = 32;
  int max_accepts_per_prefix_per_s = 64;
  int max_connections_per_host = 64;  // pending and established
  int max_sessions_per_host = 8;
  int max_sessions_per_token = 4;        // per named identity (a shared token: max_clients only)
  int max_auth_failures_per_prefix = 5;  // within auth_failure_window_s, then Hellos refused
  double auth_failure_window_s = 30.0;
  // A session ends after this long whatever it does (0 = never); a connection whose peer reads
  // slower than `min_read_bytes_per_s` over `read_rate_window_s` while frames wait is dropped.
  double max_session_s = 12 * 3600.0;
  double min_read_bytes_per_s = 8192.0;
  double read_rate_window_s = 10.0;
  int pipeline_threads = 2;  // per client: foveation and encoding workers
  std::uint8_t max_parallel_streams = 16;
  // Latency-bounded sending: TCP_NOTSENT_LOWAT on every connection, bytes (0 = off).
  std::uint32_t notsent_lowat_bytes = 16u << 10;
  std::string tcp_congestion;  // TCP_CONGESTION for every connection ("" = system default)
  double default_target_latency_ms = 100.0;  // when a Hello asks for none
  RateControllerOptions rate_control;
  // Delta map streaming, when the producer's scenes carry blocks (map mode, --map-stream delta).
  DeltaMapOptions delta_map;
  // Tests only: called on a session's pipeline thread before it encodes each frame.
  std::function<void(std::uint64_t session_id)> before_encode_for_test;
  Status Validate() const;
};

struct StreamServerStats {
  std::uint64_t sessions_opened = 0;
  std::uint64_t sessions_closed = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_dropped = 0;  // replaced before they were sent
  std::uint64_t gaze_received = 0;
  std::uint64_t gaze_dropped = 0;  // over kMaxGazePerSecond (admission.h), not acted on
  std::uint64_t tx_bytes = 0;
  std::uint64_t rx_bytes = 0;
  std::uint64_t connections_refused = 0;  // over the pre-authentication limits
  std::uint64_t pending_evicted = 0;      // oldest pending closed for a new connection
  std::uint64_t auth_failures = 0;
  std::uint64_t sessions_refused = 0;  // per-host cap or authentication throttle
  std::uint64_t accept_backoffs = 0;   // accept paused (descriptors exhausted)
  std::uint64_t joins_refused = 0;
  // Encoded -> last byte taken by the kernel, per frame sent, ms (every session).
  Summary send_queue_ms;  // median, p95, n (core/statistics.h)
  std::size_t pending_handshakes = 0;
};

class Session;

class StreamServer {
 public:
  // `producer` (not owned) must outlive the server.
  StreamServer(SceneProducer* producer, const StreamServerOptions& options);
  ~StreamServer();

  // Binds, listens and starts the io thread.
  Status Start();
  void Stop();
  std::uint16_t port() const { return port_; }

  StreamServerStats stats() const;
  std::size_t active_sessions() const;
  // Bytes held in send queues of all sessions (bounded by the one-frame policy).
  std::size_t queued_bytes() const;
  // The most frames any session held at once (in flight + waiting) since the start.
  std::size_t max_frames_held() const { return max_frames_held_; }
  // Blocks until no session is open, or the timeout passes; true when none is open.
  bool WaitForNoSessions(double timeout_s) const;

  // Used by sessions (io thread).
  const StreamServerOptions& options() const { return options_; }
  SceneProducer* producer() const { return producer_; }
  // Delta map encodings, shared by every session.
  const std::shared_ptr<BlockEncodeCache>& block_cache() const { return block_cache_; }
  boost::asio::io_context& io() { return io_; }
  void OnSessionClosed(std::uint64_t id, const StreamServerStats& final_stats,
                       std::vector<double> send_queue_ms);
  std::shared_ptr<Session> FindSession(std::uint64_t id);
  // Joins `thread` on the reaper thread (never on the io thread).
  void Reap(std::thread thread);
  void NoteFramesHeld(std::size_t frames);
  void NoteJoinRefused() { ++joins_refused_; }
  // Lines a peer can cause at will (refused joins, failed authentication) go here.
  log::LimitedLog& security_log() { return security_log_; }

 private:
  void Accept();
  void OnAccepted(boost::asio::ip::tcp::socket socket);
  void OnFirstMessage(std::shared_ptr<Connection> connection, proto::Message message);
  void ReaperLoop();
  // A random nonzero id no open session has (0: no randomness).
  std::uint64_t NewSessionId();
  ConnectionLimits PendingLimits(bool under_pressure) const;

  SceneProducer* producer_;
  std::shared_ptr<BlockEncodeCache> block_cache_;
  StreamServerOptions options_;
  boost::asio::io_context io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::steady_timer accept_backoff_timer_;
  double accept_backoff_s_ = 0.0;
  std::thread io_thread_;
  std::uint16_t port_ = 0;
  log::LimitedLog security_log_{20};
  mutable std::mutex mutex_;
  std::map<std::uint64_t, std::shared_ptr<Session>> sessions_;
  StreamServerStats closed_totals_;
  std::vector<double> send_queue_ms_;  // closed sessions' samples (bounded)
  // io thread only: pre-authentication bookkeeping.
  ConnectionLedger ledger_;
  std::map<std::uint64_t, std::weak_ptr<Connection>> pending_connections_;  // by ledger ticket
  struct SessionPeer {
    std::string address, identity;  // as given to the ledger
  };
  std::map<std::uint64_t, SessionPeer> session_peers_;  // by session id
  std::atomic<std::uint64_t> refused_{0}, backoffs_{0}, joins_refused_{0}, evicted_{0},
      auth_failures_{0}, sessions_refused_{0};
  std::atomic<std::size_t> max_frames_held_{0};
  // Reaper: pipeline threads of ended sessions, joined here.
  std::mutex reaper_mutex_;
  std::condition_variable reaper_cv_;
  std::vector<std::thread> to_reap_;
  bool reaper_stop_ = false;
  std::thread reaper_;
  bool started_ = false;
};

}  // namespace fr
