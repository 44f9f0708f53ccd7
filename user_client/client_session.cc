#include "user_client/client_session.h"

#include <array>
#include <cstdio>

#include "core/clock.h"

namespace fr {
namespace asio = boost::asio;
using asio::ip::tcp;

struct ClientSession::Stream {
  explicit Stream(asio::io_context& io) : socket(io) {}
  tcp::socket socket;
  std::array<std::uint8_t, proto::kHeaderBytes> header{};
  std::vector<std::uint8_t> payload;
};

ClientSession::ClientSession(const ClientSessionOptions& options, FrameAssembler* assembler)
    : options_(options), assembler_(assembler), gaze_timer_(io_), ping_timer_(io_) {}

ClientSession::~ClientSession() {
  Close();
  if (io_thread_.joinable()) io_thread_.join();
}

namespace {

// Blocking helpers for the handshake (before the io thread runs).
Status WriteAll(tcp::socket& socket, const proto::Message& m) {
  std::vector<std::uint8_t> bytes;
  proto::EncodeMessage(m, &bytes);
  boost::system::error_code ec;
  asio::write(socket, asio::buffer(bytes), ec);
  if (ec)
    return IoError("send " + std::string(proto::MessageTypeToString(proto::TypeOf(m))) + ": " +
                   ec.message());
  return Status::Ok();
}

StatusOr<proto::Message> ReadOne(tcp::socket& socket, std::uint32_t max_bytes) {
  std::array<std::uint8_t, proto::kHeaderBytes> header;
  boost::system::error_code ec;
  asio::read(socket, asio::buffer(header), ec);
  if (ec) return IoError("reading the server's answer: " + ec.message());
  FR_ASSIGN_OR_RETURN(const proto::Header h,
                      proto::DecodeHeader(header.data(), header.size(), max_bytes));
  std::vector<std::uint8_t> payload(h.payload_bytes);
  asio::read(socket, asio::buffer(payload), ec);
  if (ec) return IoError("reading the server's answer: " + ec.message());
  return proto::DecodePayload(h.type, payload.data(), payload.size());
}

}  // namespace

Status ClientSession::Connect() {
  boost::system::error_code ec;
  tcp::resolver resolver(io_);
  const auto endpoints = resolver.resolve(options_.host, std::to_string(options_.port), ec);
  if (ec) return UnavailableError("resolve " + options_.host + ": " + ec.message());
  auto connect_one = [&]() -> StatusOr<std::shared_ptr<Stream>> {
    auto stream = std::make_shared<Stream>(io_);
    asio::connect(stream->socket, endpoints, ec);
    if (ec) {
      return UnavailableError("connect to " + options_.host + ":" + std::to_string(options_.port) +
                              ": " + ec.message());
    }
    stream->socket.set_option(tcp::no_delay(true), ec);
    return stream;
  };
  FR_ASSIGN_OR_RETURN(auto control, connect_one());
  FR_RETURN_IF_ERROR(WriteAll(control->socket, options_.hello));
  FR_ASSIGN_OR_RETURN(proto::Message answer, ReadOne(control->socket, options_.max_incoming_bytes));
  if (auto* bye = std::get_if<proto::Bye>(&answer)) {
    return UnavailableError("server refused the session: " + bye->reason);
  }
  auto* welcome = std::get_if<proto::Welcome>(&answer);
  if (welcome == nullptr) {
    return MalformedError(std::string("expected Welcome, got ") +
                          proto::MessageTypeToString(proto::TypeOf(answer)));
  }
  welcome_ = *welcome;
  streams_.push_back(control);
  for (std::uint8_t i = 1;
       i <= welcome_.stream_count && options_.hello.stream_mode == proto::StreamMode::kParallel;
       ++i) {
    FR_ASSIGN_OR_RETURN(auto data, connect_one());
    FR_RETURN_IF_ERROR(WriteAll(
        data->socket, proto::StreamJoin{welcome_.session_id, i, options_.hello.auth_token}));
    streams_.push_back(data);
  }
  for (auto& s : streams_) ReadHeader(s);
  PingTick();
  io_thread_ = std::thread([this] { io_.run(); });
  return Status::Ok();
}

void ClientSession::ReadHeader(std::shared_ptr<Stream> stream) {
  asio::async_read(
      stream->socket, asio::buffer(stream->header),
      [this, stream](boost::system::error_code ec, std::size_t n) {
        if (closed_) return;
        if (ec) return Fail(ec == asio::error::eof ? "server closed the connection" : ec.message());
        rx_bytes_ += n;
        auto h = proto::DecodeHeader(stream->header.data(), n, options_.max_incoming_bytes);
        if (!h.ok()) return Fail("protocol error: " + h.status().message());
        stream->payload.resize(h->payload_bytes);
        const proto::MessageType type = h->type;
        asio::async_read(stream->socket, asio::buffer(stream->payload),
                         [this, stream, type](boost::system::error_code ec2, std::size_t m) {
                           if (closed_) return;
                           if (ec2) return Fail("server closed mid-message: " + ec2.message());
                           rx_bytes_ += m;
                           auto message = proto::DecodePayload(type, stream->payload.data(),
                                                               stream->payload.size());
                           if (!message.ok())
                             return Fail("protocol error: " + message.status().message());
                           OnMessage(std::move(message).value());
                           if (!closed_) ReadHeader(stream);
                         });
      });
}

void ClientSession::OnMessage(proto::Message message) {
  if (auto* chunk = std::get_if<proto::RegionChunk>(&message)) {
    assembler_->Add(std::move(*chunk), SteadyNowMicros());
    return;
  }
  if (auto* pong = std::get_if<proto::Pong>(&message)) {
    const std::int64_t now = SteadyNowMicros();
    const std::int64_t rtt =
        (now - pong->client_time_us) - (pong->server_send_us - pong->server_receive_us);
    if (rtt >= 0 && rtt < best_rtt_us_) {
      best_rtt_us_ = rtt;
      clock_offset_us_ =
          ((pong->server_receive_us - pong->client_time_us) + (pong->server_send_us - now)) / 2;
    }
    return;
  }
  if (auto* bye = std::get_if<proto::Bye>(&message)) return Fail("server said bye: " + bye->reason);
  Fail(std::string("unexpected ") + proto::MessageTypeToString(proto::TypeOf(message)));
}

void ClientSession::SendOnControl(const proto::Message& message) {
  if (closed_ || streams_.empty()) return;
  std::vector<std::uint8_t> bytes;
  proto::EncodeMessage(message, &bytes);
  // Gaze is latest-wins: never let more than a few control messages queue up.
  if (write_queue_.size() > 8) write_queue_.pop_front();
  write_queue_.push_back(std::move(bytes));
  if (!writing_) WriteNext();
}

void ClientSession::WriteNext() {
  if (write_queue_.empty() || closed_) {
    writing_ = false;
    if (closing_) Fail("closed by the client");
    return;
  }
  writing_ = true;
  auto bytes = std::make_shared<std::vector<std::uint8_t>>(std::move(write_queue_.front()));
  write_queue_.pop_front();
  asio::async_write(streams_[0]->socket, asio::buffer(*bytes),
                    [this, bytes](boost::system::error_code ec, std::size_t n) {
                      if (ec) return Fail("send failed: " + ec.message());
                      tx_bytes_ += n;
                      WriteNext();
                    });
}

void ClientSession::StartGaze(const GazeSource* gaze) {
  asio::post(io_, [this, gaze] {
    gaze_ = gaze;
    gaze_start_us_ = SteadyNowMicros();
    GazeTick();
  });
}

void ClientSession::GazeTick() {
  if (closed_ || closing_ || gaze_ == nullptr) return;
  const std::int64_t now = SteadyNowMicros();
  const GazeSample s = gaze_->Sample((now - gaze_start_us_) * 1e-6);
  proto::Gaze g;
  g.client_time_us = now;
  g.sequence = ++gaze_sequence_;
  for (int i = 0; i < 3; ++i) g.origin[i] = s.origin_m[i], g.direction[i] = s.direction[i];
  const Eigen::Matrix4f m = s.T_world_head.matrix();
  for (int i = 0; i < 16; ++i) g.head_pose[i] = m(i / 4, i % 4);
  SendOnControl(g);
  ++gaze_sent_;
  gaze_timer_.expires_after(
      std::chrono::microseconds(static_cast<std::int64_t>(1e6 / options_.gaze_rate_hz)));
  gaze_timer_.async_wait([this](boost::system::error_code ec) {
    if (!ec) GazeTick();
  });
}

void ClientSession::PingTick() {
  if (closed_ || closing_) return;
  SendOnControl(proto::Ping{SteadyNowMicros(), ++ping_sequence_});
  ping_timer_.expires_after(
      std::chrono::microseconds(static_cast<std::int64_t>(options_.ping_interval_s * 1e6)));
  ping_timer_.async_wait([this](boost::system::error_code ec) {
    if (!ec) PingTick();
  });
}

void ClientSession::SetCondition(const std::string& condition) {
  asio::post(io_, [this, condition] { SendOnControl(proto::SetCondition{condition}); });
}

void ClientSession::Fail(const std::string& reason) {
  if (closed_.exchange(true)) return;
  {
    std::lock_guard<std::mutex> lock(reason_mutex_);
    close_reason_ = reason;
  }
  boost::system::error_code ec;
  gaze_timer_.cancel();
  ping_timer_.cancel();
  for (auto& s : streams_) {
    s->socket.shutdown(tcp::socket::shutdown_both, ec);
    s->socket.close(ec);
  }
  assembler_->Interrupt();
}

void ClientSession::Close() {
  if (io_thread_.joinable() && !closed_) {
    asio::post(io_, [this] {
      if (closed_ || streams_.empty()) return;
      // Bye goes out after whatever is queued; WriteNext closes once the queue drains.
      gaze_timer_.cancel();
      ping_timer_.cancel();
      SendOnControl(proto::Bye{"client finished"});
      closing_ = true;
      if (!writing_) Fail("closed by the client");
    });
    for (int i = 0; i < 200 && !closed_; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  } else if (!io_thread_.joinable()) {
    Fail("closed by the client");  // never connected: no io thread touches the sockets
  }
  io_.stop();
  if (io_thread_.joinable() && io_thread_.get_id() != std::this_thread::get_id()) io_thread_.join();
}

std::string ClientSession::close_reason() const {
  std::lock_guard<std::mutex> lock(reason_mutex_);
  return close_reason_;
}

}  // namespace fr
