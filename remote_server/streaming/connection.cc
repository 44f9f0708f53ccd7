#include "remote_server/streaming/connection.h"

#include <sys/socket.h>

#include <cstdio>
#include <cstring>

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
      linger_timer_(stream_.get_executor()),
      // A client sends small messages (gaze, receipts); its buffer grows if one needs more.
      parser_(limits.max_incoming_bytes, 4096) {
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
  if (!stream_.is_tls()) return ReadSome();
  // A plain client on a TLS port would only see the connection close: its first bytes are
  // looked at (without reading them) and a plain Hello is answered with a plain Bye that says
  // what to do.
  auto self = shared_from_this();
  stream_.lowest_layer().async_wait(
      asio::socket_base::wait_read, [this, self](boost::system::error_code ec) {
        if (!open_) return;
        if (ec) return Fail(ec.message());
        std::array<std::uint8_t, 4> first{};
        const ssize_t n =
            ::recv(stream_.native_handle(), first.data(), first.size(), MSG_PEEK | MSG_DONTWAIT);
        std::uint32_t magic = 0;
        if (n == 4) std::memcpy(&magic, first.data(), 4);
        if (magic == proto::kMagic) return RefusePlainClient();
        stream_.async_handshake(
            asio::ssl::stream_base::server, [this, self](boost::system::error_code e) {
              if (!open_) return;
              if (e) return Fail("TLS handshake failed: " + net::DescribeTlsError(e));
              ReadSome();
            });
      });
}

void Connection::RefusePlainClient() {
  auto bye = std::make_shared<std::vector<std::uint8_t>>();
  proto::EncodeMessage(
      proto::Bye{proto::ByeCode::kRefused, "this server uses TLS: connect with --tls"}, bye.get());
  auto self = shared_from_this();
  asio::async_write(stream_.lowest_layer(), asio::buffer(*bye),
                    [this, self, bye](boost::system::error_code, std::size_t) {
                      Fail("a plain client on the TLS port");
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

void Connection::ReadSome() {
  const proto::MessageParser::Space space = parser_.FreeSpace();
  auto self = shared_from_this();
  stream_.async_read_some(
      asio::buffer(space.data, space.size),
      [this, self](boost::system::error_code ec, std::size_t n) {
        if (!open_) return;
        rx_bytes_ += n;
        if (ec) {
          if (parser_.buffered() > 0) return Fail("peer closed mid-message");
          return Fail(ec == asio::error::eof ? "peer closed the connection" : ec.message());
        }
        parser_.Commit(n);
        bool delivered = false;
        while (open_) {
          auto message = parser_.Next();
          if (!message.ok()) {
            if (message.status().code() == StatusCode::kOutOfRange) break;
            return Close(proto::ByeCode::kProtocolError,
                         "protocol error: " + message.status().message());
          }
          if (closing_) continue;
          if (!delivered) {
            got_message_ = delivered = true;
            if (limits_.idle_timeout_s > 0) {
              ArmReadDeadline(limits_.idle_timeout_s, "no message from the peer");
            } else {
              read_timer_.cancel();
            }
          }
          on_message_(std::move(message).value());
        }
        if (open_) ReadSome();
      });
}

void Connection::set_idle_timeout_s(double seconds) {
  limits_.idle_timeout_s = seconds;
  if (!got_message_ || !open_) return;
  if (seconds > 0) {
    ArmReadDeadline(seconds, "no message from the peer");
  } else {
    read_timer_.cancel();
  }
}

bool Connection::SendMessage(const proto::Message& message, SendClass send_class) {
  OutgoingMessage m;
  proto::EncodeMessage(message, &m.head);
  m.send_class = send_class;
  return Send(std::move(m));
}

bool Connection::Send(OutgoingMessage message) {
  if (!open_ || closing_) return false;
  // Messages behind those being written are the ones a policy may touch.
  const std::size_t first_waiting = MessagesInWrite();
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
  WriteSome();
}

std::size_t Connection::MessagesInWrite() const {
  if (writing_) return in_write_;
  return written_of_front_ > 0 ? 1 : 0;  // between writes: a message begun must be finished
}

void Connection::WriteSome() {
  // One write takes as many queued messages as fit in kMaxWriteMessages / kMaxWriteBytes: a
  // delta frame is hundreds of chunks of a few hundred bytes, and one write (with its deadline
  // and TCP_INFO reads) per chunk cost about four system calls per chunk. Small bodies are
  // copied next to their headers so that a write is a few large pieces (a TLS stream writes its
  // first piece per call); large ones are referenced where they are.
  constexpr std::size_t kMaxWriteMessages = 64;
  constexpr std::size_t kMaxWriteBytes = std::size_t{256} << 10;
  constexpr std::size_t kCopyBodiesUpTo = 4096;
  constexpr std::size_t kMaxPieces = 32;
  struct Piece {
    const std::uint8_t* data;  // nullptr: staging_ from `offset`
    std::size_t offset, size;
  };
  std::array<Piece, kMaxPieces> pieces{};
  std::size_t piece_count = 0;
  staging_.clear();
  std::size_t staged_from = 0;
  auto close_staged = [&] {
    if (staging_.size() > staged_from) {
      pieces[piece_count++] = {nullptr, staged_from, staging_.size() - staged_from};
      staged_from = staging_.size();
    }
  };
  in_write_ = 0;
  std::size_t total = 0;
  for (std::size_t i = 0; i < queue_.size() && in_write_ < kMaxWriteMessages &&
                          total < kMaxWriteBytes && piece_count + 2 < kMaxPieces;
       ++i) {
    const OutgoingMessage& m = queue_[i];
    std::size_t skip = i == 0 ? written_of_front_ : 0;
    if (skip < m.head.size()) {
      staging_.insert(staging_.end(), m.head.begin() + static_cast<std::ptrdiff_t>(skip),
                      m.head.end());
      skip = 0;
    } else {
      skip -= m.head.size();
    }
    if (m.body_size > skip) {
      const std::uint8_t* body = m.body + skip;
      const std::size_t n = m.body_size - skip;
      if (n <= kCopyBodiesUpTo) {
        staging_.insert(staging_.end(), body, body + n);
      } else {
        close_staged();
        pieces[piece_count++] = {body, 0, n};
      }
    }
    total += m.bytes() - (i == 0 ? written_of_front_ : 0);
    ++in_write_;
  }
  close_staged();
  write_buffers_.clear();
  for (std::size_t i = 0; i < piece_count; ++i) {
    const Piece& p = pieces[i];
    write_buffers_.push_back(
        asio::buffer(p.data != nullptr ? p.data : staging_.data() + p.offset, p.size));
  }
  auto self = shared_from_this();
  if (!ArmWriteDeadline()) return;  // the peer reads too slowly: the connection failed
  ++writes_;
  stream_.async_write_some(write_buffers_,
                           [this, self](boost::system::error_code ec, std::size_t n) {
                             write_timer_.cancel();
                             if (!open_) return;
                             if (ec) return Fail(ec.message());
                             tx_bytes_ += n;
                             // The messages the kernel took whole are sent; a partly written one
                             // stays at the front.
                             std::vector<std::function<void()>> sent;
                             while (n > 0 && !queue_.empty()) {
                               const std::size_t rest = queue_.front().bytes() - written_of_front_;
                               if (n < rest) {
                                 written_of_front_ += n;
                                 break;
                               }
                               n -= rest;
                               written_of_front_ = 0;
                               queued_bytes_ -= queue_.front().bytes();
                               if (queue_.front().on_sent)
                                 sent.push_back(std::move(queue_.front().on_sent));
                               queue_.pop_front();
                             }
                             writing_ = false;
                             in_write_ = 0;
                             if (queue_.empty()) rate_window_start_us_ = 0;  // the peer kept up
                             for (auto& on_sent : sent)
                               on_sent();  // may queue (and start) the next write, or close
                             if (!open_ || writing_) return;
                             if (closing_ && queue_.empty())
                               return Fail(close_reason_);  // the Bye went out
                             WriteNext();
                           });
}

bool Connection::ArmWriteDeadline() {
  // Progress is the kernel's: a write can wait long for room in a deep send buffer while the
  // peer reads steadily, so the acknowledged bytes decide whether the peer still reads. They
  // are checked four times per timeout, and the connection ends a timeout after the last.
  last_progress_us_ = SteadyNowMicros();
  if (auto info = tcp_info()) acked_at_progress_ = info->bytes_acked;
  if (rate_window_start_us_ == 0) {
    rate_window_start_us_ = last_progress_us_;
    acked_at_rate_window_ = acked_at_progress_;
  } else if (!ReadRateHolds(last_progress_us_)) {
    return false;
  }
  CheckWriteProgress();
  return true;
}

bool Connection::ReadRateHolds(std::int64_t now_us) {
  // Checked at every write and every progress check: a peer that reads a little at a time
  // completes writes often, so the progress timer alone would never look.
  const double window_s = (now_us - rate_window_start_us_) * 1e-6;
  if (!(limits_.min_read_bytes_per_s > 0) || window_s < limits_.read_rate_window_s) return true;
  const double rate = static_cast<double>(acked_at_progress_ - acked_at_rate_window_) / window_s;
  if (rate < limits_.min_read_bytes_per_s) {
    char text[160];
    std::snprintf(text, sizeof(text),
                  "the peer read %.0f bytes/s over %.0f s, under the minimum of %.0f", rate,
                  window_s, limits_.min_read_bytes_per_s);
    ResetAndFail(text);
    return false;
  }
  rate_window_start_us_ = now_us;
  acked_at_rate_window_ = acked_at_progress_;
  return true;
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
    if (!ReadRateHolds(now)) return;
    if ((now - last_progress_us_) * 1e-6 < limits_.write_stall_timeout_s)
      return CheckWriteProgress();
    ResetAndFail("a write made no progress for " + Seconds(limits_.write_stall_timeout_s) +
                 " (the peer stopped reading)");
  });
}

void Connection::Close(proto::ByeCode code, const std::string& reason) {
  if (!open_ || closing_) return;
  closing_ = true;
  close_reason_ = reason;
  // Drop what waits: the Bye should not queue behind megabytes of chunks.
  while (queue_.size() > MessagesInWrite()) {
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

void Connection::ResetAndFail(const std::string& reason) {
  // A peer that does not read would otherwise keep the kernel sending what it holds (megabytes
  // of frames, at the peer's pace) after the close: a reset frees it now.
  boost::system::error_code ec;
  stream_.lowest_layer().set_option(asio::socket_base::linger(true, 0), ec);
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
