#include "remote_server/streaming/session.h"

#include <cstdio>

#include "core/clock.h"
#include "core/log.h"
#include "core/visual_field.h"
#include "net/secrets.h"
#include "remote_server/streaming/stream_server.h"

namespace fr {
namespace asio = boost::asio;

namespace {

constexpr std::size_t kMaxLinkEvents = 256;
constexpr std::size_t kMaxSendQueueSamples = 100'000;
// TCP_INFO is sampled this often while an `auto` session has a frame in flight.
constexpr auto kLinkPollInterval = std::chrono::milliseconds(5);

foveation::Gaze ToGaze(const proto::Gaze& g) {
  foveation::Gaze out;
  out.origin_m = Eigen::Vector3f(g.origin[0], g.origin[1], g.origin[2]);
  out.direction = Eigen::Vector3f(g.direction[0], g.direction[1], g.direction[2]).normalized();
  out.uncertainty_deg = g.uncertainty_deg;  // the fovea widens by it (docs/gaze.md)
  return out;
}

std::vector<foveation::RegionObservation> Observations(const EncodedFrame& frame) {
  std::vector<foveation::RegionObservation> out;
  for (const auto& r : frame.regions) {
    out.push_back(
        {r.region, r.points_in, r.points_out, r.voxel_size_m, r.keep_fraction, r.payload_bytes});
  }
  return out;
}

// What the pipeline thread needs, copied so that it never touches the Session or the server.
struct PipelineContext {
  std::uint64_t session_id = 0;
  SceneProducer* producer = nullptr;
  asio::io_context* io = nullptr;
  FrameEncoderOptions encoder;
  int threads = 2;
  RateControllerOptions rate_control;
  std::function<void(std::uint64_t)> before_encode;
  std::uint32_t max_message_bytes = proto::kMaxPayloadBytes;
  double target_latency_s = 0.1;
  double fx = 0.0;  // the source's focal length, pixels
  DeltaMapOptions delta_map;
  std::shared_ptr<BlockEncodeCache> block_cache;
};

}  // namespace

Session::Session(StreamServer* server, std::uint64_t id, std::shared_ptr<Connection> control,
                 const proto::Hello& hello, NewSession plan, const proto::JoinSecret& secret)
    : server_(server),
      id_(id),
      hello_(hello),
      plan_(std::move(plan)),
      secret_(secret),
      client_label_(net::SanitizeForLog(hello.client_name)),
      join_timer_(server->io()),
      link_timer_(server->io()),
      lifetime_timer_(server->io()),
      inputs_(std::make_shared<Inputs>()) {
  inputs_->condition = plan_.condition;
  inputs_->filter = plan_.filter;
  inputs_->adaptive = plan_.condition.adaptive;
  connections_.resize(1 + plan_.data_streams);
  connections_[0] = std::move(control);
}

Session::~Session() {
  inputs_->stop = true;
  inputs_->ready_cv.notify_all();
  inputs_->dispatched_cv.notify_all();
  if (pipeline_.joinable()) server_->Reap(std::move(pipeline_));
}

void Session::Start() {
  started_us_ = SteadyNowMicros();
  std::weak_ptr<Session> weak = weak_from_this();
  Connection& control = *connections_[0];
  control.set_max_incoming_bytes(server_->options().max_incoming_bytes);
  control.Start(
      [weak](proto::Message m) {
        if (auto s = weak.lock()) s->OnControlMessage(std::move(m));
      },
      [weak](const std::string& reason) {
        if (auto s = weak.lock()) s->Close(proto::ByeCode::kProtocolError, reason);
      });
  const SourceInfo& info = server_->producer()->source_info();
  proto::Welcome welcome;
  welcome.session_id = id_;
  welcome.server_info = "remote_server foveated_remote 0.1 (" + info.kind + ")";
  welcome.server_time_us = SteadyNowMicros();
  welcome.width = static_cast<std::uint32_t>(info.intrinsics.width);
  welcome.height = static_cast<std::uint32_t>(info.intrinsics.height);
  welcome.fx = static_cast<float>(info.intrinsics.fx);
  welcome.fy = static_cast<float>(info.intrinsics.fy);
  welcome.cx = static_cast<float>(info.intrinsics.cx);
  welcome.cy = static_cast<float>(info.intrinsics.cy);
  if (std::optional<Eigen::Isometry3d> view = server_->producer()->first_pose()) {
    const Eigen::Matrix4d m = view->matrix();
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) welcome.initial_view[r * 4 + c] = static_cast<float>(m(r, c));
    }
  }
  welcome.condition = plan_.condition.name;
  welcome.stream_count = plan_.data_streams;
  for (const auto& c : foveation::ThesisConditions()) {
    welcome.conditions.push_back(
        {c.name, std::vector<float>(c.bounds_deg.begin(), c.bounds_deg.end())});
  }
  welcome.conditions.push_back({"continuous", {static_cast<float>(kFoveaBoundDeg)}});
  welcome.conditions.push_back(
      {"auto",
       {static_cast<float>(kFoveaBoundDeg), static_cast<float>(kParafoveaBoundDeg),
        static_cast<float>(kPerifoveaBoundDeg), static_cast<float>(kNearPeripheralBoundDeg),
        static_cast<float>(kMidPeripheralBoundDeg)}});
  welcome.join_secret = secret_;
  control.SendMessage(welcome);
  if (const double lifetime_s = server_->options().max_session_s; lifetime_s > 0) {
    lifetime_timer_.expires_after(
        std::chrono::microseconds(static_cast<std::int64_t>(lifetime_s * 1e6)));
    lifetime_timer_.async_wait([weak, lifetime_s](boost::system::error_code ec) {
      auto s = weak.lock();
      if (ec || !s) return;
      char text[96];
      std::snprintf(text, sizeof(text), "the session reached its %.0f s lifetime: reconnect",
                    lifetime_s);
      s->Close(proto::ByeCode::kTimeout, text);
    });
  }
  if (plan_.data_streams > 0) {
    join_timer_.expires_after(std::chrono::microseconds(
        static_cast<std::int64_t>(server_->options().hello_timeout_s * 1e6)));
    join_timer_.async_wait([weak](boost::system::error_code ec) {
      auto s = weak.lock();
      if (!ec && s && !s->closed_) {
        bool ready;
        {
          std::lock_guard<std::mutex> lock(s->inputs_->mutex);
          ready = s->inputs_->ready;
        }
        if (!ready) {
          s->Close(proto::ByeCode::kTimeout, "parallel data streams did not all join in time");
        }
      }
    });
  } else {
    SetReady();
  }

  PipelineContext ctx;
  ctx.session_id = id_;
  ctx.producer = server_->producer();
  ctx.io = &server_->io();
  ctx.encoder = server_->options().encoder;
  ctx.threads = server_->options().pipeline_threads;
  ctx.rate_control = server_->options().rate_control;
  ctx.before_encode = server_->options().before_encode_for_test;
  ctx.max_message_bytes = plan_.max_message_bytes;
  ctx.target_latency_s = plan_.target_latency_s;
  ctx.fx = info.intrinsics.fx;
  ctx.delta_map = server_->options().delta_map;
  ctx.block_cache = server_->block_cache();
  pipeline_ = std::thread([ctx, inputs = inputs_, weak] {
    ParallelExecutor pool(static_cast<std::size_t>(ctx.threads));
    FrameEncoder encoder(ctx.encoder, &pool);
    DeltaFrameBuilder delta(ctx.encoder, ctx.delta_map, ctx.block_cache);
    bool last_was_delta = false;
    RateController rate(ctx.rate_control);
    // The byte model's prior: a camera's pixels lie 1/fx apart per metre of depth.
    AdaptivePlanner planner(1.0, ctx.fx > 0 ? 1.0 / ctx.fx : 1.0 / 525.0);
    {  // Frames only once every data stream joined: none are encoded to be dropped.
      std::unique_lock<std::mutex> lock(inputs->mutex);
      inputs->ready_cv.wait(lock, [&] { return inputs->ready || inputs->stop; });
    }
    std::uint64_t last = 0;
    std::int64_t last_capture_us = 0;
    double frame_interval_s = 1.0 / 30.0;   // between the scenes this session sends
    double source_interval_s = 1.0 / 30.0;  // between the scenes the producer publishes
    double processing_s = 0.0;
    while (!inputs->stop) {
      auto scene = ctx.producer->WaitNewer(last, inputs->stop);
      if (!scene) {
        if (!inputs->stop && ctx.producer->finished()) {
          asio::post(*ctx.io, [weak] {
            if (auto s = weak.lock()) {
              s->end_of_stream_ = true;
              s->MaybeFinish();
            }
          });
        }
        break;
      }
      {
        // The previous delta frame must be on its way before the next is made (delta frames are
        // never dropped); then the newest scene is the one to send.
        std::unique_lock<std::mutex> lock(inputs->mutex);
        inputs->dispatched_cv.wait(
            lock, [&] { return inputs->undispatched == 0 || inputs->stop.load(); });
      }
      if (inputs->stop) break;
      if (auto newer = ctx.producer->Latest(); newer && newer->frame_id > scene->frame_id) {
        scene = std::move(newer);
      }
      if (last_capture_us > 0 && scene->capture_time_us > last_capture_us) {
        const double dt = (scene->capture_time_us - last_capture_us) * 1e-6;
        frame_interval_s += 0.1 * (std::clamp(dt, 0.002, 1.0) - frame_interval_s);
        const double per_source_frame = dt / static_cast<double>(scene->frame_id - last);
        source_interval_s += 0.1 * (std::clamp(per_source_frame, 0.002, 1.0) - source_interval_s);
      }
      last = scene->frame_id;
      last_capture_us = scene->capture_time_us;
      EncodeRequest request;
      std::deque<LinkEvent> events;
      bool resync = false;
      {
        std::lock_guard<std::mutex> lock(inputs->mutex);
        resync = inputs->resync;
        inputs->resync = false;
        request.condition = inputs->condition;
        request.filter = inputs->filter;
        if (inputs->gaze) {
          request.gaze = ToGaze(*inputs->gaze);
          request.gaze_sequence = inputs->gaze->sequence;
          request.gaze_client_time_us = inputs->gaze->client_time_us;
        } else if (scene->T_world_camera) {  // until the client speaks: the camera's own view
          request.gaze.origin_m = scene->T_world_camera->translation().cast<float>();
          request.gaze.direction = scene->T_world_camera->linear().col(2).cast<float>();
        }
        events.swap(inputs->link_events);
      }
      for (const LinkEvent& e : events) {
        if (auto* sent = std::get_if<SentEvent>(&e)) {
          rate.OnFrameSent(sent->frame_id, sent->wire_bytes, sent->dispatch_us, sent->written_us);
        } else if (auto* receipt = std::get_if<proto::FrameReceipt>(&e)) {
          rate.OnReceipt(*receipt);
        } else {
          rate.OnTcpSample(std::get<LinkSample>(e));
        }
      }
      request.max_message_bytes = ctx.max_message_bytes;
      if (request.condition.adaptive) {
        // The transfer must fit what the client's latency target leaves after this server's
        // stages (the previous frame's) and the client's decoding and rendering (its receipt).
        const double transfer_limit_s =
            ctx.target_latency_s - processing_s - rate.client_processing_s();
        planner.set_budget_bytes(rate.BudgetBytes(frame_interval_s, transfer_limit_s,
                                                  inputs->queued_frame_bytes.load(), processing_s));
        request.planner = &planner;
        request.rate_estimate_bytes_per_s = static_cast<float>(rate.rate_bytes_per_s());
      }
      if (ctx.before_encode) ctx.before_encode(ctx.session_id);
      if (inputs->stop) break;
      auto frame = std::make_shared<EncodedFrame>();
      const bool use_delta = scene->blocks != nullptr && SupportsDeltaMap(request.condition);
      // Entering delta mode (first frame, or back from a region stream, after which the client
      // emptied its block map) or a resync: the client holds nothing.
      if (use_delta && (!last_was_delta || resync)) delta.Resync();
      last_was_delta = use_delta;
      const Status s =
          use_delta ? delta.Build(*scene, request, ctx.delta_map.max_frame_bytes, frame.get(),
                                  1e3 * ctx.delta_map.encode_share_of_frame * source_interval_s)
                    : encoder.Encode(*scene, request, frame.get());
      if (!s.ok()) {
        const std::string reason = "encoding failed: " + s.message();
        asio::post(*ctx.io, [weak, reason] {
          if (auto session = weak.lock()) session->Close(proto::ByeCode::kInternalError, reason);
        });
        break;
      }
      if (request.condition.adaptive) planner.Observe(Observations(*frame));
      if (!frame->chunks.empty()) {
        const proto::ServerTimings& t = frame->chunks[0].timings;
        // Capture time is stamped after reading and conversion: e2e counts from there on.
        processing_s = (t.partition_ms + t.sampling_ms + t.encoding_ms) * 1e-3;
      }
      if (frame->map_delta) {
        std::lock_guard<std::mutex> lock(inputs->mutex);
        ++inputs->undispatched;
      }
      asio::post(*ctx.io, [weak, frame] {
        if (auto session = weak.lock()) session->Deliver(frame);
      });
    }
  });
}

void Session::SetReady() {
  {
    std::lock_guard<std::mutex> lock(inputs_->mutex);
    inputs_->ready = true;
  }
  inputs_->ready_cv.notify_all();
}

void Session::AttachStream(const proto::StreamJoin& join, std::shared_ptr<Connection> connection) {
  if (closed_) return connection->Close(proto::ByeCode::kRefused, kJoinRefusedReason);
  std::vector<bool> joined(plan_.data_streams);
  for (std::size_t i = 0; i < joined.size(); ++i) joined[i] = connections_[i + 1] != nullptr;
  const Status valid = ValidateJoin(secret_, plan_.data_streams, joined, join);
  if (!valid.ok()) {
    server_->NoteJoinRefused();
    server_->security_log().Warn("remote_server: refused a join from {}: {}", connection->peer(),
                                 valid.message());
    return connection->Close(proto::ByeCode::kRefused, kJoinRefusedReason);
  }
  connections_[join.stream_index] = connection;
  connection->set_max_incoming_bytes(server_->options().max_incoming_bytes);
  // The client sends nothing on a data stream: the control connection's idle deadline and this
  // connection's write-progress deadline say whether the client is still there.
  connection->set_idle_timeout_s(0);
  std::weak_ptr<Session> weak = weak_from_this();
  connection->Start(
      [weak](proto::Message m) {
        auto s = weak.lock();
        if (!s) return;
        if (std::holds_alternative<proto::Bye>(m)) {
          return s->Close(proto::ByeCode::kClientFinished, "client said bye");
        }
        s->Close(proto::ByeCode::kProtocolError, std::string("unexpected ") +
                                                     proto::MessageTypeToString(proto::TypeOf(m)) +
                                                     " on a data stream");
      },
      [weak](const std::string& reason) {
        if (auto s = weak.lock())
          s->Close(proto::ByeCode::kProtocolError, "data stream closed: " + reason);
      });
  for (std::size_t i = 1; i < connections_.size(); ++i) {
    if (!connections_[i]) return;
  }
  join_timer_.cancel();
  SetReady();
}

void Session::OnControlMessage(proto::Message message) {
  if (closed_) return;
  ControlAction action = InterpretControl(message, server_->producer()->has_objects());
  if (auto* gaze = std::get_if<GazeUpdate>(&action)) {
    ++gaze_received_;
    if (!gaze_rate_.Allow(SteadyNowMicros())) {
      ++gaze_dropped_;
      return;
    }
    std::lock_guard<std::mutex> lock(inputs_->mutex);
    inputs_->gaze = gaze->gaze;
  } else if (auto* change = std::get_if<ConditionChange>(&action)) {
    std::lock_guard<std::mutex> lock(inputs_->mutex);
    inputs_->adaptive = change->condition.adaptive;
    inputs_->condition = std::move(change->condition);
  } else if (auto* filter = std::get_if<FilterChange>(&action)) {
    std::lock_guard<std::mutex> lock(inputs_->mutex);
    inputs_->filter = filter->filter;
  } else if (auto* ping = std::get_if<PingRequest>(&action)) {
    if (!ping_rate_.Allow(SteadyNowMicros())) {
      return Close(
          proto::ByeCode::kProtocolError,
          "ping flood: more than " + std::to_string(kMaxPingsPerSecond) + " Pings in a second");
    }
    proto::Pong pong;
    pong.client_time_us = ping->ping.client_time_us;
    pong.sequence = ping->ping.sequence;
    pong.server_receive_us = SteadyNowMicros();
    pong.server_send_us = SteadyNowMicros();
    // A peer that pings without reading keeps at most a few Pongs queued (kLatest).
    connections_[0]->SendMessage(pong, SendClass::kLatest);
  } else if (std::holds_alternative<ResyncRequest>(action)) {
    std::lock_guard<std::mutex> lock(inputs_->mutex);
    inputs_->resync = true;
  } else if (auto* receipt = std::get_if<ReceiptReport>(&action)) {
    if (inputs_->adaptive) PushLinkEvent(receipt->receipt);
  } else if (auto* bye = std::get_if<ClientBye>(&action)) {
    Close(proto::ByeCode::kClientFinished, "client said bye: " + net::SanitizeForLog(bye->reason));
  } else {
    const Refusal& r = std::get<Refusal>(action);
    Close(r.code, r.reason);
  }
}

void Session::PushLinkEvent(LinkEvent event) {
  std::lock_guard<std::mutex> lock(inputs_->mutex);
  if (inputs_->link_events.size() >= kMaxLinkEvents) inputs_->link_events.pop_front();
  inputs_->link_events.push_back(std::move(event));
}

void Session::Deliver(std::shared_ptr<EncodedFrame> frame) {
  if (closed_) return;
  if (inflight_) {
    if (pending_) ++frames_dropped_;
    pending_ = std::move(frame);
    server_->NoteFramesHeld(2);
    return;
  }
  server_->NoteFramesHeld(1);
  Dispatch(std::move(frame));
}

void Session::Dispatch(std::shared_ptr<EncodedFrame> frame) {
  if (frame->map_delta) {
    {
      std::lock_guard<std::mutex> lock(inputs_->mutex);
      --inputs_->undispatched;
    }
    inputs_->dispatched_cv.notify_all();
  }
  inflight_ = frame;
  inflight_remaining_ = frame->chunks.size();
  inflight_dispatch_us_ = SteadyNowMicros();
  std::weak_ptr<Session> weak = weak_from_this();
  std::size_t bytes = 0;
  for (auto& chunk : frame->chunks) {
    chunk.send_time_us = inflight_dispatch_us_;
    OutgoingMessage m;
    proto::EncodeRegionChunkPrefix(chunk, chunk.payload.size(), &m.head);
    m.keep_alive = frame;
    m.body = chunk.payload.data();
    m.body_size = chunk.payload.size();
    m.send_class = SendClass::kFrame;
    m.on_sent = [weak] {
      if (auto s = weak.lock()) s->OnChunkSent();
    };
    bytes += m.bytes();
    const std::size_t stream =
        plan_.data_streams == 0 ? 0 : 1 + chunk.region_index % plan_.data_streams;
    if (!connections_[stream]->Send(std::move(m))) return;  // the connection is closing
  }
  inputs_->queued_frame_bytes = bytes;
  if (frame->chunks.empty()) return OnChunkSent();
  if (inputs_->adaptive && !link_polling_) {
    link_polling_ = true;
    PollLink();
  }
}

void Session::PollLink() {
  if (closed_) return;
  LinkSample sample;
  sample.time_us = SteadyNowMicros();
  for (const auto& c : connections_) {
    if (!c) continue;
    if (auto info = c->tcp_info()) {
      sample.bytes_acked += info->bytes_acked;
      sample.in_flight_bytes += info->unacked_bytes() + info->notsent_bytes;
      sample.rtt_us = std::max(sample.rtt_us, info->rtt_us);
    }
  }
  PushLinkEvent(sample);
  // Poll while anything is in flight: the sender-side rate samples need a backlog.
  if (!inflight_ && sample.in_flight_bytes == 0) {
    link_polling_ = false;
    return;
  }
  std::weak_ptr<Session> weak = weak_from_this();
  link_timer_.expires_after(kLinkPollInterval);
  link_timer_.async_wait([weak](boost::system::error_code ec) {
    if (auto s = weak.lock(); s && !ec) s->PollLink();
  });
}

void Session::OnChunkSent() {
  if (inflight_remaining_ > 0) --inflight_remaining_;
  if (inflight_remaining_ > 0 || !inflight_) return;
  ++frames_sent_;
  const std::int64_t now = SteadyNowMicros();
  if (send_queue_ms_.size() < kMaxSendQueueSamples) {
    send_queue_ms_.push_back((now - inflight_->ready_us) / 1000.0);
  }
  if (inputs_->adaptive) {
    PushLinkEvent(
        SentEvent{inflight_->frame_id, inflight_->wire_bytes(), inflight_dispatch_us_, now});
  }
  inflight_.reset();
  inputs_->queued_frame_bytes = 0;
  if (pending_) {
    auto next = std::move(pending_);
    pending_.reset();
    Dispatch(std::move(next));
    return;
  }
  MaybeFinish();
}

void Session::MaybeFinish() {
  if (end_of_stream_ && !inflight_ && !pending_) {
    Close(proto::ByeCode::kEndOfStream, "end of stream");
  }
}

void Session::Close(proto::ByeCode code, const std::string& reason) {
  if (closed_) return;
  auto self = shared_from_this();  // OnSessionClosed drops the server's reference
  closed_ = true;
  inputs_->stop = true;
  inputs_->ready_cv.notify_all();
  { std::lock_guard<std::mutex> lock(inputs_->mutex); }
  inputs_->dispatched_cv.notify_all();
  join_timer_.cancel();
  link_timer_.cancel();
  lifetime_timer_.cancel();
  server_->producer()->WakeAll();
  log::Info("remote_server: session {} ({}) closed after {:.1f} s: {}", id_, client_label_,
            static_cast<double>(SteadyNowMicros() - started_us_) * 1e-6,
            net::SanitizeForLog(reason, 200));
  for (auto& c : connections_) {
    if (!c) continue;
    tx_closed_ += c->tx_bytes();
    rx_closed_ += c->rx_bytes();
    c->Close(code, reason);
  }
  inflight_.reset();
  pending_.reset();
  // The pipeline may be in the middle of an encode: it is joined on the reaper, not here.
  if (pipeline_.joinable()) server_->Reap(std::move(pipeline_));
  server_->OnSessionClosed(id_, stats(), std::move(send_queue_ms_));
}

StreamServerStats Session::stats() const {
  StreamServerStats s;
  s.frames_sent = frames_sent_;
  s.frames_dropped = frames_dropped_;
  s.gaze_received = gaze_received_;
  s.gaze_dropped = gaze_dropped_;
  if (closed_) {
    s.tx_bytes = tx_closed_;
    s.rx_bytes = rx_closed_;
  } else {
    for (const auto& c : connections_) {
      if (!c) continue;
      s.tx_bytes += c->tx_bytes();
      s.rx_bytes += c->rx_bytes();
    }
  }
  return s;
}

std::size_t Session::queued_bytes() const {
  std::size_t n = 0;
  for (const auto& c : connections_) n += c ? c->queued_bytes() : 0;
  return n;
}

}  // namespace fr
