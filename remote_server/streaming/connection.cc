#include "remote_server/streaming/connection.h"

#include "core/clock.h"
#include "net/tls.h"

namespace fr {
namespace asio = boost::asio;

namespace {

std::chrono::microseconds Micros(double seconds) {
  return std::chrono::microseconds(static_cast<std::int64_t>(seconds * 1e6));
}

std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g s", s);
  return text;
}

}  // namespace

Connection::Connection(net::ByteStream stream, const ConnectionLimits& limits)
    : stream_(std::move(stream)),
      limits_(limits),
      read_timer_(stream_.get_executor()),
      write_timer_(stream_.get_executor()),
      linger_timer_(stream_.get_executor()) {
  peer_ = stream_.peer();
  boost::system::error_code ec;
  const auto ep = stream_.lowest_layer().remote_endpoint(ec);
  peer_address_ = ec ? "unknown" : ep.address().to_string();
  stream_.lowest_layer().set_option(asio::ip::tcp::no_delay(true), ec);
}

void Connection::Start(MessageHandler on_message, CloseHandler on_close) {
  on_message_ = std::move(on_message);
  on_close_ = std::move(on_close);
  if (started_) return;  // handing over: the read chain already runs
  started_ = true;
  ArmReadDeadline(limits_.first_message_timeout_s, "no complete first message");
  auto self = shared_from_this();
  stream_.async_handshake(asio::ssl::stream_base::server,
                          [this, self](boost::system::error_code ec) {
                            if (!open_) return;
                            if (ec)
                              return Fail("TLS handshake failed: " + net::DescribeTlsError(ec));
                            ReadHeader();
                          });
}

void Connection::ArmReadDeadline(double seconds, const char* what) {
  read_timer_.expires_after(Micros(seconds));
  std::weak_ptr<Connection> weak = weak_from_this();
  const std::string reason = std::string(what) + " within " + Seconds(seconds);
  read_timer_.async_wait([weak, reason](boost::system::error_code ec) {
    auto self = weak.lock();
    if (ec || !self || !self->open_) return;
    if (self->closing_) return self->Fail(reason);
    self->Close(proto::ByeCode::kTimeout, reason);
  });
}

void Connection::ReadHeader() {
  auto self = shared_from_this();
  asio::async_read(
      stream_, asio::buffer(header_), [this, self](boost::system::error_code ec, std::size_t n) {
        if (!open_) return;
        rx_bytes_ += n;
        if (ec) return Fail(ec == asio::error::eof ? "peer closed the connection" : ec.message());
        auto header =
            proto::DecodeHeader(header_.data(), header_.size(), limits_.max_incoming_bytes);
        if (!header.ok()) {
          return Close(proto::ByeCode::kProtocolError,
                       "protocol error: " + header.status().message());
        }
        ReadPayload(*header);
      });
}

void Connection::ReadPayload(const proto::Header& header) {
  payload_.resize(header.payload_bytes);  // bounded by max_incoming_bytes (DecodeHeader)
  auto self = shared_from_this();
  asio::async_read(
      stream_, asio::buffer(payload_),
      [this, self, header](boost::system::error_code ec, std::size_t n) {
        if (!open_) return;
        rx_bytes_ += n;
        if (ec) return Fail(ec == asio::error::eof ? "peer closed mid-message" : ec.message());
        auto message = proto::DecodePayload(header.type, payload_.data(), payload_.size());
        if (!message.ok()) {
          return Close(proto::ByeCode::kProtocolError,
                       "protocol error: " + message.status().message());
        }
        if (!closing_) {
          got_message_ = true;
          ArmReadDeadline(limits_.idle_timeout_s, "no message from the peer");
          on_message_(std::move(message).value());
        }
        if (open_) ReadHeader();
      });
}

bool Connection::SendMessage(const proto::Message& message, SendClass send_class) {
  OutgoingMessage m;
  proto::EncodeMessage(message, &m.head);
  m.send_class = send_class;
  return Send(std::move(m));
}

bool Connection::Send(OutgoingMessage message) {
  if (!open_ || closing_) return false;
  // Messages behind the one being written are the ones a policy may touch.
  const std::size_t first_waiting = writing_ ? 1 : 0;
  switch (message.send_class) {
    case SendClass::kLatest: {
      std::size_t waiting = 0;
      auto oldest = queue_.end();
      for (auto it = queue_.begin() + static_cast<std::ptrdiff_t>(first_waiting);
           it != queue_.end(); ++it) {
        if (it->send_class != SendClass::kLatest) continue;
        if (waiting++ == 0) oldest = it;
      }
      if (waiting >= limits_.max_latest_queued && oldest != queue_.end()) {
        queued_bytes_ -= oldest->bytes();
        queue_.erase(oldest);
        ++latest_replaced_;
      }
      break;
    }
    case SendClass::kControl: {
      std::size_t waiting = 0;
      for (const auto& m : queue_) waiting += m.send_class == SendClass::kControl;
      if (waiting >= limits_.max_control_queued) {
        Abort("the peer does not read its control messages (" + std::to_string(waiting) +
              " queued)");
        return false;
      }
      break;
    }
    case SendClass::kFrame:
      if (queued_bytes_ + message.bytes() > limits_.max_queued_bytes) {
        Abort("send queue would exceed its " + std::to_string(limits_.max_queued_bytes) +
              "-byte bound");
        return false;
      }
      break;
  }
  queued_bytes_ += message.bytes();
  queue_.push_back(std::move(message));
  if (!writing_) WriteNext();
  return true;
}

void Connection::WriteNext() {
  if (queue_.empty() || !open_) {
    writing_ = false;
    return;
  }
  writing_ = true;
  written_of_front_ = 0;
  WriteSome();
}

void Connection::WriteSome() {
  const OutgoingMessage& m = queue_.front();
  const std::size_t head = m.head.size();
  std::array<asio::const_buffer, 2> buffers;
  if (written_of_front_ < head) {
    buffers = {asio::buffer(m.head.data() + written_of_front_, head - written_of_front_),
               asio::buffer(m.body, m.body_size)};
  } else {
    const std::size_t done = written_of_front_ - head;
    buffers = {asio::buffer(m.body + done, m.body_size - done), asio::const_buffer()};
  }
  auto self = shared_from_this();
  ArmWriteDeadline();
  stream_.async_write_some(buffers, [this, self](boost::system::error_code ec, std::size_t n) {
    write_timer_.cancel();
    if (!open_) return;
    if (ec) return Fail(ec.message());
    tx_bytes_ += n;
    written_of_front_ += n;
    if (written_of_front_ < queue_.front().bytes()) return WriteSome();
    OutgoingMessage done = std::move(queue_.front());
    queue_.pop_front();
    queued_bytes_ -= done.bytes();
    writing_ = false;
    if (done.on_sent) done.on_sent();
    if (!open_ || writing_) return;  // on_sent may have queued (and started) the next write
    if (closing_ && queue_.empty()) return Fail(close_reason_);  // the Bye went out
    WriteNext();
  });
}

void Connection::ArmWriteDeadline() {
  // Progress is the kernel's: a write can wait long for room in a deep send buffer while the
  // peer reads steadily, so the acknowledged bytes decide whether the peer still reads. They
  // are checked four times per timeout, and the connection ends a timeout after the last.
  last_progress_us_ = SteadyNowMicros();
  if (auto info = tcp_info()) acked_at_progress_ = info->bytes_acked;
  CheckWriteProgress();
}

void Connection::CheckWriteProgress() {
  auto self = shared_from_this();
  write_timer_.expires_after(Micros(limits_.write_stall_timeout_s / 4));
  write_timer_.async_wait([this, self](boost::system::error_code ec) {
    if (ec || !open_ || !writing_) return;
    const std::int64_t now = SteadyNowMicros();
    if (const auto info = tcp_info(); info && info->bytes_acked > acked_at_progress_) {
      acked_at_progress_ = info->bytes_acked;
      last_progress_us_ = now;
    }
    if ((now - last_progress_us_) * 1e-6 < limits_.write_stall_timeout_s)
      return CheckWriteProgress();
    Fail("a write made no progress for " + Seconds(limits_.write_stall_timeout_s) +
         " (the peer stopped reading)");
  });
}

void Connection::Close(proto::ByeCode code, const std::string& reason) {
  if (!open_ || closing_) return;
  closing_ = true;
  close_reason_ = reason;
  // Drop what waits: the Bye should not queue behind megabytes of chunks.
  while (queue_.size() > (writing_ ? 1u : 0u)) {
    queued_bytes_ -= queue_.back().bytes();
    queue_.pop_back();
  }
  OutgoingMessage bye;
  proto::EncodeMessage(proto::Bye{code, reason}, &bye.head);
  queued_bytes_ += bye.bytes();
  queue_.push_back(std::move(bye));
  auto self = shared_from_this();
  linger_timer_.expires_after(Micros(limits_.close_linger_s));
  linger_timer_.async_wait([this, self](boost::system::error_code ec) {
    if (!ec) Fail(close_reason_);
  });
  if (!writing_) WriteNext();
}

void Connection::Abort(const std::string& reason) {
  if (close_reason_.empty()) close_reason_ = reason;
  Fail(reason);
}

void Connection::Fail(const std::string& reason) {
  if (!open_) return;
  open_ = false;
  stream_.Close();
  read_timer_.cancel();
  write_timer_.cancel();
  linger_timer_.cancel();
  queue_.clear();
  queued_bytes_ = 0;
  auto observers = std::move(close_observers_);
  close_observers_.clear();
  for (auto& o : observers) o();
  if (on_close_) {
    auto handler = std::move(on_close_);
    on_close_ = nullptr;
    handler(close_reason_.empty() ? reason : close_reason_);
  }
  on_message_ = nullptr;
}

std::optional<net::TcpInfo> Connection::tcp_info() {
  if (!open_) return std::nullopt;
  auto info = net::ReadTcpInfo(stream_.native_handle());
  if (!info.ok()) return std::nullopt;
  return *info;
}

Status Connection::SetNotSentLowat(std::uint32_t bytes) {
  return net::SetNotSentLowat(stream_.native_handle(), bytes);
}

Status Connection::SetCongestionControl(const std::string& name) {
  return net::SetCongestionControl(stream_.native_handle(), name);
}

}  // namespace fr
