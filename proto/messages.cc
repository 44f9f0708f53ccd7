#include "proto/messages.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include "proto/byte_io.h"

static_assert(fr::proto::kMaxStringBytes == fr::proto::kMaxStringBytesForReader,
              "writer and reader must agree on the longest wire string");

namespace fr::proto {

void ByteWriter::PutString(const std::string& s) {
  // The reader accepts at most kMaxStringBytes: never write what the peer would reject.
  const std::size_t n = std::min<std::size_t>(s.size(), kMaxStringBytes);
  Put<std::uint16_t>(static_cast<std::uint16_t>(n));
  PutBytes(reinterpret_cast<const std::uint8_t*>(s.data()), n);
}

bool ByteReader::GetString(std::string* s, std::size_t max_len) {
  std::uint16_t n;
  if (!Get(&n) || n > max_len || n > remaining()) return false;
  s->assign(reinterpret_cast<const char*>(cursor()), n);
  Skip(n);
  return true;
}

const char* MessageTypeToString(MessageType t) {
  switch (t) {
    case MessageType::kHello:
      return "Hello";
    case MessageType::kWelcome:
      return "Welcome";
    case MessageType::kGaze:
      return "Gaze";
    case MessageType::kSetCondition:
      return "SetCondition";
    case MessageType::kRegionChunk:
      return "RegionChunk";
    case MessageType::kPing:
      return "Ping";
    case MessageType::kPong:
      return "Pong";
    case MessageType::kBye:
      return "Bye";
    case MessageType::kStreamJoin:
      return "StreamJoin";
    case MessageType::kObjectFilter:
      return "ObjectFilter";
    case MessageType::kFrameReceipt:
      return "FrameReceipt";
    case MessageType::kMapResync:
      return "MapResync";
  }
  return "Unknown";
}

const char* ByeCodeToString(ByeCode c) {
  switch (c) {
    case ByeCode::kEndOfStream:
      return "end of stream";
    case ByeCode::kClientFinished:
      return "client finished";
    case ByeCode::kServerShutdown:
      return "server shutdown";
    case ByeCode::kProtocolError:
      return "protocol error";
    case ByeCode::kRefused:
      return "refused";
    case ByeCode::kTimeout:
      return "timeout";
    case ByeCode::kInternalError:
      return "internal error";
  }
  return "unknown";
}

const char* StreamModeToString(StreamMode m) {
  return m == StreamMode::kSingle ? "single" : "parallel";
}

StatusOr<StreamMode> StreamModeFromString(const std::string& s) {
  if (s == "single") return StreamMode::kSingle;
  if (s == "parallel") return StreamMode::kParallel;
  return InvalidArgumentError("stream mode must be 'single' or 'parallel', got '" + s + "'");
}

namespace {

constexpr std::size_t kMaxClassName = 64;

struct TypeVisitor {
  MessageType operator()(const Hello&) const { return MessageType::kHello; }
  MessageType operator()(const Welcome&) const { return MessageType::kWelcome; }
  MessageType operator()(const Gaze&) const { return MessageType::kGaze; }
  MessageType operator()(const SetCondition&) const { return MessageType::kSetCondition; }
  MessageType operator()(const RegionChunk&) const { return MessageType::kRegionChunk; }
  MessageType operator()(const Ping&) const { return MessageType::kPing; }
  MessageType operator()(const Pong&) const { return MessageType::kPong; }
  MessageType operator()(const Bye&) const { return MessageType::kBye; }
  MessageType operator()(const StreamJoin&) const { return MessageType::kStreamJoin; }
  MessageType operator()(const ObjectFilter&) const { return MessageType::kObjectFilter; }
  MessageType operator()(const FrameReceipt&) const { return MessageType::kFrameReceipt; }
  MessageType operator()(const MapResync&) const { return MessageType::kMapResync; }
};

void PutHeader(MessageType type, std::size_t payload, std::vector<std::uint8_t>* out) {
  ByteWriter w(out);
  w.Put<std::uint32_t>(kMagic);
  w.Put<std::uint16_t>(kProtocolVersion);
  w.Put<std::uint16_t>(static_cast<std::uint16_t>(type));
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(payload));
}

template <typename A>
void PutArray(ByteWriter& w, const A& a) {
  for (float v : a) w.Put<float>(v);
}

void PutChunkFields(ByteWriter& w, const RegionChunk& c) {
  w.Put(c.frame_id);
  w.Put(c.region_index);
  w.Put(c.region_count);
  // The layout byte: bit 0 the frame's fields left out, bit 1 the capture spacing given.
  const bool spacing = HasCaptureSpacing(c);
  w.Put<std::uint8_t>(static_cast<std::uint8_t>((c.frame_fields ? 0 : 1) | (spacing ? 2 : 0)));
  if (c.frame_fields) {
    w.Put(c.capture_time_us);
    w.Put(c.send_time_us);
    w.Put(c.timings.log_read_ms);
    w.Put(c.timings.conversion_ms);
    w.Put(c.timings.partition_ms);
    w.Put(c.timings.sampling_ms);
    w.Put(c.timings.encoding_ms);
  }
  w.Put(c.voxel_size_m);
  w.Put(c.eccentricity_lo_deg);
  w.Put(c.eccentricity_hi_deg);
  w.Put(c.codec);
  w.Put(c.point_count);
  if (spacing) {
    PutArray(w, c.capture_origin_m);
    PutArray(w, c.capture_axis_per_px);
  }
  if (c.frame_fields) {
    w.Put(c.object.id);
    w.Put(c.object.kind);
    w.Put(c.object.class_id);
    w.Put(c.object.confidence);
    for (std::uint16_t b : c.object.box) w.Put(b);
    w.PutString(c.object.class_name.substr(0, kMaxClassName));
    w.Put(c.gaze_sequence);
    w.Put(c.gaze_client_time_us);
    w.Put(c.quality_scale);
    w.Put(c.quality_stage);
    w.Put(c.rate_estimate_bytes_per_s);
  }
  w.Put(static_cast<std::uint8_t>(c.kind));
  for (std::int32_t k : c.block_key) w.Put(k);
  w.Put(c.block_level);
  w.Put(c.block_version);
  w.Put(c.map_sequence);
}
}  // namespace

CaptureSpacing CaptureSpacingOf(const RegionChunk& c) {
  CaptureSpacing s;
  if (!HasCaptureSpacing(c)) return s;
  s.origin_m = Eigen::Vector3f(c.capture_origin_m[0], c.capture_origin_m[1], c.capture_origin_m[2]);
  s.axis_per_px =
      Eigen::Vector3f(c.capture_axis_per_px[0], c.capture_axis_per_px[1], c.capture_axis_per_px[2]);
  return s;
}

void SetCaptureSpacing(const CaptureSpacing& spacing, RegionChunk* c) {
  const bool valid = spacing.valid();
  for (int i = 0; i < 3; ++i) {
    c->capture_origin_m[i] = valid ? spacing.origin_m[i] : 0.0f;
    c->capture_axis_per_px[i] = valid ? spacing.axis_per_px[i] : 0.0f;
  }
}

namespace {

std::size_t ChunkFieldBytes(const RegionChunk& c) {
  const std::size_t always =
      8 + 2 + 2 + 1 + 3 * 4 + 1 + 4 + (1 + 3 * 4 + 1 + 4 + 4) + (HasCaptureSpacing(c) ? 6 * 4 : 0);
  if (!c.frame_fields) return always;
  return always + 8 + 8 + 5 * 4 + (4 + 1 + 2 + 4 + 4 * 2) + 2 +
         std::min(c.object.class_name.size(), kMaxClassName) + (4 + 8 + 4 + 1 + 4);
}

struct PayloadWriter {
  ByteWriter& w;
  void operator()(const Hello& m) const {
    w.PutString(m.client_name);
    w.Put(m.protocol_version);
    w.PutString(m.condition);
    w.Put(static_cast<std::uint8_t>(m.stream_mode));
    w.Put(m.parallel_streams);
    w.PutString(m.auth_token);
    w.PutString(m.object_filter);
    w.Put(m.max_message_bytes);
    w.Put(m.target_latency_ms);
  }
  void operator()(const Welcome& m) const {
    w.Put(m.session_id);
    w.PutString(m.server_info);
    w.Put(m.server_time_us);
    w.Put(m.width);
    w.Put(m.height);
    w.Put(m.fx);
    w.Put(m.fy);
    w.Put(m.cx);
    w.Put(m.cy);
    PutArray(w, m.initial_view);
    w.PutString(m.condition);
    w.Put(m.stream_count);
    w.Put<std::uint16_t>(static_cast<std::uint16_t>(m.conditions.size()));
    for (const auto& c : m.conditions) {
      w.PutString(c.name);
      w.Put<std::uint8_t>(static_cast<std::uint8_t>(c.bounds_deg.size()));
      for (float b : c.bounds_deg) w.Put(b);
    }
    w.PutBytes(m.join_secret.data(), m.join_secret.size());
  }
  void operator()(const Gaze& m) const {
    w.Put(m.client_time_us);
    w.Put(m.sequence);
    PutArray(w, m.origin);
    PutArray(w, m.direction);
    PutArray(w, m.head_pose);
    w.Put(m.frame);
    w.Put(m.target_time_us);
    w.Put(m.uncertainty_deg);
  }
  void operator()(const SetCondition& m) const { w.PutString(m.condition); }
  void operator()(const RegionChunk& m) const {
    PutChunkFields(w, m);
    w.PutBytes(m.payload.data(), m.payload.size());
  }
  void operator()(const Ping& m) const {
    w.Put(m.client_time_us);
    w.Put(m.sequence);
  }
  void operator()(const Pong& m) const {
    w.Put(m.client_time_us);
    w.Put(m.sequence);
    w.Put(m.server_receive_us);
    w.Put(m.server_send_us);
  }
  void operator()(const Bye& m) const {
    w.Put(static_cast<std::uint8_t>(m.code));
    w.PutString(m.reason);
  }
  void operator()(const FrameReceipt& m) const {
    w.Put(m.frame_id);
    w.Put(m.bytes);
    w.Put(m.chunks_received);
    w.Put(m.chunk_count);
    w.Put(m.first_rx_server_us);
    w.Put(m.complete_server_us);
    w.Put(m.client_processing_ms);
  }
  void operator()(const ObjectFilter& m) const {
    w.Put(static_cast<std::uint8_t>(m.mode));
    w.Put<std::uint16_t>(static_cast<std::uint16_t>(std::min<std::size_t>(m.ids.size(), 1024)));
    for (std::size_t i = 0; i < std::min<std::size_t>(m.ids.size(), 1024); ++i) w.Put(m.ids[i]);
    w.Put<std::uint16_t>(static_cast<std::uint16_t>(std::min<std::size_t>(m.classes.size(), 256)));
    for (std::size_t i = 0; i < std::min<std::size_t>(m.classes.size(), 256); ++i)
      w.PutString(m.classes[i].substr(0, kMaxClassName));
  }
  void operator()(const MapResync& m) const { w.Put(m.last_sequence); }
  void operator()(const StreamJoin& m) const {
    w.Put(m.session_id);
    w.Put(m.stream_index);
    w.PutBytes(m.join_secret.data(), m.join_secret.size());
  }
};

Status Truncated(const char* type, const char* field) {
  return MalformedError(std::string(type) + ": truncated at field '" + field + "'");
}

#define FR_GET(reader, ptr, type, field) \
  if (!(reader).Get(ptr)) return Truncated(type, field)
#define FR_GET_STRING(reader, ptr, type, field) \
  if (!(reader).GetString(ptr)) return Truncated(type, field)

template <typename A>
bool GetArray(ByteReader& r, A* a) {
  for (auto& v : *a) {
    if (!r.Get(&v)) return false;
  }
  return true;
}

bool AllFinite(const float* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

Status Finish(const ByteReader& r, const char* type) {
  if (r.remaining() != 0) {
    return MalformedError(std::string(type) + ": " + std::to_string(r.remaining()) +
                          " unexpected trailing bytes");
  }
  return Status::Ok();
}

StatusOr<Message> DecodeHello(ByteReader& r) {
  Hello m;
  FR_GET_STRING(r, &m.client_name, "Hello", "client_name");
  FR_GET(r, &m.protocol_version, "Hello", "protocol_version");
  FR_GET_STRING(r, &m.condition, "Hello", "condition");
  std::uint8_t mode;
  FR_GET(r, &mode, "Hello", "stream_mode");
  if (mode > 1) return MalformedError("Hello: unknown stream_mode " + std::to_string(mode));
  m.stream_mode = static_cast<StreamMode>(mode);
  FR_GET(r, &m.parallel_streams, "Hello", "parallel_streams");
  FR_GET_STRING(r, &m.auth_token, "Hello", "auth_token");
  FR_GET_STRING(r, &m.object_filter, "Hello", "object_filter");
  FR_GET(r, &m.max_message_bytes, "Hello", "max_message_bytes");
  FR_GET(r, &m.target_latency_ms, "Hello", "target_latency_ms");
  FR_RETURN_IF_ERROR(Finish(r, "Hello"));
  return Message(m);
}

StatusOr<Message> DecodeWelcome(ByteReader& r) {
  Welcome m;
  FR_GET(r, &m.session_id, "Welcome", "session_id");
  FR_GET_STRING(r, &m.server_info, "Welcome", "server_info");
  FR_GET(r, &m.server_time_us, "Welcome", "server_time_us");
  FR_GET(r, &m.width, "Welcome", "width");
  FR_GET(r, &m.height, "Welcome", "height");
  FR_GET(r, &m.fx, "Welcome", "fx");
  FR_GET(r, &m.fy, "Welcome", "fy");
  FR_GET(r, &m.cx, "Welcome", "cx");
  FR_GET(r, &m.cy, "Welcome", "cy");
  if (!GetArray(r, &m.initial_view)) return Truncated("Welcome", "initial_view");
  if (!AllFinite(m.initial_view.data(), 16))
    return MalformedError("Welcome: non-finite initial_view");
  FR_GET_STRING(r, &m.condition, "Welcome", "condition");
  FR_GET(r, &m.stream_count, "Welcome", "stream_count");
  std::uint16_t n;
  FR_GET(r, &n, "Welcome", "condition_count");
  if (n > 256) return MalformedError("Welcome: condition_count " + std::to_string(n) + " > 256");
  for (std::uint16_t i = 0; i < n; ++i) {
    ConditionEntry c;
    FR_GET_STRING(r, &c.name, "Welcome", "condition.name");
    std::uint8_t bounds;
    FR_GET(r, &bounds, "Welcome", "condition.bound_count");
    c.bounds_deg.resize(bounds);
    for (float& b : c.bounds_deg) FR_GET(r, &b, "Welcome", "condition.bound");
    m.conditions.push_back(std::move(c));
  }
  if (!GetArray(r, &m.join_secret)) return Truncated("Welcome", "join_secret");
  FR_RETURN_IF_ERROR(Finish(r, "Welcome"));
  return Message(m);
}

StatusOr<Message> DecodeGaze(ByteReader& r) {
  Gaze m;
  FR_GET(r, &m.client_time_us, "Gaze", "client_time_us");
  FR_GET(r, &m.sequence, "Gaze", "sequence");
  if (!GetArray(r, &m.origin)) return Truncated("Gaze", "origin");
  if (!GetArray(r, &m.direction)) return Truncated("Gaze", "direction");
  if (!GetArray(r, &m.head_pose)) return Truncated("Gaze", "head_pose");
  FR_GET(r, &m.frame, "Gaze", "frame");
  FR_GET(r, &m.target_time_us, "Gaze", "target_time_us");
  FR_GET(r, &m.uncertainty_deg, "Gaze", "uncertainty_deg");
  FR_RETURN_IF_ERROR(Finish(r, "Gaze"));
  if (!(m.uncertainty_deg >= 0.0f && m.uncertainty_deg <= kMaxGazeUncertaintyDeg)) {
    return MalformedError("Gaze: uncertainty_deg " + std::to_string(m.uncertainty_deg) +
                          " outside [0, " + std::to_string(kMaxGazeUncertaintyDeg) + "]");
  }
  if (!AllFinite(m.origin.data(), 3) || !AllFinite(m.direction.data(), 3) ||
      !AllFinite(m.head_pose.data(), 16)) {
    return MalformedError("Gaze: non-finite origin, direction or head_pose");
  }
  const float n2 = m.direction[0] * m.direction[0] + m.direction[1] * m.direction[1] +
                   m.direction[2] * m.direction[2];
  if (std::abs(n2 - 1.0f) > 1e-3f) {
    return MalformedError("Gaze: direction is not unit length (|d|^2 = " + std::to_string(n2) +
                          ")");
  }
  if (m.frame != 0) {
    return MalformedError("Gaze: unsupported frame " + std::to_string(m.frame) +
                          " (only 0 = world is defined)");
  }
  return Message(m);
}

StatusOr<Message> DecodeRegionChunk(ByteReader& r) {
  RegionChunk m;
  FR_GET(r, &m.frame_id, "RegionChunk", "frame_id");
  FR_GET(r, &m.region_index, "RegionChunk", "region_index");
  FR_GET(r, &m.region_count, "RegionChunk", "region_count");
  std::uint8_t layout = 0;
  FR_GET(r, &layout, "RegionChunk", "layout");
  if (layout > 3) {
    return MalformedError("RegionChunk: layout " + std::to_string(layout) + " is not 0..3");
  }
  m.frame_fields = (layout & 1) == 0;
  const bool spacing = (layout & 2) != 0;
  if (m.frame_fields) {
    FR_GET(r, &m.capture_time_us, "RegionChunk", "capture_time_us");
    FR_GET(r, &m.send_time_us, "RegionChunk", "send_time_us");
    FR_GET(r, &m.timings.log_read_ms, "RegionChunk", "log_read_ms");
    FR_GET(r, &m.timings.conversion_ms, "RegionChunk", "conversion_ms");
    FR_GET(r, &m.timings.partition_ms, "RegionChunk", "partition_ms");
    FR_GET(r, &m.timings.sampling_ms, "RegionChunk", "sampling_ms");
    FR_GET(r, &m.timings.encoding_ms, "RegionChunk", "encoding_ms");
  }
  FR_GET(r, &m.voxel_size_m, "RegionChunk", "voxel_size_m");
  FR_GET(r, &m.eccentricity_lo_deg, "RegionChunk", "eccentricity_lo_deg");
  FR_GET(r, &m.eccentricity_hi_deg, "RegionChunk", "eccentricity_hi_deg");
  FR_GET(r, &m.codec, "RegionChunk", "codec");
  FR_GET(r, &m.point_count, "RegionChunk", "point_count");
  if (spacing) {
    for (auto& v : m.capture_origin_m) FR_GET(r, &v, "RegionChunk", "capture_origin_m");
    for (auto& v : m.capture_axis_per_px) FR_GET(r, &v, "RegionChunk", "capture_axis_per_px");
    double axis2 = 0;
    for (int i = 0; i < 3; ++i) {
      if (!std::isfinite(m.capture_origin_m[i]) || !std::isfinite(m.capture_axis_per_px[i])) {
        return MalformedError("RegionChunk: capture spacing is not finite");
      }
      axis2 += static_cast<double>(m.capture_axis_per_px[i]) * m.capture_axis_per_px[i];
    }
    if (!(axis2 > 0.0) || axis2 > 1.0) {
      return MalformedError(
          "RegionChunk: capture_axis_per_px is zero or longer than 1 (a focal length under one "
          "pixel)");
    }
  }
  if (m.frame_fields) {
    FR_GET(r, &m.object.id, "RegionChunk", "object.id");
    FR_GET(r, &m.object.kind, "RegionChunk", "object.kind");
    FR_GET(r, &m.object.class_id, "RegionChunk", "object.class_id");
    FR_GET(r, &m.object.confidence, "RegionChunk", "object.confidence");
    for (auto& b : m.object.box) FR_GET(r, &b, "RegionChunk", "object.box");
    if (!r.GetString(&m.object.class_name, kMaxClassName)) {
      return Truncated("RegionChunk", "object.class_name");
    }
    FR_GET(r, &m.gaze_sequence, "RegionChunk", "gaze_sequence");
    FR_GET(r, &m.gaze_client_time_us, "RegionChunk", "gaze_client_time_us");
    FR_GET(r, &m.quality_scale, "RegionChunk", "quality_scale");
    FR_GET(r, &m.quality_stage, "RegionChunk", "quality_stage");
    FR_GET(r, &m.rate_estimate_bytes_per_s, "RegionChunk", "rate_estimate_bytes_per_s");
  }
  std::uint8_t kind = 0;
  FR_GET(r, &kind, "RegionChunk", "kind");
  for (auto& k : m.block_key) FR_GET(r, &k, "RegionChunk", "block_key");
  FR_GET(r, &m.block_level, "RegionChunk", "block_level");
  FR_GET(r, &m.block_version, "RegionChunk", "block_version");
  FR_GET(r, &m.map_sequence, "RegionChunk", "map_sequence");
  if (kind > kMaxChunkKind) {
    return MalformedError("RegionChunk: kind " + std::to_string(kind) + " is not 0..3");
  }
  m.kind = static_cast<ChunkKind>(kind);
  if (m.block_level > kMaxBlockLevel) {
    return MalformedError("RegionChunk: block_level " + std::to_string(m.block_level) +
                          " is over " + std::to_string(kMaxBlockLevel));
  }
  if ((m.kind == ChunkKind::kBlockRemove || m.kind == ChunkKind::kMapHeartbeat) &&
      (m.point_count != 0 || r.remaining() != 0)) {
    return MalformedError(std::string("RegionChunk: a ") +
                          (m.kind == ChunkKind::kBlockRemove ? "block removal" : "map heartbeat") +
                          " carries points");
  }
  if (m.kind != ChunkKind::kRegion && m.map_sequence == 0) {
    return MalformedError("RegionChunk: a map chunk without map_sequence");
  }
  if (!m.frame_fields && (m.kind == ChunkKind::kRegion || m.region_index == 0)) {
    return MalformedError(
        "RegionChunk: only a map chunk after the first of its frame may leave out the frame's "
        "fields (layout bit 0)");
  }
  if (!std::isfinite(m.quality_scale) || m.quality_scale < 0.0f || m.quality_scale > 1.0f) {
    return MalformedError("RegionChunk: quality_scale is not in [0, 1]");
  }
  if (m.quality_stage > 3) {
    return MalformedError("RegionChunk: quality_stage " + std::to_string(m.quality_stage) +
                          " is not 0..3");
  }
  if (!std::isfinite(m.rate_estimate_bytes_per_s) || m.rate_estimate_bytes_per_s < 0.0f) {
    return MalformedError("RegionChunk: rate_estimate_bytes_per_s is negative or not finite");
  }
  if (m.object.kind > 3) {
    return MalformedError("RegionChunk: object.kind " + std::to_string(m.object.kind) +
                          " is not 0..3");
  }
  if (m.region_count == 0 || m.region_count > kMaxRegions || m.region_index >= m.region_count) {
    return MalformedError("RegionChunk: region " + std::to_string(m.region_index) + " of " +
                          std::to_string(m.region_count) + " (at most " +
                          std::to_string(kMaxRegions) + " regions)");
  }
  if (!std::isfinite(m.voxel_size_m) || m.voxel_size_m < 0) {
    return MalformedError("RegionChunk: voxel_size_m is negative or not finite");
  }
  if (!std::isfinite(m.eccentricity_lo_deg) || !std::isfinite(m.eccentricity_hi_deg)) {
    return MalformedError("RegionChunk: eccentricity bounds are not finite");
  }
  m.payload.assign(r.cursor(), r.cursor() + r.remaining());
  return Message(std::move(m));
}

}  // namespace

MessageType TypeOf(const Message& m) { return std::visit(TypeVisitor{}, m); }

void EncodeMessage(const Message& m, std::vector<std::uint8_t>* out) {
  out->clear();
  out->resize(kHeaderBytes);
  ByteWriter w(out);
  std::visit(PayloadWriter{w}, m);
  const std::size_t payload = out->size() - kHeaderBytes;
  std::vector<std::uint8_t> header;
  PutHeader(TypeOf(m), payload, &header);
  std::copy(header.begin(), header.end(), out->begin());
}

std::size_t RegionChunkFieldBytes(const RegionChunk& chunk) { return ChunkFieldBytes(chunk); }

void EncodeRegionChunkPrefix(const RegionChunk& chunk, std::size_t payload_bytes,
                             std::vector<std::uint8_t>* out) {
  out->clear();
  PutHeader(MessageType::kRegionChunk, ChunkFieldBytes(chunk) + payload_bytes, out);
  ByteWriter w(out);
  PutChunkFields(w, chunk);
}

StatusOr<Header> DecodeHeader(const std::uint8_t* data, std::size_t size,
                              std::uint32_t max_payload_bytes) {
  if (size < kHeaderBytes) {
    return MalformedError("header: " + std::to_string(size) + " bytes, needs " +
                          std::to_string(kHeaderBytes));
  }
  ByteReader r(data, size);
  Header h;
  std::uint16_t type;
  (void)r.Get(&h.magic);
  (void)r.Get(&h.version);
  (void)r.Get(&type);
  (void)r.Get(&h.payload_bytes);
  if (h.magic != kMagic) {
    char hex[16];
    std::snprintf(hex, sizeof(hex), "0x%08x", h.magic);
    return MalformedError(std::string("header: bad magic ") + hex + " (not a FOVR stream)");
  }
  if (h.version != kProtocolVersion) {
    return UnsupportedVersionError("header: protocol version " + std::to_string(h.version) +
                                   " is not supported (this build speaks " +
                                   std::to_string(kProtocolVersion) + ")");
  }
  if (type < 1 || type > static_cast<std::uint16_t>(MessageType::kMapResync)) {
    return MalformedError("header: unknown message type " + std::to_string(type));
  }
  h.type = static_cast<MessageType>(type);
  const std::uint32_t limit = std::min(max_payload_bytes, kMaxPayloadBytes);
  if (h.payload_bytes > limit) {
    return ResourceExhaustedError("header: " + std::string(MessageTypeToString(h.type)) +
                                  " payload of " + std::to_string(h.payload_bytes) +
                                  " bytes exceeds the " + std::to_string(limit) + "-byte limit");
  }
  return h;
}

StatusOr<Message> DecodePayload(MessageType type, const std::uint8_t* data, std::size_t size) {
  ByteReader r(data, size);
  switch (type) {
    case MessageType::kHello:
      return DecodeHello(r);
    case MessageType::kWelcome:
      return DecodeWelcome(r);
    case MessageType::kGaze:
      return DecodeGaze(r);
    case MessageType::kSetCondition: {
      SetCondition m;
      FR_GET_STRING(r, &m.condition, "SetCondition", "condition");
      FR_RETURN_IF_ERROR(Finish(r, "SetCondition"));
      return Message(m);
    }
    case MessageType::kRegionChunk:
      return DecodeRegionChunk(r);
    case MessageType::kPing: {
      Ping m;
      FR_GET(r, &m.client_time_us, "Ping", "client_time_us");
      FR_GET(r, &m.sequence, "Ping", "sequence");
      FR_RETURN_IF_ERROR(Finish(r, "Ping"));
      return Message(m);
    }
    case MessageType::kPong: {
      Pong m;
      FR_GET(r, &m.client_time_us, "Pong", "client_time_us");
      FR_GET(r, &m.sequence, "Pong", "sequence");
      FR_GET(r, &m.server_receive_us, "Pong", "server_receive_us");
      FR_GET(r, &m.server_send_us, "Pong", "server_send_us");
      FR_RETURN_IF_ERROR(Finish(r, "Pong"));
      return Message(m);
    }
    case MessageType::kBye: {
      Bye m;
      std::uint8_t code = 0;
      FR_GET(r, &code, "Bye", "code");
      if (code > kMaxByeCode)
        return MalformedError("Bye: code " + std::to_string(code) + " is not 0.." +
                              std::to_string(kMaxByeCode));
      m.code = static_cast<ByeCode>(code);
      FR_GET_STRING(r, &m.reason, "Bye", "reason");
      FR_RETURN_IF_ERROR(Finish(r, "Bye"));
      return Message(m);
    }
    case MessageType::kStreamJoin: {
      StreamJoin m;
      FR_GET(r, &m.session_id, "StreamJoin", "session_id");
      FR_GET(r, &m.stream_index, "StreamJoin", "stream_index");
      if (!GetArray(r, &m.join_secret)) return Truncated("StreamJoin", "join_secret");
      FR_RETURN_IF_ERROR(Finish(r, "StreamJoin"));
      return Message(m);
    }
    case MessageType::kMapResync: {
      MapResync m;
      FR_GET(r, &m.last_sequence, "MapResync", "last_sequence");
      FR_RETURN_IF_ERROR(Finish(r, "MapResync"));
      return Message(m);
    }
    case MessageType::kFrameReceipt: {
      FrameReceipt m;
      FR_GET(r, &m.frame_id, "FrameReceipt", "frame_id");
      FR_GET(r, &m.bytes, "FrameReceipt", "bytes");
      FR_GET(r, &m.chunks_received, "FrameReceipt", "chunks_received");
      FR_GET(r, &m.chunk_count, "FrameReceipt", "chunk_count");
      FR_GET(r, &m.first_rx_server_us, "FrameReceipt", "first_rx_server_us");
      FR_GET(r, &m.complete_server_us, "FrameReceipt", "complete_server_us");
      FR_GET(r, &m.client_processing_ms, "FrameReceipt", "client_processing_ms");
      FR_RETURN_IF_ERROR(Finish(r, "FrameReceipt"));
      if (!std::isfinite(m.client_processing_ms) || m.client_processing_ms < 0.0f ||
          m.client_processing_ms > 60000.0f) {
        return MalformedError("FrameReceipt: client_processing_ms is not in [0, 60000]");
      }
      if (m.chunk_count > kMaxRegions || m.chunks_received > m.chunk_count) {
        return MalformedError("FrameReceipt: " + std::to_string(m.chunks_received) + " of " +
                              std::to_string(m.chunk_count) + " chunks (at most " +
                              std::to_string(kMaxRegions) + ")");
      }
      if (m.complete_server_us < m.first_rx_server_us) {
        return MalformedError("FrameReceipt: complete_server_us is before first_rx_server_us");
      }
      return Message(m);
    }
    case MessageType::kObjectFilter: {
      ObjectFilter m;
      std::uint8_t mode = 0;
      std::uint16_t n = 0;
      FR_GET(r, &mode, "ObjectFilter", "mode");
      if (mode > 4)
        return MalformedError("ObjectFilter: mode " + std::to_string(mode) + " is not 0..4");
      m.mode = static_cast<ObjectFilterMode>(mode);
      FR_GET(r, &n, "ObjectFilter", "id_count");
      if (n > 1024)
        return MalformedError("ObjectFilter: " + std::to_string(n) + " ids (at most 1024)");
      m.ids.resize(n);
      for (auto& id : m.ids) FR_GET(r, &id, "ObjectFilter", "ids");
      FR_GET(r, &n, "ObjectFilter", "class_count");
      if (n > 256)
        return MalformedError("ObjectFilter: " + std::to_string(n) + " classes (at most 256)");
      m.classes.resize(n);
      for (auto& c : m.classes) {
        if (!r.GetString(&c, kMaxClassName)) return Truncated("ObjectFilter", "classes");
      }
      FR_RETURN_IF_ERROR(Finish(r, "ObjectFilter"));
      return Message(std::move(m));
    }
  }
  return MalformedError("unknown message type " + std::to_string(static_cast<int>(type)));
}

MessageParser::MessageParser(std::uint32_t max_payload_bytes, std::size_t initial_capacity)
    : max_payload_(max_payload_bytes),
      initial_capacity_(std::max<std::size_t>(initial_capacity, kHeaderBytes)) {}

void MessageParser::Reallocate(std::size_t capacity) {
  std::unique_ptr<std::uint8_t[]> grown(new std::uint8_t[capacity]);  // no zeroing
  if (buffered() > 0) std::memcpy(grown.get(), buffer_.get() + begin_, buffered());
  end_ = buffered();
  begin_ = 0;
  buffer_ = std::move(grown);
  capacity_ = capacity;
}

MessageParser::Space MessageParser::FreeSpace() {
  if (begin_ == end_) {
    begin_ = end_ = 0;
    if (capacity_ > 4 * initial_capacity_) Reallocate(initial_capacity_);
  }
  if (capacity_ == 0) Reallocate(initial_capacity_);
  // The message being read, once its header is in (a bad header is Next()'s to report).
  std::size_t message = 0;
  if (buffered() >= kHeaderBytes) {
    const auto h = DecodeHeader(buffer_.get() + begin_, kHeaderBytes, max_payload_);
    if (h.ok()) message = kHeaderBytes + h->payload_bytes;
  }
  if (message > capacity_) {
    const std::size_t grown = std::min(message, std::max(capacity_, 2 * buffered()));
    if (grown > capacity_) Reallocate(grown);
  }
  const std::size_t tail = capacity_ - end_;
  const std::size_t rest = message > buffered() ? message - buffered() : 0;
  if (begin_ > 0 && (tail < capacity_ / 4 || tail < std::min(rest, capacity_ - buffered()))) {
    std::memmove(buffer_.get(), buffer_.get() + begin_, buffered());
    end_ = buffered();
    begin_ = 0;
  }
  // Full of complete messages (Append() of a whole stream, Next() not called yet).
  if (end_ == capacity_) Reallocate(2 * capacity_);
  return {buffer_.get() + end_, capacity_ - end_};
}

void MessageParser::Commit(std::size_t n) { end_ = std::min(capacity_, end_ + n); }

void MessageParser::Append(const std::uint8_t* data, std::size_t size) {
  while (size > 0) {
    const Space space = FreeSpace();
    const std::size_t n = std::min(size, space.size);
    std::memcpy(space.data, data, n);
    Commit(n);
    data += n;
    size -= n;
  }
}

StatusOr<Message> MessageParser::Next() {
  if (buffered() < kHeaderBytes) return OutOfRangeError("need more bytes");
  FR_ASSIGN_OR_RETURN(const Header h,
                      DecodeHeader(buffer_.get() + begin_, kHeaderBytes, max_payload_));
  const std::size_t wire = kHeaderBytes + h.payload_bytes;
  if (buffered() < wire) return OutOfRangeError("need more bytes");
  auto m = DecodePayload(h.type, buffer_.get() + begin_ + kHeaderBytes, h.payload_bytes);
  begin_ += wire;
  last_wire_bytes_ = wire;
  return m;
}

const char* ObjectFilterModeToString(ObjectFilterMode m) {
  switch (m) {
    case ObjectFilterMode::kAll:
      return "all";
    case ObjectFilterMode::kPriority:
      return "priority";
    case ObjectFilterMode::kDrop:
      return "drop";
    case ObjectFilterMode::kOnly:
      return "only";
    case ObjectFilterMode::kBackgroundOnly:
      return "background-only";
  }
  return "?";
}

StatusOr<ObjectFilter> ParseObjectFilter(const std::string& text) {
  ObjectFilter f;
  const auto colon = text.find(':');
  const std::string mode = text.substr(0, colon);
  if (mode == "all") {
    f.mode = ObjectFilterMode::kAll;
  } else if (mode == "priority") {
    f.mode = ObjectFilterMode::kPriority;
  } else if (mode == "drop") {
    f.mode = ObjectFilterMode::kDrop;
  } else if (mode == "only") {
    f.mode = ObjectFilterMode::kOnly;
  } else if (mode == "background-only") {
    f.mode = ObjectFilterMode::kBackgroundOnly;
  } else {
    return InvalidArgumentError("object filter '" + text +
                                "': expected all, priority:LIST, drop:LIST, only:LIST or "
                                "background-only");
  }
  const bool needs_list = f.mode == ObjectFilterMode::kPriority ||
                          f.mode == ObjectFilterMode::kDrop || f.mode == ObjectFilterMode::kOnly;
  if (needs_list && (colon == std::string::npos || colon + 1 >= text.size())) {
    return InvalidArgumentError("object filter '" + text + "': '" + mode +
                                "' needs a list of object ids or class names after ':'");
  }
  if (colon != std::string::npos) {
    std::stringstream ss(text.substr(colon + 1));
    for (std::string item; std::getline(ss, item, ',');) {
      if (item.empty()) continue;
      char* end = nullptr;
      const unsigned long id = std::strtoul(item.c_str(), &end, 10);
      if (end != item.c_str() && *end == '\0') {
        f.ids.push_back(static_cast<std::uint32_t>(id));
      } else {
        f.classes.push_back(item);
      }
    }
  }
  return f;
}

}  // namespace fr::proto
