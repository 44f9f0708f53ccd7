// Connection: one TCP (or TLS) connection speaking the framed protocol (proto/), on the server.
//
// Reading: one chain of reads, each handing on every complete message it brought
// (proto::MessageParser); a header over `max_incoming_bytes` ends the connection before its
// payload is read. Deadlines: the first complete message must arrive
// within `first_message_timeout_s` of Start() (this covers the TLS handshake and a peer that
// dribbles a byte at a time), every later one within `idle_timeout_s` of the previous one
// (0 = no idle deadline: a parallel data stream, on which the client sends nothing; its session's
// control connection keeps the deadline, and the write-progress deadline still applies).
//
// Writing: one write in flight, covering as many queued messages as fit in one system call
// (up to 64 messages / 256 KiB); progress, not the whole message, is timed — when the peer has
// acknowledged no byte for `write_stall_timeout_s` while a write waits, the connection ends (a
// slow link is fine, a peer that stopped reading is not), and while writes wait back to back the
// acknowledged bytes must average `min_read_bytes_per_s` over every `read_rate_window_s`.
// Every queued message has a class with its
// own bound:
//   kControl  Welcome, Bye: always kept; more than `max_control_queued` ends the connection.
//   kLatest   Pong: at most `max_latest_queued` wait; a newer one replaces the oldest waiting.
//   kFrame    region chunks: their count is the session's (one frame in flight, one waiting);
//             their bytes are capped by `max_queued_bytes` as a last line of defence.
// Close() sends Bye{code, reason} after the message being written (queued frames are dropped),
// stops delivering messages and gives the Bye `close_linger_s` before closing hard.
//
// All methods run on the io thread (the server's single io thread is every connection's strand).
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <boost/asio.hpp>

#include "net/byte_stream.h"
#include "net/tcp_socket.h"
#include "proto/messages.h"

namespace fr {

enum class SendClass { kControl, kLatest, kFrame };

struct ConnectionLimits {
  std::uint32_t max_incoming_bytes = 1u << 16;
  double first_message_timeout_s = 5.0;
  double idle_timeout_s = 30.0;
  double write_stall_timeout_s = 10.0;
  // While frames wait, the peer must acknowledge at least this many bytes a second over each
  // `read_rate_window_s` (0 = no minimum): a peer that reads just enough to count as progress
  // would otherwise hold its session slot forever.
  double min_read_bytes_per_s = 0.0;
  double read_rate_window_s = 10.0;
  double close_linger_s = 1.0;
  std::size_t max_queued_bytes = std::size_t{256} << 20;
  std::size_t max_latest_queued = 4;
  std::size_t max_control_queued = 64;
};

struct OutgoingMessage {
  std::vector<std::uint8_t> head;          // header (+ fixed fields) bytes, owned
  std::shared_ptr<const void> keep_alive;  // owner of `body`, held until the write completes
  const std::uint8_t* body = nullptr;      // scatter-gather tail (e.g. a Draco payload)
  std::size_t body_size = 0;
  std::function<void()> on_sent;  // called once the kernel took the last byte (not on failure)
  SendClass send_class = SendClass::kControl;
  std::size_t bytes() const { return head.size() + body_size; }
};

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  using MessageHandler = std::function<void(proto::Message)>;
  // Called once when the connection ends, with the reason (peer closed, error, deadline, Close).
  using CloseHandler = std::function<void(const std::string& reason)>;

  Connection(net::ByteStream stream, const ConnectionLimits& limits);

  // TLS handshake (when the stream is TLS), then the read chain. Calling Start again replaces
  // the handlers (a session taking over an accepted connection).
  void Start(MessageHandler on_message, CloseHandler on_close);
  // Called once when the connection ends, whoever holds the handlers by then (Start replaces
  // handlers; observers stay): e.g. the server's per-address connection count.
  void AddCloseObserver(std::function<void()> observer) {
    close_observers_.push_back(std::move(observer));
  }
  // Raises (or lowers) the incoming-message limit, e.g. once the peer is authenticated.
  void set_max_incoming_bytes(std::uint32_t bytes) {
    limits_.max_incoming_bytes = bytes;
    parser_.set_max_payload_bytes(bytes);
  }
  // Replaces the idle deadline (0 = none); re-armed from now when a message has arrived.
  void set_idle_timeout_s(double seconds);
  // Queues `message` under its class's policy; false when it was not queued (closing, or
  // replaced/refused by the policy).
  bool Send(OutgoingMessage message);
  bool SendMessage(const proto::Message& message, SendClass send_class = SendClass::kControl);
  // Sends Bye{code, reason} and closes (see the file comment). Idempotent.
  void Close(proto::ByeCode code, const std::string& reason);
  // Closes at once without a Bye.
  void Abort(const std::string& reason);

  bool open() const { return open_; }
  bool closing() const { return closing_; }
  std::size_t queued_messages() const { return queue_.size(); }
  std::size_t queued_bytes() const { return queued_bytes_; }
  std::uint64_t tx_bytes() const { return tx_bytes_; }
  std::uint64_t rx_bytes() const { return rx_bytes_; }
  std::uint64_t latest_replaced() const { return latest_replaced_; }
  std::uint64_t writes() const { return writes_; }  // write calls issued (each one system call)
  const std::string& peer() const { return peer_; }
  const std::string& peer_address() const { return peer_address_; }
  bool is_tls() const { return stream_.is_tls(); }
  // The kernel's view of the connection (Linux TCP_INFO); nullopt once closed.
  std::optional<net::TcpInfo> tcp_info();
  // TCP_NOTSENT_LOWAT for latency-bounded sending; 0 = leave. See docs/streaming.md.
  Status SetNotSentLowat(std::uint32_t bytes);
  Status SetCongestionControl(const std::string& name);

 private:
  void ArmReadDeadline(double seconds, const char* what);
  // Answers a plain Hello on a TLS connection with a plain Bye, then closes.
  void RefusePlainClient();
  void ReadSome();
  void WriteNext();
  void WriteSome();
  // Queued messages that no policy may drop or replace: those the write in flight covers, or
  // between writes one the kernel has taken part of.
  std::size_t MessagesInWrite() const;
  bool ArmWriteDeadline();  // false: the connection failed (read rate)
  void CheckWriteProgress();
  // False (and the connection failed) when the peer read under the minimum rate over the
  // window that just ended.
  bool ReadRateHolds(std::int64_t now_us);
  void Fail(const std::string& reason);
  // Fail with a reset (SO_LINGER 0): what the kernel still holds for the peer is dropped.
  void ResetAndFail(const std::string& reason);

  net::ByteStream stream_;
  ConnectionLimits limits_;
  boost::asio::steady_timer read_timer_, write_timer_, linger_timer_;
  MessageHandler on_message_;
  CloseHandler on_close_;
  std::vector<std::function<void()>> close_observers_;
  proto::MessageParser parser_;
  std::deque<OutgoingMessage> queue_;  // front: the first of in_write_ being written
  std::size_t queued_bytes_ = 0;
  std::size_t written_of_front_ = 0;   // bytes of queue_.front() already written
  std::size_t in_write_ = 0;           // messages the write in flight covers
  std::vector<std::uint8_t> staging_;  // headers and small bodies of the write in flight
  std::vector<boost::asio::const_buffer> write_buffers_;
  bool started_ = false;
  bool writing_ = false;
  bool open_ = true;
  bool closing_ = false;
  bool got_message_ = false;
  std::string close_reason_;
  std::uint64_t tx_bytes_ = 0, rx_bytes_ = 0, latest_replaced_ = 0, writes_ = 0;
  std::uint64_t acked_at_progress_ = 0;  // TCP bytes acknowledged at the last progress seen
  std::int64_t last_progress_us_ = 0;
  std::int64_t rate_window_start_us_ = 0;  // 0: no write has waited since the queue emptied
  std::uint64_t acked_at_rate_window_ = 0;
  std::string peer_, peer_address_;
};

}  // namespace fr
