// StreamServer: the Asio TCP server that streams foveated frames to every connected client.
//
// Per client (a Session): its own gaze and condition, a pipeline thread that foveates and
// encodes each new scene for that client, and one or more connections (single mode: all region
// chunks on the control connection; parallel mode: region r on data stream 1 + r % N). At most
// one frame is being written and one waits per client: a newer frame replaces the waiting one
// and the replaced frame counts as dropped, so a slow client never makes frames queue.
// A client that misbehaves (malformed or unexpected message, bad condition, failed auth, write
// timeout) is sent a Bye with the reason and dropped; the server goes on.
//
// Threads: one io thread runs every socket; each session adds a pipeline thread. Public methods
// are thread-safe.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <boost/asio.hpp>

#include "remote_server/streaming/frame_encoder.h"
#include "remote_server/streaming/scene_producer.h"

namespace fr {

struct StreamServerOptions {
  std::string bind_address = "127.0.0.1";
  std::uint16_t port = 0;  // 0 = any free port (see StreamServer::port())
  FrameEncoderOptions encoder;
  std::string default_condition = "F2";  // when Hello names none
  std::string auth_token;                // required in Hello/StreamJoin when not empty
  int max_clients = 16;
  double hello_timeout_s = 5.0;   // first message and parallel-stream joins must arrive by then
  double write_timeout_s = 10.0;  // a write blocked this long drops the client
  std::uint32_t max_incoming_bytes = 1u << 16;  // client messages are small
  int pipeline_threads = 2;                     // per client: foveation and encoding workers
  std::uint8_t max_parallel_streams = 16;
  Status Validate() const;
};

struct StreamServerStats {
  std::uint64_t sessions_opened = 0;
  std::uint64_t sessions_closed = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_dropped = 0;  // replaced before they were sent
  std::uint64_t tx_bytes = 0;
  std::uint64_t rx_bytes = 0;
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
  // Blocks until no session is open, or the timeout passes; true when none is open.
  bool WaitForNoSessions(double timeout_s) const;

  // Used by sessions (io thread).
  const StreamServerOptions& options() const { return options_; }
  SceneProducer* producer() const { return producer_; }
  boost::asio::io_context& io() { return io_; }
  void OnSessionClosed(std::uint64_t id, const StreamServerStats& final_stats);
  std::shared_ptr<Session> FindSession(std::uint64_t id);

 private:
  void Accept();
  void OnFirstMessage(std::shared_ptr<class Connection> connection, proto::Message message);

  SceneProducer* producer_;
  StreamServerOptions options_;
  boost::asio::io_context io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::thread io_thread_;
  std::uint16_t port_ = 0;
  std::atomic<std::uint64_t> next_session_id_{1};
  mutable std::mutex mutex_;
  std::map<std::uint64_t, std::shared_ptr<Session>> sessions_;
  StreamServerStats closed_totals_;
  bool started_ = false;
};

}  // namespace fr
