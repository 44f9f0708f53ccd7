#include "user_client/client_session.h"

#include <algorithm>
#include <array>
#include <cstdio>

#include <openssl/ssl.h>
#include <boost/asio/ssl/host_name_verification.hpp>

#include "core/clock.h"
#include "core/saturating.h"
#include "net/address.h"
#include "net/byte_stream.h"
#include "net/tls.h"

namespace fr {
namespace asio = boost::asio;
using asio::ip::tcp;

namespace {

constexpr std::size_t kMaxQueuedControl = 256;
constexpr std::size_t kMaxQueuedReceipts = 16;
constexpr std::size_t kMaxArrivals = 16;
constexpr std::size_t kGazeTimeRing = 1024;
// Welcome and Bye are small; nothing larger is read before the session is established.
constexpr std::uint32_t kMaxHandshakeBytes = 1u << 16;

bool LooksLikeTls(const std::uint8_t* b) {
  // A TLS record: content type 20..23 (alert 21, handshake 22) and major version 3.
  return b[0] >= 20 && b[0] <= 23 && b[1] == 3;
}

std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g s", s);
  return text;
}

}  // namespace

struct ClientSession::Stream {
  explicit Stream(net::ByteStream s) : stream(std::move(s)) {}
  net::ByteStream stream;
  std::array<std::uint8_t, proto::kHeaderBytes> header{};  // the handshake's exact reads
  proto::MessageParser parser;                             // every message after it
  std::int64_t message_rx_us = 0;  // when the first bytes of the next message arrived
};

Status ClientSessionOptions::Validate() const {
  if (!(gaze_rate_hz >= 1.0 && gaze_rate_hz <= 2000.0))
    return InvalidArgumentError("gaze rate must be in [1, 2000] Hz");
  if (!(ping_interval_s > 0.0)) return InvalidArgumentError("ping interval must be > 0 s");
  if (!(connect_timeout_s > 0.0)) return InvalidArgumentError("connect timeout must be > 0 s");
  if (max_incoming_bytes < (16u << 10) || max_incoming_bytes > proto::kMaxPayloadBytes)
    return InvalidArgumentError("max message size must be in [16 KiB, 64 MiB]");
  if (max_buffered_bytes < (1u << 20)) return InvalidArgumentError("buffer bound must be >= 1 MiB");
  if (max_data_streams < 1) return InvalidArgumentError("max_data_streams must be >= 1");
  if (!(fovea_margin_deg >= 0.0 && fovea_margin_deg <= proto::kMaxGazeUncertaintyDeg)) {
    return InvalidArgumentError("fovea margin must be in [0, " +
                                std::to_string(proto::kMaxGazeUncertaintyDeg) + "] degrees");
  }
  return Status::Ok();
}

ClientSession::ClientSession(const ClientSessionOptions& options, FrameAssembler* assembler)
    : options_(options),
      assembler_(assembler),
      gaze_timer_(io_),
      ping_timer_(io_),
      write_grace_timer_(io_),
      predictor_(options.gaze_prediction, [&options] {
        gaze::PredictorOptions p;
        p.fovea_margin_deg = options.fovea_margin_deg;
        p.latency_margin = options.latency_margin;
        return p;
      }()) {
  options_.hello.max_message_bytes = options_.max_incoming_bytes;
}

ClientSession::~ClientSession() {
  Close();
  if (io_thread_.joinable()) io_thread_.join();
}

Status ClientSession::RunUntil(const std::function<bool()>& done,
                               std::chrono::steady_clock::time_point deadline,
                               const std::string& what) {
  io_.restart();
  while (!done()) {
    if (io_.run_one_until(deadline) == 0 && !done()) {
      for (auto& s : streams_) s->stream.Close();
      io_.restart();
      io_.poll();  // the aborted operations' handlers
      return UnavailableError(what + ": no answer within " + Seconds(options_.connect_timeout_s) +
                              " (connect timeout)");
    }
  }
  return Status::Ok();
}

Status ClientSession::ConnectStream(const std::shared_ptr<Stream>& stream,
                                    const tcp::resolver::results_type& endpoints,
                                    std::chrono::steady_clock::time_point deadline) {
  const std::string where = options_.host + ":" + std::to_string(options_.port);
  std::optional<boost::system::error_code> result;
  asio::async_connect(stream->stream.lowest_layer(), endpoints,
                      [&](boost::system::error_code ec, const tcp::endpoint&) { result = ec; });
  FR_RETURN_IF_ERROR(RunUntil([&] { return result.has_value(); }, deadline, "connect to " + where));
  if (*result) return UnavailableError("connect to " + where + ": " + result->message());
  boost::system::error_code ec;
  stream->stream.lowest_layer().set_option(tcp::no_delay(true), ec);
  if (auto* tls = stream->stream.tls()) {
    boost::system::error_code ip_ec;
    (void)asio::ip::make_address(options_.host, ip_ec);
    // SNI. SSL_set_tlsext_host_name is a macro with a C cast; this is its expansion.
    if (ip_ec) {
      SSL_ctrl(tls->native_handle(), SSL_CTRL_SET_TLSEXT_HOSTNAME, TLSEXT_NAMETYPE_host_name,
               const_cast<char*>(options_.host.c_str()));
    }
    tls->set_verify_callback(asio::ssl::host_name_verification(options_.host));
    result.reset();
    stream->stream.async_handshake(asio::ssl::stream_base::client,
                                   [&](boost::system::error_code e) { result = e; });
    FR_RETURN_IF_ERROR(
        RunUntil([&] { return result.has_value(); }, deadline, "TLS handshake with " + where));
    if (*result) {
      return UnavailableError("TLS handshake with " + where +
                              " failed: " + net::DescribeTlsError(*result) +
                              " (a server without TLS, or a certificate the CA does not sign "
                              "for this host?)");
    }
  }
  return Status::Ok();
}

Status ClientSession::WriteHandshakeMessage(const std::shared_ptr<Stream>& stream,
                                            const proto::Message& m,
                                            std::chrono::steady_clock::time_point deadline) {
  std::vector<std::uint8_t> bytes;
  proto::EncodeMessage(m, &bytes);
  std::optional<boost::system::error_code> result;
  asio::async_write(stream->stream, asio::buffer(bytes),
                    [&](boost::system::error_code ec, std::size_t n) {
                      tx_bytes_ += n;
                      result = ec;
                    });
  const std::string what = std::string("send ") + proto::MessageTypeToString(proto::TypeOf(m));
  FR_RETURN_IF_ERROR(RunUntil([&] { return result.has_value(); }, deadline, what));
  if (*result) return IoError(what + ": " + result->message());
  return Status::Ok();
}

Status ClientSession::ReadHandshakeMessage(const std::shared_ptr<Stream>& stream,
                                           std::chrono::steady_clock::time_point deadline,
                                           proto::Message* out) {
  std::optional<boost::system::error_code> result;
  std::size_t header_bytes = 0;
  asio::async_read(stream->stream, asio::buffer(stream->header),
                   [&](boost::system::error_code ec, std::size_t n) {
                     rx_bytes_ += n;
                     header_bytes = n;
                     result = ec;
                   });
  FR_RETURN_IF_ERROR(RunUntil([&] { return result.has_value(); }, deadline, "the server's answer"));
  // A TLS server answers a plain Hello with an alert record (7 bytes, shorter than a header)
  // and closes: what arrived says which.
  if (!stream->stream.is_tls() && header_bytes >= 2 && LooksLikeTls(stream->header.data())) {
    return UnavailableError("the server answered with TLS: connect with --tls");
  }
  if (*result) {
    return UnavailableError("reading the server's answer: " + result->message() +
                            (stream->stream.is_tls()
                                 ? std::string()
                                 : std::string(" (if the server uses TLS, connect with --tls)")));
  }
  FR_ASSIGN_OR_RETURN(
      const proto::Header h,
      proto::DecodeHeader(stream->header.data(), stream->header.size(),
                          std::min(options_.max_incoming_bytes, kMaxHandshakeBytes)));
  std::vector<std::uint8_t> payload(h.payload_bytes);
  result.reset();
  asio::async_read(stream->stream, asio::buffer(payload),
                   [&](boost::system::error_code ec, std::size_t n) {
                     rx_bytes_ += n;
                     result = ec;
                   });
  FR_RETURN_IF_ERROR(RunUntil([&] { return result.has_value(); }, deadline, "the server's answer"));
  if (*result) return UnavailableError("reading the server's answer: " + result->message());
  FR_ASSIGN_OR_RETURN(*out, proto::DecodePayload(h.type, payload.data(), payload.size()));
  return Status::Ok();
}

Status ClientSession::Connect() {
  FR_RETURN_IF_ERROR(options_.Validate());
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::microseconds(static_cast<std::int64_t>(options_.connect_timeout_s * 1e6));
  tcp::resolver resolver(io_);
  std::optional<boost::system::error_code> resolved;
  tcp::resolver::results_type endpoints;
  resolver.async_resolve(options_.host, std::to_string(options_.port),
                         [&](boost::system::error_code ec, tcp::resolver::results_type r) {
                           resolved = ec;
                           endpoints = std::move(r);
                         });
  FR_RETURN_IF_ERROR(
      RunUntil([&] { return resolved.has_value(); }, deadline, "resolve " + options_.host));
  if (*resolved) return UnavailableError("resolve " + options_.host + ": " + resolved->message());
  auto make_stream = [&] {
    tcp::socket socket(io_);
    auto s =
        std::make_shared<Stream>(options_.tls ? net::ByteStream(std::move(socket), options_.tls)
                                              : net::ByteStream(std::move(socket)));
    streams_.push_back(s);
    return s;
  };
  auto control = make_stream();
  FR_RETURN_IF_ERROR(ConnectStream(control, endpoints, deadline));
  if (!options_.tls && !options_.hello.auth_token.empty()) {
    // A token sent in clear is the token of whoever is on the path (a proxy in front of a TLS
    // server read it): it leaves in clear only to this machine.
    boost::system::error_code ec;
    const auto peer = control->stream.lowest_layer().remote_endpoint(ec);
    const std::string address = ec ? std::string("unknown") : peer.address().to_string();
    if (ec || !net::IsLoopbackAddress(address)) {
      return InvalidArgumentError("refusing to send the auth token in clear to " + address +
                                  ": connect with --tls (and --tls-ca) to send a token over a "
                                  "network");
    }
  }
  FR_RETURN_IF_ERROR(WriteHandshakeMessage(control, options_.hello, deadline));
  proto::Message answer;
  FR_RETURN_IF_ERROR(ReadHandshakeMessage(control, deadline, &answer));
  if (auto* bye = std::get_if<proto::Bye>(&answer)) {
    end_ = {true, bye->code, bye->reason};
    return UnavailableError("server refused the session: " + bye->reason);
  }
  auto* welcome = std::get_if<proto::Welcome>(&answer);
  if (welcome == nullptr) {
    return MalformedError(std::string("expected Welcome, got ") +
                          proto::MessageTypeToString(proto::TypeOf(answer)));
  }
  const bool parallel = options_.hello.stream_mode == proto::StreamMode::kParallel;
  const int allowed =
      !parallel ? 0
                : (options_.hello.parallel_streams > 0
                       ? std::min<int>(options_.hello.parallel_streams, options_.max_data_streams)
                       : options_.max_data_streams);
  if (welcome->stream_count > allowed || (parallel && welcome->stream_count == 0)) {
    return MalformedError("Welcome: stream_count " + std::to_string(welcome->stream_count) +
                          " (this client accepts " + std::to_string(parallel ? 1 : 0) + ".." +
                          std::to_string(allowed) + ")");
  }
  welcome_ = *welcome;
  for (std::uint8_t i = 1; i <= welcome_.stream_count; ++i) {
    auto data = make_stream();
    FR_RETURN_IF_ERROR(ConnectStream(data, endpoints, deadline));
    FR_RETURN_IF_ERROR(WriteHandshakeMessage(
        data, proto::StreamJoin{welcome_.session_id, i, welcome_.join_secret}, deadline));
  }
  io_.restart();
  for (auto& s : streams_) {
    s->parser.set_max_payload_bytes(options_.max_incoming_bytes);
    ReadSome(s);
  }
  PingTick();
  io_thread_ = std::thread([this] { io_.run(); });
  return Status::Ok();
}

void ClientSession::ReadSome(std::shared_ptr<Stream> stream) {
  // The parser's buffer is this stream's share of the receive bound.
  const std::size_t held = stream->parser.capacity();
  const proto::MessageParser::Space space = stream->parser.FreeSpace();
  buffered_bytes_ = buffered_bytes_ - held + stream->parser.capacity();
  if (buffered_bytes_ > options_.max_buffered_bytes) {
    return Fail("the server's messages exceed this client's " +
                std::to_string(options_.max_buffered_bytes) + "-byte receive bound");
  }
  stream->stream.async_read_some(
      asio::buffer(space.data, space.size),
      [this, stream](boost::system::error_code ec, std::size_t n) {
        if (closed_) return;
        rx_bytes_ += n;
        if (ec) {
          if (stream->parser.buffered() > 0)
            return Fail("server closed mid-message: " + ec.message());
          return Fail(ec == asio::error::eof ? "server closed the connection" : ec.message());
        }
        const std::int64_t now = SteadyNowMicros();
        if (stream->parser.buffered() == 0) stream->message_rx_us = now;
        stream->parser.Commit(n);
        while (true) {
          auto message = stream->parser.Next();
          if (!message.ok()) {
            if (message.status().code() == StatusCode::kOutOfRange) break;
            return Fail("protocol error: " + message.status().message());
          }
          // A message's first bytes arrived with the read that completed the one before it.
          const std::int64_t first_rx_us = stream->message_rx_us;
          stream->message_rx_us = now;
          OnMessage(std::move(message).value(), first_rx_us, stream->parser.last_wire_bytes());
          if (closed_) return;
        }
        ReadSome(stream);
      });
}

void ClientSession::OnMessage(proto::Message message, std::int64_t header_rx_us,
                              std::size_t wire_bytes) {
  if (auto* chunk = std::get_if<proto::RegionChunk>(&message)) {
    const std::int64_t now = SteadyNowMicros();
    NoteArrival(*chunk, header_rx_us, now, wire_bytes);
    const Status added = assembler_->Add(std::move(*chunk), now);
    if (!added.ok()) Fail("protocol error: " + added.message());
    return;
  }
  if (auto* pong = std::get_if<proto::Pong>(&message)) {
    // Every time in a Pong is the server's word (client_time_us is only echoed): a sample
    // counts when it is consistent with this clock — sent by this client at most a minute ago,
    // served in no negative time — and is computed with saturating arithmetic.
    const std::int64_t now = SteadyNowMicros();
    const std::int64_t age = SaturatingSub(now, pong->client_time_us);
    const std::int64_t served = SaturatingSub(pong->server_send_us, pong->server_receive_us);
    const std::int64_t rtt = SaturatingSub(age, served);
    if (age >= 0 && age <= 60'000'000 && served >= 0 && rtt >= 0 && rtt < best_rtt_us_) {
      best_rtt_us_ = rtt;
      clock_offset_us_ = SaturatingAdd(SaturatingSub(pong->server_receive_us, pong->client_time_us),
                                       SaturatingSub(pong->server_send_us, now)) /
                         2;
    }
    return;
  }
  if (auto* bye = std::get_if<proto::Bye>(&message)) {
    {
      std::lock_guard<std::mutex> lock(reason_mutex_);
      end_ = {true, bye->code, bye->reason};
    }
    return Fail("server said bye (" + std::string(proto::ByeCodeToString(bye->code)) +
                "): " + bye->reason);
  }
  Fail(std::string("unexpected ") + proto::MessageTypeToString(proto::TypeOf(message)));
}

void ClientSession::NoteArrival(const proto::RegionChunk& chunk, std::int64_t first_rx_us,
                                std::int64_t last_rx_us, std::size_t wire_bytes) {
  // Frames older than this chunk's and still incomplete were superseded: report them now.
  for (auto it = arrivals_.begin(); it != arrivals_.end() && it->first < chunk.frame_id;) {
    SendReceipt(it->first, it->second);
    it = arrivals_.erase(it);
  }
  if (arrivals_.size() >= kMaxArrivals && arrivals_.count(chunk.frame_id) == 0) return;
  FrameArrival& a = arrivals_[chunk.frame_id];
  if (a.chunks == 0) a.first_rx_us = first_rx_us;
  a.first_rx_us = std::min(a.first_rx_us, first_rx_us);
  a.last_rx_us = std::max(a.last_rx_us, last_rx_us);
  a.bytes += static_cast<std::uint32_t>(std::min<std::size_t>(wire_bytes, UINT32_MAX - a.bytes));
  ++a.chunks;
  a.count = chunk.region_count;
  if (a.chunks >= a.count) {
    SendReceipt(chunk.frame_id, a);
    arrivals_.erase(chunk.frame_id);
  }
}

void ClientSession::SendReceipt(std::uint64_t frame_id, const FrameArrival& a) {
  proto::FrameReceipt r;
  r.frame_id = frame_id;
  r.bytes = a.bytes;
  r.chunks_received = std::min(a.chunks, a.count);
  r.chunk_count = a.count;
  r.client_processing_ms = std::clamp(processing_ms_.load(), 0.0f, 60000.0f);
  if (has_clock_offset()) {
    r.first_rx_server_us = SaturatingAdd(a.first_rx_us, clock_offset_us_);
    r.complete_server_us = SaturatingAdd(a.last_rx_us, clock_offset_us_);
  }
  ++receipts_sent_;
  SendOnControl(r, WriteClass::kReceipt);
}

void ClientSession::SendOnControl(const proto::Message& message, WriteClass cls) {
  if (closed_ || streams_.empty() || write_failed_) return;
  std::vector<std::uint8_t> bytes;
  proto::EncodeMessage(message, &bytes);
  // Gaze and Ping are latest-wins: a waiting one is replaced. Receipts keep the newest few.
  if (cls == WriteClass::kGaze || cls == WriteClass::kPing) {
    write_queue_.erase(std::remove_if(write_queue_.begin(), write_queue_.end(),
                                      [&](const Queued& q) { return q.cls == cls; }),
                       write_queue_.end());
  } else if (cls == WriteClass::kReceipt) {
    const auto receipts =
        std::count_if(write_queue_.begin(), write_queue_.end(),
                      [](const Queued& q) { return q.cls == WriteClass::kReceipt; });
    if (static_cast<std::size_t>(receipts) >= kMaxQueuedReceipts) {
      write_queue_.erase(
          std::find_if(write_queue_.begin(), write_queue_.end(),
                       [](const Queued& q) { return q.cls == WriteClass::kReceipt; }));
    }
  }
  if (write_queue_.size() >= kMaxQueuedControl) {
    return Fail("the server does not read its control connection (" +
                std::to_string(write_queue_.size()) + " messages queued)");
  }
  write_queue_.push_back({std::move(bytes), cls});
  if (!writing_) WriteNext();
}

void ClientSession::WriteNext() {
  if (write_queue_.empty() || closed_) {
    writing_ = false;
    if (closing_) Fail("closed by the client");
    return;
  }
  writing_ = true;
  auto bytes = std::make_shared<std::vector<std::uint8_t>>(std::move(write_queue_.front().bytes));
  write_queue_.pop_front();
  asio::async_write(streams_[0]->stream, asio::buffer(*bytes),
                    [this, bytes](boost::system::error_code ec, std::size_t n) {
                      if (closed_) return;
                      if (ec) return OnWriteFailed(ec.message());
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
  const double t_s = (now - gaze_start_us_) * 1e-6;
  const GazeSample s = gaze_->Sample(t_s);
  proto::Gaze g;
  g.client_time_us = now;
  g.sequence = ++gaze_sequence_;
  Eigen::Isometry3f head = s.T_world_head;
  Eigen::Vector3f direction = s.direction, origin = s.origin_m;
  // The horizon: the measured gaze-to-photon latency, else the round trip and one frame.
  double horizon_s = prediction_horizon_s_;
  if (!(horizon_s >= 0.0))
    horizon_s = (has_clock_offset() ? best_rtt_ms() * 1e-3 : 0.0) + 1.0 / 30.0;
  horizon_s = std::clamp(horizon_s, 0.0, 0.5);
  // The gaze is predicted in the world frame, where the frame is foveated: while the head
  // turns, the vestibulo-ocular reflex holds the world gaze still although the eye turns in
  // the head. The head pose is extrapolated on its own (the rendering and the eye position).
  // `none` observes too: it holds the newest sample, with the fovea margin as its uncertainty.
  predictor_.Observe(t_s, s.direction);
  const gaze::GazePrediction p = predictor_.Predict(t_s + horizon_s);
  const float uncertainty =
      static_cast<float>(std::min<double>(p.uncertainty_deg, proto::kMaxGazeUncertaintyDeg));
  if (options_.gaze_prediction != gaze::PredictionMethod::kNone) {
    if (last_head_ && t_s > last_head_t_s_) {
      head =
          gaze::ExtrapolatePose(*last_head_, last_head_t_s_, s.T_world_head, t_s, t_s + horizon_s);
    }
    last_head_ = s.T_world_head;
    last_head_t_s_ = t_s;
    direction = p.direction;
    origin = head * (s.T_world_head.inverse() * s.origin_m);
    g.target_time_us = now + static_cast<std::int64_t>(horizon_s * 1e6);
  }
  g.uncertainty_deg = uncertainty;
  for (int i = 0; i < 3; ++i) g.origin[i] = origin[i], g.direction[i] = direction[i];
  const Eigen::Matrix4f m = head.matrix();
  for (int i = 0; i < 16; ++i) g.head_pose[i] = m(i / 4, i % 4);
  {
    std::lock_guard<std::mutex> lock(gaze_sent_mutex_);
    if (gaze_ring_.size() < kGazeTimeRing) gaze_ring_.resize(kGazeTimeRing);
    gaze_ring_[g.sequence % kGazeTimeRing] = {g.sequence, now, direction, uncertainty};
  }
  SendOnControl(g, WriteClass::kGaze);
  ++gaze_sent_;
  gaze_timer_.expires_after(
      std::chrono::microseconds(static_cast<std::int64_t>(1e6 / options_.gaze_rate_hz)));
  gaze_timer_.async_wait([this](boost::system::error_code ec) {
    if (!ec) GazeTick();
  });
}

std::optional<ClientSession::SentGaze> ClientSession::GazeSent(std::uint32_t sequence) const {
  std::lock_guard<std::mutex> lock(gaze_sent_mutex_);
  if (sequence == 0 || gaze_ring_.empty()) return std::nullopt;
  const SentGaze& e = gaze_ring_[sequence % kGazeTimeRing];
  if (e.sequence != sequence) return std::nullopt;
  return e;
}

void ClientSession::PingTick() {
  if (closed_ || closing_) return;
  SendOnControl(proto::Ping{SteadyNowMicros(), ++ping_sequence_}, WriteClass::kPing);
  ping_timer_.expires_after(
      std::chrono::microseconds(static_cast<std::int64_t>(options_.ping_interval_s * 1e6)));
  ping_timer_.async_wait([this](boost::system::error_code ec) {
    if (!ec) PingTick();
  });
}

void ClientSession::SetCondition(const std::string& condition) {
  asio::post(io_, [this, condition] {
    SendOnControl(proto::SetCondition{condition}, WriteClass::kAlways);
  });
}

void ClientSession::SetObjectFilter(const proto::ObjectFilter& filter) {
  asio::post(io_, [this, filter] { SendOnControl(filter, WriteClass::kAlways); });
}

void ClientSession::RequestMapResync(std::uint32_t last_sequence) {
  asio::post(io_, [this, last_sequence] {
    SendOnControl(proto::MapResync{last_sequence}, WriteClass::kAlways);
  });
}

void ClientSession::OnWriteFailed(const std::string& error) {
  if (closing_) return Fail("closed by the client");  // our own Bye could not go out: done
  // A server that ends the session sends Bye and closes; a Gaze written in between fails
  // (EPIPE) although the Bye is already in the receive buffer. The reader decides how the
  // session ended: it gets the Bye, or the end of the connection. Nothing more is written, and
  // if the reader learns nothing within a second the send error ends the session.
  write_failed_ = true;
  writing_ = false;
  write_queue_.clear();
  gaze_timer_.cancel();
  ping_timer_.cancel();
  write_grace_timer_.expires_after(std::chrono::seconds(1));
  write_grace_timer_.async_wait([this, error](boost::system::error_code ec) {
    if (!ec) Fail("send failed: " + error);
  });
}

void ClientSession::Fail(const std::string& reason) {
  if (closed_.exchange(true)) return;
  {
    std::lock_guard<std::mutex> lock(reason_mutex_);
    if (end_.reason.empty()) end_.reason = reason;
    if (!end_.by_server) end_.reason = reason;
  }
  gaze_timer_.cancel();
  ping_timer_.cancel();
  write_grace_timer_.cancel();
  for (auto& s : streams_) s->stream.Close();
  assembler_->Interrupt();
}

void ClientSession::Close() {
  if (io_thread_.joinable() && !closed_) {
    asio::post(io_, [this] {
      if (closed_ || streams_.empty()) return;
      // Bye goes out after whatever is queued; WriteNext closes once the queue drains.
      gaze_timer_.cancel();
      ping_timer_.cancel();
      SendOnControl(proto::Bye{proto::ByeCode::kClientFinished, "client finished"},
                    WriteClass::kAlways);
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
  if (end_.by_server) {
    return "server said bye (" + std::string(proto::ByeCodeToString(end_.code)) +
           "): " + end_.reason;
  }
  return end_.reason;
}

SessionEnd ClientSession::end() const {
  std::lock_guard<std::mutex> lock(reason_mutex_);
  return end_;
}

double ClientSession::best_rtt_ms() const {
  const std::int64_t rtt = best_rtt_us_;
  return rtt == INT64_MAX ? 0.0 : rtt / 1000.0;
}

}  // namespace fr
