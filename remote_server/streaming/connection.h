// Connection: one TCP socket speaking the framed protocol (proto/). One read chain
// (header -> payload -> header ...), one write in flight with a bounded queue, a write deadline.
// All methods run on the io_context's single thread (the server runs one io thread, which is
// the strand of every connection). A protocol error or I/O error ends this connection only.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <boost/asio.hpp>

#include "proto/messages.h"

namespace fr {

struct OutgoingMessage {
  std::vector<std::uint8_t> head;          // header (+ fixed fields) bytes, owned
  std::shared_ptr<const void> keep_alive;  // owner of `body`, held until the write completes
  const std::uint8_t* body = nullptr;      // scatter-gather tail (e.g. a Draco payload)
  std::size_t body_size = 0;
  std::function<void()> on_sent;  // called once written (not on failure)
};

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  using MessageHandler = std::function<void(proto::Message)>;
  using CloseHandler = std::function<void(const std::string& reason)>;

  Connection(boost::asio::ip::tcp::socket socket, std::uint32_t max_incoming_bytes,
             double write_timeout_s);

  // Starts the read chain. `on_message` gets every decoded message; `on_close` is called once
  // when the connection ends (peer closed, I/O error, protocol error, write timeout, Close()).
  // Calling Start again replaces the handlers (a session taking over an accepted connection).
  void Start(MessageHandler on_message, CloseHandler on_close);
  void Send(OutgoingMessage message);
  void SendMessage(const proto::Message& message);
  // Sends Bye{reason} (best effort) and closes.
  void Close(const std::string& reason, bool send_bye = true);

  bool open() const { return open_; }
  std::size_t queued_messages() const { return queue_.size(); }
  std::size_t queued_bytes() const { return queued_bytes_; }
  std::uint64_t tx_bytes() const { return tx_bytes_; }
  std::uint64_t rx_bytes() const { return rx_bytes_; }
  std::string peer() const { return peer_; }

 private:
  void ReadHeader();
  void ReadPayload(const proto::Header& header);
  void WriteNext();
  void Fail(const std::string& reason);

  boost::asio::ip::tcp::socket socket_;
  boost::asio::steady_timer write_timer_;
  std::uint32_t max_incoming_bytes_;
  double write_timeout_s_;
  MessageHandler on_message_;
  CloseHandler on_close_;
  std::array<std::uint8_t, proto::kHeaderBytes> header_{};
  std::vector<std::uint8_t> payload_;
  std::deque<OutgoingMessage> queue_;
  std::size_t queued_bytes_ = 0;
  bool writing_ = false;
  bool reading_ = false;
  bool open_ = true;
  bool closing_after_write_ = false;
  std::string close_reason_;
  std::uint64_t tx_bytes_ = 0, rx_bytes_ = 0;
  std::string peer_;
};

}  // namespace fr
