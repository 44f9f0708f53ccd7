#include "remote_server/streaming/connection.h"

namespace fr {
namespace asio = boost::asio;

Connection::Connection(asio::ip::tcp::socket socket, std::uint32_t max_incoming_bytes,
                       double write_timeout_s)
    : socket_(std::move(socket)),
      write_timer_(socket_.get_executor()),
      max_incoming_bytes_(max_incoming_bytes),
      write_timeout_s_(write_timeout_s) {
  boost::system::error_code ec;
  const auto ep = socket_.remote_endpoint(ec);
  peer_ = ec ? "unknown" : ep.address().to_string() + ":" + std::to_string(ep.port());
  socket_.set_option(asio::ip::tcp::no_delay(true), ec);
}

void Connection::Start(MessageHandler on_message, CloseHandler on_close) {
  on_message_ = std::move(on_message);
  on_close_ = std::move(on_close);
  if (reading_) return;  // handing over: the read chain already runs
  reading_ = true;
  ReadHeader();
}

void Connection::ReadHeader() {
  auto self = shared_from_this();
  asio::async_read(
      socket_, asio::buffer(header_), [this, self](boost::system::error_code ec, std::size_t n) {
        if (!open_) return;
        if (ec) return Fail(ec == asio::error::eof ? "peer closed the connection" : ec.message());
        rx_bytes_ += n;
        auto header = proto::DecodeHeader(header_.data(), header_.size(), max_incoming_bytes_);
        if (!header.ok()) return Close("protocol error: " + header.status().message());
        ReadPayload(*header);
      });
}

void Connection::ReadPayload(const proto::Header& header) {
  payload_.resize(header.payload_bytes);
  auto self = shared_from_this();
  asio::async_read(
      socket_, asio::buffer(payload_),
      [this, self, header](boost::system::error_code ec, std::size_t n) {
        if (!open_) return;
        if (ec) return Fail(ec == asio::error::eof ? "peer closed mid-message" : ec.message());
        rx_bytes_ += n;
        auto message = proto::DecodePayload(header.type, payload_.data(), payload_.size());
        if (!message.ok()) return Close("protocol error: " + message.status().message());
        on_message_(std::move(message).value());
        if (open_) ReadHeader();
      });
}

void Connection::SendMessage(const proto::Message& message) {
  OutgoingMessage m;
  proto::EncodeMessage(message, &m.head);
  Send(std::move(m));
}

void Connection::Send(OutgoingMessage message) {
  if (!open_ || closing_after_write_) return;
  queued_bytes_ += message.head.size() + message.body_size;
  queue_.push_back(std::move(message));
  if (!writing_) WriteNext();
}

void Connection::WriteNext() {
  if (queue_.empty() || !open_) {
    writing_ = false;
    if (closing_after_write_ && open_) Fail("closed");
    return;
  }
  writing_ = true;
  const OutgoingMessage& m = queue_.front();
  std::array<asio::const_buffer, 2> buffers = {asio::buffer(m.head),
                                               asio::buffer(m.body, m.body_size)};
  auto self = shared_from_this();
  write_timer_.expires_after(
      std::chrono::microseconds(static_cast<std::int64_t>(write_timeout_s_ * 1e6)));
  write_timer_.async_wait([this, self](boost::system::error_code ec) {
    if (!ec && open_) Fail("write timed out (peer stopped reading)");
  });
  asio::async_write(socket_, buffers, [this, self](boost::system::error_code ec, std::size_t n) {
    write_timer_.cancel();
    if (!open_) return;
    if (ec) return Fail(ec.message());
    tx_bytes_ += n;
    OutgoingMessage done = std::move(queue_.front());
    queue_.pop_front();
    queued_bytes_ -= done.head.size() + done.body_size;
    if (done.on_sent) done.on_sent();
    WriteNext();
  });
}

void Connection::Close(const std::string& reason, bool send_bye) {
  if (!open_) return;
  if (send_bye && !closing_after_write_) {
    // Drop queued frames: the Bye should not wait behind megabytes of chunks.
    while (queue_.size() > (writing_ ? 1u : 0u)) {
      queued_bytes_ -= queue_.back().head.size() + queue_.back().body_size;
      queue_.pop_back();
    }
    close_reason_ = reason;
    SendMessage(proto::Bye{reason});
    closing_after_write_ = true;
    return;
  }
  Fail(reason);
}

void Connection::Fail(const std::string& reason) {
  if (!open_) return;
  open_ = false;
  boost::system::error_code ec;
  socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ec);
  socket_.close(ec);
  write_timer_.cancel();
  queue_.clear();
  queued_bytes_ = 0;
  if (on_close_) {
    auto handler = std::move(on_close_);
    handler(close_reason_.empty() ? reason : close_reason_);
  }
}

}  // namespace fr
