// ClientSession: the user_client's network side. Connects (control connection, plus the data
// streams in parallel mode), says Hello, reads Welcome, then on its own io thread: reads region
// chunks into a FrameAssembler, sends Gaze at `gaze_rate_hz` from a GazeSource, and exchanges
// Ping/Pong to estimate the server clock offset (NTP-style, minimum-RTT sample).
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio.hpp>

#include "proto/messages.h"
#include "user_client/frame_assembler.h"
#include "user_client/gaze_source.h"

namespace fr {

struct ClientSessionOptions {
  std::string host = "127.0.0.1";
  std::uint16_t port = 7878;
  proto::Hello hello;
  double gaze_rate_hz = 120.0;  // >= 100 Hz, as the thesis' ROS bridge
  double ping_interval_s = 0.25;
  double connect_timeout_s = 5.0;
  std::uint32_t max_incoming_bytes = proto::kMaxPayloadBytes;
};

class ClientSession {
 public:
  // `assembler` (not owned) receives every chunk; it must outlive the session.
  ClientSession(const ClientSessionOptions& options, FrameAssembler* assembler);
  ~ClientSession();

  // Blocking: connect, Hello -> Welcome, join the data streams. Then starts the io thread.
  Status Connect();
  // Starts sending gaze from `gaze` (not owned, must outlive the session), t = 0 now.
  void StartGaze(const GazeSource* gaze);
  // Switches the condition at run time (thread-safe).
  void SetCondition(const std::string& condition);
  // Sends Bye and closes every connection (thread-safe, idempotent).
  void Close();

  const proto::Welcome& welcome() const { return welcome_; }
  bool closed() const { return closed_; }
  std::string close_reason() const;
  // server_clock ≈ client_clock + offset; valid once a Pong arrived.
  std::int64_t clock_offset_us() const { return clock_offset_us_; }
  double best_rtt_ms() const { return best_rtt_us_ / 1000.0; }
  std::uint64_t rx_bytes() const { return rx_bytes_; }
  std::uint64_t tx_bytes() const { return tx_bytes_; }
  std::uint64_t gaze_sent() const { return gaze_sent_; }

 private:
  struct Stream;
  void ReadHeader(std::shared_ptr<Stream> stream);
  void OnMessage(proto::Message message);
  void SendOnControl(const proto::Message& message);
  void GazeTick();
  void PingTick();
  void Fail(const std::string& reason);

  ClientSessionOptions options_;
  FrameAssembler* assembler_;
  boost::asio::io_context io_;
  std::vector<std::shared_ptr<Stream>> streams_;  // [0] control
  boost::asio::steady_timer gaze_timer_, ping_timer_;
  std::thread io_thread_;
  proto::Welcome welcome_;
  const GazeSource* gaze_ = nullptr;
  std::int64_t gaze_start_us_ = 0;
  std::uint32_t gaze_sequence_ = 0, ping_sequence_ = 0;
  std::atomic<bool> closed_{false};
  mutable std::mutex reason_mutex_;
  std::string close_reason_;
  std::atomic<std::int64_t> clock_offset_us_{0};
  std::atomic<std::int64_t> best_rtt_us_{INT64_MAX};
  std::atomic<std::uint64_t> rx_bytes_{0}, tx_bytes_{0}, gaze_sent_{0};
  // Control-connection writes are queued: one in flight.
  std::deque<std::vector<std::uint8_t>> write_queue_;
  bool writing_ = false;
  bool closing_ = false;
  void WriteNext();
};

}  // namespace fr
