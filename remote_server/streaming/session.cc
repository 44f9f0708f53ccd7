#include "remote_server/streaming/session.h"

#include <cstdio>

#include "core/clock.h"
#include "remote_server/streaming/stream_server.h"

namespace fr {
namespace asio = boost::asio;

Session::Session(StreamServer* server, std::uint64_t id, std::shared_ptr<Connection> control,
                 const proto::Hello& hello, foveation::Condition condition,
                 std::uint8_t data_streams)
    : server_(server),
      id_(id),
      hello_(hello),
      data_streams_(data_streams),
      join_timer_(server->io()),
      condition_(std::move(condition)) {
  // Validated by the server before the session exists.
  if (auto f = proto::ParseObjectFilter(hello.object_filter);
      f.ok() && !hello.object_filter.empty()) {
    object_filter_ = *f;
  }
  connections_.resize(1 + data_streams);
  connections_[0] = std::move(control);
}

Session::~Session() {
  stop_ = true;
  server_->producer()->WakeAll();
  if (pipeline_.joinable()) pipeline_.join();
}

void Session::Start() {
  std::weak_ptr<Session> weak = weak_from_this();
  connections_[0]->Start(
      [weak](proto::Message m) {
        if (auto s = weak.lock()) s->OnControlMessage(std::move(m));
      },
      [weak](const std::string& reason) {
        if (auto s = weak.lock()) s->Close(reason);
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
  std::optional<Eigen::Isometry3d> view = server_->producer()->first_pose();
  if (view) {
    const Eigen::Matrix4d m = view->matrix();
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) welcome.initial_view[r * 4 + c] = static_cast<float>(m(r, c));
    }
  }
  welcome.condition = condition_.name;
  welcome.stream_count = data_streams_;
  for (const auto& c : foveation::ThesisConditions()) {
    welcome.conditions.push_back(
        {c.name, std::vector<float>(c.bounds_deg.begin(), c.bounds_deg.end())});
  }
  welcome.conditions.push_back({"continuous", {5.0f}});
  connections_[0]->SendMessage(welcome);
  if (data_streams_ > 0) {
    join_timer_.expires_after(
        std::chrono::milliseconds(static_cast<int>(server_->options().hello_timeout_s * 1000)));
    join_timer_.async_wait([weak](boost::system::error_code ec) {
      auto s = weak.lock();
      if (!ec && s && !s->Ready()) s->Close("parallel data streams did not all join in time");
    });
  }
  pipeline_ = std::thread([this] { PipelineLoop(); });
}

bool Session::Ready() const {
  for (const auto& c : connections_) {
    if (!c) return false;
  }
  return true;
}

void Session::AttachStream(std::uint8_t index, std::shared_ptr<Connection> connection) {
  if (closed_) return connection->Close("session is closed");
  if (index < 1 || index > data_streams_ || connections_[index]) {
    connection->Close("StreamJoin: invalid or duplicate stream index " + std::to_string(index));
    return Close("a data stream joined with an invalid index");
  }
  connections_[index] = connection;
  std::weak_ptr<Session> weak = weak_from_this();
  connection->Start(
      [weak](proto::Message m) {
        auto s = weak.lock();
        if (!s) return;
        if (std::holds_alternative<proto::Bye>(m)) return s->Close("client said bye");
        s->Close(std::string("unexpected ") + proto::MessageTypeToString(proto::TypeOf(m)) +
                 " on a data stream");
      },
      [weak](const std::string& reason) {
        if (auto s = weak.lock()) s->Close("data stream closed: " + reason);
      });
  if (Ready()) join_timer_.cancel();
}

void Session::OnControlMessage(proto::Message message) {
  if (auto* gaze = std::get_if<proto::Gaze>(&message)) {
    foveation::Gaze g;
    g.origin_m = Eigen::Vector3f(gaze->origin[0], gaze->origin[1], gaze->origin[2]);
    g.direction =
        Eigen::Vector3f(gaze->direction[0], gaze->direction[1], gaze->direction[2]).normalized();
    std::lock_guard<std::mutex> lock(state_mutex_);
    gaze_ = g;
    return;
  }
  if (auto* set = std::get_if<proto::SetCondition>(&message)) {
    auto c = foveation::ParseCondition(set->condition);
    if (!c.ok()) return Close("SetCondition: " + c.status().message());
    if (c->objects != foveation::ObjectSelection::kNone && !server_->producer()->has_objects()) {
      return Close("SetCondition: " + c->name +
                   " needs the server's object layer (remote_server --objects)");
    }
    std::lock_guard<std::mutex> lock(state_mutex_);
    condition_ = *c;
    return;
  }
  if (auto* filter = std::get_if<proto::ObjectFilter>(&message)) {
    std::lock_guard<std::mutex> lock(state_mutex_);
    object_filter_ = *filter;
    return;
  }
  if (auto* ping = std::get_if<proto::Ping>(&message)) {
    proto::Pong pong;
    pong.client_time_us = ping->client_time_us;
    pong.sequence = ping->sequence;
    pong.server_receive_us = SteadyNowMicros();
    pong.server_send_us = SteadyNowMicros();
    connections_[0]->SendMessage(pong);
    return;
  }
  if (std::holds_alternative<proto::Bye>(message)) return Close("client said bye");
  Close(std::string("unexpected ") + proto::MessageTypeToString(proto::TypeOf(message)) +
        " from the client");
}

void Session::PipelineLoop() {
  ParallelExecutor pool(static_cast<std::size_t>(server_->options().pipeline_threads));
  FrameEncoder encoder(server_->options().encoder, &pool);
  SceneProducer* producer = server_->producer();
  std::weak_ptr<Session> weak = weak_from_this();
  asio::io_context& io = server_->io();
  std::uint64_t last = 0;
  while (!stop_) {
    auto scene = producer->WaitNewer(last, stop_);
    if (!scene) {
      if (!stop_ && producer->finished()) {
        asio::post(io, [weak] {
          if (auto s = weak.lock()) {
            s->end_of_stream_ = true;
            s->MaybeFinish();
          }
        });
      }
      break;
    }
    last = scene->frame_id;
    foveation::Gaze gaze;
    foveation::Condition condition;
    proto::ObjectFilter filter;
    {
      std::lock_guard<std::mutex> lock(state_mutex_);
      condition = condition_;
      filter = object_filter_;
      if (gaze_) {
        gaze = *gaze_;
      } else if (scene->T_world_camera) {  // until the client speaks: the camera's own view
        gaze.origin_m = scene->T_world_camera->translation().cast<float>();
        gaze.direction = scene->T_world_camera->linear().col(2).cast<float>();
      }
    }
    auto frame = std::make_shared<EncodedFrame>();
    const Status s = encoder.Encode(*scene, gaze, condition, frame.get(), filter);
    if (!s.ok()) {
      const std::string reason = "encoding failed: " + s.message();
      asio::post(io, [weak, reason] {
        if (auto session = weak.lock()) session->Close(reason);
      });
      break;
    }
    asio::post(io, [weak, frame] {
      if (auto session = weak.lock()) session->Deliver(frame);
    });
  }
}

void Session::Deliver(std::shared_ptr<EncodedFrame> frame) {
  if (closed_) return;
  if (!Ready()) {
    ++frames_dropped_;
    return;
  }
  if (inflight_) {
    if (pending_) ++frames_dropped_;
    pending_ = std::move(frame);
    return;
  }
  Dispatch(std::move(frame));
}

void Session::Dispatch(std::shared_ptr<EncodedFrame> frame) {
  inflight_ = frame;
  inflight_remaining_ = frame->chunks.size();
  const std::int64_t now = SteadyNowMicros();
  std::weak_ptr<Session> weak = weak_from_this();
  for (auto& chunk : frame->chunks) {
    chunk.send_time_us = now;
    OutgoingMessage m;
    proto::EncodeRegionChunkPrefix(chunk, chunk.payload.size(), &m.head);
    m.keep_alive = frame;
    m.body = chunk.payload.data();
    m.body_size = chunk.payload.size();
    m.on_sent = [weak] {
      if (auto s = weak.lock()) s->OnChunkSent();
    };
    const std::size_t stream = data_streams_ == 0 ? 0 : 1 + chunk.region_index % data_streams_;
    connections_[stream]->Send(std::move(m));
  }
  if (frame->chunks.empty()) OnChunkSent();
}

void Session::OnChunkSent() {
  if (inflight_remaining_ > 0) --inflight_remaining_;
  if (inflight_remaining_ > 0) return;
  ++frames_sent_;
  inflight_.reset();
  if (pending_) {
    Dispatch(std::move(pending_));
    pending_.reset();
    return;
  }
  MaybeFinish();
}

void Session::MaybeFinish() {
  if (end_of_stream_ && !inflight_ && !pending_) Close("end of stream");
}

void Session::Close(const std::string& reason) {
  if (closed_) return;
  auto self = shared_from_this();  // OnSessionClosed drops the server's reference
  closed_ = true;
  stop_ = true;
  join_timer_.cancel();
  server_->producer()->WakeAll();
  std::fprintf(stderr, "remote_server: session %llu (%s) closed: %s\n",
               static_cast<unsigned long long>(id_), hello_.client_name.c_str(), reason.c_str());
  for (auto& c : connections_) {
    if (!c) continue;
    tx_closed_ += c->tx_bytes();
    rx_closed_ += c->rx_bytes();
    c->Close(reason);
  }
  inflight_.reset();
  pending_.reset();
  server_->OnSessionClosed(id_, stats());
}

StreamServerStats Session::stats() const {
  StreamServerStats s;
  s.frames_sent = frames_sent_;
  s.frames_dropped = frames_dropped_;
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
